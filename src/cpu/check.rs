//! Stage `check`: the NaN/Inf guard and the largest speed of the active particles, after the
//! step. Mirrors `shaders/check.wgsl`. Reads `pos`, `vel`; returns (all finite, v_max).

use glam::Vec4;
use rayon::prelude::*;

/// Whether every position and velocity of `..n` is finite, and the largest speed.
pub fn check(pos: &[Vec4], vel: &[Vec4], n: usize) -> (bool, f32) {
    let (finite, vmax) = pos[..n]
        .par_iter()
        .zip(&vel[..n])
        .map(|(x, v)| (x.is_finite() && v.is_finite(), v.truncate().length()))
        .reduce(|| (true, 0.0), |a, b| (a.0 && b.0, a.1.max(b.1)));
    (finite && vmax.is_finite(), vmax)
}
