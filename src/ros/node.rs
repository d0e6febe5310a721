//! The node: brings up the solver thread, joins DDS, serves the parameters and the control
//! services, and runs the publishing loop until shutdown.
//!
//! Owns: the order of start-up and shutdown, and the publishing loop (`Frames`).
//! Reads: the [`Config`], solver snapshots, the typed [`NodeSettings`] of every accepted change
//! (a watch channel). Writes: DDS (through [`Publishers`]), the recorder.
//!
//! Modules beside it: [`config`](crate::ros::config) (everything before DDS),
//! [`discovery`](crate::ros::discovery) (domain, range, names), [`clock`](crate::ros::clock),
//! [`publishers`](crate::ros::publishers).

use std::sync::Arc;
use std::time::Duration;

use ros2_client::{Context, Node, NodeOptions};
use tokio::sync::watch;
use tokio::time::MissedTickBehavior;

use crate::ros::args::ArgsError;
use crate::ros::cloud_sender;
use crate::ros::lifecycle::LifecycleServer;
use crate::ros::msgs::{self, Header, Time};
use crate::ros::parameters::{ParameterServer, ParameterServerOptions, SetupError};
use crate::ros::point_cloud::{CloudField, build_cloud, tiles, voxel_cloud};
use crate::ros::publishers::{
    CloudReport, Publishers, diagnostics, fill_levels_msg, stats_msg, wrench_msgs,
};
use crate::ros::record::Recorder;
use crate::ros::services::ControlServices;
use crate::ros::solver_thread::{Command, Snapshot, SolverThread};
use crate::ros::store::{Effect, NODE_PARAMS, NodeSettings};
use crate::solver::Simulation;

pub use crate::ros::clock::{NodeClock, system_time};
pub use crate::ros::config::{
    AppArgs, Config, STOCK_RECEIVER_LIMIT, SYSCTL_HINT, USAGE, cloud_size_warning, configure, help,
    parse_app_args,
};
pub use crate::ros::discovery::{
    DiscoveryRange, domain_id_from_env, logger_name, make_context, node_name,
};

/// The node's default name.
pub const NODE_NAME: &str = "sph_fluid";

/// Why the node could not start or run.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// Command line.
    #[error(transparent)]
    Args(#[from] ArgsError),
    /// A node-specific command-line argument.
    #[error("{0}")]
    Usage(String),
    /// `--help`: the text to print (not an error).
    #[error("{0}")]
    Help(String),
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

pub(crate) fn dds<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> NodeError + '_ {
    move |e| NodeError::Dds(format!("{what}: {e:?}"))
}

fn interval(rate_hz: f64) -> tokio::time::Interval {
    let mut iv = tokio::time::interval(Duration::from_secs_f64(1.0 / rate_hz.clamp(0.1, 1000.0)));
    iv.set_missed_tick_behavior(MissedTickBehavior::Skip);
    iv
}

/// The simulation on its backend, on its own thread.
fn start_solver(
    cfg_scene: crate::scene::Scene,
    choice: crate::choice::BackendChoice,
    s: &NodeSettings,
    paused: bool,
) -> Result<SolverThread, NodeError> {
    let sim = Simulation::try_with_backend(cfg_scene, |sc, p| {
        crate::choice::make_backend(choice, sc, p)
    })
    .map_err(|e| NodeError::Backend(e.to_string()))?;
    log::info!("backend {}: {}", s.backend, sim.backend_description());
    Ok(SolverThread::spawn(sim, s, paused)?)
}

/// The DDS context and the node (its parameter services are ours: [`serve_parameters`]).
fn join_dds(cfg: &Config) -> Result<(Context, Node), NodeError> {
    let range = DiscoveryRange::from_env();
    let context = make_context(domain_id_from_env()?, range.loopback_only())?;
    let node = context
        .new_node(
            cfg.name.clone(),
            NodeOptions::new()
                .enable_rosout(true)
                .start_parameter_services(false),
        )
        .map_err(dds("node"))?;
    crate::ros::logging::attach(node.logging_handle(), logger_name(&cfg.name));
    Ok((context, node))
}

/// Serves the parameters (and reset, pause, emitters). Accepted effects go to the solver thread
/// (between steps); the typed settings also to the returned watch, for the publishing loop.
/// `active` is false while a managed node is not active.
fn serve_parameters(
    node: &mut Node,
    context: &Context,
    cfg: Config,
    clock: &NodeClock,
    solver: &mut SolverThread,
    active: watch::Receiver<bool>,
) -> Result<watch::Receiver<NodeSettings>, NodeError> {
    let (settings_tx, settings_rx) = watch::channel(cfg.table.store().node.clone());
    let to_solver = solver.commands.clone();
    let stamp = clock.clone();
    let (param_server, params) = ParameterServer::new(
        node,
        &context.get_parameter_events_topic(),
        cfg.table,
        ParameterServerOptions {
            clock: Arc::new(move || stamp.now()),
            on_applied: Box::new(move |effects: &[Effect]| {
                for e in effects {
                    if let Effect::Node(s) = e {
                        settings_tx.send_replace(s.clone());
                    }
                }
                // The solver thread only stops at shutdown; a closed channel then is harmless.
                let _ = to_solver.send(Command::Apply(effects.to_vec()));
            }),
        },
    )?;
    if let Some(mut reverts) = solver.reverts.take() {
        // what the solver took back becomes the parameters' value again (and an event)
        let store = params.clone();
        tokio::spawn(async move {
            while let Some(p) = reverts.recv().await {
                store.update(|s| s.revert_fluid(p));
            }
        });
    }
    let control = ControlServices::new(node, solver.commands.clone(), params, active)?;
    tokio::spawn(param_server.serve());
    tokio::spawn(control.serve());
    Ok(settings_rx)
}

/// The publishing loop's state: what one tick publishes and how it is configured.
struct Frames {
    pubs: Publishers,
    recorder: Option<Recorder>,
    clock: NodeClock,
    settings: NodeSettings,
    fields: Vec<CloudField>,
    frame: u64,
    buf: Vec<u8>,
    capacity: usize,
    warned_size: bool,
    /// False while a managed node is not active: nothing is published then.
    active: watch::Receiver<bool>,
    /// The scene's regions (`fluid/fill_levels`), the particle spacing (m) and the domain
    /// (min, max; the voxel lattice starts at its lower corner).
    regions: Vec<crate::regions::Region>,
    /// The scene's obstacles (`fluid/bodies/<name>/wrench`).
    obstacles: Vec<crate::scene::Obstacle>,
    dp: f64,
    domain: ([f64; 3], [f64; 3]),
    /// The cloud's part of `/diagnostics` (the last frame's size, the sender's counts).
    cloud_report: CloudReport,
}

impl Frames {
    /// One tick: the cloud, the stats (both recorded too) and `/clock`, while active.
    fn publish(&mut self, snap: &Snapshot) {
        if !*self.active.borrow() {
            return;
        }
        let sim_stamp = Time::from_nanos((snap.frame.t * 1e9) as i64);
        if self.settings.publish_clock {
            self.clock.update(sim_stamp);
        }
        let header = Header {
            stamp: self.clock.now(),
            frame_id: self.settings.frame_id.clone(),
        };
        self.frame += 1;
        let max_points = self.settings.cloud_max_points;
        let buf = std::mem::take(&mut self.buf);
        let surface = self.settings.surface_cloud();
        match build_cloud(
            header.clone(),
            &snap.frame,
            &self.fields,
            max_points,
            surface,
            buf,
        ) {
            Ok(cloud) => {
                let stats = stats_msg(snap, header.clone(), self.frame, cloud.width as usize);
                self.record(&cloud, &stats);
                self.cloud_report.points = cloud.width as usize;
                let t = tiles(cloud, self.settings.cloud_tile_bytes);
                self.cloud_report.messages = t.len();
                let window = cloud_sender::window(t.len(), self.settings.publish_rate);
                self.pubs.cloud.send(t, window);
                if let Err(e) = self.pubs.stats.publish(stats) {
                    log::warn!("stats publish: {e}");
                }
                self.publish_maps(snap, header);
            }
            Err(e) => log::error!("cloud: {e}"),
        }
        if let Some(cp) = &self.pubs.clock
            && let Err(e) = cp.publish(msgs::Clock { clock: sim_stamp })
        {
            log::warn!("clock publish: {e}");
        }
    }

    /// What planners and controllers read, with the cloud's header: the regions' fill levels
    /// (when the scene has regions), the voxels (while `voxel_size` > 0) and the obstacles'
    /// wrenches.
    fn publish_maps(&self, snap: &Snapshot, header: Header) {
        for (p, m) in self
            .pubs
            .wrenches
            .iter()
            .zip(wrench_msgs(snap, &header, &self.obstacles))
        {
            if let Err(e) = p.publish(m) {
                log::warn!("wrench publish: {e}");
            }
        }
        if let Some(p) = &self.pubs.fill_levels {
            let m = fill_levels_msg(snap, header.clone(), &self.regions, self.dp);
            if let Err(e) = p.publish(m) {
                log::warn!("fill_levels publish: {e}");
            }
        }
        if self.settings.voxel_size > 0.0 {
            let f = &snap.frame;
            let edge = self.settings.voxel_size;
            let v = crate::regions::voxels(&f.pos, f.n, self.dp, self.domain, edge);
            match voxel_cloud(header, &v) {
                Ok(c) => {
                    if let Err(e) = self.pubs.voxels.publish(c) {
                        log::warn!("voxels publish: {e}");
                    }
                }
                Err(e) => log::error!("voxels: {e}"),
            }
        }
    }

    fn record(&mut self, cloud: &msgs::PointCloud2, stats: &msgs::FluidStats) {
        if let Some(r) = self.recorder.as_mut() {
            let ns = crate::ros::clock::time_ns(system_time());
            if let Err(e) = r.cloud(ns, cloud).and_then(|()| r.stats(ns, stats)) {
                log::error!("{e}; recording stopped");
                self.recorder = None;
            }
        }
    }

    /// Takes accepted settings; returns whether the publish rate changed.
    fn update(&mut self, next: NodeSettings) -> bool {
        for spec in NODE_PARAMS {
            if let Some(v) = next
                .get(spec.name)
                .filter(|v| self.settings.get(spec.name).as_ref() != Some(v))
            {
                log::info!("parameter {} = {v}", spec.name);
            }
        }
        self.clock.set_use_sim_time(next.use_sim_time);
        match next.fields() {
            Ok(f) => self.fields = f,
            Err(e) => log::error!("cloud_fields: {e}"),
        }
        match cloud_size_warning(&next, self.capacity) {
            Some(w) if !self.warned_size => {
                log::warn!("{w}");
                self.warned_size = true;
            }
            Some(_) => {}
            None => self.warned_size = false,
        }
        let rate_changed = next.publish_rate != self.settings.publish_rate;
        self.settings = next;
        rate_changed
    }
}

/// The recorder of `record:=DIR`, if set.
fn recorder(s: &NodeSettings, pubs: &Publishers) -> Result<Option<Recorder>, NodeError> {
    if s.record.is_empty() {
        return Ok(None);
    }
    let (cloud, stats) = (&pubs.cloud_name, &pubs.stats_name);
    let r = Recorder::create(
        std::path::Path::new(&s.record),
        cloud,
        stats,
        !s.best_effort(),
        s.qos_depth,
    )?;
    log::info!("recording {cloud} and {stats} to {}", s.record);
    Ok(Some(r))
}

/// SIGINT and SIGTERM, each handled from the start of [`run`] to its end: one handler each,
/// installed once, so a signal that comes while the loop is busy is kept, not lost.
struct Signals {
    interrupt: tokio::signal::unix::Signal,
    terminate: tokio::signal::unix::Signal,
}

impl Signals {
    fn install() -> std::io::Result<Signals> {
        use tokio::signal::unix::{SignalKind, signal};
        Ok(Signals {
            interrupt: signal(SignalKind::interrupt())?,
            terminate: signal(SignalKind::terminate())?,
        })
    }
}

/// Runs the node until SIGINT/SIGTERM (or `--run-secs`).
pub async fn run(mut cfg: Config) -> Result<(), NodeError> {
    let mut signals = Signals::install()?;
    let settings = cfg.table.store().node.clone();
    let choice: crate::choice::BackendChoice =
        settings.backend.parse().map_err(NodeError::Override)?;
    if cfg.fit_to_backend(choice)? {
        log::info!(
            "no GPU: the embedded default scene runs at particle_spacing {} m ({} particles) on \
             the CPU backend, so that it moves within a minute; -p particle_spacing:=0.01 runs it \
             at full size",
            crate::ros::config::CPU_DEFAULT_SPACING,
            cfg.scene.positions.len()
        );
    }
    let fqn = cfg.name.fully_qualified_name();
    let ns = cfg.name.namespace().to_string();
    let (capacity, run_secs) = (cfg.scene.capacity, cfg.app.run_secs);
    let warned_size = cloud_size_warning(&settings, capacity);
    if let Some(w) = &warned_size {
        log::warn!("{w}");
    }
    let up = format!(
        "scene '{}' ({} particles, capacity {capacity}), {} solver thread(s)",
        cfg.scene.file.name,
        cfg.scene.positions.len(),
        settings.threads()
    );
    let lifecycle = cfg.app.lifecycle;
    let mut solver = start_solver(cfg.scene.clone(), choice, &settings, lifecycle)?;
    let (context, mut node) = join_dds(&cfg)?;
    let regions = cfg.scene.file.regions.clone();
    let dp = cfg.scene.params.particle_spacing;
    let domain = (cfg.scene.file.domain.min, cfg.scene.file.domain.max);
    let obstacles = cfg.scene.file.obstacles.clone();
    let bodies: Vec<String> = (obstacles.iter().enumerate())
        .map(|(i, o)| o.name(i))
        .collect();
    let outputs = (!regions.is_empty(), &bodies[..], capacity);
    let pubs = Publishers::create((&context, &mut node), &cfg.ros, &ns, &settings, outputs)?;
    let clock = NodeClock::default();
    clock.set_use_sim_time(settings.use_sim_time);
    if !settings.publish_clock {
        tokio::spawn(clock.subscribe(&mut node)?);
    }
    let (active_tx, active) = watch::channel(!lifecycle);
    if lifecycle {
        let server = LifecycleServer::new(&mut node, solver.commands.clone(), active_tx)?;
        tokio::spawn(server.serve());
    }
    let settings_rx = serve_parameters(
        &mut node,
        &context,
        cfg,
        &clock,
        &mut solver,
        active.clone(),
    )?;
    let recorder = recorder(&settings, &pubs)?;
    log::info!(
        "{fqn} up{}: {up}, clouds on {} at {} Hz (at most {} points of {:?}), stats on {}, domain {}{}",
        if lifecycle {
            " as a managed node, unconfigured (configure and activate it to run)"
        } else {
            ""
        },
        pubs.cloud_name,
        settings.publish_rate,
        settings.cloud_max_points,
        settings.cloud_fields,
        pubs.stats_name,
        domain_id_from_env()?,
        if DiscoveryRange::from_env().loopback_only() {
            ", loopback only"
        } else {
            ""
        }
    );
    log::debug!("debug logging enabled");
    let fields = settings
        .fields()
        .map_err(|e| NodeError::Override(e.to_string()))?;
    // Making the spinner announces the node in the graph (ros2-client holds its entity info back
    // until then). It is kept, not spun: its loop serves ros2-client's own parameter services
    // (off: ours serve them), tracks remote endpoints for ros2-client's clients and waits (the
    // node has neither) and reads /clock for ros2-client's clock (ours is NodeClock), and for
    // that it would open a /clock reader of type builtin_interfaces/msg/Time outside any node,
    // so `ros2 topic list -t` showed /clock with two types. Nothing after it returns early, so
    // the node is dropped before it (below).
    let spinner = node.spinner().map_err(dds("spinner"))?;
    let mut frames = Frames {
        pubs,
        recorder,
        clock,
        settings,
        fields,
        frame: 0,
        buf: Vec::new(),
        capacity,
        warned_size: warned_size.is_some(),
        active,
        regions,
        obstacles,
        dp,
        domain,
        cloud_report: CloudReport::default(),
    };
    let snapshots = solver.snapshots.clone();
    let started = std::time::Instant::now();
    let outcome = publish_until_shutdown(
        &mut frames,
        &mut signals,
        snapshots.clone(),
        settings_rx,
        run_secs,
        &fqn,
    )
    .await;
    log_shutdown(&fqn, &snapshots.borrow(), frames.frame, started);
    if let Some(r) = frames.recorder.take() {
        match r.finish() {
            Ok(n) => log::info!("recorded {n} messages to {}", frames.settings.record),
            Err(e) => log::error!("{e}"),
        }
    }
    solver.stop(Duration::from_millis(300));
    // Give /rosout a moment to flush before the participant goes.
    tokio::time::sleep(Duration::from_millis(200)).await;
    // The node before its spinner: dropping the node tells the spinner to stop, through a
    // channel the spinner holds.
    drop(node);
    drop(spinner);
    outcome
}

/// The timer loop: a frame at the publish rate, diagnostics at 1 Hz, new settings as they come,
/// until a signal or `--run-secs`.
async fn publish_until_shutdown(
    frames: &mut Frames,
    signals: &mut Signals,
    mut snapshots: watch::Receiver<Arc<Snapshot>>,
    mut settings: watch::Receiver<NodeSettings>,
    run_secs: Option<f64>,
    fqn: &str,
) -> Result<(), NodeError> {
    let mut tick = interval(frames.settings.publish_rate);
    let mut diag_tick = interval(1.0);
    let mut status_tick = interval(1.0 / STATUS_PERIOD_S);
    status_tick.reset(); // the first line after a period, not at start-up
    let end = run_secs.map(|s| tokio::time::Instant::now() + Duration::from_secs_f64(s));
    let until_end = async {
        match end {
            Some(e) => tokio::time::sleep_until(e).await,
            None => std::future::pending().await,
        }
    };
    tokio::pin!(until_end);
    loop {
        tokio::select! {
            _ = tick.tick() => {
                let snap = snapshots.borrow_and_update().clone();
                frames.publish(&snap);
            }
            _ = diag_tick.tick() => {
                let snap = snapshots.borrow().clone();
                frames.cloud_report.before = frames.cloud_report.now;
                frames.cloud_report.now = frames.pubs.cloud.counts();
                let d = diagnostics(&snap, &frames.cloud_report, frames.clock.now(), fqn);
                if let Err(e) = frames.pubs.diagnostics.publish(d) {
                    log::warn!("diagnostics publish: {e}");
                }
            }
            _ = status_tick.tick() => log::info!("{}", status_line(&snapshots.borrow())),
            Ok(()) = settings.changed() => {
                let next = settings.borrow_and_update().clone();
                if frames.update(next) {
                    tick = interval(frames.settings.publish_rate);
                }
            }
            _ = signals.interrupt.recv() => return Ok(()),
            _ = signals.terminate.recv() => return Ok(()),
            _ = &mut until_end => return Ok(()),
        }
    }
}

/// Seconds between the console status lines (info level: `--log-level warn` silences them).
pub const STATUS_PERIOD_S: f64 = 5.0;

/// One status line: simulated time, real-time factor, step time, particles, backend, and what
/// is wrong if anything is.
pub fn status_line(s: &Snapshot) -> String {
    let state = if let Some(f) = &s.failure {
        format!(", stopped: {f}")
    } else if s.paused {
        ", paused".to_string()
    } else if !s.keeping_up {
        format!(", behind the requested {:.3}x", s.time_scale)
    } else {
        String::new()
    };
    format!(
        "t = {:.3} s simulated, {:.4}x real time, {} steps, last step {:.1} ms, {} particles on {}{state}",
        s.last.t, s.realtime_factor, s.last.steps, s.last.wall_ms, s.frame.n, s.backend
    )
}

fn log_shutdown(fqn: &str, snap: &Snapshot, frame: u64, started: std::time::Instant) {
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
}
