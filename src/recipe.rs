//! The step as one typed recipe. [`Features`] (what the scene and the parameters enable) builds a
//! [`Recipe`]: the list of [`Pass`]es of one step, with each DFSPH solve as a loop node
//! ([`Pass::Iterate`]). The CPU backend interprets it (`cpu::CpuSolver`), the GPU backend records
//! it (`gpu::GpuSolver`); the wgpu labels and timer buckets are its [`Stage`] names, and the
//! dispatch-count, parity and skip tests enumerate it.
//!
//! # Adding a stage
//!
//! A new stage `foo` touches exactly these places (the README works one through):
//! 1. `shaders/foo.wgsl`: the shader body (`build.rs` embeds the file; its binding header is
//!    generated from its rows of the pipe table);
//! 2. `src/cpu/foo.rs`: its CPU twin, one `pub fn foo(...)`, and `pub mod foo;` in `cpu`;
//! 3. here: a `Foo => "foo"` line in the stage list, a [`Pass`] variant with its stages, and
//!    one line in [`Features::recipe`] (or an iteration body) that puts it where it runs;
//! 4. `src/gpu/stages.rs`: one row of the pipe table (pipeline, entry point, bindings), and a
//!    `RESOURCES` line for a new buffer;
//! 5. one match arm each in `cpu::CpuSolver::run` and `gpu::record`;
//! 6. `tests/gpu_stages.rs`: a parity test and its line in `parity_case` (a pass without one
//!    fails `every_pass_has_a_parity_case`).
//!
//! The compiler walks you through 5 and 6: both interpreters and `parity_case` match every
//! [`Pass`] without a wildcard.
//!
//! A stage may start on the CPU alone (the seed's advice: the CPU first): list it in
//! [`Stage::CPU_ONLY`] instead of steps 1 and 4. The GPU backend then refuses a recipe that holds
//! it, with the stage's name in the reason ([`Features::cpu_only`]), and its parity case is the
//! test of that refusal.

use crate::params::{LinearSolver, Method};
use serde::Serialize;

/// Declares [`Stage`], its names and [`Stage::ALL`] from one list.
macro_rules! stages {
    ($($(#[doc = $doc:literal])* $stage:ident => $name:literal,)*) => {
        /// The stage vocabulary (the 2016 seed's pipeline, grown; its voxel index is now made from the
        /// cell counts before the sort, as on the GPU): one name for a WGSL file, its CPU twin, the wgpu
        /// label `sph.<name>` and the timer bucket of `sph_bench scale`.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
        pub enum Stage {
            $($(#[doc = $doc])* $stage,)*
        }

        impl Stage {
            /// Every stage, in pipeline order.
            pub const ALL: &[Stage] = &[$(Stage::$stage),*];

            /// The stage's name: its file stem in `shaders/` and `src/cpu/`, its label and timer
            /// bucket.
            pub const fn name(self) -> &'static str {
                match self {
                    $(Stage::$stage => $name,)*
                }
            }
        }
    };
}

stages! {
    /// The cell of every particle (`cell_id`).
    CellId => "cell_id",
    /// The first sorted slot of every cell, from the cell counts (the voxel index).
    CellRange => "cell_range",
    /// The stable counting sort's scatter by cell.
    Sort => "sort",
    /// Gathers the particle arrays into sorted order.
    Reorder => "reorder",
    /// Density and neighbour count.
    Density => "density",
    /// The free-surface flag of every particle (`cloud_mode = surface`).
    Surface => "surface",
    /// The DFSPH factor α.
    DfsphAlpha => "dfsph_alpha",
    /// The predict step of the divergence solve.
    Divergence => "divergence",
    /// The predict step of the density solve (DFSPH) or the Tait equation (WCSPH).
    Pressure => "pressure",
    /// The pressure the walls extrapolate from the fluid.
    WallPressure => "wall_pressure",
    /// Applies a pressure to the velocities.
    PressureAccel => "pressure_accel",
    /// Chebyshev acceleration of a DFSPH solve's Jacobi iterates.
    Chebyshev => "chebyshev",
    /// The two-level solve's coarse-grid correction.
    Coarse => "coarse",
    /// Laminar and XSPH viscosity.
    Viscosity => "viscosity",
    /// Surface normals (Akinci 2013).
    SurfaceNormal => "surface_normal",
    /// Cohesion and curvature (Akinci 2013).
    SurfaceTension => "surface_tension",
    /// The seed method's forces.
    SeedForces => "seed_forces",
    /// Kick and drift, with the escape guard.
    Integrate => "integrate",
    /// Sums per-particle errors (GPU only; the CPU sums in `cpu::common::sum`).
    Reduce => "reduce",
    /// A solve's stop test and the step's statistics (GPU only; the CPU tests in its loop).
    Control => "control",
    /// Nozzle candidates into particles.
    Emit => "emit",
    /// Removes particles inside sink boxes.
    Sink => "sink",
    /// The NaN/Inf guard and the largest speed.
    Check => "check",
}

impl Stage {
    /// Stages with a CPU twin and no WGSL form yet: a recipe that holds one runs on the CPU
    /// backend only ([`Features::cpu_only`]). None at present: `coarse` started here.
    pub const CPU_ONLY: &[Stage] = &[];
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The two DFSPH solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Solve {
    /// The divergence solve (velocity divergence → κᵛ).
    Divergence,
    /// The density solve (predicted density → κ).
    Density,
}

/// The total pressure p/ρ² the walls extrapolate when a pressure is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Total {
    /// The divergence solve's κᵛ/ρ (no hydrostatic term).
    KappaV,
    /// The density solve's κ/ρ (with the hydrostatic term).
    Kappa,
    /// WCSPH: the pressure variable itself is the total (with the hydrostatic term); the walls
    /// apply it whole, with no running solve.
    Pr,
}

impl Total {
    /// Whether the walls add the hydrostatic term ρ0 g·(x_k − x_i).
    pub fn gravity(self) -> bool {
        !matches!(self, Total::KappaV)
    }
}

/// The half of the semi-implicit Euler step an `integrate` pass does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Phase {
    /// v += dt (g + a), with `a` only when a non-pressure pass wrote it.
    Kick {
        /// A viscosity or surface-tension pass ran, so `accel` holds an acceleration.
        accel: bool,
    },
    /// The speed clamp, x += dt v and the escape guard.
    Drift,
    /// The seed's kick (with its forces) and drift in one pass.
    KickDrift,
}

impl Phase {
    /// The `flags` word of the uniforms for this phase (`uniforms::FLAG_*`).
    pub fn flags(self) -> u32 {
        use crate::uniforms::{FLAG_ACCEL, FLAG_DRIFT, FLAG_KICK};
        match self {
            Phase::Kick { accel } => FLAG_KICK | if accel { FLAG_ACCEL } else { 0 },
            Phase::Drift => FLAG_DRIFT,
            Phase::KickDrift => FLAG_KICK | FLAG_DRIFT | FLAG_ACCEL,
        }
    }

    /// Whether this phase moves the particles (and so runs the escape guard).
    pub fn drifts(self) -> bool {
        !matches!(self, Phase::Kick { .. })
    }
}

/// One pass of a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Pass {
    /// `cell_id`.
    CellId,
    /// `cell_range`.
    CellRange,
    /// `sort`.
    Sort,
    /// `reorder` (the GPU's ping-pong buffers swap).
    Reorder,
    /// `density`.
    Density,
    /// `dfsph_alpha`.
    DfsphAlpha,
    /// Loads a solve's warm start into the pressure variable: the last step's κᵛ or κ, each
    /// weighted (`physics::DIVERGENCE_WARM_START`, `DENSITY_WARM_START`); on the GPU fused into
    /// the pass before (`dfsph_alpha`, or the kick).
    WarmStart(Solve),
    /// Starts a solve: the walls have applied nothing yet (GPU: a buffer clear).
    ResetWalls,
    /// `wall_pressure`: the walls' total pressure, extrapolated from the fluid, and its change
    /// since the last application.
    WallPressure(Total),
    /// `pressure_accel`: applies the pressure variable and the walls' change to the velocities.
    PressureAccel,
    /// The predict stage of a solve: `divergence` or `pressure`.
    Predict(Solve),
    /// `pressure` for WCSPH: the Tait equation.
    Tait,
    /// The mean error of a solve's last predict against its tolerance; the loop stops here
    /// once converged or at the iteration cap (GPU: `reduce` + `control`).
    Converged(Solve),
    /// Arms the Chebyshev acceleration of a solve: its previous iterate is the warm-started
    /// state (`chebyshev`).
    ChebyshevStart(Solve),
    /// Combines the iteration's Jacobi iterate with the one before (`chebyshev`, particles and
    /// walls).
    Chebyshev(Solve),
    /// The coarse-grid correction of a solve (`coarse`): a Jacobi-like update of κ (or κᵛ) from
    /// a Galerkin coarse system, applied by the `wall_pressure` and `pressure_accel` after it.
    Coarse(Solve),
    /// The coarse correction's step length (`coarse`): the solve's residual after the
    /// correction against before it; a correction that raises the error's energy, or moves a
    /// particle more than `physics::COARSE_TRUST_H` h, is scaled back to a fraction in [0, 1],
    /// applied by the `wall_pressure` and `pressure_accel` after it.
    CoarseStep(Solve),
    /// A DFSPH solve: runs `body` until a [`Pass::Converged`] in it stops the loop.
    Iterate {
        /// Which solve (its tolerance and iteration count).
        solve: Solve,
        /// The passes of one iteration.
        body: &'static [Pass],
    },
    /// `viscosity`.
    Viscosity,
    /// `surface`: the free-surface flags, for the frame.
    Surface,
    /// `surface_normal`.
    SurfaceNormal,
    /// `surface_tension`; `add`: the viscosity pass already wrote `accel`.
    SurfaceTension {
        /// Adds to `accel` instead of overwriting it.
        add: bool,
    },
    /// `seed_forces`.
    SeedForces,
    /// `integrate`.
    Integrate(Phase),
    /// The measured compression max(ρ − ρ0, 0)/ρ0 of the step's summation density (the positions
    /// the last step produced): its mean and maximum, the mean also as the step's density error
    /// (WCSPH, seed; DFSPH's density solve later reports its own), and WCSPH's largest |a|
    /// (GPU: `reduce` + `control`).
    Excess,
    /// `emit`.
    Emit,
    /// `sink`.
    Sink,
    /// `check`.
    Check,
}

/// One iteration of the divergence solve.
pub const DIVERGENCE_ITERATION: &[Pass] = &[
    Pass::Predict(Solve::Divergence),
    Pass::Converged(Solve::Divergence),
    Pass::WallPressure(Total::KappaV),
    Pass::PressureAccel,
];

/// One iteration of the density solve.
pub const DENSITY_ITERATION: &[Pass] = &[
    Pass::Predict(Solve::Density),
    Pass::Converged(Solve::Density),
    Pass::WallPressure(Total::Kappa),
    Pass::PressureAccel,
];

/// One Chebyshev-accelerated iteration of the divergence solve.
pub const DIVERGENCE_ITERATION_CHEBYSHEV: &[Pass] = &[
    Pass::Predict(Solve::Divergence),
    Pass::Converged(Solve::Divergence),
    Pass::WallPressure(Total::KappaV),
    Pass::PressureAccel,
    Pass::Chebyshev(Solve::Divergence),
];

/// One Chebyshev-accelerated iteration of the density solve.
pub const DENSITY_ITERATION_CHEBYSHEV: &[Pass] = &[
    Pass::Predict(Solve::Density),
    Pass::Converged(Solve::Density),
    Pass::WallPressure(Total::Kappa),
    Pass::PressureAccel,
    Pass::Chebyshev(Solve::Density),
];

impl Pass {
    /// The stages this pass runs, in order: empty for bookkeeping passes; a loop node's own is
    /// its loop control (the GPU's `control.init`), its body's are listed with the body.
    pub fn stages(&self) -> &'static [Stage] {
        match self {
            Pass::CellId => &[Stage::CellId],
            Pass::CellRange => &[Stage::CellRange],
            Pass::Sort => &[Stage::Sort],
            Pass::Reorder => &[Stage::Reorder],
            Pass::Density => &[Stage::Density],
            Pass::DfsphAlpha => &[Stage::DfsphAlpha],
            Pass::WarmStart(_) | Pass::ResetWalls => &[],
            Pass::Iterate { .. } => &[Stage::Control],
            Pass::WallPressure(_) => &[Stage::WallPressure],
            Pass::PressureAccel => &[Stage::PressureAccel],
            Pass::ChebyshevStart(_) | Pass::Chebyshev(_) => &[Stage::Chebyshev],
            Pass::Coarse(_) | Pass::CoarseStep(_) => &[Stage::Coarse],
            Pass::Predict(Solve::Divergence) => &[Stage::Divergence],
            Pass::Predict(Solve::Density) | Pass::Tait => &[Stage::Pressure],
            Pass::Converged(_) | Pass::Excess => &[Stage::Reduce, Stage::Control],
            Pass::Viscosity => &[Stage::Viscosity],
            Pass::Surface => &[Stage::Surface],
            Pass::SurfaceNormal => &[Stage::SurfaceNormal],
            Pass::SurfaceTension { .. } => &[Stage::SurfaceTension],
            Pass::SeedForces => &[Stage::SeedForces],
            Pass::Integrate(_) => &[Stage::Integrate],
            Pass::Emit => &[Stage::Emit],
            Pass::Sink => &[Stage::Sink],
            Pass::Check => &[Stage::Check],
        }
    }
}

/// What a scene enables; the recipe is assembled from it, and disabled features cost nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Features {
    /// The method.
    pub method: Method,
    /// DFSPH's linear solver.
    pub linear_solver: LinearSolver,
    /// ν_eff > 0 or ε > 0 (and not the seed, whose forces hold its viscosity): the viscosity
    /// pass runs.
    pub viscosity: bool,
    /// γ > 0: the surface normal and tension passes run.
    pub surface_tension: bool,
    /// A nozzle layer is due this step (`Simulation::features` alone: any emitter exists).
    pub emitters: bool,
    /// Any enabled sink exists.
    pub sinks: bool,
    /// Any obstacle exists (the escape guard also tests obstacles; geometry, not a pass).
    pub obstacles: bool,
    /// The frame's free-surface flags are asked for (`Simulation::set_surface_flags`).
    pub surface: bool,
}

impl Features {
    /// The recipe of one step.
    pub fn recipe(&self) -> Recipe {
        use Pass::*;
        let mut r = vec![CellId, CellRange, Sort, Reorder, Density];
        if self.surface {
            r.push(Surface);
        }
        let viscosity = self.viscosity && self.method != Method::Seed;
        if self.method == Method::Dfsph {
            r.extend([Excess, DfsphAlpha, WarmStart(Solve::Divergence), ResetWalls]);
            r.extend([WallPressure(Total::KappaV), PressureAccel]);
            self.solve(&mut r, Solve::Divergence);
        }
        if viscosity {
            r.push(Viscosity);
        }
        if self.surface_tension {
            r.extend([SurfaceNormal, SurfaceTension { add: viscosity }]);
        }
        let kick = Integrate(Phase::Kick {
            accel: viscosity || self.surface_tension,
        });
        match self.method {
            Method::Dfsph => {
                r.extend([kick, WarmStart(Solve::Density), ResetWalls]);
                r.extend([WallPressure(Total::Kappa), PressureAccel]);
                self.solve(&mut r, Solve::Density);
                r.push(Integrate(Phase::Drift));
            }
            Method::Wcsph => {
                r.extend([kick, Tait, WallPressure(Total::Pr), PressureAccel, Excess]);
                r.push(Integrate(Phase::Drift));
            }
            Method::Seed => r.extend([SeedForces, Integrate(Phase::KickDrift), Excess]),
        }
        if self.emitters {
            r.push(Emit);
        }
        if self.sinks {
            r.push(Sink);
        }
        r.push(Check);
        Recipe { passes: r }
    }

    /// A solve loop after its warm start, in the linear solver's form.
    fn solve(&self, r: &mut Vec<Pass>, solve: Solve) {
        let body = match (self.linear_solver, solve) {
            (LinearSolver::Jacobi | LinearSolver::TwoLevel, Solve::Divergence) => {
                DIVERGENCE_ITERATION
            }
            (LinearSolver::Jacobi | LinearSolver::TwoLevel, Solve::Density) => DENSITY_ITERATION,
            (LinearSolver::Chebyshev, Solve::Divergence) => DIVERGENCE_ITERATION_CHEBYSHEV,
            (LinearSolver::Chebyshev, Solve::Density) => DENSITY_ITERATION_CHEBYSHEV,
        };
        match self.linear_solver {
            LinearSolver::Chebyshev => r.push(Pass::ChebyshevStart(solve)),
            LinearSolver::TwoLevel => {
                let total = match solve {
                    Solve::Divergence => Total::KappaV,
                    Solve::Density => Total::Kappa,
                };
                r.extend([
                    Pass::Coarse(solve),
                    Pass::WallPressure(total),
                    Pass::PressureAccel,
                    Pass::CoarseStep(solve),
                    Pass::WallPressure(total),
                    Pass::PressureAccel,
                ]);
            }
            LinearSolver::Jacobi => {}
        }
        r.push(Pass::Iterate { solve, body });
    }

    /// The stages of the recipe the GPU backend cannot record yet ([`Stage::CPU_ONLY`]), by
    /// name (empty: it runs on both backends). A GPU simulation rejects a recipe with any, with
    /// this list in its reason.
    pub fn cpu_only(&self) -> Vec<&'static str> {
        let recipe = self.recipe();
        Stage::CPU_ONLY
            .iter()
            .filter(|s| recipe.contains(|p| p.stages().contains(s)))
            .map(|s| s.name())
            .collect()
    }
}

/// The passes of one step, in order.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Recipe {
    /// Top-level passes; solve loops are [`Pass::Iterate`] nodes.
    pub passes: Vec<Pass>,
}

impl Recipe {
    /// Every pass, loop bodies included once, in order (what the parity guard enumerates).
    pub fn all_passes(&self) -> Vec<Pass> {
        let mut out = Vec::new();
        for p in &self.passes {
            out.push(*p);
            if let Pass::Iterate { body, .. } = p {
                out.extend_from_slice(body);
            }
        }
        out
    }

    /// The passes one step ran, with each solve loop unrolled: `iters(solve)` full iterations
    /// (each applies a pressure), then the last predict and its stop test.
    pub fn runs(&self, iters: impl Fn(Solve) -> u32) -> Vec<Pass> {
        let mut out = Vec::new();
        for p in &self.passes {
            match p {
                Pass::Iterate { solve, body } => {
                    for _ in 0..iters(*solve) {
                        out.extend_from_slice(body);
                    }
                    let stop = body
                        .iter()
                        .position(|b| matches!(b, Pass::Converged(_)))
                        .map_or(body.len(), |k| k + 1);
                    out.extend_from_slice(&body[..stop]);
                }
                p => out.push(*p),
            }
        }
        out
    }

    /// The stages one step ran (see [`Recipe::runs`]), in order.
    pub fn stages(&self, iters: impl Fn(Solve) -> u32) -> Vec<Stage> {
        self.runs(iters)
            .iter()
            .flat_map(|p| p.stages().iter().copied())
            .collect()
    }

    /// Whether a pass of this kind is in the recipe (loop bodies included).
    pub fn contains(&self, f: impl Fn(&Pass) -> bool) -> bool {
        self.all_passes().iter().any(f)
    }
}
