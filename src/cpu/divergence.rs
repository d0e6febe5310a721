//! Stage `divergence`: one Jacobi iteration of the DFSPH divergence solve (predict part).
//! Dρᵢ/Dt = Σⱼ m (vᵢ − vⱼ)·∇Wᵢⱼ + Σₖ Ψₖ vᵢ·∇Wᵢₖ (static walls); κᵛ increment = ω(Dρ/Dt)·αᵢ/dt,
//! projected so the accumulated κᵛ stays ≥ 0 (compression only); `pr` = applied increment / ρᵢ for
//! `pressure_accel`. Particles with fewer than [`MIN_DIVERGENCE_NEIGHBORS`] neighbours, fluid and
//! wall together (the free surface away from walls), get no divergence correction; wall neighbours
//! count, so a thin film is stopped at a wall instead of sinking into it.
//! Mirrors `shaders/divergence.wgsl`. Reads sets, `vel`, `density`, `alpha`, `nbr`; writes
//! `kappa_v`, `pr`, `err` (the complementarity residual: |Dρ/Dt| where κᵛ > 0, else
//! max(Dρ/Dt, 0), times dt/ρ0).

use super::common::{Set, neighbors};
use crate::kernel::CubicSpline;
use crate::physics::{JACOBI_OMEGA, MIN_DIVERGENCE_NEIGHBORS};
use crate::uniforms::SimUniforms;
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
#[allow(clippy::too_many_arguments)]
pub fn divergence(
    u: &SimUniforms,
    fluid: Set<'_>,
    boundary: Set<'_>,
    vel: &[Vec4],
    density: &[f32],
    alpha: &[f32],
    nbr: &[u32],
    out: Out<'_>,
) {
    let g = u.grid();
    let n = u.n as usize;
    let (m, h, dt) = (u.mass, u.h, u.dt);
    let k = CubicSpline::new(h);
    let inv_rho0 = 1.0 / u.rho0;
    out.kappa_v[..n]
        .par_iter_mut()
        .zip(out.pr[..n].par_iter_mut())
        .zip(out.err[..n].par_iter_mut())
        .enumerate()
        .for_each(|(i, ((kv, pr), err))| {
            let x = fluid.pos[i].truncate();
            let vi = vel[i].truncate();
            let mut drho = 0.0f32;
            neighbors(&g, h, fluid, x, |j, d, r| {
                drho += m * (vi - vel[j].truncate()).dot(k.grad(d, r))
            });
            let mut walls = 0u32;
            neighbors(&g, h, boundary, x, |j, d, r| {
                drho += boundary.pos[j].w * vi.dot(k.grad(d, r));
                walls += 1;
            });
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
