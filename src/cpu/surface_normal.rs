//! Stage `surface_normal`: Akinci 2013 surface normals nᵢ = h Σⱼ (m/ρⱼ)∇Wᵢⱼ.
//! Dispatched only when surface tension is on. Mirrors `shaders/surface_normal.wgsl`.
//! Reads the fluid set, `density`; writes `normal`.

use super::common::Ctx;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// The stage for `i < u.n` (fluid set only).
pub fn surface_normal(ctx: &Ctx<'_>, density: &[f32], normal: &mut [Vec4]) {
    let Ctx { n, m, h, k, .. } = *ctx;
    normal[..n].par_iter_mut().enumerate().for_each(|(i, out)| {
        let mut s = Vec3::ZERO;
        ctx.fluid_of(i, |j, d, r| s += k.grad(d, r) * (m / density[j]));
        *out = (s * h).extend(0.0);
    });
}
