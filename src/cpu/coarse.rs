//! Stage `coarse`: the coarse-grid correction of the two-level DFSPH solve
//! (`dfsph_linear_solver = twolevel`), and the CPU twin of `shaders/coarse.wgsl`, which builds
//! the same operator afresh for every correction (this one keeps it while the particles barely
//! move) in 64-bit fixed point, and solves it in f32 as a chain of dispatches over all nodes.
//!
//! Relaxed Jacobi removes the error of a pressure field at the scale of a few particles quickly,
//! and its smooth part (a column's pressure level) at a rate that falls with the square of the
//! resolution: the iterations grow with it, and a mean-error stop is met while the level is still
//! wrong (docs/solver). This stage solves for the smooth part directly, once at the start of each
//! solve, before the Jacobi iterations clean up the rest.
//!
//! - **The coarse field.** Trilinear hat functions φ_J on nodes [`COARSE_SPACING_H`](crate::physics::COARSE_SPACING_H) supports
//!   apart: y = Δκ/ρ ≈ Σ_J δ_J φ_J(x), on the *interior* particles of the solve's active set (at
//!   least [`MIN_DIVERGENCE_NEIGHBORS`] fluid and wall neighbours, and κ > 0 or a positive
//!   residual). Elsewhere, the free surface and particles the fluid pulls apart, it is 0.
//! - **The operator** is the Galerkin product M = Pᵀ D G P of the solve's own stages: G y is the
//!   velocity change of `pressure_accel` (the walls' pressure extrapolated from the coarse field
//!   as `wall_pressure` does, Σ_f W (ρ_f/ρ0)² y_f / Σ_f W), and D v the residual change of
//!   `divergence` / `pressure`. Measured against the change the fine stages produce, Mδ agreed to
//!   0.02–0.5 % in density solves. M is a sum over particles of the outer products of each
//!   particle's rows of Pᵀ D and G P, which touch its 4 × 4 × 4 nodes, so a node couples to the
//!   7 × 7 × 7 around it. Nodes the field barely touches (less than [`COARSE_MIN_FILL`](crate::physics::COARSE_MIN_FILL) of a
//!   bulk node's weight Σ_i φ_J(x_i)) are held at 0. M is kept from step to step while the
//!   particles have moved less than [`COARSE_REBUILD_DRIFT`] of the node spacing and the field's
//!   node weights have changed by less than [`COARSE_REBUILD_SET`] (L1).
//! - **A correction** restricts the residual r (the predicted density error, or the velocity
//!   divergence, with the Jacobi stage's complementarity), solves M δ = −Pᵀ r / dtᵏ (k = 2 for
//!   the density solve, 1 for the divergence solve) with Jacobi-preconditioned BiCGSTAB in f64 to
//!   [`COARSE_TOL`], adds ρ P δ to κ, projected at κ ≥ 0, and leaves the applied change over ρ in
//!   `pr`, like a Jacobi iteration: the recipe's `wall_pressure` and `pressure_accel` apply it.
//!   A solve that ends above [`COARSE_ACCEPT`] is retried once on a fresh M, then dropped.
//! - **Its step length** ([`Coarse::step_length`], `Pass::CoarseStep`), once the correction is
//!   applied: a correction that raises the energy of the error, or moves a particle more than
//!   [`COARSE_TRUST_H`] h, is scaled back (the GPU's f32 BiCGSTAB can return one 1 000× too
//!   large, docs/solver).

use super::common::Ctx;
use crate::physics::Lattice;
use crate::physics::{
    COARSE_ACCEPT, COARSE_MAX_ITERS, COARSE_REACH, COARSE_REBUILD_DRIFT, COARSE_REBUILD_SET,
    COARSE_STENCIL, COARSE_TOL, COARSE_TRUST_H, MIN_DIVERGENCE_NEIGHBORS,
};
use crate::recipe::Solve;
use glam::{IVec3, Vec3, Vec4};
use rayon::prelude::*;

/// The reach of a node's coupling in nodes per axis, and the stencil's width and size.
const R: i32 = COARSE_REACH;
const W: i32 = 2 * R + 1;
const STENCIL: usize = COARSE_STENCIL;
/// The stencil's centre (the diagonal).
const CENTRE: usize = STENCIL / 2;
/// Particle chunks of the assembly, each summed into the rows its z-slab touches (a fixed count:
/// the sums do not depend on the thread count).
const CHUNKS: usize = 8;

/// The particle fields a correction reads.
#[derive(Clone, Copy)]
pub struct Fields<'a> {
    /// Velocities (after the solve's last pressure application).
    pub vel: &'a [Vec4],
    /// Summation density.
    pub density: &'a [f32],
    /// Fluid neighbour counts.
    pub nbr: &'a [u32],
}

/// One solve's coarse lattice, its operator and scratch.
#[derive(Debug, Clone, Default)]
pub struct Coarse {
    /// The lattice `m` was built on.
    lat: Lattice,
    /// Per particle: in the coarse field.
    inside: Vec<bool>,
    /// Per particle: the solve's residual (0 outside its active set).
    res: Vec<f32>,
    /// The operator, `STENCIL` entries per node.
    m: Vec<f64>,
    /// The nodes of the coarse field: a nonzero diagonal and at least [`COARSE_MIN_FILL`](crate::physics::COARSE_MIN_FILL) of a
    /// bulk node's weight (the rest are held at 0).
    active: Vec<u32>,
    /// Whether `m` holds an operator.
    built: bool,
    /// Σ φ_J over the particles of the field, per node, when `m` was built.
    built_weights: Vec<f64>,
    /// An upper bound on how far any particle moved since `m` was built (Σ dt · max |v|).
    drift: f32,
}

/// The trilinear base node and the 8 weights of a position.
#[inline]
fn hat(origin: Vec3, spacing: f32, x: Vec3) -> (IVec3, [f32; 8]) {
    let s = (x - origin) / spacing;
    let b = s.floor();
    let f = s - b;
    let mut w = [0.0f32; 8];
    for (c, wc) in w.iter_mut().enumerate() {
        let wx = if c & 1 != 0 { f.x } else { 1.0 - f.x };
        let wy = if c & 2 != 0 { f.y } else { 1.0 - f.y };
        let wz = if c & 4 != 0 { f.z } else { 1.0 - f.z };
        *wc = wx * wy * wz;
    }
    (b.as_ivec3(), w)
}

/// The offset of corner `c` (0..8) of a lattice cell.
#[inline]
fn corner(c: usize) -> IVec3 {
    IVec3::new((c & 1) as i32, ((c >> 1) & 1) as i32, ((c >> 2) & 1) as i32)
}

/// The position of entry `a` of a 4 × 4 × 4 (`w` = 4) or 3 × 3 × 3 block.
#[inline]
fn unflatten(a: usize, w: i32) -> IVec3 {
    let a = a as i32;
    IVec3::new(a % w, (a / w) % w, a / (w * w))
}

impl Coarse {
    fn node(&self, c: IVec3) -> usize {
        node_index(c, self.lat.dims)
    }

    fn n_nodes(&self) -> usize {
        self.lat.nodes()
    }

    /// Forgets the operator (the particles jumped: a rollback, a reload).
    pub fn invalidate(&mut self) {
        self.built = false;
    }

    /// One correction of the running solve: reads the particle fields, updates κ (or κᵛ) and
    /// writes the applied change over ρ to `pr` (0 outside the coarse field).
    pub fn correct(
        &mut self,
        ctx: &Ctx<'_>,
        solve: Solve,
        f: Fields<'_>,
        kappa: &mut [f32],
        pr: &mut [f32],
    ) {
        let n = ctx.n;
        self.residual(ctx, solve, f, kappa);
        let v_max = f.vel[..n]
            .par_iter()
            .map(|v| v.truncate().length())
            .reduce(|| 0.0, f32::max);
        self.drift += ctx.u.dt * v_max;
        let lat = Lattice::of(&ctx.g, ctx.h);
        let fresh = !self.built || self.lat != lat;
        let rebuilt = fresh
            || self.field_change(ctx) > f64::from(COARSE_REBUILD_SET)
            || self.drift > COARSE_REBUILD_DRIFT * lat.spacing;
        if rebuilt {
            self.build(ctx, f.density);
        }
        let b = self.restrict(ctx, solve);
        let mut x = vec![0.0f64; self.n_nodes()];
        let mut rel = self.solve(&b, &mut x);
        if rel > COARSE_ACCEPT && !rebuilt {
            // a kept operator that no longer fits: build it for this state and solve again
            self.build(ctx, f.density);
            rel = self.solve(&b, &mut x);
        }
        if rel > COARSE_ACCEPT {
            // no usable correction: the Jacobi iterations go on alone
            x.fill(0.0);
            self.built = false;
        }
        let Lattice {
            origin,
            spacing,
            dims,
        } = self.lat;
        let inside = &self.inside;
        kappa[..n]
            .par_iter_mut()
            .zip(pr[..n].par_iter_mut())
            .enumerate()
            .for_each(|(i, (kap, p))| {
                *p = 0.0;
                if !inside[i] {
                    return;
                }
                let (base, w) = hat(origin, spacing, ctx.x(i));
                let mut y = 0.0f64;
                for (c, wc) in w.iter().enumerate() {
                    let q = base + corner(c);
                    y += f64::from(*wc) * x[node_index(q, dims)];
                }
                let rho = f.density[i];
                let old = *kap;
                let new = (old + y as f32 * rho).max(0.0);
                *kap = new;
                *p = (new - old) / rho;
            });
    }

    /// The step length of the correction just applied (`Pass::CoarseStep`), for a solve whose
    /// residual r falls as κ rises, r′ = r − A d for the applied change d = Δκ/ρ (`pr`), with A
    /// positive (semi-)definite like a Laplacian. In A's energy norm the error after a fraction
    /// λ of it changes by −2λ d·r + λ² d·A d, so the correction is harmful once
    /// d·A d > 2 d·r. It is kept whole (λ = 1) unless so; a harmful one is scaled back to the
    /// minimiser λ = d·r / d·A d in [0, 1] (0 if d·A d ≤ 0). Both products come from the
    /// residual r′ of the particles of the coarse field, now that `wall_pressure` and
    /// `pressure_accel` have applied d, against r before it: d·A d = −d·(r′ − r). A multigrid
    /// correction may well raise |r| (its Jacobi iterations then smooth what it leaves) while it
    /// lowers the error, so the rule is on the energy, not on |r|. Writes the change still to
    /// apply over ρ, (λ − 1) d, to `pr` (0 everywhere when λ = 1), and the scaled κ, which
    /// lies between the old and the corrected one (so ≥ 0); returns λ.
    ///
    /// `amag` holds |Δv|/dt of the correction per particle (`pressure_accel`'s |a|): the
    /// correction is also scaled back so that no particle moves more than
    /// [`COARSE_TRUST_H`] h for it.
    pub fn step_length(
        &self,
        ctx: &Ctx<'_>,
        solve: Solve,
        f: Fields<'_>,
        amag: &[f32],
        kappa: &mut [f32],
        pr: &mut [f32],
    ) -> f64 {
        let (n, u) = (ctx.n, ctx.u);
        let a_max = amag[..n].par_iter().copied().reduce(|| 0.0, f32::max);
        let (inside, res) = (&self.inside, &self.res);
        let applied = &*pr;
        // d·r and d·(r′ − r) over the field
        let (dr, dd) = (0..n)
            .into_par_iter()
            .filter(|&i| inside[i])
            .map(|i| {
                let (drho, _) = ctx.velocity_divergence(f.vel, i);
                let now = match solve {
                    Solve::Density => f.density[i] + u.dt * drho - u.rho0,
                    Solve::Divergence => drho,
                };
                let d = f64::from(applied[i]);
                (d * f64::from(res[i]), d * f64::from(now - res[i]))
            })
            .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
        let lambda = step_lambda(dr, -dd, trust(u.h, u.dt, a_max));
        let back = (lambda - 1.0) as f32;
        kappa[..n]
            .par_iter_mut()
            .zip(pr[..n].par_iter_mut())
            .enumerate()
            .for_each(|(i, (kap, p))| {
                if back == 0.0 || !inside[i] {
                    *p = 0.0;
                    return;
                }
                let d = back * *p;
                *kap = (*kap + d * f.density[i]).max(0.0);
                *p = d;
            });
        lambda
    }

    /// Σ_i φ_J(x_i) over the particles of the coarse field, per node of the built lattice: how
    /// the field and its particles sit on the nodes, compared with the one `m` was built for.
    fn field_weights(&self, ctx: &Ctx<'_>) -> Vec<f64> {
        let mut out = vec![0.0f64; self.n_nodes()];
        for i in 0..ctx.n {
            if self.inside[i] {
                let (base, w) = hat(self.lat.origin, self.lat.spacing, ctx.x(i));
                for (c, wc) in w.iter().enumerate() {
                    out[self.node(base + corner(c))] += f64::from(*wc);
                }
            }
        }
        out
    }

    /// How far the coarse field's node weights moved from those `m` was built for: the L1
    /// change over their total (on the built lattice).
    fn field_change(&self, ctx: &Ctx<'_>) -> f64 {
        let (d, t) = self
            .field_weights(ctx)
            .iter()
            .zip(&self.built_weights)
            .fold((0.0, 0.0), |(d, t), (a, b)| (d + (a - b).abs(), t + b));
        d / t.max(1e-300)
    }

    /// The running solve's residual per particle (none where κ = 0 and the fluid expands, the
    /// Jacobi stage's complementarity) and the particles of the coarse field.
    fn residual(&mut self, ctx: &Ctx<'_>, solve: Solve, f: Fields<'_>, kappa: &[f32]) {
        let (n, u) = (ctx.n, ctx.u);
        self.res.resize(n, 0.0);
        self.inside.resize(n, false);
        self.res[..n]
            .par_iter_mut()
            .zip(self.inside[..n].par_iter_mut())
            .enumerate()
            .for_each(|(i, (res, ins))| {
                let (drho, walls) = ctx.velocity_divergence(f.vel, i);
                let interior = f.nbr[i] + walls >= MIN_DIVERGENCE_NEIGHBORS;
                let r = match solve {
                    Solve::Density => f.density[i] + u.dt * drho - u.rho0,
                    Solve::Divergence if interior => drho,
                    Solve::Divergence => 0.0,
                };
                let active = kappa[i] > 0.0 || r > 0.0;
                *ins = interior && active;
                *res = if active { r } else { 0.0 };
            });
    }

    /// Assembles M for the particles of `ctx` and the coarse field of the last
    /// [`Coarse::residual`].
    fn build(&mut self, ctx: &Ctx<'_>, density: &[f32]) {
        let (n, m, k, h) = (ctx.n, ctx.m, ctx.k, ctx.h);
        let g = ctx.g;
        self.lat = Lattice::of(&g, h);
        let Lattice {
            origin,
            spacing,
            dims,
        } = self.lat;
        let nn = self.n_nodes();
        let inside = &self.inside;
        let inv_rho0_2 = 1.0 / (ctx.u.rho0 * ctx.u.rho0);
        // each wall particle's extrapolated field as weights on the 3 × 3 × 3 nodes from
        // floor((x − h − origin) / spacing)
        let nb = ctx.u.n_boundary as usize;
        let walls: Vec<(IVec3, [f32; 27])> = (0..nb)
            .into_par_iter()
            .map(|b| {
                let xb = ctx.boundary.pos[b].truncate();
                let lo = ((xb - Vec3::splat(h) - origin) / spacing)
                    .floor()
                    .as_ivec3();
                let mut c = [0.0f32; 27];
                let mut sw = 0.0f32;
                ctx.fluid_of_wall(b, |f, _, r| {
                    let w = k.w(r);
                    sw += w;
                    if inside[f] {
                        let wf = w * density[f] * density[f] * inv_rho0_2;
                        let (base, hw) = hat(origin, spacing, ctx.x(f));
                        for (cn, wc) in hw.iter().enumerate() {
                            let l = base + corner(cn) - lo;
                            c[(l.x + 3 * (l.y + 3 * l.z)) as usize] += wf * *wc;
                        }
                    }
                });
                if sw > 0.0 {
                    c.iter_mut().for_each(|v| *v /= sw);
                }
                (lo, c)
            })
            .collect();
        let walls = &walls;
        let lo_of = |x: Vec3| {
            ((x - Vec3::splat(2.0 * h) - origin) / spacing)
                .floor()
                .as_ivec3()
        };
        let chunk = n.div_ceil(CHUNKS).max(1);
        // each chunk's rows: the z-slab of nodes its particles touch (particles are in cell
        // order, z slowest), as (first row, entries)
        let partial: Vec<(usize, Vec<f64>)> = (0..CHUNKS)
            .into_par_iter()
            .map(|c| {
                let range = c * chunk..((c + 1) * chunk).min(n);
                if range.is_empty() {
                    return (0, Vec::new());
                }
                let (zmin, zmax) = range.clone().fold((i32::MAX, i32::MIN), |(a, b), i| {
                    let z = lo_of(ctx.x(i)).z;
                    (a.min(z), b.max(z))
                });
                let first = (dims.x * dims.y * zmin.max(0)) as usize;
                let last = ((dims.x * dims.y * (zmax + 4).min(dims.z)) as usize).max(first);
                let mut mat = vec![0.0f64; (last - first) * STENCIL];
                for i in range {
                    let xi = ctx.x(i);
                    let lo = lo_of(xi);
                    // the rows of G P (gr) and of Pᵀ D (dr) of particle i over its 4 × 4 × 4
                    // nodes
                    let mut gr = [Vec3::ZERO; 64];
                    let mut dr = [Vec3::ZERO; 64];
                    let at = |c: IVec3| {
                        let l = c - lo;
                        (l.x + 4 * (l.y + 4 * l.z)) as usize
                    };
                    let add = |x: Vec3, v: Vec3, gr: &mut [Vec3; 64], dr: &mut [Vec3; 64]| {
                        let (b, w) = hat(origin, spacing, x);
                        for (cn, wc) in w.iter().enumerate() {
                            let l = at(b + corner(cn));
                            gr[l] -= v * *wc;
                            dr[l] += v * *wc;
                        }
                    };
                    let mut own = Vec3::ZERO;
                    ctx.fluid_of(i, |j, d, r| {
                        let gm = k.grad(d, r) * m;
                        own += gm;
                        if inside[j] && j != i {
                            add(ctx.x(j), gm, &mut gr, &mut dr);
                        }
                    });
                    ctx.walls_of(i, |b, d, r| {
                        let gk = k.grad(d, r) * ctx.boundary.pos[b].w;
                        own += gk;
                        let (wlo, wc) = &walls[b];
                        for (l, c) in wc.iter().enumerate() {
                            if *c != 0.0 {
                                gr[at(*wlo + unflatten(l, 3))] -= gk * *c;
                            }
                        }
                    });
                    if inside[i] {
                        add(xi, own, &mut gr, &mut dr);
                    }
                    for (a, da) in dr.iter().enumerate() {
                        if *da == Vec3::ZERO {
                            continue;
                        }
                        let na = lo + unflatten(a, 4);
                        if na.min_element() < 0 || na.cmpge(dims).any() {
                            continue;
                        }
                        let row = node_index(na, dims) - first;
                        let out = &mut mat[row * STENCIL..(row + 1) * STENCIL];
                        for (b, gb) in gr.iter().enumerate() {
                            if *gb != Vec3::ZERO {
                                let o = unflatten(b, 4) - unflatten(a, 4) + IVec3::splat(R);
                                out[(o.x + W * (o.y + W * o.z)) as usize] += f64::from(da.dot(*gb));
                            }
                        }
                    }
                }
                (first, mat)
            })
            .collect();
        self.m.clear();
        self.m.resize(nn * STENCIL, 0.0);
        for (first, mat) in &partial {
            let end = first * STENCIL + mat.len();
            self.m[first * STENCIL..end]
                .par_iter_mut()
                .zip(mat.par_iter())
                .for_each(|(o, v)| *o += v);
        }
        self.built_weights = self.field_weights(ctx);
        let min_weight = f64::from(self.lat.min_weight(h));
        let (m_ref, w_ref) = (&self.m, &self.built_weights);
        self.active = (0..nn as u32)
            .filter(|&r| {
                w_ref[r as usize] >= min_weight && m_ref[r as usize * STENCIL + CENTRE] != 0.0
            })
            .collect();
        self.built = true;
        self.drift = 0.0;
    }

    /// y = M x over the active nodes (x, y indexed by node).
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        let dims = self.lat.dims;
        let m = &self.m;
        let vals: Vec<f64> = self
            .active
            .par_iter()
            .map(|&r| {
                let r = r as usize;
                let c = unflatten_node(r, dims);
                let mut s = 0.0;
                for (st, v) in m[r * STENCIL..(r + 1) * STENCIL].iter().enumerate() {
                    if *v == 0.0 {
                        continue;
                    }
                    let q = c + unflatten(st, W) - IVec3::splat(R);
                    if q.min_element() >= 0 && q.cmplt(dims).all() {
                        s += v * x[node_index(q, dims)];
                    }
                }
                s
            })
            .collect();
        for (&r, v) in self.active.iter().zip(vals) {
            y[r as usize] = v;
        }
    }

    /// Solves M x = b to the relative residual [`COARSE_TOL`] (Jacobi-preconditioned BiCGSTAB:
    /// the walls' extrapolation makes M non-symmetric). Leaves the iterate of the smallest
    /// residual in `x` and returns that residual over |b| (0 for b = 0).
    fn solve(&mut self, b: &[f64], x: &mut [f64]) -> f64 {
        let nn = self.n_nodes();
        let act = &self.active;
        let dinv: Vec<f64> = (0..nn)
            .map(|r| {
                let d = self.m[r * STENCIL + CENTRE];
                if d != 0.0 { 1.0 / d } else { 0.0 }
            })
            .collect();
        let dot = |a: &[f64], b: &[f64]| {
            act.iter()
                .map(|&r| a[r as usize] * b[r as usize])
                .sum::<f64>()
        };
        x.fill(0.0);
        let bnorm = dot(b, b).sqrt();
        if bnorm == 0.0 {
            return 0.0;
        }
        let mut best = (1.0f64, x.to_vec());
        let mut r = b.to_vec();
        let r0 = r.clone();
        let (mut rho, mut alpha, mut omega) = (1.0f64, 1.0f64, 1.0f64);
        let [mut v, mut p, mut ph, mut s, mut sh, mut t] = std::array::from_fn(|_| vec![0.0; nn]);
        for _ in 0..COARSE_MAX_ITERS {
            let rho1 = dot(&r0, &r);
            if rho1 == 0.0 {
                break;
            }
            let beta = (rho1 / rho) * (alpha / omega);
            rho = rho1;
            for &q in act {
                let q = q as usize;
                p[q] = r[q] + beta * (p[q] - omega * v[q]);
                ph[q] = dinv[q] * p[q];
            }
            self.apply(&ph, &mut v);
            let r0v = dot(&r0, &v);
            if r0v == 0.0 {
                break;
            }
            alpha = rho / r0v;
            for &q in act {
                let q = q as usize;
                s[q] = r[q] - alpha * v[q];
                sh[q] = dinv[q] * s[q];
            }
            self.apply(&sh, &mut t);
            let tt = dot(&t, &t);
            omega = if tt > 0.0 { dot(&t, &s) / tt } else { 0.0 };
            for &q in act {
                let q = q as usize;
                x[q] += alpha * ph[q] + omega * sh[q];
                r[q] = s[q] - omega * t[q];
            }
            let rel = dot(&r, &r).sqrt() / bnorm;
            if rel < best.0 {
                best.0 = rel;
                best.1.copy_from_slice(x);
            }
            if !rel.is_finite() || rel <= COARSE_TOL || omega == 0.0 {
                break;
            }
        }
        x.copy_from_slice(&best.1);
        best.0
    }

    /// The restricted right-hand side −Pᵀ r / dtᵏ of the last [`Coarse::residual`].
    fn restrict(&self, ctx: &Ctx<'_>, solve: Solve) -> Vec<f64> {
        let dt = f64::from(ctx.u.dt);
        let scale = match solve {
            Solve::Density => dt * dt,
            Solve::Divergence => dt,
        };
        let mut b = vec![0.0f64; self.n_nodes()];
        for i in 0..ctx.n {
            if !self.inside[i] || self.res[i] == 0.0 {
                continue;
            }
            let (base, w) = hat(self.lat.origin, self.lat.spacing, ctx.x(i));
            for (c, wc) in w.iter().enumerate() {
                b[self.node(base + corner(c))] -= f64::from(*wc) * f64::from(self.res[i]) / scale;
            }
        }
        b
    }
}

/// The step length of a coarse correction d from d·r (`slope`), d·A d (`curvature`) and the
/// fraction of it that [`COARSE_TRUST_H`] allows (`trust`, [`trust`]) ([`Coarse::step_length`]):
/// on the energy, 1 unless it rises (curvature > 2 slope), then slope / curvature in [0, 1],
/// or 0 if the curvature is not positive; at most `trust`. `shaders/coarse.wgsl`
/// `step_length` is the same rule in f32.
pub fn step_lambda(slope: f64, curvature: f64, trust: f64) -> f64 {
    let energy = if curvature <= 2.0 * slope {
        1.0
    } else if curvature > 0.0 {
        (slope / curvature).clamp(0.0, 1.0)
    } else {
        0.0
    };
    energy.min(trust)
}

/// The largest fraction of a correction whose largest |Δv| is `a_max` dt that moves no particle
/// more than [`COARSE_TRUST_H`] h in a step of `dt`: 1 when it moves none that far.
pub fn trust(h: f32, dt: f32, a_max: f32) -> f64 {
    let reach = f64::from(COARSE_TRUST_H * h);
    let moved = f64::from(a_max) * f64::from(dt) * f64::from(dt);
    if moved > reach { reach / moved } else { 1.0 }
}

/// The index of lattice node `c` (x fastest, like the cell grid).
#[inline]
fn node_index(c: IVec3, dims: IVec3) -> usize {
    (c.x + dims.x * (c.y + dims.y * c.z)) as usize
}

/// The lattice coordinates of node `r`.
#[inline]
fn unflatten_node(r: usize, dims: IVec3) -> IVec3 {
    let r = r as i32;
    IVec3::new(r % dims.x, (r / dims.x) % dims.y, r / (dims.x * dims.y))
}
