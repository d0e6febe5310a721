//! Everything decided before the node joins DDS: the node's own arguments, the ROS arguments,
//! the scene and every parameter override, so a bad `-p` fails fast with a reason and never
//! appears on the network.
//!
//! Reads: the command line, the scene file. Writes: nothing.

use ros2_client::NodeName;

use crate::choice::BackendChoice;
use crate::params::{FluidParams, ParamValue, ValidParams};
use crate::ros::args::RosArgs;
use crate::ros::discovery::node_name;
use crate::ros::msgs;
use crate::ros::node::{NODE_NAME, NodeError};
use crate::ros::parameters::{ParamTable, to_wire};
use crate::ros::point_cloud::data_len;
use crate::ros::store::{NodeSettings, NodeStore};
use crate::scene::Scene;

/// A cloud bigger than this (bytes) is not received by a stock Fast DDS subscriber whose host
/// keeps `net.core.rmem_default` at 212992 (ROS.md's measurements).
pub const STOCK_RECEIVER_LIMIT: usize = 100_000;

/// The tuning a receiving host needs for big clouds.
pub const SYSCTL_HINT: &str =
    "sudo sysctl -w net.core.rmem_max=33554432 net.core.rmem_default=33554432";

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
    /// `--strict-params`: an override of a parameter the node does not declare is an error
    /// (by default it is warned about and ignored, as rclcpp does).
    pub strict_params: bool,
    /// `--lifecycle`: a managed node ([`crate::ros::lifecycle`]): it starts unconfigured and
    /// steps and publishes only while active.
    pub lifecycle: bool,
}

/// Usage text.
pub const USAGE: &str = "usage: sph_fluid_node [--scene FILE] [--record DIR] [--run-secs S] [--check] [--print-params] \
[--strict-params] [--lifecycle] [--ros-args [-p NAME:=VALUE] [--params-file FILE] [-r __node:=NAME] [-r __ns:=/NS] [-r FROM:=TO] [--log-level LEVEL]]";

/// The options of `--help`, one line each.
const OPTIONS: &str = "\
options:
  --scene FILE         scene YAML (default: the embedded dam break); same as -p scene:=FILE
  --record DIR         record the cloud and stats topics to a rosbag2 (MCAP) in DIR; -p record:=DIR
  --run-secs S         exit after S seconds
  --check              load the scene and every override, report, and exit before joining DDS
  --print-params       print every parameter with its default as a params file, and exit
  --strict-params      an override of an undeclared parameter is an error (default: ignored
                       with a warning, as rclcpp does with a shared params file)
  --lifecycle          a managed node: starts unconfigured, steps and publishes only while
                       active (lifecycle_msgs services: ros2 lifecycle set <node> configure)
  -h, --help           this text
ROS arguments (after --ros-args):
  -p NAME:=VALUE       set a parameter at start-up
  --params-file FILE   a params file (keys under /**, the node name or its namespace)
  -r __node:=NAME      node name;  -r __ns:=/NS  namespace;  -r FROM:=TO  topic remap
  --log-level LEVEL    debug, info, warn, error or fatal
Environment: ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST keeps DDS on loopback).
";

/// The full `--help` text: usage, options and every parameter with its default, unit and range
/// (from the parameter tables, so it cannot go stale).
pub fn help() -> String {
    let mut out = format!("{USAGE}\n\n{OPTIONS}parameters (-p NAME:=VALUE, ros2 param set):\n");
    let rows = crate::params::FLUID_PARAMS
        .iter()
        .chain(crate::ros::store::NODE_PARAMS.iter());
    for spec in rows {
        let unit = if spec.unit.is_empty() || spec.unit == "1" {
            String::new()
        } else {
            format!(" {}", spec.unit)
        };
        out.push_str(&format!(
            "  {:<28} {}{unit}, {}\n",
            spec.name, spec.default, spec.range
        ));
    }
    out.push_str("Descriptions: ros2 param describe, or launch_scripts/params/sph_fluid.yaml.\n");
    out
}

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
            "--strict-params" => a.strict_params = true,
            "--lifecycle" => a.lifecycle = true,
            "-h" | "--help" => return Err(NodeError::Help(help())),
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
    /// The spacing is the embedded default scene's own: no scene file, no override.
    default_spacing: bool,
}

/// The particle spacing the embedded default scene runs at on the CPU backend when nobody chose
/// one: twice its 1 cm, so an eighth of the particles at twice the time step, and a first run
/// without a GPU shows the dam break fall and splash within a minute.
pub const CPU_DEFAULT_SPACING: f64 = 0.02;

impl Config {
    /// On the CPU backend (`choice` builds it): runs the embedded default scene at
    /// [`CPU_DEFAULT_SPACING`] when its spacing is the scene's own (a scene file or a
    /// `particle_spacing` override is kept as given). Only then does `auto` look for a GPU here.
    /// Returns whether it changed anything.
    pub fn fit_to_backend(&mut self, choice: BackendChoice) -> Result<bool, NodeError> {
        if !self.default_spacing || !choice.runs_on_cpu() {
            return Ok(false);
        }
        let domain = (self.scene.file.domain.min, self.scene.file.domain.max);
        let spacing = msgs::Parameter {
            name: "particle_spacing".into(),
            value: to_wire(&ParamValue::Double(CPU_DEFAULT_SPACING)),
        };
        let mut table = ParamTable::new(self.table.store().clone());
        table
            .set_atomically(&[spacing], false)
            .map_err(NodeError::Override)?;
        // from the embedded file again, so the capacity follows the new count
        let (table, scene) = rebuild(table.store(), Scene::default_scene(), domain)?;
        self.table = table;
        self.scene = scene;
        self.default_spacing = false;
        Ok(true)
    }
}

fn value_str(p: &msgs::Parameter) -> Option<String> {
    (p.value.r#type == msgs::parameter_type::STRING).then(|| p.value.string_value.clone())
}

/// Parses the command line, loads the scene and applies every override; no DDS.
pub fn configure(argv: Vec<String>) -> Result<Config, NodeError> {
    let ros = RosArgs::parse(argv, NODE_NAME)?;
    let app = parse_app_args(&ros.app_args)?;
    let name = node_name(&ros, NODE_NAME)?;
    let overrides = declared(overrides(&app, &ros, &name.fully_qualified_name())?, &app);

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
    let fluid =
        ValidParams::new(scene.params.clone()).map_err(|e| NodeError::Override(e.to_string()))?;
    let domain = (scene.file.domain.min, scene.file.domain.max);
    let store = NodeStore::new(
        fluid,
        NodeSettings::default(),
        domain,
        scene.file.emitters.clone(),
        scene.file.sinks.clone(),
    );
    let mut table = ParamTable::new(store);
    table
        .set_atomically(&overrides, false)
        .map_err(NodeError::Override)?;
    let default_spacing =
        scene_path.is_empty() && !overrides.iter().any(|p| p.name == "particle_spacing");
    let (table, scene) = rebuild(table.store(), scene, domain)?;
    Ok(Config {
        ros,
        app,
        name,
        table,
        scene,
        default_spacing,
    })
}

/// The overrides of declared parameters. The others, a shared params file's keys for other
/// nodes under `/**` say, are warned about once each and dropped, as rclcpp does, unless
/// `--strict-params` (then the table rejects them).
fn declared(overrides: Vec<msgs::Parameter>, app: &AppArgs) -> Vec<msgs::Parameter> {
    if app.strict_params {
        return overrides;
    }
    let (kept, foreign): (Vec<_>, Vec<_>) = overrides
        .into_iter()
        .partition(|p| NodeStore::declares(&p.name));
    let mut names: Vec<&str> = foreign.iter().map(|p| p.name.as_str()).collect();
    names.sort_unstable();
    names.dedup();
    for n in names {
        log::warn!(
            "ignoring the override of '{n}': this node declares no such parameter \
             (--strict-params makes that an error)"
        );
    }
    kept
}

/// `--scene`, `--record`, then the ROS arguments' overrides for `fqn`, in that order.
fn overrides(app: &AppArgs, ros: &RosArgs, fqn: &str) -> Result<Vec<msgs::Parameter>, NodeError> {
    let string = |name: &str, v: &String| msgs::Parameter {
        name: name.into(),
        value: to_wire(&ParamValue::String(v.clone())),
    };
    let mut out: Vec<msgs::Parameter> = app.scene.iter().map(|s| string("scene", s)).collect();
    out.extend(app.record.iter().map(|r| string("record", r)));
    out.extend(ros.overrides(fqn)?);
    Ok(out)
}

/// The scene rebuilt with the store's final parameters, emitters, sinks and room for emitters,
/// and a fresh table whose scene state is that (what a reset goes back to).
fn rebuild(
    store: &NodeStore,
    scene: Scene,
    domain: ([f64; 3], [f64; 3]),
) -> Result<(ParamTable<NodeStore>, Scene), NodeError> {
    let mut file = scene.file;
    file.emitters = store.emitters().to_vec();
    file.sinks = store.sinks().to_vec();
    let params = || Some(FluidParams::clone(&store.fluid));
    let mut scene = Scene::build(file.clone(), params())?;
    if file.capacity.is_none() && store.node.emitter_capacity > 0 {
        file.capacity = Some(scene.positions.len() + store.node.emitter_capacity);
        scene = Scene::build(file, params())?;
    }
    let table = ParamTable::new(NodeStore::new(
        store.fluid.clone(),
        store.node.clone(),
        domain,
        store.emitters().to_vec(),
        store.sinks().to_vec(),
    ));
    Ok((table, scene))
}

/// The start-up/changed-size warning, if one message of the configured cloud can be too big
/// for a stock receiver: the whole cloud, or with `cloud_tile_bytes` > 0 its largest tile.
pub fn cloud_size_warning(settings: &NodeSettings, capacity: usize) -> Option<String> {
    let points = settings.max_cloud_points(capacity);
    let fields = settings.cloud_fields.len();
    let cloud = data_len(points, fields);
    let bytes = match settings.cloud_tile_bytes {
        0 => cloud,
        t => cloud.min(t.max(data_len(1, fields))),
    };
    (bytes > STOCK_RECEIVER_LIMIT).then(|| {
        format!(
            "one fluid/particles message can reach {bytes} bytes ({points} points x {} fields, \
             cloud_tile_bytes {}), more than a stock Fast DDS receiver takes (about \
             {STOCK_RECEIVER_LIMIT} bytes with net.core.rmem_default = 212992): subscribers may \
             receive nothing. Send the cloud in tiles (cloud_tile_bytes:=64000, the default), or on \
             every receiving host run `{SYSCTL_HINT}`, or record with the built-in recorder \
             (record:=DIR)",
            fields,
            settings.cloud_tile_bytes
        )
    })
}
