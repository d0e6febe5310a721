//! The CPU reference backend: one file per stage, each the twin of `shaders/<stage>.wgsl`, and the
//! step recipe that calls them in the order of [`Features::stages`].
//!
//! Data-parallel with rayon; every stage writes per-particle outputs from fixed inputs and every
//! reduction uses fixed chunks, so results do not depend on the thread count.

pub mod cell_id;
pub mod cell_range;
pub mod common;
pub mod density;
pub mod dfsph_alpha;
pub mod divergence;
pub mod emit;
pub mod integrate;
pub mod pressure;
pub mod pressure_accel;
pub mod reorder;
pub mod seed_forces;
pub mod sink;
pub mod sort;
pub mod surface_normal;
pub mod surface_tension;
pub mod viscosity;
pub mod wall_pressure;

use crate::emit::SinkDef;
use crate::params::Method;
use crate::particles::Particles;
use crate::solver::{
    Backend, BackendReport, FLAG_ACCEL, FLAG_DRIFT, FLAG_KICK, Features, Frame, SimUniforms,
    SolveSettings, Statics,
};
use common::Set;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// Warm-start weight of the divergence solve (the density solve warm-starts fully).
pub const DIVERGENCE_WARM_START: f32 = 0.5;

/// The two DFSPH solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Solve {
    /// The divergence solve (velocity divergence).
    Divergence,
    /// The density solve (predicted density).
    Density,
}

/// Which total pressure field the walls extrapolate during a solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Total {
    /// DFSPH density solve: κ/ρ.
    Kappa,
    /// DFSPH divergence solve: κᵛ/ρ.
    KappaV,
    /// WCSPH: `pr` itself is the total p/ρ².
    Pr,
}

/// The wall pressure of a solve: what has been applied so far and the next total.
#[derive(Debug, Clone, Default)]
pub struct Wall {
    /// Total wall pressure p_k/ρ0² applied so far in this solve.
    pub applied: Vec<f32>,
    /// Scratch: the new total, then the change to apply.
    pub next: Vec<f32>,
}

impl Wall {
    /// Starts a solve: nothing applied yet.
    pub fn begin(&mut self) {
        self.applied.fill(0.0);
    }
}

/// The CPU backend's state: persistent particles, the static boundary, and per-step fields.
#[derive(Debug, Clone)]
pub struct CpuSolver {
    p: Particles,
    // static boundary, sorted by cell once
    // per-step fields (capacity-sized)
    /// Cell id per particle (sorted after `reorder`).
    pub cell: Vec<u32>,
    /// Sorted slot → previous index.
    pub order: Vec<u32>,
    counts: Vec<u32>,
    /// First sorted slot per cell (n_cells + 1).
    pub cell_start: Vec<u32>,
    /// Density ρ.
    pub density: Vec<f32>,
    /// Fluid neighbour count.
    pub nbr: Vec<u32>,
    /// DFSPH α.
    pub alpha: Vec<f32>,
    /// Pressure variable for `pressure_accel`.
    pub pr: Vec<f32>,
    /// Per-particle error of the last solver iteration.
    pub err: Vec<f32>,
    /// |a| of the last pressure_accel.
    pub amag: Vec<f32>,
    /// Non-pressure acceleration.
    pub accel: Vec<Vec4>,
    /// Surface normals.
    pub normal: Vec<Vec4>,
    /// Wall pressure state of the current solve.
    pub wall: Wall,
    /// The total pressure p/ρ² of the current solve, as the walls extrapolate it.
    pub prt: Vec<f32>,
    flags: Vec<u32>,
    remove: Vec<bool>,
    scratch: reorder::Scratch,
    saved: Option<Particles>,
}

impl CpuSolver {
    /// A backend for the given statics and initial particles.
    pub fn new(statics: &Statics, p: Particles) -> CpuSolver {
        let nc = statics.grid.num_cells() as usize;
        let nb = statics.boundary.len();
        let cap = p.capacity;
        CpuSolver {
            p,
            cell: vec![0; cap],
            order: vec![0; cap],
            counts: vec![0; nc + 1],
            cell_start: vec![0; nc + 1],
            density: vec![0.0; cap],
            nbr: vec![0; cap],
            alpha: vec![0.0; cap],
            pr: vec![0.0; cap],
            err: vec![0.0; cap],
            amag: vec![0.0; cap],
            accel: vec![Vec4::ZERO; cap],
            normal: vec![Vec4::ZERO; cap],
            wall: Wall {
                applied: vec![0.0; nb],
                next: vec![0.0; nb],
            },
            prt: vec![0.0; cap],
            flags: vec![0; cap],
            remove: vec![false; cap],
            saved: None,
            scratch: reorder::Scratch {
                pos: vec![Vec4::ZERO; cap],
                vel: vec![Vec4::ZERO; cap],
                id: vec![0; cap],
                f1: vec![0.0; cap],
                f2: vec![0.0; cap],
                cell: vec![0; cap],
            },
        }
    }

    /// The persistent particle state.
    pub fn particles(&self) -> &Particles {
        &self.p
    }

    /// The pressure (Pa) of particle `i` after the last step's solve.
    pub fn pressure(&self, u: &SimUniforms, i: usize) -> f32 {
        let rho = self.density[i];
        match u.method {
            0 => self.p.kappa[i] * rho,
            1 => pressure::tait(u, rho),
            _ => seed_forces::seed_pressure(u, rho),
        }
    }

    /// Runs the neighbourhood stages: `cell_id → sort → reorder → cell_range`.
    pub fn build_grid(&mut self, u: &SimUniforms) {
        cell_id::cell_id(u, &self.p.pos, &mut self.cell);
        sort::sort(u, &self.cell, &mut self.counts, &mut self.order);
        reorder::reorder(
            u,
            &self.order,
            reorder::Arrays {
                pos: &mut self.p.pos,
                vel: &mut self.p.vel,
                id: &mut self.p.id,
                kappa: &mut self.p.kappa,
                kappa_v: &mut self.p.kappa_v,
                cell: &mut self.cell,
            },
            &mut self.scratch,
        );
        cell_range::cell_range(u, &self.cell, &mut self.cell_start);
    }

    /// `wall_pressure` then `pressure_accel`: applies `pr` (a total or a Jacobi increment) to the
    /// velocities, with the walls contributing the change of their extrapolated total pressure
    /// since the last application in this solve.
    fn apply(&mut self, u: &SimUniforms, bnd: Set<'_>, total: Total, gravity: bool) {
        let n = self.p.n;
        let (rho, kap, kapv, pr) = (&self.density, &self.p.kappa, &self.p.kappa_v, &self.pr);
        self.prt[..n].par_iter_mut().enumerate().for_each(|(i, t)| {
            *t = match total {
                Total::Kappa => kap[i] / rho[i],
                Total::KappaV => kapv[i] / rho[i],
                Total::Pr => pr[i],
            }
        });
        let fluid = Set {
            pos: &self.p.pos,
            start: &self.cell_start,
        };
        wall_pressure::wall_pressure(
            u,
            fluid,
            bnd,
            &self.prt,
            &self.density,
            gravity,
            &mut self.wall.next,
        );
        let w = &mut self.wall;
        w.applied
            .par_iter_mut()
            .zip(w.next.par_iter_mut())
            .for_each(|(a, nx)| {
                let delta = *nx - *a;
                *a = *nx;
                *nx = delta;
            });
        pressure_accel::pressure_accel(
            u,
            fluid,
            bnd,
            &self.pr,
            &self.wall.next,
            &mut self.p.vel,
            &mut self.amag,
        );
    }

    /// One DFSPH solve after its warm start has been put in `pr`: applies the warm start, then
    /// alternates the predict stage (`divergence` or `pressure`) and `pressure_accel` until the mean
    /// error is at most the tolerance after at least the minimum iterations, or the maximum is
    /// reached. Returns the iterations and the final mean error.
    fn jacobi(
        &mut self,
        u: &SimUniforms,
        bnd: Set<'_>,
        which: Solve,
        solve: &SolveSettings,
    ) -> (u32, f64) {
        let n = self.p.n;
        let (total, gravity, tol) = match which {
            Solve::Divergence => (Total::KappaV, false, solve.divergence_tol),
            Solve::Density => (Total::Kappa, true, solve.density_tol),
        };
        self.wall.begin();
        self.apply(u, bnd, total, gravity);
        let mut it = 0;
        loop {
            self.predict(u, bnd, which);
            let err = mean(&self.err, n);
            if it >= solve.min_iters && err <= tol as f64 || it >= solve.max_iters {
                return (it, err);
            }
            self.apply(u, bnd, total, gravity);
            it += 1;
        }
    }

    /// The predict stage of a solve: `divergence`, or `pressure` (the density solve's iteration
    /// for dfsph, the Tait equation for wcsph).
    fn predict(&mut self, u: &SimUniforms, bnd: Set<'_>, which: Solve) {
        let fluid = Set {
            pos: &self.p.pos,
            start: &self.cell_start,
        };
        match which {
            Solve::Divergence => divergence::divergence(
                u,
                fluid,
                bnd,
                &self.p.vel,
                &self.density,
                &self.alpha,
                &self.nbr,
                divergence::Out {
                    kappa_v: &mut self.p.kappa_v,
                    pr: &mut self.pr,
                    err: &mut self.err,
                },
            ),
            Solve::Density => pressure::pressure(
                u,
                fluid,
                bnd,
                &self.p.vel,
                &self.density,
                &self.alpha,
                pressure::Out {
                    kappa: &mut self.p.kappa,
                    pr: &mut self.pr,
                    err: &mut self.err,
                },
            ),
        }
    }

    /// Runs `density` (after `build_grid`).
    pub fn compute_density(&mut self, u: &SimUniforms, statics: &Statics) {
        let fluid = Set {
            pos: &self.p.pos,
            start: &self.cell_start,
        };
        let bnd = Set {
            pos: &statics.boundary,
            start: &statics.boundary_start,
        };
        density::density(u, fluid, bnd, &self.p.id, &mut self.density, &mut self.nbr);
    }

    /// One full step: the recipe of [`Features::stages`].
    pub fn step_impl(
        &mut self,
        u0: &SimUniforms,
        f: &Features,
        solve: &SolveSettings,
        statics: &Statics,
        sinks: &[SinkDef],
        candidates: &[(Vec3, Vec3)],
    ) -> BackendReport {
        let mut u = *u0;
        u.n = self.p.n as u32;
        self.build_grid(&u);
        self.compute_density(&u, statics);
        let bnd = Set {
            pos: &statics.boundary,
            start: &statics.boundary_start,
        };
        self.solve(&u, f, solve, statics, sinks, candidates, bnd)
    }

    #[allow(clippy::too_many_arguments)]
    fn solve(
        &mut self,
        u: &SimUniforms,
        f: &Features,
        solve: &SolveSettings,
        statics: &Statics,
        sinks: &[SinkDef],
        candidates: &[(Vec3, Vec3)],
        bnd: Set<'_>,
    ) -> BackendReport {
        let u = *u;
        let n = self.p.n;
        let mut rep = BackendReport {
            finite: true,
            ..Default::default()
        };

        if f.method == Method::Dfsph {
            {
                let fluid = Set {
                    pos: &self.p.pos,
                    start: &self.cell_start,
                };
                dfsph_alpha::dfsph_alpha(&u, fluid, bnd, &self.density, &mut self.alpha);
            }
            // divergence solve: warm start, then Jacobi iterations
            let rho = &self.density;
            self.p.kappa_v[..n]
                .par_iter_mut()
                .zip(self.pr[..n].par_iter_mut())
                .enumerate()
                .for_each(|(i, (kv, pr))| {
                    *kv *= DIVERGENCE_WARM_START;
                    *pr = *kv / rho[i];
                });
            let (it, err) = self.jacobi(&u, bnd, Solve::Divergence, solve);
            rep.div_iters = it;
            rep.div_err = err;
        }

        // non-pressure accelerations
        let mut accel_flag = 0;
        if f.viscosity && f.method != Method::Seed {
            let fluid = Set {
                pos: &self.p.pos,
                start: &self.cell_start,
            };
            viscosity::viscosity(&u, fluid, &self.p.vel, &self.density, &mut self.accel);
            accel_flag = FLAG_ACCEL;
        }
        if f.surface_tension {
            let fluid = Set {
                pos: &self.p.pos,
                start: &self.cell_start,
            };
            surface_normal::surface_normal(&u, fluid, &self.density, &mut self.normal);
            surface_tension::surface_tension(
                &u,
                fluid,
                &self.density,
                &self.normal,
                &mut self.accel,
                accel_flag != 0,
            );
            accel_flag = FLAG_ACCEL;
        }

        match f.method {
            Method::Dfsph | Method::Wcsph => {
                let mut ku = u;
                ku.flags = FLAG_KICK | accel_flag;
                integrate::integrate(
                    &ku,
                    &statics.obstacles,
                    &self.accel,
                    &mut self.p.vel,
                    &mut self.p.pos,
                    &mut self.flags,
                );
                self.wall.begin();
                if f.method == Method::Dfsph {
                    // density solve: full warm start from the last step's κ, then Jacobi iterations
                    let (rho, kap) = (&self.density, &self.p.kappa);
                    self.pr[..n]
                        .par_iter_mut()
                        .enumerate()
                        .for_each(|(i, pr)| *pr = kap[i] / rho[i]);
                    let (it, err) = self.jacobi(&u, bnd, Solve::Density, solve);
                    rep.dens_iters = it;
                    rep.dens_err = err;
                } else {
                    self.predict(&u, bnd, Solve::Density);
                    rep.dens_err = mean(&self.err, n);
                    self.apply(&u, bnd, Total::Pr, true);
                    rep.a_max = common::max(&self.amag[..n]);
                }
                let mut du = u;
                du.flags = FLAG_DRIFT;
                integrate::integrate(
                    &du,
                    &statics.obstacles,
                    &self.accel,
                    &mut self.p.vel,
                    &mut self.p.pos,
                    &mut self.flags,
                );
            }
            Method::Seed => {
                let fluid = Set {
                    pos: &self.p.pos,
                    start: &self.cell_start,
                };
                seed_forces::seed_forces(
                    &u,
                    fluid,
                    bnd,
                    &self.p.id,
                    &self.p.vel,
                    &self.density,
                    &mut self.accel,
                );
                let mut su = u;
                su.flags = FLAG_KICK | FLAG_DRIFT | FLAG_ACCEL;
                integrate::integrate(
                    &su,
                    &statics.obstacles,
                    &self.accel,
                    &mut self.p.vel,
                    &mut self.p.pos,
                    &mut self.flags,
                );
                let rho0 = u.rho0;
                let d = &self.density;
                self.err[..n]
                    .par_iter_mut()
                    .enumerate()
                    .for_each(|(i, e)| *e = (d[i] - rho0).max(0.0) / rho0);
                rep.dens_err = mean(&self.err, n);
            }
        }
        rep.escapes = self.flags[..n]
            .iter()
            .filter(|&&f| f & integrate::ESCAPED != 0)
            .count() as u32;
        rep.clamps = self.flags[..n]
            .iter()
            .filter(|&&f| f & integrate::CLAMPED != 0)
            .count() as u32;

        if f.emitters && !candidates.is_empty() {
            let (a, r) = emit::emit(
                &u,
                &self.cell_start,
                &statics.obstacles,
                candidates,
                &mut self.p,
            );
            rep.emitted = a;
            rep.emit_blocked = r;
        }
        if f.sinks {
            let mut su = u;
            su.n = self.p.n as u32;
            sink::sink(&su, sinks, &self.p.pos, &mut self.remove);
            rep.sunk = self.p.compact(&self.remove[..self.p.n]) as u32;
        }

        // check: NaN/Inf and the speed maximum
        let n = self.p.n;
        let (finite, vmax) = self.p.pos[..n]
            .par_iter()
            .zip(&self.p.vel[..n])
            .map(|(x, v)| (x.is_finite() && v.is_finite(), v.truncate().length()))
            .reduce(|| (true, 0.0), |a, b| (a.0 && b.0, a.1.max(b.1)));
        rep.finite = finite && vmax.is_finite();
        rep.v_max = vmax;
        rep
    }
}

fn mean(err: &[f32], n: usize) -> f64 {
    if n == 0 {
        0.0
    } else {
        common::sum(&err[..n]) / n as f64
    }
}

/// Sorts boundary positions by cell (stable) and returns them with their `cell_start`.
pub fn sort_boundary(grid: &crate::grid::Grid, boundary: &[Vec3]) -> (Vec<Vec4>, Vec<u32>) {
    let nc = grid.num_cells() as usize;
    let nb = boundary.len();
    let u = grid_uniforms(grid, nb);
    let pos: Vec<Vec4> = boundary.iter().map(|p| p.extend(0.0)).collect();
    let mut cell = vec![0u32; nb];
    cell_id::cell_id(&u, &pos, &mut cell);
    let mut counts = vec![0u32; nc + 1];
    let mut order = vec![0u32; nb];
    sort::sort(&u, &cell, &mut counts, &mut order);
    let mut sorted = vec![Vec4::ZERO; nb];
    reorder::gather(&u, &order, &pos, &mut sorted);
    let sorted_cells: Vec<u32> = order.iter().map(|&o| cell[o as usize]).collect();
    let mut start = vec![0u32; nc + 1];
    cell_range::cell_range(&u, &sorted_cells, &mut start);
    (sorted, start)
}

/// Uniforms carrying only the grid and a count (for the one-off boundary stages).
pub fn grid_uniforms(g: &crate::grid::Grid, n: usize) -> SimUniforms {
    let mut u: SimUniforms = bytemuck::Zeroable::zeroed();
    u.origin_x = g.origin.x;
    u.origin_y = g.origin.y;
    u.origin_z = g.origin.z;
    u.cell = g.cell;
    u.nx = g.dims.x;
    u.ny = g.dims.y;
    u.nz = g.dims.z;
    u.n_cells = g.num_cells() as u32;
    u.n = n as u32;
    u.n_boundary = n as u32;
    u.h = g.cell;
    u
}

impl Backend for CpuSolver {
    fn name(&self) -> &'static str {
        "cpu"
    }
    fn remake(&self, statics: &Statics, p: &Particles) -> Result<Box<dyn Backend>, String> {
        Ok(Box::new(CpuSolver::new(statics, p.clone())))
    }
    fn step(
        &mut self,
        u: &SimUniforms,
        f: &Features,
        solve: &SolveSettings,
        statics: &Statics,
        sinks: &[SinkDef],
        candidates: &[(Vec3, Vec3)],
    ) -> BackendReport {
        self.step_impl(u, f, solve, statics, sinks, candidates)
    }
    fn len(&self) -> usize {
        self.p.n
    }
    fn save(&mut self) {
        match &mut self.saved {
            Some(s) => s.clone_from(&self.p),
            None => self.saved = Some(self.p.clone()),
        }
    }
    fn restore_saved(&mut self) {
        if let Some(s) = &self.saved {
            self.p.clone_from(s);
        }
    }
    fn clear_warm_start(&mut self) {
        self.p.kappa.fill(0.0);
        self.p.kappa_v.fill(0.0);
    }
    fn frame(&mut self, u: &SimUniforms, out: &mut Frame) {
        let n = self.p.n;
        out.n = n;
        out.pos.clear();
        out.pos.extend_from_slice(&self.p.pos[..n]);
        out.vel.clear();
        out.vel.extend_from_slice(&self.p.vel[..n]);
        out.id.clear();
        out.id.extend_from_slice(&self.p.id[..n]);
        out.density.clear();
        out.density.extend_from_slice(&self.density[..n]);
        out.nbr.clear();
        out.nbr.extend_from_slice(&self.nbr[..n]);
        out.pressure.clear();
        out.pressure.extend((0..n).map(|i| self.pressure(u, i)));
    }
    fn load(&mut self, p: &Particles) {
        self.p.clone_from(p);
    }
}
