// surface_normal.wgsl (stage `surface_normal`): Akinci 2013 normals n_i = h sum_j (m/rho_j) gradW_ij.
// Dispatched only when surface tension is on. Reads: u, g, pos, cell_start, s.x.
// Writes: normal. CPU twin: cpu::surface_normal.

@group(0) @binding(0) var<uniform> u: SimUniforms;
@group(0) @binding(1) var<uniform> g: GpuParams;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read> s: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> normal: array<vec4<f32>>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= u.n) {
        return;
    }
    let x = pos[i].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let m = u.mass;
    var acc = vec3<f32>(0.0);
    for (var dz = 0u; dz < 3u; dz++) {
        for (var dy = 0u; dy < 3u; dy++) {
            let first = row_first(u, c, dy, dz);
            for (var j = cell_start[first]; j < cell_start[first + 3u]; j++) {
                let d = x - pos[j].xyz;
                let r2 = dot(d, d);
                if (r2 < h2) {
                    acc += cubic_grad(u, g, d, sqrt(r2)) * (m / s[j].x);
                }
            }
        }
    }
    normal[i] = vec4<f32>(acc * u.h, 0.0);
}
