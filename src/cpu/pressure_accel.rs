//! Stage `pressure_accel`: applies a pressure field to the velocities,
//! aᵢ = −Σⱼ m (prᵢ + prⱼ)∇Wᵢⱼ − Σₖ Ψₖ (prᵢ + pr_k)∇Wᵢₖ, vᵢ += dt aᵢ, with pr = p/ρ² (WCSPH) or κ/ρ
//! (DFSPH, where this is the Jacobi update `v −= dt Σ m (κᵢ/ρᵢ + κⱼ/ρⱼ)∇W`), and pr_k the wall
//! pressure of `wall_pressure`.
//! Mirrors `shaders/pressure_accel.wgsl`. Reads sets, `pr`, `bpr`; writes `vel`, `amag` (|a|).

use super::common::{Set, neighbors};
use crate::kernel::CubicSpline;
use crate::uniforms::SimUniforms;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// The stage for `i < u.n`.
pub fn pressure_accel(
    u: &SimUniforms,
    fluid: Set<'_>,
    boundary: Set<'_>,
    pr: &[f32],
    bpr: &[f32],
    vel: &mut [Vec4],
    amag: &mut [f32],
) {
    let g = u.grid();
    let n = u.n as usize;
    let (m, h, dt) = (u.mass, u.h, u.dt);
    let k = CubicSpline::new(h);
    vel[..n]
        .par_iter_mut()
        .zip(amag[..n].par_iter_mut())
        .enumerate()
        .for_each(|(i, (v, am))| {
            let x = fluid.pos[i].truncate();
            let pi = pr[i];
            let mut a = Vec3::ZERO;
            neighbors(&g, h, fluid, x, |j, d, r| {
                a -= k.grad(d, r) * (m * (pi + pr[j]))
            });
            neighbors(&g, h, boundary, x, |j, d, r| {
                a -= k.grad(d, r) * (boundary.pos[j].w * (pi + bpr[j]))
            });
            *v += (a * dt).extend(0.0);
            *am = a.length();
        });
}
