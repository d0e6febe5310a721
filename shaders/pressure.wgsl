// pressure.wgsl (stage `pressure`): the pressure variable of each method.
// dfsph: one Jacobi iteration of the density solve: rho* = rho + dt (sum_j m (v_i - v_j).gradW_ij
//   + sum_k Psi_k v_i.gradW_ik); kappa += omega (rho* - rho0) alpha / dt^2, projected to >= 0;
//   pr = applied increment / rho; err = the complementarity residual / rho0.
// wcsph: Tait p = B((rho/rho0)^7 - 1), rho < rho0 as rho0; pr = p / rho^2; err = max(rho-rho0,0)/rho0.
// Reads: u, g, pos, cell_start, bpos, bstart, vel, s.x, s.y. Writes: warm.x (kappa), s.z (pr),
// s.w (err). CPU twin: cpu::pressure.

// The Tait equation with the p >= 0 clamp (cpu::pressure::tait; x^7 by multiplication).
fn tait(rho: f32) -> f32 {
    let r = max(rho / u.rho0, 1.0);
    let r2 = r * r;
    let r4 = r2 * r2;
    return u.stiffness * (r4 * r2 * r - 1.0);
}

particle!(main) {
    var si = s[i];
    let rho = si.x;
    let rho0 = u.rho0;
    if (u.method == 0u) {
        let x = pos[i].xyz;
        let vi = vel[i].xyz;
        let c = cell_coord(u, x);
        let h2 = u.h * u.h;
        let m = u.mass;
        var drho = 0.0;
        neighbors!(fluid) {
            drho += m * dot(vi - vel[j].xyz, cubic_grad(u, g, d, sqrt(r2)));
        }
        neighbors!(boundary) {
            drho += q.w * dot(vi, cubic_grad(u, g, d, sqrt(r2)));
        }
        let rho_star = rho + u.dt * drho;
        var w = warm[i];
        let old = w.x;
        let new_k = max(old + g.omega * (rho_star - rho0) * si.y / (u.dt * u.dt), 0.0);
        w.x = new_k;
        si.z = (new_k - old) / rho;
        si.w = select(max(rho_star - rho0, 0.0), abs(rho_star - rho0), old > 0.0) / rho0;
        warm[i] = w;
    } else {
        let p = tait(rho);
        si.z = p / (rho * rho);
        si.w = max(rho - rho0, 0.0) / rho0;
    }
    s[i] = si;
}
