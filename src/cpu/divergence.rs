//! Stage `divergence`: one Jacobi iteration of the DFSPH divergence solve (predict part).
//! Dρᵢ/Dt = Σⱼ m (vᵢ − vⱼ)·∇Wᵢⱼ + Σₖ Ψₖ vᵢ·∇Wᵢₖ (static walls); κᵛ increment = ω(Dρ/Dt)·αᵢ/dt,
//! projected so the accumulated κᵛ stays ≥ 0 (compression only); `pr` = applied increment / ρᵢ for
//! `pressure_accel`. Particles with fewer than [`MIN_DIVERGENCE_NEIGHBORS`] neighbours, fluid and
//! wall together (the free surface away from walls), get no divergence correction; wall neighbours
//! count, so a thin film is stopped at a wall instead of sinking into it.
//! Mirrors `shaders/divergence.wgsl`. Reads sets, `vel`, `density`, `alpha`, `nbr`; writes
//! `kappa_v`, `pr`, `err` (the complementarity residual: |Dρ/Dt| where κᵛ > 0, else
//! max(Dρ/Dt, 0), times dt/ρ0).

use super::common::Ctx;
use crate::physics::{JACOBI_OMEGA, MIN_DIVERGENCE_NEIGHBORS};
use glam::Vec4;
use rayon::prelude::*;

/// Outputs of the stage.
pub struct Out<'a> {
    /// Accumulated κᵛ (in/out).
    pub kappa_v: &'a mut [f32],
    /// Applied increment over ρ.
    pub pr: &'a mut [f32],
    /// Per-particle error.
    pub err: &'a mut [f32],
}

/// One divergence iteration for `i < u.n`.
pub fn divergence(
    ctx: &Ctx<'_>,
    vel: &[Vec4],
    density: &[f32],
    alpha: &[f32],
    nbr: &[u32],
    out: Out<'_>,
) {
    let Ctx { u, n, .. } = *ctx;
    let dt = u.dt;
    let inv_rho0 = 1.0 / u.rho0;
    out.kappa_v[..n]
        .par_iter_mut()
        .zip(out.pr[..n].par_iter_mut())
        .zip(out.err[..n].par_iter_mut())
        .enumerate()
        .for_each(|(i, ((kv, pr), err))| {
            let (mut drho, walls) = ctx.velocity_divergence(vel, i);
            if nbr[i] + walls < MIN_DIVERGENCE_NEIGHBORS {
                drho = 0.0;
            }
            let old = *kv;
            let new = (old + JACOBI_OMEGA * drho * alpha[i] / dt).max(0.0);
            *kv = new;
            *pr = (new - old) / density[i];
            *err = if old > 0.0 { drho.abs() } else { drho.max(0.0) } * dt * inv_rho0;
        });
}
