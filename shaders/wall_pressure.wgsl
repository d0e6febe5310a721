// wall_pressure.wgsl (stage `wall_pressure`): the pressure of every boundary particle,
// extrapolated from its fluid neighbours (Adami et al. 2012):
// p_k = (sum_f p_f W_kf + g.sum_f rho_f (x_k - x_f) W_kf) / sum_f W_kf, clamped at 0 (a wall
// never pulls). It always extrapolates the running solve's TOTAL pressure prt = p/rho^2:
// `kappa_v` = kappa_v / rho (divergence solve, no gravity term), `kappa` = kappa / rho (density
// solve, gravity), `pr` = s.z (WCSPH, gravity). The DFSPH entries write the CHANGE since the
// last application within the solve, bpr = next - applied, and keep applied = next (the host
// clears `bapplied` at the start of each solve, cpu::Wall::begin); `pr` writes the total (one
// application per step, nothing applied before it).
// One thread per boundary particle. Reads: u, g, pos, cell_start, bpos, s.x (rho), s.z (pr),
// warm (kappa, kappa_v). Writes: bpr[k] (p_k / rho0^2, or its change), bapplied[k].
// CPU twin: cpu::wall_pressure (+ the change bookkeeping of CpuSolver::apply).

const TOTAL_KAPPA: u32 = 0u;    // kappa / rho (density solve)
const TOTAL_KAPPA_V: u32 = 1u;  // kappa_v / rho (divergence solve)
const TOTAL_PR: u32 = 2u;       // s.z (WCSPH)

// The fluid's total pressure p/rho^2 of the solve `which`, as cpu::CpuSolver::apply forms it.
fn prt(f: u32, which: u32) -> f32 {
    let sf = s[f];
    if (which == TOTAL_KAPPA) {
        return warm[f].x / sf.x;
    }
    if (which == TOTAL_KAPPA_V) {
        return warm[f].y / sf.x;
    }
    return sf.z;
}

// The clamped extrapolated total p_k / rho0^2 of boundary particle `b`.
fn wall(b: u32, which: u32, gravity: bool) -> f32 {
    let x = bpos[b].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    var sw = 0.0;
    var sp = 0.0;
    var sr = vec3<f32>(0.0);
    neighbors!(fluid) {
        let w = cubic_w(g, sqrt(r2));
        let rho = s[j].x;
        sw += w;
        sp += prt(j, which) * rho * rho * w;
        sr += d * (rho * w);
    }
    let inv_rho0_2 = 1.0 / (u.rho0 * u.rho0);
    var grav = vec3<f32>(0.0);
    if (gravity) {
        grav = vec3<f32>(u.g_x, u.g_y, u.g_z);
    }
    var out = 0.0;
    if (sw > 0.0) {
        out = max((sp + dot(grav, sr)) / sw, 0.0) * inv_rho0_2;
    }
    return out;
}

// Writes the change of the wall pressure since the last application of this solve.
fn change(b: u32, next: f32) {
    let a = bapplied[b];
    bapplied[b] = next;
    bpr[b] = next - a;
}

@compute @workgroup_size(256)
fn kappa(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let b = thread_index(gid, nwg);
    if (b < u.n_boundary) {
        change(b, wall(b, TOTAL_KAPPA, true));
    }
}

@compute @workgroup_size(256)
fn kappa_v(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let b = thread_index(gid, nwg);
    if (b < u.n_boundary) {
        change(b, wall(b, TOTAL_KAPPA_V, false));
    }
}

@compute @workgroup_size(256)
fn pr(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let b = thread_index(gid, nwg);
    if (b < u.n_boundary) {
        bpr[b] = wall(b, TOTAL_PR, true);
    }
}
