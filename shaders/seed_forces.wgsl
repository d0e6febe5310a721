// seed_forces.wgsl (stage `seed_forces`): the 2016 seed's forces, done right. p = k max(rho - rho0, 0);
// a_i = -(1/rho_i) sum_j m (p_i + p_j)/(2 rho_j) gradW_spiky + nu sum_j m (v_j - v_i)/rho_j lapW_visc,
// walls mirroring p_i (-sum_k Psi_k p_i/rho_i^2 gradW_spiky), over the same (optionally capped)
// neighbour set as `density`. Reads: u, g, pos, cell_start, bpos, bstart, id, vel, s.x.
// Writes: accel. CPU twin: cpu::seed_forces.

fn seed_pressure(rho: f32) -> f32 {
    return u.stiffness * max(rho - u.rho0, 0.0);
}

particle!(main) {
    let x = pos[i].xyz;
    let vi = vel[i].xyz;
    let rho_i = s[i].x;
    let p_i = seed_pressure(rho_i);
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let m = u.mass;
    var ap = vec3<f32>(0.0);
    var av = vec3<f32>(0.0);
    // the capped scan visits cells one at a time; cap = 0 visits the 9 rows (same order)
    let capped = u.seed_cap != 0u;
    let offset = hash(id[i] ^ hash(u.step)) % 27u;
    let forward = id[i] % 2u == 0u;
    var found = 0u;
    var done = false;
    let n_ranges = select(9u, 27u, capped);
    for (var t = 0u; t < n_ranges && !done; t++) {
        var a0 = 0u;
        var b0 = 0u;
        if (capped) {
            let cc = capped_cell(u, c, offset, forward, t);
            a0 = cell_start[cc];
            b0 = cell_start[cc + 1u];
        } else {
            let first = row_first(u, c, t % 3u, t / 3u);
            a0 = cell_start[first];
            b0 = cell_start[first + 3u];
        }
        for (var j = a0; j < b0; j++) {
            let d = x - pos[j].xyz;
            let r2 = dot(d, d);
            if (r2 < h2) {
                let r = sqrt(r2);
                if (j != i) {
                    let rho_j = s[j].x;
                    let p_j = seed_pressure(rho_j);
                    ap -= spiky_grad(u, g, d, r) * (m * (p_i + p_j) / (2.0 * rho_j));
                    av += (vel[j].xyz - vi) * (m / rho_j * visc_laplacian(u, g, r));
                }
                found += 1u;
                if (capped && found >= u.seed_cap) {
                    done = true;
                    break;
                }
            }
        }
    }
    var a = ap / rho_i + av * u.viscosity;
    neighbors!(boundary) {
        a -= spiky_grad(u, g, d, sqrt(r2)) * (q.w * p_i / (rho_i * rho_i));
    }
    accel[i] = vec4<f32>(a, 0.0);
}
