//! # sph_fluid
//!
//! Liquid for ROS 2 robotics stacks: Smoothed Particle Hydrodynamics (DFSPH, WCSPH and the 2016
//! seed's method as a baseline) with a CPU reference backend whose every stage is the twin of a
//! WGSL compute shader.
//!
//! Data flow (one direction):
//! ```text
//! scene file / embedded default ──► Scene ──► Particles (SoA, capacity + active count) + FluidParams
//!                                               │
//! parameter changes ──(validated once)─────────►  Simulation: applies them between steps
//!                                               │
//!                     Features ──► Recipe ──► Backend::step: cpu/ interprets it, gpu/ records it
//!                                               │
//!                           frame (latest state) ──► publisher / recorder / stats
//! ```
//! The step is a [`recipe::Recipe`] of typed passes over one stage vocabulary: `cell_id →
//! cell_range → sort → reorder → density → surface → dfsph_alpha / divergence / pressure / wall_pressure /
//! pressure_accel / viscosity / surface_normal / surface_tension / seed_forces → integrate →
//! emit → sink → check` ([`recipe::Stage`]). How to add a stage: [`recipe`].
//!
//! Modules by role, with no cycle between them (`tests/modules.rs`): [`uniforms`] (the per-step
//! constants shared with WGSL), [`backend`] (the trait a backend implements), [`choice`] (which
//! backend runs), [`physics`] and [`kernel`] (every formula both backends use), [`cpu`] and
//! [`gpu`] (the backends, which do not import each other), [`solver`] (the simulation loop).
//!
//! This crate is the simulator and the node only; validation runs, benchmarks, stress runs and
//! plots are the `sph_bench` package of the workspace (`bench/`), which depends on it.

pub mod backend;
pub mod bodies;
pub mod choice;
pub mod cpu;
pub mod emit;
pub mod gpu;
pub mod grid;
pub mod kernel;
pub mod params;
pub mod particles;
pub mod physics;
pub mod recipe;
pub mod regions;
pub mod ros;
pub mod scene;
pub mod solver;
pub mod uniforms;
pub mod validate;

pub use params::{FluidParams, Method, ParamError, ParamValue};
pub use scene::{Scene, SceneError};
pub use solver::{Simulation, StepStats};
