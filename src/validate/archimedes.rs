//! Archimedes: a box held fixed, fully submerged in the resting tank of [`super::hydrostatic`]
//! (H = 0.2 m, square base W = H). The fluid's force on it, measured by [`crate::bodies`]
//! and averaged over the frames of the last 0.5 s, should be ρ0 g V upwards with no horizontal part.
//!
//! The box spans 0.3–0.7 W across and 0.3–0.6 H in height, on the particle lattice, shrunk by
//! 1e-4 dp per face so that the fluid blocks around it clear the scene's overlap check in f32
//! (less than the sampler's slack, so its boundary lattice keeps whole layers). V is the shrunk
//! box's volume.

use super::CaseConfig;
use super::hydrostatic::HEIGHT;
use crate::scene::{FluidBlock, Obstacle, Scene};
use crate::solver::Simulation;
use serde::Serialize;

/// The force is averaged over the frames of this last stretch (s).
pub const AVERAGE_OVER: f64 = 0.5;

/// Metrics of an Archimedes run (the JSON fields of `sph_bench validate archimedes --json`).
#[derive(Debug, Clone, Serialize)]
pub struct ArchimedesResult {
    /// (F_z − ρ0 g V) / (ρ0 g V) of the time-averaged force (%).
    pub buoyancy_error_pct: f64,
    /// |(F_x, F_y)| of the time-averaged force over ρ0 g V (%).
    pub horizontal_pct: f64,
    /// The time-averaged force (N).
    pub force: [f64; 3],
    /// The time-averaged torque about the box's centre (N·m).
    pub torque: [f64; 3],
    /// ρ0 g V (N).
    pub expected_force_z: f64,
    /// The box's volume V (m³).
    pub volume: f64,
    /// Frames averaged.
    pub frames: usize,
    /// Particles.
    pub particles: usize,
    /// Steps.
    pub steps: u64,
    /// Escape-guard corrections.
    pub escaped: u64,
    /// Wall contacts.
    pub wall_contacts: u64,
    /// NaN rollbacks.
    pub nan_count: u64,
    /// DFSPH solves stopped at the cap unconverged.
    pub cap_hits: u64,
    /// The linear solver in force at the end.
    pub linear_solver: String,
}

/// The box (min, max) at resolution `n` = H/dp, before the shrink.
fn lattice_box(n: usize) -> ([f64; 3], [f64; 3]) {
    let dp = HEIGHT / n as f64;
    let k = (0.3 * n as f64).floor();
    let (a, b) = (k * dp, (n as f64 - k) * dp);
    ([a, a, a], [b, b, (0.6 * n as f64).floor() * dp])
}

/// The tank with the box, its fluid in five blocks around it.
pub fn scene(cfg: &CaseConfig) -> Scene {
    let n = cfg.resolution.max(10);
    let dp = HEIGHT / n as f64;
    let w = HEIGHT;
    let (lo, hi) = lattice_box(n);
    let mut scene = cfg.scene(
        &format!("archimedes-{n}"),
        dp,
        [w, w, HEIGHT * 1.25],
        [w, w, lo[2]],
        super::hydrostatic::DURATION,
    );
    let block = |min: [f64; 3], max: [f64; 3]| FluidBlock {
        min,
        max,
        velocity: [0.0; 3],
    };
    let f = &mut scene.file;
    f.fluid_blocks.extend([
        block([0.0, 0.0, hi[2]], [w, w, HEIGHT]),
        block([0.0, 0.0, lo[2]], [lo[0], w, hi[2]]),
        block([hi[0], 0.0, lo[2]], [w, w, hi[2]]),
        block([lo[0], 0.0, lo[2]], [hi[0], lo[1], hi[2]]),
        block([lo[0], hi[1], lo[2]], [hi[0], w, hi[2]]),
    ]);
    let s = 1e-4 * dp;
    f.obstacles = vec![Obstacle::Box {
        min: lo.map(|x| x + s),
        max: hi.map(|x| x - s),
        name: None,
    }];
    Scene::from_file(scene.file).expect("the Archimedes scene is valid by construction")
}

/// Runs the case for `t_end` seconds.
pub fn run(
    cfg: &CaseConfig,
    t_end: f64,
) -> Result<(ArchimedesResult, Simulation), crate::solver::SolverError> {
    let scene = scene(cfg);
    let volume = match &scene.file.obstacles[0] {
        Obstacle::Box { min, max, .. } => (0..3).map(|a| max[a] - min[a]).product::<f64>(),
        Obstacle::Sphere { .. } => unreachable!("the case's obstacle is a box"),
    };
    let mut sim = cfg.simulation(scene)?;
    let from = t_end - AVERAGE_OVER.min(0.5 * t_end);
    let (mut force, mut torque, mut frames) = ([0.0f64; 3], [0.0f64; 3], 0usize);
    let (statics, params) = (sim.statics().clone(), sim.params().clone());
    sim.run_until(t_end, |s, st| {
        if st.t >= from {
            let w = crate::bodies::wrenches(s.frame(), &statics, &params)[0];
            for a in 0..3 {
                force[a] += f64::from(w.force[a]);
                torque[a] += f64::from(w.torque[a]);
            }
            frames += 1;
        }
        if st.t + 2.0 * st.dt >= from {
            s.request_frame();
        }
    })?;
    let k = 1.0 / frames.max(1) as f64;
    let (force, torque) = (force.map(|x| x * k), torque.map(|x| x * k));
    let p = sim.params();
    let expected = p.rest_density * p.gravity_vec().length() as f64 * volume;
    let t = &sim.totals;
    let r = ArchimedesResult {
        buoyancy_error_pct: 100.0 * (force[2] - expected) / expected,
        horizontal_pct: 100.0 * force[0].hypot(force[1]) / expected,
        force,
        torque,
        expected_force_z: expected,
        volume,
        frames,
        particles: sim.len(),
        steps: sim.steps(),
        escaped: u64::from(t.escapes),
        wall_contacts: u64::from(t.wall_contacts),
        nan_count: u64::from(t.rollbacks),
        cap_hits: u64::from(t.cap_hits),
        linear_solver: sim.linear_solver().to_string(),
    };
    Ok((r, sim))
}
