//! Stage `wall_pressure`: the pressure of the boundary particles, extrapolated from the fluid
//! (Adami et al. 2012, as used for implicit SPH by Band et al. 2018):
//! p_k = (Σ_f p_f W_kf + g·Σ_f ρ_f (x_k − x_f) W_kf) / Σ_f W_kf, clamped at 0, for static walls.
//! The wall then continues the fluid's pressure field, gradient included, so resting water is
//! supported at walls and in corners as in the bulk. `pressure_accel` uses it in the symmetric
//! form Σₖ Ψₖ (prᵢ + pr_k)∇Wᵢₖ. It always extrapolates a solve's *total* pressure and clamps
//! at 0 (a wall never pulls); the DFSPH Jacobi iterations apply only its change since the last
//! application (measured: extrapolating the unclamped increments instead let walls pull and
//! pumped a resting column from v_rms 0.01 to 0.1 m/s in 2 s). The gravity term belongs to the
//! hydrostatic pressure only (density solve, WCSPH), not to the divergence solve.
//! Mirrors `shaders/wall_pressure.wgsl`. Reads the fluid set, `prt` (total p/ρ²), `density`;
//! writes `bpr` (p_k/ρ0²) for every boundary particle.

use super::common::Ctx;
use glam::Vec3;
use rayon::prelude::*;

/// The stage for every boundary particle.
pub fn wall_pressure(ctx: &Ctx<'_>, prt: &[f32], density: &[f32], gravity: bool, bpr: &mut [f32]) {
    let Ctx { u, k, .. } = *ctx;
    let grav = if gravity { u.gravity() } else { Vec3::ZERO };
    let inv_rho0_2 = 1.0 / (u.rho0 * u.rho0);
    let nb = u.n_boundary as usize;
    bpr[..nb].par_iter_mut().enumerate().for_each(|(b, out)| {
        let (mut sw, mut sp, mut sr) = (0.0f32, 0.0f32, Vec3::ZERO);
        ctx.fluid_of_wall(b, |f, d, r| {
            let w = k.w(r);
            let rho = density[f];
            sw += w;
            sp += prt[f] * rho * rho * w;
            sr += d * (rho * w);
        });
        *out = extrapolated(sw, sp, sr, grav) * inv_rho0_2;
    });
}

/// A wall particle's pressure (Pa) from the sums over its fluid neighbours f: `sw` = Σ W,
/// `sp` = Σ p_f W and `sr` = Σ ρ_f (x_k − x_f) W, with gravity `grav` (zero for none): the
/// formula above, clamped at 0; 0 without neighbours. Also used by `bodies` on a frame.
pub fn extrapolated(sw: f32, sp: f32, sr: Vec3, grav: Vec3) -> f32 {
    if sw > 0.0 {
        ((sp + grav.dot(sr)) / sw).max(0.0)
    } else {
        0.0
    }
}
