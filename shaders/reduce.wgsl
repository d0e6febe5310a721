// reduce.wgsl (stage `reduce`): the GPU side of every mean the solver needs, in a fixed order
// (deterministic on a given device): each workgroup sums REDUCE_ELEMS per-particle errors into
// partials[wg]; `control` adds the partials. `sum_err` sums s.w (the DFSPH solves' residuals);
// `sum_excess` sums the measured compression max(rho - rho0, 0) / rho0 and takes its largest
// value and, for WCSPH, the largest |a| (amag) or, for DFSPH, the largest kappa of the last
// density solve (warm.x: the liquid's pressure head, which `dfsph_linear_solver = auto` reads),
// each through one atomicMax per workgroup on the f32 bits (exact; kappa >= 0). Reads: u, s,
// amag, warm. Writes: partials, ctrl.a_max_bits, ctrl.meas_max_bits, ctrl.kappa_max_bits.
// CPU twin: cpu/mod.rs `mean`, common::max.

var<workgroup> sums: array<f32, 256>;
var<workgroup> maxs: array<f32, 256>;
var<workgroup> maxc: array<f32, 256>;

fn group_id(wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return wid.x + wid.y * nwg.x;
}

fn tree(lid: u32) {
    for (var off = 128u; off > 0u; off = off >> 1u) {
        workgroupBarrier();
        if (lid < off) {
            sums[lid] += sums[lid + off];
            maxs[lid] = max(maxs[lid], maxs[lid + off]);
            maxc[lid] = max(maxc[lid], maxc[lid + off]);
        }
    }
    workgroupBarrier();
}

@compute @workgroup_size(256)
fn sum_err(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>,
           @builtin(num_workgroups) nwg: vec3<u32>) {
    let grp = group_id(wid, nwg);
    var acc = 0.0;
    for (var k = 0u; k < 8u; k++) {
        let i = grp * REDUCE_ELEMS + k * 256u + lid.x;
        if (i < u.n) {
            acc += s[i].w;
        }
    }
    sums[lid.x] = acc;
    maxs[lid.x] = 0.0;
    maxc[lid.x] = 0.0;
    tree(lid.x);
    if (lid.x == 0u) {
        partials[grp] = sums[0];
    }
}

@compute @workgroup_size(256)
fn sum_excess(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>,
              @builtin(num_workgroups) nwg: vec3<u32>) {
    let grp = group_id(wid, nwg);
    var acc = 0.0;
    var mx = 0.0;
    var mc = 0.0;
    for (var k = 0u; k < 8u; k++) {
        let i = grp * REDUCE_ELEMS + k * 256u + lid.x;
        if (i < u.n) {
            let c = max(s[i].x - u.rho0, 0.0) / u.rho0;
            acc += c;
            mc = max(mc, c);
            if (u.method == 1u) {
                mx = max(mx, amag[i]);
            } else if (u.method == 0u) {
                mx = max(mx, warm[i].x);
            }
        }
    }
    sums[lid.x] = acc;
    maxs[lid.x] = mx;
    maxc[lid.x] = mc;
    tree(lid.x);
    if (lid.x == 0u) {
        partials[grp] = sums[0];
        if (u.method == 0u) {
            atomicMax(&ctrl[CTRL_KAPMAX], bitcast<u32>(maxs[0]));
        } else {
            atomicMax(&ctrl[CTRL_AMAX], bitcast<u32>(maxs[0]));
        }
        atomicMax(&ctrl[CTRL_MEASMAX], bitcast<u32>(maxc[0]));
    }
}
