//! Benchmarks, stress runs and pictures for `sph_bench` (issue 5): the run-time/error sweep
//! ([`pareto`]), the randomized stability suite ([`stress`]), side-view renders ([`render`]) and,
//! behind the `salva` cargo feature, the salva3d peer (module `salva`).
//!
//! Reads: scenes, the validation cases. Writes: CSV, markdown, PNG files and JSON lines.

pub mod pareto;
pub mod render;
#[cfg(feature = "salva")]
pub mod salva;
pub mod scale;
pub mod skip;
pub mod stress;

use glam::Vec3;

/// Errors of the benchmark helpers.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// Drawing a picture failed.
    #[error("plot: {0}")]
    Plot(String),
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// Path.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The solver failed.
    #[error(transparent)]
    Solver(#[from] sph_fluid::solver::SolverError),
    /// A scene could not be built.
    #[error(transparent)]
    Scene(#[from] sph_fluid::scene::SceneError),
}

/// Maps any displayable error (plotters' generic errors) into [`BenchError::Plot`].
pub(crate) fn plot_err<E: std::fmt::Display>(e: E) -> BenchError {
    BenchError::Plot(e.to_string())
}

/// A small deterministic random generator (SplitMix64): stress cases must be reproducible from
/// their seed on every machine, without depending on a crate's stream stability.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x5851_f42d_4c95_7f2d)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }
    /// Uniform integer in [lo, hi] (inclusive).
    pub fn int(&mut self, lo: i64, hi: i64) -> i64 {
        if hi <= lo {
            return lo;
        }
        lo + (self.next_u64() % (hi - lo + 1) as u64) as i64
    }
    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.f64() < p
    }
    /// A uniformly random unit vector.
    pub fn unit(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(
                self.range(-1.0, 1.0) as f32,
                self.range(-1.0, 1.0) as f32,
                self.range(-1.0, 1.0) as f32,
            );
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
}

/// Fluid neighbour counts (the particle itself included, like the solver's `nbr`) within the
/// support `h`, by a hash grid; used to define the dam-break front for peers that do not expose
/// neighbour counts.
pub fn neighbor_counts(pos: &[Vec3], h: f32) -> Vec<u32> {
    use std::collections::HashMap;
    let key = |p: Vec3| {
        (
            (p.x / h).floor() as i64,
            (p.y / h).floor() as i64,
            (p.z / h).floor() as i64,
        )
    };
    let mut cells: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
    for (i, p) in pos.iter().enumerate() {
        cells.entry(key(*p)).or_default().push(i);
    }
    let h2 = h * h;
    pos.iter()
        .map(|p| {
            let (cx, cy, cz) = key(*p);
            let mut c = 0;
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        if let Some(list) = cells.get(&(cx + dx, cy + dy, cz + dz)) {
                            c += list
                                .iter()
                                .filter(|&&j| (pos[j] - *p).length_squared() < h2)
                                .count() as u32;
                        }
                    }
                }
            }
            c
        })
        .collect()
}

/// The Martin & Moyce (1952) front position x (m) at simulated time `t` for a column of width
/// `a`, interpolated in their table; `None` outside the measured range.
pub fn martin_moyce_front(t: f64, a: f64) -> Option<f64> {
    let big_t = t * (2.0 * 9.81 / a).sqrt();
    sph_fluid::validate::interp(&sph_fluid::validate::dam_break::front_table(), big_t)
        .map(|z| z * a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_is_reproducible_and_in_range() {
        let (mut a, mut b) = (Rng::new(7), Rng::new(7));
        for _ in 0..1000 {
            let x = a.f64();
            assert_eq!(x, b.f64());
            assert!((0.0..1.0).contains(&x));
            let k = a.int(-3, 5);
            assert_eq!(k, b.int(-3, 5));
            assert!((-3..=5).contains(&k));
        }
        assert_ne!(Rng::new(1).next_u64(), Rng::new(2).next_u64());
    }

    #[test]
    fn neighbor_counts_on_a_lattice() {
        let mut pos = Vec::new();
        for z in 0..5 {
            for y in 0..5 {
                for x in 0..5 {
                    pos.push(Vec3::new(x as f32, y as f32, z as f32) * 0.1);
                }
            }
        }
        let c = neighbor_counts(&pos, 0.15);
        // the centre particle: itself + 6 face neighbours (diagonals are 0.141 < 0.15: +12)
        assert_eq!(c[62], 19);
        assert_eq!(c[0], 1 + 3 + 3);
    }
}
