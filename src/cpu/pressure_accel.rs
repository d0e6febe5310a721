//! Stage `pressure_accel`: applies a pressure field to the velocities,
//! aᵢ = −Σⱼ m (prᵢ + prⱼ)∇Wᵢⱼ − Σₖ Ψₖ (prᵢ + pr_k)∇Wᵢₖ, vᵢ += dt aᵢ, with pr = p/ρ² (WCSPH) or κ/ρ
//! (DFSPH, where this is the Jacobi update `v −= dt Σ m (κᵢ/ρᵢ + κⱼ/ρⱼ)∇W`), and pr_k the wall
//! pressure of `wall_pressure`.
//! Mirrors `shaders/pressure_accel.wgsl`. Reads sets, `pr`, `bpr`; writes `vel`, `amag` (|a|).

use super::common::Ctx;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// The stage for `i < u.n`.
pub fn pressure_accel(ctx: &Ctx<'_>, pr: &[f32], bpr: &[f32], vel: &mut [Vec4], amag: &mut [f32]) {
    let Ctx { u, n, m, k, .. } = *ctx;
    let dt = u.dt;
    vel[..n]
        .par_iter_mut()
        .zip(amag[..n].par_iter_mut())
        .enumerate()
        .for_each(|(i, (v, am))| {
            let pi = pr[i];
            let mut a = Vec3::ZERO;
            ctx.fluid_of(i, |j, d, r| a -= k.grad(d, r) * (m * (pi + pr[j])));
            ctx.walls_of(i, |j, d, r| {
                a -= k.grad(d, r) * (ctx.boundary.pos[j].w * (pi + bpr[j]))
            });
            *v += (a * dt).extend(0.0);
            *am = a.length();
        });
}
