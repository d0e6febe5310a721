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
        CubicSpline {
            h,
            sigma: 8.0 / (PI * h * h * h),
            inv_h: 1.0 / h,
        }
    }

    /// The normalisation σ = 8/(π h³) (the GPU receives it in `GpuParams`).
    pub fn sigma(&self) -> f32 {
        self.sigma
    }

    /// 1/h.
    pub fn inv_h(&self) -> f32 {
        self.inv_h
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
        if r <= 1.0e-9 * self.h || r > self.h {
            Vec3::ZERO
        } else {
            x * (self.dw(r) / r)
        }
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
        SeedKernels {
            h,
            poly6: 315.0 / (64.0 * PI * h6 * h3),
            spiky: 45.0 / (PI * h6),
            visc: 45.0 / (PI * h6),
        }
    }

    /// The constants (poly6, spiky, viscosity Laplacian) the GPU receives in `GpuParams`.
    pub fn constants(&self) -> [f32; 3] {
        [self.poly6, self.spiky, self.visc]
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
        if r > self.h {
            0.0
        } else {
            self.visc * (self.h - r)
        }
    }
}

/// Akinci et al. 2013's cohesion spline C(r) with support `h`.
#[derive(Debug, Clone, Copy)]
pub struct Cohesion {
    /// Support radius.
    pub h: f32,
    /// 32/(π h⁹).
    pub c: f32,
    /// The offset h⁶/64 of the inner branch.
    pub offset: f32,
}

impl Cohesion {
    /// The spline with support radius `h`.
    pub fn new(h: f32) -> Self {
        Cohesion {
            h,
            c: 32.0 / (PI * h.powi(9)),
            offset: h.powi(6) / 64.0,
        }
    }

    /// C(r): c (h − r)³ r³ outside h/2, c (2 (h − r)³ r³ − h⁶/64) inside; 0 at r = 0 and beyond h.
    #[inline]
    pub fn c(&self, r: f32) -> f32 {
        let h = self.h;
        if r > h || r <= 0.0 {
            return 0.0;
        }
        let t = (h - r) * (h - r) * (h - r) * r * r * r;
        if 2.0 * r > h {
            self.c * t
        } else {
            self.c * (2.0 * t - self.offset)
        }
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

    #[test]
    fn kernels_are_non_negative_compact_and_antisymmetric() {
        let h = 0.02;
        let k = CubicSpline::new(h);
        let s = SeedKernels::new(h);
        for i in 0..=200 {
            let r = h * 1.2 * i as f32 / 200.0;
            assert!(k.w(r) >= 0.0 && s.poly6(r) >= 0.0 && s.visc_laplacian(r) >= 0.0);
            if r > h {
                assert_eq!(k.w(r), 0.0);
                assert_eq!(s.poly6(r), 0.0);
                assert_eq!(k.dw(r), 0.0);
            }
        }
        // continuity at q = 1/2 and monotone decrease
        let half = 0.5 * h;
        assert!((k.w(half - 1e-7) - k.w(half + 1e-7)).abs() < 1e-2 * k.w(half));
        let x = Vec3::new(0.3, -0.2, 0.5) * h;
        let r = x.length();
        assert_eq!(k.grad(x, r), -k.grad(-x, r));
        assert_eq!(s.spiky_grad(x, r), -s.spiky_grad(-x, r));
        // the gradient points from the neighbour to the particle's side: W falls with distance
        assert!(k.grad(x, r).dot(x) < 0.0);
        // numerical derivative matches dW/dr
        for q in [0.1f32, 0.3, 0.45, 0.6, 0.9] {
            let r = q * h;
            let e = 1e-6;
            let num = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
            assert!(
                (num - k.dw(r)).abs() < 1e-3 * k.dw(r).abs().max(1.0),
                "q {q}: {num} vs {}",
                k.dw(r)
            );
        }
    }
}
