// dfsph_alpha.wgsl (stage `dfsph_alpha`): alpha_i = rho_i / ((A + 2B).(A + B) + sum_j |m gradW_ij|^2)
// with A = sum_j m gradW_ij, B = sum_k Psi_k gradW_ik; 0 where the denominator is negligible.
// Fused with the divergence solve's warm start (own-index arithmetic, as cpu/mod.rs does next):
// kappa_v *= DIVERGENCE_WARM_START, pr = kappa_v / rho.
// Reads: u, g, pos, cell_start, bpos, bstart, s.x (rho). Writes: s.y (alpha), s.z (pr),
// warm.y (kappa_v). CPU twin: cpu::dfsph_alpha (+ the warm start in cpu/mod.rs).

@group(0) @binding(0) var<uniform> u: SimUniforms;
@group(0) @binding(1) var<uniform> g: GpuParams;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> cell_start: array<u32>;
@group(0) @binding(4) var<storage, read> bpos: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> bstart: array<u32>;
@group(0) @binding(6) var<storage, read_write> s: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> warm: array<vec2<f32>>;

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
    var fluid_grad = vec3<f32>(0.0);
    var sum_sq = 0.0;
    for (var dz = 0u; dz < 3u; dz++) {
        for (var dy = 0u; dy < 3u; dy++) {
            let first = row_first(u, c, dy, dz);
            for (var j = cell_start[first]; j < cell_start[first + 3u]; j++) {
                let d = x - pos[j].xyz;
                let r2 = dot(d, d);
                if (r2 < h2) {
                    let gw = cubic_grad(u, g, d, sqrt(r2)) * m;
                    fluid_grad += gw;
                    sum_sq += dot(gw, gw);
                }
            }
        }
    }
    var wall_grad = vec3<f32>(0.0);
    for (var dz = 0u; dz < 3u; dz++) {
        for (var dy = 0u; dy < 3u; dy++) {
            let first = row_first(u, c, dy, dz);
            for (var k = bstart[first]; k < bstart[first + 3u]; k++) {
                let q = bpos[k];
                let d = x - q.xyz;
                let r2 = dot(d, d);
                if (r2 < h2) {
                    wall_grad += cubic_grad(u, g, d, sqrt(r2)) * q.w;
                }
            }
        }
    }
    let den = dot(fluid_grad + wall_grad * 2.0, fluid_grad + wall_grad) + sum_sq;
    var si = s[i];
    si.y = select(0.0, si.x / den, den > g.alpha_eps);
    // divergence warm start
    var w = warm[i];
    w.y = w.y * g.div_warm;
    si.z = w.y / si.x;
    warm[i] = w;
    s[i] = si;
}
