// pressure_accel.wgsl (stage `pressure_accel`): applies a pressure field to the velocities,
// a_i = -sum_j m (pr_i + pr_j) gradW_ij - sum_k Psi_k (pr_i + pr_k) gradW_ik, v_i += dt a_i,
// with pr = p/rho^2 (WCSPH) or a kappa (increment) / rho (DFSPH), pr_k from `wall_pressure`
// (the WCSPH total, or in a DFSPH solve the change of the walls' total since the last application).
// Reads: u, g, pos, cell_start, bpos, bstart, s.z (pr), bpr. Writes: vel.xyz (own index only),
// amag (|a|). CPU twin: cpu::pressure_accel.

particle!(main) {
    let x = pos[i].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let m = u.mass;
    let pi = s[i].z;
    var a = vec3<f32>(0.0);
    neighbors!(fluid) {
        a -= cubic_grad(u, g, d, sqrt(r2)) * (m * (pi + s[j].z));
    }
    neighbors!(boundary) {
        a -= cubic_grad(u, g, d, sqrt(r2)) * (q.w * (pi + bpr[k]));
    }
    var v = vel[i];
    v = vec4<f32>(v.xyz + a * u.dt, v.w);
    vel[i] = v;
    amag[i] = length(a);
}
