//! salva3d (crates.io, dimforge) as an independent DFSPH peer, on the same scenes as ours:
//! the same particle positions and spacing (particle radius dp/2, kernel support h = 2 dp, cubic
//! spline), the same boundary particles (two lattice layers outside every wall), the same density
//! tolerance, the same CFL rule (dt = 0.4 dp / v_max, at most dt_max) and the same artificial
//! viscosity (Monaghan α·c0 with α = 0.05, c0 = 10 v_max, fluid–fluid only).
//!
//! Where salva3d's API differs, and what this module does about it:
//! - salva3d gives a fluid particle the volume 0.8 (2r)³; we set it to dp³, so the particle mass
//!   ρ0 dp³ is ours.
//! - salva3d computes its boundary volumes itself (Akinci 2012 over the boundary's neighbours).
//! - salva3d has no domain box: fluid that gets through the boundary particles is not put back;
//!   the run counts such particles (`escaped`) instead.
//! - salva3d's `max_density_error` is compared as a fraction (despite its doc saying percent), its
//!   `max_divergence_error` in percent: both are converted.
//! - salva3d's DFSPH keeps its densities and stiffness private and exposes no pressure field, so
//!   the hydrostatic pressure error cannot be measured honestly; the density error is measured
//!   from the positions instead (fluid summation density of interior particles, ≥ h from walls).
//!
//! Reads: a [`Scene`]. Writes: nothing (returns measurements).

use glam::Vec3;
use salva3d::LiquidWorld;
use salva3d::math::Vector;
use salva3d::object::{Boundary, Fluid, interaction_groups::InteractionGroups};
use salva3d::solver::{ArtificialViscosity, DFSPHSolver, DfsphParameters};
use sph_fluid::scene::Scene;
use std::time::Instant;

/// A salva3d world built from one of our scenes.
pub struct SalvaSim {
    world: LiquidWorld,
    dp: f32,
    gravity: Vector<f32>,
    dt_max: f32,
    cfl: f32,
    /// Simulated time (s).
    pub t: f64,
    /// Steps taken.
    pub steps: u64,
    /// Wall time spent in `LiquidWorld::step` (s).
    pub wall_s: f64,
}

fn vec(v: Vec3) -> Vector<f32> {
    Vector::new(v.x, v.y, v.z)
}

impl SalvaSim {
    /// Builds the peer for `scene` with DFSPH density tolerance `density_tol_pct` (%).
    pub fn new(scene: &Scene, density_tol_pct: f64) -> SalvaSim {
        let p = &scene.params;
        let dp = p.particle_spacing as f32;
        let params = DfsphParameters {
            min_pressure_iter: p.dfsph_min_iterations as usize,
            max_pressure_iter: p.dfsph_max_iterations as usize,
            max_density_error: (density_tol_pct / 100.0) as f32,
            min_divergence_iter: 1,
            max_divergence_iter: p.dfsph_max_iterations as usize,
            max_divergence_error: p.dfsph_max_divergence_error as f32,
        };
        let solver: DFSPHSolver = DFSPHSolver::with_parameters(params);
        let mut world = LiquidWorld::new(solver, dp / 2.0, 2.0, 1.0);
        let positions: Vec<Vector<f32>> = scene.positions.iter().map(|x| vec(*x)).collect();
        let mut fluid = Fluid::new(
            positions,
            dp / 2.0,
            p.rest_density as f32,
            InteractionGroups::default(),
        );
        fluid.volumes.iter_mut().for_each(|v| *v = dp * dp * dp);
        fluid.velocities = scene.velocities.iter().map(|v| vec(*v)).collect();
        let c0 = 10.0 * scene.v_max_estimate(p) as f32;
        let mut visc = ArtificialViscosity::new(p.artificial_viscosity as f32, 0.0);
        visc.speed_of_sound = c0;
        if p.artificial_viscosity > 0.0 {
            fluid.nonpressure_forces.push(Box::new(visc));
        }
        let _ = world.add_fluid(fluid);
        let boundary: Vec<Vector<f32>> = scene.boundary.iter().map(|x| vec(*x)).collect();
        let _ = world.add_boundary(Boundary::new(boundary, InteractionGroups::default()));
        SalvaSim {
            world,
            dp,
            gravity: vec(p.gravity_vec()),
            dt_max: p.dt_max as f32,
            cfl: p.cfl as f32,
            t: 0.0,
            steps: 0,
            wall_s: 0.0,
        }
    }

    /// The time step of our CFL rule on salva3d's velocities.
    pub fn dt(&self) -> f32 {
        let v = self
            .world
            .fluids()
            .iter()
            .flat_map(|(_, f)| f.velocities.iter())
            .map(|v| v.norm())
            .fold(0.0f32, f32::max);
        if v > 0.0 {
            (self.cfl * self.dp / v).min(self.dt_max)
        } else {
            self.dt_max
        }
    }

    /// One step; returns its wall time (s).
    pub fn step(&mut self) -> f64 {
        let dt = self.dt();
        self.step_dt(dt)
    }

    /// One step of a given `dt` (s); returns its wall time (s).
    pub fn step_dt(&mut self, dt: f32) -> f64 {
        let t0 = Instant::now();
        self.world.step(dt, &self.gravity);
        let w = t0.elapsed().as_secs_f64();
        self.wall_s += w;
        self.t += dt as f64;
        self.steps += 1;
        w
    }

    /// Fluid positions.
    pub fn positions(&self) -> Vec<Vec3> {
        self.world
            .fluids()
            .iter()
            .flat_map(|(_, f)| f.positions.iter())
            .map(|p| Vec3::new(p.x, p.y, p.z))
            .collect()
    }

    /// Fluid velocities.
    pub fn velocities(&self) -> Vec<Vec3> {
        self.world
            .fluids()
            .iter()
            .flat_map(|(_, f)| f.velocities.iter())
            .map(|p| Vec3::new(p.x, p.y, p.z))
            .collect()
    }
}

/// Mean wall time of one salva3d step (ms) on `scene` over `steps` steps of `dt` after `warm`
/// warm-up steps, at the scene's DFSPH tolerance: the salva3d column of
/// `sph_bench scale --backend cpu --salva` (same scene, resolution and time step as ours).
pub fn step_time_ms(scene: &Scene, warm: usize, steps: usize, dt: f32) -> f64 {
    let mut s = SalvaSim::new(scene, scene.params.dfsph_max_density_error);
    for _ in 0..warm {
        let _ = s.step_dt(dt);
    }
    let w: f64 = (0..steps.max(1)).map(|_| s.step_dt(dt)).sum();
    1e3 * w / steps.max(1) as f64
}
