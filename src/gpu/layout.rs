//! `#[repr(C)]` Pod twins of the GPU-only structs in `shaders/common.wgsl` ([`GpuParams`],
//! [`Control`], [`GpuObstacle`], [`ScanParams`]); `uniforms::SimUniforms` is the fourth shared
//! struct. `tests/gpu_layout.rs` compares their sizes and field offsets with naga's layout.
//! Also builds them: [`GpuParams::new`] takes the kernel constants from `kernel.rs` and the
//! solver's from `physics.rs`, the code the CPU stages use, so both sides use the same bits.

use crate::backend::SolveSettings;
use crate::kernel::{Cohesion, CubicSpline, SeedKernels};
use crate::physics::Lattice;
use crate::physics::{
    CHEBYSHEV_DELAY, COARSE_ACCEPT, COARSE_TOL, DENSITY_WARM_START, DIVERGENCE_WARM_START,
    EMIT_CLEARANCE, JACOBI_OMEGA, MIN_DIVERGENCE_NEIGHBORS, SURFACE_GRADIENT,
    SURFACE_MIN_NEIGHBORS, alpha_floor, c_visc, visc_eta2,
};
use crate::scene::{Obstacle, v3};
use crate::uniforms::SimUniforms;
use bytemuck::{Pod, Zeroable};

/// Twin of WGSL `GpuParams` (uniform): per-step constants the CPU derives once.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
pub struct GpuParams {
    /// Emitter candidates uploaded this step.
    pub n_candidates: u32,
    /// Enabled sink boxes.
    pub n_sinks: u32,
    /// Obstacles.
    pub n_obstacles: u32,
    /// Particle capacity.
    pub capacity: u32,
    /// DFSPH minimum iterations.
    pub min_iters: u32,
    /// DFSPH maximum iterations.
    pub max_iters: u32,
    /// DFSPH density tolerance (fraction).
    pub density_tol: f32,
    /// DFSPH divergence tolerance (fraction of ρ0 per dt).
    pub divergence_tol: f32,
    /// Cubic spline σ = 8/(π h³).
    pub sigma: f32,
    /// 1/h.
    pub inv_h: f32,
    /// Seed poly6 constant.
    pub poly6: f32,
    /// Seed spiky constant.
    pub spiky: f32,
    /// Seed viscosity-Laplacian constant.
    pub visc_lap: f32,
    /// DFSPH α threshold.
    pub alpha_floor: f32,
    /// Akinci cohesion constant 32/(π h⁹).
    pub cohesion: f32,
    /// Akinci cohesion offset h⁶/64.
    pub cohesion_off: f32,
    /// Jacobi relaxation ω.
    pub omega: f32,
    /// Divergence warm-start weight.
    pub div_warm: f32,
    /// Emit clearance (m).
    pub clearance: f32,
    /// Free-surface neighbour threshold of the divergence solve.
    pub min_div_nbr: u32,
    /// Viscosity regulariser η² (m²).
    pub eta2: f32,
    /// 2(d+2)ν.
    pub c_visc: f32,
    /// 1/ρ0.
    pub inv_rho0: f32,
    /// Density warm-start weight.
    pub dens_warm: f32,
    /// The Chebyshev parameter t.
    pub cheb_t: f32,
    /// Jacobi iterations before the Chebyshev acceleration starts.
    pub cheb_delay: u32,
    /// Coarse lattice nodes along x (`physics::Lattice`).
    pub c_nx: u32,
    /// Coarse lattice nodes along y.
    pub c_ny: u32,
    /// Coarse lattice nodes along z.
    pub c_nz: u32,
    /// Coarse node spacing (m).
    pub c_spacing: f32,
    /// The value of one unit of the coarse operator's fixed-point entries ([`coarse_unit`]).
    pub c_unit_m: f32,
    /// One unit of the assembly's 32-bit fixed-point rows (`coarse_row_unit`).
    pub c_unit_r: f32,
    /// The smallest node weight of the coarse field.
    pub c_min_weight: f32,
    /// Relative residual the coarse solve stops at.
    pub c_tol: f32,
    /// Relative residual above which a coarse solve is dropped.
    pub c_accept: f32,
    /// The free-surface gradient threshold (`physics::SURFACE_GRADIENT`).
    pub surf_grad: f32,
    /// The free-surface neighbour threshold (`physics::SURFACE_MIN_NEIGHBORS`).
    pub surf_nbr: u32,
    /// The wall contact's gap (m, `physics::wall_contact`; negative: no contact).
    pub contact_gap: f32,
    /// The distance within which the wall contact acts (m, `physics::wall_contact`).
    pub contact_reach: f32,
}

/// One unit of the 64-bit fixed-point sums that assemble the coarse operator on the GPU. Each
/// particle adds products dr·gr of two sums of at most a few hundred terms m|∇W| (or Ψ|∇W|, with
/// wall weights ≤ ~1), so B = 800 m max|∇W| bounds each factor, and an entry, a sum of at most
/// 64 × 64 such products, stays under 2^12 B². The unit B² 2^-44 leaves the sum 2^6 of headroom
/// in 2^63, and resolves each product to ~1e-10 of itself.
pub fn coarse_unit(mass: f32, h: f32) -> f32 {
    let b = coarse_row_bound(mass, h);
    b * b * 2f32.powi(-44)
}

/// B of [`coarse_unit`]: a bound on each entry of a particle's rows, 800 m max|∇W|.
fn coarse_row_bound(mass: f32, h: f32) -> f32 {
    let grad_max = 2.0 * CubicSpline::new(h).sigma() / h;
    800.0 * mass * grad_max
}

/// One unit of the 32-bit fixed-point rows the GPU assembly sums in workgroup memory (integer
/// atomics): B 2^-30, so a row entry stays under 2^30 units (2× headroom in an i32), and each
/// added term is rounded by at most B 2^-31, about 1e-6 of a typical term m|∇W|.
pub fn coarse_row_unit(mass: f32, h: f32) -> f32 {
    coarse_row_bound(mass, h) * 2f32.powi(-30)
}

impl GpuParams {
    /// The constants of a step with uniforms `u`, from the code the CPU stages use
    /// (`kernel.rs`, `physics.rs`), so both sides use the same bits.
    pub fn new(
        u: &SimUniforms,
        solve: &SolveSettings,
        capacity: u32,
        counts: (u32, u32, u32),
    ) -> Self {
        let h = u.h;
        let cubic = CubicSpline::new(h);
        let [poly6, spiky, visc_lap] = SeedKernels::new(h).constants();
        let cohesion = Cohesion::new(h);
        let lat = Lattice::of(&u.grid(), h);
        let (contact_gap, contact_reach) = crate::physics::wall_contact(u).unwrap_or((-1.0, -1.0));
        GpuParams {
            n_candidates: counts.0,
            n_sinks: counts.1,
            n_obstacles: counts.2,
            capacity,
            min_iters: solve.min_iters,
            max_iters: solve.max_iters,
            density_tol: solve.density_tol,
            divergence_tol: solve.divergence_tol,
            sigma: cubic.sigma(),
            inv_h: cubic.inv_h(),
            poly6,
            spiky,
            visc_lap,
            alpha_floor: alpha_floor(u.mass, h),
            cohesion: cohesion.c,
            cohesion_off: cohesion.offset,
            omega: JACOBI_OMEGA,
            div_warm: DIVERGENCE_WARM_START,
            clearance: EMIT_CLEARANCE * u.dp,
            min_div_nbr: MIN_DIVERGENCE_NEIGHBORS,
            eta2: visc_eta2(h),
            c_visc: c_visc(u.viscosity),
            inv_rho0: 1.0 / u.rho0,
            dens_warm: DENSITY_WARM_START,
            cheb_t: solve.chebyshev_t,
            cheb_delay: CHEBYSHEV_DELAY,
            c_nx: lat.dims.x as u32,
            c_ny: lat.dims.y as u32,
            c_nz: lat.dims.z as u32,
            c_spacing: lat.spacing,
            c_unit_m: coarse_unit(u.mass, h),
            c_unit_r: coarse_row_unit(u.mass, h),
            c_min_weight: lat.min_weight(h),
            c_tol: COARSE_TOL as f32,
            c_accept: COARSE_ACCEPT as f32,
            surf_grad: SURFACE_GRADIENT,
            surf_nbr: SURFACE_MIN_NEIGHBORS,
            contact_gap,
            contact_reach,
        }
    }
}

/// Twin of WGSL `Control` (storage): solver control and the step's statistics, written by the
/// GPU and read back once per step ([`CONTROL_BYTES`]).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
pub struct Control {
    /// Active particles after emit / sink.
    pub n: u32,
    /// Next particle id.
    pub next_id: u32,
    /// The running solve has converged.
    pub converged: u32,
    /// Iterations of the running solve.
    pub iters: u32,
    /// Divergence iterations of this step.
    pub div_iters: u32,
    /// Density iterations of this step.
    pub dens_iters: u32,
    /// Final divergence error (fraction).
    pub div_err: f32,
    /// Final density error (fraction).
    pub dens_err: f32,
    /// Escape-guard corrections.
    pub escapes: u32,
    /// Speed clamps.
    pub clamps: u32,
    /// Emitted particles.
    pub emitted: u32,
    /// Rejected candidates.
    pub emit_blocked: u32,
    /// Particles removed by sinks.
    pub sunk: u32,
    /// Particles with NaN/Inf state.
    pub nonfinite: u32,
    /// Bits of the largest speed.
    pub v_max_bits: u32,
    /// Bits of the largest |a| (WCSPH).
    pub a_max_bits: u32,
    /// Measured mean compression at the start of the step (fraction).
    pub meas_err: f32,
    /// Bits of the largest measured compression.
    pub meas_max_bits: u32,
    /// Wall contacts.
    pub contacts: u32,
    /// Bits of the largest DFSPH κ at the start of the step.
    pub kappa_max_bits: u32,
}

/// The coarse solve's scalars at the start of `cvec`'s tail (`N_SCALARS` in coarse.wgsl),
/// before two partial sums per node workgroup and three per particle workgroup (the step
/// length's).
pub const COARSE_SCALARS: u64 = 10;
/// Of these, the best relative residual (`S_BEST`) and the iterations checked (`S_ITERS`).
pub const COARSE_S_BEST: u64 = 5;
/// See [`COARSE_S_BEST`].
pub const COARSE_S_ITERS: u64 = 8;
/// The step length of the last correction (`S_LAMBDA`, `cpu::coarse::step_lambda`).
pub const COARSE_S_LAMBDA: u64 = 9;
/// Threads per workgroup of the coarse solve's node steps (`NW` in coarse.wgsl).
pub const COARSE_NODE_GROUP: u64 = 256;
/// Threads per node of the coarse solve's node steps (`NL` in coarse.wgsl): the operator
/// products split a node's 49 stencil rows over them.
pub const COARSE_NODE_LANES: u64 = 4;

/// The workgroups of the coarse solve's node steps for `nodes` lattice nodes.
pub fn coarse_node_groups(nodes: u64) -> u64 {
    (nodes * COARSE_NODE_LANES).div_ceil(COARSE_NODE_GROUP)
}

/// The length of `cvec` for `nodes` lattice nodes and `capacity` particles: the solve's 11
/// vectors, its scalars, the partial sums of its dot products and of the step length's.
pub fn coarse_vec_len(nodes: u64, capacity: u64) -> u64 {
    11 * nodes + COARSE_SCALARS + 2 * coarse_node_groups(nodes) + 3 * capacity.div_ceil(256)
}

/// The size of [`Control`], what one step reads back (80 bytes).
pub const CONTROL_BYTES: u64 = std::mem::size_of::<Control>() as u64;

/// Twin of WGSL `Obstacle` (storage, 48 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
pub struct GpuObstacle {
    /// Box: min corner. Sphere: centre (xyz) and radius (w).
    pub a: [f32; 4],
    /// Box: max corner.
    pub b: [f32; 4],
    /// 0 box, 1 sphere.
    pub kind: u32,
    /// Padding.
    pub _p: [u32; 3],
}

impl GpuObstacle {
    /// The GPU form of an obstacle (the same f32 casts as `Obstacle::sdf`).
    pub fn new(o: &Obstacle) -> Self {
        match o {
            Obstacle::Box { min, max, .. } => {
                let (lo, hi) = (v3(min), v3(max));
                GpuObstacle {
                    a: lo.extend(0.0).into(),
                    b: hi.extend(0.0).into(),
                    kind: 0,
                    _p: [0; 3],
                }
            }
            Obstacle::Sphere { center, radius, .. } => {
                let c = v3(center);
                GpuObstacle {
                    a: c.extend(*radius as f32).into(),
                    b: [0.0; 4],
                    kind: 1,
                    _p: [0; 3],
                }
            }
        }
    }
}

/// Twin of WGSL `ScanParams` (uniform, 16 bytes): one level of the multi-level scan.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
pub struct ScanParams {
    /// Elements at this level.
    pub n: u32,
    /// Padding.
    pub _pad: [u32; 3],
}

/// The smallest f32 ≥ x (so `p as f64 >= x` ⇔ `p >= up(x)` for every f32 p).
pub fn f32_up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x { next_up(f) } else { f }
}

/// The largest f32 ≤ x.
pub fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) > x { -next_up(-f) } else { f }
}

fn next_up(f: f32) -> f32 {
    if f.is_nan() || f == f32::INFINITY {
        return f;
    }
    if f == 0.0 {
        return f32::from_bits(1);
    }
    let b = f.to_bits();
    f32::from_bits(if f > 0.0 { b + 1 } else { b - 1 })
}
