// divergence.wgsl (stage `divergence`): one Jacobi iteration of the DFSPH divergence solve.
// Drho/Dt = sum_j m (v_i - v_j).gradW_ij + sum_k Psi_k v_i.gradW_ik (static walls), only for
// particles with at least MIN_DIVERGENCE_NEIGHBORS neighbours, fluid (nbr) and wall together
// (a thin film at a wall is stopped there instead of sinking into it); kappa_v += omega Drho/Dt
// alpha / dt, projected to >= 0; pr = applied increment / rho; err = the complementarity
// residual times dt / rho0. Reads: u, g, pos, cell_start, bpos, bstart, vel, nbr, s.x, s.y.
// Writes: warm.y (kappa_v), s.z (pr), s.w (err). CPU twin: cpu::divergence.

particle!(main) {
    let x = pos[i].xyz;
    let vi = vel[i].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let m = u.mass;
    var drho = 0.0;
    neighbors!(fluid) {
        drho += m * dot(vi - vel[j].xyz, cubic_grad(u, g, d, sqrt(r2)));
    }
    var walls = 0u;
    neighbors!(boundary) {
        drho += q.w * dot(vi, cubic_grad(u, g, d, sqrt(r2)));
        walls += 1u;
    }
    if (nbr[i] + walls < g.min_div_nbr) {
        drho = 0.0;
    }
    var si = s[i];
    var w = warm[i];
    let old = w.y;
    let new_k = max(old + g.omega * drho * si.y / u.dt, 0.0);
    w.y = new_k;
    si.z = (new_k - old) / si.x;
    si.w = select(max(drho, 0.0), abs(drho), old > 0.0) * u.dt * g.inv_rho0;
    warm[i] = w;
    s[i] = si;
}
