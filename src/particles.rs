//! Particle storage: structure-of-arrays with a fixed capacity and an active count.
//!
//! Positions and velocities are `vec4`s (w unused) so the same bytes go to the GPU. Only
//! `emit` and `sink` change the active count; buffers are sized once from the capacity.
//! The arrays here are the persistent state: everything a step needs to resume (the DFSPH warm
//! start `kappa`, `kappa_v` included). Transient per-step fields live in the backends.

use glam::{Vec3, Vec4};

/// Persistent per-particle state, kept in cell-sorted order by the `reorder` stage.
#[derive(Debug, Clone, PartialEq)]
pub struct Particles {
    /// Capacity (all arrays have this length).
    pub capacity: usize,
    /// Active particles: indices `0..n`.
    pub n: usize,
    /// Positions (m), w = 0.
    pub pos: Vec<Vec4>,
    /// Velocities (m/s), w = 0.
    pub vel: Vec<Vec4>,
    /// Stable particle ids (assigned at creation, carried through sorting).
    pub id: Vec<u32>,
    /// DFSPH density-solve pressure variable κ = p/ρ (m²/s²), the warm start of the next step.
    pub kappa: Vec<f32>,
    /// DFSPH divergence-solve κᵛ, the warm start of the next step.
    pub kappa_v: Vec<f32>,
    /// Next id to hand out.
    pub next_id: u32,
}

impl Particles {
    /// Allocates `capacity` slots and activates the given particles.
    pub fn new(capacity: usize, positions: &[Vec3], velocities: &[Vec3]) -> Particles {
        let mut p = Particles {
            capacity,
            n: 0,
            pos: vec![Vec4::ZERO; capacity],
            vel: vec![Vec4::ZERO; capacity],
            id: vec![0; capacity],
            kappa: vec![0.0; capacity],
            kappa_v: vec![0.0; capacity],
            next_id: 0,
        };
        for (x, v) in positions.iter().zip(velocities) {
            p.push(*x, *v);
        }
        p
    }

    /// Appends one particle; returns false when full.
    pub fn push(&mut self, x: Vec3, v: Vec3) -> bool {
        if self.n >= self.capacity {
            return false;
        }
        let i = self.n;
        self.pos[i] = x.extend(0.0);
        self.vel[i] = v.extend(0.0);
        self.id[i] = self.next_id;
        self.kappa[i] = 0.0;
        self.kappa_v[i] = 0.0;
        self.next_id = self.next_id.wrapping_add(1);
        self.n += 1;
        true
    }

    /// Removes the particles whose flag is set, keeping the others in order (stable compaction).
    /// Returns how many were removed.
    pub fn compact(&mut self, remove: &[bool]) -> usize {
        let mut w = 0;
        for (r, &gone) in remove.iter().enumerate().take(self.n) {
            if !gone {
                if w != r {
                    self.pos[w] = self.pos[r];
                    self.vel[w] = self.vel[r];
                    self.id[w] = self.id[r];
                    self.kappa[w] = self.kappa[r];
                    self.kappa_v[w] = self.kappa_v[r];
                }
                w += 1;
            }
        }
        let removed = self.n - w;
        self.n = w;
        removed
    }

    /// Total mass of the active particles for a given per-particle mass.
    pub fn mass(&self, m: f64) -> f64 {
        self.n as f64 * m
    }
}
