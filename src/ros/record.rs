//! The built-in recorder: every published cloud and stats message into a rosbag2 bag (MCAP
//! storage), without DDS, so clouds too big for a stock DDS receiver can still be recorded.
//!
//! Owns: the rosbag2 MCAP layout (ROS.md): header profile `ros2`; schemas named like
//! `sensor_msgs/msg/PointCloud2`, encoding `ros2msg`, data = the `.msg` text with each dependency
//! appended after a line of 80 `=` and `MSG: pkg/Type`; channels with message encoding `cdr` and
//! metadata `offered_qos_profiles`; messages stamped in ns (log = publish time) whose payload is
//! the CDR with its 4-byte encapsulation header; a `rosbag2` metadata record; and
//! `metadata.yaml` beside the `.mcap`, whose QoS text is the channel's (rosbags pairs the two
//! only when they agree).
//! Reads: messages. Writes: `<dir>/<dir name>_0.mcap` and `<dir>/metadata.yaml`.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::ros::msgs::{FluidStats, PointCloud2};

/// Recorder errors.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// File system.
    #[error("recorder: {path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// MCAP writing.
    #[error("recorder: mcap: {0}")]
    Mcap(#[from] mcap::McapError),
    /// CDR serialisation.
    #[error("recorder: cdr: {0}")]
    Cdr(String),
}

const SEP: &str =
    "================================================================================";

const TIME_MSG: &str = "int32 sec\nuint32 nanosec\n";
const HEADER_MSG: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const POINT_FIELD_MSG: &str = "uint8 INT8    = 1\nuint8 UINT8   = 2\nuint8 INT16   = 3\nuint8 UINT16  = 4\n\
uint8 INT32   = 5\nuint8 UINT32  = 6\nuint8 FLOAT32 = 7\nuint8 FLOAT64 = 8\n\
string name\nuint32 offset\nuint8  datatype\nuint32 count\n";
const POINT_CLOUD2_MSG: &str = "std_msgs/Header header\nuint32 height\nuint32 width\n\
PointField[] fields\nbool    is_bigendian\nuint32  point_step\nuint32  row_step\nuint8[] data\nbool is_dense\n";
/// The project's FluidStats definition (msg/).
pub const FLUID_STATS_MSG: &str = include_str!("../../msg/msg/FluidStats.msg");

/// A `.msg` text with its dependencies, as rosbag2 stores it in an MCAP schema.
fn schema_text(main: &str, deps: &[(&str, &str)]) -> String {
    let mut s = main.trim_end().to_string();
    s.push('\n');
    for (name, text) in deps {
        s.push_str(SEP);
        s.push_str("\nMSG: ");
        s.push_str(name);
        s.push('\n');
        s.push_str(text.trim_end());
        s.push('\n');
    }
    s
}

/// The rosbag2 QoS profile list (YAML) of a publisher.
pub fn qos_yaml(reliable: bool, depth: usize) -> String {
    let reliability = if reliable { "reliable" } else { "best_effort" };
    let inf = "\n    sec: 2147483647\n    nsec: 4294967295";
    format!(
        "- history: keep_last\n  depth: {depth}\n  reliability: {reliability}\n  durability: volatile\n  \
         deadline:{inf}\n  lifespan:{inf}\n  liveliness: automatic\n  liveliness_lease_duration:{inf}\n  \
         avoid_ros_namespace_conventions: false"
    )
}

/// CDR (little-endian, with the 4-byte encapsulation header) of a message.
pub fn to_cdr<T: Serialize>(msg: &T) -> Result<Vec<u8>, RecordError> {
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(msg)
        .map_err(|e| RecordError::Cdr(e.to_string()))?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
    out.extend_from_slice(&body);
    Ok(out)
}

struct Topic {
    name: String,
    ty: &'static str,
    qos: String,
    channel: u16,
    count: u64,
}

/// An open bag.
pub struct Recorder {
    dir: PathBuf,
    file_name: String,
    writer: mcap::Writer<BufWriter<File>>,
    topics: Vec<Topic>,
    first_ns: Option<u64>,
    last_ns: u64,
    seq: u32,
}

const CLOUD: usize = 0;
const STATS: usize = 1;

/// The bag's two channels, with their schemas and offered QoS.
fn add_topics(
    writer: &mut mcap::Writer<BufWriter<File>>,
    cloud_topic: &str,
    stats_topic: &str,
    reliable: bool,
    depth: usize,
) -> Result<Vec<Topic>, RecordError> {
    let mut topics = Vec::new();
    let time = ("builtin_interfaces/Time", TIME_MSG);
    let header = ("std_msgs/Header", HEADER_MSG);
    let defs: [(&str, &'static str, String, String); 2] = [
        (
            cloud_topic,
            "sensor_msgs/msg/PointCloud2",
            schema_text(
                POINT_CLOUD2_MSG,
                &[header, time, ("sensor_msgs/PointField", POINT_FIELD_MSG)],
            ),
            qos_yaml(reliable, depth),
        ),
        (
            stats_topic,
            "sph_fluid_msgs/msg/FluidStats",
            schema_text(FLUID_STATS_MSG, &[header, time]),
            qos_yaml(true, 10),
        ),
    ];
    for (name, ty, text, qos) in defs {
        let schema = writer.add_schema(ty, "ros2msg", text.as_bytes())?;
        let meta = BTreeMap::from([("offered_qos_profiles".to_string(), qos.clone())]);
        let channel = writer.add_channel(schema, name, "cdr", &meta)?;
        topics.push(Topic {
            name: name.to_string(),
            ty,
            qos,
            channel,
            count: 0,
        });
    }
    Ok(topics)
}

impl Recorder {
    /// Creates the bag directory `dir` (it must not exist, as with `ros2 bag record -o`) for the
    /// two topics, with the clouds' QoS.
    pub fn create(
        dir: &Path,
        cloud_topic: &str,
        stats_topic: &str,
        reliable: bool,
        depth: usize,
    ) -> Result<Recorder, RecordError> {
        let io = |source| RecordError::Io {
            path: dir.display().to_string(),
            source,
        };
        if dir.exists() {
            return Err(io(std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                "the bag directory already exists",
            )));
        }
        std::fs::create_dir_all(dir).map_err(io)?;
        let base = dir
            .file_name()
            .map_or_else(|| "bag".to_string(), |n| n.to_string_lossy().into_owned());
        let file_name = format!("{base}_0.mcap");
        let path = dir.join(&file_name);
        let file = File::create(&path).map_err(|source| RecordError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let opts = mcap::WriteOptions::new()
            .profile("ros2")
            .library("sph_fluid")
            .compression(None);
        let mut writer = mcap::Writer::with_options(BufWriter::new(file), opts)?;
        let topics = add_topics(&mut writer, cloud_topic, stats_topic, reliable, depth)?;
        Ok(Recorder {
            dir: dir.to_path_buf(),
            file_name,
            writer,
            topics,
            first_ns: None,
            last_ns: 0,
            seq: 0,
        })
    }

    fn write(&mut self, which: usize, stamp_ns: u64, payload: &[u8]) -> Result<(), RecordError> {
        self.seq = self.seq.wrapping_add(1);
        let t = &mut self.topics[which];
        let header = mcap::records::MessageHeader {
            channel_id: t.channel,
            sequence: self.seq,
            log_time: stamp_ns,
            publish_time: stamp_ns,
        };
        self.writer.write_to_known_channel(&header, payload)?;
        t.count += 1;
        self.first_ns = Some(self.first_ns.map_or(stamp_ns, |f| f.min(stamp_ns)));
        self.last_ns = self.last_ns.max(stamp_ns);
        Ok(())
    }

    /// Records one cloud, received (logged) at `ns` since the epoch.
    pub fn cloud(&mut self, ns: u64, msg: &PointCloud2) -> Result<(), RecordError> {
        let cdr = to_cdr(msg)?;
        self.write(CLOUD, ns, &cdr)
    }

    /// Records one stats message.
    pub fn stats(&mut self, ns: u64, msg: &FluidStats) -> Result<(), RecordError> {
        let cdr = to_cdr(msg)?;
        self.write(STATS, ns, &cdr)
    }

    /// Messages written so far.
    pub fn count(&self) -> u64 {
        self.topics.iter().map(|t| t.count).sum()
    }

    fn metadata_yaml(&self) -> String {
        let start = self.first_ns.unwrap_or(0);
        let duration = self.last_ns.saturating_sub(start);
        let indent = |s: &str, n: usize| {
            s.lines()
                .map(|l| format!("{}{l}", " ".repeat(n)))
                .collect::<Vec<_>>()
                .join("\n")
        };
        let mut topics = String::new();
        for t in &self.topics {
            topics.push_str(&format!(
                "  - message_count: {}\n    topic_metadata:\n      name: {}\n      offered_qos_profiles:\n{}\n      \
                 serialization_format: cdr\n      type: {}\n      type_description_hash: ''\n",
                t.count,
                t.name,
                indent(&t.qos, 8),
                t.ty
            ));
        }
        format!(
            "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  duration:\n    nanoseconds: {duration}\n  \
             starting_time:\n    nanoseconds_since_epoch: {start}\n  message_count: {count}\n  topics_with_message_count:\n{topics}  \
             compression_format: ''\n  compression_mode: ''\n  relative_file_paths:\n  - {file}\n  files:\n  - path: {file}\n    \
             starting_time:\n      nanoseconds_since_epoch: {start}\n    duration:\n      nanoseconds: {duration}\n    \
             message_count: {count}\n  custom_data: ~\n  ros_distro: kilted\n",
            count = self.count(),
            file = self.file_name,
        )
    }

    /// Writes the `rosbag2` metadata record, the MCAP summary and `metadata.yaml`. Returns the
    /// number of messages written.
    pub fn finish(mut self) -> Result<u64, RecordError> {
        let yaml = self.metadata_yaml();
        let meta = mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: BTreeMap::from([("serialized_metadata".to_string(), yaml.clone())]),
        };
        self.writer.write_metadata(&meta)?;
        self.writer.finish()?;
        let path = self.dir.join("metadata.yaml");
        std::fs::write(&path, yaml).map_err(|source| RecordError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Ok(self.count())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::Header;

    #[test]
    fn writes_a_bag_that_mcap_reads_back() {
        let dir = std::env::temp_dir().join(format!("sph_fluid_record_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut r =
            Recorder::create(&dir, "/fluid/particles", "/fluid/stats", true, 5).expect("create");
        let cloud = PointCloud2 {
            header: Header {
                frame_id: "world".into(),
                ..Default::default()
            },
            height: 1,
            ..Default::default()
        };
        for i in 0..3u64 {
            r.cloud(1_000 + i, &cloud).expect("cloud");
            r.stats(
                1_000 + i,
                &FluidStats {
                    frame: i + 1,
                    ..Default::default()
                },
            )
            .expect("stats");
        }
        assert!(
            Recorder::create(&dir, "/a", "/b", true, 1).is_err(),
            "an existing bag is not overwritten"
        );
        assert_eq!(r.finish().expect("finish"), 6);
        let bytes = std::fs::read(dir.join(format!(
                "{}_0.mcap",
                dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
            )))
        .expect("mcap file");
        let msgs: Vec<_> = mcap::MessageStream::new(&bytes)
            .expect("stream")
            .collect::<Result<_, _>>()
            .expect("messages");
        assert_eq!(msgs.len(), 6);
        assert_eq!(msgs[0].channel.topic, "/fluid/particles");
        assert_eq!(&msgs[0].data[..4], &[0, 1, 0, 0]);
        let schema = msgs[1].channel.schema.as_ref().expect("schema");
        assert_eq!(
            (schema.name.as_str(), schema.encoding.as_str()),
            ("sph_fluid_msgs/msg/FluidStats", "ros2msg")
        );
        assert!(
            String::from_utf8_lossy(&schema.data)
                .contains(&format!("{SEP}\nMSG: std_msgs/Header\n"))
        );
        let yaml = std::fs::read_to_string(dir.join("metadata.yaml")).expect("metadata.yaml");
        let parsed: serde_yaml_ng::Value = serde_yaml_ng::from_str(&yaml).expect("valid YAML");
        assert_eq!(
            parsed["rosbag2_bagfile_information"]["message_count"].as_u64(),
            Some(6)
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
