//! Stage `cell_range` (the voxel index): `cell_start[c]` = first sorted slot of cell `c`, for
//! every cell and one past the end, so after `sort` cell `c` holds `cell_start[c]..cell_start[c+1]`.
//! Made before the sort, from the cell counts: a histogram of `cell`, then an exclusive scan.
//! Mirrors `shaders/cell_range.wgsl` (the GPU counts in `cell_id` with atomics and scans here).
//! Reads `cell` (unsorted); writes `cell_start` (n_cells + 1 entries).

use crate::uniforms::SimUniforms;

/// Fills `cell_start[..=n_cells]` from the cell ids of `cell[..n]`.
pub fn cell_range(u: &SimUniforms, cell: &[u32], cell_start: &mut [u32]) {
    let n = u.n as usize;
    let nc = u.n_cells as usize;
    let start = &mut cell_start[..=nc];
    start.fill(0);
    for &c in &cell[..n] {
        start[c as usize] += 1;
    }
    let mut acc = 0u32;
    for s in start.iter_mut() {
        let k = *s;
        *s = acc;
        acc += k;
    }
}
