//! The formulas and constants both backends use, each written once: the equations of state, the
//! viscosity coefficient, the solver's relaxation and warm start, and the thresholds of the DFSPH
//! factor, the free-surface test and the emitter. The CPU stages call these; the GPU receives the
//! same values through `gpu::layout::GpuParams` (so both sides use the same bits). The kernels
//! and their constants are in [`crate::kernel`].

use crate::grid::Grid;
use crate::uniforms::SimUniforms;
use glam::{IVec3, UVec3, Vec3};

/// Tait exponent γ.
pub const TAIT_GAMMA: f32 = 7.0;

/// Viscosity regulariser η² = 0.01 h² (Morris 1997), as a fraction of h².
pub const VISC_ETA2: f32 = 0.01;

/// Relaxation of the projected Jacobi updates of both DFSPH solves. With ω = 1 the unclamped
/// iteration diverges in an odd-even mode on a hydrostatic column (measured: the maximum density
/// error grows from 0.1 % to 1.3 % in 30 iterations); ω = 0.5 converges monotonically.
pub const JACOBI_OMEGA: f32 = 0.5;

/// Warm-start weight of the divergence solve.
pub const DIVERGENCE_WARM_START: f32 = 0.5;

/// Warm-start weight of the density solve: each step starts from this fraction of the last
/// step's κ. A full warm start carries the column's pressure level, a low mode the Jacobi
/// iterations barely move and the mean-error stop barely sees, from step to step, and it swings
/// (measured, resting tank, CPU: bottom pressure 1253–2219 Pa around the exact 1880 Pa at
/// H/dp = 12 over 1 s; 0–8200 Pa within 0.07 s at H/dp = 24). Starting from 0.8 of it makes each
/// solve rebuild a fifth of the level from the current density: 1841–1862 Pa at 12 for 10 % more
/// iterations; at 24 it holds (1877–1915 Pa) together with the 0.01 % divergence tolerance, and
/// is path-dependent without it. 0.9 still swings at 24; SPlisHSPlasH uses 0.5 (steady too, but
/// 35 instead of 21 iterations at 12). docs/solver.
pub const DENSITY_WARM_START: f32 = 0.8;

/// Jacobi iterations of a solve before the Chebyshev acceleration starts (its weights count from
/// the first accelerated one): the first iterations settle the free-surface active set.
pub const CHEBYSHEV_DELAY: u32 = 2;

/// The two-level solve's node spacing, in supports h: trilinear hat functions on nodes 2h apart
/// (`cpu::coarse`).
pub const COARSE_SPACING_H: f32 = 2.0;
/// The reach of a coarse node's coupling in the Galerkin operator, in nodes per axis: a
/// particle's rows touch the 4 × 4 × 4 nodes around it, so two nodes up to 3 apart share one.
pub const COARSE_REACH: i32 = 3;
/// Entries per node of the coarse operator: the (2 [`COARSE_REACH`] + 1)³ nodes around it
/// (`shaders/coarse.wgsl` writes the same 343 as `CST`).
pub const COARSE_STENCIL: usize =
    ((2 * COARSE_REACH + 1) * (2 * COARSE_REACH + 1) * (2 * COARSE_REACH + 1)) as usize;

/// The coarse solve's relative residual (BiCGSTAB in f64) and its iteration cap; the coarse
/// systems of the resting tank took 10–12 iterations at H/dp = 24.
pub const COARSE_TOL: f64 = 1e-6;
/// See [`COARSE_TOL`].
pub const COARSE_MAX_ITERS: u32 = 500;
/// The GPU's coarse solve: BiCGSTAB iterations recorded per correction (each a chain of
/// dispatches that a converged solve turns into empty ones, `shaders/coarse.wgsl`). Its f32
/// iterations stop at [`COARSE_TOL`] or at this cap, with the best iterate.
pub const COARSE_GPU_ITERS: u32 = 32;
/// The coarse field's nodes: those whose hat function holds at least this fraction of a bulk
/// node's particle weight Σ_i φ_J(x_i) (the rest, nodes the field barely touches, are held at
/// 0). With every node of nonzero diagonal, M had near-null modes at the field's edge: at
/// H/dp = 48 BiCGSTAB ran to its cap and returned |x| ~ 1e7 at a small residual.
pub const COARSE_MIN_FILL: f32 = 1.0 / 16.0;

/// A coarse solve that ends above this relative residual is not applied: a kept operator is
/// rebuilt and solved once more, and if that fails too the Jacobi iterations go on alone. At
/// H/dp = 48 a kept operator once ran BiCGSTAB to its cap and returned |x| ~ 1e13.
pub const COARSE_ACCEPT: f64 = 1e-2;

/// The farthest a coarse correction may move a particle in its step, in supports h: the
/// correction is scaled back until its largest velocity change |Δv| dt is at most this
/// (`cpu::coarse::step_lambda`). The GPU's f32 BiCGSTAB once returned a correction whose
/// change was 1 000× the usual one at an energy the linear model called lower, and the dam
/// break at a/dp = 64 burst in that step (31 m/s).
pub const COARSE_TRUST_H: f32 = 0.2;

/// The coarse operator is kept from step to step until the fastest particle may have moved this
/// fraction of the node spacing since it was built (Σ dt · max |v|), or the coarse field's weight
/// on the nodes, Σ_i φ_J(x_i) over its particles, has changed by more than
/// [`COARSE_REBUILD_SET`] of its total (L1). The field's set changes in a start-up transient
/// while its size stays put: a rule on the particle count alone reused an operator built for
/// another set, and the resting tank at H/dp = 48 blew up at step 9.
pub const COARSE_REBUILD_DRIFT: f32 = 0.25;
/// See [`COARSE_REBUILD_DRIFT`].
pub const COARSE_REBUILD_SET: f32 = 0.02;

/// The Chebyshev parameter t = ((1 − √(1 − ρ²))/ρ)² = e^(−2 acosh(1/ρ)) of a relaxed Jacobi
/// iteration of spectral radius `rho` (0 ≤ ρ < 1; t = 0 at ρ = 0, plain Jacobi).
pub fn chebyshev_t(rho: f32) -> f32 {
    if rho <= 0.0 {
        return 0.0;
    }
    let s = (1.0 - (1.0 - rho * rho).max(0.0).sqrt()) / rho;
    s * s
}

/// The Chebyshev weight of iteration `it` (0-based): 1 for the first [`CHEBYSHEV_DELAY`], then
/// ω_j = 2 T_j(1/ρ) / (ρ T_{j+1}(1/ρ)) for j = it − delay + 1 ≥ 1, written with t =
/// [`chebyshev_t`] as (1 + t)(1 + tʲ)/(1 + tʲ⁺¹), which has no overflow: ω_1 = 2/(2 − ρ²),
/// falling towards 1 + t = 2/(1 + √(1 − ρ²)). The GPU's `cheb_omega` is the same formula.
pub fn chebyshev_omega(t: f32, it: u32) -> f32 {
    if it < CHEBYSHEV_DELAY || t <= 0.0 {
        return 1.0;
    }
    let j = (it - CHEBYSHEV_DELAY + 1) as f32;
    let tj = (j * t.ln()).exp();
    (1.0 + t) * (1.0 + tj) / (1.0 + tj * t)
}

/// The floor of the DFSPH factor's denominator, against (m σ / h)² (σ = 8/(π h³)): about 1 % of
/// a particle's in the bulk (23 in these units, the median over the stress seeds' scenes), so
/// that α is at most about 100× the bulk's. A particle alone between two walls (no fluid
/// neighbour, its walls' gradients cancelling) had a denominator of 1e-3, an α 23 000× the
/// bulk's, and a κ that the walls' extrapolated pressure carried to the particles beside
/// them, which reached 150 m/s–∞ (stress seed 1674). Its Jacobi update is then under-relaxed,
/// not skipped.
pub const ALPHA_FLOOR: f32 = 0.25;

/// Particles with fewer fluid + wall neighbours than this are at the free surface: the
/// divergence solve leaves them alone.
pub const MIN_DIVERGENCE_NEIGHBORS: u32 = 20;

/// The free-surface test of stage `surface` (`cloud_mode = surface`): a particle is at the free
/// surface when h·|Σⱼ (m/ρⱼ)∇Wᵢⱼ + Σₖ (Ψₖ/ρ0)∇Wᵢₖ|, the gradient of the colour field with the
/// walls counted as liquid, exceeds this, or when it has fewer than [`SURFACE_MIN_NEIGHBORS`]
/// fluid and wall neighbours (a droplet, whose gradient cancels). Measured on the resting tank
/// at H/dp = 12 after 0.2 s: the top layer reads 0.84–1.03, the layer below 0.08–0.23, deeper
/// layers and those beside the walls at most 0.03.
pub const SURFACE_GRADIENT: f32 = 0.5;

/// Neighbours (fluid and wall) below which a particle counts as surface whatever its gradient.
pub const SURFACE_MIN_NEIGHBORS: u32 = 12;

/// The wall contact's gap of stage `integrate` (in dp): before the drift, a particle within
/// [`WALL_CONTACT_REACH`] of a wall face or an obstacle drifts into it only so far that its
/// centre stops this far from the surface (uₙ ≥ −max(d − gap, 0)/dt), and then keeps no velocity
/// into it: an inelastic contact, the tangential velocity kept. Particles already closer keep
/// their place but cannot approach further. DFSPH and WCSPH only ([`wall_contact`]).
pub const WALL_CONTACT_GAP: f32 = 0.1;

/// How far from a face the wall contact acts (in dp): less than the dp/2 at which resting fluid
/// sits, so that only fluid already closer than a resting layer (a film, a jet's tip: the dam
/// break's escapes started 0.04–0.15 dp from the face) is held. A particle farther away that
/// crosses in one step is left to the escape guard, and counted there. With a reach of 2 or
/// 0.45 dp, DFSPH at a forced dt of 0.1 s (`core::every_runtime_parameter_at_its_range_ends_runs`)
/// stacked the resting layers at the gap and diverged at every retry; at 0.3 it runs.
pub const WALL_CONTACT_REACH: f32 = 0.3;

/// The wall contact of stage `integrate` under `u`, (gap, reach) in m: [`WALL_CONTACT_GAP`] and
/// [`WALL_CONTACT_REACH`] dp for DFSPH and WCSPH; `None` for the seed method, which keeps the
/// 2016 project's guard alone so that it stays the baseline it was.
pub fn wall_contact(u: &SimUniforms) -> Option<(f32, f32)> {
    (u.method != 2).then_some((WALL_CONTACT_GAP * u.dp, WALL_CONTACT_REACH * u.dp))
}

/// Whether the wall sample at `q` belongs to a no-slip face of the domain under `u`: it lies
/// outside the domain across a face whose bit is set in `u.no_slip` (an edge or corner sample
/// when either face is). Obstacle samples lie inside the domain and are free-slip.
/// WGSL twin: `no_slip_wall` in `shaders/common.wgsl`.
#[inline]
pub fn no_slip_wall(u: &SimUniforms, q: glam::Vec3) -> bool {
    let (lo, hi) = (q.cmplt(u.dmin()), q.cmpgt(u.dmax()));
    let mut faces = 0u32;
    for k in 0..3 {
        faces |= (lo.test(k) as u32) << (2 * k) | (hi.test(k) as u32) << (2 * k + 1);
    }
    faces & u.no_slip != 0
}

/// An emitted particle's minimum distance from an existing one, in units of dp. At 0.7 a new
/// layer could be placed into splash coming back from a wall, compressed on arrival: the state
/// equation's energy of that overlap came out as speed (stress seeds 30980, WCSPH: kinetic energy
/// 1.8× its budget; 30253, DFSPH: 30 ρ0). At 0.9 a regular jet's layers (dp apart) still pass.
pub const EMIT_CLEARANCE: f32 = 0.9;

/// The Tait equation p = B((ρ/ρ0)^γ − 1), with ρ < ρ0 treated as ρ0 (p ≥ 0).
#[inline]
pub fn tait(u: &SimUniforms, rho: f32) -> f32 {
    let ratio = (rho / u.rho0).max(1.0);
    u.stiffness * (ratio.powf(TAIT_GAMMA) - 1.0)
}

/// The seed's linear equation of state p = k max(ρ − ρ0, 0).
#[inline]
pub fn seed_pressure(u: &SimUniforms, rho: f32) -> f32 {
    u.stiffness * (rho - u.rho0).max(0.0)
}

/// The pressure (Pa) of a particle of density `rho`, by method: DFSPH's κρ, WCSPH's Tait, the
/// seed's linear law (what a frame publishes).
#[inline]
pub fn pressure(u: &SimUniforms, rho: f32, kappa: f32) -> f32 {
    match u.method {
        0 => kappa * rho,
        1 => tait(u, rho),
        _ => seed_pressure(u, rho),
    }
}

/// The laminar viscosity coefficient 2(d + 2)ν of Morris 1997 (d = 3).
#[inline]
pub fn c_visc(nu: f32) -> f32 {
    2.0 * (3.0 + 2.0) * nu
}

/// The viscosity regulariser η² (m²) for support `h`.
#[inline]
pub fn visc_eta2(h: f32) -> f32 {
    VISC_ETA2 * h * h
}

/// The DFSPH factor's denominator floor ([`ALPHA_FLOOR`]) for particle mass `m` and support
/// `h`: α = ρ / max(denominator, floor).
#[inline]
pub fn alpha_floor(m: f32, h: f32) -> f32 {
    let scale = m * 8.0 / (std::f32::consts::PI * h * h * h * h);
    ALPHA_FLOOR * scale * scale
}

/// The iteration-count time-step rule (after SPlisHSPlasH's `cflMethod 2`, with a cap term):
/// after a DFSPH step, the larger of its two solves' iteration counts `k` scales the next time
/// step by this factor, and the factors multiply up to at most 1 (never beyond the CFL rule).
/// `k` at the cap `max`: ×0.5 (the solve did not converge); `k > max/2`: ×0.8; `k ≤ max/5`:
/// ×1.1; in between: unchanged.
#[inline]
pub fn dt_iteration_factor(k: u32, max: u32) -> f64 {
    if k >= max {
        0.5
    } else if 2 * k > max {
        0.8
    } else if 5 * k <= max {
        1.1
    } else {
        1.0
    }
}

/// The velocity damping rate c of the settle phase (`settle_time`, 1/s): the kick divides each
/// velocity by 1 + c·dt, so motion decays as e^(−c t) while the particles find their equilibrium.
pub const SETTLE_DAMPING: f64 = 10.0;

/// The smallest iteration-rule factor: the rule never cuts dt below this share of the CFL step
/// (the rollback's halving and `dt_min` still apply below it).
pub const DT_ITERATION_FACTOR_MIN: f64 = 1.0 / 64.0;

/// The coarse lattice of the two-level DFSPH solve (`coarse` stage) on a grid: nodes [`COARSE_SPACING_H`] supports apart from the grid's
/// origin, covering it with a node to spare on each side. Both backends build theirs from this.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Lattice {
    /// The position of node (0, 0, 0).
    pub origin: Vec3,
    /// The node spacing (m).
    pub spacing: f32,
    /// Nodes per axis.
    pub dims: IVec3,
}

impl Lattice {
    /// The lattice of grid `g` for support radius `h`.
    pub fn of(g: &Grid, h: f32) -> Self {
        let spacing = COARSE_SPACING_H * h;
        let extent = g.dims.as_vec3() * g.cell;
        Lattice {
            origin: g.origin,
            spacing,
            dims: (extent / spacing).ceil().as_ivec3() + IVec3::splat(2),
        }
    }

    /// Nodes in all.
    pub fn nodes(&self) -> usize {
        (self.dims.x * self.dims.y * self.dims.z) as usize
    }

    /// The lattice cells that hold grid `g`'s cells, for the GPU assembly's one workgroup per
    /// lattice cell: with the lattice on the grid's origin and its spacing k whole cells, cell L
    /// holds grid cells k L .. k L + k - 1 per axis, so ceil(dims / k) of them per axis
    /// (`shaders/coarse.wgsl` assumes k = 2: [`COARSE_SPACING_H`] supports, one cell each).
    pub fn cells_over(&self, g: &Grid) -> u32 {
        let k = (self.spacing / g.cell).round() as u32;
        debug_assert_eq!(
            k, 2,
            "coarse.wgsl's assembly takes two grid cells per lattice cell"
        );
        let c = (g.dims + UVec3::splat(k - 1)) / k;
        c.x * c.y * c.z
    }

    /// The smallest node weight Σ_i φ_J(x_i) of the coarse field: [`COARSE_MIN_FILL`] of a
    /// bulk node's, which carries (spacing/dp)³ particles (dp = h/2).
    pub fn min_weight(&self, h: f32) -> f32 {
        COARSE_MIN_FILL * (2.0 * self.spacing / h).powi(3)
    }
}
