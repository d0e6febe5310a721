// viscosity.wgsl (stage `viscosity`): laminar viscosity (Morris 1997) and XSPH as an
// acceleration, a_i = 2(d+2) nu sum_j (m/rho_j)(v_ij.x_ij)/(|x_ij|^2 + 0.01h^2) gradW_ij
// + (eps/dt) sum_j (m/rho_j)(v_j - v_i) W_ij, plus the same laminar term against the wall
// samples k of the no-slip faces, at rest, with volume Psi_k / rho0. Dispatched only when
// nu > 0 or eps > 0. Reads: u, g, pos, cell_start, vel, s.x, and with no-slip faces bpos,
// bstart. Writes: accel (overwrites). CPU twin: cpu::viscosity.

particle!(main) {
    let x = pos[i].xyz;
    let vi = vel[i].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let m = u.mass;
    let c_xsph = u.xsph / u.dt;
    var a = vec3<f32>(0.0);
    neighbors!(fluid) {
        let r = sqrt(r2);
        let vj = vel[j].xyz;
        let vol = m / s[j].x;
        let vij = vi - vj;
        a += cubic_grad(u, g, d, r) * (g.c_visc * vol * dot(vij, d) / (r * r + g.eta2));
        a += (vj - vi) * (c_xsph * vol * cubic_w(g, r));
    }
    if (u.no_slip != 0u) {
        neighbors!(boundary) {
            if (no_slip_wall(u, q.xyz)) {
                let r = sqrt(r2);
                a += cubic_grad(u, g, d, r) * (g.c_visc * (q.w / u.rho0) * dot(vi, d) / (r * r + g.eta2));
            }
        }
    }
    accel[i] = vec4<f32>(a, 0.0);
}
