//! Stage `dfsph_alpha`: the DFSPH factor αᵢ = ρᵢ / ((A + bB)·(A + B) + Σⱼ |m∇Wᵢⱼ|²) with
//! A = Σⱼ m∇Wᵢⱼ, B = Σₖ Ψₖ∇Wᵢₖ and b = 2: the extrapolated wall pressure (`wall_pressure`) follows
//! pᵢ, so a wall acts on the diagonal like mirrored fluid; the denominator is held at least
//! [`ALPHA_FLOOR`](crate::physics::ALPHA_FLOOR) (a particle with almost no fluid around it).
//! Mirrors `shaders/dfsph_alpha.wgsl`. Reads fluid and boundary sets, `density`; writes `alpha`.

use super::common::Ctx;
use glam::Vec3;
use rayon::prelude::*;

/// Computes α for `i < u.n`.
pub fn dfsph_alpha(ctx: &Ctx<'_>, density: &[f32], alpha: &mut [f32]) {
    let Ctx { n, m, h, k, .. } = *ctx;
    let floor = crate::physics::alpha_floor(m, h);
    alpha[..n].par_iter_mut().enumerate().for_each(|(i, a)| {
        let mut fluid_grad = Vec3::ZERO;
        let mut sum_sq = 0.0f32;
        ctx.fluid_of(i, |_, d, r| {
            let gw = k.grad(d, r) * m;
            fluid_grad += gw;
            sum_sq += gw.length_squared();
        });
        let mut wall_grad = Vec3::ZERO;
        ctx.walls_of(i, |j, d, r| {
            wall_grad += k.grad(d, r) * ctx.boundary.pos[j].w
        });
        let den = (fluid_grad + wall_grad * 2.0).dot(fluid_grad + wall_grad) + sum_sq;
        *a = density[i] / den.max(floor);
    });
}
