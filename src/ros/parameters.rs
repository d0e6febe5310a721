//! The six standard ROS 2 parameter services and `/parameter_events`, served by our code so the
//! descriptors carry real descriptions, units, ranges and read-only flags.
//!
//! Owns: the mapping between a parameter store ([`ParamStore`]: declarations as [`Decl`], typed
//! [`ParamValue`]s) and rcl_interfaces messages; type coercion (an integer is accepted for a
//! double), range and read-only checks, `list_parameters` prefix/depth rules, and parameters
//! declared or deleted by a set (the `emitters` list declares `emitters.<name>.*`).
//! Reads: requests on `<node fqn>/{list,get,get_parameter_types,set,set_parameters_atomically,
//! describe}_parameters` (ServiceMapping::Enhanced).
//! Writes: responses, `rcl_interfaces/ParameterEvent` on `/parameter_events` (every parameter as
//! `new_parameters` at start, then new/changed/deleted after each accepted set), and every
//! accepted batch's effects to the `on_applied` hook (the channel to the solver lives there).
//!
//! The node must be created with `NodeOptions::new().start_parameter_services(false)`, or the
//! built-in (placeholder-descriptor) services of ros2-client would answer on the same names.

use std::sync::{Arc, Mutex, MutexGuard};

use futures::StreamExt;
use ros2_client::{
    Name, Node, Publisher, QosProfile, Server, ServiceMapping, ServiceTypeName,
    dds::rustdds::Topic,
    qos::{Durability, History, WhenFull},
};

use crate::params::{ParamKind, ParamRange, ParamSpec, ParamValue};
use crate::ros::msgs::{self, parameter_type as pt};

/// A declared parameter as the services describe it: a [`ParamSpec`] whose name and texts may be
/// built at run time (per-emitter parameters).
#[derive(Debug, Clone, PartialEq)]
pub struct Decl {
    /// Full (dotted) name.
    pub name: String,
    /// Value type.
    pub kind: ParamKind,
    /// SI unit ("1" dimensionless, "" none).
    pub unit: &'static str,
    /// One-line description.
    pub description: String,
    /// Allowed values.
    pub range: ParamRange,
    /// Changeable while running (ROS: `read_only = !runtime`).
    pub runtime: bool,
    /// The default as text ("" = none worth showing).
    pub default: String,
}

impl From<&ParamSpec> for Decl {
    fn from(s: &ParamSpec) -> Decl {
        Decl {
            name: s.name.to_string(),
            kind: s.kind,
            unit: s.unit,
            description: s.description.to_string(),
            range: s.range,
            runtime: s.runtime,
            default: s.default.trim_matches('"').to_string(),
        }
    }
}

/// What an accepted batch did.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome<E> {
    /// Parameters that existed and got a (possibly equal) new value, as stored.
    pub changed: Vec<(String, ParamValue)>,
    /// Parameters declared by the batch, with their values.
    pub new: Vec<(String, ParamValue)>,
    /// Parameters the batch undeclared.
    pub deleted: Vec<String>,
    /// What the rest of the node must do about it (solver commands and the like).
    pub effects: Vec<E>,
}

impl<E> Default for Outcome<E> {
    fn default() -> Self {
        Outcome {
            changed: Vec::new(),
            new: Vec::new(),
            deleted: Vec::new(),
            effects: Vec::new(),
        }
    }
}

impl<E> Outcome<E> {
    /// Whether nothing changed.
    pub fn is_empty(&self) -> bool {
        self.changed.is_empty() && self.new.is_empty() && self.deleted.is_empty()
    }
}

/// What a parameter table provides.
pub trait ParamStore: Send + 'static {
    /// What an accepted batch asks the rest of the node to do.
    type Effect: Clone + Send + 'static;
    /// All declared parameters, in declaration order.
    fn decls(&self) -> Vec<Decl>;
    /// The declaration of `name` once the already-checked `pending` part of a batch is applied
    /// (so a batch can declare `emitters.x.*` through `emitters` and set them at once).
    fn decl_after(&self, pending: &[(String, ParamValue)], name: &str) -> Option<Decl>;
    /// Current value; `None` only for undeclared names.
    fn get(&self, name: &str) -> Option<ParamValue>;
    /// Validate the whole batch (cross-field rules; with `running`, reject parameters that are
    /// not `runtime`) and apply all of it, or nothing. The ROS layer has already coerced the
    /// types and checked names, ranges and read-only flags.
    fn set_batch(
        &mut self,
        batch: &[(String, ParamValue)],
        running: bool,
    ) -> Result<Outcome<Self::Effect>, String>;
}

/// Errors at this module's boundary.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// A service could not be created.
    #[error("cannot create service {service}: {source}")]
    CreateService {
        /// Its full name.
        service: String,
        /// Why.
        #[source]
        source: ros2_client::CreateError,
    },
    /// The event publisher could not be created.
    #[error("cannot create /parameter_events publisher: {0}")]
    CreatePublisher(#[source] ros2_client::CreateError),
    /// A service name did not form.
    #[error("invalid service name under {node}: {source}")]
    Name {
        /// The node.
        node: String,
        /// Why.
        #[source]
        source: ros2_client::names::NameError,
    },
}

// =============================================================================================
// Pure logic (no DDS): testable
// =============================================================================================

/// The parameter table as the services see it.
pub struct ParamTable<S: ParamStore> {
    store: S,
}

impl<S: ParamStore> ParamTable<S> {
    /// Wraps a store.
    pub fn new(store: S) -> Self {
        ParamTable { store }
    }

    /// The store.
    pub fn store(&self) -> &S {
        &self.store
    }

    /// The store, mutably (for changes the node makes itself, e.g. at reset).
    pub fn store_mut(&mut self) -> &mut S {
        &mut self.store
    }

    /// The declaration of `name`.
    pub fn decl(&self, name: &str) -> Option<Decl> {
        self.store.decl_after(&[], name)
    }

    /// The current value of `name`.
    pub fn get(&self, name: &str) -> Option<ParamValue> {
        self.store.get(name)
    }

    /// All parameters with their current values, for the start-up event.
    pub fn all(&self) -> Vec<msgs::Parameter> {
        self.store
            .decls()
            .iter()
            .filter_map(|d| {
                self.get(&d.name).map(|v| msgs::Parameter {
                    name: d.name.clone(),
                    value: to_wire(&v),
                })
            })
            .collect()
    }

    /// `list_parameters`. `depth` 0 is recursive. With prefixes, depth counts the levels below
    /// the prefix (`a.b` is depth 1 under `a`); without, the dots in the name (`a.b` needs 2).
    pub fn list(&self, prefixes: &[String], depth: u64) -> msgs::ListParametersResult {
        let within = |rest: &str| depth == 0 || (rest.matches('.').count() as u64) < depth;
        let mut out = msgs::ListParametersResult::default();
        for decl in self.store.decls() {
            let name = decl.name.as_str();
            let listed = if prefixes.is_empty() {
                within(name)
            } else {
                prefixes.iter().any(|p| {
                    name == p
                        || name
                            .strip_prefix(p.as_str())
                            .and_then(|r| r.strip_prefix('.'))
                            .is_some_and(within)
                })
            };
            if !listed {
                continue;
            }
            out.names.push(name.to_string());
            if let Some((prefix, _)) = name.rsplit_once('.')
                && !out.prefixes.iter().any(|p| p == prefix)
            {
                out.prefixes.push(prefix.to_string());
            }
        }
        out
    }

    /// `get_parameters`: one value per name, NOT_SET for unknown names.
    pub fn get_values(&self, names: &[String]) -> Vec<msgs::ParameterValue> {
        names
            .iter()
            .map(|n| self.get(n).map(|v| to_wire(&v)).unwrap_or_default())
            .collect()
    }

    /// `get_parameter_types`: one type per name, NOT_SET (0) for unknown names.
    pub fn types(&self, names: &[String]) -> Vec<u8> {
        names
            .iter()
            .map(|n| self.decl(n).map_or(pt::NOT_SET, |d| kind_code(d.kind)))
            .collect()
    }

    /// `describe_parameters`: real descriptors; unknown names get a NOT_SET descriptor.
    pub fn describe(&self, names: &[String]) -> Vec<msgs::ParameterDescriptor> {
        names
            .iter()
            .map(|n| match self.decl(n) {
                Some(d) => descriptor(&d),
                None => msgs::ParameterDescriptor {
                    name: n.clone(),
                    ..Default::default()
                },
            })
            .collect()
    }

    /// Checks one requested parameter against its declaration; returns the typed value.
    fn check(
        &self,
        pending: &[(String, ParamValue)],
        p: &msgs::Parameter,
        running: bool,
    ) -> Result<(String, ParamValue), String> {
        let decl = self
            .store
            .decl_after(pending, &p.name)
            .ok_or_else(|| format!("parameter '{}' is not declared", p.name))?;
        if running && !decl.runtime {
            return Err(format!(
                "parameter '{}' is read-only while running (set it at start-up with -p, a params file or the scene)",
                decl.name
            ));
        }
        let value = coerce(&decl, &p.value)?;
        check_range(&decl, &value)?;
        Ok((decl.name, value))
    }

    /// All-or-nothing set (`set_parameters_atomically`; start-up overrides with `running`
    /// false, which may set read-only parameters).
    pub fn set_atomically(
        &mut self,
        params: &[msgs::Parameter],
        running: bool,
    ) -> Result<Outcome<S::Effect>, String> {
        let mut batch: Vec<(String, ParamValue)> = Vec::with_capacity(params.len());
        for p in params {
            let typed = self.check(&batch, p, running)?;
            batch.push(typed);
        }
        self.store.set_batch(&batch, running)
    }

    /// `set_parameters`: each parameter on its own, one result each.
    pub fn set_each(
        &mut self,
        params: &[msgs::Parameter],
    ) -> (Vec<msgs::SetParametersResult>, Outcome<S::Effect>) {
        let mut all = Outcome::default();
        let results = params
            .iter()
            .map(
                |p| match self.set_atomically(std::slice::from_ref(p), true) {
                    Ok(mut o) => {
                        all.changed.append(&mut o.changed);
                        all.new.append(&mut o.new);
                        all.deleted.append(&mut o.deleted);
                        all.effects.append(&mut o.effects);
                        ok_result()
                    }
                    Err(reason) => msgs::SetParametersResult {
                        successful: false,
                        reason,
                    },
                },
            )
            .collect();
        (results, all)
    }
}

fn ok_result() -> msgs::SetParametersResult {
    msgs::SetParametersResult {
        successful: true,
        reason: String::new(),
    }
}

/// The rcl_interfaces/ParameterType code of a kind.
pub fn kind_code(kind: ParamKind) -> u8 {
    match kind {
        ParamKind::Bool => pt::BOOL,
        ParamKind::Integer => pt::INTEGER,
        ParamKind::Double => pt::DOUBLE,
        ParamKind::String => pt::STRING,
        ParamKind::DoubleArray => pt::DOUBLE_ARRAY,
        ParamKind::StringArray => pt::STRING_ARRAY,
    }
}

fn kind_name(code: u8) -> &'static str {
    match code {
        pt::NOT_SET => "not set",
        pt::BOOL => "bool",
        pt::INTEGER => "integer",
        pt::DOUBLE => "double",
        pt::STRING => "string",
        pt::BYTE_ARRAY => "byte array",
        pt::BOOL_ARRAY => "bool array",
        pt::INTEGER_ARRAY => "integer array",
        pt::DOUBLE_ARRAY => "double array",
        pt::STRING_ARRAY => "string array",
        _ => "unknown type",
    }
}

/// Our value → rcl_interfaces/ParameterValue.
pub fn to_wire(v: &ParamValue) -> msgs::ParameterValue {
    let mut w = msgs::ParameterValue {
        r#type: kind_code(v.kind()),
        ..Default::default()
    };
    match v {
        ParamValue::Bool(b) => w.bool_value = *b,
        ParamValue::Integer(i) => w.integer_value = *i,
        ParamValue::Double(d) => w.double_value = *d,
        ParamValue::String(s) => w.string_value = s.clone(),
        ParamValue::DoubleArray(a) => w.double_array_value = a.clone(),
        ParamValue::StringArray(a) => w.string_array_value = a.clone(),
    }
    w
}

fn is_empty_array(w: &msgs::ParameterValue) -> bool {
    match w.r#type {
        pt::BYTE_ARRAY => w.byte_array_value.is_empty(),
        pt::BOOL_ARRAY => w.bool_array_value.is_empty(),
        pt::INTEGER_ARRAY => w.integer_array_value.is_empty(),
        pt::DOUBLE_ARRAY => w.double_array_value.is_empty(),
        pt::STRING_ARRAY => w.string_array_value.is_empty(),
        _ => false,
    }
}

/// rcl_interfaces/ParameterValue → our value of the declared kind. Integers are accepted for
/// doubles (and integer arrays for double arrays), as `ros2 param set x 1` sends an integer.
/// An empty array of any element type is accepted for an array parameter.
pub fn coerce(decl: &Decl, w: &msgs::ParameterValue) -> Result<ParamValue, String> {
    let v = match (decl.kind, w.r#type) {
        (ParamKind::Bool, pt::BOOL) => ParamValue::Bool(w.bool_value),
        (ParamKind::Integer, pt::INTEGER) => ParamValue::Integer(w.integer_value),
        (ParamKind::Double, pt::DOUBLE) => ParamValue::Double(w.double_value),
        (ParamKind::Double, pt::INTEGER) => ParamValue::Double(w.integer_value as f64),
        (ParamKind::String, pt::STRING) => ParamValue::String(w.string_value.clone()),
        (ParamKind::DoubleArray, pt::DOUBLE_ARRAY) => {
            ParamValue::DoubleArray(w.double_array_value.clone())
        }
        (ParamKind::DoubleArray, pt::INTEGER_ARRAY) => {
            ParamValue::DoubleArray(w.integer_array_value.iter().map(|&i| i as f64).collect())
        }
        (ParamKind::StringArray, pt::STRING_ARRAY) => {
            ParamValue::StringArray(w.string_array_value.clone())
        }
        (ParamKind::DoubleArray, _) if is_empty_array(w) => ParamValue::DoubleArray(Vec::new()),
        (ParamKind::StringArray, _) if is_empty_array(w) => ParamValue::StringArray(Vec::new()),
        (_, pt::NOT_SET) => {
            return Err(format!(
                "parameter '{}' is statically declared and cannot be undeclared",
                decl.name
            ));
        }
        (kind, got) => {
            return Err(format!(
                "parameter '{}' has type {}, got {}",
                decl.name,
                kind_name(kind_code(kind)),
                kind_name(got)
            ));
        }
    };
    Ok(v)
}

/// A unit worth showing ("" = none, "1" = dimensionless).
fn unit(decl: &Decl) -> Option<&'static str> {
    (!decl.unit.is_empty() && decl.unit != "1").then_some(decl.unit)
}

fn unit_suffix(decl: &Decl) -> String {
    unit(decl).map_or(String::new(), |u| format!(" {u}"))
}

/// The range check of a ROS parameter value ([`ParamRange::check`], the one range check),
/// with the reason a ROS user reads.
pub fn check_range(decl: &Decl, v: &ParamValue) -> Result<(), String> {
    let Err(bad) = decl.range.check(v) else {
        return Ok(());
    };
    let name = &decl.name;
    let at = bad.index.map_or(String::new(), |i| format!("[{i}]"));
    let value = &bad.value;
    Err(match decl.range {
        ParamRange::Float { min, max } => format!(
            "parameter '{name}'{at} = {value} is out of range [{min}, {max}]{}",
            unit_suffix(decl)
        ),
        ParamRange::Int { min, max } => format!(
            "parameter '{name}' = {value} is out of range [{min}, {max}]{}",
            unit_suffix(decl)
        ),
        ParamRange::Choices(choices) if bad.index.is_some() => format!(
            "parameter '{name}' element '{value}' is not one of: {}",
            choices.join(", ")
        ),
        ParamRange::Choices(choices) => format!(
            "parameter '{name}' = '{value}' is not one of: {}",
            choices.join(", ")
        ),
        ParamRange::None => format!("parameter '{name}'{at} must be finite, got {value}"),
    })
}

/// The rcl_interfaces descriptor of a declaration. The unit goes into the description as
/// `[unit]` (rcl_interfaces has no unit field); choices, per-element ranges and the default go
/// into `additional_constraints`; `read_only` is `!runtime`.
pub fn descriptor(decl: &Decl) -> msgs::ParameterDescriptor {
    let mut d = msgs::ParameterDescriptor {
        name: decl.name.clone(),
        r#type: kind_code(decl.kind),
        description: match unit(decl) {
            Some(u) => format!("{} [{u}]", decl.description),
            None => decl.description.clone(),
        },
        read_only: !decl.runtime,
        dynamic_typing: false,
        ..Default::default()
    };
    let each = matches!(decl.kind, ParamKind::DoubleArray | ParamKind::StringArray);
    let mut constraints = Vec::new();
    match decl.range {
        ParamRange::None => {}
        ParamRange::Float { min, max } => {
            d.floating_point_range.push(msgs::FloatingPointRange {
                from_value: min,
                to_value: max,
                step: 0.0,
            });
            if each {
                constraints.push(format!(
                    "each element in [{min}, {max}]{}",
                    unit_suffix(decl)
                ));
            }
        }
        ParamRange::Int { min, max } => {
            d.integer_range.push(msgs::IntegerRange {
                from_value: min,
                to_value: max,
                step: 0,
            });
        }
        ParamRange::Choices(choices) => {
            constraints.push(format!(
                "{}one of: {}",
                if each { "each element " } else { "" },
                choices.join(", ")
            ));
        }
    }
    if !decl.default.is_empty() {
        constraints.push(format!("default: {}", decl.default));
    }
    if !decl.runtime {
        constraints.push("set at start-up only".to_string());
    }
    d.additional_constraints = constraints.join("; ");
    d
}

// =============================================================================================
// DDS side
// =============================================================================================

/// Where event stamps come from (the node clock; sim time under `use_sim_time`).
pub type Clock = Arc<dyn Fn() -> msgs::Time + Send + Sync>;
/// Called with every accepted batch's effects, after it is applied (forward to the solver).
pub type OnApplied<E> = Box<dyn Fn(&[E]) + Send + Sync>;

struct Shared<S: ParamStore> {
    table: Mutex<ParamTable<S>>,
    events: Publisher<msgs::ParameterEvent>,
    node_fqn: String,
    clock: Clock,
    on_applied: OnApplied<S::Effect>,
}

fn params_of(v: &[(String, ParamValue)]) -> Vec<msgs::Parameter> {
    v.iter()
        .map(|(n, v)| msgs::Parameter {
            name: n.clone(),
            value: to_wire(v),
        })
        .collect()
}

impl<S: ParamStore> Shared<S> {
    fn lock(&self) -> MutexGuard<'_, ParamTable<S>> {
        // The table is only assigned after a batch validated (set_batch is all-or-nothing), so a
        // panic elsewhere while holding the lock cannot leave it half-changed.
        self.table.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn announce(&self, new: Vec<msgs::Parameter>, o: &Outcome<S::Effect>) {
        let mut new = new;
        new.extend(params_of(&o.new));
        if new.is_empty() && o.changed.is_empty() && o.deleted.is_empty() {
            return;
        }
        let ev = msgs::ParameterEvent {
            stamp: (self.clock)(),
            node: self.node_fqn.clone(),
            new_parameters: new,
            changed_parameters: params_of(&o.changed),
            deleted_parameters: o
                .deleted
                .iter()
                .map(|n| msgs::Parameter {
                    name: n.clone(),
                    value: msgs::ParameterValue::default(),
                })
                .collect(),
        };
        if let Err(e) = self.events.publish(ev) {
            log::warn!("parameter event publish failed: {e:?}");
        }
        if !o.effects.is_empty() {
            (self.on_applied)(&o.effects);
        }
    }
}

/// Local access to the served table (from the node's own code).
pub struct ParameterHandle<S: ParamStore> {
    shared: Arc<Shared<S>>,
}

impl<S: ParamStore> Clone for ParameterHandle<S> {
    fn clone(&self) -> Self {
        ParameterHandle {
            shared: Arc::clone(&self.shared),
        }
    }
}

impl<S: ParamStore> ParameterHandle<S> {
    /// The current value of `name`.
    pub fn get(&self, name: &str) -> Option<ParamValue> {
        self.shared.lock().get(name)
    }

    /// Runs `f` on the store (to read several typed fields at once).
    pub fn with_store<R>(&self, f: impl FnOnce(&S) -> R) -> R {
        f(self.shared.lock().store())
    }

    /// Sets from the node itself (e.g. the emitter services), atomically, with the same checks,
    /// events and effects as a remote `set_parameters_atomically`.
    pub fn set(&self, params: &[msgs::Parameter]) -> Result<(), String> {
        let outcome = self.shared.lock().set_atomically(params, true)?;
        self.shared.announce(Vec::new(), &outcome);
        Ok(())
    }

    /// Changes the store directly (e.g. reset), announcing what `f` reports.
    pub fn update(&self, f: impl FnOnce(&mut S) -> Outcome<S::Effect>) {
        let outcome = f(self.shared.lock().store_mut());
        self.shared.announce(Vec::new(), &outcome);
    }
}

/// Options for [`ParameterServer::new`].
pub struct ParameterServerOptions<E> {
    /// Event stamps.
    pub clock: Clock,
    /// Effects of every accepted batch.
    pub on_applied: OnApplied<E>,
}

type Srv<Req, Resp> = Server<Req, Resp>;

/// The six services. Spawn [`ParameterServer::serve`] on the runtime.
pub struct ParameterServer<S: ParamStore> {
    shared: Arc<Shared<S>>,
    list: Srv<msgs::ListParametersRequest, msgs::ListParametersResponse>,
    get: Srv<msgs::NamesRequest, msgs::GetParametersResponse>,
    types: Srv<msgs::NamesRequest, msgs::GetParameterTypesResponse>,
    set: Srv<msgs::SetParametersRequest, msgs::SetParametersResponse>,
    set_atomic: Srv<msgs::SetParametersRequest, msgs::SetParametersAtomicallyResponse>,
    describe: Srv<msgs::NamesRequest, msgs::DescribeParametersResponse>,
}

/// rmw_qos_profile_services_default: reliable, volatile, keep-last.
pub fn service_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 100 })
}

/// Creates a server on `<node fqn>/<service>` with ServiceMapping::Enhanced (Fast DDS, rclcpp,
/// rclpy).
pub fn create_private_server<Req, Resp>(
    node: &mut Node,
    service: &str,
    pkg: &str,
    srv_type: &str,
) -> Result<Server<Req, Resp>, SetupError>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    let fqn = node.fully_qualified_name();
    let name = Name::new(&fqn, service).map_err(|source| SetupError::Name {
        node: fqn.clone(),
        source,
    })?;
    node.create_server::<Req, Resp>(
        ServiceMapping::Enhanced,
        &name,
        &ServiceTypeName::new(pkg, srv_type),
        service_qos(),
        service_qos(),
    )
    .map_err(|source| SetupError::CreateService {
        service: format!("{fqn}/{service}"),
        source,
    })
}

impl<S: ParamStore> ParameterServer<S> {
    /// Creates the six services and the event publisher on `events_topic`
    /// (`context.get_parameter_events_topic()`) over a table whose start-up overrides are
    /// already applied, and announces every parameter as new.
    pub fn new(
        node: &mut Node,
        events_topic: &Topic,
        table: ParamTable<S>,
        opts: ParameterServerOptions<S::Effect>,
    ) -> Result<(Self, ParameterHandle<S>), SetupError> {
        let events = node
            .create_publisher::<msgs::ParameterEvent>(events_topic, None)
            .map_err(SetupError::CreatePublisher)?;
        let rcl = "rcl_interfaces";
        let list = create_private_server(node, "list_parameters", rcl, "ListParameters")?;
        let get = create_private_server(node, "get_parameters", rcl, "GetParameters")?;
        let types = create_private_server(node, "get_parameter_types", rcl, "GetParameterTypes")?;
        let set = create_private_server(node, "set_parameters", rcl, "SetParameters")?;
        let set_atomic = create_private_server(
            node,
            "set_parameters_atomically",
            rcl,
            "SetParametersAtomically",
        )?;
        let describe =
            create_private_server(node, "describe_parameters", rcl, "DescribeParameters")?;
        let initial = table.all();
        let shared = Arc::new(Shared {
            table: Mutex::new(table),
            events,
            node_fqn: node.fully_qualified_name(),
            clock: opts.clock,
            on_applied: opts.on_applied,
        });
        shared.announce(initial, &Outcome::default());
        let handle = ParameterHandle {
            shared: Arc::clone(&shared),
        };
        Ok((
            ParameterServer {
                shared,
                list,
                get,
                types,
                set,
                set_atomic,
                describe,
            },
            handle,
        ))
    }

    /// Serves all six until the streams end (they end when the node is dropped).
    pub async fn serve(self) {
        let sh = &self.shared;
        let list = serve_one(&self.list, |req: msgs::ListParametersRequest| {
            msgs::ListParametersResponse {
                result: sh.lock().list(&req.prefixes, req.depth),
            }
        });
        let get = serve_one(&self.get, |req: msgs::NamesRequest| {
            msgs::GetParametersResponse {
                values: sh.lock().get_values(&req.names),
            }
        });
        let types = serve_one(&self.types, |req: msgs::NamesRequest| {
            msgs::GetParameterTypesResponse {
                types: sh.lock().types(&req.names),
            }
        });
        let describe = serve_one(&self.describe, |req: msgs::NamesRequest| {
            msgs::DescribeParametersResponse {
                descriptors: sh.lock().describe(&req.names),
            }
        });
        let set = serve_one(&self.set, |req: msgs::SetParametersRequest| {
            let (results, outcome) = sh.lock().set_each(&req.parameters);
            for (r, p) in results.iter().zip(&req.parameters) {
                if !r.successful {
                    log::info!("rejected parameter {}: {}", p.name, r.reason);
                }
            }
            sh.announce(Vec::new(), &outcome);
            msgs::SetParametersResponse { results }
        });
        let set_atomic = serve_one(&self.set_atomic, |req: msgs::SetParametersRequest| {
            let res = sh.lock().set_atomically(&req.parameters, true);
            let result = match res {
                Ok(outcome) => {
                    sh.announce(Vec::new(), &outcome);
                    ok_result()
                }
                Err(reason) => {
                    log::info!("rejected atomic parameter set: {reason}");
                    msgs::SetParametersResult {
                        successful: false,
                        reason,
                    }
                }
            };
            msgs::SetParametersAtomicallyResponse { result }
        });
        futures::join!(list, get, types, describe, set, set_atomic);
    }
}

/// Answers every request on `server` with `handle(request)`.
pub async fn serve_one<Req, Resp>(server: &Server<Req, Resp>, handle: impl Fn(Req) -> Resp)
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    let mut requests = std::pin::pin!(server.receive_request_stream());
    while let Some(item) = requests.next().await {
        match item {
            Ok((id, req)) => {
                let resp = handle(req);
                if let Err(e) = server.async_send_response(id, resp).await {
                    log::warn!("service response failed: {e:?}");
                }
            }
            Err(e) => log::warn!("service request failed: {e:?}"),
        }
    }
}
