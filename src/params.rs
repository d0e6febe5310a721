//! `FluidParams`: every fluid property and solver setting, declared once.
//!
//! Each parameter is one row of the `param_table!` invocation below: name, type, unit, default,
//! range, one-line description and whether it may change while the solver runs. The same rows
//! generate the struct, its `Default`, the static [`ParamSpec`] table (which later feeds the ROS 2
//! parameter descriptors), name-based `get`/`assign` and the range checks of
//! [`FluidParams::validate`]. The node's own settings (`ros::settings`) use the same macro.
//!
//! A value is range-checked once, where it comes in ([`ParamRange::check`], called by
//! [`FluidParams::set`] here and by the ROS parameter services for `ros2 param set`); from there on
//! it travels typed ([`ValidParams`]) and nothing checks it again.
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

/// How a value broke its [`ParamRange`]: which element (for arrays) and the offending value.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// The element of an array value, `None` for a scalar.
    pub index: Option<usize>,
    /// The offending value (the element for arrays), as text.
    pub value: String,
}

impl ParamRange {
    /// The one range check of every parameter value: finiteness of doubles, intervals (on every
    /// element of an array) and choices. Type mismatches are not range violations (they pass).
    pub fn check(&self, v: &ParamValue) -> Result<(), Violation> {
        let float_ok = |x: f64| {
            x.is_finite()
                && match *self {
                    ParamRange::Float { min, max } => x >= min && x <= max,
                    _ => true,
                }
        };
        let bad = |index, value: String| Err(Violation { index, value });
        match (self, v) {
            (_, ParamValue::Double(x)) if !float_ok(*x) => bad(None, x.to_string()),
            (_, ParamValue::DoubleArray(xs)) => match xs.iter().position(|&x| !float_ok(x)) {
                Some(i) => bad(Some(i), xs[i].to_string()),
                None => Ok(()),
            },
            (ParamRange::Int { min, max }, ParamValue::Integer(x)) if x < min || x > max => {
                bad(None, x.to_string())
            }
            (ParamRange::Choices(c), ParamValue::String(s)) if !c.contains(&s.as_str()) => {
                bad(None, s.clone())
            }
            (ParamRange::Choices(c), ParamValue::StringArray(xs)) => {
                match xs.iter().position(|s| !c.contains(&s.as_str())) {
                    Some(i) => bad(Some(i), xs[i].clone()),
                    None => Ok(()),
                }
            }
            _ => Ok(()),
        }
    }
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
    #[error("unknown parameter '{0}'")]
    Unknown(String),
    /// The value has the wrong type or, for a fixed-size array, the wrong length.
    #[error(
        "parameter '{name}' expects {}, got {got} ({})",
        shape(*.expected, *.expected_len),
        shape(*.got_kind, *.got_len)
    )]
    WrongType {
        /// Parameter name.
        name: String,
        /// Expected kind.
        expected: ParamKind,
        /// The number of elements a fixed-size array must have.
        expected_len: Option<usize>,
        /// The value given.
        got: String,
        /// Its kind.
        got_kind: ParamKind,
        /// Its number of elements, for an array.
        got_len: Option<usize>,
    },
    /// Outside the advertised range, or not finite.
    #[error("parameter '{name}' = {value} is out of range: allowed {range}")]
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
        "parameter '{0}' is read-only while running; set it in the scene or at start-up, then reset"
    )]
    ReadOnly(String),
}

/// Conversion between a field's Rust type and a [`ParamValue`] (used by [`param_table!`]).
pub(crate) trait ParamField: Sized {
    const KIND: ParamKind;
    /// The number of elements of a fixed-size array type.
    const LEN: Option<usize> = None;
    fn to_value(&self) -> ParamValue;
    fn from_value(v: &ParamValue) -> Option<Self>;
}

/// `impl ParamField` for a type carried by one [`ParamValue`] variant: the kind, how a value is
/// built from `x: &Self`, and the match arms that read one back (anything else is `None`).
macro_rules! param_field {
    ($(#[$doc:meta])* $t:ty, $kind:ident, |$x:ident| $to:expr, $($pat:pat $(if $guard:expr)? => $from:expr),+ $(,)?) => {
        $(#[$doc])*
        impl ParamField for $t {
            const KIND: ParamKind = ParamKind::$kind;
            fn to_value(&self) -> ParamValue {
                let $x = self;
                $to
            }
            fn from_value(v: &ParamValue) -> Option<Self> {
                match v {
                    $($pat $(if $guard)? => $from,)+
                    _ => None,
                }
            }
        }
    };
}

param_field!(f64, Double, |x| ParamValue::Double(*x),
    ParamValue::Double(x) => Some(*x),
    // ROS users type `ros2 param set /sph_fluid viscosity 1`: accept integers for doubles.
    ParamValue::Integer(i) => Some(*i as f64),
);
param_field!(i64, Integer, |x| ParamValue::Integer(*x), ParamValue::Integer(i) => Some(*i));
param_field!(
    /// Counts and sizes: an `int64` parameter whose range starts at 0.
    usize, Integer, |x| ParamValue::Integer(i64::try_from(*x).unwrap_or(i64::MAX)),
    ParamValue::Integer(i) => usize::try_from(*i).ok(),
);
param_field!(bool, Bool, |x| ParamValue::Bool(*x), ParamValue::Bool(b) => Some(*b));
param_field!(String, String, |x| ParamValue::String(x.clone()),
    ParamValue::String(s) => Some(s.clone()));
param_field!(Vec<String>, StringArray, |x| ParamValue::StringArray(x.clone()),
    ParamValue::StringArray(a) => Some(a.clone()));
/// A 3-vector: a `float64[]` of exactly 3 elements.
impl ParamField for [f64; 3] {
    const KIND: ParamKind = ParamKind::DoubleArray;
    const LEN: Option<usize> = Some(3);
    fn to_value(&self) -> ParamValue {
        ParamValue::DoubleArray(self.to_vec())
    }
    fn from_value(v: &ParamValue) -> Option<Self> {
        match v {
            ParamValue::DoubleArray(a) if a.len() == 3 => Some([a[0], a[1], a[2]]),
            _ => None,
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

/// The linear solver of both DFSPH solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LinearSolver {
    /// Relaxed (ω = 0.5), projected Jacobi; the default, and what `auto` starts with.
    Jacobi,
    /// The same Jacobi iteration with Chebyshev semi-iterative acceleration (`cpu::chebyshev`),
    /// its weights from the `dfsph_chebyshev_rho` estimate.
    Chebyshev,
    /// A coarse-grid (two-level) correction before the Jacobi iterations of each solve
    /// (`cpu::coarse`, `shaders/coarse.wgsl`): the column's pressure level in one step.
    TwoLevel,
}

impl LinearSolver {
    /// All names, in table order.
    pub const NAMES: &'static [&'static str] = &["jacobi", "chebyshev", "twolevel"];

    /// Parses a name.
    pub fn parse(s: &str) -> Option<LinearSolver> {
        match s {
            "jacobi" => Some(LinearSolver::Jacobi),
            "chebyshev" => Some(LinearSolver::Chebyshev),
            "twolevel" => Some(LinearSolver::TwoLevel),
            _ => None,
        }
    }
}

impl fmt::Display for LinearSolver {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let i = *self as usize;
        f.write_str(LinearSolver::NAMES[i])
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The name of a row (the field's name, or the given dotted name: `qos.depth`), and the text of
/// its default (the expression, or the `shown` text).
macro_rules! param_name {
    ($field:ident) => {
        stringify!($field)
    };
    ($field:ident $name:literal) => {
        $name
    };
    (@default $default:expr) => {
        stringify!($default)
    };
    (@default $default:expr, $shown:literal) => {
        $shown
    };
}
pub(crate) use param_name;

/// A parameter table: one row per parameter (field, optional ROS name, type, default, unit,
/// range, runtime flag, description) generates the struct, its `Default`, the static
/// [`ParamSpec`] table and the name-based `get`, `assign` and `check_ranges`. Used for
/// [`FluidParams`] and the node's `NodeSettings`.
macro_rules! param_table {
    ($(#[$smeta:meta])* pub struct $name:ident in $table:ident {
        $( $(#[$doc:meta])* $field:ident $(as $pname:literal)? : $ty:ty = $default:expr,
           $(shown $shown:literal,)? unit $unit:literal, range $range:expr, runtime $runtime:literal, $desc:literal; )*
    }) => {
        $(#[$smeta])*
        pub struct $name {
            $( $(#[$doc])* #[doc = $desc] pub $field: $ty, )*
        }

        impl Default for $name {
            // `try_into`: a count's default is an integer literal, which only converts fallibly.
            #[allow(clippy::unnecessary_fallible_conversions)]
            fn default() -> Self {
                $name { $( $field: $default.try_into().expect("a default fits its field"), )* }
            }
        }

        /// The parameter table, in declaration order.
        pub static $table: &[$crate::params::ParamSpec] = &[
            $( $crate::params::ParamSpec {
                name: $crate::params::param_name!($field $($pname)?),
                kind: <$ty as $crate::params::ParamField>::KIND,
                unit: $unit,
                description: $desc,
                range: $range,
                runtime: $runtime,
                default: $crate::params::param_name!(@default $default $(, $shown)?),
            }, )*
        ];

        impl $name {
            /// The current value of a parameter by name.
            pub fn get(&self, name: &str) -> Option<$crate::params::ParamValue> {
                $( if name == $crate::params::param_name!($field $($pname)?) {
                    return Some($crate::params::ParamField::to_value(&self.$field));
                } )*
                None
            }

            /// Sets one parameter by name, converting its type only: the value has passed its
            /// range check already (the one check, [`ParamRange::check`](crate::params::ParamRange::check),
            /// made where the value came in). On error `self` is unchanged.
            pub fn assign(
                &mut self,
                name: &str,
                value: &$crate::params::ParamValue,
            ) -> Result<(), $crate::params::ParamError> {
                $( if name == $crate::params::param_name!($field $($pname)?) {
                    self.$field = <$ty as $crate::params::ParamField>::from_value(value)
                        .ok_or_else(|| $crate::params::ParamError::wrong_type(name, <$ty as $crate::params::ParamField>::KIND, <$ty as $crate::params::ParamField>::LEN, value))?;
                    return Ok(());
                } )*
                Err($crate::params::ParamError::Unknown(name.to_string()))
            }

            /// Every value against its row's range (for values that did not come in one by one).
            pub fn check_ranges(&self) -> Result<(), $crate::params::ParamError> {
                for spec in $table {
                    let v = self.get(spec.name).expect("every row is readable");
                    $crate::params::ParamError::check(spec, &v)?;
                }
                Ok(())
            }
        }
    };
}
pub(crate) use param_table;

const SOLVERS: &[&str] = Method::NAMES;
const LINEAR_SOLVERS: &[&str] = &["jacobi", "auto", "chebyshev", "twolevel"];

param_table! {
    /// Every fluid property and solver setting. See the module docs; one row per parameter.
    #[derive(Debug, Clone, PartialEq, Serialize)]
    pub struct FluidParams in FLUID_PARAMS {
    solver: String = "dfsph", unit "", range ParamRange::Choices(SOLVERS), runtime true,
        "Pressure solver: dfsph (incompressible, default), wcsph (weakly compressible, Tait) or seed (the 2016 baseline)";
    particle_spacing: f64 = 0.01, unit "m", range ParamRange::Float { min: 1e-4, max: 1.0 }, runtime false,
        "Initial particle spacing dp; sets the mass rho0*dp^3, the support h = 2 dp and the grid cell h";
    rest_density: f64 = 1000.0, unit "kg/m^3", range ParamRange::Float { min: 1.0, max: 20000.0 }, runtime false,
        "Rest density rho0 of the liquid";
    viscosity: f64 = 1.0e-6, unit "m^2/s", range ParamRange::Float { min: 0.0, max: 1.0 }, runtime true,
        "Kinematic viscosity nu (Morris 1997 laminar term), added to the artificial viscosity; the viscosity pass runs while their sum or xsph is above 0, so with artificial_viscosity on (the default) 0 does not skip it";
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
    dt_max: f64 = 5.0e-3, unit "s", range ParamRange::Float { min: 1.0e-5, max: 0.1 }, runtime true,
        "Largest time step the adaptive rule may choose; at least 1e-5 s, because DFSPH corrects the density error within one step and at 1e-7 s the correcting speeds blew up";
    dfsph_max_density_error: f64 = 0.05, unit "%", range ParamRange::Float { min: 0.01, max: 1.0 }, runtime true,
        "DFSPH density solve tolerance: average (rho* - rho0)/rho0, in percent";
    dfsph_max_divergence_error: f64 = 0.01, unit "%", range ParamRange::Float { min: 0.001, max: 10.0 }, runtime true,
        "DFSPH divergence solve tolerance: average dt (Drho/Dt)/rho0, in percent";
    dfsph_linear_solver: String = "jacobi", unit "", range ParamRange::Choices(LINEAR_SOLVERS), runtime true,
        "DFSPH linear solver of both solves: jacobi (relaxed Jacobi, default: the cheaper step in shallow flows, but a deep column's pressure level lags), auto (twolevel if the liquid starts at least 22 particle spacings deep, by its hydrostatic pressure, until its pressure head has stayed under 13 for 16 steps, then jacobi; jacobi otherwise; not the default: the two-level solve blew up the dam break at a/dp = 80 on a GPU; docs/solver), chebyshev (Chebyshev-accelerated Jacobi: fewer iterations, but at H/dp = 24 a worse pressure) or twolevel (a coarse-grid correction before the Jacobi iterations: holds deep columns in about 2 iterations; docs/solver)";
    dfsph_chebyshev_rho: f64 = 0.9, unit "1", range ParamRange::Float { min: 0.0, max: 0.95 }, runtime true,
        "Spectral-radius estimate rho of the relaxed Jacobi iteration, which sets the Chebyshev weights (0 = plain Jacobi; above 0.95 the resting tank at H/dp = 24 diverged)";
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
    settle_time: f64 = 0.0, unit "s", range ParamRange::Float { min: 0.0, max: 10.0 }, runtime false,
        "Damped relaxation before t = 0: the scene's fluid first runs this long with its velocities damped (emitters and sinks idle), so a resting tank starts from the particles' own equilibrium instead of a lattice; 0 = off";
    time_scale: f64 = 1.0, unit "1", range ParamRange::Float { min: 0.001, max: 100.0 }, runtime true,
        "Real-time factor: simulated seconds per wall second in the node";
    }
}

/// A kind as an error names it: `DoubleArray of 3 elements` where the length matters.
fn shape(kind: ParamKind, len: Option<usize>) -> String {
    match len {
        Some(1) => format!("{kind:?} of 1 element"),
        Some(n) => format!("{kind:?} of {n} elements"),
        None => format!("{kind:?}"),
    }
}

impl ParamError {
    /// The value has the wrong type for its row (a field of `expected_len` elements when fixed).
    pub(crate) fn wrong_type(
        name: &str,
        expected: ParamKind,
        expected_len: Option<usize>,
        got: &ParamValue,
    ) -> ParamError {
        let got_len = match got {
            ParamValue::DoubleArray(a) => Some(a.len()),
            ParamValue::StringArray(a) => Some(a.len()),
            _ => None,
        };
        ParamError::WrongType {
            name: name.to_string(),
            expected,
            expected_len,
            got: got.to_string(),
            got_kind: got.kind(),
            got_len: expected_len.and(got_len),
        }
    }

    /// [`ParamRange::check`] of `v` against its row, as a [`ParamError`].
    pub(crate) fn check(spec: &ParamSpec, v: &ParamValue) -> Result<(), ParamError> {
        spec.range.check(v).map_err(|_| ParamError::OutOfRange {
            name: spec.name.to_string(),
            value: v.to_string(),
            range: spec.range.to_string(),
        })
    }
}

impl FluidParams {
    /// The table row of a parameter.
    pub fn spec(name: &str) -> Option<&'static ParamSpec> {
        FLUID_PARAMS.iter().find(|s| s.name == name)
    }

    /// The parameters whose values differ from `self` in `other`, in table order: (name, the
    /// value here, the value in `other`).
    pub fn changes_to(&self, other: &FluidParams) -> Vec<(&'static str, ParamValue, ParamValue)> {
        FLUID_PARAMS
            .iter()
            .filter_map(|spec| {
                let (a, b) = (self.get(spec.name)?, other.get(spec.name)?);
                (a != b).then_some((spec.name, a, b))
            })
            .collect()
    }

    /// The solver method (the `solver` string is validated, so this cannot fail after
    /// [`FluidParams::validate`]; an unknown name falls back to DFSPH).
    pub fn method(&self) -> Method {
        Method::parse(&self.solver).unwrap_or(Method::Dfsph)
    }

    /// The DFSPH linear solver, or `None` for `auto` (the simulation then picks,
    /// `Simulation::linear_solver`).
    pub fn linear_solver(&self) -> Option<LinearSolver> {
        LinearSolver::parse(&self.dfsph_linear_solver)
    }

    /// Sets one parameter by name, checking its type and range (not cross-parameter
    /// contradictions: see [`FluidParams::validate`]). On error `self` is unchanged.
    pub fn set(&mut self, name: &str, value: &ParamValue) -> Result<(), ParamError> {
        let spec = Self::spec(name).ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        // Typed first, so that an integer given for a double meets the double's range.
        let mut next = self.clone();
        next.assign(name, value)?;
        ParamError::check(spec, &next.get(name).expect("every row is readable"))?;
        *self = next;
        Ok(())
    }

    /// Checks every range, NaN, and contradictions between parameters.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.check_ranges()?;
        self.check_relations()
    }

    /// The contradictions between parameters (their ranges are checked where they come in).
    pub fn check_relations(&self) -> Result<(), ParamError> {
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

    /// Applies a batch of changes all-or-nothing: every value is checked ([`FluidParams::set`]),
    /// then the contradictions of the result; on any error `self` is unchanged. With `running`,
    /// read-only parameters are rejected.
    pub fn set_many(
        &mut self,
        changes: &[(String, ParamValue)],
        running: bool,
    ) -> Result<(), ParamError> {
        let next = self.with_changes(changes, running, FluidParams::set)?;
        *self = next.0;
        Ok(())
    }

    /// `self` with `changes` applied by `put` (checked or not), read-only rules and
    /// contradictions checked.
    fn with_changes(
        &self,
        changes: &[(String, ParamValue)],
        running: bool,
        put: fn(&mut FluidParams, &str, &ParamValue) -> Result<(), ParamError>,
    ) -> Result<ValidParams, ParamError> {
        let mut next = self.clone();
        for (name, value) in changes {
            let spec = Self::spec(name).ok_or_else(|| ParamError::Unknown(name.clone()))?;
            if running && !spec.runtime {
                return Err(ParamError::ReadOnly(name.clone()));
            }
            put(&mut next, name, value)?;
        }
        next.check_relations()?;
        Ok(ValidParams(next))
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

/// Fluid parameters that passed their checks, as they travel from where they came in (the
/// parameter store, a scene) to the solver: nothing downstream checks them again.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidParams(FluidParams);

impl ValidParams {
    /// Checks every value and contradiction of `p` (for parameters not built change by change).
    pub fn new(p: FluidParams) -> Result<ValidParams, ParamError> {
        p.validate()?;
        Ok(ValidParams(p))
    }

    /// These parameters with `changes` whose values passed [`ParamRange::check`] where they came
    /// in (the ROS parameter services): converts their types, applies the read-only rule under
    /// `running` and checks the contradictions; no range is checked twice.
    pub fn with_checked(
        &self,
        changes: &[(String, ParamValue)],
        running: bool,
    ) -> Result<ValidParams, ParamError> {
        self.0.with_changes(changes, running, FluidParams::assign)
    }

    /// The parameters.
    pub fn into_inner(self) -> FluidParams {
        self.0
    }
}

impl std::ops::Deref for ValidParams {
    type Target = FluidParams;
    fn deref(&self) -> &FluidParams {
        &self.0
    }
}

/// What `Simulation::set_params` takes: checked parameters ([`ValidParams`], used as they are)
/// or a list of named changes (checked here, like [`FluidParams::set_many`] while running).
pub trait ParamUpdate {
    /// The parameters after the update of `current`.
    fn apply_to(self, current: &FluidParams) -> Result<ValidParams, ParamError>;
}

impl ParamUpdate for ValidParams {
    fn apply_to(self, _: &FluidParams) -> Result<ValidParams, ParamError> {
        Ok(self)
    }
}

impl<T: AsRef<[(String, ParamValue)]> + ?Sized> ParamUpdate for &T {
    fn apply_to(self, current: &FluidParams) -> Result<ValidParams, ParamError> {
        current.with_changes(self.as_ref(), true, FluidParams::set)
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
