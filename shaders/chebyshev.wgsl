// chebyshev.wgsl (stage `chebyshev`): Chebyshev semi-iterative acceleration of a DFSPH solve's
// relaxed Jacobi iteration. After Jacobi step k has produced x^ from x_k (x = (v, kappa) per
// particle, and the walls' applied pressure), x_{k+1} = x^ + (w_k - 1)(delta + D_k) with
// delta = x^ - x_k, D_k = x_k - x_{k-1}, and D_{k+1} = delta + (w_k - 1)(delta + D_k).
// w_k = cheb_omega (physics::chebyshev_omega): 1 for the first g.cheb_delay iterations, then
// (1 + t)(1 + t^j) / (1 + t^(j+1)), j = k - delay + 1. k = ctrl.iters - 1: control's check has
// already counted this iteration. `start_*` arm a solve (cheb_x = x_0, cheb_d = 0; the host
// clears bcheb). Reads: u, g, ctrl.iters, bpr (walls: this iteration's change). Writes: vel.xyz,
// warm.x (kappa) or warm.y (kappa_v), cheb_x, cheb_d, bapplied, bcheb. CPU twin: cpu::chebyshev.

fn cheb_omega(it: u32) -> f32 {
    let t = g.cheb_t;
    if (it < g.cheb_delay || t <= 0.0) {
        return 1.0;
    }
    let j = f32(it - g.cheb_delay + 1u);
    let tj = exp(j * log(t));
    return (1.0 + t) * (1.0 + tj) / (1.0 + tj * t);
}

// The weight of the iteration being combined.
fn omega_now() -> f32 {
    return cheb_omega(ctrl.iters - 1u);
}

fn arm(i: u32, kappa: f32) {
    cheb_x[i] = vec4<f32>(vel[i].xyz, kappa);
    cheb_d[i] = vec4<f32>(0.0);
}

// Combines particle i's Jacobi iterate (v, kappa) and returns the combined kappa.
fn combine(i: u32, kappa: f32, omega: f32) -> f32 {
    let v = vel[i];
    let hat = vec4<f32>(v.xyz, kappa);
    let delta = hat - cheb_x[i];
    let e = (delta + cheb_d[i]) * (omega - 1.0);
    let next = hat + e;
    vel[i] = vec4<f32>(next.xyz, v.w);
    cheb_x[i] = next;
    cheb_d[i] = delta + e;
    return next.w;
}

particle!(start_kappa) {
    arm(i, warm[i].x);
}

particle!(start_kappa_v) {
    arm(i, warm[i].y);
}

particle!(kappa) {
    let w = warm[i];
    warm[i] = vec2<f32>(combine(i, w.x, omega_now()), w.y);
}

particle!(kappa_v) {
    let w = warm[i];
    warm[i] = vec2<f32>(w.x, combine(i, w.y, omega_now()));
}

@compute @workgroup_size(256)
fn walls(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let b = thread_index(gid, nwg);
    if (b < u.n_boundary) {
        let delta = bpr[b];
        let e = (delta + bcheb[b]) * (omega_now() - 1.0);
        bapplied[b] += e;
        bcheb[b] = delta + e;
    }
}
