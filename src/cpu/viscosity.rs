//! Stage `viscosity`: laminar viscosity (Morris 1997) and XSPH smoothing, as an acceleration,
//! aᵢ = 2(d+2)ν Σⱼ (m/ρⱼ)(vᵢⱼ·xᵢⱼ)/(|xᵢⱼ|² + 0.01h²)∇Wᵢⱼ + (ε/dt) Σⱼ (m/ρⱼ)(vⱼ − vᵢ)Wᵢⱼ.
//! Fluid–fluid only (walls are free-slip). Dispatched only when ν > 0 or ε > 0.
//! Mirrors `shaders/viscosity.wgsl`. Reads the fluid set, `vel`, `density`; writes `accel`.

use super::common::Ctx;
use crate::physics::{c_visc, visc_eta2};
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// The stage for `i < u.n` (overwrites `accel`; fluid set only).
pub fn viscosity(ctx: &Ctx<'_>, vel: &[Vec4], density: &[f32], accel: &mut [Vec4]) {
    let Ctx { u, n, m, h, k, .. } = *ctx;
    let dt = u.dt;
    let c_visc = c_visc(u.viscosity);
    let c_xsph = u.xsph / dt;
    let eta2 = visc_eta2(h);
    accel[..n].par_iter_mut().enumerate().for_each(|(i, acc)| {
        let vi = vel[i].truncate();
        let mut a = Vec3::ZERO;
        ctx.fluid_of(i, |j, d, r| {
            let vj = vel[j].truncate();
            let vol = m / density[j];
            let vij = vi - vj;
            a += k.grad(d, r) * (c_visc * vol * vij.dot(d) / (r * r + eta2));
            a += (vj - vi) * (c_xsph * vol * k.w(r));
        });
        *acc = a.extend(0.0);
    });
}
