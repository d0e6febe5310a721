// surface_tension.wgsl (stage `surface_tension`): Akinci 2013 cohesion and curvature,
// a_i += sum_j K_ij (-gamma m C(r) x_ij/r - gamma (n_i - n_j)), K_ij = 2 rho0 / (rho_i + rho_j).
// Dispatched only when gamma > 0. `set_accel` overwrites accel, `add_accel` adds to it (viscosity ran).
// Reads: u, g, pos, cell_start, s.x, normal. Writes: accel. CPU twin: cpu::surface_tension.

// Akinci's cohesion spline C(r), support h (cpu::surface_tension::cohesion).
fn cohesion(r: f32) -> f32 {
    let h = u.h;
    if (r > h || r <= 0.0) {
        return 0.0;
    }
    let t = (h - r) * (h - r) * (h - r) * r * r * r;
    if (2.0 * r > h) {
        return g.cohesion * t;
    }
    return g.cohesion * (2.0 * t - g.cohesion_off);
}

fn tension(i: u32) -> vec3<f32> {
    let x = pos[i].xyz;
    let ni = normal[i].xyz;
    let rho_i = s[i].x;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let m = u.mass;
    let gamma = u.surface_tension;
    var a = vec3<f32>(0.0);
    neighbors!(fluid) {
        let r = sqrt(r2);
        if (j != i && r > 0.0) {
            let kij = 2.0 * u.rho0 / (rho_i + s[j].x);
            let coh = d * (-gamma * m * cohesion(r) / r);
            let curv = (ni - normal[j].xyz) * -gamma;
            a += (coh + curv) * kij;
        }
    }
    return a;
}

@compute @workgroup_size(256)
fn set_accel(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i < u.n) {
        accel[i] = vec4<f32>(tension(i), 0.0);
    }
}

@compute @workgroup_size(256)
fn add_accel(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i < u.n) {
        accel[i] = accel[i] + vec4<f32>(tension(i), 0.0);
    }
}
