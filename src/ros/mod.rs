//! The ROS 2 node: `sph_fluid_node` publishes the fluid as `sensor_msgs/PointCloud2`, serves its
//! parameters with real descriptors, and takes emitters, reset and pause as services.
//!
//! ```text
//! --ros-args, params files, scene ──► config::configure (no DDS yet: bad input fails here)
//!                                        │
//! parameter services ──► store::NodeStore ──Effect──► solver_thread (owns Simulation)
//!  (the one range check)   (atomic)   (typed: ValidParams,     │ Snapshot (watch)
//!                                      NodeSettings)           │
//!               node::run timer at publish_rate ◄──────────────┘ (and NodeSettings, watch)
//!                 ├─► fluid/particles (point_cloud), fluid/stats, /clock ──► record (MCAP)
//!                 └─► /diagnostics (1 Hz)
//! ```
//! Modules: [`args`] (`--ros-args`, params files), [`msgs`] (serde twins of the interfaces),
//! [`point_cloud`] (sent in paced tiles by [`cloud_sender`]), [`parameters`] (the six services), [`store`] (what they serve: [`settings`],
//! [`dynamic`] emitters and sinks, [`params_file`]),
//! [`services`] (reset, pause, emitters), [`lifecycle`] (the managed mode), [`solver_thread`], [`record`] (rosbag2 MCAP),
//! [`logging`] (`/rosout`), [`node`] ([`config`], [`discovery`], [`clock`], [`publishers`]).
//!
//! The distro is Kilted (ros2-client feature `kilted`): the real peers the tests run against are
//! the Kilted rclpy wheels, and nothing the node uses differs on the wire from Jazzy.

pub mod args;
pub mod clock;
pub mod cloud_sender;
pub mod config;
pub mod discovery;
pub mod dynamic;
pub mod lifecycle;
pub mod logging;
pub mod msgs;
pub mod node;
pub mod parameters;
pub mod params_file;
pub mod point_cloud;
pub mod publishers;
pub mod record;
pub mod services;
pub mod settings;
pub mod solver_thread;
pub mod store;
