//! Stage `surface_normal`: Akinci 2013 surface normals nᵢ = h Σⱼ (m/ρⱼ)∇Wᵢⱼ.
//! Dispatched only when surface tension is on. Mirrors `shaders/surface_normal.wgsl`.
//! Reads the fluid set, `density`; writes `normal`.

use super::common::{Set, neighbors};
use crate::kernel::CubicSpline;
use crate::uniforms::SimUniforms;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// The stage for `i < u.n`.
pub fn surface_normal(u: &SimUniforms, fluid: Set<'_>, density: &[f32], normal: &mut [Vec4]) {
    let g = u.grid();
    let n = u.n as usize;
    let (m, h) = (u.mass, u.h);
    let k = CubicSpline::new(h);
    normal[..n].par_iter_mut().enumerate().for_each(|(i, out)| {
        let x = fluid.pos[i].truncate();
        let mut s = Vec3::ZERO;
        neighbors(&g, h, fluid, x, |j, d, r| {
            s += k.grad(d, r) * (m / density[j])
        });
        *out = (s * h).extend(0.0);
    });
}
