//! `--ros-args` parsing (the subset rcl implements that this node needs).
//!
//! Owns: `-r/--remap from:=to` (incl. `__node`, `__name`, `__ns`, and `node_name:from:=to`),
//! `-p/--param name:=value` (YAML-style scalars and flow sequences), `--params-file FILE`
//! (the standard `node: {ros__parameters: …}` YAML, node keys matched with `*`/`**` wildcards,
//! `/**` included; see [`params_file`]), `--log-level [name:=]LEVEL`, `-e/--enclave X` (ignored).
//! Everything outside `--ros-args … [--]` is returned as application arguments.
//! Reads: the argument list and the params files. Writes: `RosArgs`, parameter lists.

use crate::ros::msgs::{self, parameter_type as pt};

/// Errors in the `--ros-args` section (and in params files).
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[allow(missing_docs)] // the messages say it
pub enum ArgsError {
    #[error("{flag} needs an argument")]
    MissingValue { flag: String },
    #[error("expected NAME:=VALUE after {flag}, got '{got}'")]
    NotAssignment { flag: String, got: String },
    #[error("unknown --ros-args flag '{0}'")]
    UnknownFlag(String),
    #[error("unknown log level '{0}' (debug, info, warn, error, fatal)")]
    LogLevel(String),
    #[error("invalid value for parameter '{name}': {reason}")]
    Value { name: String, reason: String },
    #[error("params file {path}: {reason}")]
    ParamsFile { path: String, reason: String },
}

/// rcl log severities.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// DEBUG
    Debug = 10,
    /// INFO
    Info = 20,
    /// WARN
    Warn = 30,
    /// ERROR
    Error = 40,
    /// FATAL
    Fatal = 50,
}

impl Severity {
    /// Parses a level name (case-insensitive).
    pub fn parse(s: &str) -> Option<Self> {
        match s.to_ascii_lowercase().as_str() {
            "debug" => Some(Severity::Debug),
            "info" => Some(Severity::Info),
            "warn" | "warning" => Some(Severity::Warn),
            "error" => Some(Severity::Error),
            "fatal" => Some(Severity::Fatal),
            _ => None,
        }
    }
}

/// The parsed command line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `-r __node:=NAME`
    pub node_name: Option<String>,
    /// `-r __ns:=/NS`
    pub namespace: Option<String>,
    /// Topic/service remaps `(from, to)` in the order given.
    pub remaps: Vec<(String, String)>,
    /// `-p name:=value`, in order.
    pub params: Vec<msgs::Parameter>,
    /// `--params-file FILE`, in order.
    pub params_files: Vec<String>,
    /// `--log-level`
    pub log_level: Option<Severity>,
    /// Arguments that are not ROS arguments (`argv[0]` excluded).
    pub app_args: Vec<String>,
}

impl RosArgs {
    /// Parse `args` (without `argv[0]`). `node` is the node's default name, used to apply
    /// node-targeted remaps/params (`sph_fluid:__ns:=/x`) and ignore others.
    pub fn parse<I: IntoIterator<Item = String>>(args: I, node: &str) -> Result<Self, ArgsError> {
        let mut out = RosArgs::default();
        let mut it = args.into_iter();
        let mut in_ros = false;
        while let Some(a) = it.next() {
            if a == "--ros-args" {
                in_ros = true;
                continue;
            }
            if !in_ros {
                out.app_args.push(a);
                continue;
            }
            let mut value = |flag: &str| {
                it.next().ok_or(ArgsError::MissingValue {
                    flag: flag.to_string(),
                })
            };
            match a.as_str() {
                "--" => in_ros = false,
                "-r" | "--remap" => {
                    let v = value(&a)?;
                    let (from, to) = split_assign(&a, &v)?;
                    if let Some(from) = for_this_node(from, node) {
                        match from {
                            "__node" | "__name" => out.node_name = Some(to.to_string()),
                            "__ns" => out.namespace = Some(to.to_string()),
                            _ => out.remaps.push((from.to_string(), to.to_string())),
                        }
                    }
                }
                "-p" | "--param" => {
                    let v = value(&a)?;
                    let (name, val) = split_assign(&a, &v)?;
                    if let Some(name) = for_this_node(name, node) {
                        let value = parse_value(val).map_err(|reason| ArgsError::Value {
                            name: name.to_string(),
                            reason,
                        })?;
                        out.params.push(msgs::Parameter {
                            name: name.to_string(),
                            value,
                        });
                    }
                }
                "--params-file" => out.params_files.push(value(&a)?),
                "--log-level" => {
                    let v = value(&a)?;
                    // `--log-level LEVEL` or `--log-level logger:=LEVEL` (only ours counts).
                    let level = match v.split_once(":=") {
                        Some((logger, l)) if logger == node => Some(l),
                        Some(_) => None,
                        None => Some(v.as_str()),
                    };
                    if let Some(l) = level {
                        out.log_level =
                            Some(Severity::parse(l).ok_or_else(|| ArgsError::LogLevel(l.into()))?);
                    }
                }
                "-e" | "--enclave" => {
                    value(&a)?;
                }
                "--enable-rosout-logs"
                | "--disable-rosout-logs"
                | "--enable-stdout-logs"
                | "--disable-stdout-logs"
                | "--enable-external-lib-logs"
                | "--disable-external-lib-logs" => {}
                other => return Err(ArgsError::UnknownFlag(other.to_string())),
            }
        }
        Ok(out)
    }

    /// The remapped name of a topic, or the name itself. A rule matches the name as the node
    /// writes it (`fluid/particles`) or its resolved form under the namespace `ns`
    /// (`/ns/fluid/particles`); the last matching rule wins, as in rcl.
    pub fn remap<'a>(&'a self, name: &'a str, ns: &str) -> &'a str {
        let resolved = resolve(name, ns);
        self.remaps
            .iter()
            .rev()
            .find(|(from, _)| from == name || resolve(from, ns) == resolved)
            .map_or(name, |(_, to)| to.as_str())
    }

    /// Every parameter override for the node `fqn`: the params files in order, then `-p` (so
    /// `-p` wins over a file).
    pub fn overrides(&self, fqn: &str) -> Result<Vec<msgs::Parameter>, ArgsError> {
        let mut out = Vec::new();
        for path in &self.params_files {
            let text = std::fs::read_to_string(path).map_err(|e| ArgsError::ParamsFile {
                path: path.clone(),
                reason: e.to_string(),
            })?;
            out.extend(
                params_file(&text, fqn).map_err(|reason| ArgsError::ParamsFile {
                    path: path.clone(),
                    reason,
                })?,
            );
        }
        out.extend(self.params.iter().cloned());
        Ok(out)
    }
}

/// A topic name resolved under a namespace (`a/b` under `/ns` is `/ns/a/b`; absolute names stay).
pub fn resolve(name: &str, ns: &str) -> String {
    if name.starts_with('/') {
        name.to_string()
    } else {
        format!("{}/{}", ns.trim_end_matches('/'), name)
    }
}

/// Whether a params-file node key (`/**`, `sph_fluid`, `/ns/sph_fluid`, `/ns/*`, …) names the
/// node `fqn` (`/ns/name`). `*` matches one name token, `**` any number of them.
pub fn node_key_matches(key: &str, fqn: &str) -> bool {
    fn go(p: &[&str], n: &[&str]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some(&"**"), _) => go(&p[1..], n) || (!n.is_empty() && go(p, &n[1..])),
            (Some(&"*"), Some(_)) => go(&p[1..], &n[1..]),
            (Some(a), Some(b)) if a == b => go(&p[1..], &n[1..]),
            _ => false,
        }
    }
    let toks = |s: &str| {
        s.split('/')
            .filter(|t| !t.is_empty())
            .map(str::to_string)
            .collect::<Vec<_>>()
    };
    let (k, n) = (toks(key), toks(fqn));
    let k: Vec<&str> = k.iter().map(String::as_str).collect();
    let n: Vec<&str> = n.iter().map(String::as_str).collect();
    if !key.starts_with('/') && !k.contains(&"*") && !k.contains(&"**") {
        // A relative key names the node by its base name (or a namespace-relative path).
        return n.ends_with(&k);
    }
    go(&k, &n)
}

/// The parameters a params file sets for the node `fqn`, in file order: every
/// `<node key>: {ros__parameters: {…}}` block whose key matches (nested namespace keys are
/// joined with `/`), nested maps flattened to dotted names.
pub fn params_file(text: &str, fqn: &str) -> Result<Vec<msgs::Parameter>, String> {
    use serde_yaml_ng::Value;
    let root: Value = serde_yaml_ng::from_str(text).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    fn walk(
        v: &Value,
        path: &str,
        fqn: &str,
        out: &mut Vec<msgs::Parameter>,
    ) -> Result<(), String> {
        let Value::Mapping(m) = v else {
            return Err(format!("'{path}' must be a mapping"));
        };
        for (k, child) in m {
            let key = k
                .as_str()
                .ok_or_else(|| format!("key {k:?} under '{path}' is not a string"))?;
            if key == "ros__parameters" {
                if node_key_matches(path, fqn) {
                    flatten(child, "", out)?;
                }
            } else {
                let sub = if path.is_empty() {
                    key.to_string()
                } else {
                    format!("{path}/{key}")
                };
                walk(child, &sub, fqn, out)?;
            }
        }
        Ok(())
    }
    fn flatten(v: &Value, prefix: &str, out: &mut Vec<msgs::Parameter>) -> Result<(), String> {
        let Value::Mapping(m) = v else {
            return Err("ros__parameters must be a mapping".into());
        };
        for (k, child) in m {
            let key = match k {
                Value::String(s) => s.clone(),
                Value::Number(n) => n.to_string(),
                other => return Err(format!("parameter key {other:?} is not a string")),
            };
            let name = if prefix.is_empty() {
                key
            } else {
                format!("{prefix}.{key}")
            };
            match child {
                Value::Mapping(_) => flatten(child, &name, out)?,
                _ => out.push(msgs::Parameter {
                    value: yaml_value(child).map_err(|e| format!("parameter '{name}': {e}"))?,
                    name,
                }),
            }
        }
        Ok(())
    }
    walk(&root, "", fqn, &mut out)?;
    Ok(out)
}

/// A YAML value of a params file as a ParameterValue (scalars and sequences of one type; an
/// integer sequence is an integer array, coerced later where the parameter is a double array).
fn yaml_value(v: &serde_yaml_ng::Value) -> Result<msgs::ParameterValue, String> {
    use serde_yaml_ng::Value;
    let mut w = msgs::ParameterValue::default();
    match v {
        Value::Bool(b) => {
            w.r#type = pt::BOOL;
            w.bool_value = *b;
        }
        Value::Number(n) if n.is_i64() => {
            w.r#type = pt::INTEGER;
            w.integer_value = n.as_i64().unwrap_or_default();
        }
        Value::Number(n) => {
            w.r#type = pt::DOUBLE;
            w.double_value = n.as_f64().unwrap_or(f64::NAN);
        }
        Value::String(s) => {
            w.r#type = pt::STRING;
            w.string_value = s.clone();
        }
        Value::Sequence(seq) if seq.is_empty() => w.r#type = pt::STRING_ARRAY,
        Value::Sequence(seq) if seq.iter().all(Value::is_bool) => {
            w.r#type = pt::BOOL_ARRAY;
            w.bool_array_value = seq.iter().filter_map(Value::as_bool).collect();
        }
        Value::Sequence(seq) if seq.iter().all(|x| x.is_i64()) => {
            w.r#type = pt::INTEGER_ARRAY;
            w.integer_array_value = seq.iter().filter_map(Value::as_i64).collect();
        }
        Value::Sequence(seq) if seq.iter().all(Value::is_number) => {
            w.r#type = pt::DOUBLE_ARRAY;
            w.double_array_value = seq.iter().filter_map(Value::as_f64).collect();
        }
        Value::Sequence(seq) if seq.iter().all(Value::is_string) => {
            w.r#type = pt::STRING_ARRAY;
            w.string_array_value = seq
                .iter()
                .filter_map(|x| x.as_str().map(str::to_string))
                .collect();
        }
        other => return Err(format!("unsupported value {other:?}")),
    }
    Ok(w)
}

fn split_assign<'a>(flag: &str, v: &'a str) -> Result<(&'a str, &'a str), ArgsError> {
    v.split_once(":=").ok_or_else(|| ArgsError::NotAssignment {
        flag: flag.to_string(),
        got: v.to_string(),
    })
}

/// `node:rest` → Some(rest) if node matches, None if it names another node; `rest` → Some(rest).
fn for_this_node<'a>(s: &'a str, node: &str) -> Option<&'a str> {
    match s.split_once(':') {
        Some((n, rest)) if !n.is_empty() => (n == node).then_some(rest),
        _ => Some(s),
    }
}

fn scalar(s: &str) -> msgs::ParameterValue {
    let t = s.trim();
    let mut v = msgs::ParameterValue::default();
    let unquoted = t
        .strip_prefix('"')
        .and_then(|x| x.strip_suffix('"'))
        .or_else(|| t.strip_prefix('\'').and_then(|x| x.strip_suffix('\'')));
    if let Some(u) = unquoted {
        v.r#type = pt::STRING;
        v.string_value = u.to_string();
    } else if matches!(t, "true" | "True" | "TRUE") {
        v.r#type = pt::BOOL;
        v.bool_value = true;
    } else if matches!(t, "false" | "False" | "FALSE") {
        v.r#type = pt::BOOL;
    } else if let Ok(i) = t.parse::<i64>() {
        v.r#type = pt::INTEGER;
        v.integer_value = i;
    } else if let Some(d) = parse_float(t) {
        v.r#type = pt::DOUBLE;
        v.double_value = d;
    } else {
        v.r#type = pt::STRING;
        v.string_value = t.to_string();
    }
    v
}

fn parse_float(t: &str) -> Option<f64> {
    match t {
        ".inf" | ".Inf" | "+.inf" => Some(f64::INFINITY),
        "-.inf" | "-.Inf" => Some(f64::NEG_INFINITY),
        ".nan" | ".NaN" => Some(f64::NAN),
        _ if t.chars().any(|c| c.is_ascii_digit()) => t.parse::<f64>().ok(),
        _ => None,
    }
}

/// A `-p` value as rcl parses it (YAML-ish): scalars and one-level `[a, b]` sequences.
pub fn parse_value(s: &str) -> Result<msgs::ParameterValue, String> {
    let t = s.trim();
    let Some(inner) = t.strip_prefix('[').and_then(|x| x.strip_suffix(']')) else {
        return Ok(scalar(t));
    };
    let items: Vec<msgs::ParameterValue> = if inner.trim().is_empty() {
        Vec::new()
    } else {
        inner.split(',').map(scalar).collect()
    };
    let mut v = msgs::ParameterValue::default();
    let kinds: Vec<u8> = items.iter().map(|i| i.r#type).collect();
    if items.is_empty() {
        v.r#type = pt::STRING_ARRAY; // coerced to the declared array type later
    } else if kinds.iter().all(|&k| k == pt::BOOL) {
        v.r#type = pt::BOOL_ARRAY;
        v.bool_array_value = items.iter().map(|i| i.bool_value).collect();
    } else if kinds.iter().all(|&k| k == pt::INTEGER) {
        v.r#type = pt::INTEGER_ARRAY;
        v.integer_array_value = items.iter().map(|i| i.integer_value).collect();
    } else if kinds.iter().all(|&k| k == pt::INTEGER || k == pt::DOUBLE) {
        v.r#type = pt::DOUBLE_ARRAY;
        v.double_array_value = items
            .iter()
            .map(|i| {
                if i.r#type == pt::INTEGER {
                    i.integer_value as f64
                } else {
                    i.double_value
                }
            })
            .collect();
    } else if kinds.iter().all(|&k| k == pt::STRING) {
        v.r#type = pt::STRING_ARRAY;
        v.string_array_value = items.into_iter().map(|i| i.string_value).collect();
    } else {
        return Err(format!("mixed element types in '{t}'"));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<RosArgs, ArgsError> {
        RosArgs::parse(s.split_whitespace().map(String::from), "sph_fluid")
    }

    #[test]
    fn names_params_and_app_args() {
        let a = parse(
            "--points 10 --ros-args -r __node:=fluid -r __ns:=/sim -r fluid/particles:=/cloud \
             -p publish_rate:=20 -p gravity:=[0,0,-9.8] -p backend:=gpu -p other:x:=1 \
             --log-level debug -- --run-secs 3",
        )
        .expect("parses");
        assert_eq!(a.node_name.as_deref(), Some("fluid"));
        assert_eq!(a.namespace.as_deref(), Some("/sim"));
        assert_eq!(a.remap("fluid/particles", "/sim"), "/cloud");
        assert_eq!(a.remap("fluid/stats", "/sim"), "fluid/stats");
        assert_eq!(a.app_args, ["--points", "10", "--run-secs", "3"]);
        assert_eq!(a.log_level, Some(Severity::Debug));
        assert_eq!(a.params.len(), 3);
        assert_eq!(
            (a.params[0].value.r#type, a.params[0].value.integer_value),
            (pt::INTEGER, 20)
        );
        assert_eq!(a.params[1].value.double_array_value, vec![0.0, 0.0, -9.8]);
        assert_eq!(a.params[2].value.string_value, "gpu");
    }

    #[test]
    fn values() {
        assert_eq!(parse_value("1.5").map(|v| v.r#type), Ok(pt::DOUBLE));
        assert_eq!(parse_value("1e-3").map(|v| v.double_value), Ok(1e-3));
        assert_eq!(parse_value("true").map(|v| v.r#type), Ok(pt::BOOL));
        assert_eq!(parse_value("'10'").map(|v| v.string_value), Ok("10".into()));
        assert_eq!(
            parse_value("[x, y]").map(|v| v.string_array_value),
            Ok(vec!["x".into(), "y".into()])
        );
        assert!(parse_value("[1, a]").is_err());
    }

    #[test]
    fn remap_matches_resolved_names() {
        let a = parse("--ros-args -r /sim/fluid/stats:=stats2").expect("parses");
        assert_eq!(a.remap("fluid/stats", "/sim"), "stats2");
        assert_eq!(a.remap("fluid/stats", "/"), "fluid/stats");
    }

    #[test]
    fn node_keys() {
        assert!(node_key_matches("/**", "/sph_fluid"));
        assert!(node_key_matches("/**", "/a/b/sph_fluid"));
        assert!(node_key_matches("sph_fluid", "/a/sph_fluid"));
        assert!(node_key_matches("/a/sph_fluid", "/a/sph_fluid"));
        assert!(!node_key_matches("/b/sph_fluid", "/a/sph_fluid"));
        assert!(node_key_matches("/a/*", "/a/sph_fluid"));
        assert!(!node_key_matches("/*", "/a/sph_fluid"));
        assert!(node_key_matches("/**/sph_fluid", "/a/b/sph_fluid"));
        assert!(!node_key_matches("other", "/sph_fluid"));
    }

    #[test]
    fn params_file_layout() {
        let text = "
/**:
  ros__parameters:
    publish_rate: 20
    cloud_fields: [x, y, z]
sph_fluid:
  ros__parameters:
    viscosity: 1.0e-3
    emitters: [nozzle]
    emitters:
      nozzle:
        position: [0.5, 0.1, 0.5]
other_node:
  ros__parameters:
    viscosity: 0.5
sim:
  sph_fluid:
    ros__parameters:
      frame_id: map
";
        // (a YAML mapping with a duplicate key is an error: check that first)
        assert!(params_file(text, "/sph_fluid").is_err());
        let text = text.replace("    emitters: [nozzle]\n", "");
        let p = params_file(&text, "/sph_fluid").expect("parses");
        let names: Vec<&str> = p.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "publish_rate",
                "cloud_fields",
                "viscosity",
                "emitters.nozzle.position"
            ]
        );
        assert_eq!(p[0].value.r#type, pt::INTEGER);
        assert_eq!(p[2].value.double_value, 1.0e-3);
        assert_eq!(p[3].value.double_array_value, vec![0.5, 0.1, 0.5]);
        let p = params_file(&text, "/sim/sph_fluid").expect("parses");
        assert!(
            p.iter()
                .any(|p| p.name == "frame_id" && p.value.string_value == "map")
        );
        assert!(params_file("a: [1", "/x").is_err());
    }

    #[test]
    fn errors() {
        assert!(matches!(
            parse("--ros-args -p x"),
            Err(ArgsError::NotAssignment { .. })
        ));
        assert!(matches!(
            parse("--ros-args -p"),
            Err(ArgsError::MissingValue { .. })
        ));
        assert!(matches!(
            parse("--ros-args --bogus"),
            Err(ArgsError::UnknownFlag(_))
        ));
    }
}
