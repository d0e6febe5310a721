//! The emitters and sinks as parameters: `emitters` and `sinks` (the nav2 plugin-list pattern)
//! declare `emitters.<name>.*` and `sinks.<name>.*`; this module has their declarations, their
//! values as [`ParamValue`]s and the msg conversions of the emitter services.
//!
//! Reads: nothing. Writes: nothing (`store` owns the state).

use crate::emit::{EmitterDef, SinkDef};
use crate::params::{ParamKind, ParamRange, ParamValue};
use crate::ros::msgs;
use crate::ros::parameters::Decl;

/// Fields of `emitters.<name>.*`.
pub(crate) const EMITTER_FIELDS: &[&str] = &[
    "position",
    "direction",
    "radius",
    "speed",
    "start",
    "stop",
    "enabled",
];
/// Fields of `sinks.<name>.*`.
pub(crate) const SINK_FIELDS: &[&str] = &["min", "max", "enabled"];

/// One field of an emitter or sink: kind, unit, description, range, default text.
type FieldRow = (
    ParamKind,
    &'static str,
    &'static str,
    ParamRange,
    &'static str,
);

const XYZ: ParamRange = ParamRange::Float {
    min: -1.0e4,
    max: 1.0e4,
};

fn emitter_row(field: &str) -> Option<FieldRow> {
    use ParamKind::*;
    let f = |min, max| ParamRange::Float { min, max };
    Some(match field {
        "position" => (
            DoubleArray,
            "m",
            "Nozzle disc centre [x, y, z], inside the domain",
            XYZ,
            "",
        ),
        "direction" => (
            DoubleArray,
            "1",
            "Emission direction [x, y, z] (normalised on use; not zero)",
            f(-1.0e3, 1.0e3),
            "[0, 0, -1]",
        ),
        "radius" => (Double, "m", "Nozzle disc radius", f(1e-4, 10.0), "0.03"),
        "speed" => (
            Double,
            "m/s",
            "Exit speed; 0 pauses the nozzle",
            f(0.0, crate::emit::MAX_EMITTER_SPEED),
            "1.0",
        ),
        "start" => (
            Double,
            "s",
            "Simulated time at which emission starts",
            f(0.0, 1.0e9),
            "0.0",
        ),
        "stop" => (
            Double,
            "s",
            "Simulated time at which emission stops; negative = never",
            f(-1.0, 1.0e9),
            "-1.0",
        ),
        "enabled" => (
            Bool,
            "",
            "Whether the nozzle runs",
            ParamRange::None,
            "true",
        ),
        _ => return None,
    })
}

fn sink_row(field: &str) -> Option<FieldRow> {
    use ParamKind::*;
    Some(match field {
        "min" => (
            DoubleArray,
            "m",
            "Lower corner [x, y, z] of the box",
            XYZ,
            "",
        ),
        "max" => (
            DoubleArray,
            "m",
            "Upper corner [x, y, z] of the box",
            XYZ,
            "",
        ),
        "enabled" => (
            Bool,
            "",
            "Whether the sink removes particles",
            ParamRange::None,
            "",
        ),
        _ => return None,
    })
}

fn field_decl(full: String, what: String, row: FieldRow) -> Decl {
    let (kind, unit, description, range, default) = row;
    Decl {
        name: full,
        kind,
        unit,
        description: format!("{what}: {description}"),
        range,
        runtime: true,
        default: default.to_string(),
    }
}

/// The declaration of `emitters.<name>.<field>`.
pub(crate) fn emitter_decl(name: &str, field: &str) -> Option<Decl> {
    let row = emitter_row(field)?;
    Some(field_decl(
        format!("emitters.{name}.{field}"),
        format!("Emitter '{name}'"),
        row,
    ))
}

/// The declaration of `sinks.<name>.<field>`.
pub(crate) fn sink_decl(name: &str, field: &str) -> Option<Decl> {
    let row = sink_row(field)?;
    Some(field_decl(
        format!("sinks.{name}.{field}"),
        format!("Sink '{name}'"),
        row,
    ))
}

/// The declaration of the `emitters` or `sinks` list.
pub(crate) fn list_decl(which: &str) -> Decl {
    let description = if which == "emitters" {
        "Names of the nozzle emitters; adding a name declares emitters.<name>.* and creates it, removing one removes it"
    } else {
        "Names of the box sinks; adding a name declares sinks.<name>.* and creates it, removing one removes it"
    };
    Decl {
        name: which.to_string(),
        kind: ParamKind::StringArray,
        unit: "",
        description: description.to_string(),
        range: ParamRange::None,
        runtime: true,
        default: String::new(),
    }
}

/// `emitters.<name>.<field>` → (name, field) for a known field.
pub(crate) fn split_dynamic<'a>(
    prefix: &str,
    name: &'a str,
    fields: &[&str],
) -> Option<(&'a str, &'a str)> {
    let rest = name.strip_prefix(prefix)?.strip_prefix('.')?;
    let (n, f) = rest.rsplit_once('.')?;
    (valid_name(n) && fields.contains(&f)).then_some((n, f))
}

/// Emitter and sink names: ROS parameter name tokens ([`crate::scene::is_name_token`]).
pub use crate::scene::is_name_token as valid_name;

fn arr3(v: &ParamValue, what: &str) -> Result<[f64; 3], String> {
    match v {
        ParamValue::DoubleArray(a) if a.len() == 3 => Ok([a[0], a[1], a[2]]),
        _ => Err(format!("parameter '{what}' needs 3 values [x, y, z]")),
    }
}

/// A new emitter's definition before its parameters are set: above the domain centre, pointing
/// down.
pub(crate) fn default_emitter(name: &str, dmin: [f64; 3], dmax: [f64; 3]) -> EmitterDef {
    let mid = |a: usize| 0.5 * (dmin[a] + dmax[a]);
    EmitterDef {
        name: name.to_string(),
        position: [mid(0), mid(1), dmax[2] - 0.25 * (dmax[2] - dmin[2])],
        direction: [0.0, 0.0, -1.0],
        radius: 0.03,
        speed: 1.0,
        start: 0.0,
        stop: None,
        enabled: true,
    }
}

pub(crate) fn default_sink(name: &str, dmin: [f64; 3], dmax: [f64; 3]) -> SinkDef {
    // A thin slab at the floor, disabled until its box is set.
    SinkDef {
        name: name.to_string(),
        min: dmin,
        max: [dmax[0], dmax[1], dmin[2] + 0.01 * (dmax[2] - dmin[2])],
        enabled: false,
    }
}

pub(crate) fn emitter_get(e: &EmitterDef, field: &str) -> Option<ParamValue> {
    Some(match field {
        "position" => ParamValue::DoubleArray(e.position.to_vec()),
        "direction" => ParamValue::DoubleArray(e.direction.to_vec()),
        "radius" => ParamValue::Double(e.radius),
        "speed" => ParamValue::Double(e.speed),
        "start" => ParamValue::Double(e.start),
        "stop" => ParamValue::Double(e.stop.unwrap_or(-1.0)),
        "enabled" => ParamValue::Bool(e.enabled),
        _ => return None,
    })
}

pub(crate) fn emitter_set(
    e: &mut EmitterDef,
    field: &str,
    v: &ParamValue,
    full: &str,
) -> Result<(), String> {
    match (field, v) {
        ("position", v) => e.position = arr3(v, full)?,
        ("direction", v) => e.direction = arr3(v, full)?,
        ("radius", ParamValue::Double(d)) => e.radius = *d,
        ("speed", ParamValue::Double(d)) => e.speed = *d,
        ("start", ParamValue::Double(d)) => e.start = *d,
        ("stop", ParamValue::Double(d)) => e.stop = (*d >= 0.0).then_some(*d),
        ("enabled", ParamValue::Bool(b)) => e.enabled = *b,
        _ => return Err(format!("parameter '{full}' got a value of the wrong type")),
    }
    Ok(())
}

pub(crate) fn sink_get(s: &SinkDef, field: &str) -> Option<ParamValue> {
    Some(match field {
        "min" => ParamValue::DoubleArray(s.min.to_vec()),
        "max" => ParamValue::DoubleArray(s.max.to_vec()),
        "enabled" => ParamValue::Bool(s.enabled),
        _ => return None,
    })
}

pub(crate) fn sink_set(
    s: &mut SinkDef,
    field: &str,
    v: &ParamValue,
    full: &str,
) -> Result<(), String> {
    match (field, v) {
        ("min", v) => s.min = arr3(v, full)?,
        ("max", v) => s.max = arr3(v, full)?,
        ("enabled", ParamValue::Bool(b)) => s.enabled = *b,
        _ => return Err(format!("parameter '{full}' got a value of the wrong type")),
    }
    Ok(())
}

/// An emitter as the msg type.
pub fn emitter_to_msg(e: &EmitterDef) -> msgs::Emitter {
    msgs::Emitter {
        name: e.name.clone(),
        position: e.position,
        direction: e.direction,
        radius: e.radius,
        speed: e.speed,
        start: e.start,
        stop: e.stop.unwrap_or(-1.0),
        enabled: e.enabled,
    }
}

/// The parameter batch that creates or updates an emitter from its msg (adding the name to
/// `emitters` when it is new).
pub fn emitter_batch(current: &[String], m: &msgs::Emitter) -> Vec<msgs::Parameter> {
    use crate::ros::parameters::to_wire;
    let mut out = Vec::new();
    if !current.contains(&m.name) {
        let mut names = current.to_vec();
        names.push(m.name.clone());
        out.push(msgs::Parameter {
            name: "emitters".into(),
            value: to_wire(&ParamValue::StringArray(names)),
        });
    }
    let p = |f: &str, v: ParamValue| msgs::Parameter {
        name: format!("emitters.{}.{f}", m.name),
        value: to_wire(&v),
    };
    out.push(p("position", ParamValue::DoubleArray(m.position.to_vec())));
    out.push(p(
        "direction",
        ParamValue::DoubleArray(m.direction.to_vec()),
    ));
    out.push(p("radius", ParamValue::Double(m.radius)));
    out.push(p("speed", ParamValue::Double(m.speed)));
    out.push(p("start", ParamValue::Double(m.start)));
    out.push(p(
        "stop",
        ParamValue::Double(if m.stop < 0.0 { -1.0 } else { m.stop }),
    ));
    out.push(p("enabled", ParamValue::Bool(m.enabled)));
    out
}
