//! The serde twins in `sph_fluid::ros::msgs` must match the `.msg`/`.srv` definitions field by
//! field: same names in the same order (CDR has no field names: order is the layout) and the same
//! types. Names come from serde's derive (a Deserializer that records `deserialize_struct`'s field
//! list); types from serialising a value through a Serializer that records each field's shape.
//! The `.msg` side is the project's interface package in `msg/`, and for standard types the
//! definitions shipped in the rclpy venv's `share/` (`target/ros-venv`, made by tests/run.sh;
//! missing = failure, set VENV to point elsewhere).

use std::path::{Path, PathBuf};

use serde::de::{self, Deserialize, Visitor};
use serde::ser::{self, Serialize};
use sph_fluid::ros::msgs;

// ---- field names through Deserialize -------------------------------------------------------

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

// ---- field shapes through Serialize --------------------------------------------------------

#[derive(Debug)]
struct E(String);
impl std::fmt::Display for E {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for E {}
impl ser::Error for E {
    fn custom<T: std::fmt::Display>(m: T) -> Self {
        E(m.to_string())
    }
}

/// The shape of one value: "u32", "f64", "string", "bytes", "seq", "array3<f64>", "struct".
struct Shape;
struct Tuple(usize, Option<String>);
struct Fields(Vec<String>);

macro_rules! prim {
    ($($f:ident $t:ty => $n:literal),*) => { $( fn $f(self, _: $t) -> Result<String, E> { Ok($n.into()) } )* };
}

impl ser::Serializer for Shape {
    type Ok = String;
    type Error = E;
    type SerializeSeq = ser::Impossible<String, E>;
    type SerializeTuple = Tuple;
    type SerializeTupleStruct = ser::Impossible<String, E>;
    type SerializeTupleVariant = ser::Impossible<String, E>;
    type SerializeMap = ser::Impossible<String, E>;
    type SerializeStruct = Fields;
    type SerializeStructVariant = ser::Impossible<String, E>;
    prim!(serialize_bool bool => "bool", serialize_i8 i8 => "i8", serialize_i16 i16 => "i16", serialize_i32 i32 => "i32",
          serialize_i64 i64 => "i64", serialize_u8 u8 => "u8", serialize_u16 u16 => "u16", serialize_u32 u32 => "u32",
          serialize_u64 u64 => "u64", serialize_f32 f32 => "f32", serialize_f64 f64 => "f64", serialize_char char => "char",
          serialize_str &str => "string", serialize_bytes &[u8] => "bytes");
    fn serialize_none(self) -> Result<String, E> {
        Err(E("Option is not a ROS type".into()))
    }
    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<String, E> {
        Err(E("Option is not a ROS type".into()))
    }
    fn serialize_unit(self) -> Result<String, E> {
        Err(E("unit".into()))
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<String, E> {
        Err(E("unit struct".into()))
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Result<String, E> {
        Err(E("enum".into()))
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        v: &T,
    ) -> Result<String, E> {
        v.serialize(Shape)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<String, E> {
        Err(E("enum".into()))
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, E> {
        // An empty Vec says nothing about its elements; "seq" is enough to tell it from a fixed array.
        Err(E("seq".into()))
    }
    fn serialize_tuple(self, n: usize) -> Result<Tuple, E> {
        Ok(Tuple(n, None))
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, E> {
        Err(E("tuple struct".into()))
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, E> {
        Err(E("enum".into()))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, E> {
        Err(E("map".into()))
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Fields, E> {
        Ok(Fields(Vec::new()))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, E> {
        Err(E("enum".into()))
    }
}

impl ser::SerializeTuple for Tuple {
    type Ok = String;
    type Error = E;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), E> {
        self.1 = Some(shape(v));
        Ok(())
    }
    fn end(self) -> Result<String, E> {
        Ok(format!("array{}<{}>", self.0, self.1.unwrap_or_default()))
    }
}

impl ser::SerializeStruct for Fields {
    type Ok = String;
    type Error = E;
    fn serialize_field<T: ?Sized + Serialize>(&mut self, _: &'static str, v: &T) -> Result<(), E> {
        self.0.push(shape(v));
        Ok(())
    }
    fn end(self) -> Result<String, E> {
        // Nested structs collapse to "struct" one level down (see `shape`).
        Ok(format!("struct({})", self.0.join(",")))
    }
}

fn shape<T: ?Sized + Serialize>(v: &T) -> String {
    match v.serialize(Shape) {
        Ok(s) if s.starts_with("struct(") => "struct".into(),
        Ok(s) => s,
        Err(E(s)) => s,
    }
}

/// The shapes of the top-level fields of a default `T`.
fn serde_shapes<T: Serialize + Default>() -> Vec<String> {
    match T::default().serialize(Shape) {
        Ok(s) if s.starts_with("struct(") => s["struct(".len()..s.len() - 1]
            .split(',')
            .filter(|x| !x.is_empty())
            .map(String::from)
            .collect(),
        other => panic!("not a struct: {other:?}"),
    }
}

// ---- the .msg side ---------------------------------------------------------------------------

/// (name, shape) of the fields of a .msg (or one half of a .srv); comments and constants
/// (`TYPE NAME=VALUE`) skipped, defaults (`TYPE NAME VALUE`) allowed.
fn msg_fields(text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for line in text.lines() {
        let l = line.split('#').next().unwrap_or("").trim();
        let Some((ty, rest)) = l.split_once(char::is_whitespace) else {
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
        out.push((name, msg_shape(ty)));
    }
    out
}

fn prim_shape(ty: &str) -> Option<&'static str> {
    Some(match ty {
        "bool" => "bool",
        "byte" | "uint8" | "char" => "u8",
        "int8" => "i8",
        "int16" => "i16",
        "uint16" => "u16",
        "int32" => "i32",
        "uint32" => "u32",
        "int64" => "i64",
        "uint64" => "u64",
        "float32" => "f32",
        "float64" => "f64",
        "string" => "string",
        _ => return None,
    })
}

fn msg_shape(ty: &str) -> String {
    if let Some((elem, rest)) = ty.split_once('[') {
        let n = rest.trim_end_matches(']');
        return if n.is_empty() || n.starts_with("<=") {
            if matches!(elem, "uint8" | "byte") {
                "bytes".into()
            } else {
                "seq".into()
            }
        } else {
            format!(
                "array{n}<{}>",
                prim_shape(elem).map_or("struct".to_string(), String::from)
            )
        };
    }
    prim_shape(ty).map_or("struct".to_string(), String::from)
}

fn check(path: &Path, half: usize, names: Vec<String>, shapes: Vec<String>) {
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
    let got: Vec<(String, String)> = names.into_iter().zip(shapes).collect();
    assert_eq!(
        got,
        want,
        "{} (part {half}): (field, type) of the Rust twin vs the file",
        path.display()
    );
}

macro_rules! twin {
    ($path:expr, $half:expr, $t:ty) => {
        check(&$path, $half, serde_fields::<$t>(), serde_shapes::<$t>())
    };
}

#[test]
fn project_twins_match_msg_package() {
    let msg = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("msg");
    twin!(msg.join("msg/FluidStats.msg"), 0, msgs::FluidStats);
    twin!(msg.join("msg/Emitter.msg"), 0, msgs::Emitter);
    twin!(msg.join("msg/FillLevel.msg"), 0, msgs::FillLevel);
    twin!(msg.join("msg/FillLevels.msg"), 0, msgs::FillLevels);
    twin!(msg.join("srv/SetEmitter.srv"), 0, msgs::SetEmitterRequest);
    twin!(msg.join("srv/SetEmitter.srv"), 1, msgs::SetEmitterResponse);
    twin!(
        msg.join("srv/RemoveEmitter.srv"),
        0,
        msgs::RemoveEmitterRequest
    );
    twin!(
        msg.join("srv/RemoveEmitter.srv"),
        1,
        msgs::RemoveEmitterResponse
    );
    twin!(
        msg.join("srv/ListEmitters.srv"),
        1,
        msgs::ListEmittersResponse
    );
    // every interface file is listed in CMakeLists.txt
    let cmake = std::fs::read_to_string(msg.join("CMakeLists.txt")).expect("CMakeLists.txt");
    for dir in ["msg", "srv"] {
        for f in std::fs::read_dir(msg.join(dir)).expect("dir") {
            let name = f.expect("entry").file_name().to_string_lossy().into_owned();
            assert!(
                cmake.contains(&format!("\"{dir}/{name}\"")),
                "{dir}/{name} missing from rosidl_generate_interfaces"
            );
        }
    }
}

#[test]
fn the_checker_catches_a_swapped_field() {
    let text = "uint32 b\nfloat64 a\n";
    assert_ne!(
        msg_fields(text),
        vec![
            ("a".to_string(), "f64".to_string()),
            ("b".to_string(), "u32".to_string())
        ]
    );
    assert_eq!(msg_shape("float64[3]"), "array3<f64>");
    assert_eq!(msg_shape("uint8[]"), "bytes");
    assert_eq!(msg_shape("Emitter[]"), "seq");
    assert_eq!(serde_shapes::<msgs::Emitter>()[1], "array3<f64>");
}

#[test]
fn standard_twins_match_installed_msgs() {
    let venv = std::env::var("VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/ros-venv"));
    let share = venv.join("share");
    assert!(
        share.is_dir(),
        "no {}: run tests/run.sh (it installs the ROS 2 wheels)",
        share.display()
    );
    twin!(share.join("builtin_interfaces/msg/Time.msg"), 0, msgs::Time);
    twin!(share.join("std_msgs/msg/Header.msg"), 0, msgs::Header);
    twin!(
        share.join("sensor_msgs/msg/PointField.msg"),
        0,
        msgs::PointField
    );
    twin!(
        share.join("sensor_msgs/msg/PointCloud2.msg"),
        0,
        msgs::PointCloud2
    );
    twin!(
        share.join("std_srvs/srv/SetBool.srv"),
        0,
        msgs::SetBoolRequest
    );
    twin!(
        share.join("std_srvs/srv/SetBool.srv"),
        1,
        msgs::SetBoolResponse
    );
    twin!(
        share.join("std_srvs/srv/Trigger.srv"),
        1,
        msgs::TriggerResponse
    );
    twin!(share.join("rosgraph_msgs/msg/Clock.msg"), 0, msgs::Clock);
    twin!(
        share.join("geometry_msgs/msg/Vector3.msg"),
        0,
        msgs::Vector3
    );
    twin!(share.join("geometry_msgs/msg/Wrench.msg"), 0, msgs::Wrench);
    twin!(
        share.join("geometry_msgs/msg/WrenchStamped.msg"),
        0,
        msgs::WrenchStamped
    );
    twin!(
        share.join("diagnostic_msgs/msg/KeyValue.msg"),
        0,
        msgs::KeyValue
    );
    twin!(
        share.join("diagnostic_msgs/msg/DiagnosticStatus.msg"),
        0,
        msgs::DiagnosticStatus
    );
    twin!(
        share.join("diagnostic_msgs/msg/DiagnosticArray.msg"),
        0,
        msgs::DiagnosticArray
    );
    twin!(
        share.join("rcl_interfaces/msg/ParameterValue.msg"),
        0,
        msgs::ParameterValue
    );
    twin!(
        share.join("rcl_interfaces/msg/Parameter.msg"),
        0,
        msgs::Parameter
    );
    twin!(
        share.join("rcl_interfaces/msg/ParameterDescriptor.msg"),
        0,
        msgs::ParameterDescriptor
    );
    twin!(
        share.join("rcl_interfaces/msg/FloatingPointRange.msg"),
        0,
        msgs::FloatingPointRange
    );
    twin!(
        share.join("rcl_interfaces/msg/IntegerRange.msg"),
        0,
        msgs::IntegerRange
    );
    twin!(
        share.join("rcl_interfaces/msg/SetParametersResult.msg"),
        0,
        msgs::SetParametersResult
    );
    twin!(
        share.join("rcl_interfaces/msg/ParameterEvent.msg"),
        0,
        msgs::ParameterEvent
    );
    twin!(
        share.join("rcl_interfaces/msg/ListParametersResult.msg"),
        0,
        msgs::ListParametersResult
    );
    twin!(
        share.join("rcl_interfaces/srv/ListParameters.srv"),
        0,
        msgs::ListParametersRequest
    );
    twin!(
        share.join("rcl_interfaces/srv/ListParameters.srv"),
        1,
        msgs::ListParametersResponse
    );
    twin!(
        share.join("rcl_interfaces/srv/GetParameters.srv"),
        0,
        msgs::NamesRequest
    );
    twin!(
        share.join("rcl_interfaces/srv/GetParameters.srv"),
        1,
        msgs::GetParametersResponse
    );
    twin!(
        share.join("rcl_interfaces/srv/GetParameterTypes.srv"),
        1,
        msgs::GetParameterTypesResponse
    );
    twin!(
        share.join("rcl_interfaces/srv/SetParameters.srv"),
        0,
        msgs::SetParametersRequest
    );
    twin!(
        share.join("rcl_interfaces/srv/SetParameters.srv"),
        1,
        msgs::SetParametersResponse
    );
    twin!(
        share.join("rcl_interfaces/srv/SetParametersAtomically.srv"),
        1,
        msgs::SetParametersAtomicallyResponse
    );
    twin!(
        share.join("rcl_interfaces/srv/DescribeParameters.srv"),
        1,
        msgs::DescribeParametersResponse
    );
    let lc = share.join("lifecycle_msgs");
    twin!(lc.join("msg/State.msg"), 0, msgs::LifecycleState);
    twin!(lc.join("msg/Transition.msg"), 0, msgs::Transition);
    twin!(
        lc.join("msg/TransitionDescription.msg"),
        0,
        msgs::TransitionDescription
    );
    twin!(lc.join("msg/TransitionEvent.msg"), 0, msgs::TransitionEvent);
    twin!(lc.join("srv/ChangeState.srv"), 0, msgs::ChangeStateRequest);
    twin!(lc.join("srv/ChangeState.srv"), 1, msgs::ChangeStateResponse);
    twin!(lc.join("srv/GetState.srv"), 1, msgs::GetStateResponse);
    twin!(
        lc.join("srv/GetAvailableStates.srv"),
        1,
        msgs::GetAvailableStatesResponse
    );
    twin!(
        lc.join("srv/GetAvailableTransitions.srv"),
        1,
        msgs::GetAvailableTransitionsResponse
    );
}

/// rosidl reads the first `[...]` of a field's trailing comment as its unit and cuts it out of
/// the comment (`ros2 interface show` printed "unique name (+)" for "unique name
/// ([A-Za-z0-9_]+)"), so in `msg/` that first group must be a unit.
#[test]
fn msg_comments_keep_their_brackets_for_units() {
    const UNITS: &[&str] = &[
        "%", "m", "m/s", "m^2/s", "m^3", "ms", "s", "Hz", "Pa", "kg/m^3",
    ];
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("msg");
    let mut seen = 0;
    for dir in ["msg", "srv"] {
        for entry in std::fs::read_dir(root.join(dir)).expect("msg dir") {
            let path = entry.expect("entry").path();
            let text = std::fs::read_to_string(&path).expect("read");
            for (k, line) in text.lines().enumerate() {
                let code = line.trim_start();
                if code.starts_with('#') || code.is_empty() {
                    continue;
                }
                let Some((_, comment)) = line.split_once('#') else {
                    continue;
                };
                seen += 1;
                if let Some(open) = comment.find('[') {
                    let close = comment[open..].find(']').map(|c| open + c);
                    let unit = close.map(|c| &comment[open + 1..c]);
                    assert!(
                        unit.is_some_and(|u| UNITS.contains(&u)),
                        "{}:{}: the first [...] of a field comment is read as its unit: {comment:?}",
                        path.display(),
                        k + 1
                    );
                }
            }
        }
    }
    assert!(seen > 10, "field comments found: {seen}");
}
