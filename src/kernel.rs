//! SPH smoothing kernels: the cubic spline (default) and the seed's Müller 2003 kernels.
//!
//! All kernels have compact support `h` (= 2 dp). Single precision, to mirror the WGSL in
//! `shaders/common.wgsl`. Reads and writes nothing but its arguments.

use glam::Vec3;
use std::f32::consts::PI;

/// The cubic spline kernel with support `h` (PHYSICS.md, "Discretisation").
#[derive(Debug, Clone, Copy)]
pub struct CubicSpline {
    /// Support radius.
    pub h: f32,
    sigma: f32,
    inv_h: f32,
}

impl CubicSpline {
    /// A kernel with support radius `h`.
    pub fn new(h: f32) -> Self {
        CubicSpline { h, sigma: 8.0 / (PI * h * h * h), inv_h: 1.0 / h }
    }

    /// W(r).
    #[inline]
    pub fn w(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        if q <= 0.5 {
            self.sigma * (6.0 * q * q * q - 6.0 * q * q + 1.0)
        } else if q <= 1.0 {
            let t = 1.0 - q;
            2.0 * self.sigma * t * t * t
        } else {
            0.0
        }
    }

    /// dW/dr at r.
    #[inline]
    pub fn dw(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        if q <= 0.5 {
            self.sigma * self.inv_h * (18.0 * q * q - 12.0 * q)
        } else if q <= 1.0 {
            let t = 1.0 - q;
            -6.0 * self.sigma * self.inv_h * t * t
        } else {
            0.0
        }
    }

    /// ∇W at the separation `x = x_i - x_j` with |x| = r (zero at r = 0).
    #[inline]
    pub fn grad(&self, x: Vec3, r: f32) -> Vec3 {
        if r <= 1.0e-9 * self.h || r > self.h { Vec3::ZERO } else { x * (self.dw(r) / r) }
    }
}

/// The seed's kernels (Müller et al. 2003), support `h`. Used only by `solver = seed`.
#[derive(Debug, Clone, Copy)]
pub struct SeedKernels {
    /// Support radius.
    pub h: f32,
    poly6: f32,
    spiky: f32,
    visc: f32,
}

impl SeedKernels {
    /// Kernels with support radius `h`.
    pub fn new(h: f32) -> Self {
        let h3 = h * h * h;
        let h6 = h3 * h3;
        SeedKernels { h, poly6: 315.0 / (64.0 * PI * h6 * h3), spiky: 45.0 / (PI * h6), visc: 45.0 / (PI * h6) }
    }

    /// Poly6 density kernel `315/(64π h⁹)(h² − r²)³`.
    #[inline]
    pub fn poly6(&self, r: f32) -> f32 {
        if r > self.h {
            return 0.0;
        }
        let d = self.h * self.h - r * r;
        self.poly6 * d * d * d
    }

    /// Spiky gradient `−45/(π h⁶)(h − r)² r̂` at separation `x = x_i - x_j`.
    #[inline]
    pub fn spiky_grad(&self, x: Vec3, r: f32) -> Vec3 {
        if r <= 1.0e-9 * self.h || r > self.h {
            return Vec3::ZERO;
        }
        let d = self.h - r;
        x * (-self.spiky * d * d / r)
    }

    /// Viscosity Laplacian `45/(π h⁶)(h − r)`.
    #[inline]
    pub fn visc_laplacian(&self, r: f32) -> f32 {
        if r > self.h { 0.0 } else { self.visc * (self.h - r) }
    }
}

/// Σ W(|x_k|)·dp³ over an infinite cubic lattice of spacing `dp` (the discrete partition of unity);
/// `1/(that/dp³)` is the boundary volume of a particle whose neighbourhood is a full lattice.
pub fn lattice_sum(dp: f32, w: impl Fn(f32) -> f32, h: f32) -> f64 {
    let n = (h / dp).ceil() as i32 + 1;
    let mut s = 0.0f64;
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                let r = dp * ((i * i + j * j + k * k) as f32).sqrt();
                s += w(r) as f64;
            }
        }
    }
    s * (dp as f64).powi(3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_partition_of_unity_and_gradient() {
        let dp = 0.01;
        let k = CubicSpline::new(2.0 * dp);
        let s = lattice_sum(dp, |r| k.w(r), k.h);
        assert!((s - 1.0).abs() < 1e-3, "lattice sum {s}");
        // sum of gradients vanishes by symmetry
        let mut g = Vec3::ZERO;
        for i in -3..=3 {
            for j in -3..=3 {
                for l in -3..=3 {
                    let x = Vec3::new(i as f32, j as f32, l as f32) * dp;
                    g += k.grad(x, x.length()) * dp * dp * dp;
                }
            }
        }
        assert!(g.length() < 1e-4, "{g}");
    }
}
