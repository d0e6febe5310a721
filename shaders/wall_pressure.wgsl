// wall_pressure.wgsl (stage `wall_pressure`): the pressure of every boundary particle,
// extrapolated from its fluid neighbours (Adami et al. 2012):
// p_k = (sum_f p_f W_kf + g.sum_f rho_f (x_k - x_f) W_kf) / sum_f W_kf, clamped at 0 (`total`);
// without gravity and clamp for the Jacobi increments of the DFSPH solves (`increment`).
// One thread per boundary particle. Reads: u, g, pos, cell_start, bpos, s.x (rho), s.z (pr).
// Writes: bpr[k] = p_k / rho0^2. CPU twin: cpu::wall_pressure.

@group(0) @binding(0) var<uniform> u: SimUniforms;
@group(0) @binding(1) var<uniform> g: GpuParams;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> cell_start: array<u32>;
@group(0) @binding(4) var<storage, read> bpos: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> s: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> bpr: array<f32>;

fn wall(b: u32, total: bool) {
    let x = bpos[b].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    var sw = 0.0;
    var sp = 0.0;
    var sr = vec3<f32>(0.0);
    for (var dz = 0u; dz < 3u; dz++) {
        for (var dy = 0u; dy < 3u; dy++) {
            let first = row_first(u, c, dy, dz);
            for (var f = cell_start[first]; f < cell_start[first + 3u]; f++) {
                let d = x - pos[f].xyz;
                let r2 = dot(d, d);
                if (r2 < h2) {
                    let w = cubic_w(g, sqrt(r2));
                    let sf = s[f];
                    let rho = sf.x;
                    sw += w;
                    sp += sf.z * rho * rho * w;
                    sr += d * (rho * w);
                }
            }
        }
    }
    let inv_rho0_2 = 1.0 / (u.rho0 * u.rho0);
    var out = 0.0;
    if (sw > 0.0) {
        if (total) {
            let grav = vec3<f32>(u.g_x, u.g_y, u.g_z);
            out = max((sp + dot(grav, sr)) / sw, 0.0) * inv_rho0_2;
        } else {
            out = (sp / sw) * inv_rho0_2;
        }
    }
    bpr[b] = out;
}

@compute @workgroup_size(256)
fn total(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let b = thread_index(gid, nwg);
    if (b < u.n_boundary) {
        wall(b, true);
    }
}

@compute @workgroup_size(256)
fn increment(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let b = thread_index(gid, nwg);
    if (b < u.n_boundary) {
        wall(b, false);
    }
}
