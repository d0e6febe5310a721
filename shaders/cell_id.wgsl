// cell_id.wgsl (stage `cell_id`, fused with the count histogram of the sort).
// Reads: u, pos[n]. Writes: cell[i], slot[i] (arrival order within the cell, not deterministic;
// `sort` ranks it away), counts[c] += 1 (counts is the cell_start buffer, cleared before this
// pass and scanned in place by `cell_range`). CPU twin: cpu::cell_id.

@group(0) @binding(0) var<uniform> u: SimUniforms;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> cell: array<u32>;
@group(0) @binding(4) var<storage, read_write> slot: array<u32>;
@group(0) @binding(5) var<storage, read_write> counts: array<atomic<u32>>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= u.n) {
        return;
    }
    let c3 = cell_coord(u, pos[i].xyz);
    let c = cell_index(u, c3.x, c3.y, c3.z);
    cell[i] = c;
    slot[i] = atomicAdd(&counts[c], 1u);
}
