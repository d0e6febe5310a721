//! The solver: the per-step uniforms shared with WGSL, the pipeline assembled from what a scene
//! enables, the adaptive time step, the NaN guard with rollback, and [`Simulation`], which owns
//! the parameters, emitters, sinks and simulated time and drives a backend.
//!
//! Reads: a [`Scene`] and parameter changes. Writes: the particle state (through the backend)
//! and [`StepStats`].

use crate::backend::{Backend, BackendReport, Frame, SolveSettings, Statics, StepInput};
use crate::cpu::CpuSolver;
use crate::emit::{Emitter, EmitterDef, SinkDef};
use crate::grid::Grid;
use crate::params::{FluidParams, LinearSolver, Method, ParamError};
use crate::particles::Particles;
use crate::physics::{DENSITY_WARM_START, TAIT_GAMMA};
use crate::recipe::{Features, Recipe, Solve, Stage};
use crate::scene::Scene;
use crate::uniforms::SimUniforms;
use glam::Vec3;
use serde::Serialize;
use std::time::Instant;

/// Statistics of one step (also what the node publishes on `fluid/stats`).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct StepStats {
    /// Simulated time after the step (s).
    pub t: f64,
    /// Time step used (s).
    pub dt: f64,
    /// Steps taken so far.
    pub steps: u64,
    /// DFSPH divergence-solve iterations in this step.
    pub divergence_iterations: u32,
    /// DFSPH density-solve iterations in this step.
    pub density_iterations: u32,
    /// Final average density error of the density solve (%), or the average compression (WCSPH,
    /// seed).
    pub density_error_pct: f64,
    /// Final average divergence error (% of ρ0 per dt).
    pub divergence_error_pct: f64,
    /// Measured density error (%): the mean compression max(ρ − ρ0, 0)/ρ0 of the summation
    /// density of the positions the last step produced (taken at the start of this step, so it
    /// lags one step). Unlike `density_error_pct` of DFSPH (the solve's predicted error), this is
    /// what the fluid did. In `totals`: the sum over the steps (divide by `steps` for the mean).
    pub measured_density_error_pct: f64,
    /// The largest compression of the same measurement (%). In `totals`: the largest over the
    /// steps.
    pub measured_density_error_max_pct: f64,
    /// Active particles.
    pub particles: usize,
    /// Escape-guard corrections in this step (healthy: 0).
    pub escapes: u32,
    /// Speed-clamp activations in this step.
    pub speed_clamps: u32,
    /// Wall contacts in this step: particles whose velocity into a wall or obstacle was limited
    /// before the drift (`physics::WALL_CONTACT_GAP`; fluid at zero pressure reaching a wall).
    pub wall_contacts: u32,
    /// Particles emitted in this step.
    pub emitted: u32,
    /// Particles removed by sinks in this step.
    pub sunk: u32,
    /// Emitter candidates dropped (occupied space or full capacity).
    pub emit_blocked: u32,
    /// Rollbacks after a NaN/Inf in this step.
    pub rollbacks: u32,
    /// DFSPH solves of this step that stopped at `dfsph_max_iterations` without converging
    /// (0–2; healthy: 0). The next time step shrinks when it is not 0.
    pub cap_hits: u32,
    /// Largest speed at the end of the step (m/s).
    pub v_max: f64,
    /// Wall time of the step (ms).
    pub wall_ms: f64,
    /// Backend name.
    pub backend: &'static str,
}

/// Errors of the solver.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    /// The state kept blowing up even at the smallest time step.
    #[error("the simulation diverged: NaN/Inf persisted after {0} rollbacks down to dt = {1:e} s")]
    Diverged(u32, f64),
    /// A rejected parameter change.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A rejected emitter or sink.
    #[error("{0}")]
    Invalid(String),
    /// The backend failed (GPU device lost, validation error): rebuild it or fall back to CPU.
    #[error("backend failure: {0}")]
    Backend(String),
    /// The step was interrupted ([`Simulation::interrupter`]); the state is the one before it.
    #[error("the step was interrupted")]
    Interrupted,
}

/// The simulation: parameters, emitters, sinks, time, rollback and a backend.
pub struct Simulation {
    scene: Scene,
    params: FluidParams,
    statics: Statics,
    backend: Box<dyn Backend>,
    frame: Frame,
    frame_steps: Option<u64>,
    emitters: Vec<Emitter>,
    sinks: Vec<SinkDef>,
    t: f64,
    steps: u64,
    dt_factor: f64,
    /// The iteration-count rule's factor on the CFL step (≤ 1, see
    /// [`physics::dt_iteration_factor`](crate::physics::dt_iteration_factor)).
    iter_factor: f64,
    good_steps: u64,
    last_v_max: f32,
    last_a_max: f32,
    c0: f64,
    seed_k: f64,
    /// [`Simulation::v_max_estimate`], re-derived with c0 whenever parameters or emitters change.
    v_est: f64,
    /// The recipe of the last step (its emitters: candidates were due).
    last_recipe: Option<Recipe>,
    /// Raised by another thread to stop the running step early (see [`Simulation::interrupter`]).
    interrupt: std::sync::Arc<std::sync::atomic::AtomicBool>,
    /// DFSPH iterations (divergence, density) of the last step.
    last_iters: (u32, u32),
    /// `dfsph_linear_solver = auto` runs the two-level solve (the liquid was deep at the start
    /// and has not yet stayed shallow for [`AUTO_DWELL`] steps), not Jacobi.
    auto_twolevel: bool,
    /// Consecutive steps at a depth below [`AUTO_SHALLOW`] while `auto_twolevel`.
    shallow_steps: u32,
    /// The depth of the deepest liquid, in particle spacings, as the last step's pressure gives
    /// it ([`Simulation::liquid_depth`]).
    depth: f64,
    /// Whether each step computes the frame's free-surface flags ([`Simulation::set_surface_flags`]).
    surface_flags: bool,
    /// The velocity damping rate in force (1/s): [`physics::SETTLE_DAMPING`](crate::physics::SETTLE_DAMPING)
    /// while [`Simulation::settle`] runs, 0 otherwise.
    damping: f64,
    /// Lifetime totals.
    pub totals: StepStats,
}

/// `dfsph_linear_solver = auto`: the liquid depth at the start, in particle spacings (the
/// deepest particle's hydrostatic pressure head over dp), from which the two-level solve runs
/// instead of relaxed Jacobi. On the resting tank (CPU, 2 s) Jacobi misses the pressure by
/// 0.8–0.9 % at H/dp = 12–20 and by 6.9 % at 48, where the two-level solve gives 0.26–0.44 % at
/// 12–48 in two iterations a step, in the same or less wall time. In a flow the two-level step
/// costs more (1.8–1.9× Jacobi's run on the CPU dam breaks at a/dp = 20 and 40, for the same
/// front), so only liquid deeper than the 20-dp columns of the common test resolutions starts on
/// it (docs/solver).
pub const AUTO_DEEP: f64 = 22.0;
/// The depth (the pressure head κ_max/|g| over dp of the last step) below which `auto` hands a
/// two-level run back to Jacobi, once it has stayed there for [`AUTO_DWELL`] steps: a dam break
/// that has spread. It never hands over the other way during a run: a two-level solve that took
/// over Jacobi's lagging pressure mid-run breathed (±25 % at H/dp = 12) or stayed off for more
/// than a second (9 % at 48), and Jacobi's first steps from rest read 3× the depth.
pub const AUTO_SHALLOW: f64 = 13.0;
/// See [`AUTO_SHALLOW`]: single steps of a falling column read a third of its depth.
pub const AUTO_DWELL: u32 = 16;

/// How far below dt_min·… a rollback may halve before giving up.
const MAX_ROLLBACKS: u32 = 24;

impl Simulation {
    /// Builds a simulation of a scene on the CPU backend.
    pub fn new(scene: Scene) -> Simulation {
        Simulation::with_backend(scene, |statics, particles| {
            Box::new(CpuSolver::new(statics, particles))
        })
    }

    /// The settle phase of `settle_time` (run by every constructor): the scene's fluid runs with
    /// its velocities damped at [`physics::SETTLE_DAMPING`](crate::physics::SETTLE_DAMPING),
    /// without emitters or sinks, and the clock, the step count and the totals then start again
    /// from 0 on the settled state. A settle that fails leaves the state as it was when it failed,
    /// and logs why; the first real step reports the failure again if it persists.
    fn settle(&mut self) {
        let duration = self.params.settle_time;
        if duration <= 0.0 {
            return;
        }
        self.damping = crate::physics::SETTLE_DAMPING;
        let result = self.run_until(duration, |_, _| {});
        self.damping = 0.0;
        if let Err(e) = result {
            log::error!("the settle phase stopped at t = {:.3} s: {e}", self.t);
        }
        log::info!(
            "settled {} particles for {:.3} s in {} steps",
            self.backend.len(),
            self.t,
            self.steps
        );
        self.t = 0.0;
        self.steps = 0;
        self.totals = StepStats::default();
        self.frame_steps = None;
    }

    /// Builds a simulation of a scene on the backend `make` returns, or `make`'s error (the GPU
    /// backend's typed error, so the caller can fall back to the CPU).
    /// A backend that cannot run the scene's recipe (`Backend::supports`) is an error too.
    pub fn try_with_backend<E: From<crate::backend::Unsupported>>(
        scene: Scene,
        make: impl FnOnce(&Statics, Particles) -> Result<Box<dyn Backend>, E>,
    ) -> Result<Simulation, E> {
        let mut err = None;
        let mut sim = Simulation::build(scene, |s, p| {
            let fallback = CpuSolver::new(s, Particles::new(0, &[], &[]));
            match make(s, p) {
                Ok(b) => b,
                Err(e) => {
                    err = Some(e);
                    Box::new(fallback)
                }
            }
        });
        match err {
            Some(e) => Err(e),
            None => {
                sim.backend.supports(&sim.features())?;
                sim.settle();
                Ok(sim)
            }
        }
    }

    /// Builds a simulation of a scene on the backend `make` returns for the statics and the
    /// initial particles, and settles it (`settle_time`).
    pub fn with_backend(
        scene: Scene,
        make: impl FnOnce(&Statics, Particles) -> Box<dyn Backend>,
    ) -> Simulation {
        let mut sim = Simulation::build(scene, make);
        sim.settle();
        sim
    }

    /// [`Simulation::with_backend`] before the settle phase.
    fn build(
        scene: Scene,
        make: impl FnOnce(&Statics, Particles) -> Box<dyn Backend>,
    ) -> Simulation {
        let params = scene.params.clone();
        let (dmin, dmax) = scene.domain();
        let dp = params.particle_spacing as f32;
        let grid = Grid::covering(dmin, dmax, 2.0 * dp);
        let (mut boundary, boundary_start) = crate::cpu::sort_boundary(&grid, &scene.boundary);
        let psi = boundary_mass(&params);
        boundary.iter_mut().for_each(|b| b.w = psi);
        let statics = Statics {
            grid,
            boundary,
            boundary_start,
            obstacles: scene.file.obstacles.clone(),
            no_slip: scene.file.no_slip_walls.iter().fold(0, |m, f| m | f.bit()),
        };
        let mut positions = scene.positions.clone();
        if params.method() == Method::Wcsph {
            hydrostatic_compress(
                &mut positions,
                &params,
                wcsph_c0(scene.v_max_estimate(&params), &params),
            );
        }
        let mut particles = Particles::new(scene.capacity, &positions, &scene.velocities);
        hydrostatic_kappa(&mut particles, &params);
        // the first solve starts from DENSITY_WARM_START of this κ: the hydrostatic one
        let kappa0 = particles.kappa[..particles.n]
            .iter()
            .fold(0.0, |m: f32, &k| m.max(k * DENSITY_WARM_START));
        let v0 = particles.vel[..particles.n]
            .iter()
            .map(|v| v.truncate().length())
            .fold(0.0, f32::max);
        let backend = make(&statics, particles);
        let emitters = scene
            .file
            .emitters
            .iter()
            .map(|e| Emitter::new(e.clone(), params.particle_spacing))
            .collect();
        let sinks = scene.file.sinks.clone();
        let mut sim = Simulation {
            c0: 0.0,
            seed_k: 0.0,
            v_est: 0.0,
            last_recipe: None,
            interrupt: Default::default(),
            last_iters: (0, 0),
            damping: 0.0,
            auto_twolevel: false,
            shallow_steps: 0,
            depth: 0.0,
            surface_flags: false,
            scene,
            params,
            statics,
            backend,
            frame: Frame::default(),
            frame_steps: None,
            emitters,
            sinks,
            t: 0.0,
            steps: 0,
            dt_factor: 1.0,
            iter_factor: 1.0,
            good_steps: 0,
            last_v_max: 0.0,
            last_a_max: 0.0,
            totals: StepStats::default(),
        };
        sim.derive_constants();
        sim.last_v_max = v0;
        sim.follow_depth(kappa0);
        let mut deep = sim.features();
        deep.linear_solver = LinearSolver::TwoLevel;
        sim.auto_twolevel = sim.depth >= AUTO_DEEP && sim.backend.supports(&deep).is_ok();
        sim
    }

    fn derive_constants(&mut self) {
        let defs: Vec<EmitterDef> = self.emitters.iter().map(|e| e.def.clone()).collect();
        let v = self.scene.v_max_estimate_with(&self.params, &defs);
        self.v_est = v;
        self.c0 = wcsph_c0(v, &self.params);
        self.seed_k = if self.params.seed_stiffness > 0.0 {
            self.params.seed_stiffness
        } else {
            (10.0 * v).powi(2)
        };
    }

    /// The largest speed expected now ([`Scene::v_max_estimate_with`] over the current
    /// parameters and emitters): c0 = 10 × this and the seed's k = (10 × this)² when derived.
    /// Derived when parameters or emitters change, not per step.
    pub fn v_max_estimate(&self) -> f64 {
        self.v_est
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    /// Current parameters.
    pub fn params(&self) -> &FluidParams {
        &self.params
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.t
    }
    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// The WCSPH speed of sound in use (m/s).
    pub fn speed_of_sound(&self) -> f64 {
        self.c0
    }
    /// Active particles.
    pub fn len(&self) -> usize {
        self.backend.len()
    }
    /// Whether no particle is active.
    pub fn is_empty(&self) -> bool {
        self.backend.is_empty()
    }
    /// The backend's name.
    pub fn backend_name(&self) -> &'static str {
        self.backend.name()
    }
    /// Asks the backend to capture the state after the next step for [`Simulation::frame`]
    /// (the GPU then copies it inside that step's submit instead of a separate round trip).
    pub fn request_frame(&mut self) {
        self.backend.request_frame();
    }
    /// The latest frame (positions, velocities, density, pressure, neighbour counts), refreshed
    /// when a step has run since the last call.
    pub fn frame(&mut self) -> &Frame {
        if self.frame_steps != Some(self.steps) {
            let u = self.uniforms(0.0);
            self.backend.frame(&u, &mut self.frame);
            if !self.surface_flags {
                self.frame.surface.clear();
            }
            self.frame.t = self.t;
            self.frame.steps = self.steps;
            self.frame_steps = Some(self.steps);
        }
        &self.frame
    }
    /// Turns the free-surface flags of the frame ([`Frame::surface`]) on or off: while on, every
    /// step runs stage `surface` after `density`; off (the default), it costs nothing. The flags
    /// come from the step after the call.
    pub fn set_surface_flags(&mut self, on: bool) {
        self.surface_flags = on;
    }

    /// Static geometry.
    pub fn statics(&self) -> &Statics {
        &self.statics
    }
    /// Per-particle fluid mass (kg).
    pub fn mass(&self) -> f64 {
        self.params.rest_density * self.params.particle_spacing.powi(3)
    }
    /// Live emitters.
    pub fn emitters(&self) -> &[Emitter] {
        &self.emitters
    }
    /// Live sinks.
    pub fn sinks(&self) -> &[SinkDef] {
        &self.sinks
    }

    /// The kinematic viscosity the viscosity pass uses: ν, plus (dfsph, wcsph) the artificial
    /// viscosity α h c0 / (2(d+2)) (Monaghan 1992, written in the Morris form of PHYSICS.md).
    /// Measured on the dam break at a/dp = 16 (DFSPH): α = 0 gives a 12.9 % front error and 272
    /// escape corrections, α = 0.05 gives 9.7 % and 6.
    pub fn effective_viscosity(&self) -> f64 {
        let p = &self.params;
        let art = if p.method() == Method::Seed {
            0.0
        } else {
            p.artificial_viscosity * 2.0 * p.particle_spacing * self.c0 / 10.0
        };
        p.viscosity + art
    }

    /// What the current scene and parameters enable.
    pub fn features(&self) -> Features {
        Features {
            method: self.params.method(),
            linear_solver: self.linear_solver(),
            viscosity: self.effective_viscosity() > 0.0 || self.params.xsph > 0.0,
            surface_tension: self.params.surface_tension > 0.0,
            emitters: !self.emitters.is_empty(),
            sinks: self.sinks.iter().any(|s| s.enabled),
            obstacles: !self.statics.obstacles.is_empty(),
            surface: self.surface_flags,
        }
    }

    /// The DFSPH linear solver in force: the parameter's, or for `auto` the two-level solve if
    /// the liquid was at least [`AUTO_DEEP`] particle spacings deep at the start (or the last
    /// reset), until its depth has stayed below [`AUTO_SHALLOW`] for [`AUTO_DWELL`] steps, and
    /// relaxed Jacobi otherwise ([`Simulation::liquid_depth`]). Jacobi is the cheaper step where
    /// it converges in a few iterations (a shallow flow); in a deep column its pressure level
    /// lags, and the two-level solve holds it in about two (docs/solver). Deciding by the depth
    /// at the start means a deep tank never runs Jacobi's first steps, whose lagging pressure the
    /// two-level solve took over a second to recover from when it took over later.
    pub fn linear_solver(&self) -> LinearSolver {
        match self.params.linear_solver() {
            Some(l) => l,
            None if self.auto_twolevel => LinearSolver::TwoLevel,
            None => LinearSolver::Jacobi,
        }
    }

    /// Applies parameter changes all-or-nothing (between steps). Read-only parameters are
    /// rejected; on error nothing changes.
    pub fn set_params(
        &mut self,
        changes: impl crate::params::ParamUpdate,
    ) -> Result<(), ParamError> {
        let before = self.params.method();
        let next = changes.apply_to(&self.params)?.into_inner();
        let old = std::mem::replace(&mut self.params, next);
        if let Err(e) = self.backend.supports(&self.features()) {
            self.params = old;
            return Err(ParamError::Contradiction(e.0));
        }
        self.derive_constants();
        let after = self.params.method();
        if before != after {
            self.backend.clear_warm_start();
            if (before == Method::Seed) != (after == Method::Seed) {
                // the density kernel changed: Ψ follows it
                let psi = boundary_mass(&self.params);
                self.statics.boundary.iter_mut().for_each(|b| b.w = psi);
                self.backend.update_statics(&self.statics);
            }
        }
        Ok(())
    }

    /// Creates or replaces an emitter by name. A replaced emitter keeps its phase.
    pub fn set_emitter(&mut self, def: EmitterDef) -> Result<(), SolverError> {
        def.check().map_err(SolverError::Invalid)?;
        let (dmin, dmax) = self.scene.domain();
        let p = def.pos();
        if !(p.cmpge(dmin).all() && p.cmple(dmax).all()) {
            return Err(SolverError::Invalid(format!(
                "emitter '{}': position {:?} is outside the domain",
                def.name, def.position
            )));
        }
        if let Some(e) = self.emitters.iter_mut().find(|e| e.def.name == def.name) {
            e.def = def;
        } else {
            self.emitters
                .push(Emitter::new(def, self.params.particle_spacing));
        }
        // a faster or higher nozzle raises the derived c0 and seed stiffness
        self.derive_constants();
        Ok(())
    }

    /// Removes an emitter; false if there was none of that name.
    pub fn remove_emitter(&mut self, name: &str) -> bool {
        let before = self.emitters.len();
        self.emitters.retain(|e| e.def.name != name);
        self.derive_constants();
        before != self.emitters.len()
    }

    /// Creates or replaces a sink by name.
    pub fn set_sink(&mut self, def: SinkDef) -> Result<(), SolverError> {
        def.check().map_err(SolverError::Invalid)?;
        if let Some(s) = self.sinks.iter_mut().find(|s| s.name == def.name) {
            *s = def;
        } else {
            self.sinks.push(def);
        }
        Ok(())
    }

    /// Removes a sink; false if there was none of that name.
    pub fn remove_sink(&mut self, name: &str) -> bool {
        let before = self.sinks.len();
        self.sinks.retain(|s| s.name != name);
        before != self.sinks.len()
    }

    /// Returns to the scene's initial state: its particles, emitters and sinks. Parameters keep
    /// their current values. If the scene cannot be rebuilt with them, nothing changes and the
    /// error says why.
    ///
    /// The new state runs on a backend of the same kind as before, on the same device (a GPU
    /// simulation stays on the GPU). Should that backend fail to come up, the reset goes on with
    /// the CPU backend and logs why, so the node keeps working; [`Simulation::backend_name`]
    /// tells which one runs. The old backend is released only once the new one exists.
    pub fn reset(&mut self) -> Result<(), SolverError> {
        let scene = Scene::build(self.scene.file.clone(), Some(self.params.clone()))
            .map_err(|e| SolverError::Invalid(e.to_string()))?;
        let old = &self.backend;
        let sim = Simulation::with_backend(scene, |s, p| match old.remake(s, p) {
            Ok(b) => b,
            Err(e) => {
                log::warn!(
                    "reset: the {} backend could not be rebuilt ({}); going on with the CPU backend",
                    old.describe(),
                    e.why
                );
                Box::new(CpuSolver::new(s, e.particles))
            }
        });
        *self = sim;
        Ok(())
    }

    /// What runs the steps: `cpu`, or `gpu` with the adapter ([`Backend::describe`]).
    pub fn backend_description(&self) -> String {
        self.backend.describe()
    }

    /// The uniforms for a step of length `dt`.
    pub fn uniforms(&self, dt: f32) -> SimUniforms {
        let p = &self.params;
        let g = self.statics.grid;
        let (dmin, dmax) = self.scene.domain();
        let grav = p.gravity_vec();
        let method = p.method();
        let rho0 = p.rest_density as f32;
        let dp = p.particle_spacing as f32;
        SimUniforms {
            origin_x: g.origin.x,
            origin_y: g.origin.y,
            origin_z: g.origin.z,
            cell: g.cell,
            nx: g.dims.x,
            ny: g.dims.y,
            nz: g.dims.z,
            n_cells: g.num_cells() as u32,
            dmin_x: dmin.x,
            dmin_y: dmin.y,
            dmin_z: dmin.z,
            dp,
            dmax_x: dmax.x,
            dmax_y: dmax.y,
            dmax_z: dmax.z,
            h: 2.0 * dp,
            g_x: grav.x,
            g_y: grav.y,
            g_z: grav.z,
            dt,
            n: self.backend.len() as u32,
            n_boundary: self.statics.boundary.len() as u32,
            method: match method {
                Method::Dfsph => 0,
                Method::Wcsph => 1,
                Method::Seed => 2,
            },
            flags: 0,
            mass: (p.rest_density * p.particle_spacing.powi(3)) as f32,
            rho0,
            viscosity: self.effective_viscosity() as f32,
            xsph: p.xsph as f32,
            surface_tension: p.surface_tension as f32,
            stiffness: match method {
                Method::Seed => self.seed_k as f32,
                _ => (p.rest_density * self.c0 * self.c0 / TAIT_GAMMA as f64) as f32,
            },
            max_speed: p.max_speed as f32,
            seed_cap: p.seed_neighbor_cap as u32,
            step: self.steps as u32,
            damping: self.damping as f32,
            no_slip: self.statics.no_slip,
        }
    }

    /// A speed no healthy run reaches: 100 × the scene's speed estimate (10 × the derived speed of
    /// sound). A step that produces it is treated like a NaN: rolled back with a smaller dt.
    pub fn blowup_speed(&self) -> f64 {
        (100.0 * self.v_max_estimate()).max(10.0)
    }

    /// The time step the adaptive rule picks now (before the rollback factor): the CFL and
    /// stability limits, scaled by the DFSPH iteration-count rule.
    pub fn adaptive_dt(&self) -> f64 {
        (self.cfl_dt() * self.iter_factor).max(self.params.dt_min)
    }

    /// The CFL and stability limits on dt (before the iteration-count rule).
    fn cfl_dt(&self) -> f64 {
        let p = &self.params;
        let dp = p.particle_spacing;
        let h = 2.0 * dp;
        let mut v_max = self.last_v_max as f64;
        for e in &self.emitters {
            if e.def.active_at(self.t) {
                v_max = v_max.max(e.def.speed);
            }
        }
        let mut dt = p.dt_max;
        let method = p.method();
        if method == Method::Dfsph && self.linear_solver() == LinearSolver::TwoLevel {
            // The two-level solve is stable only below dt ≈ 0.4 dp/√(gH): at H/dp = 24 the
            // resting tank breathed and burst at 5 ms and was calm at 3 ms (docs/solver). Its
            // CFL speed is at least the free-fall speed of the scene's deepest drop, √(2 g H).
            v_max = v_max.max(self.v_est);
        }
        if method != Method::Seed && v_max > 0.0 {
            dt = dt.min(p.cfl * dp / v_max);
        }
        // The acoustic CFL of the weakly compressible state equations, over c + v: WCSPH's Tait
        // (c0) and the seed's linear one (√k). With √k alone, a nozzle near it (a low explicit
        // stiffness) moved particles ~0.5 dp a step and packed them to 1.93 ρ0 (stress seed
        // 1383; 1.36 ρ0 with v).
        let sound = match method {
            Method::Wcsph => Some(self.c0),
            Method::Seed => Some(self.seed_k.sqrt()),
            Method::Dfsph => None,
        };
        if let Some(c) = sound {
            dt = dt.min(0.25 * h / (c + v_max).max(1e-6));
        }
        if method == Method::Wcsph {
            let a = (self.last_a_max as f64).max(p.gravity_vec().length() as f64);
            if a > 0.0 {
                dt = dt.min(0.25 * (h / a).sqrt());
            }
        }
        // The explicit viscous limit dt ≤ 0.125 ℓ²/ν (Morris 1997) is written for the kernel's
        // smoothing length ℓ, half our support h (= dp). With h in its place the step was 4× too
        // long: ν = 1 m²/s blew up in the first steps and kept rolling back.
        let nu = self.effective_viscosity();
        if nu > 0.0 {
            let l = 0.5 * h;
            dt = dt.min(0.125 * l * l / nu);
        }
        dt.max(p.dt_min)
    }

    /// The time step the next [`Simulation::step`] tries first (the adaptive rule with the
    /// rollback factor in force); a rollback inside the step can still shorten it.
    pub fn next_dt(&self) -> f64 {
        (self.adaptive_dt() * self.dt_factor).max(self.params.dt_min * self.dt_factor)
    }

    /// Advances one step. On NaN/Inf, restores the state from before the step, halves dt and
    /// retries; gives up (with an error, state restored) after repeated failures.
    pub fn step(&mut self) -> Result<StepStats, SolverError> {
        let start = Instant::now();
        self.backend.save();
        let saved_emitters = self.emitters.clone();
        let mut rollbacks = 0;
        loop {
            let dt = self.next_dt();
            let rep = self.try_step(dt as f32);
            if let Some(e) = self.backend.take_error() {
                return Err(SolverError::Backend(e));
            }
            if rep.interrupted {
                self.backend.restore_saved();
                self.emitters = saved_emitters;
                return Err(SolverError::Interrupted);
            }
            if rep.finite && (rep.v_max as f64) <= self.blowup_speed() {
                self.t += dt;
                self.steps += 1;
                self.good_steps += 1;
                if self.dt_factor < 1.0 && self.good_steps >= 50 {
                    self.dt_factor = (self.dt_factor * 2.0).min(1.0);
                    self.good_steps = 0;
                }
                self.last_v_max = rep.v_max;
                self.last_a_max = rep.a_max;
                self.last_iters = (rep.div_iters, rep.dens_iters);
                let cap_hits = self.adapt_to_iterations(&rep);
                let st = StepStats {
                    t: self.t,
                    dt,
                    steps: self.steps,
                    divergence_iterations: rep.div_iters,
                    density_iterations: rep.dens_iters,
                    density_error_pct: rep.dens_err * 100.0,
                    divergence_error_pct: rep.div_err * 100.0,
                    measured_density_error_pct: rep.meas_err * 100.0,
                    measured_density_error_max_pct: f64::from(rep.meas_max) * 100.0,
                    particles: self.backend.len(),
                    escapes: rep.escapes,
                    speed_clamps: rep.clamps,
                    wall_contacts: rep.contacts,
                    emitted: rep.emitted,
                    sunk: rep.sunk,
                    emit_blocked: rep.emit_blocked,
                    rollbacks,
                    cap_hits,
                    v_max: rep.v_max as f64,
                    wall_ms: start.elapsed().as_secs_f64() * 1e3,
                    backend: self.backend.name(),
                };
                self.accumulate(&st);
                return Ok(st);
            }
            rollbacks += 1;
            self.backend.restore_saved();
            self.emitters = saved_emitters.clone();
            self.dt_factor *= 0.5;
            self.good_steps = 0;
            log::warn!(
                "step {}: NaN/Inf or a speed above {:.0} m/s; restored the last good state and halved dt to {:.3e} s",
                self.steps,
                self.blowup_speed(),
                dt * 0.5
            );
            if rollbacks >= MAX_ROLLBACKS {
                self.totals.rollbacks += rollbacks;
                return Err(SolverError::Diverged(rollbacks, dt));
            }
        }
    }

    /// The iteration-count rule after a good DFSPH step: updates the factor on the next dt and
    /// returns how many of the step's solves stopped at the cap.
    fn adapt_to_iterations(&mut self, rep: &BackendReport) -> u32 {
        if self.params.method() != Method::Dfsph {
            return 0;
        }
        let p = &self.params;
        let max = p.dfsph_max_iterations as u32;
        let unconverged =
            |iters: u32, err: f64, tol_pct: f64| iters >= max && err * 100.0 > tol_pct;
        let cap_hits = u32::from(unconverged(
            rep.div_iters,
            rep.div_err,
            p.dfsph_max_divergence_error,
        )) + u32::from(unconverged(
            rep.dens_iters,
            rep.dens_err,
            p.dfsph_max_density_error,
        ));
        let k = rep.div_iters.max(rep.dens_iters);
        self.follow_depth(rep.kappa_max);
        self.iter_factor = (self.iter_factor * crate::physics::dt_iteration_factor(k, max))
            .clamp(crate::physics::DT_ITERATION_FACTOR_MIN, 1.0);
        cap_hits
    }

    /// The depth of the deepest liquid in particle spacings: the pressure head κ_max/|g| of the
    /// last DFSPH step (at rest the hydrostatic depth; in an impact more), over dp. 0 without
    /// gravity.
    pub fn liquid_depth(&self) -> f64 {
        self.depth
    }

    /// Records the depth that `kappa_max` gives; a two-level `auto` run then hands back to
    /// Jacobi once the depth has stayed below [`AUTO_SHALLOW`] for [`AUTO_DWELL`] steps (logged
    /// while `auto` is chosen).
    fn follow_depth(&mut self, kappa_max: f32) {
        let g = self.params.gravity_vec().length() as f64;
        self.depth = if g > 0.0 {
            f64::from(kappa_max) / g / self.params.particle_spacing
        } else {
            0.0
        };
        if !self.auto_twolevel {
            return;
        }
        if self.depth >= AUTO_SHALLOW {
            self.shallow_steps = 0;
            return;
        }
        self.shallow_steps += 1;
        if self.shallow_steps < AUTO_DWELL {
            return;
        }
        self.auto_twolevel = false;
        if self.params.linear_solver().is_none() {
            log::info!(
                "dfsph_linear_solver auto: at t = {:.3} s the liquid has been under {AUTO_SHALLOW} particle spacings deep for {AUTO_DWELL} steps ({:.1} now); relaxed Jacobi from the next step",
                self.t,
                self.depth
            );
        }
    }

    fn accumulate(&mut self, st: &StepStats) {
        let t = &mut self.totals;
        t.t = st.t;
        t.dt = st.dt;
        t.steps = st.steps;
        t.particles = st.particles;
        t.escapes += st.escapes;
        t.speed_clamps += st.speed_clamps;
        t.wall_contacts += st.wall_contacts;
        t.emitted += st.emitted;
        t.sunk += st.sunk;
        t.emit_blocked += st.emit_blocked;
        t.rollbacks += st.rollbacks;
        t.cap_hits += st.cap_hits;
        t.measured_density_error_pct += st.measured_density_error_pct;
        t.measured_density_error_max_pct = t
            .measured_density_error_max_pct
            .max(st.measured_density_error_max_pct);
        t.divergence_iterations += st.divergence_iterations;
        t.density_iterations += st.density_iterations;
        t.wall_ms += st.wall_ms;
        t.backend = st.backend;
    }

    fn try_step(&mut self, dt: f32) -> BackendReport {
        let u = self.uniforms(dt);
        let mut f = self.features();
        let p = &self.params;
        let solve = SolveSettings::new(p);
        let dp = p.particle_spacing;
        // the settle phase relaxes the scene's own fluid: no emitter or sink acts in it
        let settling = self.damping > 0.0;
        let mut candidates = Vec::new();
        if !settling {
            for e in &mut self.emitters {
                candidates.extend(e.plan(self.t, dt as f64, dp));
            }
        }
        // a paused, stopped or not yet started emitter costs nothing
        f.emitters = !candidates.is_empty();
        let recipe = f.recipe();
        let rep = self.backend.step(&StepInput {
            u: &u,
            recipe: &recipe,
            solve: &solve,
            statics: &self.statics,
            sinks: if settling { &[] } else { &self.sinks },
            candidates: &candidates,
            interrupt: Some(&self.interrupt),
        });
        self.last_recipe = Some(recipe);
        rep
    }

    /// Forgets the time-step reductions of past rollbacks and iteration caps (after the
    /// parameters that caused them were taken back).
    pub fn restart_time_step(&mut self) {
        self.dt_factor = 1.0;
        self.iter_factor = 1.0;
        self.good_steps = 0;
    }

    /// A flag another thread raises to stop the running step early: the CPU backend stops at its
    /// next pass or solve iteration, the GPU backend where the host waits anyway (the start of a
    /// DFSPH solve and each chunk of its iterations; a WCSPH step, one submit, runs to its end);
    /// [`Simulation::step`] restores the state from before the step and returns
    /// [`SolverError::Interrupted`]. The raiser clears it once it has done what it interrupted for.
    pub fn interrupter(&self) -> std::sync::Arc<std::sync::atomic::AtomicBool> {
        self.interrupt.clone()
    }

    /// The recipe of the last step (`None` before the first step).
    pub fn last_recipe(&self) -> Option<&Recipe> {
        self.last_recipe.as_ref()
    }

    /// The stages the last step ran, its solve loops unrolled to their iteration counts
    /// ([`Recipe::stages`]; empty before the first step).
    pub fn last_stages(&self) -> Vec<Stage> {
        let (div, dens) = self.last_iters;
        match &self.last_recipe {
            Some(r) => r.stages(|s| match s {
                Solve::Divergence => div,
                Solve::Density => dens,
            }),
            None => Vec::new(),
        }
    }

    /// Compute dispatches of the last step on the GPU backend (`None` on the CPU).
    pub fn last_dispatch_count(&self) -> Option<usize> {
        self.backend.dispatch_count()
    }

    /// Steps until simulated time reaches `t_end` (or an error).
    pub fn run_until(
        &mut self,
        t_end: f64,
        mut each: impl FnMut(&mut Simulation, &StepStats),
    ) -> Result<(), SolverError> {
        while self.t < t_end - 1e-12 {
            let st = self.step()?;
            each(self, &st);
        }
        Ok(())
    }

    /// Replaces the particle state.
    pub fn set_particles(&mut self, p: &Particles) {
        self.backend.load(p);
        self.frame_steps = None;
    }
}

/// The boundary mass Ψ = ρ0 / Σₗ Wₖₗ (Akinci et al. 2012) of a boundary particle inside a solid
/// sampled as a full dp lattice (walls and obstacles are sampled ≥ h deep, see `scene.rs`), for the
/// method's density kernel. Evaluating Akinci's sum over the sampled boundary neighbours instead
/// (Ψ = 1.18 ρ0 dp³ on a two-layer wall) broke the dam break at a/dp = 10 (front error 237 %,
/// measured): the walls then push harder than the fluid they stand in for.
pub fn boundary_mass(p: &FluidParams) -> f32 {
    let dp = p.particle_spacing as f32;
    let h = 2.0 * dp;
    let lat = match p.method() {
        Method::Seed => {
            let k = crate::kernel::SeedKernels::new(h);
            crate::kernel::lattice_sum(dp, |r| k.poly6(r), h)
        }
        _ => {
            let k = crate::kernel::CubicSpline::new(h);
            crate::kernel::lattice_sum(dp, |r| k.w(r), h)
        }
    };
    (p.rest_density * (dp as f64).powi(3) / lat) as f32
}

/// The WCSPH speed of sound: the parameter, or 10 × the speed estimate (`Simulation::v_max_estimate`).
pub fn wcsph_c0(v_max_estimate: f64, p: &FluidParams) -> f64 {
    if p.wcsph_speed_of_sound > 0.0 {
        p.wcsph_speed_of_sound
    } else {
        10.0 * v_max_estimate
    }
}

/// Hydrostatic initialisation for WCSPH: compresses each fluid column along gravity so that the
/// summation density matches the Tait density of the hydrostatic pressure, keeping the lowest
/// particles in place (PHYSICS.md: otherwise the first 0.1 s is a pressure wave).
pub fn hydrostatic_compress(pos: &mut [Vec3], p: &FluidParams, c0: f64) {
    let g = p.gravity_vec();
    let gl = g.length() as f64;
    if gl <= 0.0 || pos.is_empty() {
        return;
    }
    let down = g / g.length();
    let rho0 = p.rest_density;
    let b = rho0 * c0 * c0 / TAIT_GAMMA as f64;
    let dp = p.particle_spacing as f32;
    let (cols, depths) = columns(pos, g, dp);
    // compressed depth f(d) = ∫0^d ρ0/ρ(s) ds, ρ(s) = ρ0 (1 + ρ0 g s / B)^(1/γ)
    let f = |d: f64| -> f64 {
        let n = 64;
        let ds = d / n as f64;
        (0..n)
            .map(|k| {
                let s = (k as f64 + 0.5) * ds;
                ds / (1.0 + rho0 * gl * s / b).powf(1.0 / TAIT_GAMMA as f64)
            })
            .sum()
    };
    for idx in &cols {
        let depth = |i: usize| depths[i];
        let top = idx.iter().map(|&i| depth(i)).fold(f64::MAX, f64::min) - dp as f64 * 0.5;
        let bottom = idx.iter().map(|&i| depth(i)).fold(f64::MIN, f64::max);
        let dbot = bottom - top;
        let shift = f(dbot) - dbot;
        for &i in idx {
            let d = depth(i) - top;
            let nd = f(d) - shift; // depth below the original top, bottom particle fixed
            let delta = (nd - d) as f32;
            pos[i] += down * delta;
        }
    }
}

/// Groups particles into columns along gravity: (index lists, depth of each particle along g).
fn columns(pos: &[Vec3], g: Vec3, dp: f32) -> (Vec<Vec<usize>>, Vec<f64>) {
    let down = g / g.length();
    let mut cols: std::collections::BTreeMap<(i64, i64, i64), Vec<usize>> =
        std::collections::BTreeMap::new();
    for (i, x) in pos.iter().enumerate() {
        let across = *x - down * x.dot(down);
        let key = (
            (across.x / dp).round() as i64,
            (across.y / dp).round() as i64,
            (across.z / dp).round() as i64,
        );
        cols.entry(key).or_default().push(i);
    }
    let depths = pos.iter().map(|x| x.dot(down) as f64).collect();
    (cols.into_values().collect(), depths)
}

/// Starts the DFSPH pressure warm start from the hydrostatic pressure of each fluid column,
/// κ = p/ρ = |g|·depth, so resting water is supported from the first step instead of falling
/// until Jacobi iterations have carried the pressure down the column. It is stored over
/// [`DENSITY_WARM_START`], the weight every warm start applies, so the first solve starts from
/// exactly the hydrostatic κ.
pub fn hydrostatic_kappa(p: &mut Particles, params: &FluidParams) {
    let g = params.gravity_vec();
    if g.length() <= 0.0 || p.n == 0 {
        return;
    }
    let dp = params.particle_spacing as f32;
    let pos: Vec<Vec3> = p.pos[..p.n].iter().map(|x| x.truncate()).collect();
    let (cols, depths) = columns(&pos, g, dp);
    for idx in &cols {
        let top = idx.iter().map(|&i| depths[i]).fold(f64::MAX, f64::min) - 0.5 * dp as f64;
        for &i in idx {
            p.kappa[i] = (g.length() as f64 * (depths[i] - top)) as f32 / DENSITY_WARM_START;
        }
    }
}
