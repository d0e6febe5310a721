//! Stage `reorder` (the sort's post pass): gathers every persistent particle array, and the cell
//! ids, into sorted order. Mirrors `shaders/reorder.wgsl`. Reads `order` and the old arrays;
//! writes the new arrays (the caller swaps them in).

use crate::uniforms::SimUniforms;
use glam::Vec4;
use rayon::prelude::*;

/// Gathers `src[order[k]]` into `dst[k]` for `k < u.n`.
pub fn gather<T: Copy + Send + Sync>(u: &SimUniforms, order: &[u32], src: &[T], dst: &mut [T]) {
    let n = u.n as usize;
    dst[..n]
        .par_iter_mut()
        .zip(&order[..n])
        .for_each(|(d, &o)| *d = src[o as usize]);
}

/// The persistent arrays that move with the particles.
pub struct Arrays<'a> {
    /// Positions.
    pub pos: &'a mut Vec<Vec4>,
    /// Velocities.
    pub vel: &'a mut Vec<Vec4>,
    /// Ids.
    pub id: &'a mut Vec<u32>,
    /// DFSPH κ.
    pub kappa: &'a mut Vec<f32>,
    /// DFSPH κᵛ.
    pub kappa_v: &'a mut Vec<f32>,
    /// Cell ids.
    pub cell: &'a mut Vec<u32>,
}

/// Scratch buffers of the same lengths, swapped with the arrays after the gather.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    /// Positions.
    pub pos: Vec<Vec4>,
    /// Velocities.
    pub vel: Vec<Vec4>,
    /// Ids.
    pub id: Vec<u32>,
    /// Scalars.
    pub f1: Vec<f32>,
    /// Scalars.
    pub f2: Vec<f32>,
    /// Cell ids.
    pub cell: Vec<u32>,
}

/// Reorders all arrays by `order` (double-buffered: gathers into `s`, then swaps).
pub fn reorder(u: &SimUniforms, order: &[u32], a: Arrays<'_>, s: &mut Scratch) {
    gather(u, order, a.pos, &mut s.pos);
    gather(u, order, a.vel, &mut s.vel);
    gather(u, order, a.id, &mut s.id);
    gather(u, order, a.kappa, &mut s.f1);
    gather(u, order, a.kappa_v, &mut s.f2);
    gather(u, order, a.cell, &mut s.cell);
    std::mem::swap(a.pos, &mut s.pos);
    std::mem::swap(a.vel, &mut s.vel);
    std::mem::swap(a.id, &mut s.id);
    std::mem::swap(a.kappa, &mut s.f1);
    std::mem::swap(a.kappa_v, &mut s.f2);
    std::mem::swap(a.cell, &mut s.cell);
}
