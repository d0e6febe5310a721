//! The CPU reference backend: one file per stage, each the twin of `shaders/<stage>.wgsl`, and
//! [`CpuSolver`], which interprets a step's [`Recipe`](crate::recipe::Recipe) pass by pass.
//!
//! Data-parallel with rayon; every stage writes per-particle outputs from fixed inputs and every
//! reduction uses fixed chunks, so results do not depend on the thread count.

pub mod cell_id;
pub mod cell_range;
pub mod chebyshev;
pub mod check;
pub mod coarse;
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
pub mod surface;
pub mod surface_normal;
pub mod surface_tension;
pub mod viscosity;
pub mod wall_pressure;

use crate::backend::{Backend, BackendReport, Frame, Statics, StepInput, Unmade};
use crate::particles::Particles;
use crate::physics::{DENSITY_WARM_START, DIVERGENCE_WARM_START};
use crate::recipe::{Pass, Phase, Solve, Total};
use crate::uniforms::{SimUniforms, grid_uniforms};
use common::{Ctx, NeighborList, Set};
use glam::{Vec3, Vec4};
use rayon::prelude::*;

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
    cursor: Vec<u32>,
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
    /// Free-surface flags (stage `surface`).
    pub surface: Vec<u32>,
    /// Wall pressure state of the current solve.
    pub wall: Wall,
    /// The total pressure p/ρ² of the current solve, as the walls extrapolate it.
    pub prt: Vec<f32>,
    /// The Chebyshev acceleration's state of the current solve.
    pub cheb: chebyshev::State,
    /// The index of the running solve iteration.
    iter: u32,
    /// The step's neighbour pairs (DFSPH only): built by `density`, invalidated when particles
    /// move, appear or go.
    nl: NeighborList,
    /// The two-level solve's coarse systems, one per solve (`dfsph_linear_solver = twolevel`).
    coarse: [coarse::Coarse; 2],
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
            cursor: vec![0; nc + 1],
            cell_start: vec![0; nc + 1],
            density: vec![0.0; cap],
            nbr: vec![0; cap],
            alpha: vec![0.0; cap],
            pr: vec![0.0; cap],
            err: vec![0.0; cap],
            amag: vec![0.0; cap],
            accel: vec![Vec4::ZERO; cap],
            normal: vec![Vec4::ZERO; cap],
            surface: vec![0; cap],
            wall: Wall {
                applied: vec![0.0; nb],
                next: vec![0.0; nb],
            },
            prt: vec![0.0; cap],
            cheb: chebyshev::State {
                x: vec![Vec4::ZERO; cap],
                d: vec![Vec4::ZERO; cap],
                bd: vec![0.0; nb],
            },
            iter: 0,
            nl: NeighborList::default(),
            coarse: Default::default(),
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
        crate::physics::pressure(u, self.density[i], self.p.kappa[i])
    }

    /// Runs the neighbourhood stages: `cell_id → cell_range → sort → reorder`.
    pub fn build_grid(&mut self, u: &SimUniforms) {
        for pass in [Pass::CellId, Pass::CellRange, Pass::Sort, Pass::Reorder] {
            self.grid_pass(u, pass);
        }
    }

    /// One neighbourhood pass (the others are no-ops here).
    fn grid_pass(&mut self, u: &SimUniforms, pass: Pass) {
        self.nl.invalidate();
        match pass {
            Pass::CellId => cell_id::cell_id(u, &self.p.pos, &mut self.cell),
            Pass::CellRange => cell_range::cell_range(u, &self.cell, &mut self.cell_start),
            Pass::Sort => sort::sort(
                u,
                &self.cell,
                &self.cell_start,
                &mut self.cursor,
                &mut self.order,
            ),
            Pass::Reorder => reorder::reorder(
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
            ),
            _ => {}
        }
    }

    /// Runs `density` (after `build_grid`), first finding the step's neighbour pairs for every
    /// later pass, for DFSPH only: its solve iterations read them dozens of times a step
    /// (measured 2.5–3.5× faster), while WCSPH's four passes a step did not pay for building
    /// them (6 % slower), and the seed's capped scans start at a random cell.
    pub fn compute_density(&mut self, u: &SimUniforms, statics: &Statics) {
        let fluid = Set {
            pos: &self.p.pos,
            start: &self.cell_start,
        };
        let bnd = Set {
            pos: &statics.boundary,
            start: &statics.boundary_start,
        };
        let ctx = Ctx::new(u, fluid, bnd);
        if u.method == 0 {
            self.nl.build(&ctx);
        } else {
            self.nl.invalidate();
        }
        let ctx = ctx.with_list(self.nl.current());
        density::density(&ctx, &self.p.id, &mut self.density, &mut self.nbr);
    }

    /// One full step: interprets `input.recipe` pass by pass; stops early, with
    /// `rep.interrupted`, when `input.interrupt` is raised before a pass or a solve iteration.
    pub fn step_impl(&mut self, input: &StepInput<'_>) -> BackendReport {
        let mut u = *input.u;
        u.n = self.p.n as u32;
        let mut rep = BackendReport {
            finite: true,
            ..Default::default()
        };
        for pass in &input.recipe.passes {
            if rep.interrupted || input.interrupted() {
                rep.interrupted = true;
                break;
            }
            self.run(&u, *pass, input, &mut rep);
        }
        rep
    }

    /// Runs one pass of the recipe.
    pub fn run(
        &mut self,
        u: &SimUniforms,
        pass: Pass,
        input: &StepInput<'_>,
        rep: &mut BackendReport,
    ) {
        let statics = input.statics;
        let bnd = Set {
            pos: &statics.boundary,
            start: &statics.boundary_start,
        };
        let n = self.p.n;
        let fluid = Set {
            pos: &self.p.pos,
            start: &self.cell_start,
        };
        let ctx = Ctx::new(u, fluid, bnd).with_list(self.nl.current());
        match pass {
            Pass::CellId | Pass::Sort | Pass::Reorder | Pass::CellRange => self.grid_pass(u, pass),
            Pass::Density => self.compute_density(u, statics),
            Pass::DfsphAlpha => dfsph_alpha::dfsph_alpha(&ctx, &self.density, &mut self.alpha),
            Pass::WarmStart(solve) => self.warm_start(solve),
            Pass::Coarse(solve) | Pass::CoarseStep(solve) => {
                let kappa = match solve {
                    Solve::Divergence => &mut self.p.kappa_v,
                    Solve::Density => &mut self.p.kappa,
                };
                let fields = coarse::Fields {
                    vel: &self.p.vel,
                    density: &self.density,
                    nbr: &self.nbr,
                };
                let c = &mut self.coarse[solve as usize];
                if matches!(pass, Pass::Coarse(_)) {
                    c.correct(&ctx, solve, fields, kappa, &mut self.pr);
                } else {
                    let lambda =
                        c.step_length(&ctx, solve, fields, &self.amag, kappa, &mut self.pr);
                    if lambda < 1.0 {
                        log::debug!("coarse {solve:?} correction scaled back to {lambda:.3}");
                    }
                }
            }
            Pass::ResetWalls => self.wall.begin(),
            Pass::WallPressure(total) => self.wall_pressure(u, bnd, total),
            Pass::PressureAccel => pressure_accel::pressure_accel(
                &ctx,
                &self.pr,
                &self.wall.next,
                &mut self.p.vel,
                &mut self.amag,
            ),
            Pass::ChebyshevStart(solve) => {
                let kappa = match solve {
                    Solve::Divergence => &self.p.kappa_v,
                    Solve::Density => &self.p.kappa,
                };
                chebyshev::start(n, &self.p.vel, kappa, &mut self.cheb);
            }
            Pass::Chebyshev(solve) => {
                let omega = crate::physics::chebyshev_omega(input.solve.chebyshev_t, self.iter);
                let kappa = match solve {
                    Solve::Divergence => &mut self.p.kappa_v,
                    Solve::Density => &mut self.p.kappa,
                };
                chebyshev::particles(omega, n, &mut self.p.vel, kappa, &mut self.cheb);
                let w = &mut self.wall;
                chebyshev::walls(omega, &w.next, &mut w.applied, &mut self.cheb.bd);
            }
            Pass::Predict(Solve::Divergence) => divergence::divergence(
                &ctx,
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
            // the one `pressure` stage: a density-solve iteration (dfsph) or Tait (wcsph)
            Pass::Predict(Solve::Density) | Pass::Tait => pressure::pressure(
                &ctx,
                &self.p.vel,
                &self.density,
                &self.alpha,
                pressure::Out {
                    kappa: &mut self.p.kappa,
                    pr: &mut self.pr,
                    err: &mut self.err,
                },
            ),
            Pass::Converged(solve) => {
                let err = mean(&self.err, n);
                match solve {
                    Solve::Divergence => rep.div_err = err,
                    Solve::Density => rep.dens_err = err,
                }
            }
            Pass::Iterate { solve, body } => self.iterate(u, solve, body, input, rep),
            Pass::Viscosity => {
                viscosity::viscosity(&ctx, &self.p.vel, &self.density, &mut self.accel)
            }
            Pass::SurfaceNormal => {
                surface_normal::surface_normal(&ctx, &self.density, &mut self.normal)
            }
            Pass::Surface => surface::surface(&ctx, &self.density, &self.nbr, &mut self.surface),
            Pass::SurfaceTension { add } => surface_tension::surface_tension(
                &ctx,
                &self.density,
                &self.normal,
                &mut self.accel,
                add,
            ),
            Pass::SeedForces => seed_forces::seed_forces(
                &ctx,
                &self.p.id,
                &self.p.vel,
                &self.density,
                &mut self.accel,
            ),
            Pass::Integrate(phase) => self.integrate(u, phase, statics, rep),
            Pass::Excess => {
                let (rho0, d) = (u.rho0, &self.density);
                self.err[..n]
                    .par_iter_mut()
                    .enumerate()
                    .for_each(|(i, e)| *e = (d[i] - rho0).max(0.0) / rho0);
                rep.dens_err = mean(&self.err, n);
                rep.meas_err = rep.dens_err;
                rep.meas_max = common::max(&self.err[..n]);
                if u.method == 0 {
                    rep.kappa_max = common::max(&self.p.kappa[..n]);
                }
                if u.method == 1 {
                    rep.a_max = common::max(&self.amag[..n]);
                }
            }
            Pass::Emit => {
                if !input.candidates.is_empty() {
                    self.nl.invalidate();
                    let (a, r) = emit::emit(
                        u,
                        &self.cell_start,
                        &statics.obstacles,
                        input.candidates,
                        &mut self.p,
                    );
                    rep.emitted = a;
                    rep.emit_blocked = r;
                }
            }
            Pass::Sink => {
                self.nl.invalidate();
                let mut su = *u;
                su.n = self.p.n as u32;
                sink::sink(&su, input.sinks, &self.p.pos, &mut self.remove);
                rep.sunk = self.p.compact(&self.remove[..self.p.n]) as u32;
            }
            Pass::Check => {
                (rep.finite, rep.v_max) = check::check(&self.p.pos, &self.p.vel, self.p.n)
            }
        }
    }

    /// A solve's warm start in `pr`: the last step's κᵛ or κ, each weighted, over ρ.
    fn warm_start(&mut self, solve: Solve) {
        let n = self.p.n;
        let rho = &self.density;
        match solve {
            Solve::Divergence => self.p.kappa_v[..n]
                .par_iter_mut()
                .zip(self.pr[..n].par_iter_mut())
                .enumerate()
                .for_each(|(i, (kv, pr))| {
                    *kv *= DIVERGENCE_WARM_START;
                    *pr = *kv / rho[i];
                }),
            Solve::Density => {
                self.p.kappa[..n]
                    .par_iter_mut()
                    .zip(self.pr[..n].par_iter_mut())
                    .enumerate()
                    .for_each(|(i, (k, pr))| {
                        *k *= DENSITY_WARM_START;
                        *pr = *k / rho[i];
                    });
            }
        }
    }

    /// `wall_pressure`: the walls' new total pressure, extrapolated from the fluid's `total`, and
    /// (in a solve) the change since the last application, left in `wall.next` for
    /// `pressure_accel`. WCSPH's total is applied whole.
    fn wall_pressure(&mut self, u: &SimUniforms, bnd: Set<'_>, total: Total) {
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
        let ctx = Ctx::new(u, fluid, bnd).with_list(self.nl.current());
        wall_pressure::wall_pressure(
            &ctx,
            &self.prt,
            &self.density,
            total.gravity(),
            &mut self.wall.next,
        );
        if total != Total::Pr {
            let w = &mut self.wall;
            w.applied
                .par_iter_mut()
                .zip(w.next.par_iter_mut())
                .for_each(|(a, nx)| {
                    let delta = *nx - *a;
                    *a = *nx;
                    *nx = delta;
                });
        }
    }

    /// A solve loop: runs `body` until its [`Pass::Converged`] finds the mean error at most the
    /// tolerance after at least the minimum iterations, or the maximum is reached. An iteration
    /// counts once its pressure has been applied.
    fn iterate(
        &mut self,
        u: &SimUniforms,
        solve: Solve,
        body: &[Pass],
        input: &StepInput<'_>,
        rep: &mut BackendReport,
    ) {
        let s = input.solve;
        let tol = f64::from(match solve {
            Solve::Divergence => s.divergence_tol,
            Solve::Density => s.density_tol,
        });
        let mut it = 0;
        loop {
            if input.interrupted() {
                rep.interrupted = true;
                return;
            }
            self.iter = it;
            for &pass in body {
                self.run(u, pass, input, rep);
                if let Pass::Converged(_) = pass {
                    let err = match solve {
                        Solve::Divergence => rep.div_err,
                        Solve::Density => rep.dens_err,
                    };
                    if it >= s.min_iters && err <= tol || it >= s.max_iters {
                        match solve {
                            Solve::Divergence => rep.div_iters = it,
                            Solve::Density => rep.dens_iters = it,
                        }
                        return;
                    }
                }
            }
            it += 1;
        }
    }

    /// `integrate` in `phase`; a drift counts the escape-guard corrections and speed clamps.
    fn integrate(
        &mut self,
        u: &SimUniforms,
        phase: Phase,
        statics: &Statics,
        rep: &mut BackendReport,
    ) {
        if phase.drifts() {
            self.nl.invalidate();
        }
        let mut pu = *u;
        pu.flags = phase.flags();
        integrate::integrate(
            &pu,
            &statics.obstacles,
            &self.accel,
            &mut self.p.vel,
            &mut self.p.pos,
            &mut self.flags,
        );
        if phase.drifts() {
            let n = self.p.n;
            let count = |bit| self.flags[..n].iter().filter(|&&f| f & bit != 0).count() as u32;
            rep.escapes = count(integrate::ESCAPED);
            rep.clamps = count(integrate::CLAMPED);
            rep.contacts = count(integrate::CONTACT);
        }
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
    let (order, start) = cell_order(grid, boundary);
    let sorted = order
        .iter()
        .map(|&i| boundary[i as usize].extend(0.0))
        .collect();
    (sorted, start)
}

/// The stable cell order of `pos` (stages `cell_id`, `cell_range`, `sort`): `order[j]` is the
/// index of the j-th point in cell order, and `start` the `cell_start` of that order.
pub fn cell_order(grid: &crate::grid::Grid, pos: &[Vec3]) -> (Vec<u32>, Vec<u32>) {
    let nc = grid.num_cells() as usize;
    let n = pos.len();
    let u = grid_uniforms(grid, n);
    let p4: Vec<Vec4> = pos.iter().map(|p| p.extend(0.0)).collect();
    let mut cell = vec![0u32; n];
    cell_id::cell_id(&u, &p4, &mut cell);
    let mut start = vec![0u32; nc + 1];
    cell_range::cell_range(&u, &cell, &mut start);
    let mut cursor = vec![0u32; nc + 1];
    let mut order = vec![0u32; n];
    sort::sort(&u, &cell, &start, &mut cursor, &mut order);
    (order, start)
}

impl Backend for CpuSolver {
    fn name(&self) -> &'static str {
        "cpu"
    }
    fn remake(&self, statics: &Statics, p: Particles) -> Result<Box<dyn Backend>, Box<Unmade>> {
        Ok(Box::new(CpuSolver::new(statics, p)))
    }
    fn step(&mut self, input: &StepInput<'_>) -> BackendReport {
        if !input.recipe.contains(|p| matches!(p, Pass::Coarse(_))) {
            // kept operators follow the particles only while the corrections run
            self.coarse.iter_mut().for_each(coarse::Coarse::invalidate);
        }
        self.step_impl(input)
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
        self.nl.invalidate();
        self.coarse.iter_mut().for_each(coarse::Coarse::invalidate);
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
        out.surface.clear();
        out.surface
            .extend(self.surface[..n].iter().map(|&s| s != 0));
        out.pressure.clear();
        out.pressure.extend((0..n).map(|i| self.pressure(u, i)));
    }
    fn load(&mut self, p: &Particles) {
        self.nl.invalidate();
        self.coarse.iter_mut().for_each(coarse::Coarse::invalidate);
        self.p.clone_from(p);
    }
}
