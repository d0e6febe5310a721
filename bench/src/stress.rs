//! `sph_bench stress`: the randomized stability suite. Case `k` of `--seed S` is generated from
//! the seed `S + k` alone, so `sph_bench stress --cases 1 --seed S+k` reproduces it.
//!
//! A case is a small random scene (domain size, aspect ratio and origin; fluid blocks, some
//! touching walls and corners; box and sphere obstacles; nozzles aimed anywhere, including
//! straight into a wall or an obstacle; sinks; a capacity that emitters fill) and a schedule of
//! changes within the advertised parameter ranges (viscosity ×100, stiffness ×0.1, gravity
//! flipped, solver switched, time scale raised, CFL doubled, nozzles retargeted, paused and
//! removed). After every step it checks:
//! - no NaN or Inf in positions, velocities, density or pressure;
//! - no particle outside the domain or inside an obstacle (beyond [`GEOMETRY_TOL_DP`]·dp);
//! - density within `(0, DENSITY_MAX_RATIO·ρ0]`;
//! - kinetic energy within [`Limits::energy_slack`] (default [`ENERGY_SLACK`]) × what gravity and the emitters can supply: the
//!   initial kinetic energy, plus per constant-gravity phase m|g|·L for every particle alive in
//!   it (the work of a constant force is m g·Δx, and Δx along g is at most the domain's extent L
//!   along g), plus ½ m u² for every emitted particle;
//! - no solver error (divergence after rollbacks) and no panic.
//!
//! Reads: nothing. Writes: a report.

use super::Rng;
use glam::Vec3;
use serde::Serialize;
use sph_fluid::emit::{EmitterDef, SinkDef};
use sph_fluid::params::{FluidParams, ParamValue};
use sph_fluid::scene::{Domain, FluidBlock, Obstacle, Scene, SceneFile};
use sph_fluid::solver::Simulation;

/// Tolerance of the geometry checks, in particle spacings.
pub const GEOMETRY_TOL_DP: f64 = 0.01;
/// Largest density accepted, in units of ρ0.
pub const DENSITY_MAX_RATIO: f64 = 2.0;
/// Factor on the kinetic-energy budget (the default of [`Limits::energy_slack`]).
pub const ENERGY_SLACK: f64 = 1.5;

/// The bounds a case is checked against where they are a choice (`sph_bench stress
/// --energy-slack`); the geometric and density bounds are fixed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Kinetic energy allowed, as a multiple of its budget.
    pub energy_slack: f64,
}

impl Default for Limits {
    fn default() -> Limits {
        Limits {
            energy_slack: ENERGY_SLACK,
        }
    }
}
/// Steps per case.
pub const STEPS: usize = 120;

/// A change applied before a step.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Change {
    /// Parameter changes (all-or-nothing).
    Params(Vec<(String, ParamValue)>),
    /// Create or replace a nozzle.
    Emitter(EmitterDef),
    /// Remove a nozzle.
    RemoveEmitter(String),
    /// Create or replace a sink.
    Sink(SinkDef),
}

/// A scheduled change.
#[derive(Debug, Clone, Serialize)]
pub struct Event {
    /// Applied before this step (0-based).
    pub step: usize,
    /// What changes.
    pub change: Change,
}

/// A generated case.
#[derive(Debug, Clone, Serialize)]
pub struct StressCase {
    /// Its seed.
    pub seed: u64,
    /// The scene.
    pub scene: SceneFile,
    /// Steps to run.
    pub steps: usize,
    /// Scheduled changes.
    pub events: Vec<Event>,
}

/// The worst values seen (per case or over a run).
#[derive(Debug, Clone, Default, Serialize)]
pub struct Worst {
    /// Non-finite values seen.
    pub nonfinite: u64,
    /// Largest distance outside the domain (dp).
    pub outside_domain_dp: f64,
    /// Largest depth inside an obstacle (dp).
    pub inside_obstacle_dp: f64,
    /// Largest ρ/ρ0.
    pub density_ratio_max: f64,
    /// Smallest ρ/ρ0.
    pub density_ratio_min: f64,
    /// Largest kinetic energy over its budget.
    pub energy_ratio: f64,
}

impl Worst {
    fn new() -> Worst {
        Worst {
            density_ratio_min: f64::INFINITY,
            ..Default::default()
        }
    }
    fn merge(&mut self, o: &Worst) {
        self.nonfinite += o.nonfinite;
        self.outside_domain_dp = self.outside_domain_dp.max(o.outside_domain_dp);
        self.inside_obstacle_dp = self.inside_obstacle_dp.max(o.inside_obstacle_dp);
        self.density_ratio_max = self.density_ratio_max.max(o.density_ratio_max);
        self.density_ratio_min = self.density_ratio_min.min(o.density_ratio_min);
        self.energy_ratio = self.energy_ratio.max(o.energy_ratio);
    }
}

/// The outcome of one case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// Seed.
    pub seed: u64,
    /// Steps completed.
    pub steps: u64,
    /// Worst values.
    pub worst: Worst,
    /// Escape-guard corrections.
    pub escapes: u64,
    /// Wall contacts (velocities limited before a wall).
    pub wall_contacts: u64,
    /// NaN rollbacks.
    pub rollbacks: u64,
    /// Particles emitted.
    pub emitted: u64,
    /// Why it failed (empty: passed).
    pub failures: Vec<String>,
}

impl CaseResult {
    /// The result of case `seed` before its first step.
    fn new(seed: u64) -> Self {
        CaseResult {
            seed,
            steps: 0,
            worst: Worst::new(),
            escapes: 0,
            wall_contacts: 0,
            rollbacks: 0,
            emitted: 0,
            failures: Vec::new(),
        }
    }
}

/// Summary of a run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Backend.
    pub backend: String,
    /// Cases run.
    pub cases: usize,
    /// Cases that failed.
    pub failures: usize,
    /// Seeds of the failed cases.
    pub failed_seeds: Vec<u64>,
    /// Steps over all cases.
    pub steps: u64,
    /// Worst values over all cases.
    pub worst: Worst,
    /// Escape-guard corrections over all cases.
    pub escapes: u64,
    /// Wall contacts over all cases.
    pub wall_contacts: u64,
    /// NaN rollbacks over all cases.
    pub rollbacks: u64,
}

fn lattice(rng: &mut Rng, lo: i64, hi: i64) -> i64 {
    rng.int(lo, hi)
}

/// Generates the case of `seed`.
pub fn generate(seed: u64) -> StressCase {
    let mut rng = Rng::new(seed);
    let dp = [0.02, 0.025, 0.03, 0.04][rng.int(0, 3) as usize];
    // domain: 5..28 spacings per axis, at most ~5000 cells; a random origin
    let mut n = [0i64; 3];
    loop {
        for a in &mut n {
            *a = lattice(&mut rng, 5, 28);
        }
        if n[0] * n[1] * n[2] <= 5000 {
            break;
        }
    }
    let origin = [
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
    ];
    let dmin = origin;
    let dmax = [
        origin[0] + n[0] as f64 * dp,
        origin[1] + n[1] as f64 * dp,
        origin[2] + n[2] as f64 * dp,
    ];
    // fluid blocks: 1..3, lattice-aligned, touching the min wall, the max wall or floating
    let mut blocks = Vec::new();
    let mut budget: i64 = 1400;
    for _ in 0..rng.int(1, 3) {
        let mut bmin = [0.0; 3];
        let mut bmax = [0.0; 3];
        let mut cells = 1;
        for a in 0..3 {
            let e = lattice(&mut rng, 2, (n[a] - 1).max(2)).min(n[a]);
            let start = match rng.int(0, 4) {
                0 | 1 => 0,
                2 => n[a] - e,
                _ => rng.int(0, n[a] - e),
            };
            bmin[a] = dmin[a] + start as f64 * dp;
            bmax[a] = bmin[a] + e as f64 * dp;
            cells *= e;
        }
        // overlapping blocks would stack particles on the same lattice sites (the scene rejects
        // them)
        let overlaps = blocks.iter().any(|b: &FluidBlock| {
            (0..3).all(|a| bmin[a] < b.max[a] - 1e-9 && bmax[a] > b.min[a] + 1e-9)
        });
        if cells > budget || overlaps {
            continue;
        }
        budget -= cells;
        let velocity = if rng.chance(0.3) {
            let v = rng.unit() * rng.range(0.2, 2.0) as f32;
            [v.x as f64, v.y as f64, v.z as f64]
        } else {
            [0.0; 3]
        };
        blocks.push(FluidBlock {
            min: bmin,
            max: bmax,
            velocity,
        });
    }
    if blocks.is_empty() {
        blocks.push(FluidBlock {
            min: dmin,
            max: [dmin[0] + 2.0 * dp, dmin[1] + 2.0 * dp, dmin[2] + 2.0 * dp],
            velocity: [0.0; 3],
        });
    }
    // obstacles: 0..2, not overlapping any block (the scene rejects that), may touch walls
    let mut obstacles = Vec::new();
    for _ in 0..rng.int(0, 2) {
        for _try in 0..20 {
            let o = if rng.chance(0.5) {
                let mut min = [0.0; 3];
                let mut max = [0.0; 3];
                for a in 0..3 {
                    let e = rng.range(1.0, (n[a] as f64 / 2.0).max(1.5)) * dp;
                    let s = if rng.chance(0.3) {
                        dmin[a]
                    } else {
                        rng.range(dmin[a], dmax[a] - e)
                    };
                    min[a] = s;
                    max[a] = (s + e).min(dmax[a]);
                }
                Obstacle::Box {
                    min,
                    max,
                    name: None,
                }
            } else {
                let r = rng.range(1.5, 4.0) * dp;
                let c = [
                    rng.range(dmin[0], dmax[0]),
                    rng.range(dmin[1], dmax[1]),
                    rng.range(dmin[2], dmax[2]),
                ];
                Obstacle::Sphere {
                    center: c,
                    radius: r,
                    name: None,
                }
            };
            let clear = blocks.iter().all(|b| {
                let c = Vec3::new(
                    ((b.min[0] + b.max[0]) * 0.5) as f32,
                    ((b.min[1] + b.max[1]) * 0.5) as f32,
                    ((b.min[2] + b.max[2]) * 0.5) as f32,
                );
                let e = Vec3::new(
                    ((b.max[0] - b.min[0]) * 0.5) as f32,
                    ((b.max[1] - b.min[1]) * 0.5) as f32,
                    ((b.max[2] - b.min[2]) * 0.5) as f32,
                );
                // distance from the obstacle to the block: sample the block's particles' hull
                let (lo, hi) = o.bounds();
                (0..3).any(|a| lo[a] > c[a] + e[a] + dp as f32 || hi[a] < c[a] - e[a] - dp as f32)
            });
            if clear {
                obstacles.push(o);
                break;
            }
        }
    }
    let centre = |o: &Obstacle| -> Vec3 {
        let (lo, hi) = o.bounds();
        (lo + hi) * 0.5
    };
    let rand_pos = |rng: &mut Rng| -> [f64; 3] {
        [
            rng.range(dmin[0], dmax[0]),
            rng.range(dmin[1], dmax[1]),
            rng.range(dmin[2], dmax[2]),
        ]
    };
    let centres: Vec<Vec3> = obstacles.iter().map(centre).collect();
    let aim = |rng: &mut Rng, from: [f64; 3]| -> [f64; 3] {
        let k = rng.int(0, 9);
        if k < 4 {
            let mut d = [0.0; 3];
            d[rng.int(0, 2) as usize] = if rng.chance(0.5) { 1.0 } else { -1.0 };
            d
        } else if k < 7 && !centres.is_empty() {
            let c = centres[rng.int(0, centres.len() as i64 - 1) as usize];
            let d = c - Vec3::new(from[0] as f32, from[1] as f32, from[2] as f32);
            if d.length() > 1e-3 {
                [d.x as f64, d.y as f64, d.z as f64]
            } else {
                [0.0, 0.0, -1.0]
            }
        } else {
            let u = rng.unit();
            [u.x as f64, u.y as f64, u.z as f64]
        }
    };
    let mut emitters = Vec::new();
    for k in 0..rng.int(0, 2) {
        let position = rand_pos(&mut rng);
        let direction = aim(&mut rng, position);
        emitters.push(EmitterDef {
            name: format!("e{k}"),
            position,
            direction,
            radius: rng.range(0.5, 3.0) * dp,
            speed: rng.range(0.3, 4.0),
            start: if rng.chance(0.5) {
                0.0
            } else {
                rng.range(0.0, 0.05)
            },
            stop: None,
            enabled: true,
        });
    }
    let mut sinks = Vec::new();
    if rng.chance(0.4) {
        let a = rand_pos(&mut rng);
        let b = rand_pos(&mut rng);
        let (mut min, mut max) = ([0.0; 3], [0.0; 3]);
        for k in 0..3 {
            min[k] = a[k].min(b[k]);
            max[k] = a[k].max(b[k]).max(min[k] + dp);
        }
        sinks.push(SinkDef {
            name: "s0".into(),
            min,
            max,
            enabled: true,
        });
    }
    let solvers = ["dfsph", "wcsph", "seed"];
    let mut params = serde_yaml_ng::Mapping::new();
    params.insert("particle_spacing".into(), dp.into());
    params.insert("solver".into(), solvers[rng.int(0, 2) as usize].into());
    if rng.chance(0.5) {
        params.insert("cfl".into(), 0.8.into()); // twice the CFL limit from the start
    }
    if rng.chance(0.3) {
        params.insert("viscosity".into(), rng.range(1e-6, 1e-3).into());
    }
    let n0: i64 = blocks
        .iter()
        .map(|b| {
            (0..3)
                .map(|a| ((b.max[a] - b.min[a]) / dp + 1e-6).floor() as i64)
                .product::<i64>()
        })
        .sum();
    let capacity = if emitters.is_empty() {
        None
    } else {
        Some((n0 + rng.int(0, 600)) as usize)
    };
    let scene = SceneFile {
        name: format!("stress-{seed}"),
        domain: Domain {
            min: dmin,
            max: dmax,
        },
        capacity,
        duration: None,
        params,
        fluid_blocks: blocks,
        obstacles,
        emitters: emitters.clone(),
        sinks,
        regions: vec![],
        no_slip_walls: vec![],
    };

    // the schedule
    let mut events = Vec::new();
    let d = FluidParams::default();
    for _ in 0..rng.int(3, 7) {
        let step = rng.int(1, STEPS as i64 - 1) as usize;
        let change = match rng.int(0, 9) {
            0 => Change::Params(vec![(
                "viscosity".into(),
                ParamValue::Double((d.viscosity * 100.0).min(1.0)),
            )]),
            1 => Change::Params(vec![(
                "viscosity".into(),
                ParamValue::Double(rng.range(1e-4, 1e-2)),
            )]),
            2 => Change::Params(vec![("__stiffness_x0.1".into(), ParamValue::Double(0.1))]),
            3 => Change::Params(vec![("__gravity_flip".into(), ParamValue::Bool(true))]),
            4 => Change::Params(vec![(
                "solver".into(),
                ParamValue::String(solvers[rng.int(0, 2) as usize].into()),
            )]),
            5 => Change::Params(vec![(
                "time_scale".into(),
                ParamValue::Double(rng.range(2.0, 100.0)),
            )]),
            6 => Change::Params(vec![("cfl".into(), ParamValue::Double(0.8))]),
            7 => {
                let position = rand_pos(&mut rng);
                let direction = aim(&mut rng, position);
                Change::Emitter(EmitterDef {
                    name: format!("e{}", rng.int(0, 2)),
                    position,
                    direction,
                    radius: rng.range(0.5, 3.0) * dp,
                    speed: if rng.chance(0.2) {
                        0.0
                    } else {
                        rng.range(0.3, 6.0)
                    },
                    start: 0.0,
                    stop: None,
                    enabled: true,
                })
            }
            8 => Change::RemoveEmitter(format!("e{}", rng.int(0, 2))),
            _ => {
                let g = rng.unit() * rng.range(1.0, 20.0) as f32;
                Change::Params(vec![(
                    "gravity".into(),
                    ParamValue::DoubleArray(vec![g.x as f64, g.y as f64, g.z as f64]),
                )])
            }
        };
        events.push(Event { step, change });
    }
    events.sort_by_key(|e| e.step);
    StressCase {
        seed,
        scene,
        steps: STEPS,
        events,
    }
}

fn extent_along(dmin: Vec3, dmax: Vec3, g: Vec3) -> f64 {
    let gl = g.length();
    if gl <= 0.0 {
        return 0.0;
    }
    let e = dmax - dmin;
    ((e.x * g.x.abs() + e.y * g.y.abs() + e.z * g.z.abs()) / gl) as f64
}

/// Turns the schedule's symbolic changes (stiffness ×0.1, gravity flip) into concrete values for
/// the simulation's current state.
fn resolve(sim: &Simulation, changes: &[(String, ParamValue)]) -> Vec<(String, ParamValue)> {
    let p = sim.params();
    let mut out = Vec::new();
    for (k, v) in changes {
        match k.as_str() {
            "__stiffness_x0.1" => {
                // ×0.1 of the scene's derived stiffness (not compounding over repeated jumps):
                // WCSPH B ∝ c0², so c0 × √0.1; the seed's k × 0.1
                let v = sim.v_max_estimate();
                let c0 = (10.0 * v * 0.1f64.sqrt()).clamp(0.0, 2000.0);
                out.push(("wcsph_speed_of_sound".into(), ParamValue::Double(c0)));
                out.push((
                    "seed_stiffness".into(),
                    ParamValue::Double(((10.0 * v).powi(2) * 0.1).clamp(1e-3, 1e7)),
                ));
            }
            "__gravity_flip" => {
                out.push((
                    "gravity".into(),
                    ParamValue::DoubleArray(p.gravity.iter().map(|x| -x).collect()),
                ));
            }
            _ => out.push((k.clone(), v.clone())),
        }
    }
    out
}

/// Runs one case on the simulation `make` builds (the CPU backend: [`Simulation::new`]).
pub fn run_case(
    case: &StressCase,
    make: &dyn Fn(Scene) -> Simulation,
    limits: &Limits,
) -> CaseResult {
    let mut res = CaseResult::new(case.seed);
    let scene = match Scene::from_file(case.scene.clone()) {
        Ok(s) => s,
        Err(e) => {
            res.failures.push(format!("generated scene rejected: {e}"));
            return res;
        }
    };
    let (dmin, dmax) = scene.domain();
    let dp = scene.params.particle_spacing;
    let rho0 = scene.params.rest_density;
    let obstacles = scene.file.obstacles.clone();
    let mut sim = make(scene);
    let m = sim.mass();
    let ke = |sim: &mut Simulation| -> f64 {
        let f = sim.frame();
        (0..f.n)
            .map(|i| 0.5 * m * f.vel[i].truncate().length_squared() as f64)
            .sum()
    };
    let phase_work = |sim: &Simulation, n: usize| -> f64 {
        let g = sim.params().gravity_vec();
        n as f64 * m * g.length() as f64 * extent_along(dmin, dmax, g)
    };
    let mut budget = ke(&mut sim) + phase_work(&sim, sim.len()) + 1e-9;
    let mut ev = case.events.iter().peekable();
    for step in 0..case.steps {
        while let Some(e) = ev.next_if(|e| e.step <= step) {
            let outcome = match &e.change {
                Change::Params(c) => {
                    let c = resolve(&sim, c);
                    let g_before = sim.params().gravity;
                    let r = sim.set_params(&c).map_err(|e| e.to_string());
                    if sim.params().gravity != g_before {
                        budget += phase_work(&sim, sim.len());
                    }
                    r
                }
                Change::Emitter(d) => sim.set_emitter(d.clone()).map_err(|e| e.to_string()),
                Change::RemoveEmitter(n) => {
                    sim.remove_emitter(n);
                    Ok(())
                }
                Change::Sink(s) => sim.set_sink(s.clone()).map_err(|e| e.to_string()),
            };
            if let Err(msg) = outcome {
                res.failures.push(format!(
                    "step {step}: a change within the advertised ranges was rejected: {msg}"
                ));
            }
        }
        let speeds: Vec<f64> = sim.emitters().iter().map(|e| e.def.speed).collect();
        let st = match sim.step() {
            Ok(st) => st,
            Err(e) => {
                res.failures.push(format!("step {step}: {e}"));
                break;
            }
        };
        res.steps += 1;
        res.escapes += st.escapes as u64;
        res.wall_contacts += u64::from(st.wall_contacts);
        res.rollbacks += st.rollbacks as u64;
        res.emitted += st.emitted as u64;
        if st.emitted > 0 {
            let u = speeds.iter().copied().fold(0.0, f64::max);
            budget += st.emitted as f64 * (0.5 * m * u * u) + phase_work(&sim, st.emitted as usize);
        }
        let k = ke(&mut sim);
        let f = sim.frame();
        let w = &mut res.worst;
        let mut bad = 0u64;
        for i in 0..f.n {
            let x = f.pos[i].truncate();
            let v = f.vel[i].truncate();
            let rho = f.density[i] as f64;
            if !x.is_finite() || !v.is_finite() || !rho.is_finite() || !f.pressure[i].is_finite() {
                bad += 1;
                continue;
            }
            let out = (dmin - x).max(x - dmax).max_element().max(0.0) as f64 / dp;
            w.outside_domain_dp = w.outside_domain_dp.max(out);
            for o in &obstacles {
                let depth = (-o.sdf(x)).max(0.0) as f64 / dp;
                w.inside_obstacle_dp = w.inside_obstacle_dp.max(depth);
            }
            // a particle emitted in this step has no density yet (0); any computed one is > 0
            if rho != 0.0 {
                w.density_ratio_max = w.density_ratio_max.max(rho / rho0);
                w.density_ratio_min = w.density_ratio_min.min(rho / rho0);
            }
        }
        w.nonfinite += bad;
        if budget > 0.0 {
            w.energy_ratio = w.energy_ratio.max(k / budget);
        }
        let mut why = Vec::new();
        if bad > 0 {
            why.push(format!("{bad} non-finite values"));
        }
        if w.outside_domain_dp > GEOMETRY_TOL_DP {
            why.push(format!(
                "a particle {:.3} dp outside the domain",
                w.outside_domain_dp
            ));
        }
        if w.inside_obstacle_dp > GEOMETRY_TOL_DP {
            why.push(format!(
                "a particle {:.3} dp inside an obstacle",
                w.inside_obstacle_dp
            ));
        }
        if w.density_ratio_max > DENSITY_MAX_RATIO || w.density_ratio_min <= 0.0 {
            why.push(format!(
                "density ratio out of (0, {DENSITY_MAX_RATIO}]: [{:.3}, {:.3}]",
                w.density_ratio_min, w.density_ratio_max
            ));
        }
        if w.energy_ratio > limits.energy_slack {
            why.push(format!("kinetic energy {:.3} x its budget", w.energy_ratio));
        }
        if !why.is_empty() {
            res.failures.push(format!(
                "step {step} (t = {:.4} s): {}",
                st.t,
                why.join("; ")
            ));
            break;
        }
    }
    if res.worst.density_ratio_min == f64::INFINITY {
        res.worst.density_ratio_min = 1.0;
    }
    res
}

/// Runs a case, turning a panic into a failure.
pub fn run_case_caught(
    case: &StressCase,
    make: &dyn Fn(Scene) -> Simulation,
    limits: &Limits,
) -> CaseResult {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run_case(case, make, limits)
    })) {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown payload".into());
            let mut res = CaseResult::new(case.seed);
            res.failures.push(format!("panic: {msg}"));
            res
        }
    }
}

/// Folds case results into a summary.
pub fn summarize(backend: &str, results: &[CaseResult]) -> Summary {
    let mut worst = Worst::new();
    for r in results {
        worst.merge(&r.worst);
    }
    if worst.density_ratio_min == f64::INFINITY {
        worst.density_ratio_min = 1.0;
    }
    Summary {
        backend: backend.into(),
        cases: results.len(),
        failures: results.iter().filter(|r| !r.failures.is_empty()).count(),
        failed_seeds: results
            .iter()
            .filter(|r| !r.failures.is_empty())
            .map(|r| r.seed)
            .collect(),
        steps: results.iter().map(|r| r.steps).sum(),
        worst,
        escapes: results.iter().map(|r| r.escapes).sum(),
        wall_contacts: results.iter().map(|r| r.wall_contacts).sum(),
        rollbacks: results.iter().map(|r| r.rollbacks).sum(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cases_are_reproducible_and_valid() {
        for seed in 0..40 {
            let a = serde_json::to_string(&generate(seed)).expect("serializable");
            let b = serde_json::to_string(&generate(seed)).expect("serializable");
            assert_eq!(a, b);
            let c = generate(seed);
            Scene::from_file(c.scene.clone()).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        }
    }
}
