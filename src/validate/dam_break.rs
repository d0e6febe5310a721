//! The Martin & Moyce (1952) dam break: a water column of width a and height 2a
//! (a = 0.05715 m) against the back wall of a tank 8a long, as a thin 3D slab (4 dp) between
//! free-slip side walls, on a no-slip floor ([`NO_SLIP_WALLS`]). Compares the surge front Z = x_front/a against T = t√(2g/a) over the 15
//! measured points, and the residual column height H = h/(2a) against τ = t√(g/a) for τ ≤ 5.25
//! (before the wave reflected from the far wall returns).

use super::{CaseConfig, interp, parse_table};
use crate::scene::{Face, Scene};
use crate::solver::Simulation;
use serde::Serialize;

/// Column width a (m), 2.25 in.
pub const A: f64 = 0.05715;
/// Slab thickness in particles.
pub const SLAB: usize = 4;
/// Last τ compared for the residual height.
pub const TAU_MAX: f64 = 5.25;
/// Fluid neighbours a particle needs to count for the front or the height (lone droplets don't).
pub const FRONT_MIN_NEIGHBORS: u32 = 5;

/// The gate-opening shift ΔT added to the simulated T = t√(2g/a) before comparing the front
/// with Martin & Moyce (their gate needed time to lift). This is Lethe's published value, stated
/// rather than fitted by us; each run also reports the shift that would fit it best
/// ([`DamResult::best_shift`]).
pub const FRONT_SHIFT: f64 = 0.175;

/// Martin & Moyce Table 2: (T, Z).
pub fn front_table() -> Vec<(f64, f64)> {
    parse_table(include_str!("data/martin_moyce_1952_front.csv"))
}

/// Martin & Moyce Table 6: (τ, H).
pub fn height_table() -> Vec<(f64, f64)> {
    parse_table(include_str!("data/martin_moyce_1952_height.csv"))
}

/// Metrics of a dam-break run (the JSON fields of `sph_bench validate dam-break --json`).
#[derive(Debug, Clone, Serialize)]
pub struct DamResult {
    /// Mean relative front error over the 15 points (%).
    pub front_error_mean_pct: f64,
    /// Max relative front error (%).
    pub front_error_max_pct: f64,
    /// Mean relative front error with the simulated T shifted by [`FRONT_SHIFT`] (%).
    pub front_error_mean_shifted_pct: f64,
    /// The shift ΔT in [0, 0.5] (steps of 0.005) that minimises this run's mean front error.
    pub best_shift: f64,
    /// Mean relative residual-height error for τ ≤ 5.25 (%).
    pub height_error_mean_pct: f64,
    /// Particles lost (%): exactly 0 without sinks.
    pub mass_loss_pct: f64,
    /// Escape-guard corrections.
    pub escaped: u64,
    /// Wall contacts: velocities limited before a wall (`StepStats::wall_contacts`), summed
    /// over the steps.
    pub wall_contacts: u64,
    /// Particles.
    pub particles: usize,
    /// Steps.
    pub steps: u64,
    /// NaN rollbacks.
    pub nan_count: u64,
    /// (T, Z_sim, Z_exp) at the measured points.
    pub front: Vec<(f64, f64, f64)>,
    /// Mean DFSPH density iterations per step.
    pub mean_density_iterations: f64,
    /// DFSPH solves that stopped at `dfsph_max_iterations` without converging (healthy: 0).
    pub cap_hits: u64,
    /// The measured compression max(ρ − ρ0, 0)/ρ0 of every step's positions, averaged over the
    /// particles and then over the steps (%): what the solver tolerance promises to bound.
    pub measured_compression_mean_pct: f64,
    /// The largest compression of any particle at any step (%).
    pub measured_compression_max_pct: f64,
    /// The DFSPH linear solver in force at the end (`dfsph_linear_solver = auto` resolved).
    pub linear_solver: String,
}

/// The scene at `resolution` = a/dp.
pub fn scene(cfg: &CaseConfig) -> Scene {
    let n = cfg.resolution.max(4);
    let dp = A / n as f64;
    let w = SLAB as f64 * dp;
    let mut scene = cfg.scene(
        &format!("dam-break-{n}"),
        dp,
        [8.0 * A, w, 4.0 * A],
        [A, w, 2.0 * A],
        t_end(),
    );
    scene.file.no_slip_walls = NO_SLIP_WALLS.to_vec();
    Scene::from_file(scene.file).expect("the dam-break scene is valid by construction")
}

/// The floor the front runs on sticks (no-slip). The slab's side walls (y) stand for a tank much
/// wider than the slab, so they slip. The back wall slips too: with it no-slip the residual
/// column's height error went from 9.9 / 8.8 % to 18.3 / 20.8 % at a/dp = 10 / 20 (2026-12-25),
/// while the front barely moved (5.6 → 6.0 %, 4.1 → 4.2 %).
pub const NO_SLIP_WALLS: &[Face] = &[Face::ZMin];

/// Simulated time needed: the last front point or τ = 5.25, whichever is later.
pub fn t_end() -> f64 {
    let g = 9.81f64;
    let t_front = front_table().last().map_or(0.0, |p| p.0) / (2.0 * g / A).sqrt();
    let t_height = TAU_MAX / (g / A).sqrt();
    t_front.max(t_height) + 1e-3
}

/// Front x and residual height of the current state (m).
pub fn front_and_height(sim: &mut Simulation) -> (f64, f64) {
    let dp = sim.params().particle_spacing;
    let f = sim.frame();
    let (mut xf, mut hz) = (0.0f64, 0.0f64);
    for i in 0..f.n {
        if f.nbr[i] < FRONT_MIN_NEIGHBORS {
            continue;
        }
        let x = f.pos[i].x as f64;
        xf = xf.max(x + 0.5 * dp);
        if x < dp {
            hz = hz.max(f.pos[i].z as f64 + 0.5 * dp);
        }
    }
    (xf, hz)
}

/// The mean relative front error (%) of a front history (T, Z) against Martin & Moyce, with
/// the simulated T shifted by `shift` (0: unshifted; before T = 0 the column stands at Z = 1).
pub fn front_error_pct(fronts: &[(f64, f64)], shift: f64) -> f64 {
    let table = front_table();
    let sum: f64 = table
        .iter()
        .map(|&(t, z)| {
            let zs = if t - shift <= 0.0 {
                1.0
            } else {
                interp(fronts, t - shift).unwrap_or(f64::NAN)
            };
            ((zs - z) / z).abs()
        })
        .sum();
    100.0 * sum / table.len().max(1) as f64
}

/// Runs the case.
pub fn run(cfg: &CaseConfig) -> Result<(DamResult, Simulation), crate::solver::SolverError> {
    let mut sim = cfg.simulation(scene(cfg))?;
    let n0 = sim.len();
    let g = 9.81f64;
    let mut fronts = vec![(0.0, 1.0)];
    let mut heights = vec![(0.0, 1.0)];
    sim.run_until(t_end(), |s, st| {
        let (xf, hz) = front_and_height(s);
        fronts.push((st.t * (2.0 * g / A).sqrt(), xf / A));
        heights.push((st.t * (g / A).sqrt(), hz / (2.0 * A)));
    })?;
    let mut front = Vec::new();
    let mut emax = 0.0f64;
    for (t, z) in front_table() {
        let zs = interp(&fronts, t).unwrap_or(f64::NAN);
        emax = emax.max(((zs - z) / z).abs());
        front.push((t, zs, z));
    }
    let best_shift = (0..=100)
        .map(|k| 0.005 * k as f64)
        .map(|dt| (dt, front_error_pct(&fronts, dt)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0.0, |(dt, _)| dt);
    let (mut hsum, mut hn) = (0.0, 0);
    for (tau, hexp) in height_table() {
        if tau > TAU_MAX {
            continue;
        }
        let hs = interp(&heights, tau).unwrap_or(f64::NAN);
        hsum += ((hs - hexp) / hexp).abs();
        hn += 1;
    }
    let t = &sim.totals;
    let res = DamResult {
        front_error_mean_pct: front_error_pct(&fronts, 0.0),
        front_error_max_pct: 100.0 * emax,
        front_error_mean_shifted_pct: front_error_pct(&fronts, FRONT_SHIFT),
        best_shift,
        height_error_mean_pct: 100.0 * hsum / hn.max(1) as f64,
        mass_loss_pct: 100.0 * (n0 as f64 - sim.len() as f64) / n0 as f64,
        escaped: t.escapes as u64,
        wall_contacts: u64::from(t.wall_contacts),
        particles: n0,
        steps: sim.steps(),
        nan_count: t.rollbacks as u64,
        front,
        mean_density_iterations: t.density_iterations as f64 / sim.steps().max(1) as f64,
        cap_hits: u64::from(t.cap_hits),
        measured_compression_mean_pct: t.measured_density_error_pct / t.steps.max(1) as f64,
        measured_compression_max_pct: t.measured_density_error_max_pct,
        linear_solver: sim.linear_solver().to_string(),
    };
    Ok((res, sim))
}
