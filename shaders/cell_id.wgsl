// cell_id.wgsl (stage `cell_id`, fused with the count histogram of the sort).
// Reads: u, pos[n]. Writes: cell[i], slot[i] (arrival order within the cell, not deterministic;
// `sort` ranks it away), cell_start[c] += 1 (the per-cell counts: cleared before this pass,
// seen here as atomics, scanned in place by `cell_range`). CPU twin: cpu::cell_id.

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= u.n) {
        return;
    }
    let c3 = cell_coord(u, pos[i].xyz);
    let c = cell_index(u, c3.x, c3.y, c3.z);
    cell[i] = c;
    slot[i] = atomicAdd(&cell_start[c], 1u);
}
