//! `sph_bench`: validation cases, benchmarks and stress runs (DESIGN.md command-line contracts).
//!
//! `sph_bench validate <hydrostatic|dam-break> [--solver dfsph|wcsph|seed] [--backend cpu|gpu|auto]
//! [--resolution N] [--json]` runs one validation case and prints its metrics and pass/fail.
//! `sph_bench scale [--backend gpu|cpu] [--sizes 100000,1000000] [--solver wcsph] [--steps N]
//! [--json]` reports ms per step per size (GPU: stage shares from pass timestamps, DFSPH
//! iterations, GPU bytes per particle, estimated DRAM traffic over a measured copy bandwidth).

use anyhow::{Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use serde_json::json;
use sph_fluid::Method;
use sph_fluid::gpu::BackendChoice;
use sph_fluid::validate::{CaseConfig, dam_break, hydrostatic};
use std::time::Instant;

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
        /// Simulated time for the hydrostatic case (s).
        #[arg(long, default_value_t = hydrostatic::DURATION)]
        duration: f64,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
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
        /// Print one JSON object per size.
        #[arg(long)]
        json: bool,
    },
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
        } => {
            let Some(method) = Method::parse(&solver) else {
                bail!("unknown solver `{solver}`: dfsph, wcsph or seed")
            };
            let res = resolution.unwrap_or(match case {
                Case::Hydrostatic => 16,
                Case::DamBreak => 16,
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
            let (value, targets, pass) = match case {
                Case::Hydrostatic => {
                    let (r, _) = hydrostatic::run(&cfg, duration)?;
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
            let name = match case {
                Case::Hydrostatic => "hydrostatic",
                Case::DamBreak => "dam-break",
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
            json,
        } => {
            let Some(method) = Method::parse(&solver) else {
                bail!("unknown solver `{solver}`: dfsph, wcsph or seed")
            };
            sph_fluid::bench::run(backend.choice(), &sizes, method, steps, density_tol, json)
                .map_err(anyhow::Error::msg)?;
        }
    }
    Ok(())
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
