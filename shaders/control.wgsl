// control.wgsl (stage `control`): the DFSPH convergence check on the GPU, with no readback per
// iteration. `solve_init` arms a solve: converged = 0, iters = 0 and the indirect dispatch
// arguments of the iteration's stages sized from u.n / u.n_boundary. `check_div` / `check_dens`
// add reduce's partials into the mean error, store it, and either count one more iteration or,
// once `it >= min && err <= tol || it >= max` (the CPU loop's rule), set converged and zero the
// indirect arguments, so every later iteration already recorded dispatches no workgroup.
// `finish_err` stores the measured mean compression (and, for WCSPH / seed, the step's density
// error; DFSPH's density solve later writes its own). Reads: u, g, partials.
// Writes: ctrl, args. CPU twin: the solve loops in cpu/mod.rs.

var<workgroup> sums: array<f32, 256>;

fn set_args(p: vec2<u32>, b: vec2<u32>, r: vec2<u32>) {
    args[0] = p.x;
    args[1] = p.y;
    args[2] = 1u;
    args[3] = b.x;
    args[4] = b.y;
    args[5] = 1u;
    args[6] = r.x;
    args[7] = r.y;
    args[8] = 1u;
}

// The total of the partials (fixed order).
fn total(lid: u32) -> f32 {
    let n_groups = (u.n + REDUCE_ELEMS - 1u) / REDUCE_ELEMS;
    var acc = 0.0;
    for (var k = lid; k < n_groups; k += 256u) {
        acc += partials[k];
    }
    sums[lid] = acc;
    for (var off = 128u; off > 0u; off = off >> 1u) {
        workgroupBarrier();
        if (lid < off) {
            sums[lid] += sums[lid + off];
        }
    }
    workgroupBarrier();
    return sums[0];
}

fn mean(t: f32) -> f32 {
    if (u.n == 0u) {
        return 0.0;
    }
    return t / f32(u.n);
}

@compute @workgroup_size(1)
fn solve_init() {
    ctrl.converged = 0u;
    ctrl.iters = 0u;
    let r = (u.n + REDUCE_ELEMS - 1u) / REDUCE_ELEMS;
    set_args(groups_xy(u.n), groups_xy(u.n_boundary), vec2<u32>(r, 1u));
}

fn check(lid: u32, density: bool) {
    let t = total(lid);
    if (lid != 0u || ctrl.converged != 0u) {
        return;
    }
    let err = mean(t);
    let it = ctrl.iters;
    var tol = g.divergence_tol;
    if (density) {
        ctrl.dens_err = err;
        tol = g.density_tol;
    } else {
        ctrl.div_err = err;
    }
    if ((it >= g.min_iters && err <= tol) || it >= g.max_iters) {
        ctrl.converged = 1u;
        if (density) {
            ctrl.dens_iters = it;
        } else {
            ctrl.div_iters = it;
        }
        set_args(vec2<u32>(0u), vec2<u32>(0u), vec2<u32>(0u));
    } else {
        ctrl.iters = it + 1u;
    }
}

@compute @workgroup_size(256)
fn check_div(@builtin(local_invocation_id) lid: vec3<u32>) {
    check(lid.x, false);
}

@compute @workgroup_size(256)
fn check_dens(@builtin(local_invocation_id) lid: vec3<u32>) {
    check(lid.x, true);
}

@compute @workgroup_size(256)
fn finish_err(@builtin(local_invocation_id) lid: vec3<u32>) {
    let t = total(lid.x);
    if (lid.x == 0u) {
        let m = mean(t);
        ctrl.dens_err = m;
        ctrl.meas_err = m;
    }
}
