//! Stage `pressure`: the pressure variable of each method.
//! - dfsph: one Jacobi iteration of the density solve (predict part): ρ*ᵢ = ρᵢ + dt Σⱼ m (vᵢ − vⱼ)·∇Wᵢⱼ
//!   \+ dt Σₖ Ψₖ vᵢ·∇Wᵢₖ; κ increment ω(ρ* − ρ0)/dt²·αᵢ (relaxed Jacobi, ω = [`JACOBI_OMEGA`]),
//!   projected so the accumulated κ stays ≥ 0 (it may decrease, so a warm start cannot ratchet);
//!   `pr` = applied increment / ρᵢ; `err` = the complementarity residual |ρ* − ρ0|/ρ0 where κ > 0
//!   and max(ρ* − ρ0, 0)/ρ0 where κ = 0 (a warm start that over-pushes must be taken back).
//! - wcsph: Tait p = B((ρ/ρ0)^γ − 1) with ρ < ρ0 treated as ρ0 (p ≥ 0); `pr` = p/ρ²; `err` =
//!   max(ρ − ρ0, 0)/ρ0.
//!
//! Mirrors `shaders/pressure.wgsl`. Reads sets, `vel`, `density`, `alpha`; writes `kappa`, `pr`,
//! `err`.

use super::common::Ctx;
use crate::physics::JACOBI_OMEGA;
use glam::Vec4;
use rayon::prelude::*;

/// Outputs of the stage.
pub struct Out<'a> {
    /// Accumulated κ (dfsph, in/out).
    pub kappa: &'a mut [f32],
    /// p/ρ² (wcsph) or applied κ increment / ρ (dfsph).
    pub pr: &'a mut [f32],
    /// Per-particle density error.
    pub err: &'a mut [f32],
}

/// The stage for `i < u.n`.
pub fn pressure(ctx: &Ctx<'_>, vel: &[Vec4], density: &[f32], alpha: &[f32], out: Out<'_>) {
    let Ctx { u, n, .. } = *ctx;
    let (dt, rho0) = (u.dt, u.rho0);
    let dfsph = u.method == 0;
    out.kappa[..n]
        .par_iter_mut()
        .zip(out.pr[..n].par_iter_mut())
        .zip(out.err[..n].par_iter_mut())
        .enumerate()
        .for_each(|(i, ((kap, pr), err))| {
            let rho = density[i];
            if dfsph {
                let (drho, _) = ctx.velocity_divergence(vel, i);
                let rho_star = rho + dt * drho;
                let old = *kap;
                let new = (old + JACOBI_OMEGA * (rho_star - rho0) * alpha[i] / (dt * dt)).max(0.0);
                *kap = new;
                *pr = (new - old) / rho;
                // complementarity residual: compression anywhere, expansion where pressure acts
                *err = if old > 0.0 {
                    (rho_star - rho0).abs()
                } else {
                    (rho_star - rho0).max(0.0)
                } / rho0;
            } else {
                let p = crate::physics::tait(u, rho);
                *pr = p / (rho * rho);
                *err = (rho - rho0).max(0.0) / rho0;
            }
        });
}
