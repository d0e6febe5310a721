//! What the node publishes: the cloud (`fluid/particles`), `fluid/stats`, `/diagnostics`,
//! (with `publish_clock`) `/clock`, (when the scene has regions) `fluid/fill_levels`, (for each
//! obstacle) `fluid/bodies/<name>/wrench`, and the messages built from a solver
//! [`Snapshot`].
//!
//! Reads: snapshots, settings. Writes: DDS.

use std::time::Duration;

use ros2_client::{
    Context, MessageTypeName, Node, Publisher, QosProfile,
    qos::{Durability, History, WhenFull},
    ros2::{QosPolicies, QosPolicyBuilder, policy::ResourceLimits},
};

use crate::ros::args::{RosArgs, resolve};
use crate::ros::cloud_sender::{CloudCounts, CloudSender};
use crate::ros::discovery::topic_name;
use crate::ros::msgs::{
    self, DiagnosticArray, DiagnosticStatus, FillLevel, FillLevels, FluidStats, Header, KeyValue,
    PointCloud2, Time, Vector3, Wrench, WrenchStamped,
};
use crate::ros::node::{NodeError, dds};
use crate::ros::point_cloud::{data_len, tile_count};
use crate::ros::solver_thread::Snapshot;
use crate::ros::store::NodeSettings;

/// The node's publishers and the names of the recorded topics.
pub struct Publishers {
    /// `fluid/particles`, resolved.
    pub cloud_name: String,
    /// `fluid/stats`, resolved.
    pub stats_name: String,
    /// The cloud, sent as paced tiles by its own thread.
    pub cloud: CloudSender,
    /// The statistics.
    pub stats: Publisher<FluidStats>,
    /// `/diagnostics`.
    pub diagnostics: Publisher<DiagnosticArray>,
    /// `/clock`, with `publish_clock`.
    pub clock: Option<Publisher<msgs::Clock>>,
    /// `fluid/fill_levels`, when the scene has regions.
    pub fill_levels: Option<Publisher<FillLevels>>,
    /// `fluid/voxels` (published while `voxel_size` > 0).
    pub voxels: Publisher<PointCloud2>,
    /// `fluid/bodies/<name>/wrench`, one per obstacle of the scene, in its order.
    pub wrenches: Vec<Publisher<WrenchStamped>>,
}

/// The wrench topic of an obstacle named `name` ([`crate::scene::Obstacle::name`]), before
/// namespacing.
pub fn wrench_topic(name: &str) -> String {
    format!("fluid/bodies/{name}/wrench")
}

fn publisher<M: ros2_client::Message>(
    node: &mut Node,
    name: &str,
    pkg_type: (&str, &str),
    qos: &QosProfile,
) -> Result<Publisher<M>, NodeError> {
    let topic = node
        .create_topic(
            &topic_name(name)?,
            MessageTypeName::new(pkg_type.0, pkg_type.1),
            qos,
        )
        .map_err(dds(name))?;
    node.create_publisher::<M>(&topic, None).map_err(dds(name))
}

/// Most messages the cloud writer keeps for repairs. A reliable reader that lost all of them
/// (stopped for a while) is repaired in about 0.26 s at one per millisecond
/// ([`CLOUD_DEADLINE`]) and then receives again; a longer history would hold it back for longer.
pub const CLOUD_HISTORY_MAX: usize = 256;

/// The cloud writer's offered deadline. RustDDS repairs a reliable reader one large sample per
/// round, with rounds a fifth of the deadline apart (10 ms without one): 5 ms gives a round per
/// millisecond, 64 MB/s of repairs at 64 KB tiles, where 10 ms rounds (6.4 MB/s) repaired a
/// 1 M-point cloud slower than it came. Readers match any offered deadline shorter than the one
/// they request, and every reader that requests none.
pub const CLOUD_DEADLINE: Duration = Duration::from_millis(5);

/// The cloud's QoS and its history in samples: the settings' reliability, volatile, keeping
/// `qos.depth` frames of the tiles that a frame of `capacity` particles needs under the settings
/// at start-up (a change of `cloud_tile_bytes`, `cloud_max_points` or `cloud_fields` at run time
/// that makes more tiles keeps fewer frames), but no more than [`CLOUD_HISTORY_MAX`] messages
/// unless `qos.depth` asks for more. While a reliable reader holds the history full, a write
/// waits at most 10 ms and is then dropped, so that the tiles keep near their schedule.
fn cloud_qos(settings: &NodeSettings, capacity: usize) -> (QosProfile, usize) {
    let points = settings.max_cloud_points(capacity);
    let step = data_len(1, settings.cloud_fields.len());
    let tiles = tile_count(points, step, settings.cloud_tile_bytes);
    let depth = settings
        .qos_depth
        .max(1)
        .saturating_mul(tiles)
        .min(CLOUD_HISTORY_MAX.max(settings.qos_depth));
    let q = QosProfile::publisher_default()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
        .deadline(Some(CLOUD_DEADLINE));
    let q = if settings.best_effort() {
        q.reliability_best_effort()
    } else {
        q.reliability_reliable(WhenFull::Wait(Duration::from_millis(10)))
    };
    (q, depth)
}

/// The cloud's topic, made on the DDS participant so that its QoS carries a resource limit of
/// `max_samples`, which ros2-client's `QosProfile` cannot say. Without one, RustDDS keeps up to
/// 8192 unacknowledged samples for a reliable reader that fell behind and repairs them one per
/// round, slower than new frames come, so that the reader never catches up (measured: a
/// subscriber stopped for 2 s got no complete frame in the next 10 s). With the limit the
/// writer keeps what its history holds and tells the reader that older samples are gone.
/// `name` is resolved (absolute), so its DDS name is ROS 2's `rt` prefix before it.
fn cloud_topic(
    context: &Context,
    name: &str,
    qos: &QosProfile,
    max_samples: usize,
) -> Result<rustdds::Topic, NodeError> {
    topic_name(name)?;
    let dds_name = format!("rt{name}");
    let max = i32::try_from(max_samples).unwrap_or(i32::MAX);
    let limits = QosPolicyBuilder::new()
        .resource_limits(ResourceLimits {
            max_samples: max,
            max_instances: 1,
            max_samples_per_instance: max,
        })
        .build();
    let policies = QosPolicies::from(qos).modify_by(&limits);
    context
        .domain_participant()
        .create_topic(
            dds_name,
            MessageTypeName::new("sensor_msgs", "PointCloud2").dds_msg_type(),
            &policies,
            rustdds::TopicKind::NoKey,
        )
        .map_err(dds(name))
}

impl Publishers {
    /// Creates every publisher, with the command line's remaps under namespace `ns`;
    /// `fluid/fill_levels` only when `regions` is true, one wrench topic per name in `bodies`
    /// (the obstacles', in the scene's order), and the cloud's history for a scene of
    /// `capacity` particles.
    pub fn create(
        (context, node): (&Context, &mut Node),
        ros: &RosArgs,
        ns: &str,
        settings: &NodeSettings,
        (regions, bodies, capacity): (bool, &[String], usize),
    ) -> Result<Publishers, NodeError> {
        // Resolved here, absolute: ros2-client 0.12.1 resolves a relative name under the root
        // namespace to `//name`, which no ROS peer matches.
        let cloud_name = resolve(ros.remap("fluid/particles", ns), ns);
        let stats_name = resolve(ros.remap("fluid/stats", ns), ns);
        let diag_name = resolve(ros.remap("/diagnostics", ns), ns);
        let stats_qos = QosProfile::publisher_default()
            .reliability_reliable(WhenFull::DEFAULT)
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 10 });
        let cloud_type = ("sensor_msgs", "PointCloud2");
        let (cloud_qos, cloud_depth) = cloud_qos(settings, capacity);
        let topic = cloud_topic(context, &cloud_name, &cloud_qos, cloud_depth)?;
        let cloud = node
            .create_publisher::<PointCloud2>(&topic, None)
            .map_err(dds(&cloud_name))?;
        let cloud = CloudSender::new(cloud)?;
        let stats_type = ("sph_fluid_msgs", "FluidStats");
        let stats = publisher(node, &stats_name, stats_type, &stats_qos)?;
        let diag_type = ("diagnostic_msgs", "DiagnosticArray");
        let diagnostics = publisher(node, &diag_name, diag_type, &stats_qos)?;
        let clock = if settings.publish_clock {
            let q = QosProfile::publisher_default().history(History::KeepLast { depth: 1 });
            Some(publisher(node, "/clock", ("rosgraph_msgs", "Clock"), &q)?)
        } else {
            None
        };
        let voxels_name = resolve(ros.remap("fluid/voxels", ns), ns);
        let voxels = publisher(node, &voxels_name, cloud_type, &stats_qos)?;
        let fill_levels = if regions {
            let name = resolve(ros.remap("fluid/fill_levels", ns), ns);
            let ty = ("sph_fluid_msgs", "FillLevels");
            Some(publisher(node, &name, ty, &stats_qos)?)
        } else {
            None
        };
        let wrench_type = ("geometry_msgs", "WrenchStamped");
        let wrenches = bodies
            .iter()
            .map(|b| {
                let name = resolve(ros.remap(&wrench_topic(b), ns), ns);
                publisher(node, &name, wrench_type, &stats_qos)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Publishers {
            cloud_name,
            stats_name,
            cloud,
            stats,
            diagnostics,
            clock,
            fill_levels,
            voxels,
            wrenches,
        })
    }
}

/// The `fluid/stats` message of a snapshot.
pub fn stats_msg(s: &Snapshot, header: Header, frame: u64, published: usize) -> FluidStats {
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
        measured_density_error: s.last.measured_density_error_pct as f32,
        measured_density_error_max: s.last.measured_density_error_max_pct as f32,
        cap_hits: s.cap_hits,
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

/// The `fluid/fill_levels` message: the fill of every region in the snapshot's frame, at
/// particle spacing `dp` (m).
pub fn fill_levels_msg(
    s: &Snapshot,
    header: Header,
    regions: &[crate::regions::Region],
    dp: f64,
) -> FillLevels {
    let fills = crate::regions::measure(regions, &s.frame.pos, s.frame.n, dp);
    FillLevels {
        header,
        regions: regions
            .iter()
            .zip(fills)
            .map(|(r, f)| FillLevel {
                name: r.name.clone(),
                particles: f.particles,
                volume: f.volume,
                fill_fraction: f.fraction,
                level: f.level,
            })
            .collect(),
    }
}

/// The `fluid/bodies/<name>/wrench` messages of a snapshot, one per obstacle: the force
/// (N) and torque (N·m) of the fluid on it, in the axes of `header.frame_id` (the world frame),
/// the torque about that frame's origin as WrenchStamped expects (shifted from the obstacle's
/// centre `c`: τ + c × F).
pub fn wrench_msgs(
    s: &Snapshot,
    header: &Header,
    obstacles: &[crate::scene::Obstacle],
) -> Vec<WrenchStamped> {
    let v = |a: glam::Vec3| Vector3 {
        x: f64::from(a.x),
        y: f64::from(a.y),
        z: f64::from(a.z),
    };
    s.wrenches
        .iter()
        .zip(obstacles)
        .map(|(w, o)| {
            let c = crate::bodies::centre(o);
            WrenchStamped {
                header: header.clone(),
                wrench: Wrench {
                    force: v(w.force),
                    torque: v(w.torque + c.cross(w.force)),
                },
            }
        })
        .collect()
}

/// One value of a diagnostic status.
fn kv(key: &str, value: impl ToString) -> KeyValue {
    KeyValue {
        key: key.to_string(),
        value: value.to_string(),
    }
}

/// The cloud's part of `/diagnostics`: the sender's counts now and at the last report, and the
/// last frame's size.
#[derive(Debug, Clone, Copy, Default)]
pub struct CloudReport {
    /// [`CloudSender::counts`] now.
    pub now: CloudCounts,
    /// The same at the last report.
    pub before: CloudCounts,
    /// Points of the last frame.
    pub points: usize,
    /// Messages (tiles) of the last frame.
    pub messages: usize,
}

impl CloudReport {
    /// The cloud's status: WARN while frames are skipped or writes fail (since the last report),
    /// with what to do about it; OK with the frame's size otherwise.
    fn status(&self, node: &str) -> DiagnosticStatus {
        let skipped = self.now.skipped - self.before.skipped;
        let failed = self.now.failed - self.before.failed;
        let mut why = Vec::new();
        if skipped > 0 {
            why.push(format!(
                "{skipped} frame(s) skipped: a frame takes longer to send than the publish period \
                 (lower cloud_max_points or publish_rate)"
            ));
        }
        if failed > 0 {
            why.push(format!(
                "{failed} message(s) not sent: a reliable subscriber is not acknowledging"
            ));
        }
        let (level, message) = if why.is_empty() {
            (
                DiagnosticStatus::OK,
                format!(
                    "{} points a frame in {} message(s)",
                    self.points, self.messages
                ),
            )
        } else {
            (DiagnosticStatus::WARN, why.join("; "))
        };
        DiagnosticStatus {
            level,
            name: format!("{}: cloud", node.trim_start_matches('/')),
            message,
            hardware_id: String::new(),
            values: vec![
                kv("points_per_frame", self.points),
                kv("messages_per_frame", self.messages),
                kv("frames", self.now.frames),
                kv("frames_skipped", self.now.skipped),
                kv("messages_sent", self.now.sent),
                kv("messages_failed", self.now.failed),
            ],
        }
    }
}

/// The `/diagnostics` message of a snapshot and the cloud's report: the solver's status, then
/// the cloud's.
pub fn diagnostics(s: &Snapshot, cloud: &CloudReport, stamp: Time, node: &str) -> DiagnosticArray {
    let (level, message) = if let Some(f) = &s.failure {
        (DiagnosticStatus::ERROR, f.clone())
    } else if s.paused {
        (DiagnosticStatus::OK, "paused".to_string())
    } else if let Some(r) = &s.reverted {
        // until the next reset: a value the user set did not hold
        (DiagnosticStatus::WARN, r.clone())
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
    DiagnosticArray {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        status: vec![
            DiagnosticStatus {
                level,
                name: format!("{}: solver", node.trim_start_matches('/')),
                message,
                hardware_id: s.backend.to_string(),
                values: vec![
                    kv("sim_time_s", format!("{:.6}", s.frame.t)),
                    kv("steps", s.frame.steps),
                    kv("particles", s.frame.n),
                    kv("capacity", s.capacity),
                    kv("step_time_ms", format!("{:.3}", s.last.wall_ms)),
                    kv("dt_s", format!("{:.3e}", s.last.dt)),
                    kv("realtime_factor", format!("{:.4}", s.realtime_factor)),
                    kv("time_scale", s.time_scale),
                    kv(
                        "density_error_pct",
                        format!("{:.4}", s.last.density_error_pct),
                    ),
                    kv(
                        "measured_density_error_pct",
                        format!("{:.4}", s.last.measured_density_error_pct),
                    ),
                    kv(
                        "measured_density_error_max_pct",
                        format!("{:.4}", s.last.measured_density_error_max_pct),
                    ),
                    kv("cap_hits", s.cap_hits),
                    kv("escapes", s.escapes),
                    kv("wall_contacts", s.wall_contacts),
                    kv("solver", &s.solver),
                    kv("linear_solver", &s.linear_solver),
                ],
            },
            cloud.status(node),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cloud's status warns while frames are skipped or writes fail since the last report,
    /// and is OK again in the next report without new ones; the totals stay in its values.
    #[test]
    fn the_cloud_status_warns_while_frames_are_skipped_or_writes_fail() {
        let counts = |frames, skipped, sent, failed| CloudCounts {
            frames,
            skipped,
            sent,
            failed,
        };
        let mut r = CloudReport {
            now: counts(30, 0, 210, 0),
            before: counts(0, 0, 0, 0),
            points: 25_000,
            messages: 7,
        };
        let ok = r.status("/sph_fluid");
        assert_eq!(ok.level, DiagnosticStatus::OK);
        assert_eq!(ok.name, "sph_fluid: cloud");
        assert_eq!(ok.message, "25000 points a frame in 7 message(s)");
        r.before = r.now;
        r.now = counts(60, 2, 390, 15);
        let warn = r.status("/sph_fluid");
        assert_eq!(warn.level, DiagnosticStatus::WARN);
        assert!(
            warn.message.contains("2 frame(s) skipped"),
            "{}",
            warn.message
        );
        assert!(
            warn.message.contains("15 message(s) not sent"),
            "{}",
            warn.message
        );
        let value = |k: &str| {
            warn.values
                .iter()
                .find(|kv| kv.key == k)
                .map(|kv| kv.value.clone())
        };
        assert_eq!(value("frames_skipped").as_deref(), Some("2"));
        assert_eq!(value("messages_failed").as_deref(), Some("15"));
        assert_eq!(value("messages_per_frame").as_deref(), Some("7"));
        r.before = r.now;
        assert_eq!(
            r.status("/sph_fluid").level,
            DiagnosticStatus::OK,
            "recovered"
        );
    }
}
