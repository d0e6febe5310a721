//! Stage `sort`: a stable counting sort of the active particles by cell id.
//! Mirrors `shaders/sort.wgsl` (count → scan → scatter; the GPU ranks within a cell by index, so
//! both produce the same order). Reads `cell`; writes `order` (sorted slot → old index) and uses
//! `counts` (one per cell, plus one) as scratch.

use crate::solver::SimUniforms;

/// Fills `order[..n]` so that `cell[order[k]]` is non-decreasing and ties keep index order.
pub fn sort(u: &SimUniforms, cell: &[u32], counts: &mut [u32], order: &mut [u32]) {
    let n = u.n as usize;
    let nc = u.n_cells as usize;
    counts[..=nc].fill(0);
    for &c in &cell[..n] {
        counts[c as usize] += 1;
    }
    // exclusive scan
    let mut acc = 0u32;
    for c in counts[..=nc].iter_mut() {
        let k = *c;
        *c = acc;
        acc += k;
    }
    // stable scatter
    for (i, &c) in cell[..n].iter().enumerate() {
        let slot = &mut counts[c as usize];
        order[*slot as usize] = i as u32;
        *slot += 1;
    }
}
