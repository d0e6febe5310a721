// dfsph_alpha.wgsl (stage `dfsph_alpha`): alpha_i = rho_i / ((A + 2B).(A + B) + sum_j |m gradW_ij|^2)
// with A = sum_j m gradW_ij, B = sum_k Psi_k gradW_ik; the denominator at least g.alpha_floor
// (physics::ALPHA_FLOOR).
// Fused with the divergence solve's warm start (own-index arithmetic, as cpu/mod.rs does next):
// kappa_v *= DIVERGENCE_WARM_START, pr = kappa_v / rho.
// Reads: u, g, pos, cell_start, bpos, bstart, s.x (rho). Writes: s.y (alpha), s.z (pr),
// warm.y (kappa_v). CPU twin: cpu::dfsph_alpha (+ the warm start in cpu/mod.rs).

particle!(main) {
    let x = pos[i].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let m = u.mass;
    var fluid_grad = vec3<f32>(0.0);
    var sum_sq = 0.0;
    neighbors!(fluid) {
        let gw = cubic_grad(u, g, d, sqrt(r2)) * m;
        fluid_grad += gw;
        sum_sq += dot(gw, gw);
    }
    var wall_grad = vec3<f32>(0.0);
    neighbors!(boundary) {
        wall_grad += cubic_grad(u, g, d, sqrt(r2)) * q.w;
    }
    let den = dot(fluid_grad + wall_grad * 2.0, fluid_grad + wall_grad) + sum_sq;
    var si = s[i];
    si.y = si.x / max(den, g.alpha_floor);
    // divergence warm start
    var w = warm[i];
    w.y = w.y * g.div_warm;
    si.z = w.y / si.x;
    warm[i] = w;
    s[i] = si;
}
