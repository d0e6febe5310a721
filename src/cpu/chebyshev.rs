//! Stage `chebyshev`: Chebyshev semi-iterative acceleration of a DFSPH solve's relaxed Jacobi
//! iteration (Golub & Varga 1961; in the form Wang 2015 uses for position-based dynamics). The
//! solve's state x = (v, κ) and the walls' applied pressure are linear in κ, so the iterates of
//! all three can be combined: after Jacobi step k has produced x̂ from x_k,
//! x_{k+1} = ω_k x̂ + (1 − ω_k) x_{k−1} = x̂ + (ω_k − 1)(δ + Δ_k), with δ = x̂ − x_k and
//! Δ_k = x_k − x_{k−1}; the velocities stay those of the combined κ and wall pressures, so the
//! next predict measures the combined iterate. ω_k is [`crate::physics::chebyshev_omega`]; κ may
//! dip below 0 in a combined iterate, and the next predict's projection takes it back.
//!
//! `start` arms a solve (x = the warm-started state, Δ = 0); `particles` and `walls` run after
//! each iteration's `pressure_accel`. Mirrors `shaders/chebyshev.wgsl`. Reads and writes `vel`,
//! κ or κᵛ, `cheb_x` (x_k: v in xyz, κ in w), `cheb_d` (Δ_k), and for the walls `bpr` (this
//! iteration's change δ), `bapplied` and `bcheb` (their Δ_k).

use glam::Vec4;
use rayon::prelude::*;

/// The per-solve state of the acceleration.
#[derive(Debug, Clone, Default)]
pub struct State {
    /// x_k per particle: velocity in xyz, κ (or κᵛ) in w.
    pub x: Vec<Vec4>,
    /// Δ_k = x_k − x_{k−1} per particle.
    pub d: Vec<Vec4>,
    /// Δ_k of the walls' applied pressure, per boundary particle.
    pub bd: Vec<f32>,
}

/// Arms a solve for the `n` particles: x_0 = (v, κ), Δ_0 = 0.
pub fn start(n: usize, vel: &[Vec4], kappa: &[f32], st: &mut State) {
    st.x[..n]
        .par_iter_mut()
        .zip(st.d[..n].par_iter_mut())
        .enumerate()
        .for_each(|(i, (x, d))| {
            *x = vel[i].truncate().extend(kappa[i]);
            *d = Vec4::ZERO;
        });
    st.bd.fill(0.0);
}

/// Combines the particles' Jacobi iterate with the one before it, weight `omega`.
pub fn particles(omega: f32, n: usize, vel: &mut [Vec4], kappa: &mut [f32], st: &mut State) {
    vel[..n]
        .par_iter_mut()
        .zip(kappa[..n].par_iter_mut())
        .zip(st.x[..n].par_iter_mut())
        .zip(st.d[..n].par_iter_mut())
        .for_each(|(((v, k), x), d)| {
            let hat = v.truncate().extend(*k);
            let delta = hat - *x;
            let e = (delta + *d) * (omega - 1.0);
            let next = hat + e;
            *v = next.truncate().extend(v.w);
            *k = next.w;
            *x = next;
            *d = delta + e;
        });
}

/// Combines the walls' applied pressure the same way; `change` is this iteration's δ (what
/// `wall_pressure` left for `pressure_accel`).
pub fn walls(omega: f32, change: &[f32], applied: &mut [f32], bd: &mut [f32]) {
    applied
        .par_iter_mut()
        .zip(bd.par_iter_mut())
        .zip(change.par_iter())
        .for_each(|((a, d), &delta)| {
            let e = (delta + *d) * (omega - 1.0);
            *a += e;
            *d = delta + e;
        });
}
