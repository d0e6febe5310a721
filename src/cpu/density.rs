//! Stage `density`: ρᵢ = Σⱼ m Wᵢⱼ + Σₖ Ψₖ Wᵢₖ, and the fluid neighbour count.
//! Cubic spline for dfsph/wcsph; poly6 with the optional capped scan for `seed`.
//! Mirrors `shaders/density.wgsl`. Reads fluid and boundary sets, `id`; writes `density`, `nbr`.

use super::common::{Ctx, neighbors_capped};
use crate::kernel::SeedKernels;
use rayon::prelude::*;

/// Computes density and neighbour counts for `i < u.n`.
pub fn density(ctx: &Ctx<'_>, id: &[u32], density: &mut [f32], nbr: &mut [u32]) {
    let Ctx { u, g, n, m, h, .. } = *ctx;
    let bpos = ctx.boundary.pos;
    let seed = u.method == 2;
    let cubic = ctx.k;
    let sk = SeedKernels::new(h);
    density[..n]
        .par_iter_mut()
        .zip(nbr[..n].par_iter_mut())
        .enumerate()
        .for_each(|(i, (rho, cnt))| {
            let x = ctx.x(i);
            let mut s = 0.0f32;
            let mut c = 0u32;
            if seed {
                neighbors_capped(&g, h, ctx.fluid, x, id[i], u.step, u.seed_cap, |_, _, r| {
                    s += m * sk.poly6(r);
                    c += 1;
                });
                ctx.walls_of(i, |k, _, r| s += bpos[k].w * sk.poly6(r));
            } else {
                ctx.fluid_of(i, |_, _, r| {
                    s += m * cubic.w(r);
                    c += 1;
                });
                ctx.walls_of(i, |k, _, r| s += bpos[k].w * cubic.w(r));
            }
            *rho = s;
            *cnt = c;
        });
}
