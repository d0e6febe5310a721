//! Core tests on the CPU reference backend: neighbour search, conservation, determinism,
//! scene/parameter errors, emitters, the pipeline assembly and the rollback guard.

mod common;

use common::FEATURE_STAGES;
use glam::{Vec3, Vec4};
use sph_fluid::backend::{Backend, BackendReport, Frame, Statics, StepInput, Unmade};
use sph_fluid::cpu::common::{Set, neighbors};
use sph_fluid::emit::EmitterDef;
use sph_fluid::params::FLUID_PARAMS;
use sph_fluid::params::ParamError;
use sph_fluid::particles::Particles;
use sph_fluid::recipe::Stage;
use sph_fluid::{FluidParams, ParamValue, Scene, SceneError, Simulation};

fn tiny_dam() -> Scene {
    Scene::from_yaml(
        "name: tiny\ndomain: {min: [0, 0, 0], max: [0.32, 0.08, 0.24]}\nparams: {particle_spacing: 0.02}\n\
         fluid_blocks:\n  - {min: [0, 0, 0], max: [0.12, 0.08, 0.16]}\n",
    )
    .expect("valid tiny scene")
}

/// A deterministic pseudo-random generator for test inputs.
fn lcg(state: &mut u64) -> f32 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 40) as f32) / (1u64 << 24) as f32
}

#[test]
fn sort_and_cell_ranges_match_brute_force_neighbours() {
    use sph_fluid::cpu::{cell_id, cell_range, reorder, sort};
    let grid = sph_fluid::grid::Grid::covering(Vec3::ZERO, Vec3::new(0.3, 0.2, 0.25), 0.04);
    let n = 3000;
    let mut s = 7u64;
    let pos: Vec<Vec4> = (0..n)
        .map(|_| {
            Vec4::new(
                0.3 * lcg(&mut s),
                0.2 * lcg(&mut s),
                0.25 * lcg(&mut s),
                0.0,
            )
        })
        .collect();
    let mut u = sph_fluid::uniforms::grid_uniforms(&grid, n);
    u.h = 0.04;
    let mut cell = vec![0u32; n];
    cell_id::cell_id(&u, &pos, &mut cell);
    let mut start = vec![0u32; grid.num_cells() as usize + 1];
    cell_range::cell_range(&u, &cell, &mut start);
    let mut cursor = vec![0u32; start.len()];
    let mut order = vec![0u32; n];
    sort::sort(&u, &cell, &start, &mut cursor, &mut order);
    // stable: cells non-decreasing, ties in index order
    for k in 1..n {
        let (a, b) = (order[k - 1] as usize, order[k] as usize);
        assert!(
            cell[a] < cell[b] || (cell[a] == cell[b] && a < b),
            "not a stable sort at {k}"
        );
    }
    let mut sorted = vec![Vec4::ZERO; n];
    reorder::gather(&u, &order, &pos, &mut sorted);
    let sorted_cells: Vec<u32> = order.iter().map(|&o| cell[o as usize]).collect();
    for c in 0..grid.num_cells() as usize {
        let expected = sorted_cells.iter().filter(|&&x| (x as usize) == c).count() as u32;
        assert_eq!(start[c + 1] - start[c], expected, "cell {c}");
    }
    for i in (0..n).step_by(7) {
        let x = sorted[i].truncate();
        let mut a = Vec::new();
        neighbors(
            &grid,
            0.04,
            Set {
                pos: &sorted,
                start: &start,
            },
            x,
            |j, _, _| a.push(j),
        );
        let mut b: Vec<usize> = (0..n)
            .filter(|&j| (sorted[j].truncate() - x).length() < 0.04)
            .collect();
        a.sort_unstable();
        b.sort_unstable();
        assert_eq!(a, b, "neighbours of {i}");
    }
}

#[test]
fn particle_count_and_mass_are_exact_without_emitters_or_sinks() {
    let mut sim = Simulation::new(tiny_dam());
    let n0 = sim.len();
    for _ in 0..40 {
        sim.step().expect("step");
        assert_eq!(sim.len(), n0);
    }
    let f = sim.frame();
    assert!(f.pos.iter().all(|p| p.is_finite()));
}

fn checksum(sim: &mut Simulation) -> u64 {
    let f = sim.frame();
    // FNV-1a over the exact bytes of positions and velocities, in id order
    let mut idx: Vec<usize> = (0..f.n).collect();
    idx.sort_by_key(|&i| f.id[i]);
    let mut h = 0xcbf29ce484222325u64;
    for i in idx {
        for b in bytemuck::bytes_of(&f.pos[i])
            .iter()
            .chain(bytemuck::bytes_of(&f.vel[i]))
        {
            h ^= *b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    }
    h
}

fn run_in_pool(threads: usize, steps: usize) -> u64 {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| {
        let mut sim = Simulation::new(tiny_dam());
        for _ in 0..steps {
            sim.step().expect("step");
        }
        checksum(&mut sim)
    })
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let one = run_in_pool(1, 30);
    assert_eq!(one, run_in_pool(2, 30));
    assert_eq!(one, run_in_pool(3, 30));
}

/// Golden checksum of 30 steps of the tiny dam break (DFSPH defaults). Re-mint only when a change
/// is meant to alter the physics, and say so in the commit.
const GOLDEN_30_STEPS: u64 = 0x3cf9_42c2_81c3_58f7;

#[test]
fn golden_checksum_of_the_reference_solver() {
    let got = run_in_pool(2, 30);
    assert_eq!(
        got, GOLDEN_30_STEPS,
        "the CPU reference changed: got {got:#x}"
    );
}

fn scene_err(yaml: &str) -> String {
    match Scene::from_yaml(yaml) {
        Ok(_) => panic!("scene should be rejected:\n{yaml}"),
        Err(e) => e.to_string(),
    }
}

const DOMAIN: &str = "domain: {min: [0, 0, 0], max: [1, 1, 1]}\n";

#[test]
fn bad_scene_files_name_the_key() {
    let e = scene_err(&format!("{DOMAIN}fluid_blokcs: []\n"));
    assert!(e.contains("fluid_blokcs") && e.contains("line 2"), "{e}");
    let e = scene_err(&format!(
        "{DOMAIN}fluid_blocks:\n  - {{min: [0, 0, 0], max: [1.5, 0.5, 0.5]}}\n"
    ));
    assert!(
        e.contains("fluid_blocks[0].max") && e.contains("outside the domain"),
        "{e}"
    );
    let e = scene_err(&format!(
        "{DOMAIN}fluid_blocks:\n  - {{min: [0, 0, 0], max: [0.5, 0.5, 0.5]}}\nobstacles:\n  - {{type: sphere, center: [0.2, 0.2, 0.2], radius: 0.1}}\n"
    ));
    assert!(e.contains("overlaps obstacles[0]"), "{e}");
    let e = scene_err(&format!(
        "{DOMAIN}fluid_blocks:\n  - {{min: [0, 0, 0], max: [0.2, 0.2, 0.1]}}\n  - {{min: [0.3, 0, 0], max: [0.4, 0.2, 0.1]}}\n  - {{min: [0.1, 0, 0], max: [0.3, 0.2, 0.1]}}\n"
    ));
    assert!(
        e.contains("fluid_blocks[2]") && e.contains("overlaps fluid_blocks[0]"),
        "{e}"
    );
    // blocks that only touch are one body of water
    let touching = Scene::from_yaml(&format!(
        "{DOMAIN}params: {{particle_spacing: 0.05}}\nfluid_blocks:\n  - {{min: [0, 0, 0], max: [0.2, 0.2, 0.1]}}\n  - {{min: [0.2, 0, 0], max: [0.4, 0.2, 0.1]}}\n"
    ))
    .expect("touching blocks are valid");
    assert_eq!(touching.positions.len(), 2 * 4 * 4 * 2);
    let e = scene_err(&format!(
        "{DOMAIN}capacity: 10\nfluid_blocks:\n  - {{min: [0, 0, 0], max: [0.2, 0.2, 0.2]}}\n"
    ));
    assert!(
        e.contains("capacity") && e.contains("below the initial particle count"),
        "{e}"
    );
    let e = scene_err(&format!("{DOMAIN}params: {{particle_spacing: 0}}\n"));
    assert!(
        e.contains("particle_spacing") && e.contains("out of range"),
        "{e}"
    );
    let e = scene_err(&format!("{DOMAIN}params: {{particle_spacing: -0.01}}\n"));
    assert!(e.contains("particle_spacing"), "{e}");
    let e = scene_err(&format!(
        "{DOMAIN}obstacles:\n  - {{type: cone, radius: 1}}\n"
    ));
    assert!(e.contains("cone"), "{e}");
    let e = scene_err(&format!(
        "{DOMAIN}params: {{dt_min: 0.01, dt_max: 0.001}}\n"
    ));
    assert!(e.contains("dt_min") && e.contains("dt_max"), "{e}");
    let e = scene_err(&format!(
        "{DOMAIN}regions:\n  - {{name: cup, min: [0, 0, 0], max: [0.2, 0.2, 0.2]}}\n  - {{name: cup, min: [0.5, 0, 0], max: [0.7, 0.2, 0.2]}}\n"
    ));
    assert!(
        e.contains("regions[1].name") && e.contains("duplicate name 'cup'"),
        "{e}"
    );
    let e = scene_err(&format!(
        "{DOMAIN}regions:\n  - {{name: cup, min: [0, 0, 0.3], max: [0.2, 0.2, 0.2]}}\n"
    ));
    assert!(
        e.contains("regions[0]") && e.contains("must be below max"),
        "{e}"
    );
    let e = scene_err(&format!(
        "{DOMAIN}regions:\n  - {{name: cup, min: [0, 0, 0], max: [0.2, 0.2, 0.2], shape: cone}}\n"
    ));
    assert!(e.contains("shape"), "{e}");
    assert!(matches!(
        Scene::from_yaml("domain: [1, 2"),
        Err(SceneError::Parse { .. })
    ));
}

#[test]
fn bad_parameters_are_rejected_with_name_value_and_range_and_change_nothing() {
    let mut p = FluidParams::default();
    let before = p.clone();
    let e = p
        .set("viscosity", &ParamValue::Double(f64::NAN))
        .expect_err("NaN");
    assert!(
        e.to_string().contains("viscosity") && e.to_string().contains("[0, 1]"),
        "{e}"
    );
    let e = p
        .set("viscosity", &ParamValue::Double(5.0))
        .expect_err("range");
    assert!(
        matches!(e, ParamError::OutOfRange { .. }) && e.to_string().contains('5'),
        "{e}"
    );
    assert!(matches!(
        p.set("viscosity", &ParamValue::String("x".into())),
        Err(ParamError::WrongType { .. })
    ));
    assert!(matches!(
        p.set("nope", &ParamValue::Bool(true)),
        Err(ParamError::Unknown(_))
    ));
    // a 3-vector of the wrong length says so, instead of "expects DoubleArray, got … (DoubleArray)"
    let e = p
        .set("gravity", &ParamValue::DoubleArray(vec![0.0, -9.81]))
        .expect_err("length");
    assert_eq!(
        e.to_string(),
        "parameter 'gravity' expects DoubleArray of 3 elements, got [0.0, -9.81] (DoubleArray of 2 elements)"
    );
    assert!(matches!(
        p.set("solver", &ParamValue::String("sph".into())),
        Err(ParamError::OutOfRange { .. })
    ));
    let batch = vec![
        ("viscosity".to_string(), ParamValue::Double(0.01)),
        ("dt_min".to_string(), ParamValue::Double(0.5)),
    ];
    assert!(p.set_many(&batch, true).is_err());
    let batch = vec![
        ("dt_min".to_string(), ParamValue::Double(0.01)),
        ("dt_max".to_string(), ParamValue::Double(0.001)),
    ];
    assert!(matches!(
        p.set_many(&batch, true),
        Err(ParamError::Contradiction(_))
    ));
    assert!(matches!(
        p.set_many(
            &[("particle_spacing".to_string(), ParamValue::Double(0.02))],
            true
        ),
        Err(ParamError::ReadOnly(_))
    ));
    assert_eq!(
        p, before,
        "a rejected change must leave the parameters untouched"
    );
}

fn nozzle(speed: f64) -> EmitterDef {
    EmitterDef {
        name: "n".into(),
        position: [0.1, 0.1, 0.2],
        direction: [1.0, 0.0, 0.0],
        radius: 0.03,
        speed,
        start: 0.0,
        stop: None,
        enabled: true,
    }
}

/// Stress seed 182: a nozzle added at run time, faster than anything in the scene file, must
/// raise the derived speed of sound (and the seed's stiffness), or WCSPH runs at a Mach number
/// near 1 and compresses the jet to twice ρ0.
#[test]
fn runtime_emitter_raises_the_derived_speed_of_sound() {
    let scene = Scene::from_yaml(
        "domain: {min: [0, 0, 0], max: [0.6, 0.2, 0.3]}\ncapacity: 4000\nparams: {particle_spacing: 0.02, solver: wcsph}\nfluid_blocks: [{min: [0, 0, 0], max: [0.2, 0.2, 0.1]}]\n",
    )
    .expect("scene");
    let mut sim = Simulation::new(scene);
    let before = sim.speed_of_sound();
    assert!(
        (before - 10.0 * sim.scene().v_max_estimate(sim.params())).abs() < 1e-9,
        "without emitters c0 is 10 × the scene's estimate"
    );
    sim.set_emitter(nozzle(5.0)).expect("emitter");
    assert!(
        (sim.speed_of_sound() - 50.0).abs() < 1e-6,
        "a 5 m/s nozzle gives c0 = 50 m/s, got {} (before: {before})",
        sim.speed_of_sound()
    );
    assert!(sim.remove_emitter("n"));
    assert!((sim.speed_of_sound() - before).abs() < 1e-9);
}

#[test]
fn emitter_pauses_at_speed_zero_and_resumes() {
    let scene = Scene::from_yaml(
        "domain: {min: [0, 0, 0], max: [0.6, 0.2, 0.3]}\ncapacity: 4000\nparams: {particle_spacing: 0.02}\n",
    )
    .expect("scene");
    let mut sim = Simulation::new(scene);
    sim.set_emitter(nozzle(1.0)).expect("emitter");
    for _ in 0..10 {
        sim.step().expect("step");
    }
    let emitted = sim.len();
    assert!(emitted > 0, "the nozzle emits");
    sim.set_emitter(nozzle(0.0)).expect("pause");
    for _ in 0..10 {
        sim.step().expect("step");
    }
    assert_eq!(sim.len(), emitted, "speed 0 pauses the nozzle");
    sim.set_emitter(nozzle(1.0)).expect("resume");
    for _ in 0..10 {
        sim.step().expect("step");
    }
    assert!(sim.len() > emitted, "raising the speed resumes it");
    assert!(sim.remove_emitter("n"));
    let n = sim.len();
    sim.step().expect("step");
    assert_eq!(sim.len(), n);
}

#[test]
fn sinks_remove_particles_and_the_pipeline_skips_disabled_features() {
    let mut sim = Simulation::new(tiny_dam());
    let minimal = sim.features();
    let stages = minimal.recipe().stages(|_| 1);
    for s in FEATURE_STAGES.into_iter().chain([Stage::SeedForces]) {
        assert!(
            !stages.contains(&s) || (s == Stage::Viscosity && minimal.viscosity),
            "{s} in {stages:?}"
        );
    }
    sim.set_params(&[
        ("viscosity".into(), ParamValue::Double(0.0)),
        ("artificial_viscosity".into(), ParamValue::Double(0.0)),
    ])
    .expect("params");
    let stages = sim.features().recipe().stages(|_| 1);
    assert!(!stages.contains(&Stage::Viscosity));
    sim.set_sink(sph_fluid::emit::SinkDef {
        name: "s".into(),
        min: [0.0; 3],
        max: [0.05, 0.08, 0.05],
        enabled: true,
    })
    .expect("sink");
    let full = sim.features().recipe().stages(|_| 1);
    assert!(full.contains(&Stage::Sink));
    let n0 = sim.len();
    sim.step().expect("step");
    assert!(sim.len() < n0, "the sink removed particles");
}

/// The real CPU backend with one fault injected: the first step's result gets a NaN velocity.
struct NanOnce {
    inner: sph_fluid::cpu::CpuSolver,
    fired: bool,
}

impl Backend for NanOnce {
    fn name(&self) -> &'static str {
        "cpu"
    }
    fn step(&mut self, input: &StepInput<'_>) -> BackendReport {
        let mut rep = self.inner.step(input);
        if !self.fired {
            self.fired = true;
            let mut p = self.inner.particles().clone();
            p.vel[0].x = f32::NAN;
            self.inner.load(&p);
            rep.finite = false;
        }
        rep
    }
    fn len(&self) -> usize {
        self.inner.len()
    }
    fn save(&mut self) {
        self.inner.save()
    }
    fn restore_saved(&mut self) {
        self.inner.restore_saved()
    }
    fn clear_warm_start(&mut self) {
        self.inner.clear_warm_start()
    }
    fn frame(&mut self, u: &sph_fluid::uniforms::SimUniforms, out: &mut Frame) {
        self.inner.frame(u, out)
    }
    fn load(&mut self, p: &Particles) {
        self.inner.load(p)
    }
    fn remake(&self, _statics: &Statics, p: Particles) -> Result<Box<dyn Backend>, Box<Unmade>> {
        // what a lost GPU device answers
        Err(Box::new(Unmade {
            why: "injected: the device was lost".into(),
            particles: p,
        }))
    }
}

/// A backend that cannot be rebuilt (a lost GPU device) does not leave the reset without one:
/// the simulation goes on with the CPU backend, back at the scene's start.
#[test]
fn reset_goes_on_with_the_cpu_when_the_backend_cannot_be_rebuilt() {
    let mut sim = Simulation::with_backend(tiny_dam(), |statics, particles| {
        Box::new(NanOnce {
            inner: sph_fluid::cpu::CpuSolver::new(statics, particles),
            fired: false,
        })
    });
    let n0 = sim.len();
    for _ in 0..3 {
        sim.step().expect("step");
    }
    assert_eq!(sim.totals.rollbacks, 1, "the injected NaN was rolled back");
    sim.reset().expect("reset");
    assert_eq!(sim.backend_name(), "cpu");
    assert_eq!((sim.steps(), sim.len()), (0, n0));
    let mut reference = Simulation::new(tiny_dam());
    let (a, b) = (sim.step().expect("step"), reference.step().expect("step"));
    // a rebuilt NanOnce would inject again and halve the step
    assert_eq!(a.dt, b.dt, "the same state as a fresh CPU simulation");
    assert_eq!(sim.totals.rollbacks, 0);
    assert_eq!(sim.frame().pos, reference.frame().pos);
}

#[test]
fn a_step_that_produces_nan_is_rolled_back_with_half_the_dt() {
    let mut reference = Simulation::new(tiny_dam());
    let dt_ref = reference.step().expect("step").dt;
    let mut sim = Simulation::with_backend(tiny_dam(), |statics, particles| {
        Box::new(NanOnce {
            inner: sph_fluid::cpu::CpuSolver::new(statics, particles),
            fired: false,
        })
    });
    let st = sim.step().expect("the guard recovers");
    assert_eq!(st.rollbacks, 1);
    assert!(
        (st.dt - 0.5 * dt_ref).abs() < 1e-12,
        "dt {} after a rollback, {} without",
        st.dt,
        dt_ref
    );
    assert!(
        sim.frame().vel.iter().all(|v| v.is_finite()),
        "the NaN state was discarded"
    );
    // a state that is already broken cannot be stepped: the error says so and nothing panics
    let mut broken = Simulation::new(tiny_dam());
    let mut state = Simulation::new(tiny_dam());
    state.step().expect("step");
    let f = state.frame().clone();
    let mut bad = sph_fluid::particles::Particles::new(f.n, &[], &[]);
    for i in 0..f.n {
        bad.push(f.pos[i].truncate(), f.vel[i].truncate());
    }
    bad.vel[3].z = f32::INFINITY;
    broken.set_particles(&bad);
    assert!(matches!(
        broken.step(),
        Err(sph_fluid::solver::SolverError::Diverged(..))
    ));
}

#[test]
fn every_shipped_scene_loads_and_steps() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/launch_scripts/scenes");
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).expect("scenes folder") {
        let path = entry.expect("entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("yaml") {
            continue;
        }
        let scene = Scene::load(path.to_str().expect("utf-8 path"))
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(scene.capacity >= scene.positions.len());
        let mut sim = Simulation::new(scene);
        sim.step()
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        seen += 1;
    }
    assert!(seen >= 3, "dam_break, nozzle_fill and obstacles ship");
    let embedded = Scene::default_scene();
    assert_eq!(embedded.file.name, "dam_break");
}

#[test]
fn the_parameter_reference_documents_every_parameter() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/parameters.md"))
        .expect("docs/parameters.md");
    for p in sph_fluid::params::FLUID_PARAMS {
        assert!(
            doc.contains(&format!("| `{}` |", p.name)),
            "docs/parameters.md lacks parameter `{}`",
            p.name
        );
    }
}

/// The README is a user's map of at most 300 lines, and no Markdown link in it or in `docs/`
/// points at a file that is not in the repository (web links are not checked).
#[test]
fn the_readme_is_short_and_every_local_link_resolves() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README");
    let lines = readme.lines().count();
    assert!(lines <= 300, "README.md has {lines} lines (at most 300)");
    let mut files = vec![root.join("README.md")];
    let mut dirs = vec![root.join("docs")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).expect("docs") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                files.push(p);
            }
        }
    }
    let mut checked = 0;
    for f in &files {
        let text = std::fs::read_to_string(f).expect("read");
        let mut rest = text.as_str();
        while let Some(k) = rest.find("](") {
            rest = &rest[k + 2..];
            let Some(end) = rest.find(')') else { break };
            let target = rest[..end].split('#').next().unwrap_or("");
            rest = &rest[end..];
            if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            let path = f.parent().expect("dir").join(target);
            assert!(
                path.exists(),
                "{}: the link `{target}` points at no file in the repository",
                f.display()
            );
            checked += 1;
        }
    }
    assert!(checked >= 10, "local links checked: {checked}");
}

#[test]
fn switching_the_solver_while_running_stays_finite() {
    let mut sim = Simulation::new(tiny_dam());
    for solver in ["seed", "wcsph", "dfsph", "seed", "dfsph"] {
        sim.set_params(&[("solver".into(), ParamValue::String(solver.into()))])
            .expect("switch");
        for _ in 0..5 {
            sim.step().unwrap_or_else(|e| panic!("{solver}: {e}"));
        }
        let f = sim.frame();
        assert!(
            f.pos.iter().chain(&f.vel).all(|v| v.is_finite()),
            "{solver}"
        );
    }
    let psi = sim.statics().boundary[0].w;
    assert!(psi > 0.0);
}

/// The iteration-count rule: a solve that stops at `dfsph_max_iterations` unconverged is
/// counted, and the next step is shorter than the CFL rule alone would give; solves that
/// converge in few iterations let dt grow back, never above the CFL rule.
#[test]
fn a_solve_at_its_iteration_cap_is_counted_and_shortens_the_next_step() {
    use sph_fluid::physics::dt_iteration_factor;
    assert_eq!(dt_iteration_factor(100, 100), 0.5);
    assert_eq!(dt_iteration_factor(60, 100), 0.8);
    assert_eq!(dt_iteration_factor(30, 100), 1.0);
    assert_eq!(dt_iteration_factor(20, 100), 1.1);

    let mut sim = Simulation::new(tiny_dam());
    sim.set_params(&[
        ("dfsph_min_iterations".into(), ParamValue::Integer(1)),
        ("dfsph_max_iterations".into(), ParamValue::Integer(1)),
        ("dfsph_max_density_error".into(), ParamValue::Double(0.01)),
    ])
    .expect("valid parameters");
    let mut hits = 0;
    let mut shortened = false;
    for _ in 0..20 {
        let before = sim.adaptive_dt();
        let st = sim.step().expect("step");
        assert_eq!(st.dt, before, "the step runs at the dt the rule announced");
        let capped = st.density_iterations >= 1 && st.density_error_pct > 0.01;
        assert_eq!(
            st.cap_hits >= 1,
            capped || st.divergence_error_pct > 0.1,
            "cap_hits {} with density error {} % after {} iteration(s)",
            st.cap_hits,
            st.density_error_pct,
            st.density_iterations
        );
        hits += st.cap_hits;
        shortened |= st.cap_hits > 0 && sim.adaptive_dt() < st.dt;
    }
    assert!(hits > 0, "one iteration does not converge a falling dam");
    assert_eq!(sim.totals.cap_hits, hits, "the totals count every cap hit");
    assert!(shortened, "a cap hit shortens the next step");
    // with the cap lifted, converging solves grow dt back to the CFL rule's
    sim.set_params(&[("dfsph_max_iterations".into(), ParamValue::Integer(1000))])
        .expect("valid parameters");
    let mut dt = Vec::new();
    for _ in 0..60 {
        dt.push(sim.step().expect("step").dt);
    }
    assert!(dt[59] > dt[0], "dt grows back: {} → {}", dt[0], dt[59]);
}

/// The measured density error of a step is the compression max(ρ − ρ0, 0)/ρ0 of the summation
/// density the step computed (the positions the last step produced): its mean and maximum over
/// the particles, for every method, and the run's totals add the means and keep the maximum.
#[test]
fn the_measured_density_error_is_the_compression_of_the_step_density() {
    for solver in ["dfsph", "wcsph", "seed"] {
        let mut sim = Simulation::new(tiny_dam());
        sim.set_params(&[("solver".into(), ParamValue::String(solver.into()))])
            .expect("valid parameters");
        let rho0 = sim.params().rest_density;
        let (mut sum, mut max) = (0.0f64, 0.0f64);
        for _ in 0..30 {
            sim.request_frame();
            let st = sim.step().expect("step");
            let f = sim.frame();
            let c: Vec<f64> = f.density[..f.n]
                .iter()
                .map(|&d| (d as f64 - rho0).max(0.0) / rho0 * 100.0)
                .collect();
            let mean = c.iter().sum::<f64>() / f.n as f64;
            let top = c.iter().copied().fold(0.0, f64::max);
            assert!(
                (st.measured_density_error_pct - mean).abs() <= 1e-6 + 1e-4 * mean,
                "{solver}: measured mean {} % against {mean} % from the frame",
                st.measured_density_error_pct
            );
            assert!(
                (st.measured_density_error_max_pct - top).abs() <= 1e-4 * top.max(1e-6),
                "{solver}: measured max {} % against {top} % from the frame",
                st.measured_density_error_max_pct
            );
            sum += st.measured_density_error_pct;
            max = max.max(st.measured_density_error_max_pct);
        }
        assert!(max > 0.0, "{solver}: a falling dam compresses somewhere");
        let t = &sim.totals;
        assert!((t.measured_density_error_pct - sum).abs() <= 1e-9 * sum.max(1.0));
        assert_eq!(t.measured_density_error_max_pct, max);
    }
}

/// The largest viscosity the parameter table allows (1 m²/s) runs without a rollback, on every
/// method: the explicit viscous limit on dt uses the kernel's smoothing length (half the
/// support). With the support in its place the step was 4× too long, and ν = 1 rolled back
/// over and over (the node halved dt 22 times and never recovered).
#[test]
fn the_largest_viscosity_in_range_runs_without_rollbacks() {
    let max = match FluidParams::spec("viscosity").map(|s| &s.range) {
        Some(sph_fluid::params::ParamRange::Float { max, .. }) => *max,
        other => panic!("viscosity's range: {other:?}"),
    };
    for solver in ["dfsph", "wcsph", "seed"] {
        let mut sim = Simulation::new(tiny_dam());
        sim.set_params(&[
            ("solver".into(), ParamValue::String(solver.into())),
            ("viscosity".into(), ParamValue::Double(max)),
        ])
        .expect("in range");
        for _ in 0..150 {
            sim.step().expect("steps");
        }
        assert_eq!(
            sim.totals.rollbacks, 0,
            "{solver} at viscosity {max} m^2/s rolled back"
        );
    }
}

/// Every runtime parameter at each end of its declared range, on every method, changed while
/// the simulation runs: no error, no rollback left unresolved, every particle finite and inside
/// the domain. A value that cannot be set alone (it contradicts another parameter's default,
/// e.g. `dt_min` above the default `dt_max`) is set together with what it needs.
#[test]
fn every_runtime_parameter_at_its_range_ends_runs() {
    use sph_fluid::params::{ParamKind, ParamRange};
    let (mut cases, mut failures) = (0, Vec::new());
    for solver in ["dfsph", "wcsph", "seed"] {
        for spec in FLUID_PARAMS.iter().filter(|s| s.runtime) {
            let ends: Vec<ParamValue> = match (&spec.range, spec.kind) {
                (ParamRange::Float { min, max }, ParamKind::Double) => {
                    vec![ParamValue::Double(*min), ParamValue::Double(*max)]
                }
                (ParamRange::Float { min, max }, ParamKind::DoubleArray) => vec![
                    ParamValue::DoubleArray(vec![*min; 3]),
                    ParamValue::DoubleArray(vec![*max; 3]),
                ],
                (ParamRange::Int { min, max }, _) => {
                    vec![ParamValue::Integer(*min), ParamValue::Integer(*max)]
                }
                _ => continue, // choices: the solver loop covers them
            };
            for v in ends {
                let mut sim = Simulation::new(tiny_dam());
                sim.set_params(&[("solver".into(), ParamValue::String(solver.into()))])
                    .expect("solver");
                for _ in 0..5 {
                    sim.step().expect("warm-up");
                }
                let mut change = vec![(spec.name.to_string(), v.clone())];
                // the companions a range end needs
                match spec.name {
                    "dt_min" => change.push(("dt_max".into(), ParamValue::Double(0.1))),
                    "dt_max" => change.push(("dt_min".into(), ParamValue::Double(1e-8))),
                    "dfsph_min_iterations" => {
                        change.push(("dfsph_max_iterations".into(), ParamValue::Integer(1000)))
                    }
                    "dfsph_max_iterations" => {
                        change.push(("dfsph_min_iterations".into(), ParamValue::Integer(1)))
                    }
                    _ => {}
                }
                sim.set_params(&change)
                    .unwrap_or_else(|e| panic!("{solver}: {change:?} refused: {e}"));
                cases += 1;
                let case = format!("{solver}, {} = {v}", spec.name);
                if let Some(e) = (0..31).find_map(|k| {
                    if k == 30 {
                        sim.request_frame();
                    }
                    sim.step().err().map(|e| format!("step {k}: {e}"))
                }) {
                    failures.push(format!("{case}: {e}"));
                    continue;
                }
                let (lo, hi) = sim.scene().domain();
                let f = sim.frame();
                let outside = f.pos[..f.n].iter().map(|p| p.truncate()).find(|p| {
                    !(p.is_finite()
                        && p.cmpge(lo - Vec3::splat(1e-5)).all()
                        && p.cmple(hi + Vec3::splat(1e-5)).all())
                });
                if let Some(p) = outside {
                    failures.push(format!("{case}: a particle at {p}"));
                }
            }
        }
    }
    assert!(cases >= 90, "cases run: {cases}");
    assert!(
        failures.is_empty(),
        "{} of {cases} failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// `dfsph_linear_solver = auto` chooses by the liquid's depth: a shallow dam runs relaxed
/// Jacobi; a column deeper than `AUTO_DEEP` particle spacings starts on the two-level solve (from
/// its initial hydrostatic pressure, before any step) and hands back to Jacobi once it has spread
/// below `AUTO_SHALLOW`; a reset starts from the scene's choice again; a named solve is never
/// overridden.
#[test]
fn the_auto_linear_solver_follows_the_liquid_depth() {
    use sph_fluid::params::LinearSolver;
    use sph_fluid::solver::{AUTO_DEEP, AUTO_SHALLOW};
    let auto = || {
        vec![(
            "dfsph_linear_solver".to_string(),
            ParamValue::String("auto".into()),
        )]
    };
    let mut sim = Simulation::new(tiny_dam());
    assert_eq!(sim.linear_solver(), LinearSolver::Jacobi, "the default");
    sim.set_params(&auto()).expect("valid parameters");
    for _ in 0..20 {
        sim.step().expect("step");
        assert!(sim.liquid_depth() < AUTO_DEEP, "{}", sim.liquid_depth());
        assert_eq!(
            sim.linear_solver(),
            LinearSolver::Jacobi,
            "an 8-dp dam stays on Jacobi"
        );
    }
    // a 24-dp column, 4 x 2 particles across, at the end of a tank 1.2 m long
    let tall = |solve: &str| {
        Scene::from_yaml(&format!(
            "name: tall\ndomain: {{min: [0, 0, 0], max: [1.2, 0.04, 0.6]}}\n\
             params: {{particle_spacing: 0.02, dfsph_linear_solver: {solve}}}\n\
             fluid_blocks:\n  - {{min: [0, 0, 0], max: [0.08, 0.04, 0.48]}}\n"
        ))
        .expect("valid tall scene")
    };
    let mut sim = Simulation::new(tall("auto"));
    assert!(
        (sim.liquid_depth() - 24.0).abs() < 1.0,
        "the hydrostatic depth: {}",
        sim.liquid_depth()
    );
    assert_eq!(
        sim.linear_solver(),
        LinearSolver::TwoLevel,
        "a deep column starts on the two-level solve"
    );
    sim.step().expect("step");
    assert!(
        sim.last_stages().contains(&Stage::Coarse),
        "its first step runs the coarse stage"
    );
    let mut back = None;
    while sim.time() < 1.0 && back.is_none() {
        sim.step().expect("step");
        if sim.linear_solver() == LinearSolver::Jacobi {
            back = Some(sim.liquid_depth());
        }
    }
    let depth = back.expect("the spread column hands back to Jacobi within 1 s");
    assert!(depth < AUTO_SHALLOW, "handed back at a depth of {depth}");
    sim.reset().expect("reset");
    assert_eq!(
        sim.linear_solver(),
        LinearSolver::TwoLevel,
        "a reset starts from the scene's choice"
    );
    let mut named = Simulation::new(tall("jacobi"));
    for _ in 0..5 {
        named.step().expect("step");
        assert_eq!(named.linear_solver(), LinearSolver::Jacobi, "named: kept");
    }
}

/// The wall contact of stage `integrate`: a particle that would cross a wall face or an obstacle
/// in one step drifts only to `gap` short of it and keeps no velocity into it, its tangential
/// velocity kept; one already closer cannot approach but may leave; one far away or beyond the
/// contact's reach is untouched; one inside an obstacle is left to the escape guard.
/// `no_slip_walls` in a scene file: the faces named stick, the others (and obstacles, inside the
/// domain) slip; a wall sample belongs to a face when it lies across it; a bad face name is a
/// clear error.
#[test]
fn no_slip_faces_come_from_the_scene_file() {
    let yaml = |walls: &str| {
        format!(
            "domain: {{min: [0, 0, 0], max: [1, 0.5, 0.5]}}\nparams: {{particle_spacing: 0.05}}\n\
             fluid_blocks: [{{min: [0, 0, 0], max: [0.2, 0.5, 0.2]}}]\n{walls}"
        )
    };
    let sim =
        Simulation::new(Scene::from_yaml(&yaml("no_slip_walls: [z_min, x_max]\n")).expect("valid"));
    let u = sim.uniforms(1e-3);
    let at = |x: f32, y: f32, z: f32| sph_fluid::physics::no_slip_wall(&u, Vec3::new(x, y, z));
    assert!(at(0.5, 0.25, -0.01), "below the floor");
    assert!(at(1.01, 0.25, 0.25), "beyond x max");
    assert!(
        at(-0.01, 0.25, -0.01),
        "the edge of a free face and a no-slip one"
    );
    assert!(!at(-0.01, 0.25, 0.25), "x min slips");
    assert!(
        !at(0.5, 0.51, 0.25) && !at(0.5, 0.25, 0.51),
        "y max and z max slip"
    );
    assert!(!at(0.5, 0.25, 0.25), "inside: an obstacle's sample slips");
    let free = Simulation::new(Scene::from_yaml(&yaml("")).expect("valid"));
    assert_eq!(
        free.uniforms(1e-3).no_slip,
        0,
        "the default: every wall slips"
    );
    let err = Scene::from_yaml(&yaml("no_slip_walls: [floor]\n")).expect_err("a bad face");
    assert!(err.to_string().contains("floor"), "{err}");
}

/// Obstacle names: the scene's, or `obstacle_<i>`; a name that is no ROS name token, or one
/// used twice, is a clear error naming the obstacle.
#[test]
fn obstacles_are_named_for_their_topics() {
    let yaml = |obstacles: &str| {
        format!(
            "domain: {{min: [0, 0, 0], max: [1, 0.5, 0.5]}}\nparams: {{particle_spacing: 0.05}}\n\
             fluid_blocks: [{{min: [0, 0, 0], max: [0.2, 0.5, 0.2]}}]\nobstacles:\n{obstacles}"
        )
    };
    let box_ =
        |name: &str| format!("  - {{type: box, {name}min: [0.5, 0, 0], max: [0.6, 0.1, 0.1]}}\n");
    let ball = |name: &str| {
        format!("  - {{type: sphere, {name}center: [0.8, 0.25, 0.3], radius: 0.05}}\n")
    };
    let s = Scene::from_yaml(&yaml(&(box_("name: cup, ") + &ball("")))).expect("valid");
    let names: Vec<String> = (s.file.obstacles.iter().enumerate())
        .map(|(i, o)| o.name(i))
        .collect();
    assert_eq!(names, ["cup", "obstacle_1"]);
    for bad in [
        "name: 2cup, ",
        "name: my cup, ",
        "name: a__b, ",
        "name: '', ",
    ] {
        let err = Scene::from_yaml(&yaml(&box_(bad))).expect_err(bad);
        assert!(
            err.to_string().contains("obstacles[0].name"),
            "{bad}: {err}"
        );
    }
    let err = Scene::from_yaml(&yaml(&(box_("name: cup, ") + &ball("name: cup, "))))
        .expect_err("a duplicate");
    assert!(
        err.to_string().contains("obstacles[1].name")
            && err.to_string().contains("duplicate name 'cup'"),
        "{err}"
    );
    // an unnamed obstacle's default cannot be taken by a named one either
    let err = Scene::from_yaml(&yaml(&(box_("") + &ball("name: obstacle_0, "))))
        .expect_err("a duplicate default");
    assert!(err.to_string().contains("obstacles[1].name"), "{err}");
}

#[test]
fn the_wall_contact_stops_a_particle_short_of_a_wall() {
    use sph_fluid::cpu::integrate::contact;
    use sph_fluid::scene::Obstacle;
    let walls = (Vec3::ZERO, Vec3::ONE);
    let (dt, gap) = (0.01f32, (0.001f32, 0.01f32));
    let close = |a: f32, b: f32| (a - b).abs() < 1e-5;

    // the floor: 5 mm above it at 1 m/s down would end 5 mm below it
    let x = Vec3::new(0.5, 0.5, 0.005);
    let mut v = Vec3::new(0.5, -0.2, -1.0);
    let u = contact(x, &mut v, dt, gap, walls, &[]).expect("acts");
    assert!(close((x + u * dt).z, gap.0), "drifts to the gap: {u}");
    assert_eq!((u.x, u.y), (0.5, -0.2), "the tangential drift is kept");
    assert_eq!(v, Vec3::new(0.5, -0.2, 0.0), "and stops there");
    // the ceiling and a side wall at once (an edge)
    let x = Vec3::new(0.998, 0.5, 0.997);
    let mut v = Vec3::new(1.0, 0.0, 1.0);
    let u = contact(x, &mut v, dt, gap, walls, &[]).expect("acts");
    let y = x + u * dt;
    assert!(close(y.x, 1.0 - gap.0) && close(y.z, 1.0 - gap.0), "{y}");
    assert_eq!(v, Vec3::ZERO);
    // within the gap already: no approach, leaving is free
    let x = Vec3::new(0.5, 0.5, 0.0004);
    let mut v = Vec3::new(0.0, 0.0, -1.0);
    let u = contact(x, &mut v, dt, gap, walls, &[]).expect("acts");
    assert_eq!((u.z, v.z), (0.0, 0.0));
    let mut v = Vec3::new(0.0, 0.0, 1.0);
    assert_eq!(contact(x, &mut v, dt, gap, walls, &[]), None);
    // far from every wall, or slow enough: untouched
    let mut v = Vec3::new(3.0, -3.0, 3.0);
    assert_eq!(contact(Vec3::splat(0.5), &mut v, dt, gap, walls, &[]), None);
    let mut v = Vec3::new(0.0, 0.0, -0.3);
    assert_eq!(
        contact(Vec3::new(0.5, 0.5, 0.005), &mut v, dt, gap, walls, &[]),
        None
    );
    assert_eq!(v, Vec3::new(0.0, 0.0, -0.3));

    // a sphere, approached along its normal with a tangential part
    let ball = [Obstacle::Sphere {
        center: [0.5, 0.5, 0.5],
        radius: 0.1,
        name: None,
    }];
    let x = Vec3::new(0.5, 0.5, 0.605);
    let mut v = Vec3::new(0.2, 0.0, -1.0);
    let u = contact(x, &mut v, dt, gap, walls, &ball).expect("acts");
    assert!(close(u.z, -(0.005 - gap.0) / dt) && u.x == 0.2, "{u}");
    assert_eq!(v, Vec3::new(0.2, 0.0, 0.0));
    // a box's edge, approached diagonally: the normal points from the edge to the particle
    let block = [Obstacle::Box {
        min: [0.4, 0.0, 0.0],
        max: [0.6, 1.0, 0.2],
        name: None,
    }];
    let x = Vec3::new(0.395, 0.5, 0.205);
    let mut v = Vec3::new(1.0, 0.0, -1.0);
    let u = contact(x, &mut v, dt, gap, walls, &block).expect("acts");
    let nrm = Vec3::new(-1.0, 0.0, 1.0).normalize();
    let d = (x - Vec3::new(0.4, 0.5, 0.2)).length();
    assert!(close(u.dot(nrm), -(d - gap.0) / dt), "{u}");
    assert!(v.dot(nrm).abs() < 1e-5, "no velocity into the edge: {v}");
    // inside the box: the guard's business
    let mut v = Vec3::new(0.0, 0.0, -1.0);
    assert_eq!(
        contact(Vec3::new(0.5, 0.5, 0.1), &mut v, dt, gap, walls, &block),
        None
    );
}

/// The obstacles' wrenches of a frame taken before the first step (no density yet) are finite,
/// and after a few steps of the shipped buoyancy scene the box is pushed up.
#[test]
fn obstacle_wrenches_are_finite_from_the_first_frame() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/launch_scripts/scenes/buoyancy.yaml"
    );
    let mut sim = Simulation::new(Scene::load(path).expect("buoyancy.yaml"));
    let (statics, params) = (sim.statics().clone(), sim.params().clone());
    let w = sph_fluid::bodies::wrenches(sim.frame(), &statics, &params);
    assert_eq!(w.len(), 1);
    assert!(w[0].force.is_finite() && w[0].torque.is_finite(), "{w:?}");
    for _ in 0..3 {
        sim.step().expect("a step");
    }
    sim.request_frame();
    let w = sph_fluid::bodies::wrenches(sim.frame(), &statics, &params);
    assert!(w[0].force.z > 0.0, "buoyancy points up: {w:?}");
}
