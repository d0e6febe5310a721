//! Scene files: YAML → domain, fluid blocks, obstacles, emitters, sinks, capacity and parameter
//! overrides; and the initial particles and boundary particles they imply.
//!
//! The embedded default (a dam break in a tank) is compiled in from
//! `launch_scripts/scenes/dam_break.yaml`. Errors name the key (`fluid_blocks[1].max`), and carry
//! the line and column where the YAML parser gives one (unknown keys, wrong types).
//!
//! Boundary model (Akinci et al. 2012, PHYSICS.md): walls and obstacles are solids sampled as
//! voxel lattices of spacing dp, at least two layers (≥ h) deep, with the boundary mass
//! `Ψ = ρ0 / Σ_l W_kl` evaluated over the solid's full lattice neighbourhood. A single sampled
//! layer with Akinci's per-particle sum over-estimates the density of the first fluid layer by 6 %
//! (gap dp) to 54 % (gap dp/2) against a flat wall (numbers from a lattice sum, see README); the
//! two-layer lattice reproduces the interior density to within 1e-4.

use crate::emit::{EmitterDef, SinkDef};
use crate::params::{FluidParams, ParamValue};
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// The embedded default scene file.
pub const DEFAULT_SCENE_YAML: &str = include_str!("../launch_scripts/scenes/dam_break.yaml");

/// A scene file error, naming the key and, where the parser gives it, the line.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The YAML is malformed, has an unknown key or a wrong type.
    #[error("scene file: {message}")]
    Parse {
        /// The parser's message (names the key and the line/column).
        message: String,
        /// 1-based line, when known.
        line: Option<usize>,
    },
    /// A value is well-formed but not acceptable.
    #[error("scene file: '{key}': {message}")]
    Invalid {
        /// The offending key path, e.g. `fluid_blocks[0].max`.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The file could not be read.
    #[error("scene file '{path}': {source}")]
    Io {
        /// Path.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
}

/// Records `name` among the names of its kind seen so far; a second use is an error at `key`.
fn claim_name(
    seen: &mut std::collections::HashSet<String>,
    key: String,
    name: &str,
) -> Result<(), SceneError> {
    if seen.insert(name.to_string()) {
        Ok(())
    } else {
        Err(invalid(key, format!("duplicate name '{name}'")))
    }
}

/// A ROS parameter name token: letters, digits and '_', not starting with a digit. Emitter and
/// sink names are parameter name tokens (`emitters.<name>.*`); obstacle names are topic name
/// tokens, which are also not allowed a leading or doubled '_'.
pub fn is_name_token(n: &str) -> bool {
    !n.is_empty()
        && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !n.starts_with(|c: char| c.is_ascii_digit())
}

fn invalid(key: impl Into<String>, message: impl Into<String>) -> SceneError {
    SceneError::Invalid {
        key: key.into(),
        message: message.into(),
    }
}

/// The domain box. Fluid never leaves it; its six faces are walls.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Lower corner (m).
    pub min: [f64; 3],
    /// Upper corner (m).
    pub max: [f64; 3],
}

/// A box of fluid at rest on the dp lattice, with an initial velocity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidBlock {
    /// Lower corner (m).
    pub min: [f64; 3],
    /// Upper corner (m).
    pub max: [f64; 3],
    /// Initial velocity (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
}

/// A static obstacle, written `{type: box, min: [..], max: [..]}` or
/// `{type: sphere, center: [..], radius: r}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum Obstacle {
    /// An axis-aligned box.
    Box {
        /// Lower corner (m).
        min: [f64; 3],
        /// Upper corner (m).
        max: [f64; 3],
        /// Its name in topics (`fluid/bodies/<name>/wrench`); default `obstacle_<i>`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
    },
    /// A sphere.
    Sphere {
        /// Centre (m).
        center: [f64; 3],
        /// Radius (m).
        radius: f64,
        /// Its name in topics (`fluid/bodies/<name>/wrench`); default `obstacle_<i>`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
    },
}

impl Obstacle {
    /// Its name in topics: the scene's, or `obstacle_<i>` for the `i`-th obstacle without one.
    pub fn name(&self, i: usize) -> String {
        let (Obstacle::Box { name, .. } | Obstacle::Sphere { name, .. }) = self;
        name.clone().unwrap_or_else(|| format!("obstacle_{i}"))
    }

    /// Signed distance from `p` to the obstacle surface (negative inside).
    pub fn sdf(&self, p: Vec3) -> f32 {
        match self {
            Obstacle::Box { min, max, .. } => {
                let lo = v3(min);
                let hi = v3(max);
                let c = (lo + hi) * 0.5;
                let e = (hi - lo) * 0.5;
                let q = (p - c).abs() - e;
                q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
            }
            Obstacle::Sphere { center, radius, .. } => (p - v3(center)).length() - *radius as f32,
        }
    }

    /// The outward unit normal of the surface nearest to `p`, in closed form: a box's face normal,
    /// or towards `p` from its nearest point on an edge or corner; a sphere's radial direction
    /// (+z at the centre). For the wall contact of stage `integrate`; WGSL twin `sdf_normal`.
    pub fn normal(&self, p: Vec3) -> Vec3 {
        match self {
            Obstacle::Box { min, max, .. } => {
                let (lo, hi) = (v3(min), v3(max));
                let r = p - (lo + hi) * 0.5;
                let q = r.abs() - (hi - lo) * 0.5;
                let s = Vec3::select(r.cmplt(Vec3::ZERO), -Vec3::ONE, Vec3::ONE);
                let out = q.max(Vec3::ZERO);
                if out.max_element() > 0.0 {
                    return s * out / out.length();
                }
                let a = if q.x >= q.y && q.x >= q.z {
                    0
                } else if q.y >= q.z {
                    1
                } else {
                    2
                };
                let mut n = Vec3::ZERO;
                n[a] = s[a];
                n
            }
            Obstacle::Sphere { center, .. } => (p - v3(center)).try_normalize().unwrap_or(Vec3::Z),
        }
    }

    /// The bounding box (min, max).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        match self {
            Obstacle::Box { min, max, .. } => (v3(min), v3(max)),
            Obstacle::Sphere { center, radius, .. } => {
                let r = Vec3::splat(*radius as f32);
                (v3(center) - r, v3(center) + r)
            }
        }
    }
}

/// A parsed, validated scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// A name for logs.
    #[serde(default)]
    pub name: String,
    /// The domain box.
    pub domain: Domain,
    /// Particle capacity (fluid + room for emitters). Default: the initial count, plus 50 000
    /// when the scene has emitters.
    #[serde(default)]
    pub capacity: Option<usize>,
    /// Simulated seconds; informational (the node runs until stopped).
    #[serde(default)]
    pub duration: Option<f64>,
    /// Parameter overrides (names from the parameter table).
    #[serde(default)]
    pub params: serde_yaml_ng::Mapping,
    /// Fluid blocks.
    #[serde(default)]
    pub fluid_blocks: Vec<FluidBlock>,
    /// Static obstacles.
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// Nozzle emitters.
    #[serde(default)]
    pub emitters: Vec<EmitterDef>,
    /// Box sinks.
    #[serde(default)]
    pub sinks: Vec<SinkDef>,
    /// Named boxes whose fill the node publishes (`fluid/fill_levels`).
    #[serde(default)]
    pub regions: Vec<crate::regions::Region>,
    /// The domain's faces on which the fluid sticks (no-slip: the viscosity acts against the
    /// wall at rest); the others, and every obstacle, are free-slip. Default: none.
    #[serde(default)]
    pub no_slip_walls: Vec<Face>,
}

/// A face of the domain box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Face {
    /// x = min.
    XMin,
    /// x = max.
    XMax,
    /// y = min.
    YMin,
    /// y = max.
    YMax,
    /// z = min.
    ZMin,
    /// z = max.
    ZMax,
}

impl Face {
    /// The face's bit in `SimUniforms::no_slip` ([`crate::physics::no_slip_wall`]): bit 2k for
    /// the lower face of axis k, 2k + 1 for the upper one.
    pub fn bit(self) -> u32 {
        1 << (self as u32)
    }
}

/// A scene ready to simulate: the file plus the particles it implies.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The file as parsed.
    pub file: SceneFile,
    /// Parameters with the scene's overrides applied (validated).
    pub params: FluidParams,
    /// Initial fluid positions.
    pub positions: Vec<Vec3>,
    /// Initial fluid velocities.
    pub velocities: Vec<Vec3>,
    /// Boundary particle positions (walls and obstacles).
    pub boundary: Vec<Vec3>,
    /// Particle capacity.
    pub capacity: usize,
}

/// `[f64; 3]` → `Vec3`.
pub fn v3(a: &[f64; 3]) -> Vec3 {
    Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

fn check_finite(key: &str, v: &[f64; 3]) -> Result<(), SceneError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(invalid(key, format!("{v:?} is not finite")))
    }
}

fn check_box(key: &str, min: &[f64; 3], max: &[f64; 3]) -> Result<(), SceneError> {
    check_finite(&format!("{key}.min"), min)?;
    check_finite(&format!("{key}.max"), max)?;
    if (0..3).any(|a| min[a] >= max[a]) {
        return Err(invalid(
            format!("{key}.max"),
            format!("max {max:?} must exceed min {min:?} on every axis"),
        ));
    }
    Ok(())
}

/// Converts a YAML value from the `params:` block into a parameter value.
pub fn yaml_to_param(key: &str, v: &serde_yaml_ng::Value) -> Result<ParamValue, SceneError> {
    use serde_yaml_ng::Value;
    Ok(match v {
        Value::Bool(b) => ParamValue::Bool(*b),
        Value::Number(n) if n.is_i64() => ParamValue::Integer(n.as_i64().unwrap_or_default()),
        Value::Number(n) => ParamValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        Value::String(s) => ParamValue::String(s.clone()),
        Value::Sequence(seq) if seq.iter().all(|x| x.is_number()) => {
            ParamValue::DoubleArray(seq.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
        }
        Value::Sequence(seq) if seq.iter().all(|x| x.is_string()) => ParamValue::StringArray(
            seq.iter()
                .map(|x| x.as_str().unwrap_or_default().to_string())
                .collect(),
        ),
        other => return Err(invalid(key, format!("unsupported value {other:?}"))),
    })
}

impl Scene {
    /// Parses and validates a scene from YAML text.
    pub fn from_yaml(text: &str) -> Result<Scene, SceneError> {
        let file: SceneFile = serde_yaml_ng::from_str(text).map_err(|e| SceneError::Parse {
            line: e.location().map(|l| l.line()),
            message: e.to_string(),
        })?;
        Scene::from_file(file)
    }

    /// Reads, parses and validates a scene file.
    pub fn load(path: &str) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_string(),
            source,
        })?;
        Scene::from_yaml(&text)
    }

    /// The embedded default scene.
    pub fn default_scene() -> Scene {
        Scene::from_yaml(DEFAULT_SCENE_YAML)
            .expect("the embedded default scene is tested to be valid")
    }

    /// Validates a parsed file and builds the particles.
    pub fn from_file(file: SceneFile) -> Result<Scene, SceneError> {
        Scene::build(file, None)
    }

    /// The parameters a scene file implies: the defaults with its `params:` overrides.
    pub fn file_params(file: &SceneFile) -> Result<FluidParams, SceneError> {
        let mut overrides = Vec::new();
        for (k, v) in &file.params {
            let name = k
                .as_str()
                .ok_or_else(|| invalid("params", format!("key {k:?} is not a string")))?;
            overrides.push((
                name.to_string(),
                yaml_to_param(&format!("params.{name}"), v)?,
            ));
        }
        FluidParams::with_overrides(&overrides)
            .map_err(|e| invalid(format!("params.{}", param_error_key(&e)), e.to_string()))
    }

    /// Validates a parsed file and builds the particles, with `params` replacing the file's
    /// parameters when given (a reset with changed read-only parameters).
    pub fn build(file: SceneFile, params: Option<FluidParams>) -> Result<Scene, SceneError> {
        let params = match params {
            Some(p) => {
                p.validate().map_err(|e| {
                    invalid(format!("params.{}", param_error_key(&e)), e.to_string())
                })?;
                p
            }
            None => Scene::file_params(&file)?,
        };
        let dp = params.particle_spacing;

        let d = &file.domain;
        check_box("domain", &d.min, &d.max)?;
        let (dmin, dmax) = (v3(&d.min), v3(&d.max));
        if (0..3).any(|a| d.max[a] - d.min[a] < 2.0 * dp) {
            return Err(invalid(
                "domain",
                format!(
                    "the domain must be at least 2 particle spacings ({} m) wide",
                    2.0 * dp
                ),
            ));
        }
        let grid = crate::grid::Grid::covering(dmin, dmax, 2.0 * dp as f32);
        if grid.num_cells() > crate::grid::MAX_CELLS {
            return Err(invalid(
                "domain",
                format!(
                    "{} grid cells at spacing {dp} m exceed the limit of {}",
                    grid.num_cells(),
                    crate::grid::MAX_CELLS
                ),
            ));
        }

        let mut names = std::collections::HashSet::new();
        for (i, o) in file.obstacles.iter().enumerate() {
            let key = format!("obstacles[{i}]");
            let name = o.name(i);
            // a topic name token: a parameter name token without a leading or doubled '_'
            let token = is_name_token(&name) && !name.starts_with('_') && !name.contains("__");
            if !token {
                return Err(invalid(
                    format!("{key}.name"),
                    format!(
                        "'{name}' is not a ROS name token (a letter, then letters, digits and \
                         single underscores): it names the topic fluid/bodies/<name>/wrench"
                    ),
                ));
            }
            claim_name(&mut names, format!("{key}.name"), &name)?;
            match o {
                Obstacle::Box { min, max, .. } => check_box(&key, min, max)?,
                Obstacle::Sphere { center, radius, .. } => {
                    check_finite(&format!("{key}.center"), center)?;
                    if !(radius.is_finite() && *radius > 0.0) {
                        return Err(invalid(
                            format!("{key}.radius"),
                            format!("radius {radius} must be > 0"),
                        ));
                    }
                }
            }
        }

        let eps = 1e-9;
        let mut positions = Vec::new();
        let mut velocities = Vec::new();
        for (i, b) in file.fluid_blocks.iter().enumerate() {
            let key = format!("fluid_blocks[{i}]");
            check_box(&key, &b.min, &b.max)?;
            check_finite(&format!("{key}.velocity"), &b.velocity)?;
            for a in 0..3 {
                if b.min[a] < d.min[a] - eps {
                    return Err(invalid(
                        format!("{key}.min"),
                        format!("{:?} is outside the domain min {:?}", b.min, d.min),
                    ));
                }
                if b.max[a] > d.max[a] + eps {
                    return Err(invalid(
                        format!("{key}.max"),
                        format!("{:?} is outside the domain max {:?}", b.max, d.max),
                    ));
                }
            }
            // two blocks sharing volume would put particles on top of each other (twice the
            // density there, and a zero distance no kernel can push apart)
            if let Some(j) = file.fluid_blocks[..i].iter().position(|o| {
                (0..3).all(|a| b.min[a] < o.max[a] - eps && b.max[a] > o.min[a] + eps)
            }) {
                return Err(invalid(
                    &key,
                    format!(
                        "overlaps fluid_blocks[{j}] (its particles would sit on top of the other's); \
                         make the blocks touch or split them"
                    ),
                ));
            }
            let before = positions.len();
            fill_box(&b.min, &b.max, dp, &mut positions);
            if positions.len() == before {
                return Err(invalid(
                    &key,
                    format!("the block is thinner than one particle spacing ({dp} m)"),
                ));
            }
            // a block may touch an obstacle on the lattice (its particles dp/2 from the face):
            // the slack keeps f32 rounding of that exact contact from reading as an overlap
            let clear = ((0.5 - CELL_SLACK) * dp) as f32;
            for (j, o) in file.obstacles.iter().enumerate() {
                if positions[before..].iter().any(|p| o.sdf(*p) < clear) {
                    return Err(invalid(&key, format!("overlaps obstacles[{j}]")));
                }
            }
            velocities.resize(positions.len(), v3(&b.velocity));
        }

        let mut names = std::collections::HashSet::new();
        for (i, e) in file.emitters.iter().enumerate() {
            e.check()
                .map_err(|m| invalid(format!("emitters[{i}]"), m))?;
            claim_name(&mut names, format!("emitters[{i}].name"), &e.name)?;
            if !inside(v3(&e.position), dmin, dmax) {
                return Err(invalid(
                    format!("emitters[{i}].position"),
                    format!("{:?} is outside the domain", e.position),
                ));
            }
        }
        let mut snames = std::collections::HashSet::new();
        for (i, s) in file.sinks.iter().enumerate() {
            s.check().map_err(|m| invalid(format!("sinks[{i}]"), m))?;
            claim_name(&mut snames, format!("sinks[{i}].name"), &s.name)?;
        }

        let mut rnames = std::collections::HashSet::new();
        for (i, r) in file.regions.iter().enumerate() {
            r.check().map_err(|m| invalid(format!("regions[{i}]"), m))?;
            claim_name(&mut rnames, format!("regions[{i}].name"), &r.name)?;
        }

        let n0 = positions.len();
        let capacity = match file.capacity {
            Some(c) if c < n0 => {
                return Err(invalid(
                    "capacity",
                    format!("{c} is below the initial particle count {n0}"),
                ));
            }
            Some(0) => return Err(invalid("capacity", "must be > 0")),
            Some(c) => c,
            None if !file.emitters.is_empty() => n0 + 50_000,
            None => n0.max(1),
        };
        if capacity > (u32::MAX / 2) as usize {
            return Err(invalid("capacity", format!("{capacity} is too large")));
        }

        let mut boundary = Vec::new();
        sample_walls(dmin, dmax, dp as f32, &mut boundary);
        for o in &file.obstacles {
            sample_obstacle(o, dp as f32, dmin, dmax, &mut boundary);
        }

        Ok(Scene {
            file,
            params,
            positions,
            velocities,
            boundary,
            capacity,
        })
    }

    /// The domain as vectors.
    pub fn domain(&self) -> (Vec3, Vec3) {
        (v3(&self.file.domain.min), v3(&self.file.domain.max))
    }

    /// An estimate of the largest speed the scene will see: free fall over the fluid height,
    /// initial block velocities and nozzle speeds (used to derive c0 and the seed stiffness).
    pub fn v_max_estimate(&self, params: &FluidParams) -> f64 {
        self.v_max_estimate_with(params, &self.file.emitters)
    }

    /// [`Scene::v_max_estimate`] with the emitters that exist now (those added, changed or
    /// removed at run time instead of the file's).
    pub fn v_max_estimate_with(&self, params: &FluidParams, emitters: &[EmitterDef]) -> f64 {
        let g = params.gravity_vec();
        let gl = g.length() as f64;
        let (dmin, dmax) = self.domain();
        let mut v: f64 = 0.0;
        if gl > 0.0 {
            // the largest drop along gravity: from the highest fluid (or nozzle) to the lowest wall
            let down = g / g.length();
            let mut floor = f32::MIN;
            for k in 0..8 {
                let pick = |bit: usize, a: usize| if k & bit == 0 { dmin[a] } else { dmax[a] };
                floor = floor.max(Vec3::new(pick(1, 0), pick(2, 1), pick(4, 2)).dot(down));
            }
            let mut top = f32::MAX;
            for p in &self.positions {
                top = top.min(p.dot(down));
            }
            for e in emitters {
                top = top.min(e.pos().dot(down));
            }
            if top < f32::MAX {
                v = (2.0 * gl * (floor - top).max(0.0) as f64).sqrt();
            }
        }
        for b in &self.file.fluid_blocks {
            v = v.max(v3(&b.velocity).length() as f64);
        }
        for e in emitters {
            v = v.max(e.speed);
        }
        v.max(0.1)
    }
}

fn param_error_key(e: &crate::params::ParamError) -> String {
    use crate::params::ParamError::*;
    match e {
        Unknown(n) | ReadOnly(n) => n.clone(),
        WrongType { name, .. } | OutOfRange { name, .. } => name.clone(),
        Contradiction(_) => "*".into(),
    }
}

fn inside(p: Vec3, min: Vec3, max: Vec3) -> bool {
    p.cmpge(min).all() && p.cmple(max).all()
}

/// Lattice points `min + (i + 1/2) dp` inside `[min, max]` along one axis: one per whole cell
/// of size dp, where a cell short by less than [`CELL_SLACK`] of dp counts as whole.
fn axis_points(min: f64, max: f64, dp: f64) -> Vec<f64> {
    let n = ((max - min) / dp + CELL_SLACK).floor() as i64;
    (0..n).map(|i| min + (i as f64 + 0.5) * dp).collect()
}

/// How much of a lattice cell may be missing at the end of an axis and still count as whole.
/// The walls are sampled from the domain in f32, whose rounding leaves 0.2 m / (0.2/48 m) at
/// 47.99998 cells: with a slack of 1e-6 the floor lost its last row of samples under the fluid's
/// last column at H/dp = 48, and the bottom edges and corners on the far side leaked (about
/// 100 000 escape corrections in 0.3 s of the resting tank; docs/solver).
const CELL_SLACK: f64 = 1e-3;

/// Fills a box with particles on the dp lattice anchored at its lower corner.
pub fn fill_box(min: &[f64; 3], max: &[f64; 3], dp: f64, out: &mut Vec<Vec3>) {
    let xs = axis_points(min[0], max[0], dp);
    let ys = axis_points(min[1], max[1], dp);
    let zs = axis_points(min[2], max[2], dp);
    for &z in &zs {
        for &y in &ys {
            for &x in &xs {
                out.push(Vec3::new(x as f32, y as f32, z as f32));
            }
        }
    }
}

/// Boundary layers per wall: 2 at spacing dp cover the support h = 2 dp of the first fluid layer.
pub const WALL_LAYERS: usize = 2;

/// Samples the six domain walls as a lattice shell `WALL_LAYERS` deep outside the box.
fn sample_walls(min: Vec3, max: Vec3, dp: f32, out: &mut Vec<Vec3>) {
    let axis = |lo: f32, hi: f32| -> Vec<f32> {
        let mut v: Vec<f32> = (0..WALL_LAYERS)
            .rev()
            .map(|k| lo - (k as f32 + 0.5) * dp)
            .collect();
        v.extend(
            axis_points(lo as f64, hi as f64, dp as f64)
                .into_iter()
                .map(|x| x as f32),
        );
        v.extend((0..WALL_LAYERS).map(|k| hi + (k as f32 + 0.5) * dp));
        v
    };
    let (xs, ys, zs) = (axis(min.x, max.x), axis(min.y, max.y), axis(min.z, max.z));
    for &z in &zs {
        for &y in &ys {
            for &x in &xs {
                let p = Vec3::new(x, y, z);
                if !inside(p, min, max) {
                    out.push(p);
                }
            }
        }
    }
}

/// Samples an obstacle as the lattice voxels inside it within `WALL_LAYERS + 1/2` spacings of its
/// surface (the deeper interior is never reached by fluid), clipped to the domain.
fn sample_obstacle(o: &Obstacle, dp: f32, dmin: Vec3, dmax: Vec3, out: &mut Vec<Vec3>) {
    let (lo, hi) = o.bounds();
    let lo = lo.max(dmin - Vec3::splat(WALL_LAYERS as f32 * dp));
    let hi = hi.min(dmax + Vec3::splat(WALL_LAYERS as f32 * dp));
    let depth = (WALL_LAYERS as f32 + 0.5) * dp;
    let pts = |a: f32, b: f32| axis_points(a as f64, b as f64, dp as f64);
    let (xs, ys, zs) = (pts(lo.x, hi.x), pts(lo.y, hi.y), pts(lo.z, hi.z));
    for &z in &zs {
        for &y in &ys {
            for &x in &xs {
                let p = Vec3::new(x as f32, y as f32, z as f32);
                let s = o.sdf(p);
                if s <= 0.0 && s > -depth {
                    out.push(p);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scene_is_valid() {
        let s = Scene::default_scene();
        assert!(
            (20_000..=30_000).contains(&s.positions.len()),
            "{}",
            s.positions.len()
        );
    }
}
