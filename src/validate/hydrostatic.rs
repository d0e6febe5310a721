//! The hydrostatic tank: a column of height H at rest in a box with a square base (W = H).
//! The exact pressure is p(z) = ρ0 g (H − z). Simulates 2 s and reports the slab-averaged
//! pressure error (slabs of thickness h, the top h skipped), the density error, the residual
//! speed over √(gH), the surface drift and the boundary corrections.

use super::CaseConfig;
use crate::scene::Scene;
use crate::solver::Simulation;
use serde::Serialize;

/// Column height (m).
pub const HEIGHT: f64 = 0.2;
/// Simulated time (s).
pub const DURATION: f64 = 2.0;

/// Metrics of a hydrostatic run (the JSON fields of `sph_bench validate hydrostatic --json`).
#[derive(Debug, Clone, Serialize)]
pub struct HydroResult {
    /// Slab-averaged pressure error: Σ|p̄ − p_exact| / Σ p_exact over the slabs (%).
    pub pressure_error_pct: f64,
    /// Mean |ρ − ρ0|/ρ0 below the top h (%).
    pub density_error_avg_pct: f64,
    /// Max |ρ − ρ0|/ρ0 below the top h (%).
    pub density_error_max_pct: f64,
    /// Max speed at the end over √(gH).
    pub residual_speed_ratio: f64,
    /// Surface height drift (top particle + dp/2 against H) (%).
    pub surface_drift_pct: f64,
    /// Escape-guard corrections over the run.
    pub boundary_corrections: u64,
    /// Wall contacts over the run (`StepStats::wall_contacts`).
    pub wall_contacts: u64,
    /// NaN/Inf rollbacks over the run.
    pub nan_count: u64,
    /// Particles.
    pub particles: usize,
    /// Steps.
    pub steps: u64,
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

/// The scene of the case at `resolution` = H/dp.
pub fn scene(cfg: &CaseConfig) -> Scene {
    let n = cfg.resolution.max(2);
    let dp = HEIGHT / n as f64;
    let w = dp * n as f64;
    cfg.scene(
        &format!("hydrostatic-{n}"),
        dp,
        [w, w, HEIGHT * 1.25],
        [w, w, HEIGHT],
        DURATION,
    )
}

/// The last part of the run over which the slab pressures are time-averaged (s): the DFSPH
/// pressure is a Lagrange multiplier that a 0.05 % tolerance leaves breathing by a uniform offset
/// from step to step, so one instant is a noisy measurement.
pub const AVERAGE_OVER: f64 = 0.5;

/// Per-slab pressure accumulators.
#[derive(Debug, Clone, Default)]
struct Slabs {
    sum_p: Vec<f64>,
    sum_z: Vec<f64>,
    count: Vec<u64>,
}

impl Slabs {
    fn add(&mut self, sim: &mut Simulation) {
        let dp = sim.params().particle_spacing;
        let h = 2.0 * dp;
        let nslabs = ((HEIGHT - h) / h).floor().max(1.0) as usize;
        if self.count.len() != nslabs {
            *self = Slabs {
                sum_p: vec![0.0; nslabs],
                sum_z: vec![0.0; nslabs],
                count: vec![0; nslabs],
            };
        }
        let f = sim.frame();
        for i in 0..f.n {
            let z = f.pos[i].z as f64;
            if z < HEIGHT - h {
                let k = ((z / h).floor().max(0.0) as usize).min(nslabs - 1);
                self.sum_p[k] += f.pressure[i] as f64;
                self.sum_z[k] += z;
                self.count[k] += 1;
            }
        }
    }

    /// Σ|p̄ − p_exact| / Σ p_exact (%).
    fn error_pct(&self, rho0: f64, g: f64) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for k in 0..self.count.len() {
            if self.count[k] == 0 {
                continue;
            }
            let pbar = self.sum_p[k] / self.count[k] as f64;
            let zbar = self.sum_z[k] / self.count[k] as f64;
            let exact = rho0 * g * (HEIGHT - zbar);
            num += (pbar - exact).abs();
            den += exact;
        }
        100.0 * num / den.max(1e-30)
    }
}

/// Runs the case for `t_end` seconds.
pub fn run(
    cfg: &CaseConfig,
    t_end: f64,
) -> Result<(HydroResult, Simulation), crate::solver::SolverError> {
    let mut sim = cfg.simulation(scene(cfg))?;
    let mut slabs = Slabs::default();
    let from = t_end - AVERAGE_OVER.min(0.25 * t_end);
    sim.run_until(t_end, |s, st| {
        if st.t >= from {
            slabs.add(s);
        }
        if st.t + 2.0 * st.dt >= from {
            // the GPU then copies the next frame inside that step's own submit
            s.request_frame();
        }
    })?;
    let mut r = measure(&mut sim);
    let p = sim.params();
    r.pressure_error_pct = slabs.error_pct(p.rest_density, p.gravity_vec().length() as f64);
    Ok((r, sim))
}

/// Measures the metrics on the current state (the pressure error from this instant alone).
pub fn measure(sim: &mut Simulation) -> HydroResult {
    let p = sim.params();
    let dp = p.particle_spacing;
    let h = 2.0 * dp;
    let rho0 = p.rest_density;
    let g = p.gravity_vec().length() as f64;
    let mut slabs = Slabs::default();
    slabs.add(sim);
    let steps = sim.steps();
    let totals = sim.totals.clone();
    let f = sim.frame();
    let n = f.n;
    let (mut dsum, mut dmax, mut dn) = (0.0f64, 0.0f64, 0usize);
    let mut top = f64::MIN;
    let mut vmax = 0.0f64;
    for i in 0..n {
        let z = f.pos[i].z as f64;
        top = top.max(z);
        vmax = vmax.max(f.vel[i].truncate().length() as f64);
        if z < HEIGHT - h {
            let e = ((f.density[i] as f64 - rho0) / rho0).abs();
            dsum += e;
            dmax = dmax.max(e);
            dn += 1;
        }
    }
    let t = &totals;
    HydroResult {
        pressure_error_pct: slabs.error_pct(rho0, g),
        density_error_avg_pct: 100.0 * dsum / dn.max(1) as f64,
        density_error_max_pct: 100.0 * dmax,
        residual_speed_ratio: vmax / (g * HEIGHT).sqrt(),
        surface_drift_pct: 100.0 * (top + 0.5 * dp - HEIGHT) / HEIGHT,
        boundary_corrections: t.escapes as u64,
        wall_contacts: u64::from(t.wall_contacts),
        nan_count: t.rollbacks as u64,
        particles: n,
        steps,
        mean_density_iterations: t.density_iterations as f64 / steps.max(1) as f64,
        cap_hits: u64::from(t.cap_hits),
        measured_compression_mean_pct: t.measured_density_error_pct / t.steps.max(1) as f64,
        measured_compression_max_pct: t.measured_density_error_max_pct,
        linear_solver: sim.linear_solver().to_string(),
    }
}
