//! Stage `surface_tension`: Akinci 2013 cohesion and curvature,
//! aᵢ += Σⱼ Kᵢⱼ (−γ m C(r) x̂ᵢⱼ − γ (nᵢ − nⱼ)), Kᵢⱼ = 2ρ0/(ρᵢ + ρⱼ).
//! Dispatched only when γ > 0. Mirrors `shaders/surface_tension.wgsl`.
//! Reads the fluid set, `density`, `normal`; writes `accel` (adds when the viscosity pass ran).

use super::common::Ctx;
use crate::kernel::Cohesion;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// The stage for `i < u.n` (fluid set only).
pub fn surface_tension(
    ctx: &Ctx<'_>,
    density: &[f32],
    normal: &[Vec4],
    accel: &mut [Vec4],
    add: bool,
) {
    let Ctx { u, n, m, h, .. } = *ctx;
    let gamma = u.surface_tension;
    let coh_k = Cohesion::new(h);
    accel[..n].par_iter_mut().enumerate().for_each(|(i, acc)| {
        let ni = normal[i].truncate();
        let mut a = Vec3::ZERO;
        ctx.fluid_of(i, |j, d, r| {
            if j == i || r <= 0.0 {
                return;
            }
            let kij = 2.0 * u.rho0 / (density[i] + density[j]);
            let coh = d * (-gamma * m * coh_k.c(r) / r);
            let curv = (ni - normal[j].truncate()) * -gamma;
            a += (coh + curv) * kij;
        });
        *acc = if add {
            *acc + a.extend(0.0)
        } else {
            a.extend(0.0)
        };
    });
}
