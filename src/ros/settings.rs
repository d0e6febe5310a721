//! The node's own settings (publishing, clock, recording, threads): one row each, through the
//! same [`param_table!`](crate::params) macro as the fluid parameters, so a setting's name, type,
//! default, range and description are declared once.
//!
//! Owns: [`NodeSettings`] and [`NODE_PARAMS`]. An accepted change reaches the publisher loop and
//! the solver thread as the whole typed [`NodeSettings`] (`store::Effect::Node`).
//! Reads: nothing. Writes: nothing.

use crate::params::{ParamRange, param_table};
use crate::ros::point_cloud::{CLOUD_FIELDS, CloudError, CloudField, parse_fields};

/// Which particles the cloud shows: every particle, or those at the free surface.
pub const CLOUD_MODES: &[&str] = &["all", "surface"];

/// QoS reliability choices of the cloud publisher.
pub const RELIABILITY: &[&str] = &["reliable", "best_effort"];

/// Step backends the node can run on (`crate::choice::BackendChoice`).
pub const BACKENDS: &[&str] = &["auto", "gpu", "cpu"];

const STOCK_CLOUD_FIELDS: [&str; 4] = ["x", "y", "z", "speed"];

param_table! {
    /// The node's settings, typed; see the module docs.
    #[derive(Debug, Clone, PartialEq)]
    pub struct NodeSettings in NODE_PARAMS {
    scene: String = "", unit "", range ParamRange::None, runtime false,
        "Scene file (YAML) to simulate; empty = the embedded default dam break";
    publish_rate: f64 = 30.0, unit "Hz", range ParamRange::Float { min: 0.1, max: 120.0 }, runtime true,
        "Rate of the fluid/particles PointCloud2 and fluid/stats timer";
    cloud_fields: Vec<String> = STOCK_CLOUD_FIELDS.map(String::from).to_vec(), shown "[x, y, z, speed]", unit "",
        range ParamRange::Choices(CLOUD_FIELDS), runtime true,
        "Float32 fields of the published cloud, in order";
    cloud_mode: String = "all", unit "", range ParamRange::Choices(CLOUD_MODES), runtime true,
        "Which particles the cloud shows: all, or surface (the free surface: the solver then flags it each step, stage surface); either is decimated to cloud_max_points";
    cloud_max_points: usize = 100_000, unit "1", range ParamRange::Int { min: 0, max: 100_000_000 }, runtime true,
        "Most points per frame of the cloud (decimated by particle id, stable from frame to frame); 0 = every particle. The default arrives whole at 30 Hz at a stock receiver's buffers, in tiles (cloud_tile_bytes)";
    cloud_tile_bytes: usize = 64000, unit "B", range ParamRange::Int { min: 0, max: 16_777_216 }, runtime true,
        "Largest fluid/particles message (bytes of point data). A bigger cloud goes out as interleaved tiles with the frame's header, each an even subsample of the whole, paced over most of the publish period, so that a stock receiver (rmem_default 212992) keeps up; 0 = the whole cloud in one message";
    voxel_size: f64 = 0.0, unit "m", range ParamRange::Float { min: 0.0, max: 10.0 }, runtime true,
        "Edge of the cubes of fluid/voxels (a PointCloud2 of the occupied voxels' centres with a fill field: liquid volume over the voxel's volume), on a lattice from the domain's lower corner; 0 = off";
    frame_id: String = "world", unit "", range ParamRange::None, runtime true,
        "frame_id of the published cloud and stats";
    qos_reliability as "qos.reliability": String = "reliable", unit "", range ParamRange::Choices(RELIABILITY), runtime false,
        "Reliability of the fluid/particles publisher (best_effort never stalls after a drop)";
    qos_depth as "qos.depth": usize = 5, unit "1", range ParamRange::Int { min: 1, max: 1000 }, runtime false,
        "History depth (keep-last) of the fluid/particles publisher";
    use_sim_time: bool = false, unit "", range ParamRange::None, runtime true,
        "Stamp with simulated time (the node's own with publish_clock, else /clock) instead of the system clock";
    publish_clock: bool = false, unit "", range ParamRange::None, runtime false,
        "Publish the simulated time on /clock (rosgraph_msgs/Clock) with every frame";
    record: String = "", unit "", range ParamRange::None, runtime false,
        "Record every published cloud and stats message to this rosbag2 (MCAP) directory; empty = off";
    backend: String = "auto", unit "", range ParamRange::Choices(BACKENDS), runtime false,
        "What runs the steps: auto = the GPU (wgpu) when there is a real one, else the CPU (faster than a CPU-emulated Vulkan); gpu = wgpu on any adapter, or fail at start-up; cpu = the CPU reference";
    solver_threads: usize = 0, unit "1", range ParamRange::Int { min: 0, max: 256 }, runtime false,
        "Worker threads of the CPU solver; 0 = all cores but one (the ROS side keeps one)";
    emitter_capacity: usize = 50000, unit "1", range ParamRange::Int { min: 0, max: 50_000_000 }, runtime false,
        "Particle slots kept free for emitters added at run time, when the scene sets no capacity";
    }
}

impl NodeSettings {
    /// The table row of a setting.
    pub fn spec(name: &str) -> Option<&'static crate::params::ParamSpec> {
        NODE_PARAMS.iter().find(|s| s.name == name)
    }

    /// What the ranges cannot say: the cloud fields form a cloud (at least one, no repeats).
    pub fn check_relations(&self) -> Result<(), String> {
        self.fields()
            .map(|_| ())
            .map_err(|e| format!("parameter 'cloud_fields': {e}"))
    }

    /// The typed cloud fields.
    pub fn fields(&self) -> Result<Vec<CloudField>, CloudError> {
        parse_fields(&self.cloud_fields)
    }

    /// `cloud_mode` is `surface`: the solver flags the free surface and the cloud shows it.
    pub fn surface_cloud(&self) -> bool {
        self.cloud_mode == CLOUD_MODES[1]
    }

    /// `qos.reliability` is `best_effort`.
    pub fn best_effort(&self) -> bool {
        self.qos_reliability == RELIABILITY[1]
    }

    /// The most points one frame of the cloud carries in a scene of `capacity` particles
    /// (`cloud_max_points`, 0 = every particle).
    pub fn max_cloud_points(&self, capacity: usize) -> usize {
        match self.cloud_max_points {
            0 => capacity,
            m => m.min(capacity),
        }
    }

    /// Worker threads of the CPU solver (`solver_threads`, 0 = all cores but one).
    pub fn threads(&self) -> usize {
        if self.solver_threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get().saturating_sub(1).max(1))
        } else {
            self.solver_threads
        }
    }
}
