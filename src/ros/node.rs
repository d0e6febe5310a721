//! The node: configuration (before DDS), the DDS context and node, the publishers, the timer
//! loop, and shutdown.
//!
//! Owns: `ROS_DOMAIN_ID` / `ROS_AUTOMATIC_DISCOVERY_RANGE` (and legacy `ROS_LOCALHOST_ONLY`)
//! handling, the RustDDS participant (restricted to 127.0.0.1 for LOCALHOST), the node clock
//! (system time, sim time from our own solver or from `/clock`), the cloud/stats/diagnostics/
//! clock publishers and the built-in recorder.
//! Reads: the command line, the scene, parameter effects, solver snapshots. Writes: DDS.
//!
//! Order matters: arguments, scene and every parameter override are checked before the node joins
//! DDS, so a bad `-p` fails fast with a reason and never appears on the network.

use std::net::{IpAddr, Ipv4Addr};
use std::sync::{
    Arc, Mutex,
    atomic::{AtomicBool, Ordering},
};
use std::time::Duration;

use futures::StreamExt;
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile, Subscription,
    dds::rustdds::DomainParticipantBuilder,
    qos::{Durability, History, WhenFull},
};
use tokio::time::MissedTickBehavior;

use crate::params::ParamValue;
use crate::ros::args::{ArgsError, RosArgs};
use crate::ros::msgs::{
    self, DiagnosticArray, DiagnosticStatus, FluidStats, Header, KeyValue, PointCloud2, Time,
};
use crate::ros::parameters::{ParamTable, ParameterServer, ParameterServerOptions, SetupError};
use crate::ros::point_cloud::{build_cloud, data_len, parse_fields};
use crate::ros::record::Recorder;
use crate::ros::services::ControlServices;
use crate::ros::solver_thread::{Command, Pacing, Snapshot, SolverThread};
use crate::ros::store::{Effect, NodeSettings, NodeStore};
use crate::scene::Scene;
use crate::solver::Simulation;

/// The node's default name.
pub const NODE_NAME: &str = "sph_fluid";

/// A cloud bigger than this (bytes) is not received by a stock Fast DDS subscriber whose host
/// keeps `net.core.rmem_default` at 212992 (ROS.md's measurements).
pub const STOCK_RECEIVER_LIMIT: usize = 100_000;

/// The tuning a receiving host needs for big clouds.
pub const SYSCTL_HINT: &str =
    "sudo sysctl -w net.core.rmem_max=33554432 net.core.rmem_default=33554432";

/// Why the node could not start or run.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// Command line.
    #[error(transparent)]
    Args(#[from] ArgsError),
    /// A node-specific command-line argument.
    #[error("{0}")]
    Usage(String),
    /// `ROS_DOMAIN_ID`.
    #[error("ROS_DOMAIN_ID '{0}' is not a number in 0..=232")]
    DomainId(String),
    /// The scene file.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// A parameter override was rejected (before joining DDS).
    #[error("parameter override rejected: {0}")]
    Override(String),
    /// Node or topic names.
    #[error("invalid name '{name}': {reason}")]
    Name {
        /// The name.
        name: String,
        /// Why.
        reason: String,
    },
    /// DDS participant, context, node, topics, publishers.
    #[error("DDS: {0}")]
    Dds(String),
    /// Services.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// `backend:=gpu` and the GPU backend could not be brought up.
    #[error("backend gpu: {0} (backend:=auto falls back to the CPU backend instead)")]
    Backend(String),
    /// The recorder.
    #[error(transparent)]
    Record(#[from] crate::ros::record::RecordError),
    /// Threads, signals.
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

fn dds<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> NodeError + '_ {
    move |e| NodeError::Dds(format!("{what}: {e:?}"))
}

/// `ROS_AUTOMATIC_DISCOVERY_RANGE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Loopback only: participant restricted to 127.0.0.1.
    Localhost,
    /// Every interface (RustDDS default). Also used for SYSTEM_DEFAULT.
    Subnet,
    /// No automatic discovery. RustDDS cannot switch discovery off, so this behaves like
    /// Localhost (never leaves the host).
    Off,
}

impl DiscoveryRange {
    /// From the environment: ROS_AUTOMATIC_DISCOVERY_RANGE, else ROS_LOCALHOST_ONLY=1, else SUBNET.
    pub fn from_env() -> Self {
        match std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .ok()
            .as_deref()
            .map(str::to_ascii_uppercase)
        {
            Some(r) if r == "LOCALHOST" => DiscoveryRange::Localhost,
            Some(r) if r == "OFF" => DiscoveryRange::Off,
            Some(r) if r == "SUBNET" || r == "SYSTEM_DEFAULT" => DiscoveryRange::Subnet,
            _ if std::env::var("ROS_LOCALHOST_ONLY").is_ok_and(|v| v == "1") => {
                DiscoveryRange::Localhost
            }
            _ => DiscoveryRange::Subnet,
        }
    }

    /// Whether the participant must stay on 127.0.0.1.
    pub fn loopback_only(self) -> bool {
        !matches!(self, DiscoveryRange::Subnet)
    }
}

/// `ROS_DOMAIN_ID` (default 0).
pub fn domain_id_from_env() -> Result<u16, NodeError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or(NodeError::DomainId(s)),
        _ => Ok(0),
    }
}

/// A context whose participant joins `domain`; with `loopback_only`, multicast joins, sends and
/// advertised locators are restricted to 127.0.0.1.
pub fn make_context(domain: u16, loopback_only: bool) -> Result<Context, NodeError> {
    let mut builder = DomainParticipantBuilder::new(domain);
    if loopback_only {
        builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    let participant = builder.build().map_err(dds("participant"))?;
    Context::from_domain_participant(participant).map_err(dds("context"))
}

/// Node name and namespace: `--ros-args -r __node:=… -r __ns:=…` over the defaults.
pub fn node_name(args: &RosArgs, default_name: &str) -> Result<NodeName, NodeError> {
    let name = args
        .node_name
        .clone()
        .unwrap_or_else(|| default_name.to_string());
    let mut ns = args.namespace.clone().unwrap_or_else(|| "/".to_string());
    if !ns.starts_with('/') {
        ns.insert(0, '/');
    }
    while ns.len() > 1 && ns.ends_with('/') {
        ns.pop();
    }
    NodeName::new(&ns, &name).map_err(|e| NodeError::Name {
        name: format!("{ns} {name}"),
        reason: format!("{e:?}"),
    })
}

/// rcl's logger name for a node: namespace and name joined with dots, no leading dot
/// (`/sim/fluid` → `sim.fluid`).
pub fn logger_name(name: &NodeName) -> String {
    name.fully_qualified_name()
        .trim_start_matches('/')
        .replace('/', ".")
}

/// Wall-clock time as a ROS Time.
pub fn system_time() -> Time {
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX));
    Time::from_nanos(ns)
}

fn time_ns(t: Time) -> u64 {
    u64::try_from(t.sec).unwrap_or(0) * 1_000_000_000 + u64::from(t.nanosec)
}

/// The node clock: system time, or simulated time under `use_sim_time` (the last `/clock`, or
/// our own solver's time when the node publishes `/clock` itself).
///
/// ros2-client 0.12.1's own sim time (`node.time_now()`) subscribes `/clock` with the type
/// `builtin_interfaces/Time`, which a real ROS `/clock` publisher (rosgraph_msgs/Clock) never
/// matches, so the node keeps its own.
#[derive(Clone, Default)]
pub struct NodeClock {
    use_sim_time: Arc<AtomicBool>,
    last: Arc<Mutex<Time>>,
}

impl NodeClock {
    /// Switches sim time on or off.
    pub fn set_use_sim_time(&self, on: bool) {
        self.use_sim_time.store(on, Ordering::SeqCst);
    }

    /// Whether sim time is on.
    pub fn use_sim_time(&self) -> bool {
        self.use_sim_time.load(Ordering::SeqCst)
    }

    /// The time to stamp with now. Sim time is zero until the first `/clock` arrives (as rcl).
    pub fn now(&self) -> Time {
        if self.use_sim_time() {
            *self.last.lock().unwrap_or_else(|e| e.into_inner())
        } else {
            system_time()
        }
    }

    /// Feeds one sim time sample (a `/clock` message, or our own solver's time).
    pub fn update(&self, t: Time) {
        *self.last.lock().unwrap_or_else(|e| e.into_inner()) = t;
    }

    /// Subscribes `/clock` (best-effort, keep-last 1, like rclcpp's ClockQoS) and returns the
    /// task that feeds this clock. Spawn it.
    pub fn subscribe(
        &self,
        node: &mut Node,
    ) -> Result<impl Future<Output = ()> + Send + use<>, NodeError> {
        let qos = QosProfile::subscription_default().history(History::KeepLast { depth: 1 });
        let name = topic_name("/clock")?;
        let topic = node
            .create_topic(&name, MessageTypeName::new("rosgraph_msgs", "Clock"), &qos)
            .map_err(dds("/clock"))?;
        let sub: Subscription<msgs::Clock> = node
            .create_subscription(&topic, None)
            .map_err(dds("/clock"))?;
        let me = self.clone();
        Ok(async move {
            let mut stream = std::pin::pin!(sub.async_stream());
            while let Some(item) = stream.next().await {
                if let Ok((msg, _info)) = item {
                    me.update(msg.clock);
                }
            }
        })
    }
}

fn topic_name(name: &str) -> Result<Name, NodeError> {
    Name::parse(name).map_err(|e| NodeError::Name {
        name: name.to_string(),
        reason: format!("{e:?}"),
    })
}

/// Arguments of the node itself (outside `--ros-args`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AppArgs {
    /// `--scene FILE` (same as `-p scene:=FILE`).
    pub scene: Option<String>,
    /// `--record DIR` (same as `-p record:=DIR`).
    pub record: Option<String>,
    /// `--run-secs S`: exit after S seconds (tests, benchmarks).
    pub run_secs: Option<f64>,
    /// `--check`: validate the configuration and exit before joining DDS.
    pub check: bool,
    /// `--print-params`: print every parameter as a params file and exit.
    pub print_params: bool,
}

/// Usage text.
pub const USAGE: &str = "usage: sph_fluid_node [--scene FILE] [--record DIR] [--run-secs S] [--check] [--print-params] \
[--ros-args [-p NAME:=VALUE] [--params-file FILE] [-r __node:=NAME] [-r __ns:=/NS] [-r FROM:=TO] [--log-level LEVEL]]";

/// Parses the node's own arguments.
pub fn parse_app_args(args: &[String]) -> Result<AppArgs, NodeError> {
    let mut a = AppArgs::default();
    let mut it = args.iter();
    let need = |it: &mut std::slice::Iter<'_, String>, flag: &str| {
        it.next()
            .cloned()
            .ok_or_else(|| NodeError::Usage(format!("{flag} needs a value\n{USAGE}")))
    };
    while let Some(x) = it.next() {
        match x.as_str() {
            "--scene" => a.scene = Some(need(&mut it, "--scene")?),
            "--record" => a.record = Some(need(&mut it, "--record")?),
            "--run-secs" => {
                let v = need(&mut it, "--run-secs")?;
                a.run_secs =
                    Some(v.parse().map_err(|_| {
                        NodeError::Usage(format!("--run-secs: '{v}' is not a number"))
                    })?);
            }
            "--check" => a.check = true,
            "--print-params" => a.print_params = true,
            "-h" | "--help" => return Err(NodeError::Usage(USAGE.to_string())),
            other => {
                return Err(NodeError::Usage(format!(
                    "unknown argument '{other}'\n{USAGE}"
                )));
            }
        }
    }
    Ok(a)
}

/// Everything decided before joining DDS.
pub struct Config {
    /// The parsed ROS arguments.
    pub ros: RosArgs,
    /// The node's own arguments.
    pub app: AppArgs,
    /// The node name.
    pub name: NodeName,
    /// The parameters, overrides applied.
    pub table: ParamTable<NodeStore>,
    /// The scene, rebuilt with the final parameters, emitters and capacity.
    pub scene: Scene,
}

fn value_str(p: &msgs::Parameter) -> Option<String> {
    (p.value.r#type == msgs::parameter_type::STRING).then(|| p.value.string_value.clone())
}

/// Parses the command line, loads the scene and applies every override; no DDS.
pub fn configure(argv: Vec<String>) -> Result<Config, NodeError> {
    let ros = RosArgs::parse(argv, NODE_NAME)?;
    let app = parse_app_args(&ros.app_args)?;
    let name = node_name(&ros, NODE_NAME)?;
    let fqn = name.fully_qualified_name();
    let mut overrides = Vec::new();
    if let Some(s) = &app.scene {
        overrides.push(msgs::Parameter {
            name: "scene".into(),
            value: crate::ros::parameters::to_wire(&ParamValue::String(s.clone())),
        });
    }
    if let Some(r) = &app.record {
        overrides.push(msgs::Parameter {
            name: "record".into(),
            value: crate::ros::parameters::to_wire(&ParamValue::String(r.clone())),
        });
    }
    overrides.extend(ros.overrides(&fqn)?);

    // The scene first: its params block gives the fluid parameters their starting values.
    let scene_path = overrides
        .iter()
        .rev()
        .find(|p| p.name == "scene")
        .and_then(value_str)
        .unwrap_or_default();
    let scene = if scene_path.is_empty() {
        Scene::default_scene()
    } else {
        Scene::load(&scene_path)?
    };
    let (dmin, dmax) = (scene.file.domain.min, scene.file.domain.max);
    let store = NodeStore::new(
        scene.params.clone(),
        NodeSettings::default(),
        (dmin, dmax),
        scene.file.emitters.clone(),
        scene.file.sinks.clone(),
    );
    let mut table = ParamTable::new(store);
    table
        .set_atomically(&overrides, false)
        .map_err(NodeError::Override)?;

    // Rebuild with the final parameters, emitters, sinks and room for emitters.
    let store = table.store().clone();
    let mut file = scene.file.clone();
    file.emitters = store.emitters().to_vec();
    file.sinks = store.sinks().to_vec();
    let mut scene = Scene::build(file.clone(), Some(store.fluid.clone()))?;
    if file.capacity.is_none() && store.node.emitter_capacity > 0 {
        file.capacity = Some(scene.positions.len() + store.node.emitter_capacity);
        scene = Scene::build(file, Some(store.fluid.clone()))?;
    }
    let table = ParamTable::new(NodeStore::new(
        store.fluid.clone(),
        store.node.clone(),
        (dmin, dmax),
        store.emitters().to_vec(),
        store.sinks().to_vec(),
    ));
    Ok(Config {
        ros,
        app,
        name,
        table,
        scene,
    })
}

/// The start-up/changed-size warning, if the configured cloud is too big for a stock receiver.
pub fn cloud_size_warning(settings: &NodeSettings, capacity: usize) -> Option<String> {
    let points = if settings.cloud_max_points == 0 {
        capacity
    } else {
        settings.cloud_max_points.min(capacity)
    };
    let bytes = data_len(points, settings.cloud_fields.len());
    (bytes > STOCK_RECEIVER_LIMIT).then(|| {
        format!(
            "the cloud can reach {points} points x {} fields = {bytes} bytes per message, more than a stock \
             Fast DDS receiver takes (about {STOCK_RECEIVER_LIMIT} bytes with net.core.rmem_default = 212992): \
             subscribers may receive nothing. On every receiving host run `{SYSCTL_HINT}`, or lower \
             cloud_max_points, or record with the built-in recorder (record:=DIR)",
            settings.cloud_fields.len()
        )
    })
}

fn interval(rate_hz: f64) -> tokio::time::Interval {
    let mut iv = tokio::time::interval(Duration::from_secs_f64(1.0 / rate_hz.clamp(0.1, 1000.0)));
    iv.set_missed_tick_behavior(MissedTickBehavior::Skip);
    iv
}

fn stats_msg(s: &Snapshot, header: Header, frame: u64, published: usize) -> FluidStats {
    let sat32 = |x: usize| u32::try_from(x).unwrap_or(u32::MAX);
    FluidStats {
        header,
        frame,
        sim_time: s.frame.t,
        dt: s.last.dt,
        steps: s.frame.steps,
        divergence_iterations: s.last.divergence_iterations,
        density_iterations: s.last.density_iterations,
        density_error: s.last.density_error_pct as f32,
        particle_count: sat32(s.frame.n),
        capacity: sat32(s.capacity),
        published_points: sat32(published),
        step_time_ms: s.last.wall_ms as f32,
        time_scale: s.time_scale as f32,
        realtime_factor: s.realtime_factor as f32,
        keeping_up: s.keeping_up,
        paused: s.paused,
        emitted: s.emitted,
        sunk: s.sunk,
        viscosity: s.viscosity,
        solver: s.solver.clone(),
        backend: s.backend.to_string(),
    }
}

fn diagnostics(s: &Snapshot, stamp: Time, node: &str) -> DiagnosticArray {
    let (level, message) = if let Some(f) = &s.failure {
        (DiagnosticStatus::ERROR, f.clone())
    } else if s.paused {
        (DiagnosticStatus::OK, "paused".to_string())
    } else if !s.keeping_up {
        (
            DiagnosticStatus::WARN,
            format!(
                "behind real time: {:.3}x achieved of {:.3}x requested",
                s.realtime_factor, s.time_scale
            ),
        )
    } else {
        (
            DiagnosticStatus::OK,
            format!("running at {:.3}x real time", s.realtime_factor),
        )
    };
    let kv = |k: &str, v: String| KeyValue {
        key: k.to_string(),
        value: v,
    };
    DiagnosticArray {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level,
            name: format!("{}: solver", node.trim_start_matches('/')),
            message,
            hardware_id: s.backend.to_string(),
            values: vec![
                kv("sim_time_s", format!("{:.6}", s.frame.t)),
                kv("steps", s.frame.steps.to_string()),
                kv("particles", s.frame.n.to_string()),
                kv("capacity", s.capacity.to_string()),
                kv("step_time_ms", format!("{:.3}", s.last.wall_ms)),
                kv("dt_s", format!("{:.3e}", s.last.dt)),
                kv("realtime_factor", format!("{:.4}", s.realtime_factor)),
                kv("time_scale", format!("{}", s.time_scale)),
                kv(
                    "density_error_pct",
                    format!("{:.4}", s.last.density_error_pct),
                ),
                kv("solver", s.solver.clone()),
            ],
        }],
    }
}

/// Runs the node until SIGINT/SIGTERM (or `--run-secs`).
pub async fn run(cfg: Config) -> Result<(), NodeError> {
    let Config {
        ros,
        app,
        name,
        table,
        scene,
    } = cfg;
    let settings = table.store().node.clone();
    let fqn = name.fully_qualified_name();
    let ns = name.namespace().to_string();
    if let Some(w) = cloud_size_warning(&settings, scene.capacity) {
        log::warn!("{w}");
    }

    // The solver thread.
    let threads = if settings.solver_threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get().saturating_sub(1).max(1))
    } else {
        settings.solver_threads
    };
    let scene_name = scene.file.name.clone();
    let (n0, cap) = (scene.positions.len(), scene.capacity);
    let choice: crate::choice::BackendChoice =
        settings.backend.parse().map_err(NodeError::Override)?;
    let sim = Simulation::try_with_backend(scene, |s, p| crate::choice::make_backend(choice, s, p))
        .map_err(|e| NodeError::Backend(e.to_string()))?;
    log::info!(
        "backend {}: {}",
        settings.backend,
        sim.backend_description()
    );
    let solver = SolverThread::spawn(
        sim,
        Pacing {
            rate_hz: settings.publish_rate,
        },
        threads,
    )?;

    // DDS.
    let domain = domain_id_from_env()?;
    let range = DiscoveryRange::from_env();
    let context = make_context(domain, range.loopback_only())?;
    let mut node = context
        .new_node(
            name.clone(),
            NodeOptions::new()
                .enable_rosout(true)
                .start_parameter_services(false),
        )
        .map_err(dds("node"))?;
    crate::ros::logging::attach(node.logging_handle(), logger_name(&name));

    let cloud_qos = {
        let q = QosProfile::publisher_default()
            .durability(Durability::Volatile)
            .history(History::KeepLast {
                depth: settings.qos_depth.clamp(1, 1000),
            });
        if settings.best_effort {
            q.reliability_best_effort()
        } else {
            q.reliability_reliable(WhenFull::DEFAULT)
        }
    };
    // Resolved here, absolute: ros2-client 0.12.1 resolves a relative name under the root
    // namespace to `//name`, which no ROS peer matches.
    let cloud_name = crate::ros::args::resolve(ros.remap("fluid/particles", &ns), &ns);
    let stats_name = crate::ros::args::resolve(ros.remap("fluid/stats", &ns), &ns);
    let cloud_topic = node
        .create_topic(
            &topic_name(&cloud_name)?,
            MessageTypeName::new("sensor_msgs", "PointCloud2"),
            &cloud_qos,
        )
        .map_err(dds("cloud topic"))?;
    let cloud_pub = node
        .create_publisher::<PointCloud2>(&cloud_topic, None)
        .map_err(dds("cloud publisher"))?;
    let stats_qos = QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    let stats_topic = node
        .create_topic(
            &topic_name(&stats_name)?,
            MessageTypeName::new("sph_fluid_msgs", "FluidStats"),
            &stats_qos,
        )
        .map_err(dds("stats topic"))?;
    let stats_pub = node
        .create_publisher::<FluidStats>(&stats_topic, None)
        .map_err(dds("stats publisher"))?;
    let diag_name = crate::ros::args::resolve(ros.remap("/diagnostics", &ns), &ns);
    let diag_topic = node
        .create_topic(
            &topic_name(&diag_name)?,
            MessageTypeName::new("diagnostic_msgs", "DiagnosticArray"),
            &stats_qos,
        )
        .map_err(dds("diagnostics topic"))?;
    let diag_pub = node
        .create_publisher::<DiagnosticArray>(&diag_topic, None)
        .map_err(dds("diagnostics publisher"))?;
    let clock_pub = if settings.publish_clock {
        let q = QosProfile::publisher_default().history(History::KeepLast { depth: 1 });
        let t = node
            .create_topic(
                &topic_name("/clock")?,
                MessageTypeName::new("rosgraph_msgs", "Clock"),
                &q,
            )
            .map_err(dds("/clock topic"))?;
        Some(
            node.create_publisher::<msgs::Clock>(&t, None)
                .map_err(dds("/clock publisher"))?,
        )
    } else {
        None
    };

    let clock = NodeClock::default();
    clock.set_use_sim_time(settings.use_sim_time);
    let clock_task = if settings.publish_clock {
        None
    } else {
        Some(clock.subscribe(&mut node)?)
    };

    // Parameters: effects go to the solver thread (between steps) and to this loop.
    let (node_tx, mut node_rx) = tokio::sync::mpsc::unbounded_channel::<(String, ParamValue)>();
    let to_solver = solver.commands.clone();
    let (param_server, params) = ParameterServer::new(
        &mut node,
        &context.get_parameter_events_topic(),
        table,
        ParameterServerOptions {
            clock: {
                let c = clock.clone();
                Arc::new(move || c.now())
            },
            on_applied: Box::new(move |effects: &[Effect]| {
                for e in effects {
                    if let Effect::Node(n, v) = e {
                        log::info!("parameter {n} = {v}");
                        let _ = node_tx.send((n.clone(), v.clone()));
                    }
                }
                // The solver thread only stops at shutdown; a closed channel then is harmless.
                let _ = to_solver.send(Command::Apply(effects.to_vec()));
            }),
        },
    )?;
    let control = ControlServices::new(&mut node, solver.commands.clone(), params.clone())?;

    let spinner = node.spinner().map_err(dds("spinner"))?;
    tokio::spawn(async move {
        if let Err(e) = spinner.spin().await {
            log::error!("spinner stopped: {e:?}");
        }
    });
    tokio::spawn(param_server.serve());
    tokio::spawn(control.serve());
    if let Some(task) = clock_task {
        tokio::spawn(task);
    }

    let mut recorder = if settings.record.is_empty() {
        None
    } else {
        let r = Recorder::create(
            std::path::Path::new(&settings.record),
            &cloud_name,
            &stats_name,
            !settings.best_effort,
            settings.qos_depth,
        )?;
        log::info!(
            "recording {cloud_name} and {stats_name} to {}",
            settings.record
        );
        Some(r)
    };

    log::info!(
        "{fqn} up: scene '{scene_name}' ({n0} particles, capacity {cap}), {threads} solver thread(s), \
         clouds on {} at {} Hz (at most {} points of {:?}), stats on {}, domain {domain}{}",
        cloud_name,
        settings.publish_rate,
        settings.cloud_max_points,
        settings.cloud_fields,
        stats_name,
        if range.loopback_only() {
            ", loopback only"
        } else {
            ""
        }
    );
    log::debug!("debug logging enabled");

    // The timer loop.
    let mut snapshots = solver.snapshots.clone();
    let mut tick = interval(settings.publish_rate);
    let mut diag_tick = interval(1.0);
    let mut sigterm = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())?;
    let end = app
        .run_secs
        .map(|s| tokio::time::Instant::now() + Duration::from_secs_f64(s));
    let mut frame: u64 = 0;
    let started = std::time::Instant::now();
    let mut buf = Vec::new();
    let mut fields =
        parse_fields(&settings.cloud_fields).map_err(|e| NodeError::Override(e.to_string()))?;
    let mut warned_size = cloud_size_warning(&settings, cap).is_some();
    loop {
        tokio::select! {
            _ = tick.tick() => {
                let snap = snapshots.borrow_and_update().clone();
                let (frame_id, max_points) = params.with_store(|s| (s.node.frame_id.clone(), s.node.cloud_max_points));
                let sim_stamp = Time::from_nanos((snap.frame.t * 1e9) as i64);
                if settings.publish_clock {
                    clock.update(sim_stamp);
                }
                let stamp = clock.now();
                let header = Header { stamp, frame_id };
                frame += 1;
                match build_cloud(header.clone(), &snap.frame, &fields, max_points, std::mem::take(&mut buf)) {
                    Ok(cloud) => {
                        let published = cloud.width as usize;
                        let stats = stats_msg(&snap, header, frame, published);
                        if let Some(r) = recorder.as_mut() {
                            let ns = time_ns(system_time());
                            if let Err(e) = r.cloud(ns, &cloud).and_then(|()| r.stats(ns, &stats)) {
                                log::error!("{e}; recording stopped");
                                recorder = None;
                            }
                        }
                        if let Err(e) = cloud_pub.publish(cloud) {
                            log::warn!("cloud publish: {e:?}");
                        }
                        if let Err(e) = stats_pub.publish(stats) {
                            log::warn!("stats publish: {e:?}");
                        }
                    }
                    Err(e) => log::error!("cloud: {e}"),
                }
                if let Some(cp) = &clock_pub
                    && let Err(e) = cp.publish(msgs::Clock { clock: sim_stamp })
                {
                    log::warn!("clock publish: {e:?}");
                }
            }
            _ = diag_tick.tick() => {
                let snap = snapshots.borrow().clone();
                if let Err(e) = diag_pub.publish(diagnostics(&snap, clock.now(), &fqn)) {
                    log::warn!("diagnostics publish: {e:?}");
                }
            }
            Some((name, value)) = node_rx.recv() => {
                match (name.as_str(), &value) {
                    ("publish_rate", ParamValue::Double(r)) => tick = interval(*r),
                    ("use_sim_time", ParamValue::Bool(b)) => clock.set_use_sim_time(*b),
                    ("cloud_fields", ParamValue::StringArray(f)) => match parse_fields(f) {
                        Ok(f) => fields = f,
                        Err(e) => log::error!("cloud_fields: {e}"),
                    },
                    _ => {}
                }
                if matches!(name.as_str(), "cloud_fields" | "cloud_max_points") {
                    let now = params.with_store(|s| s.node.clone());
                    match cloud_size_warning(&now, cap) {
                        Some(w) if !warned_size => { log::warn!("{w}"); warned_size = true; }
                        Some(_) => {}
                        None => warned_size = false,
                    }
                }
            }
            _ = tokio::signal::ctrl_c() => break,
            _ = sigterm.recv() => break,
            _ = async { match end { Some(e) => tokio::time::sleep_until(e).await, None => std::future::pending().await } } => break,
        }
    }
    let snap = snapshots.borrow().clone();
    // The factor is over the span the simulated time belongs to: since the start of the solver
    // loop or the last reset, as of the latest snapshot (paused time counts as wall time).
    let wall = snap.wall_s.max(1e-9);
    log::info!(
        "{fqn} shutting down after {frame} frames in {:.2} s: by the latest frame, {:.4} s \
         simulated in {wall:.2} s since the start or the last reset, {:.4}x real time, {} steps, \
         {} particles, last step {:.2} ms on {}",
        started.elapsed().as_secs_f64(),
        snap.last.t,
        snap.last.t / wall,
        snap.last.steps,
        snap.last.particles,
        snap.last.wall_ms,
        snap.backend
    );
    if let Some(r) = recorder {
        match r.finish() {
            Ok(n) => log::info!("recorded {n} messages to {}", settings.record),
            Err(e) => log::error!("{e}"),
        }
    }
    solver.stop();
    // Give /rosout a moment to flush before the participant goes.
    tokio::time::sleep(Duration::from_millis(200)).await;
    Ok(())
}
