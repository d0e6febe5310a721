//! Stage `cell_range` (the voxel index): `cell_start[c]` = first sorted slot of cell `c`, for
//! every cell and one past the end, so cell `c` holds `cell_start[c]..cell_start[c+1]`.
//! Mirrors `shaders/cell_range.wgsl` (one thread per cell, binary search in the sorted ids).
//! Reads the sorted `cell`; writes `cell_start` (n_cells + 1 entries).

use crate::solver::SimUniforms;
use rayon::prelude::*;

/// Lower bound of `c` in the sorted `cell[..n]`.
#[inline]
pub fn lower_bound(cell: &[u32], c: u32) -> u32 {
    let (mut lo, mut hi) = (0usize, cell.len());
    while lo < hi {
        let mid = (lo + hi) / 2;
        if cell[mid] < c { lo = mid + 1 } else { hi = mid }
    }
    lo as u32
}

/// Fills `cell_start[..=n_cells]` from the sorted cell ids.
pub fn cell_range(u: &SimUniforms, cell: &[u32], cell_start: &mut [u32]) {
    let n = u.n as usize;
    let nc = u.n_cells as usize;
    let sorted = &cell[..n];
    cell_start[..=nc].par_iter_mut().enumerate().for_each(|(c, s)| *s = lower_bound(sorted, c as u32));
}
