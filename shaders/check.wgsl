// check.wgsl (stage `check`): the NaN/Inf guard and the speed maximum, reduced on the GPU over
// the ctrl.n particles alive at the end of the step: one atomicAdd (non-finite count) and one
// atomicMax (|v| bits; non-negative f32 order as u32) per workgroup. Reads: pos, vel.
// Writes: ctrl.nonfinite, ctrl.v_max_bits. CPU twin: the check at the end of cpu/mod.rs `solve`.

var<workgroup> bad: array<u32, 256>;
var<workgroup> vmax: array<u32, 256>;

fn finite4(a: vec4<f32>) -> bool {
    // an exponent of all ones is Inf or NaN
    let e = (bitcast<vec4<u32>>(a) >> vec4<u32>(23u)) & vec4<u32>(0xffu);
    return all(e != vec4<u32>(0xffu));
}

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
        @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = thread_index(gid, nwg);
    let n = atomicLoad(&ctrl[CTRL_N]);
    var b = 0u;
    var m = 0u;
    if (i < n) {
        let x = pos[i];
        let v = vel[i];
        let ok = finite4(x) && finite4(v);
        b = select(1u, 0u, ok);
        let sp = length(v.xyz);
        // a NaN speed has bits above +Inf, so it also wins the max and fails the host check
        m = bitcast<u32>(sp);
    }
    bad[lid.x] = b;
    vmax[lid.x] = m;
    for (var off = 128u; off > 0u; off = off >> 1u) {
        workgroupBarrier();
        if (lid.x < off) {
            bad[lid.x] += bad[lid.x + off];
            vmax[lid.x] = max(vmax[lid.x], vmax[lid.x + off]);
        }
    }
    workgroupBarrier();
    if (lid.x == 0u) {
        if (bad[0] != 0u) {
            atomicAdd(&ctrl[CTRL_NONFINITE], bad[0]);
        }
        atomicMax(&ctrl[CTRL_VMAX], vmax[0]);
    }
}
