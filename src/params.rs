//! `FluidParams`: every fluid property and solver setting, declared once.
//!
//! Each parameter is one row of the `fluid_params!` invocation below: name, type, unit, default,
//! range, one-line description and whether it may change while the solver runs. The same rows
//! generate the struct, its `Default`, the static [`ParamSpec`] table (which later feeds the ROS 2
//! parameter descriptors), name-based `get`/`set` and the range checks of [`FluidParams::validate`].
//!
//! Reads: nothing. Writes: nothing. Owned by the scene (overrides) and the solver (live values).

use serde::{Deserialize, Serialize};
use std::fmt;

/// The type of a parameter, as ROS 2 sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ParamKind {
    /// `bool`
    Bool,
    /// `int64`
    Integer,
    /// `float64`
    Double,
    /// `string`
    String,
    /// `float64[]`
    DoubleArray,
    /// `string[]`
    StringArray,
}

/// The allowed values of a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum ParamRange {
    /// Anything of the right type.
    None,
    /// A closed floating-point interval (applies to every element of an array).
    Float {
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// A closed integer interval.
    Int {
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
    /// One of a fixed list of strings.
    Choices(&'static [&'static str]),
}

impl fmt::Display for ParamRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamRange::None => write!(f, "any"),
            ParamRange::Float { min, max } => write!(f, "[{min}, {max}]"),
            ParamRange::Int { min, max } => write!(f, "[{min}, {max}]"),
            ParamRange::Choices(c) => write!(f, "one of {}", c.join(", ")),
        }
    }
}

/// A parameter value, typed like a ROS 2 `rcl_interfaces/ParameterValue`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ParamValue {
    /// `bool`
    Bool(bool),
    /// `int64`
    Integer(i64),
    /// `float64`
    Double(f64),
    /// `string`
    String(String),
    /// `float64[]`
    DoubleArray(Vec<f64>),
    /// `string[]`
    StringArray(Vec<String>),
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Bool(v) => write!(f, "{v}"),
            ParamValue::Integer(v) => write!(f, "{v}"),
            ParamValue::Double(v) => write!(f, "{v}"),
            ParamValue::String(v) => write!(f, "{v:?}"),
            ParamValue::DoubleArray(v) => write!(f, "{v:?}"),
            ParamValue::StringArray(v) => write!(f, "{v:?}"),
        }
    }
}

impl ParamValue {
    /// The kind of this value.
    pub fn kind(&self) -> ParamKind {
        match self {
            ParamValue::Bool(_) => ParamKind::Bool,
            ParamValue::Integer(_) => ParamKind::Integer,
            ParamValue::Double(_) => ParamKind::Double,
            ParamValue::String(_) => ParamKind::String,
            ParamValue::DoubleArray(_) => ParamKind::DoubleArray,
            ParamValue::StringArray(_) => ParamKind::StringArray,
        }
    }
}

/// One row of the parameter table: everything a user (or a ROS descriptor) needs to know.
#[derive(Debug, Clone, Serialize)]
pub struct ParamSpec {
    /// Parameter name, as used in scene files and ROS.
    pub name: &'static str,
    /// Value type.
    pub kind: ParamKind,
    /// SI unit ("1" for dimensionless, "" for none).
    pub unit: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Allowed values.
    pub range: ParamRange,
    /// `true` when the value may change while the solver runs; `false` means it takes effect only
    /// from the scene file, the command line or a reset (ROS: `read_only`).
    pub runtime: bool,
    /// The default, as text (the typed default is `FluidParams::default().get(name)`).
    pub default: &'static str,
}

/// Why a parameter value was rejected. The message names the parameter, the value and the range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No parameter of that name.
    #[error("unknown parameter `{0}`")]
    Unknown(String),
    /// The value has the wrong type.
    #[error("parameter `{name}` expects {expected:?}, got {got} ({got_kind:?})")]
    WrongType {
        /// Parameter name.
        name: String,
        /// Expected kind.
        expected: ParamKind,
        /// The value given.
        got: String,
        /// Its kind.
        got_kind: ParamKind,
    },
    /// Outside the advertised range, or not finite.
    #[error("parameter `{name}` = {value} is out of range: allowed {range}")]
    OutOfRange {
        /// Parameter name.
        name: String,
        /// The value given.
        value: String,
        /// The allowed range.
        range: String,
    },
    /// A combination of values that cannot work together.
    #[error("parameters contradict each other: {0}")]
    Contradiction(String),
    /// The parameter cannot change while the solver runs.
    #[error(
        "parameter `{0}` is read-only while running; set it in the scene or at start-up, then reset"
    )]
    ReadOnly(String),
}

/// Conversion between a field's Rust type and a [`ParamValue`].
trait ParamField: Sized {
    const KIND: ParamKind;
    fn to_value(&self) -> ParamValue;
    fn from_value(v: &ParamValue) -> Option<Self>;
    /// Checks finiteness and range, returning the offending value as text.
    fn check(&self, range: &ParamRange) -> Result<(), String>;
}

fn float_in(v: f64, range: &ParamRange) -> bool {
    v.is_finite()
        && match range {
            ParamRange::Float { min, max } => v >= *min && v <= *max,
            _ => true,
        }
}

impl ParamField for f64 {
    const KIND: ParamKind = ParamKind::Double;
    fn to_value(&self) -> ParamValue {
        ParamValue::Double(*self)
    }
    fn from_value(v: &ParamValue) -> Option<Self> {
        match v {
            ParamValue::Double(x) => Some(*x),
            // ROS users type `ros2 param set /sph_fluid viscosity 1`: accept integers for doubles.
            ParamValue::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }
    fn check(&self, range: &ParamRange) -> Result<(), String> {
        if float_in(*self, range) {
            Ok(())
        } else {
            Err(self.to_string())
        }
    }
}

impl ParamField for i64 {
    const KIND: ParamKind = ParamKind::Integer;
    fn to_value(&self) -> ParamValue {
        ParamValue::Integer(*self)
    }
    fn from_value(v: &ParamValue) -> Option<Self> {
        match v {
            ParamValue::Integer(i) => Some(*i),
            _ => None,
        }
    }
    fn check(&self, range: &ParamRange) -> Result<(), String> {
        match range {
            ParamRange::Int { min, max } if *self < *min || *self > *max => Err(self.to_string()),
            _ => Ok(()),
        }
    }
}

impl ParamField for bool {
    const KIND: ParamKind = ParamKind::Bool;
    fn to_value(&self) -> ParamValue {
        ParamValue::Bool(*self)
    }
    fn from_value(v: &ParamValue) -> Option<Self> {
        match v {
            ParamValue::Bool(b) => Some(*b),
            _ => None,
        }
    }
    fn check(&self, _: &ParamRange) -> Result<(), String> {
        Ok(())
    }
}

impl ParamField for String {
    const KIND: ParamKind = ParamKind::String;
    fn to_value(&self) -> ParamValue {
        ParamValue::String(self.clone())
    }
    fn from_value(v: &ParamValue) -> Option<Self> {
        match v {
            ParamValue::String(s) => Some(s.clone()),
            _ => None,
        }
    }
    fn check(&self, range: &ParamRange) -> Result<(), String> {
        match range {
            ParamRange::Choices(c) if !c.contains(&self.as_str()) => Err(format!("{self:?}")),
            _ => Ok(()),
        }
    }
}

impl ParamField for [f64; 3] {
    const KIND: ParamKind = ParamKind::DoubleArray;
    fn to_value(&self) -> ParamValue {
        ParamValue::DoubleArray(self.to_vec())
    }
    fn from_value(v: &ParamValue) -> Option<Self> {
        match v {
            ParamValue::DoubleArray(a) if a.len() == 3 => Some([a[0], a[1], a[2]]),
            ParamValue::StringArray(_) => None,
            _ => None,
        }
    }
    fn check(&self, range: &ParamRange) -> Result<(), String> {
        if self.iter().all(|x| float_in(*x, range)) {
            Ok(())
        } else {
            Err(format!("{self:?}"))
        }
    }
}

/// The solver method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Divergence-free SPH (Bender & Koschier), incompressible; the default.
    Dfsph,
    /// Weakly compressible SPH with the Tait equation (Becker & Teschner 2007).
    Wcsph,
    /// The 2016 seed's method (Müller 2003 kernels, linear EOS), kept as a baseline.
    Seed,
}

impl Method {
    /// All method names, in table order.
    pub const NAMES: &'static [&'static str] = &["dfsph", "wcsph", "seed"];

    /// Parses a method name.
    pub fn parse(s: &str) -> Option<Method> {
        match s {
            "dfsph" => Some(Method::Dfsph),
            "wcsph" => Some(Method::Wcsph),
            "seed" => Some(Method::Seed),
            _ => None,
        }
    }

    /// The method's name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Dfsph => "dfsph",
            Method::Wcsph => "wcsph",
            Method::Seed => "seed",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

macro_rules! fluid_params {
    ($( $(#[$doc:meta])* $field:ident : $ty:ty = $default:expr, unit $unit:literal, range $range:expr,
        runtime $runtime:literal, $desc:literal; )*) => {
        /// Every fluid property and solver setting. See the module docs; one row per parameter.
        #[derive(Debug, Clone, PartialEq, Serialize)]
        pub struct FluidParams {
            $( $(#[$doc])* #[doc = $desc] pub $field: $ty, )*
        }

        impl Default for FluidParams {
            fn default() -> Self {
                FluidParams { $( $field: $default.into(), )* }
            }
        }

        /// The parameter table, in declaration order.
        pub static FLUID_PARAMS: &[ParamSpec] = &[
            $( ParamSpec {
                name: stringify!($field),
                kind: <$ty as ParamField>::KIND,
                unit: $unit,
                description: $desc,
                range: $range,
                runtime: $runtime,
                default: stringify!($default),
            }, )*
        ];

        impl FluidParams {
            /// The current value of a parameter by name.
            pub fn get(&self, name: &str) -> Option<ParamValue> {
                match name {
                    $( stringify!($field) => Some(ParamField::to_value(&self.$field)), )*
                    _ => None,
                }
            }

            /// Sets one parameter by name, checking its type and range (not cross-parameter
            /// contradictions: see [`FluidParams::validate`]). On error `self` is unchanged.
            pub fn set(&mut self, name: &str, value: &ParamValue) -> Result<(), ParamError> {
                match name {
                    $( stringify!($field) => {
                        let spec = Self::spec(name).expect("every field has a table row");
                        let v = <$ty as ParamField>::from_value(value).ok_or_else(|| ParamError::WrongType {
                            name: name.to_string(),
                            expected: spec.kind,
                            got: value.to_string(),
                            got_kind: value.kind(),
                        })?;
                        v.check(&spec.range).map_err(|value| ParamError::OutOfRange {
                            name: name.to_string(),
                            value,
                            range: spec.range.to_string(),
                        })?;
                        self.$field = v;
                        Ok(())
                    } )*
                    _ => Err(ParamError::Unknown(name.to_string())),
                }
            }

            fn check_ranges(&self) -> Result<(), ParamError> {
                $( {
                    let spec = Self::spec(stringify!($field)).expect("every field has a table row");
                    ParamField::check(&self.$field, &spec.range).map_err(|value| ParamError::OutOfRange {
                        name: spec.name.to_string(),
                        value,
                        range: spec.range.to_string(),
                    })?;
                } )*
                Ok(())
            }
        }
    };
}

const SOLVERS: &[&str] = Method::NAMES;

fluid_params! {
    solver: String = "dfsph", unit "", range ParamRange::Choices(SOLVERS), runtime true,
        "Pressure solver: dfsph (incompressible, default), wcsph (weakly compressible, Tait) or seed (the 2016 baseline)";
    particle_spacing: f64 = 0.01, unit "m", range ParamRange::Float { min: 1e-4, max: 1.0 }, runtime false,
        "Initial particle spacing dp; sets the mass rho0*dp^3, the support h = 2 dp and the grid cell h";
    rest_density: f64 = 1000.0, unit "kg/m^3", range ParamRange::Float { min: 1.0, max: 20000.0 }, runtime false,
        "Rest density rho0 of the liquid";
    viscosity: f64 = 1.0e-6, unit "m^2/s", range ParamRange::Float { min: 0.0, max: 1.0 }, runtime true,
        "Kinematic viscosity nu (Morris 1997 laminar term); 0 skips the viscosity pass";
    artificial_viscosity: f64 = 0.05, unit "1", range ParamRange::Float { min: 0.0, max: 1.0 }, runtime true,
        "Monaghan artificial viscosity alpha for dfsph and wcsph, added to nu as alpha h c0 / 10 (c0: the WCSPH speed of sound, derived from the scene for both); it vanishes with h; 0 = off";
    xsph: f64 = 0.0, unit "1", range ParamRange::Float { min: 0.0, max: 1.0 }, runtime true,
        "XSPH velocity smoothing factor epsilon; 0 = off";
    surface_tension: f64 = 0.0, unit "m^4/(kg s^2)", range ParamRange::Float { min: 0.0, max: 10.0 }, runtime true,
        "Surface tension coefficient gamma (Akinci 2013 cohesion + curvature); 0 = off and no pass is run";
    gravity: [f64; 3] = [0.0, 0.0, -9.81], unit "m/s^2", range ParamRange::Float { min: -100.0, max: 100.0 }, runtime true,
        "Gravity vector [x, y, z] in the world frame (z up)";
    cfl: f64 = 0.4, unit "1", range ParamRange::Float { min: 0.01, max: 1.0 }, runtime true,
        "CFL factor lambda in dt = lambda dp / v_max";
    dt_min: f64 = 1.0e-6, unit "s", range ParamRange::Float { min: 1.0e-8, max: 0.1 }, runtime true,
        "Smallest time step the adaptive rule may choose";
    dt_max: f64 = 5.0e-3, unit "s", range ParamRange::Float { min: 1.0e-7, max: 0.1 }, runtime true,
        "Largest time step the adaptive rule may choose";
    dfsph_max_density_error: f64 = 0.05, unit "%", range ParamRange::Float { min: 0.01, max: 1.0 }, runtime true,
        "DFSPH density solve tolerance: average (rho* - rho0)/rho0, in percent";
    dfsph_max_divergence_error: f64 = 0.1, unit "%", range ParamRange::Float { min: 0.01, max: 10.0 }, runtime true,
        "DFSPH divergence solve tolerance: average dt (Drho/Dt)/rho0, in percent";
    dfsph_min_iterations: i64 = 2, unit "1", range ParamRange::Int { min: 1, max: 100 }, runtime true,
        "DFSPH minimum Jacobi iterations per solve";
    dfsph_max_iterations: i64 = 100, unit "1", range ParamRange::Int { min: 1, max: 1000 }, runtime true,
        "DFSPH maximum Jacobi iterations per solve";
    wcsph_speed_of_sound: f64 = 0.0, unit "m/s", range ParamRange::Float { min: 0.0, max: 2000.0 }, runtime true,
        "WCSPH numerical speed of sound c0 in the Tait EOS; 0 = derived from the scene as 10 v_max";
    seed_stiffness: f64 = 0.0, unit "m^2/s^2", range ParamRange::Float { min: 0.0, max: 1.0e7 }, runtime true,
        "Seed method stiffness k in p = k (rho - rho0); 0 = derived from the scene as (10 v_max)^2";
    seed_neighbor_cap: i64 = 0, unit "1", range ParamRange::Int { min: 0, max: 1024 }, runtime true,
        "Seed method neighbour cap n (the seed's capped search from a random offset); 0 = no cap";
    max_speed: f64 = 0.0, unit "m/s", range ParamRange::Float { min: 0.0, max: 1000.0 }, runtime true,
        "Clamp on particle speed, counted when it fires; 0 = off";
    time_scale: f64 = 1.0, unit "1", range ParamRange::Float { min: 0.001, max: 100.0 }, runtime true,
        "Real-time factor: simulated seconds per wall second in the node";
}

impl FluidParams {
    /// The table row of a parameter.
    pub fn spec(name: &str) -> Option<&'static ParamSpec> {
        FLUID_PARAMS.iter().find(|s| s.name == name)
    }

    /// The solver method (the `solver` string is validated, so this cannot fail after
    /// [`FluidParams::validate`]; an unknown name falls back to DFSPH).
    pub fn method(&self) -> Method {
        Method::parse(&self.solver).unwrap_or(Method::Dfsph)
    }

    /// Checks every range, NaN, and contradictions between parameters.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.check_ranges()?;
        if self.dt_min > self.dt_max {
            return Err(ParamError::Contradiction(format!(
                "dt_min = {} s is larger than dt_max = {} s",
                self.dt_min, self.dt_max
            )));
        }
        if self.dfsph_min_iterations > self.dfsph_max_iterations {
            return Err(ParamError::Contradiction(format!(
                "dfsph_min_iterations = {} is larger than dfsph_max_iterations = {}",
                self.dfsph_min_iterations, self.dfsph_max_iterations
            )));
        }
        Ok(())
    }

    /// Applies a batch of changes all-or-nothing: every value is checked, then the result is
    /// validated as a whole; on any error `self` is unchanged. With `running`, read-only
    /// parameters are rejected.
    pub fn set_many(
        &mut self,
        changes: &[(String, ParamValue)],
        running: bool,
    ) -> Result<(), ParamError> {
        let mut next = self.clone();
        for (name, value) in changes {
            let spec = Self::spec(name).ok_or_else(|| ParamError::Unknown(name.clone()))?;
            if running && !spec.runtime {
                return Err(ParamError::ReadOnly(name.clone()));
            }
            next.set(name, value)?;
        }
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Builds parameters from a YAML/JSON-like map of overrides (the scene's `params:` block).
    pub fn with_overrides(overrides: &[(String, ParamValue)]) -> Result<FluidParams, ParamError> {
        let mut p = FluidParams::default();
        p.set_many(overrides, false)?;
        Ok(p)
    }

    /// Gravity as a single-precision vector.
    pub fn gravity_vec(&self) -> glam::Vec3 {
        glam::Vec3::new(
            self.gravity[0] as f32,
            self.gravity[1] as f32,
            self.gravity[2] as f32,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_match_table_text() {
        let p = FluidParams::default();
        p.validate().expect("defaults validate");
        for s in FLUID_PARAMS {
            let v = p.get(s.name).expect("every row readable");
            assert_eq!(v.kind(), s.kind, "{}", s.name);
            assert!(!s.description.is_empty());
        }
    }

    #[test]
    fn integer_accepted_for_double() {
        let mut p = FluidParams::default();
        p.set("viscosity", &ParamValue::Integer(1))
            .expect("int for double");
        assert_eq!(p.viscosity, 1.0);
    }
}
