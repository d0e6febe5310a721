//! The serde twins in `ros::msgs` must have the `.msg` fields in `.msg` order. Field names come
//! from serde's derive (a Deserializer that records `deserialize_struct`'s field list); the .msg
//! side from the project's interface package, and from the venv's share/ for standard types when
//! the venv is there (set VENV to point elsewhere).

use std::path::{Path, PathBuf};

use ros_probe::ros::msgs;
use serde::de::{self, Deserialize, Visitor};

#[derive(Debug)]
struct Captured(Vec<&'static str>);
impl std::fmt::Display for Captured {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.0)
    }
}
impl std::error::Error for Captured {}
impl de::Error for Captured {
    fn custom<T: std::fmt::Display>(_: T) -> Self {
        Captured(Vec::new())
    }
}

struct FieldLister;
impl<'de> de::Deserializer<'de> for FieldLister {
    type Error = Captured;
    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Captured> {
        Err(Captured(Vec::new()))
    }
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Captured> {
        Err(Captured(fields.to_vec()))
    }
    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option
        unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier ignored_any
    }
}

fn serde_fields<'de, T: Deserialize<'de>>() -> Vec<String> {
    match T::deserialize(FieldLister) {
        Err(Captured(f)) => f
            .iter()
            .map(|s| s.strip_prefix("r#").unwrap_or(s).to_string())
            .collect(),
        Ok(_) => Vec::new(),
    }
}

/// Field names of a .msg (or one half of a .srv); comments and constants (`TYPE NAME=VALUE`)
/// skipped, defaults (`TYPE NAME VALUE`) allowed.
fn msg_fields(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let l = line.split('#').next().unwrap_or("").trim();
        let Some((_ty, rest)) = l.split_once(char::is_whitespace) else {
            continue;
        };
        let rest = rest.trim_start();
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() || rest[name.len()..].trim_start().starts_with('=') {
            continue;
        }
        out.push(name);
    }
    out
}

fn check(path: &Path, half: usize, got: Vec<String>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut parts = vec![String::new()];
    for line in text.lines() {
        if line.trim() == "---" {
            parts.push(String::new());
        } else if let Some(last) = parts.last_mut() {
            last.push_str(line);
            last.push('\n');
        }
    }
    let want = msg_fields(parts.get(half).map_or("", String::as_str));
    assert_eq!(got, want, "{} (part {half})", path.display());
}

#[test]
fn fluid_stats_matches_project_msg() {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("interop/sph_fluid_msgs/msg/FluidStats.msg");
    check(&p, 0, serde_fields::<msgs::FluidStats>());
}

#[test]
fn standard_twins_match_installed_msgs() {
    let venv = std::env::var("VENV").unwrap_or_else(|_| "/work/scratch/ros-venv".into());
    let share = PathBuf::from(venv).join("share");
    if !share.is_dir() {
        eprintln!("skipping: no {}", share.display());
        return;
    }
    let cases: Vec<(&str, usize, Vec<String>)> = vec![
        (
            "builtin_interfaces/msg/Time.msg",
            0,
            serde_fields::<msgs::Time>(),
        ),
        ("std_msgs/msg/Header.msg", 0, serde_fields::<msgs::Header>()),
        (
            "sensor_msgs/msg/PointField.msg",
            0,
            serde_fields::<msgs::PointField>(),
        ),
        (
            "sensor_msgs/msg/PointCloud2.msg",
            0,
            serde_fields::<msgs::PointCloud2>(),
        ),
        (
            "std_srvs/srv/SetBool.srv",
            0,
            serde_fields::<msgs::SetBoolRequest>(),
        ),
        (
            "std_srvs/srv/SetBool.srv",
            1,
            serde_fields::<msgs::SetBoolResponse>(),
        ),
        (
            "std_srvs/srv/Trigger.srv",
            1,
            serde_fields::<msgs::TriggerResponse>(),
        ),
        (
            "rcl_interfaces/msg/ParameterValue.msg",
            0,
            serde_fields::<msgs::ParameterValue>(),
        ),
        (
            "rcl_interfaces/msg/Parameter.msg",
            0,
            serde_fields::<msgs::Parameter>(),
        ),
        (
            "rcl_interfaces/msg/ParameterDescriptor.msg",
            0,
            serde_fields::<msgs::ParameterDescriptor>(),
        ),
        (
            "rcl_interfaces/msg/FloatingPointRange.msg",
            0,
            serde_fields::<msgs::FloatingPointRange>(),
        ),
        (
            "rcl_interfaces/msg/IntegerRange.msg",
            0,
            serde_fields::<msgs::IntegerRange>(),
        ),
        (
            "rcl_interfaces/msg/SetParametersResult.msg",
            0,
            serde_fields::<msgs::SetParametersResult>(),
        ),
        (
            "rcl_interfaces/msg/ParameterEvent.msg",
            0,
            serde_fields::<msgs::ParameterEvent>(),
        ),
        (
            "rcl_interfaces/msg/ListParametersResult.msg",
            0,
            serde_fields::<msgs::ListParametersResult>(),
        ),
        (
            "rcl_interfaces/srv/ListParameters.srv",
            0,
            serde_fields::<msgs::ListParametersRequest>(),
        ),
        (
            "rcl_interfaces/srv/ListParameters.srv",
            1,
            serde_fields::<msgs::ListParametersResponse>(),
        ),
        (
            "rcl_interfaces/srv/GetParameters.srv",
            0,
            serde_fields::<msgs::NamesRequest>(),
        ),
        (
            "rcl_interfaces/srv/GetParameters.srv",
            1,
            serde_fields::<msgs::GetParametersResponse>(),
        ),
        (
            "rcl_interfaces/srv/GetParameterTypes.srv",
            1,
            serde_fields::<msgs::GetParameterTypesResponse>(),
        ),
        (
            "rcl_interfaces/srv/SetParameters.srv",
            0,
            serde_fields::<msgs::SetParametersRequest>(),
        ),
        (
            "rcl_interfaces/srv/SetParameters.srv",
            1,
            serde_fields::<msgs::SetParametersResponse>(),
        ),
        (
            "rcl_interfaces/srv/SetParametersAtomically.srv",
            1,
            serde_fields::<msgs::SetParametersAtomicallyResponse>(),
        ),
        (
            "rcl_interfaces/srv/DescribeParameters.srv",
            1,
            serde_fields::<msgs::DescribeParametersResponse>(),
        ),
    ];
    for (rel, half, got) in cases {
        check(&share.join(rel), half, got);
    }
}
