//! `sph_bench scale --skip`: what a feature costs when a scene has it, and that it costs nothing
//! when it is switched off. One scene and size (the [`scale`](super::scale) column in its tank),
//! stepped by [`Simulation::step`] on one backend in these variants:
//! - `minimal`: no viscosity (ν = 0, α = 0), no surface tension, no emitter, sink or obstacle;
//! - `+viscosity`, `+surface_tension`, `+emitter`, `+sink`, `+obstacle`: one feature added;
//! - `+surface_flags`: the frame's free-surface flags (`cloud_mode = surface`, stage `surface`);
//! - `all`: every feature on;
//! - `all, switched off`: the `all` scene after its switchable features are turned off at run
//!   time (viscosity and surface tension set to 0, the emitter paused, the sink disabled, the
//!   surface flags off). Its
//!   obstacle is geometry and stays, so its reference is `+obstacle`.
//!
//! Every variant has the same capacity, so buffer sizes do not differ, and with DFSPH the same
//! [`PINNED_ITERATIONS`] per solve, so the iteration count does not differ either. The variants are timed in
//! interleaved rounds (each round steps every variant once for `steps` steps), so drift of the
//! machine affects them alike; the row reports the median round. Each row also gives the stages
//! the last step ran ([`Recipe::stages`](sph_fluid::recipe::Recipe::stages)) and, on the GPU, the
//! compute dispatches it recorded.

use super::scale::{DP, scene_file};
use serde::Serialize;
use sph_fluid::choice::{BackendChoice, make_backend};
use sph_fluid::emit::{EmitterDef, SinkDef};
use sph_fluid::params::{Method, ParamValue};
use sph_fluid::scene::{Obstacle, Scene};
use sph_fluid::solver::Simulation;
use std::time::Instant;

/// One variant's result.
#[derive(Debug, Clone, Serialize)]
pub struct SkipRow {
    /// Backend that ran.
    pub backend: String,
    /// Solver.
    pub solver: String,
    /// Variant name.
    pub variant: String,
    /// Fluid particles at the end.
    pub particles: usize,
    /// Boundary particles (walls and obstacle).
    pub boundary: usize,
    /// Steps per round.
    pub steps: usize,
    /// Rounds.
    pub rounds: usize,
    /// Median over the rounds of the mean wall time per step (ms).
    pub ms_per_step: f64,
    /// Fastest and slowest round (ms per step).
    pub ms_min: f64,
    /// Slowest round (ms per step).
    pub ms_max: f64,
    /// ms_per_step over the reference row's (`minimal`, or `+obstacle` for the switched-off row).
    pub ratio: f64,
    /// The same with the fastest rounds (ms_min over the reference's ms_min): on a shared
    /// machine the least disturbed estimate.
    pub ratio_min: f64,
    /// The reference row's name.
    pub reference: String,
    /// Most stages one timed step ran.
    pub stages: usize,
    /// Most compute dispatches one timed step recorded (GPU).
    pub dispatches: Option<usize>,
    /// DFSPH iterations (divergence + density) per step, averaged over the timed steps.
    pub dfsph_iterations_per_step: f64,
}

const VARIANTS: [&str; 9] = [
    "minimal",
    "+viscosity",
    "+surface_tension",
    "+emitter",
    "+sink",
    "+obstacle",
    "+surface_flags",
    "all",
    "all, switched off",
];

/// DFSPH Jacobi iterations per solve in every variant (pinned: the flows differ, the work does
/// not).
pub const PINNED_ITERATIONS: i64 = 4;

fn emitter(l: f64) -> EmitterDef {
    EmitterDef {
        name: "nozzle".into(),
        position: [2.4 * l, 0.5 * l, 1.9 * l],
        direction: [0.0, 0.0, -1.0],
        radius: 0.1 * l,
        speed: 1.0,
        start: 0.0,
        stop: None,
        enabled: true,
    }
}

fn sink(l: f64) -> SinkDef {
    SinkDef {
        name: "drain".into(),
        min: [2.8 * l, 0.0, 0.0],
        max: [3.0 * l, l, 0.3 * l],
        enabled: true,
    }
}

/// The scene of one variant (`n` particles requested).
pub fn variant_scene(variant: &str, n: usize, method: Method) -> Scene {
    let mut f = scene_file(n, method, Default::default());
    let l = f.domain.max[1];
    let on = |name: &str| variant.starts_with("all") || variant == name;
    let set = |f: &mut sph_fluid::scene::SceneFile, k: &str, v: f64| {
        f.params.insert(k.into(), v.into());
    };
    if method == Method::Dfsph {
        // the same work per step in every variant: 4 Jacobi iterations per solve
        for k in ["dfsph_min_iterations", "dfsph_max_iterations"] {
            f.params.insert(k.into(), PINNED_ITERATIONS.into());
        }
    }
    if !on("+viscosity") {
        set(&mut f, "viscosity", 0.0);
        set(&mut f, "artificial_viscosity", 0.0);
    }
    if on("+surface_tension") {
        set(&mut f, "surface_tension", 0.05);
    }
    if on("+emitter") {
        f.emitters.push(emitter(l));
    }
    if on("+sink") {
        f.sinks.push(sink(l));
    }
    if on("+obstacle") {
        f.obstacles.push(Obstacle::Box {
            min: [1.8 * l, 0.2 * l, 0.0],
            max: [2.1 * l, 0.8 * l, 0.3 * l],
            name: None,
        });
    }
    // the same capacity everywhere, so no buffer differs in size
    let fluid = (2.0 * (l / DP).round().powi(3)) as usize;
    f.capacity = Some(fluid + (fluid / 10).max(5000));
    Scene::from_file(f).expect("the skip scenes are valid by construction")
}

/// Turns the switchable features of `sim` off at run time.
fn switch_off(sim: &mut Simulation, l: f64) -> Result<(), String> {
    sim.set_params(&[
        ("viscosity".into(), ParamValue::Double(0.0)),
        ("artificial_viscosity".into(), ParamValue::Double(0.0)),
        ("surface_tension".into(), ParamValue::Double(0.0)),
    ])
    .map_err(|e| e.to_string())?;
    let mut e = emitter(l);
    e.enabled = false;
    sim.set_emitter(e).map_err(|e| e.to_string())?;
    let mut s = sink(l);
    s.enabled = false;
    sim.set_sink(s).map_err(|e| e.to_string())?;
    sim.set_surface_flags(false);
    Ok(())
}

/// Runs every variant: `warm` steps each, then `rounds` interleaved rounds of `steps` steps.
pub fn run(
    choice: BackendChoice,
    n: usize,
    method: Method,
    warm: usize,
    steps: usize,
    rounds: usize,
) -> Result<Vec<SkipRow>, String> {
    let mut sims = Vec::new();
    for v in VARIANTS {
        let scene = variant_scene(v, n, method);
        let l = scene.file.domain.max[1];
        let mut sim = Simulation::try_with_backend(scene, |s, p| make_backend(choice, s, p))
            .map_err(|e| e.to_string())?;
        sim.set_surface_flags(v == "+surface_flags" || v.starts_with("all"));
        if v == "all, switched off" {
            // step with everything on first, so the switch happens on a running simulation
            for _ in 0..warm.max(1) {
                sim.step().map_err(|e| format!("{v}: {e}"))?;
            }
            switch_off(&mut sim, l)?;
        }
        for _ in 0..warm {
            sim.step().map_err(|e| format!("{v}: {e}"))?;
        }
        sims.push((v, sim, Vec::new(), 0u64, (0usize, None::<usize>)));
    }
    for _ in 0..rounds {
        for (v, sim, times, iters, most) in sims.iter_mut() {
            let t = Instant::now();
            for _ in 0..steps {
                let st = sim.step().map_err(|e| format!("{v}: {e}"))?;
                *iters += u64::from(st.divergence_iterations + st.density_iterations);
                // inside the timed loop: one list of ≤ 40 names per step, negligible against
                // a step (≥ 1 ms)
                most.0 = most.0.max(sim.last_stages().len());
                most.1 = most.1.max(sim.last_dispatch_count());
            }
            times.push(t.elapsed().as_secs_f64() * 1e3 / steps.max(1) as f64);
        }
    }
    let median = |t: &[f64]| {
        let mut s = t.to_vec();
        s.sort_by(f64::total_cmp);
        s[s.len() / 2]
    };
    let fastest = |t: &[f64]| t.iter().copied().fold(f64::INFINITY, f64::min);
    let base = (median(&sims[0].2), fastest(&sims[0].2));
    let obst = sims
        .iter()
        .find(|s| s.0 == "+obstacle")
        .map(|s| (median(&s.2), fastest(&s.2)))
        .unwrap_or(base);
    Ok(sims
        .iter_mut()
        .map(|(v, sim, times, iters, most)| {
            let ms = median(times);
            let (reference, r) = if *v == "all, switched off" {
                ("+obstacle", obst)
            } else {
                ("minimal", base)
            };
            SkipRow {
                backend: sim.backend_name().into(),
                solver: method.name().into(),
                variant: (*v).into(),
                particles: sim.len(),
                boundary: sim.statics().boundary.len(),
                steps,
                rounds,
                ms_per_step: ms,
                ms_min: fastest(times),
                ms_max: times.iter().copied().fold(0.0, f64::max),
                ratio: ms / r.0,
                ratio_min: fastest(times) / r.1,
                reference: reference.into(),
                stages: most.0,
                dispatches: most.1,
                dfsph_iterations_per_step: *iters as f64 / (rounds * steps).max(1) as f64,
            }
        })
        .collect())
}

/// The rows as a Markdown table.
pub fn markdown(rows: &[SkipRow]) -> String {
    let mut s = String::from(
        "| variant | particles | boundary | ms/step (median) | min … max | vs | ratio (median) | ratio (min) | stages | dispatches | DFSPH it/step |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {:.3} | {:.3} … {:.3} | {} | {:.3} | {:.3} | {} | {} | {:.1} |\n",
            r.variant,
            r.particles,
            r.boundary,
            r.ms_per_step,
            r.ms_min,
            r.ms_max,
            r.reference,
            r.ratio,
            r.ratio_min,
            r.stages,
            r.dispatches.map_or("-".into(), |d| d.to_string()),
            r.dfsph_iterations_per_step
        ));
    }
    s
}
