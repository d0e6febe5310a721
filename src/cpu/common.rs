//! Shared helpers of the CPU stages, the twin of `shaders/common.wgsl`: the neighbour loops over
//! the 9 contiguous cell ranges, and the seed's capped scan from a random offset.

use crate::grid::Grid;
use crate::kernel::CubicSpline;
use crate::uniforms::SimUniforms;
use glam::{UVec3, Vec3, Vec4};

/// The sorted particle set of one kind (fluid or boundary) with its cell index.
#[derive(Clone, Copy)]
pub struct Set<'a> {
    /// Positions (w: boundary mass Ψ for the boundary set, unused for fluid).
    pub pos: &'a [Vec4],
    /// `cell_start` (n_cells + 1).
    pub start: &'a [u32],
}

/// Calls `f(j, x_ij, r)` for every particle `j` of `set` within the support of `x` (r < h),
/// including `x` itself when it is in the set.
#[inline]
pub fn neighbors(g: &Grid, h: f32, set: Set<'_>, x: Vec3, mut f: impl FnMut(usize, Vec3, f32)) {
    let h2 = h * h;
    for (a, b) in g.ranges(g.coords(x), set.start) {
        for j in a as usize..b as usize {
            let d = x - set.pos[j].truncate();
            let r2 = d.length_squared();
            if r2 < h2 {
                f(j, d, r2.sqrt());
            }
        }
    }
}

/// A 32-bit integer hash (PCG-style), shared with WGSL.
#[inline]
pub fn hash(mut x: u32) -> u32 {
    x = x.wrapping_mul(747796405).wrapping_add(2891336453);
    let w = ((x >> ((x >> 28).wrapping_add(4))) ^ x).wrapping_mul(277803737);
    (w >> 22) ^ w
}

/// The seed's capped neighbour search: scan the 27 cells starting at a random cell (hash of
/// particle id and step), forward for even ids and backward for odd ones, stopping after `cap`
/// neighbours within the support (self included). `cap == 0` scans everything.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn neighbors_capped(
    g: &Grid,
    h: f32,
    set: Set<'_>,
    x: Vec3,
    id: u32,
    step: u32,
    cap: u32,
    mut f: impl FnMut(usize, Vec3, f32),
) {
    if cap == 0 {
        neighbors(g, h, set, x, f);
        return;
    }
    let h2 = h * h;
    let c = g.coords(x);
    let offset = hash(id ^ hash(step)) % 27;
    let forward = id.is_multiple_of(2);
    let mut found = 0u32;
    for t in 0..27u32 {
        let k = if forward {
            (offset + t) % 27
        } else {
            (offset + 27 - t) % 27
        };
        let cell = UVec3::new(c.x + k % 3 - 1, c.y + (k / 3) % 3 - 1, c.z + k / 9 - 1);
        let id_c = g.id(cell) as usize;
        for j in set.start[id_c] as usize..set.start[id_c + 1] as usize {
            let d = x - set.pos[j].truncate();
            let r2 = d.length_squared();
            if r2 < h2 {
                f(j, d, r2.sqrt());
                found += 1;
                if found >= cap {
                    return;
                }
            }
        }
    }
}

/// Deterministic sum of per-particle values in f64 (fixed chunking, any thread count).
pub fn sum(values: &[f32]) -> f64 {
    use rayon::prelude::*;
    values
        .par_chunks(4096)
        .map(|c| c.iter().map(|&v| v as f64).sum::<f64>())
        .collect::<Vec<_>>()
        .iter()
        .sum()
}

/// Deterministic maximum.
pub fn max(values: &[f32]) -> f32 {
    use rayon::prelude::*;
    values.par_iter().copied().reduce(|| 0.0, f32::max)
}

/// What every neighbour stage reads besides its own fields: the uniforms, what follows from them
/// (grid, active count, fluid mass, support radius and its cubic spline), and the two sorted sets.
#[derive(Clone, Copy)]
pub struct Ctx<'a> {
    /// The step's uniforms.
    pub u: &'a SimUniforms,
    /// The cell grid of `u`.
    pub g: Grid,
    /// Active fluid particles.
    pub n: usize,
    /// Fluid particle mass.
    pub m: f32,
    /// Support radius.
    pub h: f32,
    /// The cubic spline with support `h`.
    pub k: CubicSpline,
    /// The fluid set.
    pub fluid: Set<'a>,
    /// The boundary set (w: Ψ).
    pub boundary: Set<'a>,
}

impl<'a> Ctx<'a> {
    /// The context of a stage over `fluid` and `boundary` under `u`.
    pub fn new(u: &'a SimUniforms, fluid: Set<'a>, boundary: Set<'a>) -> Ctx<'a> {
        Ctx {
            u,
            g: u.grid(),
            n: u.n as usize,
            m: u.mass,
            h: u.h,
            k: CubicSpline::new(u.h),
            fluid,
            boundary,
        }
    }

    /// Position of fluid particle `i`.
    #[inline]
    pub fn x(&self, i: usize) -> Vec3 {
        self.fluid.pos[i].truncate()
    }

    /// [`neighbors`] of `x` in the fluid set.
    #[inline]
    pub fn fluid_nbrs(&self, x: Vec3, f: impl FnMut(usize, Vec3, f32)) {
        neighbors(&self.g, self.h, self.fluid, x, f)
    }

    /// [`neighbors`] of `x` in the boundary set.
    #[inline]
    pub fn wall_nbrs(&self, x: Vec3, f: impl FnMut(usize, Vec3, f32)) {
        neighbors(&self.g, self.h, self.boundary, x, f)
    }

    /// The velocity divergence term of both DFSPH solves at fluid particle `i` (static walls),
    /// Σⱼ m (vᵢ − vⱼ)·∇Wᵢⱼ + Σₖ Ψₖ vᵢ·∇Wᵢₖ (fluid terms first, then walls), and the number of
    /// wall neighbours. Used by `divergence` and `pressure` (dfsph).
    pub fn velocity_divergence(&self, vel: &[Vec4], i: usize) -> (f32, u32) {
        let (m, k) = (self.m, self.k);
        let x = self.x(i);
        let vi = vel[i].truncate();
        let mut drho = 0.0f32;
        self.fluid_nbrs(x, |j, d, r| {
            drho += m * (vi - vel[j].truncate()).dot(k.grad(d, r))
        });
        let mut walls = 0u32;
        self.wall_nbrs(x, |j, d, r| {
            drho += self.boundary.pos[j].w * vi.dot(k.grad(d, r));
            walls += 1;
        });
        (drho, walls)
    }
}
