//! Everything the node serves as parameters: the core's [`FluidParams`], the node's own settings
//! ([`NODE_PARAMS`]) and the emitters and sinks (`emitters`, `emitters.<name>.*`, `sinks`,
//! `sinks.<name>.*`, the nav2 plugin-list pattern).
//!
//! Owns: [`NodeStore`], the all-or-nothing application of a batch across the three parts, and
//! the translation of an accepted batch into [`Effect`]s for the solver thread and the node.
//! Reads: the scene (domain, initial emitters and sinks). Writes: only its own values.

use std::collections::BTreeMap;

use crate::emit::{EmitterDef, SinkDef};
use crate::params::{FLUID_PARAMS, FluidParams, ParamKind, ParamRange, ParamSpec, ParamValue};
use crate::ros::msgs;
use crate::ros::parameters::{Decl, Outcome, ParamStore};
use crate::ros::point_cloud::CLOUD_FIELDS;

/// QoS reliability choices of the cloud publisher.
pub const RELIABILITY: &[&str] = &["reliable", "best_effort"];

/// Step backends the node can run on (`crate::choice::BackendChoice`).
pub const BACKENDS: &[&str] = &["auto", "gpu", "cpu"];

/// The node's own parameters (publishing, clock, recording, threads). Defaults as text; the typed
/// defaults are in [`NodeStore::new`].
pub static NODE_PARAMS: &[ParamSpec] = &[
    ParamSpec {
        name: "scene",
        kind: ParamKind::String,
        unit: "",
        description: "Scene file (YAML) to simulate; empty = the embedded default dam break",
        range: ParamRange::None,
        runtime: false,
        default: "",
    },
    ParamSpec {
        name: "publish_rate",
        kind: ParamKind::Double,
        unit: "Hz",
        description: "Rate of the fluid/particles PointCloud2 and fluid/stats timer",
        range: ParamRange::Float {
            min: 0.1,
            max: 120.0,
        },
        runtime: true,
        default: "30.0",
    },
    ParamSpec {
        name: "cloud_fields",
        kind: ParamKind::StringArray,
        unit: "",
        description: "Float32 fields of the published cloud, in order",
        range: ParamRange::Choices(CLOUD_FIELDS),
        runtime: true,
        default: "[x, y, z, speed]",
    },
    ParamSpec {
        name: "cloud_max_points",
        kind: ParamKind::Integer,
        unit: "1",
        description: "Most points per published cloud (decimated by particle id); 0 = every particle. \
                      The default keeps a stock Fast DDS receiver (rmem_default 212992) working",
        range: ParamRange::Int {
            min: 0,
            max: 100_000_000,
        },
        runtime: true,
        default: "4000",
    },
    ParamSpec {
        name: "frame_id",
        kind: ParamKind::String,
        unit: "",
        description: "frame_id of the published cloud and stats",
        range: ParamRange::None,
        runtime: true,
        default: "world",
    },
    ParamSpec {
        name: "qos.reliability",
        kind: ParamKind::String,
        unit: "",
        description: "Reliability of the fluid/particles publisher (best_effort never stalls after a drop)",
        range: ParamRange::Choices(RELIABILITY),
        runtime: false,
        default: "reliable",
    },
    ParamSpec {
        name: "qos.depth",
        kind: ParamKind::Integer,
        unit: "1",
        description: "History depth (keep-last) of the fluid/particles publisher",
        range: ParamRange::Int { min: 1, max: 1000 },
        runtime: false,
        default: "5",
    },
    ParamSpec {
        name: "use_sim_time",
        kind: ParamKind::Bool,
        unit: "",
        description: "Stamp with simulated time (the node's own with publish_clock, else /clock) instead of the system clock",
        range: ParamRange::None,
        runtime: true,
        default: "false",
    },
    ParamSpec {
        name: "publish_clock",
        kind: ParamKind::Bool,
        unit: "",
        description: "Publish the simulated time on /clock (rosgraph_msgs/Clock) with every frame",
        range: ParamRange::None,
        runtime: false,
        default: "false",
    },
    ParamSpec {
        name: "record",
        kind: ParamKind::String,
        unit: "",
        description: "Record every published cloud and stats message to this rosbag2 (MCAP) directory; empty = off",
        range: ParamRange::None,
        runtime: false,
        default: "",
    },
    ParamSpec {
        name: "backend",
        kind: ParamKind::String,
        unit: "",
        description: "What runs the steps: auto = the GPU (wgpu) when there is a real one, else the CPU \
                      (faster than a CPU-emulated Vulkan); gpu = wgpu on any adapter, or fail at start-up; \
                      cpu = the CPU reference",
        range: ParamRange::Choices(BACKENDS),
        runtime: false,
        default: "auto",
    },
    ParamSpec {
        name: "solver_threads",
        kind: ParamKind::Integer,
        unit: "1",
        description: "Worker threads of the CPU solver; 0 = all cores but one (the ROS side keeps one)",
        range: ParamRange::Int { min: 0, max: 256 },
        runtime: false,
        default: "0",
    },
    ParamSpec {
        name: "emitter_capacity",
        kind: ParamKind::Integer,
        unit: "1",
        description: "Particle slots kept free for emitters added at run time, when the scene sets no capacity",
        range: ParamRange::Int {
            min: 0,
            max: 50_000_000,
        },
        runtime: false,
        default: "50000",
    },
];

/// The node settings the publisher reads each tick.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeSettings {
    /// `scene`
    pub scene: String,
    /// `publish_rate` (Hz)
    pub publish_rate: f64,
    /// `cloud_fields`
    pub cloud_fields: Vec<String>,
    /// `cloud_max_points` (0 = no cap)
    pub cloud_max_points: usize,
    /// `frame_id`
    pub frame_id: String,
    /// `qos.reliability` is "best_effort"
    pub best_effort: bool,
    /// `qos.depth`
    pub qos_depth: usize,
    /// `use_sim_time`
    pub use_sim_time: bool,
    /// `publish_clock`
    pub publish_clock: bool,
    /// `record`
    pub record: String,
    /// `backend` (auto, gpu or cpu)
    pub backend: String,
    /// `solver_threads`
    pub solver_threads: usize,
    /// `emitter_capacity`
    pub emitter_capacity: usize,
}

impl Default for NodeSettings {
    fn default() -> Self {
        NodeSettings {
            scene: String::new(),
            publish_rate: 30.0,
            cloud_fields: ["x", "y", "z", "speed"].map(String::from).to_vec(),
            cloud_max_points: 4000,
            frame_id: "world".into(),
            best_effort: false,
            qos_depth: 5,
            use_sim_time: false,
            publish_clock: false,
            record: String::new(),
            backend: "auto".into(),
            solver_threads: 0,
            emitter_capacity: 50_000,
        }
    }
}

fn to_usize(i: i64) -> usize {
    usize::try_from(i).unwrap_or(0)
}

impl NodeSettings {
    fn get(&self, name: &str) -> Option<ParamValue> {
        Some(match name {
            "scene" => ParamValue::String(self.scene.clone()),
            "publish_rate" => ParamValue::Double(self.publish_rate),
            "cloud_fields" => ParamValue::StringArray(self.cloud_fields.clone()),
            "cloud_max_points" => ParamValue::Integer(self.cloud_max_points as i64),
            "frame_id" => ParamValue::String(self.frame_id.clone()),
            "qos.reliability" => {
                ParamValue::String(RELIABILITY[usize::from(self.best_effort)].into())
            }
            "qos.depth" => ParamValue::Integer(self.qos_depth as i64),
            "use_sim_time" => ParamValue::Bool(self.use_sim_time),
            "publish_clock" => ParamValue::Bool(self.publish_clock),
            "record" => ParamValue::String(self.record.clone()),
            "backend" => ParamValue::String(self.backend.clone()),
            "solver_threads" => ParamValue::Integer(self.solver_threads as i64),
            "emitter_capacity" => ParamValue::Integer(self.emitter_capacity as i64),
            _ => return None,
        })
    }

    /// Sets one (type-checked) value.
    fn set(&mut self, name: &str, v: &ParamValue) -> Result<(), String> {
        match (name, v) {
            ("scene", ParamValue::String(s)) => self.scene = s.clone(),
            ("publish_rate", ParamValue::Double(d)) => self.publish_rate = *d,
            ("cloud_fields", ParamValue::StringArray(f)) => {
                crate::ros::point_cloud::parse_fields(f)
                    .map_err(|e| format!("parameter 'cloud_fields': {e}"))?;
                self.cloud_fields = f.clone();
            }
            ("cloud_max_points", ParamValue::Integer(i)) => self.cloud_max_points = to_usize(*i),
            ("frame_id", ParamValue::String(s)) => self.frame_id = s.clone(),
            ("qos.reliability", ParamValue::String(s)) => self.best_effort = s == "best_effort",
            ("qos.depth", ParamValue::Integer(i)) => self.qos_depth = to_usize(*i),
            ("use_sim_time", ParamValue::Bool(b)) => self.use_sim_time = *b,
            ("publish_clock", ParamValue::Bool(b)) => self.publish_clock = *b,
            ("record", ParamValue::String(s)) => self.record = s.clone(),
            ("backend", ParamValue::String(s)) => self.backend = s.clone(),
            ("solver_threads", ParamValue::Integer(i)) => self.solver_threads = to_usize(*i),
            ("emitter_capacity", ParamValue::Integer(i)) => self.emitter_capacity = to_usize(*i),
            _ => return Err(format!("parameter '{name}' got a value of the wrong type")),
        }
        Ok(())
    }
}

/// What an accepted batch asks of the rest of the node.
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    /// Fluid parameter changes, for `Simulation::set_params`.
    Fluid(Vec<(String, ParamValue)>),
    /// Create or replace an emitter.
    SetEmitter(EmitterDef),
    /// Remove an emitter.
    RemoveEmitter(String),
    /// Create or replace a sink.
    SetSink(SinkDef),
    /// Remove a sink.
    RemoveSink(String),
    /// A node setting changed (publish rate, fields, clock …).
    Node(String, ParamValue),
}

/// Fields of `emitters.<name>.*`.
const EMITTER_FIELDS: &[&str] = &[
    "position",
    "direction",
    "radius",
    "speed",
    "start",
    "stop",
    "enabled",
];
/// Fields of `sinks.<name>.*`.
const SINK_FIELDS: &[&str] = &["min", "max", "enabled"];

fn emitter_decl(name: &str, field: &str) -> Option<Decl> {
    let (kind, unit, description, range, default): (_, _, &str, _, String) = match field {
        "position" => (
            ParamKind::DoubleArray,
            "m",
            "Nozzle disc centre [x, y, z], inside the domain",
            ParamRange::Float {
                min: -1.0e4,
                max: 1.0e4,
            },
            String::new(),
        ),
        "direction" => (
            ParamKind::DoubleArray,
            "1",
            "Emission direction [x, y, z] (normalised on use; not zero)",
            ParamRange::Float {
                min: -1.0e3,
                max: 1.0e3,
            },
            "[0, 0, -1]".into(),
        ),
        "radius" => (
            ParamKind::Double,
            "m",
            "Nozzle disc radius",
            ParamRange::Float {
                min: 1e-4,
                max: 10.0,
            },
            "0.03".into(),
        ),
        "speed" => (
            ParamKind::Double,
            "m/s",
            "Exit speed; 0 pauses the nozzle",
            ParamRange::Float {
                min: 0.0,
                max: crate::emit::MAX_EMITTER_SPEED,
            },
            "1.0".into(),
        ),
        "start" => (
            ParamKind::Double,
            "s",
            "Simulated time at which emission starts",
            ParamRange::Float {
                min: 0.0,
                max: 1.0e9,
            },
            "0.0".into(),
        ),
        "stop" => (
            ParamKind::Double,
            "s",
            "Simulated time at which emission stops; negative = never",
            ParamRange::Float {
                min: -1.0,
                max: 1.0e9,
            },
            "-1.0".into(),
        ),
        "enabled" => (
            ParamKind::Bool,
            "",
            "Whether the nozzle runs",
            ParamRange::None,
            "true".into(),
        ),
        _ => return None,
    };
    Some(Decl {
        name: format!("emitters.{name}.{field}"),
        kind,
        unit,
        description: format!("Emitter '{name}': {description}"),
        range,
        runtime: true,
        default,
    })
}

fn sink_decl(name: &str, field: &str) -> Option<Decl> {
    let (kind, unit, description, range) = match field {
        "min" => (
            ParamKind::DoubleArray,
            "m",
            "Lower corner [x, y, z] of the box",
            ParamRange::Float {
                min: -1.0e4,
                max: 1.0e4,
            },
        ),
        "max" => (
            ParamKind::DoubleArray,
            "m",
            "Upper corner [x, y, z] of the box",
            ParamRange::Float {
                min: -1.0e4,
                max: 1.0e4,
            },
        ),
        "enabled" => (
            ParamKind::Bool,
            "",
            "Whether the sink removes particles",
            ParamRange::None,
        ),
        _ => return None,
    };
    Some(Decl {
        name: format!("sinks.{name}.{field}"),
        kind,
        unit,
        description: format!("Sink '{name}': {description}"),
        range,
        runtime: true,
        default: String::new(),
    })
}

fn list_decl(which: &str) -> Decl {
    let (description, default) = if which == "emitters" {
        (
            "Names of the nozzle emitters; adding a name declares emitters.<name>.* and creates it, removing one removes it",
            "",
        )
    } else {
        (
            "Names of the box sinks; adding a name declares sinks.<name>.* and creates it, removing one removes it",
            "",
        )
    };
    Decl {
        name: which.to_string(),
        kind: ParamKind::StringArray,
        unit: "",
        description: description.to_string(),
        range: ParamRange::None,
        runtime: true,
        default: default.to_string(),
    }
}

/// `emitters.<name>.<field>` → (name, field) for a known field.
fn split_dynamic<'a>(prefix: &str, name: &'a str, fields: &[&str]) -> Option<(&'a str, &'a str)> {
    let rest = name.strip_prefix(prefix)?.strip_prefix('.')?;
    let (n, f) = rest.rsplit_once('.')?;
    (valid_name(n) && fields.contains(&f)).then_some((n, f))
}

/// Emitter and sink names: ROS parameter name tokens.
pub fn valid_name(n: &str) -> bool {
    !n.is_empty()
        && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !n.starts_with(|c: char| c.is_ascii_digit())
}

fn arr3(v: &ParamValue, what: &str) -> Result<[f64; 3], String> {
    match v {
        ParamValue::DoubleArray(a) if a.len() == 3 => Ok([a[0], a[1], a[2]]),
        _ => Err(format!("parameter '{what}' needs 3 values [x, y, z]")),
    }
}

/// A new emitter's definition before its parameters are set: above the domain centre, pointing
/// down.
fn default_emitter(name: &str, dmin: [f64; 3], dmax: [f64; 3]) -> EmitterDef {
    let mid = |a: usize| 0.5 * (dmin[a] + dmax[a]);
    EmitterDef {
        name: name.to_string(),
        position: [mid(0), mid(1), dmax[2] - 0.25 * (dmax[2] - dmin[2])],
        direction: [0.0, 0.0, -1.0],
        radius: 0.03,
        speed: 1.0,
        start: 0.0,
        stop: None,
        enabled: true,
    }
}

fn default_sink(name: &str, dmin: [f64; 3], dmax: [f64; 3]) -> SinkDef {
    // A thin slab at the floor, disabled until its box is set.
    SinkDef {
        name: name.to_string(),
        min: dmin,
        max: [dmax[0], dmax[1], dmin[2] + 0.01 * (dmax[2] - dmin[2])],
        enabled: false,
    }
}

fn emitter_get(e: &EmitterDef, field: &str) -> Option<ParamValue> {
    Some(match field {
        "position" => ParamValue::DoubleArray(e.position.to_vec()),
        "direction" => ParamValue::DoubleArray(e.direction.to_vec()),
        "radius" => ParamValue::Double(e.radius),
        "speed" => ParamValue::Double(e.speed),
        "start" => ParamValue::Double(e.start),
        "stop" => ParamValue::Double(e.stop.unwrap_or(-1.0)),
        "enabled" => ParamValue::Bool(e.enabled),
        _ => return None,
    })
}

fn emitter_set(e: &mut EmitterDef, field: &str, v: &ParamValue, full: &str) -> Result<(), String> {
    match (field, v) {
        ("position", v) => e.position = arr3(v, full)?,
        ("direction", v) => e.direction = arr3(v, full)?,
        ("radius", ParamValue::Double(d)) => e.radius = *d,
        ("speed", ParamValue::Double(d)) => e.speed = *d,
        ("start", ParamValue::Double(d)) => e.start = *d,
        ("stop", ParamValue::Double(d)) => e.stop = (*d >= 0.0).then_some(*d),
        ("enabled", ParamValue::Bool(b)) => e.enabled = *b,
        _ => return Err(format!("parameter '{full}' got a value of the wrong type")),
    }
    Ok(())
}

fn sink_get(s: &SinkDef, field: &str) -> Option<ParamValue> {
    Some(match field {
        "min" => ParamValue::DoubleArray(s.min.to_vec()),
        "max" => ParamValue::DoubleArray(s.max.to_vec()),
        "enabled" => ParamValue::Bool(s.enabled),
        _ => return None,
    })
}

fn sink_set(s: &mut SinkDef, field: &str, v: &ParamValue, full: &str) -> Result<(), String> {
    match (field, v) {
        ("min", v) => s.min = arr3(v, full)?,
        ("max", v) => s.max = arr3(v, full)?,
        ("enabled", ParamValue::Bool(b)) => s.enabled = *b,
        _ => return Err(format!("parameter '{full}' got a value of the wrong type")),
    }
    Ok(())
}

/// An emitter as the msg type.
pub fn emitter_to_msg(e: &EmitterDef) -> msgs::Emitter {
    msgs::Emitter {
        name: e.name.clone(),
        position: e.position,
        direction: e.direction,
        radius: e.radius,
        speed: e.speed,
        start: e.start,
        stop: e.stop.unwrap_or(-1.0),
        enabled: e.enabled,
    }
}

/// The parameter batch that creates or updates an emitter from its msg (adding the name to
/// `emitters` when it is new).
pub fn emitter_batch(current: &[String], m: &msgs::Emitter) -> Vec<msgs::Parameter> {
    use crate::ros::parameters::to_wire;
    let mut out = Vec::new();
    if !current.contains(&m.name) {
        let mut names = current.to_vec();
        names.push(m.name.clone());
        out.push(msgs::Parameter {
            name: "emitters".into(),
            value: to_wire(&ParamValue::StringArray(names)),
        });
    }
    let p = |f: &str, v: ParamValue| msgs::Parameter {
        name: format!("emitters.{}.{f}", m.name),
        value: to_wire(&v),
    };
    out.push(p("position", ParamValue::DoubleArray(m.position.to_vec())));
    out.push(p(
        "direction",
        ParamValue::DoubleArray(m.direction.to_vec()),
    ));
    out.push(p("radius", ParamValue::Double(m.radius)));
    out.push(p("speed", ParamValue::Double(m.speed)));
    out.push(p("start", ParamValue::Double(m.start)));
    out.push(p(
        "stop",
        ParamValue::Double(if m.stop < 0.0 { -1.0 } else { m.stop }),
    ));
    out.push(p("enabled", ParamValue::Bool(m.enabled)));
    out
}

/// The node's whole parameter state.
#[derive(Debug, Clone)]
pub struct NodeStore {
    /// The core's parameters (what the solver runs with).
    pub fluid: FluidParams,
    /// The node's own settings.
    pub node: NodeSettings,
    emitters: Vec<EmitterDef>,
    sinks: Vec<SinkDef>,
    scene_emitters: Vec<EmitterDef>,
    scene_sinks: Vec<SinkDef>,
    domain: ([f64; 3], [f64; 3]),
}

impl NodeStore {
    /// A store for a scene: its parameters, domain, emitters and sinks, and the node defaults.
    pub fn new(
        fluid: FluidParams,
        node: NodeSettings,
        domain: ([f64; 3], [f64; 3]),
        emitters: Vec<EmitterDef>,
        sinks: Vec<SinkDef>,
    ) -> NodeStore {
        NodeStore {
            fluid,
            node,
            scene_emitters: emitters.clone(),
            scene_sinks: sinks.clone(),
            emitters,
            sinks,
            domain,
        }
    }

    /// Live emitter definitions.
    pub fn emitters(&self) -> &[EmitterDef] {
        &self.emitters
    }

    /// Live sink definitions.
    pub fn sinks(&self) -> &[SinkDef] {
        &self.sinks
    }

    /// Emitter names.
    pub fn emitter_names(&self) -> Vec<String> {
        self.emitters.iter().map(|e| e.name.clone()).collect()
    }

    fn sink_names(&self) -> Vec<String> {
        self.sinks.iter().map(|s| s.name.clone()).collect()
    }

    fn emitter_params(e: &EmitterDef) -> Vec<(String, ParamValue)> {
        EMITTER_FIELDS
            .iter()
            .filter_map(|f| emitter_get(e, f).map(|v| (format!("emitters.{}.{f}", e.name), v)))
            .collect()
    }

    fn sink_params(s: &SinkDef) -> Vec<(String, ParamValue)> {
        SINK_FIELDS
            .iter()
            .filter_map(|f| sink_get(s, f).map(|v| (format!("sinks.{}.{f}", s.name), v)))
            .collect()
    }

    /// Back to the scene's emitters and sinks (what `Simulation::reset` does to the solver's);
    /// reports the parameters that appear, change or go. No effects: the solver resets itself.
    pub fn reset_dynamic(&mut self) -> Outcome<Effect> {
        let before: BTreeMap<String, ParamValue> = self.dynamic_values().into_iter().collect();
        self.emitters = self.scene_emitters.clone();
        self.sinks = self.scene_sinks.clone();
        let after: Vec<(String, ParamValue)> = self.dynamic_values();
        let mut o = Outcome::default();
        for (n, v) in &after {
            match before.get(n) {
                None => o.new.push((n.clone(), v.clone())),
                Some(old) if old != v => o.changed.push((n.clone(), v.clone())),
                Some(_) => {}
            }
        }
        o.deleted = before
            .keys()
            .filter(|n| !after.iter().any(|(a, _)| a == *n))
            .cloned()
            .collect();
        o
    }

    fn dynamic_values(&self) -> Vec<(String, ParamValue)> {
        let mut v = vec![
            (
                "emitters".to_string(),
                ParamValue::StringArray(self.emitter_names()),
            ),
            (
                "sinks".to_string(),
                ParamValue::StringArray(self.sink_names()),
            ),
        ];
        for e in &self.emitters {
            v.extend(Self::emitter_params(e));
        }
        for s in &self.sinks {
            v.extend(Self::sink_params(s));
        }
        v
    }

    fn check_emitter(&self, e: &EmitterDef) -> Result<(), String> {
        e.check()?;
        let (lo, hi) = self.domain;
        if (0..3).any(|a| e.position[a] < lo[a] || e.position[a] > hi[a]) {
            return Err(format!(
                "emitter `{}`: position {:?} is outside the domain {lo:?} .. {hi:?}",
                e.name, e.position
            ));
        }
        Ok(())
    }
}

/// The list a batch leaves for `which`, if the batch sets it.
fn pending_list<'a>(pending: &'a [(String, ParamValue)], which: &str) -> Option<&'a [String]> {
    pending
        .iter()
        .rev()
        .find(|(n, _)| n == which)
        .and_then(|(_, v)| match v {
            ParamValue::StringArray(a) => Some(a.as_slice()),
            _ => None,
        })
}

impl ParamStore for NodeStore {
    type Effect = Effect;

    fn decls(&self) -> Vec<Decl> {
        let mut v: Vec<Decl> = FLUID_PARAMS.iter().map(Decl::from).collect();
        v.extend(NODE_PARAMS.iter().map(Decl::from));
        v.push(list_decl("emitters"));
        for e in &self.emitters {
            v.extend(
                EMITTER_FIELDS
                    .iter()
                    .filter_map(|f| emitter_decl(&e.name, f)),
            );
        }
        v.push(list_decl("sinks"));
        for s in &self.sinks {
            v.extend(SINK_FIELDS.iter().filter_map(|f| sink_decl(&s.name, f)));
        }
        v
    }

    fn decl_after(&self, pending: &[(String, ParamValue)], name: &str) -> Option<Decl> {
        if let Some(s) = FLUID_PARAMS
            .iter()
            .chain(NODE_PARAMS)
            .find(|s| s.name == name)
        {
            return Some(Decl::from(s));
        }
        if name == "emitters" || name == "sinks" {
            return Some(list_decl(name));
        }
        if let Some((n, f)) = split_dynamic("emitters", name, EMITTER_FIELDS) {
            let names = pending_list(pending, "emitters")
                .map(<[String]>::to_vec)
                .unwrap_or_else(|| self.emitter_names());
            return names
                .iter()
                .any(|x| x == n)
                .then(|| emitter_decl(n, f))
                .flatten();
        }
        if let Some((n, f)) = split_dynamic("sinks", name, SINK_FIELDS) {
            let names = pending_list(pending, "sinks")
                .map(<[String]>::to_vec)
                .unwrap_or_else(|| self.sink_names());
            return names
                .iter()
                .any(|x| x == n)
                .then(|| sink_decl(n, f))
                .flatten();
        }
        None
    }

    fn get(&self, name: &str) -> Option<ParamValue> {
        if let Some(v) = self.fluid.get(name).or_else(|| self.node.get(name)) {
            return Some(v);
        }
        match name {
            "emitters" => return Some(ParamValue::StringArray(self.emitter_names())),
            "sinks" => return Some(ParamValue::StringArray(self.sink_names())),
            _ => {}
        }
        if let Some((n, f)) = split_dynamic("emitters", name, EMITTER_FIELDS) {
            return self
                .emitters
                .iter()
                .find(|e| e.name == n)
                .and_then(|e| emitter_get(e, f));
        }
        if let Some((n, f)) = split_dynamic("sinks", name, SINK_FIELDS) {
            return self
                .sinks
                .iter()
                .find(|s| s.name == n)
                .and_then(|s| sink_get(s, f));
        }
        None
    }

    fn set_batch(
        &mut self,
        batch: &[(String, ParamValue)],
        running: bool,
    ) -> Result<Outcome<Effect>, String> {
        let mut next = self.clone();
        let mut fluid = Vec::new();
        let mut node = Vec::new();
        // 1. the lists: declare new names (defaults), undeclare removed ones
        for which in ["emitters", "sinks"] {
            let Some(list) = pending_list(batch, which) else {
                continue;
            };
            for (i, n) in list.iter().enumerate() {
                if !valid_name(n) {
                    return Err(format!(
                        "{which} name '{n}' must be a parameter name token ([A-Za-z_][A-Za-z0-9_]*)"
                    ));
                }
                if list[..i].contains(n) {
                    return Err(format!("{which} name '{n}' appears twice"));
                }
            }
            let (lo, hi) = self.domain;
            if which == "emitters" {
                let old = std::mem::take(&mut next.emitters);
                next.emitters = list
                    .iter()
                    .map(|n| {
                        old.iter()
                            .find(|e| &e.name == n)
                            .cloned()
                            .unwrap_or_else(|| default_emitter(n, lo, hi))
                    })
                    .collect();
            } else {
                let old = std::mem::take(&mut next.sinks);
                next.sinks = list
                    .iter()
                    .map(|n| {
                        old.iter()
                            .find(|s| &s.name == n)
                            .cloned()
                            .unwrap_or_else(|| default_sink(n, lo, hi))
                    })
                    .collect();
            }
        }
        // 2. everything else
        for (name, value) in batch {
            if name == "emitters" || name == "sinks" {
                continue;
            }
            if FluidParams::spec(name).is_some() {
                fluid.push((name.clone(), value.clone()));
            } else if NODE_PARAMS.iter().any(|s| s.name == name) {
                if running && NODE_PARAMS.iter().any(|s| s.name == name && !s.runtime) {
                    return Err(format!("parameter '{name}' is read-only while running"));
                }
                next.node.set(name, value)?;
                node.push((name.clone(), value.clone()));
            } else if let Some((n, f)) = split_dynamic("emitters", name, EMITTER_FIELDS) {
                let e = next
                    .emitters
                    .iter_mut()
                    .find(|e| e.name == n)
                    .ok_or_else(|| format!("parameter '{name}' is not declared"))?;
                emitter_set(e, f, value, name)?;
            } else if let Some((n, f)) = split_dynamic("sinks", name, SINK_FIELDS) {
                let s = next
                    .sinks
                    .iter_mut()
                    .find(|s| s.name == n)
                    .ok_or_else(|| format!("parameter '{name}' is not declared"))?;
                sink_set(s, f, value, name)?;
            } else {
                return Err(format!("parameter '{name}' is not declared"));
            }
        }
        if !fluid.is_empty() {
            next.fluid
                .set_many(&fluid, running)
                .map_err(|e| e.to_string())?;
        }
        for e in &next.emitters {
            next.check_emitter(e)?;
        }
        for s in &next.sinks {
            s.check()?;
        }

        // 3. what changed, what appeared, what went; and the effects
        let before: BTreeMap<String, ParamValue> = self.dynamic_values().into_iter().collect();
        let after = next.dynamic_values();
        let mut o = Outcome::default();
        for (name, _) in batch {
            let existed = before.contains_key(name)
                || FluidParams::spec(name).is_some()
                || NODE_PARAMS.iter().any(|s| s.name == name);
            if existed
                && !o.changed.iter().any(|(n, _)| n == name)
                && let Some(v) = next.get(name)
            {
                o.changed.push((name.clone(), v));
            }
        }
        for (n, v) in &after {
            if !before.contains_key(n) {
                o.new.push((n.clone(), v.clone()));
            }
        }
        o.deleted = before
            .keys()
            .filter(|n| !after.iter().any(|(a, _)| a == *n))
            .cloned()
            .collect();
        if !fluid.is_empty() {
            let typed = fluid
                .iter()
                .filter_map(|(n, _)| next.fluid.get(n).map(|v| (n.clone(), v)))
                .collect();
            o.effects.push(Effect::Fluid(typed));
        }
        for (n, v) in node {
            o.effects.push(Effect::Node(n, v));
        }
        for e in &self.emitters {
            if !next.emitters.iter().any(|x| x.name == e.name) {
                o.effects.push(Effect::RemoveEmitter(e.name.clone()));
            }
        }
        for e in &next.emitters {
            if self.emitters.iter().find(|x| x.name == e.name) != Some(e) {
                o.effects.push(Effect::SetEmitter(e.clone()));
            }
        }
        for s in &self.sinks {
            if !next.sinks.iter().any(|x| x.name == s.name) {
                o.effects.push(Effect::RemoveSink(s.name.clone()));
            }
        }
        for s in &next.sinks {
            if self.sinks.iter().find(|x| x.name == s.name) != Some(s) {
                o.effects.push(Effect::SetSink(s.clone()));
            }
        }
        *self = next;
        Ok(o)
    }
}

fn yaml_f64(x: f64) -> String {
    let s = format!("{x:?}");
    // `1e-6` is a string to YAML 1.1 readers (PyYAML): give every float a mantissa point.
    match s.split_once('e') {
        Some((m, e)) if !m.contains('.') => format!("{m}.0e{e}"),
        _ => s,
    }
}

fn yaml_value(v: &ParamValue) -> String {
    let q = |s: &str| format!("{s:?}");
    match v {
        ParamValue::Bool(b) => b.to_string(),
        ParamValue::Integer(i) => i.to_string(),
        ParamValue::Double(d) => yaml_f64(*d),
        ParamValue::String(s) => q(s),
        ParamValue::DoubleArray(a) => format!(
            "[{}]",
            a.iter()
                .map(|x| yaml_f64(*x))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        ParamValue::StringArray(a) => format!(
            "[{}]",
            a.iter().map(|x| q(x)).collect::<Vec<_>>().join(", ")
        ),
    }
}

/// Every parameter of `store` as a params file (`/**: {ros__parameters: …}`), each with its
/// description, unit, range and run-time flag as a comment. `launch_scripts/params/sph_fluid.yaml`
/// is this for the defaults (a test keeps it so).
pub fn params_yaml(store: &NodeStore) -> String {
    let mut out = String::from(
        "# Every parameter of the sph_fluid node, at its default, with its description, unit and range.\n\
         # Generated by `sph_fluid_node --print-params` (tests/params_yaml.rs keeps this file in step).\n\
         # Use it with: sph_fluid_node --ros-args --params-file launch_scripts/params/sph_fluid.yaml\n\
         # `runtime` parameters can change while running (ros2 param set); `start-up` ones only here, with -p,\n\
         # in the scene file, or before a reset.\n\
         /**:\n  ros__parameters:\n",
    );
    for d in store.decls() {
        let Some(v) = store.get(&d.name) else {
            continue;
        };
        let unit = if d.unit.is_empty() || d.unit == "1" {
            String::new()
        } else {
            format!(" [{}]", d.unit)
        };
        let range = match d.range {
            ParamRange::None => String::new(),
            r => format!("; {r}"),
        };
        let when = if d.runtime { "runtime" } else { "start-up" };
        out.push_str(&format!("    # {}{unit}{range}; {when}\n", d.description));
        out.push_str(&format!("    {}: {}\n", d.name, yaml_value(&v)));
        if d.name == "emitters" && store.emitters.is_empty() {
            out.push_str(
                "    # e.g. emitters: [\"nozzle\"] with\n    # emitters.nozzle.position: [0.5, 0.1, 0.45]  \
                 # also direction, radius, speed, start, stop, enabled\n",
            );
        }
        if d.name == "sinks" && store.sinks.is_empty() {
            out.push_str("    # e.g. sinks: [\"drain\"] with sinks.drain.min, sinks.drain.max, sinks.drain.enabled\n");
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::parameters::{ParamTable, to_wire};

    fn p(name: &str, v: ParamValue) -> msgs::Parameter {
        msgs::Parameter {
            name: name.into(),
            value: to_wire(&v),
        }
    }

    fn table() -> ParamTable<NodeStore> {
        ParamTable::new(NodeStore::new(
            FluidParams::default(),
            NodeSettings::default(),
            ([0.0; 3], [1.0, 0.2, 0.6]),
            Vec::new(),
            Vec::new(),
        ))
    }

    #[test]
    fn integer_accepted_for_double() {
        let mut t = table();
        let (r, o) = t.set_each(&[p("viscosity", ParamValue::Integer(1))]);
        assert!(r[0].successful, "{}", r[0].reason);
        assert_eq!(
            o.changed,
            vec![("viscosity".to_string(), ParamValue::Double(1.0))]
        );
        assert_eq!(
            o.effects,
            vec![Effect::Fluid(vec![(
                "viscosity".to_string(),
                ParamValue::Double(1.0)
            )])]
        );
        let (r, _) = t.set_each(&[p("publish_rate", ParamValue::Integer(20))]);
        assert!(r[0].successful, "{}", r[0].reason);
        assert_eq!(t.get("publish_rate"), Some(ParamValue::Double(20.0)));
    }

    #[test]
    fn rejects_with_reason_and_keeps_state() {
        let mut t = table();
        let cases = [
            (
                p("publish_rate", ParamValue::Double(1000.0)),
                "out of range",
            ),
            (
                p("publish_rate", ParamValue::String("x".into())),
                "has type double, got string",
            ),
            (
                p("particle_spacing", ParamValue::Double(0.02)),
                "read-only while running",
            ),
            (p("nope", ParamValue::Bool(true)), "not declared"),
            (
                p("dfsph_max_iterations", ParamValue::Double(3.0)),
                "has type integer",
            ),
            (
                p("cloud_fields", ParamValue::StringArray(vec!["w".into()])),
                "not one of",
            ),
            (
                p("cloud_fields", ParamValue::StringArray(vec![])),
                "at least one field",
            ),
            (
                p("gravity", ParamValue::DoubleArray(vec![0.0, 1e9, 0.0])),
                "[1]",
            ),
            (p("dt_min", ParamValue::Double(0.01)), "larger than dt_max"),
            (
                p("emitters.a.radius", ParamValue::Double(0.1)),
                "not declared",
            ),
            (
                p("emitters", ParamValue::StringArray(vec!["a b".into()])),
                "name token",
            ),
        ];
        for (param, want) in cases {
            let (r, o) = t.set_each(std::slice::from_ref(&param));
            assert!(
                !r[0].successful && r[0].reason.contains(want),
                "{}: {}",
                param.name,
                r[0].reason
            );
            assert!(o.is_empty() && o.effects.is_empty());
        }
        assert_eq!(t.get("publish_rate"), Some(ParamValue::Double(30.0)));
        assert_eq!(t.get("dt_min"), Some(ParamValue::Double(1.0e-6)));
    }

    #[test]
    fn atomic_all_or_nothing_across_parts() {
        let mut t = table();
        let pair = [
            p("dt_min", ParamValue::Double(0.01)),
            p("dt_max", ParamValue::Double(0.05)),
        ];
        assert!(t.set_each(&pair[..1]).0[0].reason.contains("larger than"));
        assert_eq!(
            t.set_atomically(&pair, true)
                .expect("valid together")
                .changed
                .len(),
            2
        );
        let bad = [
            p("dt_max", ParamValue::Double(0.06)),
            p("cloud_fields", ParamValue::StringArray(vec![])),
        ];
        assert!(t.set_atomically(&bad, true).is_err());
        assert_eq!(t.get("dt_max"), Some(ParamValue::Double(0.05)));
    }

    #[test]
    fn emitters_declare_and_remove() {
        let mut t = table();
        let batch = [
            p("emitters", ParamValue::StringArray(vec!["nozzle".into()])),
            p(
                "emitters.nozzle.position",
                ParamValue::DoubleArray(vec![0.5, 0.1, 0.5]),
            ),
            p("emitters.nozzle.speed", ParamValue::Integer(2)),
        ];
        let o = t.set_atomically(&batch, true).expect("valid");
        assert!(o.new.iter().any(|(n, _)| n == "emitters.nozzle.radius"));
        assert_eq!(
            o.changed
                .iter()
                .map(|(n, _)| n.as_str())
                .collect::<Vec<_>>(),
            vec!["emitters"]
        );
        let Some(Effect::SetEmitter(e)) = o.effects.first() else {
            panic!("{:?}", o.effects)
        };
        assert_eq!((e.position, e.speed), ([0.5, 0.1, 0.5], 2.0));
        assert!(
            t.list(&["emitters".into()], 0)
                .names
                .contains(&"emitters.nozzle.enabled".to_string())
        );
        // outside the domain: rejected, nothing changes
        let r = t.set_atomically(
            &[p(
                "emitters.nozzle.position",
                ParamValue::DoubleArray(vec![5.0, 0.1, 0.5]),
            )],
            true,
        );
        assert!(r.is_err_and(|e| e.contains("outside the domain")));
        let o = t
            .set_atomically(&[p("emitters.nozzle.stop", ParamValue::Double(3.0))], true)
            .expect("valid");
        assert!(matches!(&o.effects[..], [Effect::SetEmitter(e)] if e.stop == Some(3.0)));
        let o = t
            .set_atomically(&[p("emitters", ParamValue::StringArray(vec![]))], true)
            .expect("valid");
        assert_eq!(o.effects, vec![Effect::RemoveEmitter("nozzle".into())]);
        assert_eq!(o.deleted.len(), EMITTER_FIELDS.len());
        assert_eq!(t.get("emitters.nozzle.radius"), None);
        // a sink through the batch
        let o = t
            .set_atomically(
                &[
                    p("sinks", ParamValue::StringArray(vec!["drain".into()])),
                    p(
                        "sinks.drain.min",
                        ParamValue::DoubleArray(vec![0.9, 0.0, 0.0]),
                    ),
                    p(
                        "sinks.drain.max",
                        ParamValue::DoubleArray(vec![1.0, 0.2, 0.1]),
                    ),
                    p("sinks.drain.enabled", ParamValue::Bool(true)),
                ],
                true,
            )
            .expect("valid");
        assert!(
            matches!(&o.effects[..], [Effect::SetSink(s)] if s.enabled && s.max == [1.0, 0.2, 0.1])
        );
    }

    #[test]
    fn reset_restores_scene_emitters() {
        let scene = vec![default_emitter("scene_nozzle", [0.0; 3], [1.0; 3])];
        let mut s = NodeStore::new(
            FluidParams::default(),
            NodeSettings::default(),
            ([0.0; 3], [1.0; 3]),
            scene,
            Vec::new(),
        );
        s.set_batch(
            &[("emitters".into(), ParamValue::StringArray(vec!["x".into()]))],
            true,
        )
        .expect("valid");
        assert_eq!(s.emitter_names(), vec!["x"]);
        let o = s.reset_dynamic();
        assert_eq!(s.emitter_names(), vec!["scene_nozzle"]);
        assert!(o.deleted.contains(&"emitters.x.radius".to_string()));
        assert!(
            o.new
                .iter()
                .any(|(n, _)| n == "emitters.scene_nozzle.radius")
        );
    }

    /// The parameter's choices and the typed backend choice the node converts them to are one
    /// list: every choice converts, and the conversion knows nothing the parameter refuses.
    #[test]
    fn backend_choices_are_the_typed_choices() {
        use crate::choice::BackendChoice;
        for c in BACKENDS {
            assert!(c.parse::<BackendChoice>().is_ok(), "`{c}` does not convert");
        }
        for typed in [BackendChoice::Auto, BackendChoice::Gpu, BackendChoice::Cpu] {
            assert!(
                BACKENDS
                    .iter()
                    .any(|c| c.parse::<BackendChoice>().ok() == Some(typed)),
                "{typed:?} has no parameter choice"
            );
        }
        assert!("tpu".parse::<BackendChoice>().is_err());
    }

    #[test]
    fn descriptors_carry_ranges() {
        let t = table();
        let d = t.describe(&[
            "publish_rate".into(),
            "dfsph_max_iterations".into(),
            "particle_spacing".into(),
            "solver".into(),
        ]);
        assert_eq!(d[0].floating_point_range[0].to_value, 120.0);
        assert!(d[0].description.ends_with("[Hz]"));
        assert_eq!(d[1].integer_range[0].to_value, 1000);
        assert!(d[2].read_only && !d[0].read_only);
        assert!(
            d[3].additional_constraints
                .contains("one of: dfsph, wcsph, seed")
        );
        // every declared parameter has a description and a readable value
        for decl in t.store().decls() {
            assert!(!decl.description.is_empty(), "{}", decl.name);
            assert!(t.get(&decl.name).is_some(), "{}", decl.name);
        }
    }
}
