//! The backend trait: what a step backend (the CPU reference in `cpu/`, the GPU in `gpu/`) is
//! given and reports. A backend owns the particle state; `solver::Simulation` owns everything
//! else and calls it once per step with the step's [`Recipe`].

use crate::emit::SinkDef;
use crate::grid::Grid;
use crate::particles::Particles;
use crate::recipe::{Features, Recipe};
use crate::scene::Obstacle;
use crate::uniforms::SimUniforms;
use glam::{Vec3, Vec4};

/// Per-step report of a backend.
#[derive(Debug, Clone, Default)]
pub struct BackendReport {
    /// Divergence iterations.
    pub div_iters: u32,
    /// Density iterations.
    pub dens_iters: u32,
    /// Density error (%).
    pub dens_err: f64,
    /// Divergence error (%).
    pub div_err: f64,
    /// Escape corrections.
    pub escapes: u32,
    /// Speed clamps.
    pub clamps: u32,
    /// Wall contacts (velocities limited before a wall, stage `integrate`).
    pub contacts: u32,
    /// Emitted.
    pub emitted: u32,
    /// Emitter candidates rejected.
    pub emit_blocked: u32,
    /// Sunk.
    pub sunk: u32,
    /// Max speed after the step.
    pub v_max: f32,
    /// Max |a| of the non-pressure + pressure acceleration (WCSPH dt rule).
    pub a_max: f32,
    /// Measured compression at the start of the step (the positions the last step produced):
    /// mean of max(ρ − ρ0, 0)/ρ0 over the particles (fraction).
    pub meas_err: f64,
    /// The largest such compression (fraction).
    pub meas_max: f32,
    /// DFSPH: the largest pressure variable κ = p/ρ (m²/s²) at the start of the step, the last
    /// step's density solve. Over |g|, the depth of the deepest liquid (its pressure head) that
    /// `dfsph_linear_solver = auto` decides by.
    pub kappa_max: f32,
    /// False when NaN/Inf appeared.
    pub finite: bool,
    /// The step stopped early because [`StepInput::interrupt`] was raised (CPU backend: at the
    /// next pass or solve iteration; GPU backend: at the start of a DFSPH solve or the next wait
    /// on a chunk of its iterations); its state is partial and must be restored.
    pub interrupted: bool,
}

/// Solver-loop settings of one step.
#[derive(Debug, Clone, Copy)]
pub struct SolveSettings {
    /// Density tolerance (fraction, not %).
    pub density_tol: f32,
    /// Divergence tolerance (fraction of ρ0 per dt).
    pub divergence_tol: f32,
    /// Minimum iterations.
    pub min_iters: u32,
    /// Maximum iterations.
    pub max_iters: u32,
    /// The Chebyshev parameter t of the accelerated solves (`physics::chebyshev_t`).
    pub chebyshev_t: f32,
}

impl SolveSettings {
    /// The settings the parameters `p` ask for.
    pub fn new(p: &crate::params::FluidParams) -> SolveSettings {
        SolveSettings {
            density_tol: (p.dfsph_max_density_error / 100.0) as f32,
            divergence_tol: (p.dfsph_max_divergence_error / 100.0) as f32,
            min_iters: p.dfsph_min_iterations as u32,
            max_iters: p.dfsph_max_iterations as u32,
            chebyshev_t: crate::physics::chebyshev_t(p.dfsph_chebyshev_rho as f32),
        }
    }
}

/// The latest state for publishing and measuring: positions, velocities and the scalar fields of
/// the last step (GPU: filled by one readback, double-buffered so it never stalls a step).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Frame {
    /// Active particles.
    pub n: usize,
    /// Positions (m), w = 0.
    pub pos: Vec<Vec4>,
    /// Velocities (m/s), w = 0.
    pub vel: Vec<Vec4>,
    /// Particle ids.
    pub id: Vec<u32>,
    /// Density of the last step (kg/m³), from the positions at its start.
    pub density: Vec<f32>,
    /// Pressure of the last step (Pa).
    pub pressure: Vec<f32>,
    /// Fluid neighbour count of the last step.
    pub nbr: Vec<u32>,
    /// Free-surface flags of the last step's start (stage `surface`): filled only while the
    /// simulation computes them (`Simulation::set_surface_flags`), else empty.
    pub surface: Vec<bool>,
    /// Simulated time of the frame (s).
    pub t: f64,
    /// Steps taken when the frame was taken.
    pub steps: u64,
}

/// Why a backend cannot run a recipe (see [`Backend::supports`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct Unsupported(pub String);

/// A step backend: the CPU reference (`cpu/`) or the GPU (`gpu/`). It owns the particle state;
/// `solver::Simulation` owns everything else and calls it once per step.
pub trait Backend: Send {
    /// "cpu" or "gpu".
    fn name(&self) -> &'static str;
    /// One full step: the passes of `input.recipe`, in order.
    fn step(&mut self, input: &StepInput<'_>) -> BackendReport;
    /// Active particles.
    fn len(&self) -> usize;
    /// Whether no particle is active.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Keeps a copy of the persistent state (the rollback point of the NaN guard).
    fn save(&mut self);
    /// Returns to the state of the last [`Backend::save`].
    fn restore_saved(&mut self);
    /// Forgets the DFSPH warm start (after a solver switch).
    fn clear_warm_start(&mut self);
    /// Fills `out` with the latest state.
    fn frame(&mut self, u: &SimUniforms, out: &mut Frame);
    /// Replaces the persistent state.
    fn load(&mut self, p: &Particles);
    /// Asks for a frame of the state after the next step. The GPU copies it inside that step's
    /// own submit into the free half of a double buffer, so the [`Backend::frame`] that follows
    /// costs no extra GPU round trip and never stalls a step. The CPU ignores it.
    fn request_frame(&mut self) {}
    /// The error a failed step left behind (GPU: device loss, validation), if any; the step
    /// that failed reported `finite = false`.
    fn take_error(&mut self) -> Option<String> {
        None
    }
    /// The statics changed (the boundary mass after a switch to or from the seed's kernel);
    /// backends that keep a copy re-upload it. The CPU backend reads them every step.
    fn update_statics(&mut self, _statics: &Statics) {}
    /// Compute dispatches the last step recorded (GPU); `None` where there are none (CPU).
    fn dispatch_count(&self) -> Option<usize> {
        None
    }
    /// Whether this backend can run the steps of `features`, or why not (a stage without a
    /// form on it: [`Features::cpu_only`]).
    fn supports(&self, _features: &Features) -> Result<(), Unsupported> {
        Ok(())
    }
    /// What runs the steps, for logs: `cpu`, or `gpu` with the adapter.
    fn describe(&self) -> String {
        self.name().to_string()
    }
    /// A fresh backend of the same kind, on the same device, for the scene's initial statics
    /// and particles (what `Simulation::reset` needs), or why it cannot be made (a lost GPU
    /// device, too little memory).
    fn remake(&self, statics: &Statics, p: Particles) -> Result<Box<dyn Backend>, Box<Unmade>>;
}

/// Everything fixed for the lifetime of a scene that the backends need.
#[derive(Debug, Clone)]
pub struct Statics {
    /// Grid.
    pub grid: Grid,
    /// Boundary particles sorted by cell, w = Ψ (kg).
    pub boundary: Vec<Vec4>,
    /// `cell_start` of the sorted boundary (n_cells + 1).
    pub boundary_start: Vec<u32>,
    /// Obstacles (escape guard).
    pub obstacles: Vec<Obstacle>,
    /// The no-slip faces of the domain (`SimUniforms::no_slip`).
    pub no_slip: u32,
}

/// Everything one step is given.
#[derive(Debug, Clone, Copy)]
pub struct StepInput<'a> {
    /// The step's constants (the backend sets `n` and `flags` itself).
    pub u: &'a SimUniforms,
    /// The passes to run.
    pub recipe: &'a Recipe,
    /// Tolerances and iteration bounds of the DFSPH solves.
    pub solve: &'a SolveSettings,
    /// Grid, boundary and obstacles.
    pub statics: &'a Statics,
    /// The sinks (the enabled ones act).
    pub sinks: &'a [SinkDef],
    /// Nozzle candidates (position, velocity) due this step.
    pub candidates: &'a [(Vec3, Vec3)],
    /// Raised when a command (pause, reset, stop) should not wait for the step to end.
    pub interrupt: Option<&'a std::sync::atomic::AtomicBool>,
}

impl StepInput<'_> {
    /// Whether the step has been asked to stop early.
    pub fn interrupted(&self) -> bool {
        self.interrupt
            .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed))
    }
}

impl<'a> StepInput<'a> {
    /// A step with no sinks and no nozzle candidates (benchmarks, tests).
    pub fn plain(
        u: &'a SimUniforms,
        recipe: &'a Recipe,
        solve: &'a SolveSettings,
        statics: &'a Statics,
    ) -> Self {
        StepInput {
            u,
            recipe,
            solve,
            statics,
            sinks: &[],
            candidates: &[],
            interrupt: None,
        }
    }
}

/// Why [`Backend::remake`] could not make a backend, with the particles it was given back, so
/// the caller can hand them to another backend without having kept a copy.
#[derive(Debug)]
pub struct Unmade {
    /// What failed.
    pub why: String,
    /// The particles, unchanged.
    pub particles: Particles,
}
