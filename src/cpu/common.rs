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

/// The neighbours of a list of points in one set, found once: for point `i`, the pairs
/// `start[i]..start[i + 1]` of `j` (the neighbour's index) and `d` (x_i − x_j in xyz, r in w), in
/// the order [`neighbors`] visits them, with the same floating-point values.
#[derive(Debug, Clone, Default)]
pub struct Pairs {
    start: Vec<u32>,
    j: Vec<u32>,
    d: Vec<Vec4>,
}

impl Pairs {
    /// Finds the neighbours in `set` of the `count` points `x(0..count)`.
    fn build(
        &mut self,
        g: &Grid,
        h: f32,
        set: Set<'_>,
        count: usize,
        x: impl Fn(usize) -> Vec3 + Sync,
    ) {
        use rayon::prelude::*;
        const CHUNK: usize = 1024;
        let chunks: Vec<(Vec<u32>, Vec<u32>, Vec<Vec4>)> = (0..count.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let (mut len, mut j, mut d) = (Vec::new(), Vec::new(), Vec::new());
                for i in c * CHUNK..((c + 1) * CHUNK).min(count) {
                    let before = j.len();
                    neighbors(g, h, set, x(i), |k, dx, r| {
                        j.push(k as u32);
                        d.push(dx.extend(r));
                    });
                    len.push((j.len() - before) as u32);
                }
                (len, j, d)
            })
            .collect();
        self.start.clear();
        self.j.clear();
        self.d.clear();
        self.start.push(0);
        let mut at = 0u32;
        for (len, j, d) in chunks {
            for l in len {
                at += l;
                self.start.push(at);
            }
            self.j.extend_from_slice(&j);
            self.d.extend_from_slice(&d);
        }
    }

    /// Calls `f(j, x_ij, r)` for every neighbour of point `i`.
    #[inline]
    fn each(&self, i: usize, mut f: impl FnMut(usize, Vec3, f32)) {
        for p in self.start[i] as usize..self.start[i + 1] as usize {
            let d = self.d[p];
            f(self.j[p] as usize, d.truncate(), d.w);
        }
    }

    /// The number of pairs held.
    pub fn len(&self) -> usize {
        self.j.len()
    }

    /// Whether no pair is held.
    pub fn is_empty(&self) -> bool {
        self.j.is_empty()
    }
}

/// The neighbour pairs of one step (the CPU backend's speed-up; the GPU scans the cells in
/// every pass): fluid–fluid, fluid–wall and wall–fluid, built once the particles are sorted and
/// valid until they move. Iterating them gives the stages exactly what scanning the cells
/// gives, pair for pair and in the same order, so results are bit-identical either way.
#[derive(Debug, Clone, Default)]
pub struct NeighborList {
    /// Fluid particle → fluid neighbours.
    pub fluid: Pairs,
    /// Fluid particle → wall neighbours.
    pub walls: Pairs,
    /// Wall particle → fluid neighbours.
    pub wall_fluid: Pairs,
    /// Whether the pairs are those of the present positions (built, and nothing moved since).
    valid: bool,
}

impl NeighborList {
    /// Builds the three lists for the sets of `ctx` (always by scanning the cells).
    pub fn build(&mut self, ctx: &Ctx<'_>) {
        let nb = ctx.u.n_boundary as usize;
        let (g, h) = (&ctx.g, ctx.h);
        self.fluid.build(g, h, ctx.fluid, ctx.n, |i| ctx.x(i));
        self.walls.build(g, h, ctx.boundary, ctx.n, |i| ctx.x(i));
        let bpos = ctx.boundary.pos;
        self.wall_fluid
            .build(g, h, ctx.fluid, nb, |b| bpos[b].truncate());
        self.valid = true;
    }

    /// The particles moved, appeared or went: the pairs no longer hold.
    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// The list while it holds the present positions.
    pub fn current(&self) -> Option<&NeighborList> {
        self.valid.then_some(self)
    }
}

/// What every neighbour stage reads besides its own fields: the uniforms, what follows from them
/// (grid, active count, fluid mass, support radius and its cubic spline), the two sorted sets,
/// and, on the CPU backend within a step, the step's [`NeighborList`].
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
    /// The neighbour pairs of these sets, when built: the `*_of` loops then read them instead of
    /// scanning the cells.
    pub list: Option<&'a NeighborList>,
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
            list: None,
        }
    }

    /// The same context, reading `list` (built for these sets) in its `*_of` loops, or scanning
    /// the cells with `None`.
    pub fn with_list(self, list: Option<&'a NeighborList>) -> Ctx<'a> {
        Ctx { list, ..self }
    }

    /// The fluid neighbours of fluid particle `i` (as [`Ctx::fluid_nbrs`] of its position).
    #[inline]
    pub fn fluid_of(&self, i: usize, f: impl FnMut(usize, Vec3, f32)) {
        match self.list {
            Some(l) => l.fluid.each(i, f),
            None => self.fluid_nbrs(self.x(i), f),
        }
    }

    /// The wall neighbours of fluid particle `i` (as [`Ctx::wall_nbrs`] of its position).
    #[inline]
    pub fn walls_of(&self, i: usize, f: impl FnMut(usize, Vec3, f32)) {
        match self.list {
            Some(l) => l.walls.each(i, f),
            None => self.wall_nbrs(self.x(i), f),
        }
    }

    /// The fluid neighbours of wall particle `b` (as [`Ctx::fluid_nbrs`] of its position).
    #[inline]
    pub fn fluid_of_wall(&self, b: usize, f: impl FnMut(usize, Vec3, f32)) {
        match self.list {
            Some(l) => l.wall_fluid.each(b, f),
            None => self.fluid_nbrs(self.boundary.pos[b].truncate(), f),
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
        let vi = vel[i].truncate();
        let mut drho = 0.0f32;
        self.fluid_of(i, |j, d, r| {
            drho += m * (vi - vel[j].truncate()).dot(k.grad(d, r))
        });
        let mut walls = 0u32;
        self.walls_of(i, |j, d, r| {
            drho += self.boundary.pos[j].w * vi.dot(k.grad(d, r));
            walls += 1;
        });
        (drho, walls)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::uniforms::grid_uniforms;

    /// The list gives every loop exactly what the cell scan gives: the same pairs, in the same
    /// order, with the same bits, for fluid–fluid, fluid–wall and wall–fluid.
    #[test]
    fn the_neighbor_list_replays_the_cell_scan_bit_for_bit() {
        let grid = Grid::covering(Vec3::ZERO, Vec3::splat(0.3), 0.04);
        let mut rng = 12345u32;
        let mut next = || {
            rng = hash(rng);
            rng as f32 / u32::MAX as f32 * 0.3
        };
        let mut sorted = |count: usize, w: f32| {
            let pts: Vec<Vec3> = (0..count)
                .map(|_| Vec3::new(next(), next(), next()))
                .collect();
            let mut idx: Vec<usize> = (0..count).collect();
            idx.sort_by_key(|&i| grid.cell_id(pts[i]));
            let pos: Vec<Vec4> = idx.iter().map(|&i| pts[i].extend(w)).collect();
            let nc = grid.num_cells() as usize;
            let mut start = vec![0u32; nc + 1];
            for p in &pos {
                start[grid.cell_id(p.truncate()) as usize + 1] += 1;
            }
            for c in 0..nc {
                start[c + 1] += start[c];
            }
            (pos, start)
        };
        let (fpos, fstart) = sorted(900, 0.0);
        let (bpos, bstart) = sorted(300, 0.5);
        let mut u = grid_uniforms(&grid, fpos.len());
        u.n_boundary = bpos.len() as u32;
        u.mass = 1.0;
        let fluid = Set {
            pos: &fpos,
            start: &fstart,
        };
        let boundary = Set {
            pos: &bpos,
            start: &bstart,
        };
        let scan = Ctx::new(&u, fluid, boundary);
        let mut list = NeighborList::default();
        list.build(&scan);
        let listed = scan.with_list(list.current());
        let collect = |c: &Ctx<'_>, which: u8, i: usize| {
            let mut out = Vec::new();
            let f = |j: usize, d: Vec3, r: f32| {
                out.push((j, d.to_array().map(f32::to_bits), r.to_bits()))
            };
            match which {
                0 => c.fluid_of(i, f),
                1 => c.walls_of(i, f),
                _ => c.fluid_of_wall(i, f),
            }
            out
        };
        let mut pairs = 0;
        for which in 0..3u8 {
            let count = if which == 2 { bpos.len() } else { fpos.len() };
            for i in 0..count {
                let a = collect(&scan, which, i);
                assert_eq!(a, collect(&listed, which, i), "loop {which}, point {i}");
                pairs += a.len();
            }
        }
        assert!(pairs > 10_000, "too few pairs to mean anything: {pairs}");
        assert_eq!(
            pairs,
            list.fluid.len() + list.walls.len() + list.wall_fluid.len()
        );
    }
}
