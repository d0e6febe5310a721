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

use super::common::{Set, neighbors};
use crate::kernel::CubicSpline;
use crate::physics::JACOBI_OMEGA;
use crate::uniforms::SimUniforms;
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
pub fn pressure(
    u: &SimUniforms,
    fluid: Set<'_>,
    boundary: Set<'_>,
    vel: &[Vec4],
    density: &[f32],
    alpha: &[f32],
    out: Out<'_>,
) {
    let g = u.grid();
    let n = u.n as usize;
    let (m, h, dt, rho0) = (u.mass, u.h, u.dt, u.rho0);
    let k = CubicSpline::new(h);
    let dfsph = u.method == 0;
    out.kappa[..n]
        .par_iter_mut()
        .zip(out.pr[..n].par_iter_mut())
        .zip(out.err[..n].par_iter_mut())
        .enumerate()
        .for_each(|(i, ((kap, pr), err))| {
            let rho = density[i];
            if dfsph {
                let x = fluid.pos[i].truncate();
                let vi = vel[i].truncate();
                let mut drho = 0.0f32;
                neighbors(&g, h, fluid, x, |j, d, r| {
                    drho += m * (vi - vel[j].truncate()).dot(k.grad(d, r))
                });
                neighbors(&g, h, boundary, x, |j, d, r| {
                    drho += boundary.pos[j].w * vi.dot(k.grad(d, r))
                });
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
