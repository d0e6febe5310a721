//! Stage `density`: ρᵢ = Σⱼ m Wᵢⱼ + Σₖ Ψₖ Wᵢₖ, and the fluid neighbour count.
//! Cubic spline for dfsph/wcsph; poly6 with the optional capped scan for `seed`.
//! Mirrors `shaders/density.wgsl`. Reads fluid and boundary sets, `id`; writes `density`, `nbr`.

use super::common::{Set, neighbors, neighbors_capped};
use crate::kernel::{CubicSpline, SeedKernels};
use crate::uniforms::SimUniforms;
use rayon::prelude::*;

/// Computes density and neighbour counts for `i < u.n`.
pub fn density(
    u: &SimUniforms,
    fluid: Set<'_>,
    boundary: Set<'_>,
    id: &[u32],
    density: &mut [f32],
    nbr: &mut [u32],
) {
    let g = u.grid();
    let n = u.n as usize;
    let h = u.h;
    let m = u.mass;
    let seed = u.method == 2;
    let cubic = CubicSpline::new(h);
    let sk = SeedKernels::new(h);
    density[..n]
        .par_iter_mut()
        .zip(nbr[..n].par_iter_mut())
        .enumerate()
        .for_each(|(i, (rho, cnt))| {
            let x = fluid.pos[i].truncate();
            let mut s = 0.0f32;
            let mut c = 0u32;
            if seed {
                neighbors_capped(&g, h, fluid, x, id[i], u.step, u.seed_cap, |_, _, r| {
                    s += m * sk.poly6(r);
                    c += 1;
                });
                neighbors(&g, h, boundary, x, |k, _, r| {
                    s += boundary.pos[k].w * sk.poly6(r)
                });
            } else {
                neighbors(&g, h, fluid, x, |_, _, r| {
                    s += m * cubic.w(r);
                    c += 1;
                });
                neighbors(&g, h, boundary, x, |k, _, r| {
                    s += boundary.pos[k].w * cubic.w(r)
                });
            }
            *rho = s;
            *cnt = c;
        });
}
