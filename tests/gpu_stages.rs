//! Per-stage parity of the GPU shaders with their CPU twins on identical inputs (lavapipe in
//! CI): integer stages exactly, the stable sort exactly, float stages within STAGE_REL_TOL.
//! `every_pass_has_a_parity_case` enumerates the recipes' passes and names each one's case.
//! Each test builds a moving dam-break state on the CPU, uploads a stage's inputs, runs that one
//! GPU stage and compares its outputs with the CPU stage's.

mod common;

use common::{SOLVE, STAGE_REL_TOL, assert_close, ctx, plain_input, setup, xyz};
use glam::Vec4;
use sph_fluid::Method;
use sph_fluid::backend::{Backend, BackendReport, Statics};
use sph_fluid::cpu::common::{Ctx, Set};
use sph_fluid::cpu::integrate;
use sph_fluid::cpu::{self, CpuSolver};
use sph_fluid::gpu::GpuSolver;
use sph_fluid::gpu::layout::{self, Control};
use sph_fluid::gpu::stages::Pipe;
use sph_fluid::params::LinearSolver;
use sph_fluid::particles::Particles;
use sph_fluid::physics;
use sph_fluid::recipe::{Features, Pass, Phase, Solve, Total};
use sph_fluid::scene::Obstacle;
use sph_fluid::uniforms::{FLAG_ACCEL, FLAG_DRIFT, FLAG_KICK, SimUniforms};
use sph_fluid::validate::{CaseConfig, dam_break};

struct Fx {
    cpu: CpuSolver,
    gpu: GpuSolver,
    u: SimUniforms,
    statics: Statics,
    n: usize,
    nb: usize,
}

/// A dam break (a/dp = 12) advanced 15 CPU steps, the GPU solver built on the same state, and
/// the CPU grid + density of the next step.
fn fixture(method: Method, tweak: impl FnOnce(&mut SimUniforms)) -> Option<Fx> {
    fixture_of(dam_break::scene(&CaseConfig::new(method, 12)), tweak)
}

/// [`fixture`] on any scene.
fn fixture_of(scene: sph_fluid::Scene, tweak: impl FnOnce(&mut SimUniforms)) -> Option<Fx> {
    let c = ctx()?;
    let (sim, statics, p) = setup(scene);
    let mut cpu = CpuSolver::new(&statics, p);
    let dt = (sim.adaptive_dt()).min(1e-3) as f32;
    let mut u = sim.uniforms(dt);
    tweak(&mut u);
    let recipe = sim.features().recipe();
    for k in 0..15 {
        let mut uk = u;
        uk.step = k;
        let r = cpu.step(&plain_input(&uk, &recipe, &statics));
        assert!(r.finite);
    }
    let gpu = GpuSolver::new(c, &statics, cpu.particles()).expect("GPU solver");
    let n = cpu.particles().n;
    u.n = n as u32;
    let nb = statics.boundary.len();
    Some(Fx {
        cpu,
        gpu,
        u,
        statics,
        n,
        nb,
    })
}

impl Fx {
    /// Sorts on the CPU and uploads the sorted state and its grid to the GPU.
    fn sorted(&mut self) {
        self.cpu.build_grid(&self.u);
        self.cpu.compute_density(&self.u, &self.statics);
        let p = self.cpu.particles();
        let n = self.n;
        let warm: Vec<[f32; 2]> = (0..n).map(|i| [p.kappa[i], p.kappa_v[i]]).collect();
        self.gpu.write("pos", &p.pos[..n]).expect("GPU buffer I/O");
        self.gpu.write("vel", &p.vel[..n]).expect("GPU buffer I/O");
        self.gpu.write("id", &p.id[..n]).expect("GPU buffer I/O");
        self.gpu.write("warm", &warm).expect("GPU buffer I/O");
        self.gpu
            .write("cell_start", &self.cpu.cell_start)
            .expect("GPU buffer I/O");
        self.gpu
            .write("nbr", &self.cpu.nbr[..n])
            .expect("GPU buffer I/O");
    }
    /// [`Fx::sorted`], then uploads s = (ρ, 0, 0, 0) from the CPU's density; returns ρ.
    fn sorted_with_density(&mut self) -> Vec<f32> {
        self.sorted();
        let rho = self.cpu.density.clone();
        self.write_s(|i| [rho[i], 0.0, 0.0, 0.0]);
        rho
    }
    fn write_s(&self, f: impl Fn(usize) -> [f32; 4]) {
        let s: Vec<[f32; 4]> = (0..self.n).map(f).collect();
        self.gpu.write("s", &s).expect("GPU buffer I/O");
    }
    fn read_s(&self) -> Vec<[f32; 4]> {
        self.gpu.read("s", self.n).expect("GPU buffer I/O")
    }
    fn run(&mut self, pipe: Pipe, threads: usize) {
        let u = self.u;
        self.gpu
            .run_stage(pipe, &u, &SOLVE, threads as u32)
            .expect("GPU buffer I/O");
    }
    /// Compares the xyz of the GPU's vec4 buffer `buf` with the CPU's `cpu`.
    fn assert_vec4(&self, name: &str, buf: &str, cpu: &[Vec4]) {
        let gpu: Vec<Vec4> = self.gpu.read(buf, self.n).expect("GPU buffer I/O");
        assert_close(name, &xyz(&gpu), &xyz(cpu), STAGE_REL_TOL);
    }
    fn run_cell_range(&mut self) {
        let u = self.u;
        self.gpu.run_cell_range(&u, &SOLVE).expect("GPU buffer I/O");
    }
}

/// A copy of the fixture's sorted CPU state, so that a CPU stage can read it while the GPU runs.
struct Sorted {
    u: SimUniforms,
    p: Particles,
    start: Vec<u32>,
    bpos: Vec<Vec4>,
    bstart: Vec<u32>,
}

impl Sorted {
    /// The CPU stage context over the copy.
    fn ctx(&self) -> Ctx<'_> {
        let fluid = Set {
            pos: &self.p.pos,
            start: &self.start,
        };
        let bnd = Set {
            pos: &self.bpos,
            start: &self.bstart,
        };
        Ctx::new(&self.u, fluid, bnd)
    }
}

impl Fx {
    /// Copies the sorted CPU state (after [`Fx::sorted`]).
    fn copy(&self) -> Sorted {
        Sorted {
            u: self.u,
            p: self.cpu.particles().clone(),
            start: self.cpu.cell_start.clone(),
            bpos: self.statics.boundary.clone(),
            bstart: self.statics.boundary_start.clone(),
        }
    }
}

/// Stage `viscosity` on the CPU under `ctx`.
fn cpu_viscosity(ctx: &Ctx<'_>, vel: &[Vec4], rho: &[f32]) -> Vec<Vec4> {
    let mut acc = vec![Vec4::ZERO; ctx.n];
    cpu::viscosity::viscosity(ctx, vel, rho, &mut acc);
    acc
}

impl Fx {
    /// Sorts with density, runs stage `viscosity` on both backends and asserts that they match
    /// (as `name`); returns the density, the CPU copy and its accelerations.
    fn viscosity_matches(&mut self, name: &str) -> (Vec<f32>, Sorted, Vec<Vec4>) {
        let rho = self.sorted_with_density();
        let st = self.copy();
        let acc = cpu_viscosity(&st.ctx(), &st.p.vel, &rho);
        self.run(Pipe::Viscosity, self.n);
        self.assert_vec4(name, "accel", &acc);
        (rho, st, acc)
    }
}

fn col(s: &[[f32; 4]], k: usize) -> Vec<f32> {
    s.iter().map(|v| v[k]).collect()
}

#[test]
fn cell_id_matches_cpu() {
    let Some(mut fx) = fixture(Method::Dfsph, |_| {}) else {
        return;
    };
    let n = fx.n;
    let pos = fx.cpu.particles().pos.clone();
    fx.gpu.write("pos", &pos[..n]).expect("GPU buffer I/O");
    fx.gpu
        .write("cell_start", &vec![0u32; fx.cpu.cell_start.len()])
        .expect("GPU buffer I/O");
    fx.run(Pipe::CellId, n);
    let mut cell = vec![0u32; n];
    cpu::cell_id::cell_id(&fx.u, &pos, &mut cell);
    assert_eq!(fx.gpu.read::<u32>("cell", n).expect("GPU buffer I/O"), cell);
    let counts: Vec<u32> = fx
        .gpu
        .read("cell_start", fx.cpu.cell_start.len())
        .expect("GPU buffer I/O");
    let mut want = vec![0u32; counts.len()];
    cell.iter().for_each(|&c| want[c as usize] += 1);
    assert_eq!(counts, want);
    // cell_range: the scan of the counts is the CPU's cell_start
    fx.run_cell_range();
    fx.cpu.build_grid(&fx.u);
    assert_eq!(
        fx.gpu
            .read::<u32>("cell_start", counts.len())
            .expect("GPU buffer I/O"),
        fx.cpu.cell_start
    );
}

#[test]
fn sort_and_reorder_match_cpu() {
    let Some(mut fx) = fixture(Method::Dfsph, |_| {}) else {
        return;
    };
    let n = fx.n;
    let before = fx.cpu.particles().clone();
    let warm: Vec<[f32; 2]> = (0..n)
        .map(|i| [before.kappa[i], before.kappa_v[i]])
        .collect();
    fx.gpu
        .write("pos", &before.pos[..n])
        .expect("GPU buffer I/O");
    fx.gpu
        .write("vel", &before.vel[..n])
        .expect("GPU buffer I/O");
    fx.gpu.write("id", &before.id[..n]).expect("GPU buffer I/O");
    fx.gpu.write("warm", &warm).expect("GPU buffer I/O");
    fx.gpu
        .write("cell_start", &vec![0u32; fx.cpu.cell_start.len()])
        .expect("GPU buffer I/O");
    fx.run(Pipe::CellId, n);
    fx.run_cell_range();
    fx.run(Pipe::SortScatter, n);
    fx.run(Pipe::SortRank, n);
    fx.run(Pipe::ReorderPv, n);
    fx.run(Pipe::ReorderIw, n);
    fx.cpu.build_grid(&fx.u);
    // stable sort: the order is exactly the CPU's
    assert_eq!(
        fx.gpu.read::<u32>("order", n).expect("GPU buffer I/O"),
        fx.cpu.order[..n].to_vec()
    );
    let p = fx.cpu.particles();
    assert_eq!(
        fx.gpu.read_other::<Vec4>("pos", n).expect("GPU buffer I/O"),
        p.pos[..n].to_vec()
    );
    assert_eq!(
        fx.gpu.read_other::<Vec4>("vel", n).expect("GPU buffer I/O"),
        p.vel[..n].to_vec()
    );
    assert_eq!(
        fx.gpu.read_other::<u32>("id", n).expect("GPU buffer I/O"),
        p.id[..n].to_vec()
    );
    let w: Vec<[f32; 2]> = fx.gpu.read_other("warm", n).expect("GPU buffer I/O");
    assert_eq!(
        w.iter().map(|x| x[0]).collect::<Vec<_>>(),
        p.kappa[..n].to_vec()
    );
    assert_eq!(
        w.iter().map(|x| x[1]).collect::<Vec<_>>(),
        p.kappa_v[..n].to_vec()
    );
}

fn density_case(method: Method, cap: u32) {
    let Some(mut fx) = fixture(method, |u| u.seed_cap = cap) else {
        return;
    };
    fx.sorted();
    fx.run(Pipe::Density, fx.n);
    let s = fx.read_s();
    assert_close(
        &format!("density_{}_{cap}", method.name()),
        &col(&s, 0),
        &fx.cpu.density[..fx.n],
        STAGE_REL_TOL,
    );
    assert_eq!(
        fx.gpu.read::<u32>("nbr", fx.n).expect("GPU buffer I/O"),
        fx.cpu.nbr[..fx.n].to_vec()
    );
}

#[test]
fn density_matches_cpu() {
    density_case(Method::Dfsph, 0);
    density_case(Method::Seed, 0);
    density_case(Method::Seed, 12);
}

#[test]
fn dfsph_alpha_matches_cpu() {
    let Some(mut fx) = fixture(Method::Dfsph, |_| {}) else {
        return;
    };
    let rho = fx.sorted_with_density();
    fx.run(Pipe::DfsphAlpha, fx.n);
    let s = fx.read_s();
    let st = fx.copy();
    let p = &st.p;
    let mut alpha = vec![0.0; fx.n];
    cpu::dfsph_alpha::dfsph_alpha(&st.ctx(), &rho, &mut alpha);
    assert_close("dfsph_alpha", &col(&s, 1), &alpha, STAGE_REL_TOL);
    let kv: Vec<f32> = (0..fx.n)
        .map(|i| p.kappa_v[i] * physics::DIVERGENCE_WARM_START)
        .collect();
    let w: Vec<[f32; 2]> = fx.gpu.read("warm", fx.n).expect("GPU buffer I/O");
    assert_close(
        "dfsph_alpha_warm",
        &w.iter().map(|x| x[1]).collect::<Vec<_>>(),
        &kv,
        STAGE_REL_TOL,
    );
}

/// Divergence and the DFSPH pressure: one Jacobi predict on identical inputs.
fn solve_case(density: bool) {
    let Some(mut fx) = fixture(Method::Dfsph, |_| {}) else {
        return;
    };
    fx.sorted();
    let n = fx.n;
    let rho = fx.cpu.density.clone();
    let st = fx.copy();
    let (p, ctx) = (&st.p, st.ctx());
    let mut alpha = vec![0.0; n];
    cpu::dfsph_alpha::dfsph_alpha(&ctx, &rho, &mut alpha);
    fx.write_s(|i| [rho[i], alpha[i], 0.0, 0.0]);
    let (mut k, mut kv, mut pr, mut err) = (
        p.kappa.clone(),
        p.kappa_v.clone(),
        vec![0.0; n],
        vec![0.0; n],
    );
    if density {
        cpu::pressure::pressure(
            &ctx,
            &p.vel,
            &rho,
            &alpha,
            cpu::pressure::Out {
                kappa: &mut k,
                pr: &mut pr,
                err: &mut err,
            },
        );
        fx.run(Pipe::Pressure, n);
    } else {
        let nbr = fx.cpu.nbr.clone();
        cpu::divergence::divergence(
            &ctx,
            &p.vel,
            &rho,
            &alpha,
            &nbr,
            cpu::divergence::Out {
                kappa_v: &mut kv,
                pr: &mut pr,
                err: &mut err,
            },
        );
        fx.run(Pipe::Divergence, n);
    }
    let s = fx.read_s();
    let w: Vec<[f32; 2]> = fx.gpu.read("warm", n).expect("GPU buffer I/O");
    let name = if density {
        "pressure_dfsph"
    } else {
        "divergence"
    };
    let kk = if density { &k } else { &kv };
    assert_close(
        &format!("{name}_kappa"),
        &w.iter()
            .map(|x| x[usize::from(!density)])
            .collect::<Vec<_>>(),
        &kk[..n],
        STAGE_REL_TOL,
    );
    assert_close(&format!("{name}_pr"), &col(&s, 2), &pr[..n], STAGE_REL_TOL);
    assert_close(
        &format!("{name}_err"),
        &col(&s, 3),
        &err[..n],
        STAGE_REL_TOL,
    );
}

#[test]
fn divergence_matches_cpu() {
    solve_case(false);
}

#[test]
fn pressure_matches_cpu() {
    solve_case(true);
    // WCSPH: Tait
    let Some(mut fx) = fixture(Method::Wcsph, |_| {}) else {
        return;
    };
    let rho = fx.sorted_with_density();
    let n = fx.n;
    fx.run(Pipe::Pressure, n);
    let s = fx.read_s();
    let pr: Vec<f32> = (0..n)
        .map(|i| physics::tait(&fx.u, rho[i]) / (rho[i] * rho[i]))
        .collect();
    // Tait's (ρ/ρ0)^7 − 1 cancels near rest: an f32 ulp of the power (6e-8) against a range of
    // about 7 × 1e-3 is 1e-5 of the scale, where the two backends' powf differ by an ulp or two
    // (1.05e-5 on the dam break with its no-slip floor). 5 × STAGE_REL_TOL bounds that.
    assert_close("pressure_wcsph", &col(&s, 2), &pr, 5.0 * STAGE_REL_TOL);
}

/// wall_pressure `pr` (the WCSPH total, gravity, clamp) and pressure_accel on a WCSPH pressure
/// field.
#[test]
fn wall_pressure_and_pressure_accel_match_cpu() {
    let Some(mut fx) = fixture(Method::Wcsph, |_| {}) else {
        return;
    };
    fx.sorted();
    let n = fx.n;
    let rho = fx.cpu.density.clone();
    let pr: Vec<f32> = (0..n)
        .map(|i| physics::tait(&fx.u, rho[i]) / (rho[i] * rho[i]))
        .collect();
    fx.write_s(|i| [rho[i], 0.0, pr[i], 0.0]);
    let st = fx.copy();
    let (p, ctx) = (&st.p, st.ctx());
    let mut bpr = vec![0.0; fx.nb];
    cpu::wall_pressure::wall_pressure(&ctx, &pr, &rho, true, &mut bpr);
    fx.run(Pipe::WallPressurePr, fx.nb);
    let g: Vec<f32> = fx.gpu.read("bpr", fx.nb).expect("GPU buffer I/O");
    assert!(bpr.iter().any(|&x| x > 0.0), "walls must carry pressure");
    assert_close("wall_pressure_pr", &g, &bpr, STAGE_REL_TOL);
    let mut vel = p.vel.clone();
    let mut amag = vec![0.0; n];
    cpu::pressure_accel::pressure_accel(&ctx, &pr, &bpr, &mut vel, &mut amag);
    fx.run(Pipe::PressureAccel, n);
    let gv: Vec<Vec4> = fx.gpu.read("vel", n).expect("GPU buffer I/O");
    let dv_g: Vec<f32> = gv
        .iter()
        .zip(&p.vel)
        .flat_map(|(a, b)| (*a - *b).truncate().to_array())
        .collect();
    let dv_c: Vec<f32> = vel[..n]
        .iter()
        .zip(&p.vel)
        .flat_map(|(a, b)| (*a - *b).truncate().to_array())
        .collect();
    assert_close("pressure_accel_dv", &dv_g, &dv_c, STAGE_REL_TOL);
    assert_close(
        "pressure_accel_amag",
        &fx.gpu.read::<f32>("amag", n).expect("GPU buffer I/O"),
        &amag[..n],
        STAGE_REL_TOL,
    );
}

/// wall_pressure `kappa` (density solve: κ/ρ, gravity) and `kappa_v` (divergence solve: κᵛ/ρ,
/// no gravity) on a DFSPH state: the clamped total, and the change since the last application
/// (`bapplied` holds an earlier application, as inside a Jacobi solve), as `CpuSolver::apply`
/// forms them.
#[test]
fn wall_pressure_solves_match_cpu() {
    let Some(mut fx) = fixture(Method::Dfsph, |_| {}) else {
        return;
    };
    let rho = fx.sorted_with_density();
    let n = fx.n;
    let st = fx.copy();
    let (p, ctx) = (&st.p, st.ctx());
    for (key, pipe, kappa_v, gravity) in [
        ("wall_pressure.kappa", Pipe::WallPressureKappa, false, true),
        (
            "wall_pressure.kappa_v",
            Pipe::WallPressureKappaV,
            true,
            false,
        ),
    ] {
        let prt: Vec<f32> = (0..n)
            .map(|i| if kappa_v { p.kappa_v[i] } else { p.kappa[i] } / rho[i])
            .collect();
        let mut next = vec![0.0; fx.nb];
        cpu::wall_pressure::wall_pressure(&ctx, &prt, &rho, gravity, &mut next);
        assert!(
            next.iter().any(|&x| x > 0.0),
            "{key}: walls must carry pressure"
        );
        // an earlier application within the solve
        let applied: Vec<f32> = next
            .iter()
            .enumerate()
            .map(|(k, &x)| x * (0.25 + 0.5 * (k % 3) as f32))
            .collect();
        let delta: Vec<f32> = next.iter().zip(&applied).map(|(a, b)| a - b).collect();
        fx.gpu.write("bapplied", &applied).expect("GPU buffer I/O");
        fx.run(pipe, fx.nb);
        let tag = key.replace('.', "_");
        assert_close(
            &format!("{tag}_change"),
            &fx.gpu.read::<f32>("bpr", fx.nb).expect("GPU buffer I/O"),
            &delta,
            STAGE_REL_TOL,
        );
        assert_close(
            &format!("{tag}_total"),
            &fx.gpu
                .read::<f32>("bapplied", fx.nb)
                .expect("GPU buffer I/O"),
            &next,
            STAGE_REL_TOL,
        );
    }
}

/// `coarse`: one coarse-grid correction of each solve (residual, field, operator, BiCGSTAB,
/// prolongation) against `cpu::coarse`, which assembles and solves in f64: the corrected κ and
/// the applied change κ/ρ agree to the f32 coarse solve's accuracy, and the correction is not
/// empty.
#[test]
fn coarse_matches_cpu() {
    let Some(mut fx) = fixture(Method::Dfsph, |_| {}) else {
        return;
    };
    fx.sorted();
    let n = fx.n;
    let rho = fx.cpu.density.clone();
    let nbr = fx.cpu.nbr.clone();
    let st = fx.copy();
    let (p, ctx) = (&st.p, st.ctx());
    let warm0: Vec<[f32; 2]> = (0..n).map(|i| [p.kappa[i], p.kappa_v[i]]).collect();
    let fields = cpu::coarse::Fields {
        vel: &p.vel,
        density: &rho,
        nbr: &nbr,
    };
    for solve in [Solve::Density, Solve::Divergence] {
        let tag = format!("coarse_{solve:?}").to_lowercase();
        let k = usize::from(solve == Solve::Divergence);
        let (_, kappa, pr) = correct_both(&mut fx, &ctx, fields, &warm0, solve);
        // the f32 BiCGSTAB converged before its cap, to the CPU's f64 tolerance or near it
        let (best, iters) = (
            coarse_scalar(&fx, layout::COARSE_S_BEST),
            coarse_scalar(&fx, layout::COARSE_S_ITERS),
        );
        println!("{tag}: BiCGSTAB {iters} iterations, relative residual {best:.2e}");
        assert!(
            best <= 1e-5 && iters < physics::COARSE_GPU_ITERS as f32,
            "{tag}: the GPU coarse solve ended at {best:.2e} after {iters} iterations"
        );
        let moved = pr.iter().filter(|x| **x != 0.0).count();
        assert!(
            moved > n / 4,
            "{tag}: the CPU correction moved {moved} of {n} particles"
        );
        assert_kappa_and_pr(&fx, &tag, k, &kappa, &pr);
    }
}

/// One coarse correction of `solve` from the warm starts `warm0` (κ, κᵛ) and the fields `f`
/// on both backends: the GPU's `Pass::Coarse`, and the CPU's, whose state, κ and applied
/// change κ/ρ it returns.
fn correct_both(
    fx: &mut Fx,
    ctx: &Ctx<'_>,
    f: cpu::coarse::Fields<'_>,
    warm0: &[[f32; 2]],
    solve: Solve,
) -> (cpu::coarse::Coarse, Vec<f32>, Vec<f32>) {
    let n = fx.n;
    fx.gpu.write("warm", warm0).expect("GPU buffer I/O");
    fx.gpu.write("vel", &f.vel[..n]).expect("GPU buffer I/O");
    fx.write_s(|i| [f.density[i], 0.0, 0.0, 0.0]);
    let k = usize::from(solve == Solve::Divergence);
    let mut kappa: Vec<f32> = warm0.iter().map(|w| w[k]).collect();
    let mut pr = vec![0.0; n];
    let mut coarse = cpu::coarse::Coarse::default();
    coarse.correct(ctx, solve, f, &mut kappa, &mut pr);
    fx.gpu
        .run_pass(Pass::Coarse(solve), &fx.u, &SOLVE)
        .expect("GPU coarse pass");
    (coarse, kappa, pr)
}

/// Scalar `k` of the GPU's coarse solve (`cvec`'s tail, `gpu::layout::COARSE_S_*`).
fn coarse_scalar(fx: &Fx, k: u64) -> f32 {
    let nodes = physics::Lattice::of(&fx.statics.grid, fx.statics.grid.cell).nodes() as u64;
    let cvec: Vec<f32> = fx
        .gpu
        .read("cvec", layout::coarse_vec_len(nodes, fx.n as u64) as usize)
        .expect("GPU buffer I/O");
    cvec[(11 * nodes + k) as usize]
}

/// The GPU's κ (column `k` of `warm`) and its change still to apply (s.z) against the CPU's
/// `kappa` and `pr`.
fn assert_kappa_and_pr(fx: &Fx, tag: &str, k: usize, kappa: &[f32], pr: &[f32]) {
    let w: Vec<[f32; 2]> = fx.gpu.read("warm", fx.n).expect("GPU buffer I/O");
    let got: Vec<f32> = w.iter().map(|w| w[k]).collect();
    assert_close(&format!("{tag}_kappa"), &got, kappa, COARSE_REL_TOL);
    assert_close(
        &format!("{tag}_pr"),
        &col(&fx.read_s(), 2),
        pr,
        COARSE_REL_TOL,
    );
}

/// `coarse`'s step length (`Pass::CoarseStep`): a correction applied at 4× its size (walls
/// included) raises the energy of the error; both backends scale it back by the same λ, 1/4,
/// to the same κ and change still to apply (κ/ρ), from the same velocities; and to a tenth
/// when its |a| is raised so that the trust bound (`physics::COARSE_TRUST_H`) allows that.
#[test]
fn coarse_step_matches_cpu() {
    let Some(mut fx) = fixture(Method::Dfsph, |_| {}) else {
        return;
    };
    fx.sorted();
    let n = fx.n;
    let rho = fx.cpu.density.clone();
    let nbr = fx.cpu.nbr.clone();
    let st = fx.copy();
    let (p, ctx) = (&st.p, st.ctx());
    let warm0: Vec<[f32; 2]> = (0..n).map(|i| [p.kappa[i], p.kappa_v[i]]).collect();
    let fields = cpu::coarse::Fields {
        vel: &p.vel,
        density: &rho,
        nbr: &nbr,
    };
    for solve in [Solve::Density, Solve::Divergence] {
        let tag = format!("coarse_step_{solve:?}").to_lowercase();
        let k = usize::from(solve == Solve::Divergence);
        let (coarse, _, pr) = correct_both(&mut fx, &ctx, fields, &warm0, solve);
        // the correction at 4× its size, applied to the velocities with the walls' change
        let pr4: Vec<f32> = pr.iter().map(|x| 4.0 * x).collect();
        let kappa4: Vec<f32> = (0..n).map(|i| warm0[i][k] + pr4[i] * rho[i]).collect();
        let walls = |kap: &[f32]| {
            let prt: Vec<f32> = (0..n).map(|i| kap[i] / rho[i]).collect();
            let mut next = vec![0.0; fx.nb];
            let gravity = solve == Solve::Density;
            cpu::wall_pressure::wall_pressure(&ctx, &prt, &rho, gravity, &mut next);
            next
        };
        let kappa0: Vec<f32> = warm0.iter().map(|w| w[k]).collect();
        let bpr: Vec<f32> = walls(&kappa4)
            .iter()
            .zip(walls(&kappa0))
            .map(|(a, b)| a - b)
            .collect();
        let mut vel = p.vel.clone();
        let mut amag = vec![0.0; n];
        cpu::pressure_accel::pressure_accel(&ctx, &pr4, &bpr, &mut vel, &mut amag);
        let warm4: Vec<[f32; 2]> = (0..n)
            .map(|i| {
                let mut w = warm0[i];
                w[k] = kappa4[i];
                w
            })
            .collect();
        // as applied, then with |a| raised so that the trust bound allows a tenth of it
        let a_max = amag.iter().copied().fold(0.0, f32::max);
        let reach = physics::COARSE_TRUST_H * fx.u.h;
        let raise = reach / (0.1 * a_max * fx.u.dt * fx.u.dt);
        assert!(
            raise > 1.0,
            "{tag}: the applied correction is within the trust bound"
        );
        for (scale, expect) in [(1.0f32, 0.25), (raise, 0.1)] {
            let amag: Vec<f32> = amag.iter().map(|a| a * scale).collect();
            fx.gpu.write("warm", &warm4).expect("GPU buffer I/O");
            fx.gpu.write("vel", &vel[..n]).expect("GPU buffer I/O");
            fx.write_s(|i| [rho[i], 0.0, pr4[i], 0.0]);
            fx.gpu.write("amag", &amag[..n]).expect("GPU buffer I/O");
            let (mut kappa, mut pr) = (kappa4.clone(), pr4.clone());
            let fields = cpu::coarse::Fields {
                vel: &vel,
                density: &rho,
                nbr: &nbr,
            };
            let lambda = coarse.step_length(&ctx, solve, fields, &amag, &mut kappa, &mut pr);
            fx.gpu
                .run_pass(Pass::CoarseStep(solve), &fx.u, &SOLVE)
                .expect("GPU coarse step pass");
            let gpu_lambda = f64::from(coarse_scalar(&fx, layout::COARSE_S_LAMBDA));
            println!("{tag} (|a| × {scale:.3}): lambda CPU {lambda:.6}, GPU {gpu_lambda:.6}");
            // M is the Galerkin operator of the fine stages, so the correction is the energy
            // minimiser on the coarse field and 4× of it scales back to a quarter
            assert!(
                (lambda - expect).abs() < 0.01 * expect / 0.25,
                "{tag}: λ = {expect} expected, not {lambda}"
            );
            assert!(
                (gpu_lambda - lambda).abs() <= 1e-3 * lambda,
                "{tag}: λ GPU {gpu_lambda} against CPU {lambda}"
            );
            assert_kappa_and_pr(&fx, &tag, k, &kappa, &pr);
        }
    }
}

/// The tolerance of [`coarse_matches_cpu`]: the GPU's coarse solve runs in f32 to near the
/// relative residual of the CPU's f64 one, on an operator summed in another order (5e-6 on
/// lavapipe).
const COARSE_REL_TOL: f64 = 1e-4;

/// `chebyshev`: arming a solve, then combining an iteration (particles and walls) at an
/// accelerated iteration, against `cpu::chebyshev`, for both solves.
#[test]
fn chebyshev_matches_cpu() {
    let Some(mut fx) = fixture(Method::Dfsph, |_| {}) else {
        return;
    };
    fx.sorted_with_density();
    let (n, nb) = (fx.n, fx.nb);
    let p = fx.cpu.particles().clone();
    let it = 6;
    let omega = physics::chebyshev_omega(SOLVE.chebyshev_t, it);
    assert!(omega > 1.2, "an accelerated iteration (ω = {omega})");
    for (key, start, combine, kappa_v) in [
        (
            "chebyshev.kappa",
            Pipe::ChebyshevStartKappa,
            Pipe::ChebyshevKappa,
            false,
        ),
        (
            "chebyshev.kappa_v",
            Pipe::ChebyshevStartKappaV,
            Pipe::ChebyshevKappaV,
            true,
        ),
    ] {
        let tag = key.replace('.', "_");
        let kappa = if kappa_v { &p.kappa_v } else { &p.kappa };
        let mut st = cpu::chebyshev::State {
            x: vec![Vec4::ZERO; n],
            d: vec![Vec4::ZERO; n],
            bd: vec![0.0; nb],
        };
        let warm0: Vec<[f32; 2]> = (0..n).map(|i| [p.kappa[i], p.kappa_v[i]]).collect();
        fx.gpu.write("vel", &p.vel[..n]).expect("GPU buffer I/O");
        fx.gpu.write("warm", &warm0).expect("GPU buffer I/O");
        cpu::chebyshev::start(n, &p.vel, kappa, &mut st);
        fx.run(start, n);
        let x: Vec<Vec4> = fx.gpu.read("cheb_x", n).expect("GPU buffer I/O");
        assert!(x == st.x, "{tag}: armed with the warm-started state");
        // an iterate that moved from x_k, and a history Δ_k
        let mut vel = p.vel[..n].to_vec();
        let mut kap = kappa[..n].to_vec();
        for i in 0..n {
            let f = 1.0 + 0.01 * (i % 7) as f32;
            vel[i] = (vel[i].truncate() * f).extend(0.0);
            kap[i] = kap[i] * f + 1e-3;
            st.d[i] = Vec4::new(1e-3, -2e-3, 3e-3, 1e-4) * (i % 5) as f32;
        }
        let change: Vec<f32> = (0..nb).map(|k| 1e-3 * (k % 4) as f32).collect();
        let mut applied: Vec<f32> = (0..nb).map(|k| 2e-3 * (k % 3) as f32).collect();
        st.bd = (0..nb).map(|k| 5e-4 * (k % 5) as f32).collect();
        let warm: Vec<[f32; 2]> = (0..n)
            .map(|i| {
                if kappa_v {
                    [p.kappa[i], kap[i]]
                } else {
                    [kap[i], p.kappa_v[i]]
                }
            })
            .collect();
        fx.gpu.write("vel", &vel).expect("GPU buffer I/O");
        fx.gpu.write("warm", &warm).expect("GPU buffer I/O");
        fx.gpu.write("cheb_d", &st.d).expect("GPU buffer I/O");
        fx.gpu.write("bpr", &change).expect("GPU buffer I/O");
        fx.gpu.write("bapplied", &applied).expect("GPU buffer I/O");
        fx.gpu.write("bcheb", &st.bd).expect("GPU buffer I/O");
        // control has counted this iteration
        let ctrl = Control {
            iters: it + 1,
            ..Default::default()
        };
        fx.gpu.write("ctrl", &[ctrl]).expect("GPU buffer I/O");
        cpu::chebyshev::particles(omega, n, &mut vel, &mut kap, &mut st);
        cpu::chebyshev::walls(omega, &change, &mut applied, &mut st.bd);
        fx.run(combine, n);
        fx.run(Pipe::ChebyshevWalls, nb);
        fx.assert_vec4(&format!("{tag}_vel"), "vel", &vel);
        let w: Vec<[f32; 2]> = fx.gpu.read("warm", n).expect("GPU buffer I/O");
        let k = usize::from(kappa_v);
        let got: Vec<f32> = w.iter().map(|w| w[k]).collect();
        assert_close(&format!("{tag}_kappa"), &got, &kap, STAGE_REL_TOL);
        let x: Vec<Vec4> = fx.gpu.read("cheb_x", n).expect("GPU buffer I/O");
        let d: Vec<Vec4> = fx.gpu.read("cheb_d", n).expect("GPU buffer I/O");
        let w4 = |v: &[Vec4]| v.iter().map(|v| v.w).collect::<Vec<f32>>();
        assert_close(&format!("{tag}_x"), &xyz(&x), &xyz(&st.x), STAGE_REL_TOL);
        assert_close(&format!("{tag}_xw"), &w4(&x), &w4(&st.x), STAGE_REL_TOL);
        assert_close(&format!("{tag}_d"), &xyz(&d), &xyz(&st.d), STAGE_REL_TOL);
        assert_close(&format!("{tag}_dw"), &w4(&d), &w4(&st.d), STAGE_REL_TOL);
        let ga: Vec<f32> = fx.gpu.read("bapplied", nb).expect("GPU buffer I/O");
        let gd: Vec<f32> = fx.gpu.read("bcheb", nb).expect("GPU buffer I/O");
        assert_close(&format!("{tag}_walls"), &ga, &applied, STAGE_REL_TOL);
        assert_close(&format!("{tag}_walls_d"), &gd, &st.bd, STAGE_REL_TOL);
    }
}

/// The free-surface flags: the same on both backends, except where a particle's gradient lies
/// within rounding of the threshold.
#[test]
fn surface_matches_cpu() {
    let Some(mut fx) = fixture(Method::Dfsph, |_| {}) else {
        return;
    };
    let rho = fx.sorted_with_density();
    let n = fx.n;
    let nbr = fx.cpu.nbr[..n].to_vec();
    fx.gpu.write("nbr", &nbr).expect("GPU buffer I/O");
    let st = fx.copy();
    let ctx = st.ctx();
    let mut want = vec![0u32; n];
    cpu::surface::surface(&ctx, &rho, &nbr, &mut want);
    fx.run(Pipe::Surface, n);
    let got: Vec<u32> = fx.gpu.read("surface", n).expect("GPU buffer I/O");
    let differ: Vec<usize> = (0..n)
        .filter(|&i| got[i] != want[i])
        .filter(|&i| {
            let (grad, _) = cpu::surface::color_gradient(&ctx, &rho, i);
            (grad - sph_fluid::physics::SURFACE_GRADIENT).abs() > 1e-4
        })
        .collect();
    assert!(differ.is_empty(), "surface flags differ at {differ:?}");
    let flagged = want.iter().filter(|&&f| f == 1).count();
    assert!(
        flagged > 0 && flagged < n,
        "the fixture has surface and bulk ({flagged} of {n} flagged)"
    );
}

#[test]
fn viscosity_and_surface_tension_match_cpu() {
    let Some(mut fx) = fixture(Method::Dfsph, |u| {
        u.viscosity = 1e-3;
        u.xsph = 0.1;
        u.surface_tension = 0.05;
    }) else {
        return;
    };
    let n = fx.n;
    let (rho, st, mut acc) = fx.viscosity_matches("viscosity");
    let ctx = st.ctx();
    let mut nrm = vec![Vec4::ZERO; n];
    cpu::surface_normal::surface_normal(&ctx, &rho, &mut nrm);
    fx.run(Pipe::SurfaceNormal, n);
    fx.assert_vec4("surface_normal", "normal", &nrm);
    cpu::surface_tension::surface_tension(&ctx, &rho, &nrm, &mut acc, true);
    fx.run(Pipe::SurfaceTensionAdd, n);
    fx.assert_vec4("surface_tension", "accel", &acc);
    // without the viscosity pass it overwrites `accel`
    cpu::surface_tension::surface_tension(&ctx, &rho, &nrm, &mut acc, false);
    fx.run(Pipe::SurfaceTensionSet, n);
    fx.assert_vec4("surface_tension_set", "accel", &acc);
}

/// The viscosity against the no-slip faces: every face of the dam break's tank sticks; the
/// GPU matches the CPU, and the wall term changes the acceleration of the fluid at the walls
/// (so the test fails if either backend skips it).
#[test]
fn viscosity_with_no_slip_walls_matches_cpu() {
    let Some(mut fx) = fixture(Method::Dfsph, |u| {
        u.viscosity = 1e-3;
        u.no_slip = 0b11_1111;
    }) else {
        return;
    };
    let n = fx.n;
    let (rho, st, acc) = fx.viscosity_matches("viscosity, no-slip");
    let free = SimUniforms { no_slip: 0, ..st.u };
    let acc_free = cpu_viscosity(
        &Ctx {
            u: &free,
            ..st.ctx()
        },
        &st.p.vel,
        &rho,
    );
    let changed = (0..n)
        .filter(|&i| (acc[i] - acc_free[i]).length() > 1e-3 * acc_free[i].length().max(1e-3))
        .count();
    assert!(
        changed > 0 && changed < n,
        "the walls change the fluid at them only ({changed} of {n})"
    );
}

#[test]
fn seed_forces_matches_cpu() {
    for cap in [0, 12] {
        let Some(mut fx) = fixture(Method::Seed, |u| u.seed_cap = cap) else {
            return;
        };
        let rho = fx.sorted_with_density();
        let n = fx.n;
        let st = fx.copy();
        let mut acc = vec![Vec4::ZERO; n];
        cpu::seed_forces::seed_forces(&st.ctx(), &st.p.id, &st.p.vel, &rho, &mut acc);
        fx.run(Pipe::SeedForces, n);
        fx.assert_vec4(&format!("seed_forces_{cap}"), "accel", &acc);
    }
}

/// Integrates the sorted state with accelerations `acc(i)` on both sides: the CPU once per entry
/// of `flags`, the GPU once per entry of `pipes`; compares positions and velocities
/// (`{tag}_pos`, `{tag}_vel`) and the escape/clamp/contact flags, and returns the CPU's flags.
fn integrate_case(
    mut fx: Fx,
    tag: &str,
    acc: impl Fn(usize) -> Vec4,
    flags: &[u32],
    pipes: &[Pipe],
) -> Vec<u32> {
    fx.sorted();
    let n = fx.n;
    let p = fx.cpu.particles().clone();
    let acc: Vec<Vec4> = (0..n).map(acc).collect();
    fx.gpu.write("accel", &acc).expect("GPU buffer I/O");
    fx.write_s(|_| [1000.0, 0.0, 0.0, 0.0]);
    let (mut vel, mut pos, mut out) = (p.vel.clone(), p.pos.clone(), vec![0u32; n]);
    for &f in flags {
        let mut u = fx.u;
        u.flags = f;
        let obstacles = &fx.statics.obstacles;
        cpu::integrate::integrate(&u, obstacles, &acc, &mut vel, &mut pos, &mut out);
    }
    for &pipe in pipes {
        fx.run(pipe, n);
    }
    let gp: Vec<Vec4> = fx.gpu.read("pos", n).expect("GPU buffer I/O");
    let gv: Vec<Vec4> = fx.gpu.read("vel", n).expect("GPU buffer I/O");
    let pos_tag = format!("{tag}_pos");
    assert_close(&pos_tag, &xyz(&gp), &xyz(&pos[..n]), STAGE_REL_TOL);
    let vel_tag = format!("{tag}_vel");
    assert_close(&vel_tag, &xyz(&gv), &xyz(&vel[..n]), STAGE_REL_TOL);
    let gf: Vec<u32> = fx.gpu.read("flags", n).expect("GPU buffer I/O");
    assert_eq!(gf, out[..n].to_vec(), "escape/clamp/contact flags");
    out
}

/// How many of `flags` carry `bit`.
fn with_bit(flags: &[u32], bit: u32) -> usize {
    flags.iter().filter(|&&f| f & bit != 0).count()
}

#[test]
fn integrate_matches_cpu() {
    let Some(fx) = fixture(Method::Wcsph, |u| {
        u.flags = FLAG_ACCEL;
        u.max_speed = 0.3;
        u.dt = 0.01; // large, so the escape guard and the clamp fire
        u.damping = 20.0; // the settle phase divides the kick by 1 + c dt
    }) else {
        return;
    };
    let flags = integrate_case(
        fx,
        "integrate",
        |i| Vec4::new((i % 7) as f32 - 3.0, 0.5, -2.0, 0.0),
        &[FLAG_KICK | FLAG_ACCEL, FLAG_DRIFT],
        &[Pipe::IntegrateKick, Pipe::IntegrateDrift],
    );
    assert!(
        with_bit(&flags, integrate::CONTACT) > 0 && with_bit(&flags, integrate::CLAMPED) > 0,
        "the wall contact and the speed clamp should fire in this test"
    );
}

/// The wall contact and the escape guard against a box and a sphere obstacle in the column's
/// way: the column thrown at them at 3 m/s with a step of 10 ms (3 cm per step would carry its
/// front through the box).
#[test]
fn integrate_contact_with_obstacles_matches_cpu() {
    let a = dam_break::A;
    let mut scene = dam_break::scene(&CaseConfig::new(Method::Wcsph, 12));
    let w = scene.file.domain.max[1];
    scene.file.obstacles = vec![
        Obstacle::Box {
            min: [1.2 * a, -0.1, 0.0],
            max: [1.5 * a, w + 0.1, 0.6 * a],
            name: None,
        },
        Obstacle::Sphere {
            center: [1.4 * a, 0.5 * w, 1.3 * a],
            radius: 0.3 * a,
            name: None,
        },
    ];
    let scene = sph_fluid::Scene::build(scene.file, Some(scene.params)).expect("scene");
    let Some(fx) = fixture_of(scene, |u| {
        u.flags = FLAG_ACCEL;
        u.dt = 0.01;
    }) else {
        return;
    };
    let flags = integrate_case(
        fx,
        "integrate_obstacles",
        // along +x and upwards, so that no domain wall is within reach: every contact is an
        // obstacle's
        |i| Vec4::new(300.0, 0.0, (i % 5) as f32 * 10.0, 0.0),
        &[FLAG_KICK | FLAG_ACCEL, FLAG_DRIFT],
        &[Pipe::IntegrateKick, Pipe::IntegrateDrift],
    );
    let contacts = with_bit(&flags, integrate::CONTACT);
    assert!(
        contacts > 20,
        "the contact should hold the column's front, got {contacts}"
    );
}

/// The DFSPH kick with the density solve's warm start fused in: κ weighted by
/// `DENSITY_WARM_START` and pr = κ/ρ, against the CPU's kick and `WarmStart(Density)`.
#[test]
fn integrate_kick_warm_start_matches_cpu() {
    let Some(mut fx) = fixture(Method::Dfsph, |_| {}) else {
        return;
    };
    let rho = fx.sorted_with_density();
    let n = fx.n;
    let p = fx.cpu.particles().clone();
    assert!(
        p.kappa[..n].iter().any(|&k| k > 0.0),
        "the fixture should carry a pressure to warm-start from"
    );
    fx.run(Pipe::IntegrateKick, n);
    let kap: Vec<f32> = (0..n)
        .map(|i| p.kappa[i] * physics::DENSITY_WARM_START)
        .collect();
    let pr: Vec<f32> = (0..n).map(|i| kap[i] / rho[i]).collect();
    let w: Vec<[f32; 2]> = fx.gpu.read("warm", n).expect("GPU buffer I/O");
    let gk: Vec<f32> = w.iter().map(|x| x[0]).collect();
    assert_close("integrate_kick_warm", &gk, &kap, STAGE_REL_TOL);
    assert_close(
        "integrate_kick_pr",
        &col(&fx.read_s(), 2),
        &pr,
        STAGE_REL_TOL,
    );
}

/// `integrate.seed`: the seed's kick (with its forces) and drift in one pass.
#[test]
fn integrate_seed_matches_cpu() {
    let Some(fx) = fixture(Method::Seed, |u| {
        u.max_speed = 0.3;
        u.dt = 0.01; // large, so the escape guard and the clamp fire
        u.damping = 20.0; // the settle phase divides the kick by 1 + c dt
    }) else {
        return;
    };
    integrate_case(
        fx,
        "integrate_seed",
        |i| Vec4::new(0.5, (i % 5) as f32 - 2.0, 1.5, 0.0),
        &[Phase::KickDrift.flags()],
        &[Pipe::IntegrateSeed],
    );
}

/// `Excess` (GPU: `reduce.excess` + `control.finish`): the measured compression (mean and
/// maximum) and WCSPH's largest |a| against the CPU interpreter's pass, for every method.
#[test]
fn excess_matches_cpu() {
    for method in [Method::Wcsph, Method::Seed, Method::Dfsph] {
        let Some(mut fx) = fixture(method, |_| {}) else {
            return;
        };
        fx.sorted();
        let n = fx.n;
        let rho = fx.cpu.density.clone();
        let amag: Vec<f32> = (0..n).map(|i| 0.01 * (i % 97) as f32).collect();
        fx.cpu.amag[..n].copy_from_slice(&amag);
        let recipe = Features {
            method,
            linear_solver: LinearSolver::Chebyshev,
            viscosity: false,
            surface_tension: false,
            emitters: false,
            sinks: false,
            obstacles: false,
            surface: false,
        }
        .recipe();
        let u = fx.u;
        let statics = fx.statics.clone();
        let input = plain_input(&u, &recipe, &statics);
        let mut rep = BackendReport::default();
        fx.cpu.run(&u, Pass::Excess, &input, &mut rep);
        fx.write_s(|i| [rho[i], 0.0, 0.0, 0.0]);
        fx.gpu.write("amag", &amag).expect("GPU buffer I/O");
        fx.gpu
            .write("ctrl", &[Control::default()])
            .expect("GPU buffer I/O");
        fx.run(Pipe::ReduceExcess, n.div_ceil(2048) * 256);
        fx.run(Pipe::ControlFinish, 1);
        let c: Vec<Control> = fx.gpu.read("ctrl", 1).expect("GPU buffer I/O");
        assert!(
            rep.dens_err > 0.0,
            "{method:?}: the state is compressed somewhere"
        );
        assert_close(
            &format!("excess_{}", method.name()),
            &[c[0].dens_err],
            &[rep.dens_err as f32],
            STAGE_REL_TOL,
        );
        assert_close(
            &format!("excess_measured_{}", method.name()),
            &[c[0].meas_err],
            &[rep.meas_err as f32],
            STAGE_REL_TOL,
        );
        let meas_max = f32::from_bits(c[0].meas_max_bits);
        assert!(rep.meas_max > 0.0);
        assert_eq!(meas_max, rep.meas_max, "{method:?}: largest compression");
        let a_max = f32::from_bits(c[0].a_max_bits);
        assert_eq!(a_max, rep.a_max, "{method:?}: largest |a|");
        let kappa_max = f32::from_bits(c[0].kappa_max_bits);
        assert_eq!(kappa_max, rep.kappa_max, "{method:?}: largest κ");
        if method == Method::Dfsph {
            assert!(rep.kappa_max > 0.0, "DFSPH reduces κ");
        }
    }
}

/// Every pass of every recipe (each method, each feature on and off) has a parity case: a test
/// that compares its GPU recording with its CPU twin, named here as `file::test`. A new pass
/// without one fails this test; the name must be a test that exists.
#[test]
fn every_pass_has_a_parity_case() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    let mut seen = std::collections::BTreeSet::new();
    for method in [Method::Dfsph, Method::Wcsph, Method::Seed] {
        for bits in 0..48u32 {
            let f = Features {
                method,
                linear_solver: [
                    LinearSolver::Jacobi,
                    LinearSolver::Chebyshev,
                    LinearSolver::TwoLevel,
                ][bits as usize / 16],
                viscosity: bits & 1 != 0,
                surface_tension: bits & 2 != 0,
                emitters: bits & 4 != 0,
                sinks: bits & 8 != 0,
                obstacles: false,
                surface: bits & 1 != 0,
            };
            for pass in f.recipe().all_passes() {
                let case = parity_case(&pass);
                let (file, test) = case
                    .split_once("::")
                    .unwrap_or_else(|| panic!("{pass:?}: `{case}` is not file::test"));
                let src = std::fs::read_to_string(dir.join(format!("{file}.rs")))
                    .unwrap_or_else(|e| panic!("{pass:?}: tests/{file}.rs: {e}"));
                assert!(
                    src.contains(&format!("#[test]\nfn {test}()")),
                    "{pass:?}: no test `{test}` in tests/{file}.rs"
                );
                seen.insert(format!("{pass:?}"));
            }
        }
    }
    eprintln!("{} passes, each with a parity case", seen.len());
}

/// The test that compares a pass's GPU recording with its CPU twin (`file::test`).
fn parity_case(pass: &Pass) -> &'static str {
    match pass {
        Pass::CellId | Pass::CellRange => "gpu_stages::cell_id_matches_cpu",
        Pass::Sort | Pass::Reorder => "gpu_stages::sort_and_reorder_match_cpu",
        Pass::Density => "gpu_stages::density_matches_cpu",
        // the divergence warm start is fused into dfsph_alpha
        Pass::DfsphAlpha | Pass::WarmStart(Solve::Divergence) => {
            "gpu_stages::dfsph_alpha_matches_cpu"
        }
        Pass::ResetWalls | Pass::WallPressure(Total::Kappa | Total::KappaV) => {
            "gpu_stages::wall_pressure_solves_match_cpu"
        }
        Pass::WallPressure(Total::Pr) | Pass::PressureAccel => {
            "gpu_stages::wall_pressure_and_pressure_accel_match_cpu"
        }
        Pass::ChebyshevStart(_) | Pass::Chebyshev(_) => "gpu_stages::chebyshev_matches_cpu",
        Pass::Coarse(_) => "gpu_stages::coarse_matches_cpu",
        Pass::CoarseStep(_) => "gpu_stages::coarse_step_matches_cpu",
        Pass::Predict(Solve::Divergence) => "gpu_stages::divergence_matches_cpu",
        Pass::Predict(Solve::Density) | Pass::Tait => "gpu_stages::pressure_matches_cpu",
        // the density warm start is fused into the kick
        Pass::WarmStart(Solve::Density) => "gpu_stages::integrate_kick_warm_start_matches_cpu",
        // the convergence control: the DFSPH runs of both backends agree over 1000 steps
        Pass::Converged(_) | Pass::Iterate { .. } => {
            "gpu_end_to_end::statistics_after_1000_steps_match_cpu"
        }
        Pass::Surface => "gpu_stages::surface_matches_cpu",
        Pass::Viscosity | Pass::SurfaceNormal | Pass::SurfaceTension { .. } => {
            "gpu_stages::viscosity_and_surface_tension_match_cpu"
        }
        Pass::SeedForces => "gpu_stages::seed_forces_matches_cpu",
        Pass::Integrate(Phase::KickDrift) => "gpu_stages::integrate_seed_matches_cpu",
        Pass::Integrate(_) => "gpu_stages::integrate_matches_cpu",
        Pass::Excess => "gpu_stages::excess_matches_cpu",
        Pass::Emit | Pass::Sink => "gpu_end_to_end::emit_and_sink_match_cpu",
        Pass::Check => "gpu_end_to_end::nan_state_is_detected_and_restored_on_the_device",
    }
}
