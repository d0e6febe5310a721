// common.wgsl: shared declarations, prepended to every stage file (WGSL has no include).
// Owns: the structs shared with Rust (twins: solver::SimUniforms, gpu::layout::{GpuParams,
// Control, Obstacle}; a test checks sizes and offsets through naga reflection), the obstacle
// SDF (twin: scene.rs Obstacle::sdf), the (x, y) dispatch index rule, the grid rule (CPU twin:
// src/grid.rs), the kernels (CPU twin: src/kernel.rs) and the seed's hash (src/cpu/common.rs).
// Declares no bindings: gpu::wgsl generates each stage file's from its rows in
// src/gpu/stages.rs, and expands `neighbors!(fluid | boundary) { ... }`, the 27-cell loop.

const WG: u32 = 256u;          // threads per workgroup of the particle stages
const PI: f32 = 3.14159265358979323846;

// Per-step constants. Rust twin: solver::SimUniforms (all 4-byte scalars).
struct SimUniforms {
    origin_x: f32,           // Grid origin x (m).
    origin_y: f32,           // Grid origin y (m).
    origin_z: f32,           // Grid origin z (m).
    cell: f32,               // Grid cell size (= h) (m).
    nx: u32,                 // Cells along x.
    ny: u32,                 // Cells along y.
    nz: u32,                 // Cells along z.
    n_cells: u32,            // Total cells.
    dmin_x: f32,             // Domain min x.
    dmin_y: f32,             // Domain min y.
    dmin_z: f32,             // Domain min z.
    dp: f32,                 // Particle spacing dp.
    dmax_x: f32,             // Domain max x.
    dmax_y: f32,             // Domain max y.
    dmax_z: f32,             // Domain max z.
    h: f32,                  // Support radius h.
    g_x: f32,                // Gravity x.
    g_y: f32,                // Gravity y.
    g_z: f32,                // Gravity z.
    dt: f32,                 // Time step of this step (s).
    n: u32,                  // Active fluid particles.
    n_boundary: u32,         // Boundary particles.
    method: u32,             // Method: 0 dfsph, 1 wcsph, 2 seed.
    flags: u32,              // Feature flags (`FLAG_*`).
    mass: f32,               // Fluid particle mass (kg).
    rho0: f32,               // Rest density ρ0.
    viscosity: f32,          // Kinematic viscosity ν.
    xsph: f32,               // XSPH ε.
    surface_tension: f32,    // Surface tension γ.
    stiffness: f32,          // Tait B = ρ0 c0²/γ (WCSPH) or seed stiffness k.
    max_speed: f32,          // Speed clamp (0 = off).
    seed_cap: u32,           // Seed neighbour cap (0 = none).
    step: u32,               // Step index (seeds the seed method's random scan offset).
    damping: f32,            // Velocity damping rate c of the settle phase (1/s; 0 = none).
    no_slip: u32,            // The no-slip faces of the domain, a bit each (scene::Face::bit).
}

// GPU-only per-step constants. Rust twin: gpu::layout::GpuParams. The kernel constants are
// computed on the CPU exactly as src/kernel.rs computes them, so both sides use the same bits.
struct GpuParams {
    n_candidates: u32,   // emitter candidates uploaded this step
    n_sinks: u32,        // enabled sink boxes
    n_obstacles: u32,    // obstacles
    capacity: u32,       // particle capacity
    min_iters: u32,      // DFSPH minimum iterations
    max_iters: u32,      // DFSPH maximum iterations
    density_tol: f32,    // DFSPH density tolerance (fraction)
    divergence_tol: f32, // DFSPH divergence tolerance (fraction of rho0 per dt)
    sigma: f32,          // cubic spline 8 / (pi h^3)
    inv_h: f32,          // 1 / h
    poly6: f32,          // seed poly6 315 / (64 pi h^9)
    spiky: f32,          // seed spiky 45 / (pi h^6)
    visc_lap: f32,       // seed viscosity Laplacian 45 / (pi h^6)
    alpha_floor: f32,      // DFSPH alpha's denominator floor (physics::alpha_floor)
    cohesion: f32,       // Akinci cohesion 32 / (pi h^9)
    cohesion_off: f32,   // h^6 / 64
    omega: f32,          // Jacobi relaxation (cpu::pressure::JACOBI_OMEGA)
    div_warm: f32,       // divergence warm-start weight (cpu::DIVERGENCE_WARM_START)
    clearance: f32,      // emit clearance (cpu::emit::CLEARANCE * dp)
    min_div_nbr: u32,    // cpu::divergence::MIN_DIVERGENCE_NEIGHBORS
    eta2: f32,           // viscosity regulariser VISC_ETA2 h^2
    c_visc: f32,         // 2 (d + 2) nu
    inv_rho0: f32,       // 1 / rho0
    dens_warm: f32,      // density warm-start weight (cpu::DENSITY_WARM_START)
    cheb_t: f32,         // Chebyshev parameter t (physics::chebyshev_t)
    cheb_delay: u32,     // Jacobi iterations before the acceleration (physics::CHEBYSHEV_DELAY)
    c_nx: u32,           // coarse lattice nodes along x (physics::Lattice)
    c_ny: u32,           // ... along y
    c_nz: u32,           // ... along z
    c_spacing: f32,      // coarse node spacing (m)
    c_unit_m: f32,       // one unit of the coarse operator's fixed-point entries (layout::coarse_unit)
    c_unit_r: f32,       // one unit of the assembly's 32-bit fixed-point rows (layout::coarse_row_unit)
    c_min_weight: f32,   // smallest node weight of the coarse field (Lattice::min_weight)
    c_tol: f32,          // coarse solve tolerance (physics::COARSE_TOL)
    c_accept: f32,       // coarse residual above which the correction is dropped (physics::COARSE_ACCEPT)
    surf_grad: f32,      // free-surface gradient threshold (physics::SURFACE_GRADIENT)
    surf_nbr: u32,       // free-surface neighbour threshold (physics::SURFACE_MIN_NEIGHBORS)
    contact_gap: f32,    // wall contact gap (m, physics::wall_contact; < 0: none, the seed)
    contact_reach: f32,  // distance from a face within which it acts (m, physics::wall_contact)
}

// One level of the multi-level scan. Rust twin: gpu::layout::ScanParams.
struct ScanParams {
    n: u32,              // elements at this level
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

const FLAG_ACCEL: u32 = 1u;   // solver::FLAG_ACCEL
const FLAG_KICK: u32 = 2u;    // solver::FLAG_KICK
const FLAG_DRIFT: u32 = 4u;   // solver::FLAG_DRIFT

// Solver control and step statistics, written by the GPU, read back once per step.
// Rust twin: gpu::layout::Control.
struct Control {
    n: u32,              // active particles (after emit / sink)
    next_id: u32,        // next particle id
    converged: u32,      // the running solve has converged (its dispatches are zeroed)
    iters: u32,          // iterations of the running solve
    div_iters: u32,      // divergence solve iterations of this step
    dens_iters: u32,     // density solve iterations of this step
    div_err: f32,        // final divergence error (fraction)
    dens_err: f32,       // final density error (fraction)
    escapes: u32,        // escape-guard corrections
    clamps: u32,         // speed clamps
    emitted: u32,        // particles emitted
    emit_blocked: u32,   // candidates rejected
    sunk: u32,           // particles removed by sinks
    nonfinite: u32,      // particles with NaN/Inf position or velocity
    v_max_bits: u32,     // bit pattern of the largest speed (non-negative f32 order = u32 order)
    a_max_bits: u32,     // bit pattern of the largest |a| (WCSPH)
    meas_err: f32,       // measured mean compression at the start of the step (fraction)
    meas_max_bits: u32,  // bit pattern of the largest measured compression
    contacts: u32,       // wall contacts (velocities limited before a wall)
    kappa_max_bits: u32, // bit pattern of the largest DFSPH kappa at the start of the step
}

// Word indices of Control, for stages that view it as array<atomic<u32>>.
const CTRL_N: u32 = 0u;
const CTRL_NEXT_ID: u32 = 1u;
const CTRL_ESCAPES: u32 = 8u;
const CTRL_CLAMPS: u32 = 9u;
const CTRL_EMITTED: u32 = 10u;
const CTRL_BLOCKED: u32 = 11u;
const CTRL_SUNK: u32 = 12u;
const CTRL_NONFINITE: u32 = 13u;
const CTRL_VMAX: u32 = 14u;
const CTRL_AMAX: u32 = 15u;
const CTRL_MEASMAX: u32 = 17u;
const CTRL_CONTACTS: u32 = 18u;
const CTRL_KAPMAX: u32 = 19u;

// Elements one `reduce` workgroup sums (256 threads x 8).
const REDUCE_ELEMS: u32 = 2048u;

// A static obstacle. Rust twin: gpu::layout::GpuObstacle. kind 0: box (a = min, b = max),
// kind 1: sphere (a.xyz = centre, a.w = radius).
struct Obstacle {
    a: vec4<f32>,
    b: vec4<f32>,
    kind: u32,
    _p0: u32,
    _p1: u32,
    _p2: u32,
}

fn max3(q: vec3<f32>) -> f32 {
    return max(max(q.x, q.y), q.z);
}

// Signed distance to obstacle o (scene.rs Obstacle::sdf).
fn sdf(o: Obstacle, p: vec3<f32>) -> f32 {
    if (o.kind == 0u) {
        let lo = o.a.xyz;
        let hi = o.b.xyz;
        let c = (lo + hi) * 0.5;
        let e = (hi - lo) * 0.5;
        let q = abs(p - c) - e;
        return length(max(q, vec3<f32>(0.0))) + min(max3(q), 0.0);
    }
    return length(p - o.a.xyz) - o.a.w;
}

// Outward unit normal of the surface of obstacle o nearest to p (scene.rs Obstacle::normal).
fn sdf_normal(o: Obstacle, p: vec3<f32>) -> vec3<f32> {
    if (o.kind == 0u) {
        let lo = o.a.xyz;
        let hi = o.b.xyz;
        let r = p - (lo + hi) * 0.5;
        let q = abs(r) - (hi - lo) * 0.5;
        let s = select(vec3<f32>(1.0), vec3<f32>(-1.0), r < vec3<f32>(0.0));
        let outside = max(q, vec3<f32>(0.0));
        if (max3(outside) > 0.0) {
            return s * outside / length(outside);
        }
        var n = vec3<f32>(0.0);
        if (q.x >= q.y && q.x >= q.z) {
            n.x = s.x;
        } else if (q.y >= q.z) {
            n.y = s.y;
        } else {
            n.z = s.z;
        }
        return n;
    }
    let d = p - o.a.xyz;
    if (length(d) > 0.0) {
        return normalize(d);
    }
    return vec3<f32>(0.0, 0.0, 1.0);
}

// Linear thread id of a (x, y) dispatch of WG-wide groups.
fn thread_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * (nwg.x * WG);
}

fn grid_origin(u: SimUniforms) -> vec3<f32> {
    return vec3<f32>(u.origin_x, u.origin_y, u.origin_z);
}

// Integer cell coordinates, clamped to [1, dims-2] (grid.rs `coords`: floor((p - o) / cell)).
// NaN goes to 1 (the comparison is false), as glam's clamp does.
fn cell_coord(u: SimUniforms, p: vec3<f32>) -> vec3<u32> {
    let f = floor((p - grid_origin(u)) / u.cell);
    let lo = vec3<f32>(1.0);
    let hi = vec3<f32>(f32(u.nx), f32(u.ny), f32(u.nz)) - vec3<f32>(2.0);
    let a = select(lo, f, f >= lo);
    let b = select(hi, a, a <= hi);
    return vec3<u32>(b);
}

fn cell_index(u: SimUniforms, x: u32, y: u32, z: u32) -> u32 {
    return x + u.nx * (y + u.ny * z);
}

// First cell of row (dy, dz) of the 27 around c: cells first..first+3 are consecutive, so a
// row is the contiguous range cell_start[first]..cell_start[first + 3] (grid.rs `ranges`).
fn row_first(u: SimUniforms, c: vec3<u32>, dy: u32, dz: u32) -> u32 {
    return cell_index(u, c.x - 1u, c.y + dy - 1u, c.z + dz - 1u);
}

// Cubic spline, support h (kernel.rs CubicSpline).
fn cubic_w(g: GpuParams, r: f32) -> f32 {
    let q = r * g.inv_h;
    if (q <= 0.5) {
        return g.sigma * (6.0 * q * q * q - 6.0 * q * q + 1.0);
    }
    if (q <= 1.0) {
        let t = 1.0 - q;
        return 2.0 * g.sigma * t * t * t;
    }
    return 0.0;
}

fn cubic_dw(g: GpuParams, r: f32) -> f32 {
    let q = r * g.inv_h;
    if (q <= 0.5) {
        return g.sigma * g.inv_h * (18.0 * q * q - 12.0 * q);
    }
    if (q <= 1.0) {
        let t = 1.0 - q;
        return -6.0 * g.sigma * g.inv_h * t * t;
    }
    return 0.0;
}

// grad W at x = x_i - x_j, |x| = r (zero at r = 0).
// Whether the wall sample at q belongs to a no-slip face of the domain (outside it across a face
// whose bit is set in u.no_slip). Rust twin: physics::no_slip_wall.
fn no_slip_wall(u: SimUniforms, q: vec3<f32>) -> bool {
    let lo = q < vec3<f32>(u.dmin_x, u.dmin_y, u.dmin_z);
    let hi = q > vec3<f32>(u.dmax_x, u.dmax_y, u.dmax_z);
    let faces = select(0u, 1u, lo.x) | select(0u, 2u, hi.x) | select(0u, 4u, lo.y)
        | select(0u, 8u, hi.y) | select(0u, 16u, lo.z) | select(0u, 32u, hi.z);
    return (faces & u.no_slip) != 0u;
}

fn cubic_grad(u: SimUniforms, g: GpuParams, x: vec3<f32>, r: f32) -> vec3<f32> {
    if (r <= 1.0e-9 * u.h || r > u.h) {
        return vec3<f32>(0.0);
    }
    return x * (cubic_dw(g, r) / r);
}

// Seed kernels (kernel.rs SeedKernels).
fn poly6(u: SimUniforms, g: GpuParams, r: f32) -> f32 {
    if (r > u.h) {
        return 0.0;
    }
    let d = u.h * u.h - r * r;
    return g.poly6 * d * d * d;
}

fn spiky_grad(u: SimUniforms, g: GpuParams, x: vec3<f32>, r: f32) -> vec3<f32> {
    if (r <= 1.0e-9 * u.h || r > u.h) {
        return vec3<f32>(0.0);
    }
    let d = u.h - r;
    return x * (-g.spiky * d * d / r);
}

fn visc_laplacian(u: SimUniforms, g: GpuParams, r: f32) -> f32 {
    if (r > u.h) {
        return 0.0;
    }
    return g.visc_lap * (u.h - r);
}

// PCG-style hash (cpu/common.rs `hash`).
fn hash(x0: u32) -> u32 {
    let x = x0 * 747796405u + 2891336453u;
    let w = ((x >> ((x >> 28u) + 4u)) ^ x) * 277803737u;
    return (w >> 22u) ^ w;
}

// Cell of step t of the seed's capped scan (cpu/common.rs `neighbors_capped`).
fn capped_cell(u: SimUniforms, c: vec3<u32>, offset: u32, forward: bool, t: u32) -> u32 {
    var k = (offset + 27u - t) % 27u;
    if (forward) {
        k = (offset + t) % 27u;
    }
    return cell_index(u, c.x + k % 3u - 1u, c.y + (k / 3u) % 3u - 1u, c.z + k / 9u - 1u);
}

// Workgroups of a particle dispatch over n threads, split over (x, y) (GPU.md).
fn groups_xy(n: u32) -> vec2<u32> {
    let groups = (n + WG - 1u) / WG;
    if (groups <= 65535u) {
        return vec2<u32>(groups, 1u);
    }
    let y = (groups + 65534u) / 65535u;
    return vec2<u32>((groups + y - 1u) / y, y);
}
