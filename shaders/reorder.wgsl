// reorder.wgsl (stage `reorder`, the sort's post pass): gathers the persistent particle arrays
// into sorted order, dst[p] = src[order[p]], into the other buffer of each ping-pong pair (the
// solver then flips its parity: no copy back). `reorder_pv` moves pos and vel, `reorder_iw` id
// and warm (vec2: kappa, kappa_v). Reads: u, order, src arrays. Writes: dst arrays.
// CPU twin: cpu::reorder.

@group(0) @binding(0) var<uniform> u: SimUniforms;
@group(0) @binding(2) var<storage, read> order: array<u32>;
@group(0) @binding(3) var<storage, read> src_a: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> src_b: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> dst_a: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> dst_b: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read> src_id: array<u32>;
@group(0) @binding(8) var<storage, read> src_warm: array<vec2<f32>>;
@group(0) @binding(9) var<storage, read_write> dst_id: array<u32>;
@group(0) @binding(10) var<storage, read_write> dst_warm: array<vec2<f32>>;

@compute @workgroup_size(256)
fn reorder_pv(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let p = thread_index(gid, nwg);
    if (p >= u.n) {
        return;
    }
    let s = order[p];
    dst_a[p] = src_a[s];
    dst_b[p] = src_b[s];
}

@compute @workgroup_size(256)
fn reorder_iw(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let p = thread_index(gid, nwg);
    if (p >= u.n) {
        return;
    }
    let s = order[p];
    dst_id[p] = src_id[s];
    dst_warm[p] = src_warm[s];
}
