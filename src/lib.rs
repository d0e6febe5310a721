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
//! parameter changes ──(validated)──────────────►  Simulation: applies changes between steps
//!                                               │
//!                           Simulation::step() ── cpu/ (reference stages)
//!                                               │
//!                           snapshot (latest frame) ──► publisher / recorder / stats
//! ```
//! Stage vocabulary: `cell_id → sort → reorder → cell_range → density → dfsph_alpha /
//! divergence / pressure / pressure_accel / viscosity / surface_normal / surface_tension /
//! seed_forces → integrate → emit → sink → check` (see [`solver::Features::stages`]).
//!
//! This crate is the simulator and the node only; validation runs, benchmarks, stress runs and
//! plots are the `sph_bench` package of the workspace (`bench/`), which depends on it.

pub mod cpu;
pub mod emit;
pub mod gpu;
pub mod grid;
pub mod kernel;
pub mod params;
pub mod particles;
pub mod ros;
pub mod scene;
pub mod solver;
pub mod validate;

pub use params::{FluidParams, Method, ParamError, ParamValue};
pub use scene::{Scene, SceneError};
pub use solver::{Simulation, StepStats};
