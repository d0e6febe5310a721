//! Stage `cell_id` (voxelize): the linear grid cell of every active particle.
//! Mirrors `shaders/cell_id.wgsl`. Reads `pos`; writes `cell`.

use crate::uniforms::SimUniforms;
use glam::Vec4;
use rayon::prelude::*;

/// `cell[i] = grid.cell_id(pos[i])` for `i < u.n`.
pub fn cell_id(u: &SimUniforms, pos: &[Vec4], cell: &mut [u32]) {
    let g = u.grid();
    let n = u.n as usize;
    cell[..n]
        .par_iter_mut()
        .zip(&pos[..n])
        .for_each(|(c, p)| *c = g.cell_id(p.truncate()));
}
