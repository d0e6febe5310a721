//! The fluid's force and torque on each obstacle, measured from a frame.
//!
//! The force is the reaction to the pressure force that stage `pressure_accel` applies to the
//! fluid through the obstacle's boundary particles:
//! Fᵦ = Σ_{k∈b} Σᵢ mᵢ Ψₖ (pᵢ/ρᵢ² + p_k/ρ0²) ∇Wᵢₖ. The wall pressure p_k is extrapolated from
//! the fluid as stage `wall_pressure` does it, gravity term included (Adami et al. 2012), and
//! clamped at 0. The torque is Σ (x_k − c) × f_k about the obstacle's centre c (a box's centre,
//! a sphere's centre). Walls are free-slip, so there is no shear. A boundary particle belongs to
//! the first obstacle whose signed distance at it is ≤ 0; the domain's walls belong to none.
//!
//! It reads only the frame (positions, density, pressure), so it is the same on both backends.
//! It costs O(n) per call on the host, and runs only when asked for. It uses the cubic spline,
//! the kernel of DFSPH and WCSPH; the seed method's poly6/spiky pair is not matched.

use crate::backend::{Frame, Statics};
use crate::cpu::common::{Set, neighbors};
use crate::kernel::CubicSpline;
use crate::params::FluidParams;
use crate::scene::{Obstacle, v3};
use glam::{Vec3, Vec4};

/// Force (N) and torque (N·m) of the fluid on one obstacle, in the world frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Wrench {
    /// Force (N).
    pub force: Vec3,
    /// Torque about [`centre`] (N·m).
    pub torque: Vec3,
}

/// The point torques are taken about: a box's centre, a sphere's centre.
pub fn centre(o: &Obstacle) -> Vec3 {
    match o {
        Obstacle::Box { min, max, .. } => (v3(min) + v3(max)) * 0.5,
        Obstacle::Sphere { center, .. } => v3(center),
    }
}

/// The wrench on each of `statics.obstacles` (in their order) from the fluid state of `frame`.
pub fn wrenches(frame: &Frame, statics: &Statics, params: &FluidParams) -> Vec<Wrench> {
    let obstacles = &statics.obstacles;
    let mut out = vec![Wrench::default(); obstacles.len()];
    if obstacles.is_empty() || frame.n == 0 {
        return out;
    }
    let dp = params.particle_spacing as f32;
    let h = 2.0 * dp;
    let k = CubicSpline::new(h);
    let m = (params.rest_density * params.particle_spacing.powi(3)) as f32;
    let rho0 = params.rest_density as f32;
    let grav = params.gravity_vec();
    let n = frame.n;
    let pos: Vec<Vec3> = frame.pos[..n].iter().map(|p| p.truncate()).collect();
    let (order, start) = crate::cpu::cell_order(&statics.grid, &pos);
    let sorted: Vec<Vec4> = order.iter().map(|&i| frame.pos[i as usize]).collect();
    let fluid = Set {
        pos: &sorted,
        start: &start,
    };
    let centres: Vec<Vec3> = obstacles.iter().map(centre).collect();
    for b in &statics.boundary {
        let xk = b.truncate();
        let Some(owner) = obstacles.iter().position(|o| o.sdf(xk) <= 0.0) else {
            continue;
        };
        // the wall pressure at k, extrapolated from its fluid neighbours
        let (mut sw, mut sp, mut sr) = (0.0f32, 0.0f32, Vec3::ZERO);
        neighbors(&statics.grid, h, fluid, xk, |j, d, r| {
            let i = order[j] as usize;
            let w = k.w(r);
            sw += w;
            sp += frame.pressure[i] * w;
            sr += d * (frame.density[i] * w);
        });
        let prk = crate::cpu::wall_pressure::extrapolated(sw, sp, sr, grav) / (rho0 * rho0);
        let mut f = Vec3::ZERO;
        neighbors(&statics.grid, h, fluid, xk, |j, d, r| {
            let i = order[j] as usize;
            let rho = frame.density[i];
            // a frame taken before the first step has no density yet
            if rho > 0.0 {
                let pri = frame.pressure[i] / (rho * rho);
                // ∇Wᵢₖ at x_i − x_k = −d
                f += k.grad(-d, r) * (m * b.w * (pri + prk));
            }
        });
        let w = &mut out[owner];
        w.force += f;
        w.torque += (xk - centres[owner]).cross(f);
    }
    out
}
