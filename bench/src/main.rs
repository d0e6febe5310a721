//! `sph_bench`: validation cases, benchmarks and stress runs (DESIGN.md command-line contracts).
//!
//! `sph_bench validate <hydrostatic|dam-break> [--solver dfsph|wcsph|seed] [--backend cpu|gpu|auto]
//! [--resolution N] [--json]` runs one validation case and prints its metrics and pass/fail.
//! `sph_bench scale [--backend gpu|cpu] [--sizes 100000,1000000] [--solver wcsph] [--steps N]
//! [--salva STEPS] [--from SECONDS] [--json]` reports ms per step per size (GPU: stage shares from pass
//! timestamps, DFSPH iterations, GPU bytes per particle, estimated DRAM traffic over a measured
//! copy bandwidth; `--salva`: salva3d's step time on the same scene as a ratio); `scale --skip`
//! measures what each feature costs and that a switched-off one costs nothing.
//! `pareto` runs the run-time/error sweep, `stress` the randomized stability suite, `render` a
//! side view of any scene at any time (`validate --png FILE` too).

use anyhow::{Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use serde_json::json;
use sph_bench::render::{self, ColorBy, RenderOptions};
use sph_bench::{pareto, stress};
use sph_fluid::choice::BackendChoice;
use sph_fluid::params::{FluidParams, ParamRange, ParamValue};
use sph_fluid::validate::{CaseConfig, archimedes, dam_break, hydrostatic};
use sph_fluid::{Method, Scene, Simulation};
use std::time::Instant;

/// Where `scale --solver dfsph` starts timing by default (s): the dam break's wave has formed.
const DEVELOPED_FROM: f64 = 0.3;

#[derive(Parser)]
#[command(
    name = "sph_bench",
    about = "sph_fluid validation, benchmarks and stress runs"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
enum Case {
    Hydrostatic,
    DamBreak,
    /// A box held fixed, fully submerged in the resting tank: the fluid's force on it.
    Archimedes,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
enum Backend {
    Auto,
    Cpu,
    Gpu,
}

impl Backend {
    fn choice(self) -> BackendChoice {
        match self {
            Backend::Auto => BackendChoice::Auto,
            Backend::Cpu => BackendChoice::Cpu,
            Backend::Gpu => BackendChoice::Gpu,
        }
    }
}

#[derive(Subcommand)]
enum Cmd {
    /// Print the parameter table (name, type, unit, default, range, runtime, description) as
    /// markdown.
    Params,
    /// Run one validation case and check it against the targets.
    Validate {
        /// The case.
        case: Case,
        /// Solver method.
        #[arg(long, default_value = "dfsph")]
        solver: String,
        /// Backend.
        #[arg(long, value_enum, default_value = "cpu")]
        backend: Backend,
        /// Resolution: H/dp (hydrostatic) or a/dp (dam break).
        #[arg(long)]
        resolution: Option<usize>,
        /// DFSPH density tolerance (%).
        #[arg(long)]
        density_tol: Option<f64>,
        /// WCSPH speed of sound (m/s).
        #[arg(long)]
        c0: Option<f64>,
        /// Seed neighbour cap.
        #[arg(long)]
        seed_cap: Option<i64>,
        /// Any other parameter, as name=value (repeatable), e.g. --set viscosity=1e-4.
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// Simulated time for the hydrostatic and Archimedes cases (s).
        #[arg(long, default_value_t = hydrostatic::DURATION)]
        duration: f64,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Also write a side view (x-z) of the final state (dam break: at the last Martin & Moyce
        /// point, with their front marked) to this PNG file.
        #[arg(long)]
        png: Option<String>,
        /// Colour of the picture.
        #[arg(long, value_enum, default_value = "speed")]
        color: Color,
    },
    /// Time steps at several particle counts (a benchmark, not a test).
    Scale {
        /// Backend.
        #[arg(long, value_enum, default_value = "gpu")]
        backend: Backend,
        /// Particle counts (approximate: the scene fills a lattice block).
        #[arg(long, value_delimiter = ',', default_value = "100000,1000000")]
        sizes: Vec<usize>,
        /// Solver method.
        #[arg(long, default_value = "wcsph")]
        solver: String,
        /// Timed steps per size (after warm-up).
        #[arg(long, default_value_t = 50)]
        steps: usize,
        /// DFSPH density tolerance (%).
        #[arg(long)]
        density_tol: Option<f64>,
        /// DFSPH linear solver (jacobi, auto, chebyshev or twolevel; default: the parameter's, jacobi).
        #[arg(long)]
        linear_solver: Option<String>,
        /// Also time salva3d's DFSPH on the same scene and time step (this many steps per size;
        /// needs `--features salva` and `--solver dfsph`).
        #[arg(long, default_value_t = 0)]
        salva: usize,
        /// Instead of sizes: the skip measurement at the first size (minimal pipeline, each
        /// feature added, all on, all switched off at run time), `--steps` steps per round.
        #[arg(long)]
        skip: bool,
        /// Interleaved rounds of the skip measurement.
        #[arg(long, default_value_t = 5)]
        rounds: usize,
        /// Time the flow from this simulated time on (s), after running the scene up to it as the
        /// node does; default 0.3 for dfsph (a developed dam break: DFSPH converges in a few
        /// iterations from rest), 0 (from rest) otherwise and with `--salva`.
        #[arg(long)]
        from: Option<f64>,
        /// Print one JSON object per size (or variant).
        #[arg(long)]
        json: bool,
    },
    /// Run time against error: every method on the dam break and the hydrostatic tank.
    Pareto {
        /// Output folder for pareto.csv, pareto.md and pareto.png.
        #[arg(long, default_value = "target/pareto")]
        out: String,
        /// The reduced sweep (resolution 10 only; a few minutes on 2 cores).
        #[arg(long)]
        quick: bool,
        /// Replace the resolution lists, e.g. --resolutions 10,20,40,80.
        #[arg(long, value_delimiter = ',')]
        resolutions: Option<Vec<usize>>,
        /// Backend of our methods (salva3d always runs on the CPU; with `gpu` it is left out).
        #[arg(long, value_enum, default_value = "cpu")]
        backend: Backend,
        /// Only these methods (dfsph, wcsph, seed, salva3d), or one setting of them (dfsph@1,
        /// wcsph@10, seed@0, seed@32, salva3d@0.1), e.g. --methods dfsph@1,wcsph@10.
        #[arg(long, value_delimiter = ',')]
        methods: Option<Vec<String>>,
        /// Only these cases (dam-break, hydrostatic).
        #[arg(long, value_delimiter = ',')]
        cases: Option<Vec<String>>,
        /// Print one JSON object per row.
        #[arg(long)]
        json: bool,
        /// Run nothing: rebuild pareto.csv/.md/.png from the JSON rows of earlier runs (files of
        /// `--json` output, one object per line; repeatable, e.g. to add GPU rows).
        #[arg(long = "from-json", value_name = "FILE")]
        from_json: Vec<String>,
    },
    /// The randomized stability suite.
    Stress {
        /// Number of cases.
        #[arg(long, default_value_t = 50)]
        cases: usize,
        /// Seed of the first case (case k uses seed + k).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Backend.
        #[arg(long, value_enum, default_value = "cpu")]
        backend: Backend,
        /// Kinetic energy allowed, as a multiple of its budget (what gravity and the nozzles can
        /// supply); lower it to tighten the check.
        #[arg(long, default_value_t = stress::ENERGY_SLACK)]
        energy_slack: f64,
        /// DFSPH's linear solver in every case (`dfsph_linear_solver`; scenes that switch to DFSPH
        /// use it too).
        #[arg(long, default_value = "jacobi")]
        linear_solver: String,
        /// Print a JSON summary.
        #[arg(long)]
        json: bool,
    },
    /// A side view (x-z) of a scene at a simulated time.
    Render {
        /// Scene file (YAML); the embedded default when absent.
        #[arg(long)]
        scene: Option<String>,
        /// Simulated time (s).
        #[arg(long, default_value_t = 0.0)]
        time: f64,
        /// Output PNG.
        #[arg(long)]
        png: String,
        /// Colour field.
        #[arg(long, value_enum, default_value = "speed")]
        color: Color,
        /// Picture size, WIDTHxHEIGHT.
        #[arg(long, default_value = "1200x600")]
        size: String,
        /// Column width a (m) of a Martin & Moyce dam break: marks their front (automatic for the
        /// scenes `validate` builds).
        #[arg(long)]
        dam_break_a: Option<f64>,
        /// Only the free-surface particles (what the node's `cloud_mode = surface` sends).
        #[arg(long)]
        surface: bool,
    },
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
enum Color {
    Speed,
    Pressure,
}

impl Color {
    fn by(self) -> ColorBy {
        match self {
            Color::Speed => ColorBy::Speed,
            Color::Pressure => ColorBy::Pressure,
        }
    }
}

/// A target: (metric, limit) with `value <= limit` passing.
fn check(rows: &[(&str, f64, f64)]) -> bool {
    rows.iter().all(|(_, v, lim)| v.is_finite() && v <= lim)
}

fn main() -> Result<()> {
    env_logger_init();
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Params => print!("{}", params_markdown()),
        Cmd::Pareto {
            out,
            quick,
            resolutions,
            backend,
            methods,
            cases,
            json,
            from_json,
        } => {
            if !from_json.is_empty() {
                let mut rows = Vec::new();
                for f in &from_json {
                    for line in std::fs::read_to_string(f)?
                        .lines()
                        .filter(|l| l.trim_start().starts_with('{'))
                    {
                        rows.push(serde_json::from_str::<pareto::Row>(line)?);
                    }
                }
                pareto::write_all(&rows, &out)?;
                print!("{}", pareto::markdown(&rows));
                println!(
                    "wrote {out}/pareto.csv, {out}/pareto.md, {out}/pareto.png ({} rows)",
                    rows.len()
                );
                return Ok(());
            }
            return pareto(
                &out,
                quick,
                resolutions.as_deref(),
                backend,
                methods.as_deref(),
                cases.as_deref(),
                json,
            );
        }
        Cmd::Stress {
            cases,
            seed,
            backend,
            energy_slack,
            linear_solver,
            json,
        } => {
            let limits = stress::Limits { energy_slack };
            return stress(cases, seed, backend, limits, &linear_solver, json);
        }
        Cmd::Render {
            scene,
            time,
            png,
            color,
            size,
            dam_break_a,
            surface,
        } => {
            let scene = match scene {
                Some(p) => Scene::load(&p)?,
                None => Scene::default_scene(),
            };
            let (w, h) = parse_size(&size)?;
            let a = dam_break_a.or_else(|| {
                scene
                    .file
                    .name
                    .starts_with("dam-break-")
                    .then_some(dam_break::A)
            });
            let mut sim = Simulation::new(scene);
            sim.set_surface_flags(surface);
            sim.run_until(time, |_, _| {})?;
            let mut frame = sim.frame().clone();
            let what = if surface {
                frame = render::surface_only(&frame);
                format!("free surface: {} of {} particles", frame.n, sim.len())
            } else {
                format!("{} particles", sim.len())
            };
            let opt = RenderOptions {
                width: w,
                height: h,
                color: color.by(),
                dam_break_a: a,
                title: format!(
                    "{} at t = {:.3} s ({what})",
                    sim.scene().file.name,
                    sim.time(),
                ),
            };
            render::render_frame(sim.scene(), &frame, &png, &opt)?;
            println!("wrote {png} ({w}x{h})");
        }
        Cmd::Validate {
            case,
            solver,
            backend,
            resolution,
            density_tol,
            c0,
            seed_cap,
            set,
            duration,
            json,
            png,
            color,
        } => {
            let Some(method) = Method::parse(&solver) else {
                bail!("unknown solver `{solver}`: dfsph, wcsph or seed")
            };
            let res = resolution.unwrap_or(match case {
                Case::Hydrostatic => 16,
                Case::DamBreak => 16,
                Case::Archimedes => 20,
            });
            let extra = set
                .iter()
                .map(|kv| parse_set(kv))
                .collect::<Result<Vec<_>>>()?;
            let cfg = CaseConfig {
                solver: method,
                resolution: res,
                density_tol_pct: density_tol,
                c0,
                seed_cap,
                extra,
                backend: backend.choice(),
            };
            let backend_name = match backend {
                Backend::Auto => "auto",
                Backend::Cpu => "cpu",
                Backend::Gpu => "gpu",
            };
            let t0 = Instant::now();
            let mut final_sim = None;
            let (value, targets, pass) = match case {
                Case::Hydrostatic => {
                    let (r, sim) = hydrostatic::run(&cfg, duration)?;
                    final_sim = Some(sim);
                    let p_lim = if method == Method::Dfsph { 2.0 } else { 3.0 };
                    let targets = vec![
                        ("pressure_error_pct", r.pressure_error_pct, p_lim),
                        (
                            "density_error_avg_pct",
                            r.density_error_avg_pct,
                            if method == Method::Dfsph { 0.1 } else { 2.0 },
                        ),
                        ("boundary_corrections", r.boundary_corrections as f64, 0.0),
                        ("nan_count", r.nan_count as f64, 0.0),
                    ];
                    let pass = check(&targets);
                    (serde_json::to_value(&r)?, targets, pass)
                }
                Case::Archimedes => {
                    let (r, sim) = archimedes::run(&cfg, duration)?;
                    final_sim = Some(sim);
                    let targets = vec![
                        ("buoyancy_error_abs_pct", r.buoyancy_error_pct.abs(), 2.0),
                        ("horizontal_pct", r.horizontal_pct, 1.0),
                        ("nan_count", r.nan_count as f64, 0.0),
                    ];
                    let pass = check(&targets);
                    (serde_json::to_value(&r)?, targets, pass)
                }
                Case::DamBreak => {
                    let (r, _) = dam_break::run(&cfg)?;
                    let targets = vec![
                        ("front_error_mean_pct", r.front_error_mean_pct, 10.0),
                        ("mass_loss_pct", r.mass_loss_pct, 0.0),
                        ("escaped", r.escaped as f64, 0.0),
                    ];
                    let pass = check(&targets);
                    (serde_json::to_value(&r)?, targets, pass)
                }
            };
            let wall = t0.elapsed().as_secs_f64();
            if let Some(path) = &png {
                let opt = RenderOptions {
                    color: color.by(),
                    ..RenderOptions::default()
                };
                match (case, final_sim) {
                    (Case::Hydrostatic | Case::Archimedes, Some(mut sim)) => {
                        let opt = RenderOptions {
                            title: format!(
                                "hydrostatic ({}, H/dp = {res}) at t = {:.2} s",
                                method.name(),
                                sim.time()
                            ),
                            ..opt
                        };
                        render::render_sim(&mut sim, path, &opt)?;
                    }
                    _ => {
                        // the dam break: rerun to the last measured front point and mark it
                        let mut sim = Simulation::new(dam_break::scene(&cfg));
                        sim.run_until(0.95 * (pareto::dam_t_end() - 2e-3), |_, _| {})?;
                        let opt = RenderOptions {
                            dam_break_a: Some(dam_break::A),
                            title: format!(
                                "dam break ({}, a/dp = {res}) at t = {:.3} s",
                                method.name(),
                                sim.time()
                            ),
                            ..opt
                        };
                        render::render_sim(&mut sim, path, &opt)?;
                    }
                }
                if !json {
                    println!("wrote {path}");
                }
            }
            let name = match case {
                Case::Hydrostatic => "hydrostatic",
                Case::DamBreak => "dam-break",
                Case::Archimedes => "archimedes",
            };
            if json {
                let mut obj = json!({
                    "case": name, "solver": method.name(), "backend": backend_name, "resolution": res,
                    "wall_s": wall, "pass": pass,
                });
                if let (Some(o), Some(v)) = (obj.as_object_mut(), value.as_object()) {
                    for (k, x) in v {
                        o.insert(k.clone(), x.clone());
                    }
                }
                println!("{obj}");
            } else {
                println!(
                    "{name} ({}, {backend_name}, resolution {res}): {:.1} s wall",
                    method.name(),
                    wall
                );
                if let Some(v) = value.as_object() {
                    for (k, x) in v {
                        if k != "front" {
                            println!("  {k:<28} {x}");
                        }
                    }
                }
                for (k, v, lim) in &targets {
                    println!(
                        "  target {k:<21} {v:>10.4} <= {lim:<8} {}",
                        if v <= lim { "PASS" } else { "FAIL" }
                    );
                }
                println!("{}", if pass { "PASS" } else { "FAIL" });
            }
            if !pass {
                std::process::exit(1);
            }
        }
        Cmd::Scale {
            backend,
            sizes,
            solver,
            steps,
            density_tol,
            linear_solver,
            salva,
            skip,
            rounds,
            from,
            json,
        } => {
            let linear_solver = linear_solver
                .as_deref()
                .map(linear_solver_choice)
                .transpose()?;
            let Some(method) = Method::parse(&solver) else {
                bail!("unknown solver `{solver}`: dfsph, wcsph or seed")
            };
            if salva > 0 && method != Method::Dfsph {
                bail!("--salva compares DFSPH with DFSPH: add --solver dfsph");
            }
            if skip {
                let n = *sizes.first().unwrap_or(&100_000);
                let rows =
                    sph_bench::skip::run(backend.choice(), n, method, 5, steps, rounds.max(1))
                        .map_err(anyhow::Error::msg)?;
                if json {
                    for r in &rows {
                        println!("{}", serde_json::to_string(r)?);
                    }
                } else {
                    print!("{}", sph_bench::skip::markdown(&rows));
                }
                return Ok(());
            }
            let options = sph_bench::scale::Options {
                method,
                steps,
                tuning: sph_bench::scale::Tuning {
                    density_tol,
                    linear_solver,
                },
                salva_steps: salva,
                from: from.unwrap_or(if method == Method::Dfsph && salva == 0 {
                    DEVELOPED_FROM
                } else {
                    0.0
                }),
            };
            sph_bench::scale::run(backend.choice(), &sizes, &options, json)
                .map_err(anyhow::Error::msg)?;
        }
    }
    Ok(())
}

/// `--linear-solver`: a value of `dfsph_linear_solver`, checked against the parameter's declared
/// choices (`auto` included), as the static name the table holds.
fn linear_solver_choice(l: &str) -> Result<&'static str> {
    const NAME: &str = "dfsph_linear_solver";
    FluidParams::default().set(NAME, &ParamValue::String(l.to_string()))?;
    match FluidParams::spec(NAME).map(|s| s.range) {
        Some(ParamRange::Choices(choices)) => Ok(choices
            .iter()
            .copied()
            .find(|&c| c == l)
            .expect("the range check accepted it")),
        _ => bail!("`{NAME}` is declared with a list of choices"),
    }
}

/// The parameter table as markdown (the README's copy comes from here).
fn params_markdown() -> String {
    let mut out = String::from(
        "| name | type | unit | default | range | changes at runtime | description |\n|---|---|---|---|---|---|---|\n",
    );
    for p in sph_fluid::params::FLUID_PARAMS {
        out.push_str(&format!(
            "| `{}` | {:?} | {} | `{}` | {} | {} | {} |\n",
            p.name,
            p.kind,
            if p.unit.is_empty() { "-" } else { p.unit },
            p.default.replace('"', ""),
            p.range,
            if p.runtime { "yes" } else { "no (reset)" },
            p.description
        ));
    }
    out
}

fn parse_size(s: &str) -> Result<(u32, u32)> {
    let Some((w, h)) = s.split_once('x') else {
        bail!("--size expects WIDTHxHEIGHT, got `{s}`")
    };
    let (w, h): (u32, u32) = (w.parse()?, h.parse()?);
    if !(64..=8192).contains(&w) || !(64..=8192).contains(&h) {
        bail!("--size {s}: each side must be 64..8192 px");
    }
    Ok((w, h))
}

fn pareto(
    out: &str,
    quick: bool,
    resolutions: Option<&[usize]>,
    backend: Backend,
    methods: Option<&[String]>,
    cases: Option<&[String]>,
    json: bool,
) -> Result<()> {
    let mut plan = pareto::plan(quick, resolutions);
    if let Some(ms) = methods {
        let all = pareto::methods();
        for m in ms {
            if !all.iter().any(|x| x.matches(m)) {
                bail!(
                    "unknown method `{m}` in --methods: dfsph, wcsph, seed or salva3d, optionally \
                     with a setting of the sweep (dfsph@1, wcsph@10, seed@32, salva3d@0.1)"
                );
            }
        }
        plan.jobs.retain(|j| ms.iter().any(|m| j.method.matches(m)));
    }
    if let Some(cs) = cases {
        for c in cs {
            if !["dam-break", "hydrostatic"].contains(&c.as_str()) {
                bail!("unknown case `{c}` in --cases: dam-break or hydrostatic");
            }
        }
        plan.jobs.retain(|j| cs.iter().any(|c| c == j.case.name()));
    }
    if backend != Backend::Cpu {
        // salva3d runs on the CPU only: its rows come from a CPU run
        plan.jobs.retain(|j| !j.method.cpu_only());
    }
    let choice = backend.choice();
    let bar = indicatif::ProgressBar::new(plan.jobs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
            .map_err(|e| anyhow::anyhow!("{e}"))?
            .progress_chars("=> "),
    );
    let mut rows = Vec::new();
    for job in &plan.jobs {
        bar.set_message(format!(
            "{} {} {} res {}",
            job.case.name(),
            job.method.method(),
            job.method.settings(),
            job.resolution
        ));
        let row = pareto::run_job(job, plan.hydro_t, choice)?;
        if json {
            bar.suspend(|| println!("{}", serde_json::to_string(&row).unwrap_or_default()));
        }
        rows.push(row);
        bar.inc(1);
    }
    bar.finish_and_clear();
    pareto::write_all(&rows, out)?;
    if !json {
        print!("{}", pareto::markdown(&rows));
        println!("wrote {out}/pareto.csv, {out}/pareto.md, {out}/pareto.png");
    }
    if !cfg!(feature = "salva") {
        eprintln!(
            "note: salva3d is not compiled in; build with --features salva for the peer rows"
        );
    }
    Ok(())
}

fn stress(
    cases: usize,
    seed: u64,
    backend: Backend,
    limits: stress::Limits,
    linear_solver: &str,
    json: bool,
) -> Result<()> {
    let choice = backend.choice();
    let solver = sph_fluid::ParamValue::String(linear_solver.to_string());
    sph_fluid::FluidParams::default()
        .set("dfsph_linear_solver", &solver)
        .map_err(|e| anyhow::anyhow!("--linear-solver: {e}"))?;
    let name = match backend {
        Backend::Auto => "auto",
        Backend::Cpu => "cpu",
        Backend::Gpu => "gpu",
    };
    // a backend that cannot be built is a failure of the run, not a silent CPU fallback
    let make = move |mut scene: Scene| -> Simulation {
        scene
            .params
            .set("dfsph_linear_solver", &solver)
            .expect("checked above");
        Simulation::try_with_backend(scene, |s, p| sph_fluid::choice::make_backend(choice, s, p))
            .unwrap_or_else(|e| panic!("backend {name}: {e}"))
    };
    let bar = indicatif::ProgressBar::new(cases as u64);
    if json {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    // what the reproduce line needs besides the seed
    let mut extra = String::new();
    if name != "cpu" {
        extra += &format!(" --backend {name}");
    }
    if limits != stress::Limits::default() {
        extra += &format!(" --energy-slack {}", limits.energy_slack);
    }
    if linear_solver != "jacobi" {
        extra += &format!(" --linear-solver {linear_solver}");
    }
    let mut results = Vec::new();
    for k in 0..cases {
        let s = seed + k as u64;
        let case = stress::generate(s);
        let r = stress::run_case_caught(&case, &make, &limits);
        if !r.failures.is_empty() {
            bar.suspend(|| {
                eprintln!("FAIL seed {s}: {}", r.failures.join(" | "));
                eprintln!("case: {}", serde_json::to_string(&case).unwrap_or_default());
                eprintln!("reproduce: sph_bench stress --cases 1 --seed {s}{extra}");
            });
        }
        results.push(r);
        bar.inc(1);
    }
    bar.finish_and_clear();
    let sum = stress::summarize(name, &results);
    if json {
        println!("{}", serde_json::to_string(&sum)?);
    } else {
        println!(
            "stress ({}): {} cases, {} failures, {} steps; worst: {} non-finite, {:.4} dp outside the domain, {:.4} dp inside obstacles, density {:.3}..{:.3} rho0, kinetic energy {:.3} x budget; {} escape corrections, {} wall contacts, {} rollbacks",
            name,
            sum.cases,
            sum.failures,
            sum.steps,
            sum.worst.nonfinite,
            sum.worst.outside_domain_dp,
            sum.worst.inside_obstacle_dp,
            sum.worst.density_ratio_min,
            sum.worst.density_ratio_max,
            sum.worst.energy_ratio,
            sum.escapes,
            sum.wall_contacts,
            sum.rollbacks
        );
    }
    if sum.failures > 0 {
        std::process::exit(1);
    }
    Ok(())
}

/// Parses `name=value` into a parameter change (numbers, booleans, [a, b, c] arrays, strings).
fn parse_set(kv: &str) -> Result<(String, sph_fluid::ParamValue)> {
    let Some((k, v)) = kv.split_once('=') else {
        bail!("--set expects NAME=VALUE, got `{kv}`")
    };
    let yaml: serde_yaml_ng::Value = serde_yaml_ng::from_str(v)?;
    let value = sph_fluid::scene::yaml_to_param(k, &yaml)?;
    if sph_fluid::FluidParams::spec(k).is_none() {
        bail!("--set: unknown parameter `{k}`");
    }
    Ok((k.to_string(), value))
}

fn env_logger_init() {
    struct L;
    impl log::Log for L {
        fn enabled(&self, m: &log::Metadata<'_>) -> bool {
            m.level() <= log::Level::Warn
        }
        fn log(&self, r: &log::Record<'_>) {
            if self.enabled(r.metadata()) {
                eprintln!("[{}] {}", r.level(), r.args());
            }
        }
        fn flush(&self) {}
    }
    static LOGGER: L = L;
    let _ = log::set_logger(&LOGGER).map(|()| log::set_max_level(log::LevelFilter::Warn));
}
