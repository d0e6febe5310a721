// cell_id.wgsl (stage `cell_id`, fused with the count histogram of the sort).
// Reads: u, pos[n]. Writes: cell[i], slot[i] (arrival order within the cell, not deterministic;
// `sort` ranks it away), cell_start[c] += 1 (the per-cell counts: cleared before this pass,
// seen here as atomics, scanned in place by `cell_range`). CPU twin: cpu::cell_id.

particle!(main) {
    let c3 = cell_coord(u, pos[i].xyz);
    let c = cell_index(u, c3.x, c3.y, c3.z);
    cell[i] = c;
    slot[i] = atomicAdd(&cell_start[c], 1u);
}
