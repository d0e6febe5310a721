// viscosity.wgsl (stage `viscosity`): laminar viscosity (Morris 1997) and XSPH as an
// acceleration, a_i = 2(d+2) nu sum_j (m/rho_j)(v_ij.x_ij)/(|x_ij|^2 + 0.01h^2) gradW_ij
// + (eps/dt) sum_j (m/rho_j)(v_j - v_i) W_ij, fluid-fluid only. Dispatched only when nu > 0 or
// eps > 0. Reads: u, g, pos, cell_start, vel, s.x. Writes: accel (overwrites).
// CPU twin: cpu::viscosity.

@group(0) @binding(0) var<uniform> u: SimUniforms;
@group(0) @binding(1) var<uniform> g: GpuParams;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> cell_start: array<u32>;
@group(0) @binding(4) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> s: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> accel: array<vec4<f32>>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= u.n) {
        return;
    }
    let x = pos[i].xyz;
    let vi = vel[i].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let m = u.mass;
    let c_xsph = u.xsph / u.dt;
    var a = vec3<f32>(0.0);
    for (var dz = 0u; dz < 3u; dz++) {
        for (var dy = 0u; dy < 3u; dy++) {
            let first = row_first(u, c, dy, dz);
            for (var j = cell_start[first]; j < cell_start[first + 3u]; j++) {
                let d = x - pos[j].xyz;
                let r2 = dot(d, d);
                if (r2 < h2) {
                    let r = sqrt(r2);
                    let vj = vel[j].xyz;
                    let vol = m / s[j].x;
                    let vij = vi - vj;
                    a += cubic_grad(u, g, d, r) * (g.c_visc * vol * dot(vij, d) / (r * r + g.eta2));
                    a += (vj - vi) * (c_xsph * vol * cubic_w(g, r));
                }
            }
        }
    }
    accel[i] = vec4<f32>(a, 0.0);
}
