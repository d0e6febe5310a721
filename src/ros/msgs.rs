//! Serde twins of the ROS 2 interface types the node speaks.
//!
//! Owns: the wire layout (field order = `.msg` field order, CDR via ros2-client/RustDDS).
//! Reads/writes: nothing; pure data. Every struct here mirrors one `.msg`/`.srv` definition;
//! the comment above each names it. Do not reorder fields: `tests/msg_twins.rs` compares the
//! field lists with the `.msg`/`.srv` files (ours in `msg/`, the standard ones from the venv).
//! Fields carry no doc comments of their own: the `.msg` files document them.
#![allow(missing_docs)]
//!
//! Why hand-written rather than a crate:
//! - `ros2-interfaces-jazzy` 0.0.4 depends on ros2-client 0.7.6, so its `Message` impls are for
//!   the wrong trait (and it drags a second RustDDS into the build).
//! - `ros2-interfaces-jazzy-serde` 0.0.7 targets ros2-client 0.12 but serialises `uint8[] data`
//!   one element at a time (no `serde_bytes`), its default feature turns on ros2-client's
//!   default features (mio_06, jazzy), and its empty requests (`std_srvs/Trigger`) have no dummy
//!   member, which Fast DDS does not accept.
//! - `ros_pointcloud2` works on arrays of point structs (AoS) with its own `PointCloud2Msg`
//!   whose serde derive is not the wire layout; we pack from SoA slices directly.

use ros2_client::Message;
use serde::{Deserialize, Serialize};

// ---------------------------------------------------------------------------------------------
// builtin_interfaces / std_msgs
// ---------------------------------------------------------------------------------------------

/// builtin_interfaces/msg/Time
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}
impl Message for Time {}

impl Time {
    /// From nanoseconds since the epoch (ROS time). Negative values clamp to zero.
    pub fn from_nanos(nanos: i64) -> Self {
        let nanos = nanos.max(0);
        let sec = (nanos / 1_000_000_000).min(i64::from(i32::MAX));
        Time {
            sec: i32::try_from(sec).unwrap_or(i32::MAX),
            nanosec: u32::try_from(nanos % 1_000_000_000).unwrap_or(0),
        }
    }

    /// From a ros2-client `ROSTime` (e.g. `node.time_now()`, which follows `use_sim_time`).
    pub fn from_ros_time(t: ros2_client::ROSTime) -> Self {
        Self::from_nanos(t.to_nanos())
    }
}

/// std_msgs/msg/Header
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}
impl Message for Header {}

// ---------------------------------------------------------------------------------------------
// sensor_msgs
// ---------------------------------------------------------------------------------------------

/// sensor_msgs/msg/PointField
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PointField {
    pub name: String,
    pub offset: u32,
    pub datatype: u8,
    pub count: u32,
}
impl Message for PointField {}

impl PointField {
    pub const INT8: u8 = 1;
    pub const UINT8: u8 = 2;
    pub const INT16: u8 = 3;
    pub const UINT16: u8 = 4;
    pub const INT32: u8 = 5;
    pub const UINT32: u8 = 6;
    pub const FLOAT32: u8 = 7;
    pub const FLOAT64: u8 = 8;
}

/// sensor_msgs/msg/PointCloud2
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PointCloud2 {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub fields: Vec<PointField>,
    pub is_bigendian: bool,
    pub point_step: u32,
    pub row_step: u32,
    /// `uint8[] data`: serde_bytes makes this one memcpy instead of one call per byte.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
    pub is_dense: bool,
}
impl Message for PointCloud2 {}

// ---------------------------------------------------------------------------------------------
// geometry_msgs
// ---------------------------------------------------------------------------------------------

/// geometry_msgs/msg/Vector3
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
impl Message for Vector3 {}

/// geometry_msgs/msg/Wrench
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    pub force: Vector3,
    pub torque: Vector3,
}
impl Message for Wrench {}

/// geometry_msgs/msg/WrenchStamped
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    pub header: Header,
    pub wrench: Wrench,
}
impl Message for WrenchStamped {}

// ---------------------------------------------------------------------------------------------
// std_srvs
// ---------------------------------------------------------------------------------------------

/// Every empty service request (std_srvs/Trigger, sph_fluid_msgs/ListEmitters, lifecycle_msgs'
/// GetState, GetAvailableStates and GetAvailableTransitions): ROS 2 type support gives every
/// empty struct one `uint8 structure_needs_at_least_one_member`, and Fast DDS sends/expects it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EmptyRequest {
    pub structure_needs_at_least_one_member: u8,
}
impl Message for EmptyRequest {}

/// std_srvs/srv/Trigger request
pub type TriggerRequest = EmptyRequest;

/// std_srvs/srv/Trigger response
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerResponse {
    pub success: bool,
    pub message: String,
}
impl Message for TriggerResponse {}

/// std_srvs/srv/SetBool request
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetBoolRequest {
    pub data: bool,
}
impl Message for SetBoolRequest {}

/// std_srvs/srv/SetBool response
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetBoolResponse {
    pub success: bool,
    pub message: String,
}
impl Message for SetBoolResponse {}

// ---------------------------------------------------------------------------------------------
// sph_fluid_msgs (the project's own interface package, msg/)
// ---------------------------------------------------------------------------------------------

/// sph_fluid_msgs/msg/FluidStats (msg/msg/FluidStats.msg)
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FluidStats {
    pub header: Header,
    pub frame: u64,
    pub sim_time: f64,
    pub dt: f64,
    pub steps: u64,
    pub divergence_iterations: u32,
    pub density_iterations: u32,
    pub density_error: f32,
    pub measured_density_error: f32,
    pub measured_density_error_max: f32,
    pub cap_hits: u64,
    pub particle_count: u32,
    pub capacity: u32,
    pub published_points: u32,
    pub step_time_ms: f32,
    pub time_scale: f32,
    pub realtime_factor: f32,
    pub keeping_up: bool,
    pub paused: bool,
    pub emitted: u64,
    pub sunk: u64,
    pub viscosity: f64,
    pub solver: String,
    pub backend: String,
}
impl Message for FluidStats {}

/// sph_fluid_msgs/msg/Emitter (msg/msg/Emitter.msg)
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Emitter {
    pub name: String,
    /// `float64[3]`: a fixed array has no length prefix on the wire (serde tuple).
    pub position: [f64; 3],
    pub direction: [f64; 3],
    pub radius: f64,
    pub speed: f64,
    pub start: f64,
    /// Negative = never.
    pub stop: f64,
    pub enabled: bool,
}
impl Message for Emitter {}

/// sph_fluid_msgs/srv/SetEmitter request
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SetEmitterRequest {
    pub emitter: Emitter,
}
impl Message for SetEmitterRequest {}

/// sph_fluid_msgs/srv/SetEmitter response (RemoveEmitter has the same layout)
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetEmitterResponse {
    pub success: bool,
    pub message: String,
}
impl Message for SetEmitterResponse {}

/// sph_fluid_msgs/srv/RemoveEmitter request
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RemoveEmitterRequest {
    pub name: String,
}
impl Message for RemoveEmitterRequest {}

/// sph_fluid_msgs/srv/RemoveEmitter response
pub type RemoveEmitterResponse = SetEmitterResponse;

/// sph_fluid_msgs/srv/ListEmitters request
pub type ListEmittersRequest = EmptyRequest;

/// sph_fluid_msgs/srv/ListEmitters response
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ListEmittersResponse {
    pub emitters: Vec<Emitter>,
}
impl Message for ListEmittersResponse {}

/// sph_fluid_msgs/msg/FillLevel
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FillLevel {
    pub name: String,
    pub particles: u32,
    pub volume: f64,
    pub fill_fraction: f64,
    pub level: f64,
}
impl Message for FillLevel {}

/// sph_fluid_msgs/msg/FillLevels
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FillLevels {
    pub header: Header,
    pub regions: Vec<FillLevel>,
}
impl Message for FillLevels {}

// ---------------------------------------------------------------------------------------------
// rosgraph_msgs, diagnostic_msgs
// ---------------------------------------------------------------------------------------------

/// rosgraph_msgs/msg/Clock
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}
impl Message for Clock {}

/// diagnostic_msgs/msg/KeyValue
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}
impl Message for KeyValue {}

/// diagnostic_msgs/msg/DiagnosticStatus
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// OK = 0, WARN = 1, ERROR = 2, STALE = 3.
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}
impl Message for DiagnosticStatus {}

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
    pub const STALE: u8 = 3;
}

/// diagnostic_msgs/msg/DiagnosticArray
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}
impl Message for DiagnosticArray {}

// ---------------------------------------------------------------------------------------------
// lifecycle_msgs (the managed mode, `--lifecycle`)
// ---------------------------------------------------------------------------------------------

/// lifecycle_msgs/msg/State
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LifecycleState {
    pub id: u8,
    pub label: String,
}
impl Message for LifecycleState {}

/// lifecycle_msgs/msg/Transition
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Transition {
    pub id: u8,
    pub label: String,
}
impl Message for Transition {}

/// lifecycle_msgs/msg/TransitionDescription
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TransitionDescription {
    pub transition: Transition,
    pub start_state: LifecycleState,
    pub goal_state: LifecycleState,
}
impl Message for TransitionDescription {}

/// lifecycle_msgs/msg/TransitionEvent
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TransitionEvent {
    pub timestamp: u64,
    pub transition: Transition,
    pub start_state: LifecycleState,
    pub goal_state: LifecycleState,
}
impl Message for TransitionEvent {}

/// lifecycle_msgs/srv/ChangeState request
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChangeStateRequest {
    pub transition: Transition,
}
impl Message for ChangeStateRequest {}

/// lifecycle_msgs/srv/ChangeState response
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChangeStateResponse {
    pub success: bool,
}
impl Message for ChangeStateResponse {}

/// lifecycle_msgs/srv/GetState response
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetStateResponse {
    pub current_state: LifecycleState,
}
impl Message for GetStateResponse {}

/// lifecycle_msgs/srv/GetAvailableStates response
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetAvailableStatesResponse {
    pub available_states: Vec<LifecycleState>,
}
impl Message for GetAvailableStatesResponse {}

/// lifecycle_msgs/srv/GetAvailableTransitions response
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetAvailableTransitionsResponse {
    pub available_transitions: Vec<TransitionDescription>,
}
impl Message for GetAvailableTransitionsResponse {}

// ---------------------------------------------------------------------------------------------
// rcl_interfaces (parameters)
// ---------------------------------------------------------------------------------------------

/// rcl_interfaces/msg/ParameterType constants.
pub mod parameter_type {
    pub const NOT_SET: u8 = 0;
    pub const BOOL: u8 = 1;
    pub const INTEGER: u8 = 2;
    pub const DOUBLE: u8 = 3;
    pub const STRING: u8 = 4;
    pub const BYTE_ARRAY: u8 = 5;
    pub const BOOL_ARRAY: u8 = 6;
    pub const INTEGER_ARRAY: u8 = 7;
    pub const DOUBLE_ARRAY: u8 = 8;
    pub const STRING_ARRAY: u8 = 9;
}

/// rcl_interfaces/msg/ParameterValue
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ParameterValue {
    /// `uint8 type`
    pub r#type: u8,
    pub bool_value: bool,
    pub integer_value: i64,
    pub double_value: f64,
    pub string_value: String,
    #[serde(with = "serde_bytes")]
    pub byte_array_value: Vec<u8>,
    pub bool_array_value: Vec<bool>,
    pub integer_array_value: Vec<i64>,
    pub double_array_value: Vec<f64>,
    pub string_array_value: Vec<String>,
}
impl Message for ParameterValue {}

/// rcl_interfaces/msg/Parameter
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    pub name: String,
    pub value: ParameterValue,
}
impl Message for Parameter {}

/// rcl_interfaces/msg/FloatingPointRange
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FloatingPointRange {
    pub from_value: f64,
    pub to_value: f64,
    pub step: f64,
}

/// rcl_interfaces/msg/IntegerRange
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct IntegerRange {
    pub from_value: i64,
    pub to_value: i64,
    pub step: u64,
}

/// rcl_interfaces/msg/ParameterDescriptor
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ParameterDescriptor {
    pub name: String,
    pub r#type: u8,
    pub description: String,
    pub additional_constraints: String,
    pub read_only: bool,
    pub dynamic_typing: bool,
    /// `FloatingPointRange[<=1]`: a bounded sequence is a plain sequence on the wire.
    pub floating_point_range: Vec<FloatingPointRange>,
    /// `IntegerRange[<=1]`
    pub integer_range: Vec<IntegerRange>,
}
impl Message for ParameterDescriptor {}

/// rcl_interfaces/msg/SetParametersResult
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetParametersResult {
    pub successful: bool,
    pub reason: String,
}
impl Message for SetParametersResult {}

/// rcl_interfaces/msg/ParameterEvent
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ParameterEvent {
    pub stamp: Time,
    /// Fully qualified node name.
    pub node: String,
    pub new_parameters: Vec<Parameter>,
    pub changed_parameters: Vec<Parameter>,
    pub deleted_parameters: Vec<Parameter>,
}
impl Message for ParameterEvent {}

/// rcl_interfaces/msg/ListParametersResult
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ListParametersResult {
    pub names: Vec<String>,
    pub prefixes: Vec<String>,
}

/// rcl_interfaces/srv/ListParameters request
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ListParametersRequest {
    pub prefixes: Vec<String>,
    /// 0 = DEPTH_RECURSIVE
    pub depth: u64,
}
impl Message for ListParametersRequest {}

/// rcl_interfaces/srv/ListParameters response
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ListParametersResponse {
    pub result: ListParametersResult,
}
impl Message for ListParametersResponse {}

/// rcl_interfaces/srv/GetParameters request (also DescribeParameters, GetParameterTypes)
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct NamesRequest {
    pub names: Vec<String>,
}
impl Message for NamesRequest {}

/// rcl_interfaces/srv/GetParameters response
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GetParametersResponse {
    pub values: Vec<ParameterValue>,
}
impl Message for GetParametersResponse {}

/// rcl_interfaces/srv/GetParameterTypes response
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetParameterTypesResponse {
    /// `uint8[] types`
    #[serde(with = "serde_bytes")]
    pub types: Vec<u8>,
}
impl Message for GetParameterTypesResponse {}

/// rcl_interfaces/srv/SetParameters request (SetParametersAtomically has the same layout)
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SetParametersRequest {
    pub parameters: Vec<Parameter>,
}
impl Message for SetParametersRequest {}

/// rcl_interfaces/srv/SetParameters response
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetParametersResponse {
    pub results: Vec<SetParametersResult>,
}
impl Message for SetParametersResponse {}

/// rcl_interfaces/srv/SetParametersAtomically response
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetParametersAtomicallyResponse {
    pub result: SetParametersResult,
}
impl Message for SetParametersAtomicallyResponse {}

/// rcl_interfaces/srv/DescribeParameters response
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DescribeParametersResponse {
    pub descriptors: Vec<ParameterDescriptor>,
}
impl Message for DescribeParametersResponse {}
