//! Stage `seed_forces`: the 2016 seed's forces, done right. p = k·max(ρ − ρ0, 0);
//! aᵢ = −(1/ρᵢ) Σⱼ m (pᵢ + pⱼ)/(2ρⱼ) ∇W_spiky + ν Σⱼ m (vⱼ − vᵢ)/ρⱼ ∇²W_visc, with walls mirroring
//! pᵢ (−Σₖ Ψₖ pᵢ/ρᵢ² ∇W_spiky), over the same (optionally capped) neighbour set as `density`.
//! Mirrors `shaders/seed_forces.wgsl`. Reads sets, `id`, `vel`, `density`; writes `accel`.

use super::common::{Ctx, neighbors_capped};
use crate::kernel::SeedKernels;
use crate::physics::seed_pressure;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// The stage for `i < u.n`.
pub fn seed_forces(ctx: &Ctx<'_>, id: &[u32], vel: &[Vec4], density: &[f32], accel: &mut [Vec4]) {
    let Ctx { u, g, n, m, h, .. } = *ctx;
    let sk = SeedKernels::new(h);
    let nu = u.viscosity;
    accel[..n].par_iter_mut().enumerate().for_each(|(i, acc)| {
        let x = ctx.x(i);
        let vi = vel[i].truncate();
        let rho_i = density[i];
        let p_i = seed_pressure(u, rho_i);
        let mut ap = Vec3::ZERO;
        let mut av = Vec3::ZERO;
        neighbors_capped(&g, h, ctx.fluid, x, id[i], u.step, u.seed_cap, |j, d, r| {
            if j == i {
                return;
            }
            let rho_j = density[j];
            let p_j = seed_pressure(u, rho_j);
            ap -= sk.spiky_grad(d, r) * (m * (p_i + p_j) / (2.0 * rho_j));
            av += (vel[j].truncate() - vi) * (m / rho_j * sk.visc_laplacian(r));
        });
        let mut a = ap / rho_i + av * nu;
        ctx.walls_of(i, |k, d, r| {
            a -= sk.spiky_grad(d, r) * (ctx.boundary.pos[k].w * p_i / (rho_i * rho_i));
        });
        *acc = a.extend(0.0);
    });
}
