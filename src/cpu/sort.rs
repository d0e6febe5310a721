//! Stage `sort`: the scatter of a stable counting sort of the active particles by cell id, after
//! `cell_range` has turned the counts into `cell_start`. Mirrors `shaders/sort.wgsl` (the GPU
//! ranks within a cell by index, so both produce the same order). Reads `cell`, `cell_start`;
//! writes `order` (sorted slot → old index) and uses `cursor` (n_cells + 1) as scratch.

use crate::uniforms::SimUniforms;

/// Fills `order[..n]` so that `cell[order[k]]` is non-decreasing and ties keep index order.
pub fn sort(
    u: &SimUniforms,
    cell: &[u32],
    cell_start: &[u32],
    cursor: &mut [u32],
    order: &mut [u32],
) {
    let n = u.n as usize;
    let nc = u.n_cells as usize;
    cursor[..=nc].copy_from_slice(&cell_start[..=nc]);
    for (i, &c) in cell[..n].iter().enumerate() {
        let slot = &mut cursor[c as usize];
        order[*slot as usize] = i as u32;
        *slot += 1;
    }
}
