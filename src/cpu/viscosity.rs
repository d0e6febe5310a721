//! Stage `viscosity`: laminar viscosity (Morris 1997) and XSPH smoothing, as an acceleration,
//! aᵢ = 2(d+2)ν Σⱼ (m/ρⱼ)(vᵢⱼ·xᵢⱼ)/(|xᵢⱼ|² + 0.01h²)∇Wᵢⱼ + (ε/dt) Σⱼ (m/ρⱼ)(vⱼ − vᵢ)Wᵢⱼ.
//! Plus the same laminar term against the wall samples k of the domain's no-slip faces
//! ([`no_slip_wall`]), at rest, with volume Ψ_k/ρ0; the other walls and obstacles are
//! free-slip. Dispatched only when ν > 0 or ε > 0.
//! Mirrors `shaders/viscosity.wgsl`. Reads the fluid set, `vel`, `density` (and with no-slip
//! faces the boundary set); writes `accel`.

use super::common::Ctx;
use crate::physics::{c_visc, no_slip_wall, visc_eta2};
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
        if u.no_slip != 0 {
            ctx.walls_of(i, |b, d, r| {
                let q = ctx.boundary.pos[b];
                if no_slip_wall(u, q.truncate()) {
                    a += k.grad(d, r) * (c_visc * (q.w / u.rho0) * vi.dot(d) / (r * r + eta2));
                }
            });
        }
        *acc = a.extend(0.0);
    });
}
