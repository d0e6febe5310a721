//! `sph_bench scale`: steps a dam-break block of a given particle count on one backend and
//! reports ms per step, ms per step per million particles, the simulated seconds per wall second,
//! the measured density error and, on the GPU, the stage shares from pass timestamps, DFSPH
//! iterations, GPU bytes per particle and a DRAM-traffic estimate over a copy bandwidth measured
//! in the same run. Reads nothing else; prints a table or JSON lines.
//!
//! `from` (simulated seconds) first runs the scene as the node does (adaptive time step,
//! rollbacks) up to that time on the same backend, and times the developed flow from there at the
//! time step the simulation would take next: a DFSPH solve from rest converges in a few
//! iterations, so timing the first steps would flatter it. `from = 0` times the first steps
//! from rest, at the start-up time step.

use serde::Serialize;
use sph_fluid::backend::{Backend, SolveSettings, Statics, StepInput};
use sph_fluid::choice::{BackendChoice, make_backend};
use sph_fluid::cpu::CpuSolver;
use sph_fluid::gpu::{AdapterPolicy, GpuContext, GpuError, GpuSolver};
use sph_fluid::params::Method;
use sph_fluid::particles::Particles;
use sph_fluid::recipe::Features;
use sph_fluid::scene::{Domain, FluidBlock, Scene, SceneFile};
use sph_fluid::solver::Simulation;
use std::collections::BTreeMap;
use std::time::Instant;

/// Particle spacing of the benchmark scene (m).
pub const DP: f64 = 0.01;

/// One size's result.
#[derive(Debug, Clone, Serialize)]
pub struct ScaleRow {
    /// Backend.
    pub backend: String,
    /// Adapter (GPU) or "cpu".
    pub device: String,
    /// Solver.
    pub solver: String,
    /// DFSPH linear solver (`dfsph_linear_solver`).
    pub linear_solver: String,
    /// Particles requested.
    pub requested: usize,
    /// Fluid particles.
    pub particles: usize,
    /// Boundary particles.
    pub boundary: usize,
    /// Timed steps.
    pub steps: usize,
    /// Simulated time at which the timed steps start (s): 0 is the block at rest.
    pub from_s: f64,
    /// The time step of the timed steps (s).
    pub dt_s: f64,
    /// The largest particle speed where the timed steps start (m/s): 0 from rest.
    pub v_max_start: f64,
    /// Simulated seconds per wall second over the timed steps (dt over the wall time per step).
    pub sim_s_per_wall_s: f64,
    /// Measured compression max(ρ − ρ0, 0)/ρ0 over the timed steps: the particles' mean, averaged
    /// over the steps (%).
    pub measured_density_error_pct: f64,
    /// The largest particle compression in any timed step (%).
    pub measured_density_error_max_pct: f64,
    /// Timed DFSPH solves that stopped at the iteration cap.
    pub solves_at_cap: u32,
    /// Wall time per step (ms), host waits and the per-step readback included.
    pub ms_per_step: f64,
    /// The same per million particles.
    pub ms_per_step_per_million: f64,
    /// GPU time per step from pass timestamps (ms).
    pub gpu_ms_per_step: Option<f64>,
    /// Stage → percent of the GPU time.
    pub stage_shares_pct: BTreeMap<String, f64>,
    /// DFSPH iterations (divergence + density) per step.
    pub dfsph_iterations_per_step: f64,
    /// GPU memory per particle (bytes), save buffers included.
    pub gpu_bytes_per_particle: Option<f64>,
    /// Estimated DRAM bytes per step (model: each stage streams its arrays once).
    pub dram_bytes_per_step: Option<f64>,
    /// Copy bandwidth measured in this run (GB/s, read + write).
    pub copy_gb_s: Option<f64>,
    /// dram_bytes_per_step / copy bandwidth (ms): the step's memory-bound floor.
    pub dram_floor_ms: Option<f64>,
    /// salva3d's DFSPH on the same scene, resolution, tolerance and time step (ms per step;
    /// `--salva`, CPU).
    pub salva_ms_per_step: Option<f64>,
    /// salva_ms_per_step / ms_per_step.
    pub salva_ratio: Option<f64>,
    /// Timed salva3d steps.
    pub salva_steps: Option<usize>,
}

/// The DFSPH settings a run may change from their defaults.
#[derive(Debug, Clone, Copy, Default)]
pub struct Tuning {
    /// DFSPH density tolerance (%).
    pub density_tol: Option<f64>,
    /// DFSPH linear solver (a `dfsph_linear_solver` value, `auto` included).
    pub linear_solver: Option<&'static str>,
}

/// The benchmark scene: a column (k × k × 2k lattice) at the back of a 3k-long tank.
pub fn scene(n: usize, method: Method, tuning: Tuning) -> Scene {
    Scene::from_file(scene_file(n, method, tuning))
        .expect("the scale scene is valid by construction")
}

/// The file of [`scene`].
pub fn scene_file(n: usize, method: Method, tuning: Tuning) -> SceneFile {
    let k = ((n as f64 / 2.0).cbrt()).round().max(2.0);
    let l = k * DP;
    let mut params = serde_yaml_ng::Mapping::new();
    params.insert("particle_spacing".into(), DP.into());
    params.insert("solver".into(), method.name().into());
    if let Some(t) = tuning.density_tol {
        params.insert("dfsph_max_density_error".into(), t.into());
    }
    if let Some(l) = tuning.linear_solver {
        params.insert("dfsph_linear_solver".into(), l.into());
    }
    SceneFile {
        name: format!("scale-{n}"),
        domain: Domain {
            min: [0.0; 3],
            max: [3.0 * l, l, 2.2 * l],
        },
        capacity: None,
        duration: None,
        params,
        fluid_blocks: vec![FluidBlock {
            min: [0.0; 3],
            max: [l, l, 2.0 * l],
            velocity: [0.0; 3],
        }],
        obstacles: vec![],
        emitters: vec![],
        sinks: vec![],
        regions: vec![],
        no_slip_walls: vec![],
    }
}

/// Statics, initial particles and a simulation (on an empty CPU backend) for the uniforms.
pub fn setup(scene: Scene) -> (Simulation, Statics, Particles) {
    let mut got = None;
    let sim = Simulation::with_backend(scene, |s, p| {
        let c = CpuSolver::new(s, Particles::new(0, &[], &[]));
        got = Some((s.clone(), p));
        Box::new(c)
    });
    let (s, p) = got.expect("with_backend calls make");
    (sim, s, p)
}

/// The solve settings of `sim`'s parameters.
pub fn settings(sim: &Simulation) -> SolveSettings {
    SolveSettings::new(sim.params())
}

/// Copy bandwidth (GB/s, bytes read + written) of `bytes`-sized buffer copies, `reps` in one submit.
pub fn copy_bandwidth(ctx: &GpuContext, bytes: u64, reps: u32) -> Result<f64, GpuError> {
    let usage = wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST;
    let a = ctx.create_buffer("sph.bw.a", bytes, usage)?;
    let b = ctx.create_buffer("sph.bw.b", bytes, usage)?;
    let run = |k: u32| -> Result<f64, GpuError> {
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("sph.bw"),
            });
        for _ in 0..k {
            enc.copy_buffer_to_buffer(&a, 0, &b, 0, Some(bytes));
        }
        let t = Instant::now();
        ctx.queue.submit([enc.finish()]);
        ctx.wait()?;
        Ok(t.elapsed().as_secs_f64())
    };
    run(1)?;
    let t1 = run(1)?;
    let tk = run(reps + 1)?;
    let per = ((tk - t1) / f64::from(reps)).max(1e-9);
    Ok(2.0 * bytes as f64 / per / 1e9)
}

/// Modelled DRAM bytes of one step: each stage streams the arrays it reads and writes once
/// (neighbour reads hit the cache because particles are in cell order).
pub fn dram_model(
    n: f64,
    nb: f64,
    cells: f64,
    f: &Features,
    div_iters: f64,
    dens_iters: f64,
) -> f64 {
    let mut b = n * (32.0 + 16.0 + 48.0 + 68.0 + 28.0 + 48.0) + cells * 16.0; // grid + density
    b += n * 88.0; // device-side save of the rollback point
    match f.method {
        Method::Dfsph => {
            b += n * 72.0 + nb * 24.0 + n * 76.0; // alpha, divergence warm start
            b += (div_iters + 1.0) * (n * 92.0 + n * 16.0) + div_iters * (nb * 24.0 + n * 76.0);
            b += n * 92.0 + nb * 24.0 + n * 76.0; // kick, density warm start
            b += (dens_iters + 1.0) * (n * 88.0 + n * 16.0) + dens_iters * (nb * 24.0 + n * 76.0);
            b += n * 68.0; // drift
        }
        Method::Wcsph => b += n * (92.0 + 32.0 + 76.0 + 20.0 + 68.0) + nb * 24.0,
        Method::Seed => b += n * (76.0 + 124.0 + 16.0),
    }
    if f.viscosity {
        b += n * 72.0;
    }
    if f.surface_tension {
        b += n * (56.0 + 88.0);
    }
    b + n * 32.0 // check
}

/// The scene's particles once `sim` has reached `from` seconds on `choice`'s backend, with the
/// time step it would take next; the initial particles and the start-up step for `from = 0`.
fn developed(
    choice: BackendChoice,
    scene: &Scene,
    from: f64,
    initial: Particles,
    start_dt: f64,
) -> Result<(Particles, f64), String> {
    if from <= 0.0 {
        return Ok((initial, start_dt));
    }
    let mut sim = Simulation::try_with_backend(scene.clone(), |s, p| make_backend(choice, s, p))
        .map_err(|e| e.to_string())?;
    while sim.time() < from {
        sim.step().map_err(|e| e.to_string())?;
    }
    let dt = sim.next_dt();
    let f = sim.frame();
    let pos: Vec<_> = f.pos[..f.n].iter().map(|p| p.truncate()).collect();
    let vel: Vec<_> = f.vel[..f.n].iter().map(|v| v.truncate()).collect();
    Ok((Particles::new(initial.capacity, &pos, &vel), dt))
}

/// What a `scale` run measures besides the sizes and the backend.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// The solver.
    pub method: Method,
    /// Timed steps per size (after 5 warm-up steps).
    pub steps: usize,
    /// DFSPH settings other than the defaults.
    pub tuning: Tuning,
    /// salva3d steps to time on the same scene (0: none).
    pub salva_steps: usize,
    /// Simulated time the timed steps start from (s; see the module doc).
    pub from: f64,
}

/// One size's row (see the module doc for `from`).
pub fn run_size(choice: BackendChoice, requested: usize, o: &Options) -> Result<ScaleRow, String> {
    let Options {
        method,
        steps,
        tuning,
        salva_steps,
        from,
    } = *o;
    if salva_steps > 0 && from > 0.0 {
        return Err("--salva times both solvers from rest: add --from 0".into());
    }
    let (mut sim, statics, initial) = setup(scene(requested, method, tuning));
    let n = initial.n;
    let nb = statics.boundary.len();
    let f = sim.features();
    let recipe = f.recipe();
    let solve = settings(&sim);
    let v_est = sim.scene().v_max_estimate(sim.params());
    let start_dt = sim
        .adaptive_dt()
        .min(sim.params().cfl * DP / v_est.max(1e-6));
    let (particles, dt) = developed(choice, sim.scene(), from, initial, start_dt)?;
    let v_max_start = particles.vel[..particles.n]
        .iter()
        .map(|v| f64::from(v.truncate().length()))
        .fold(0.0, f64::max);
    let mut gpu: Option<GpuSolver> = None;
    let mut cpu: Option<Box<dyn Backend>> = None;
    let mut device = "cpu".to_string();
    match choice {
        BackendChoice::Cpu => {
            cpu = Some(make_backend(choice, &statics, particles).map_err(|e| e.to_string())?)
        }
        _ => {
            let policy = if choice == BackendChoice::Auto {
                AdapterPolicy::Gpu
            } else {
                AdapterPolicy::Auto
            };
            let ctx = GpuContext::new(policy).map_err(|e| e.to_string())?;
            device = ctx.report.name.clone();
            gpu = Some(GpuSolver::new(ctx, &statics, &particles).map_err(|e| e.to_string())?);
        }
    }
    #[derive(Default)]
    struct Seen {
        iters: f64,
        meas: f64,
        meas_max: f32,
        at_cap: u32,
    }
    let mut seen = Seen::default();
    let mut step =
        |sim: &mut Simulation, k: usize, count: bool, seen: &mut Seen| -> Result<(), String> {
            let mut u = sim.uniforms(dt as f32);
            u.step = k as u32;
            let b: &mut dyn Backend = match (&mut gpu, &mut cpu) {
                (Some(g), _) => g,
                (_, Some(c)) => c.as_mut(),
                _ => return Err("no backend".into()),
            };
            b.save();
            let r = b.step(&StepInput::plain(&u, &recipe, &solve, &statics));
            if let Some(e) = b.take_error() {
                return Err(e);
            }
            if !r.finite {
                return Err(format!("non-finite state at step {k}"));
            }
            if count {
                seen.iters += f64::from(r.div_iters + r.dens_iters);
                seen.meas += r.meas_err;
                seen.meas_max = seen.meas_max.max(r.meas_max);
                let dfsph = method == Method::Dfsph;
                seen.at_cap += u32::from(dfsph && r.div_iters >= solve.max_iters);
                seen.at_cap += u32::from(dfsph && r.dens_iters >= solve.max_iters);
            }
            Ok(())
        };
    let warm = 5;
    for k in 0..warm {
        step(&mut sim, k, false, &mut seen)?;
    }
    let t = Instant::now();
    for k in 0..steps {
        step(&mut sim, warm + k, true, &mut seen)?;
    }
    let ms = t.elapsed().as_secs_f64() * 1e3 / steps.max(1) as f64;
    let iters_per_step = seen.iters / steps.max(1) as f64;
    let mut row = ScaleRow {
        backend: if gpu.is_some() {
            "gpu".into()
        } else {
            "cpu".into()
        },
        device,
        solver: method.name().into(),
        linear_solver: match sim.params().linear_solver() {
            Some(l) => l.to_string(),
            None => format!("auto ({})", sim.linear_solver()),
        },
        requested,
        particles: n,
        boundary: nb,
        steps,
        from_s: from,
        dt_s: dt,
        v_max_start,
        sim_s_per_wall_s: dt / (ms / 1e3).max(1e-12),
        measured_density_error_pct: 100.0 * seen.meas / steps.max(1) as f64,
        measured_density_error_max_pct: 100.0 * f64::from(seen.meas_max),
        solves_at_cap: seen.at_cap,
        ms_per_step: ms,
        ms_per_step_per_million: ms / (n as f64 / 1e6),
        gpu_ms_per_step: None,
        stage_shares_pct: BTreeMap::new(),
        dfsph_iterations_per_step: iters_per_step,
        gpu_bytes_per_particle: None,
        dram_bytes_per_step: None,
        copy_gb_s: None,
        dram_floor_ms: None,
        salva_ms_per_step: None,
        salva_ratio: None,
        salva_steps: None,
    };
    if salva_steps > 0 {
        let ms_s = salva_step_ms(sim.scene(), 1, salva_steps, dt as f32)?;
        row.salva_ms_per_step = Some(ms_s);
        row.salva_ratio = Some(ms_s / ms);
        row.salva_steps = Some(salva_steps);
    }
    if let Some(g) = &mut gpu {
        let profiled = 5;
        g.set_profiling(true);
        let mut it2 = 0.0;
        for k in 0..profiled {
            let mut u = sim.uniforms(dt as f32);
            u.step = (warm + steps + k) as u32;
            g.save();
            let r = g.step(&StepInput::plain(&u, &recipe, &solve, &statics));
            it2 += f64::from(r.div_iters + r.dens_iters);
        }
        let _ = it2;
        if let Some(p) = g.profile.take() {
            let total: f64 = p.ms.values().sum();
            row.gpu_ms_per_step = Some(total / p.steps.max(1) as f64);
            for (k, v) in &p.ms {
                row.stage_shares_pct
                    .insert((*k).to_string(), 100.0 * v / total.max(1e-12));
            }
        }
        let saved = 44.0;
        row.gpu_bytes_per_particle = Some(g.device_bytes() as f64 / n.max(1) as f64 + saved);
        let cells = statics.grid.num_cells() as f64;
        let half = (iters_per_step / 2.0).max(0.0);
        let bytes = dram_model(n as f64, nb as f64, cells, &f, half, half);
        row.dram_bytes_per_step = Some(bytes);
        let max = g.context().report.limits.max_buffer_size;
        let bw_bytes = (256u64 << 20).min(max / 2);
        if let Ok(bw) = copy_bandwidth(g.context(), bw_bytes, 10) {
            row.copy_gb_s = Some(bw);
            row.dram_floor_ms = Some(bytes / (bw * 1e9) * 1e3);
        }
    }
    Ok(row)
}

/// salva3d's mean step time (ms) on `scene` (the `salva` feature; without it an error).
#[cfg(feature = "salva")]
fn salva_step_ms(scene: &Scene, warm: usize, steps: usize, dt: f32) -> Result<f64, String> {
    Ok(super::salva::step_time_ms(scene, warm, steps, dt))
}

#[cfg(not(feature = "salva"))]
fn salva_step_ms(_: &Scene, _: usize, _: usize, _: f32) -> Result<f64, String> {
    Err("--salva needs a build with `--features salva`".into())
}

/// Runs every size and prints the rows.
pub fn run(
    choice: BackendChoice,
    sizes: &[usize],
    o: &Options,
    json: bool,
) -> Result<Vec<ScaleRow>, String> {
    let mut rows = Vec::new();
    for &n in sizes {
        let r = run_size(choice, n, o)?;
        if json {
            println!("{}", serde_json::to_string(&r).map_err(|e| e.to_string())?);
        } else {
            let shares: Vec<String> = {
                let mut v: Vec<(&String, &f64)> = r.stage_shares_pct.iter().collect();
                v.sort_by(|a, b| b.1.total_cmp(a.1));
                v.iter()
                    .take(6)
                    .map(|(k, p)| format!("{k} {p:.0}%"))
                    .collect()
            };
            println!(
                "{} {} n={} nb={} from {} s: {:.3} ms/step ({:.3} ms/M), {:.3} sim s/wall s, measured error {:.3} % (max {:.2} %) gpu {} ms iters {:.1} B/p {} DRAM {} MB/step bw {} GB/s floor {} ms | {}",
                r.backend,
                r.solver,
                r.particles,
                r.boundary,
                r.from_s,
                r.ms_per_step,
                r.ms_per_step_per_million,
                r.sim_s_per_wall_s,
                r.measured_density_error_pct,
                r.measured_density_error_max_pct,
                r.gpu_ms_per_step.map_or("-".into(), |x| format!("{x:.3}")),
                r.dfsph_iterations_per_step,
                r.gpu_bytes_per_particle
                    .map_or("-".into(), |x| format!("{x:.0}")),
                r.dram_bytes_per_step
                    .map_or("-".into(), |x| format!("{:.0}", x / 1e6)),
                r.copy_gb_s.map_or("-".into(), |x| format!("{x:.0}")),
                r.dram_floor_ms.map_or("-".into(), |x| format!("{x:.3}")),
                shares.join(", ")
            );
            if let (Some(m), Some(q)) = (r.salva_ms_per_step, r.salva_ratio) {
                println!("  salva3d {m:.3} ms/step: {q:.2}x ours");
            }
        }
        rows.push(r);
    }
    Ok(rows)
}
