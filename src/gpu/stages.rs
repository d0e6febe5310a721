//! The stage table: every compute pipeline with its stage name, shader file, entry point and
//! bindings, declared once here with the buffer each binding takes. Pipelines are built from it
//! with explicit bind-group layouts and `min_binding_size`, labelled `sph.<stage>`; bind groups
//! are built from it by resource name (`gpu::buffers`). [`Stage`] holds compiled state only.
//!
//! Resource names: `u`/`uk`/`ud`/`ukd` the step uniforms (base, kick, drift, kick+drift), `g` the
//! GPU constants, `pos vel id warm` the persistent arrays of the current parity and `pos~ vel~
//! id~ warm~` the other buffer of each ping-pong pair; the rest are single buffers.

use std::num::NonZeroU64;

use super::device::GpuContext;
use super::error::GpuResult;
use super::wgsl;
use crate::recipe::Stage;

/// How a binding is declared in WGSL.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bind {
    /// `var<uniform>`.
    Uniform,
    /// `var<storage, read>`.
    Read,
    /// `var<storage, read_write>`.
    ReadWrite,
}

/// A row of the table: one pipeline.
#[derive(Debug)]
pub struct Row {
    /// The pipeline.
    pub key: Pipe,
    /// The stage it belongs to (the recipe's vocabulary); label `sph.<stage>`, timer bucket.
    pub stage: Stage,
    /// Shader file in `shaders/`.
    pub file: &'static str,
    /// Entry point.
    pub entry: &'static str,
    /// Workgroup size along x (must match `@workgroup_size`).
    pub workgroup: u32,
    /// (binding, declaration, resource name), group 0.
    pub bindings: &'static [(u32, Bind, &'static str)],
}

use Bind::{Read as R, ReadWrite as W, Uniform as U};

/// Declares [`Pipe`] and [`TABLE`] from one list of rows, so a pipeline is named once.
macro_rules! pipes {
    ($(row!($key:ident, $stage:ident, $file:literal, $entry:literal, $wg:literal, [$($b:literal $k:ident $r:literal),* $(,)?]),)*) => {
        /// Every compute pipeline, by name; `TABLE[pipe as usize]` is its row.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Pipe {
            $(#[doc = concat!("`", $file, "`, entry point `", $entry, "`.")] $key,)*
        }

        /// The table. Every pipeline stays within 8 storage buffers (checked by a test).
        pub const TABLE: &[Row] = &[
            $(Row { key: Pipe::$key, stage: Stage::$stage, file: $file, entry: $entry, workgroup: $wg, bindings: &[$(($b, $k, $r)),*] },)*
        ];
    };
}

pipes! {
    row!(CellId, CellId, "cell_id.wgsl", "main", 256, [0 U "u", 2 R "pos", 3 W "cell", 4 W "slot", 5 W "cell_start"]),
    row!(ScanBlocks, CellRange, "cell_range.wgsl", "scan_blocks", 256, [0 U "scan", 1 W "scan_data", 2 W "scan_sums"]),
    row!(ScanAdd, CellRange, "cell_range.wgsl", "add_block_sums", 256, [0 U "scan", 1 W "scan_data", 2 W "scan_sums"]),
    row!(SortScatter, Sort, "sort.wgsl", "scatter", 256, [0 U "u", 2 R "cell", 3 R "slot", 4 R "cell_start", 5 W "tmp"]),
    row!(SortRank, Sort, "sort.wgsl", "rank", 256, [0 U "u", 2 R "cell", 4 R "cell_start", 5 W "tmp", 6 W "order"]),
    row!(ReorderPv, Reorder, "reorder.wgsl", "reorder_pv", 256, [0 U "u", 2 R "order", 3 R "pos", 4 R "vel", 5 W "pos~", 6 W "vel~"]),
    row!(ReorderIw, Reorder, "reorder.wgsl", "reorder_iw", 256, [0 U "u", 2 R "order", 7 R "id", 8 R "warm", 9 W "id~", 10 W "warm~"]),
    row!(Density, Density, "density.wgsl", "main", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "bstart", 6 R "id", 7 W "s", 8 W "nbr"]),
    row!(Surface, Surface, "surface.wgsl", "main", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "bstart", 6 R "s", 7 R "nbr", 8 W "surface"]),
    row!(DfsphAlpha, DfsphAlpha, "dfsph_alpha.wgsl", "main", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "bstart", 6 W "s", 7 W "warm"]),
    row!(Divergence, Divergence, "divergence.wgsl", "main", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "bstart", 6 R "vel", 7 R "nbr", 8 W "s", 9 W "warm"]),
    row!(Pressure, Pressure, "pressure.wgsl", "main", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "bstart", 6 R "vel", 8 W "s", 9 W "warm"]),
    row!(WallPressureKappa, WallPressure, "wall_pressure.wgsl", "kappa", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "s", 6 W "bpr", 7 R "warm", 8 W "bapplied"]),
    row!(WallPressureKappaV, WallPressure, "wall_pressure.wgsl", "kappa_v", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "s", 6 W "bpr", 7 R "warm", 8 W "bapplied"]),
    row!(WallPressurePr, WallPressure, "wall_pressure.wgsl", "pr", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "s", 6 W "bpr", 7 R "warm", 8 W "bapplied"]),
    row!(PressureAccel, PressureAccel, "pressure_accel.wgsl", "main", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "bstart", 6 R "s", 7 R "bpr", 8 W "vel", 9 W "amag"]),
    row!(ChebyshevStartKappa, Chebyshev, "chebyshev.wgsl", "start_kappa", 256,
        [0 U "u", 3 W "vel", 4 W "warm", 5 W "cheb_x", 6 W "cheb_d"]),
    row!(ChebyshevStartKappaV, Chebyshev, "chebyshev.wgsl", "start_kappa_v", 256,
        [0 U "u", 3 W "vel", 4 W "warm", 5 W "cheb_x", 6 W "cheb_d"]),
    row!(ChebyshevKappa, Chebyshev, "chebyshev.wgsl", "kappa", 256,
        [0 U "u", 1 U "g", 2 R "ctrl", 3 W "vel", 4 W "warm", 5 W "cheb_x", 6 W "cheb_d"]),
    row!(ChebyshevKappaV, Chebyshev, "chebyshev.wgsl", "kappa_v", 256,
        [0 U "u", 1 U "g", 2 R "ctrl", 3 W "vel", 4 W "warm", 5 W "cheb_x", 6 W "cheb_d"]),
    row!(ChebyshevWalls, Chebyshev, "chebyshev.wgsl", "walls", 256,
        [0 U "u", 1 U "g", 2 R "ctrl", 7 R "bpr", 8 W "bapplied", 9 W "bcheb"]),
    row!(CoarseResidualDensity, Coarse, "coarse.wgsl", "residual_density", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "bstart", 6 R "vel", 7 W "s", 8 R "nbr", 10 W "cres"]),
    row!(CoarseResidualDivergence, Coarse, "coarse.wgsl", "residual_divergence", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "bstart", 6 R "vel", 7 W "s", 8 R "nbr", 10 W "cres"]),
    row!(CoarseFieldKappa, Coarse, "coarse.wgsl", "field_kappa", 256,
        [0 U "u", 1 U "g", 2 R "pos", 9 W "warm", 10 W "cres", 11 W "cnode"]),
    row!(CoarseFieldKappaV, Coarse, "coarse.wgsl", "field_kappa_v", 256,
        [0 U "u", 1 U "g", 2 R "pos", 9 W "warm", 10 W "cres", 11 W "cnode"]),
    row!(CoarseWallField, Coarse, "coarse.wgsl", "wall_field", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 7 W "s", 10 W "cres", 15 W "cwall"]),
    row!(CoarseAssemble, Coarse, "coarse.wgsl", "assemble", 128,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "bstart", 7 W "s", 10 W "cres", 12 W "cmat", 15 W "cwall"]),
    row!(CoarsePrepare, Coarse, "coarse.wgsl", "prepare", 256,
        [0 U "u", 1 U "g", 11 W "cnode", 12 W "cmat", 13 W "cvec"]),
    row!(CoarseStart, Coarse, "coarse.wgsl", "bicg_start", 256,
        [0 U "u", 1 U "g", 13 W "cvec", 14 W "args"]),
    row!(CoarseAlpha, Coarse, "coarse.wgsl", "bicg_alpha", 256,
        [0 U "u", 1 U "g", 13 W "cvec", 14 W "args"]),
    row!(CoarseOmega, Coarse, "coarse.wgsl", "bicg_omega", 256,
        [0 U "u", 1 U "g", 13 W "cvec", 14 W "args"]),
    row!(CoarseCheck, Coarse, "coarse.wgsl", "bicg_check", 256,
        [0 U "u", 1 U "g", 13 W "cvec", 14 W "args"]),
    row!(CoarseP, Coarse, "coarse.wgsl", "bicg_p", 256,
        [0 U "u", 1 U "g", 13 W "cvec"]),
    row!(CoarseV, Coarse, "coarse.wgsl", "bicg_v", 256,
        [0 U "u", 1 U "g", 12 W "cmat", 13 W "cvec"]),
    row!(CoarseS, Coarse, "coarse.wgsl", "bicg_s", 256,
        [0 U "u", 1 U "g", 13 W "cvec"]),
    row!(CoarseT, Coarse, "coarse.wgsl", "bicg_t", 256,
        [0 U "u", 1 U "g", 12 W "cmat", 13 W "cvec"]),
    row!(CoarseX, Coarse, "coarse.wgsl", "bicg_x", 256,
        [0 U "u", 1 U "g", 13 W "cvec"]),
    row!(CoarseFinish, Coarse, "coarse.wgsl", "bicg_finish", 256,
        [0 U "u", 1 U "g", 13 W "cvec"]),
    row!(CoarseProlongKappa, Coarse, "coarse.wgsl", "prolong_kappa", 256,
        [0 U "u", 1 U "g", 2 R "pos", 7 W "s", 9 W "warm", 10 W "cres", 13 W "cvec"]),
    row!(CoarseProlongKappaV, Coarse, "coarse.wgsl", "prolong_kappa_v", 256,
        [0 U "u", 1 U "g", 2 R "pos", 7 W "s", 9 W "warm", 10 W "cres", 13 W "cvec"]),
    row!(CoarseStepDensity, Coarse, "coarse.wgsl", "step_density", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "bstart", 6 R "vel", 7 W "s", 8 R "nbr", 10 W "cres"]),
    row!(CoarseStepDivergence, Coarse, "coarse.wgsl", "step_divergence", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "bstart", 6 R "vel", 7 W "s", 8 R "nbr", 10 W "cres"]),
    row!(CoarseStepSums, Coarse, "coarse.wgsl", "step_sums", 256,
        [0 U "u", 1 U "g", 10 W "cres", 13 W "cvec", 16 R "amag"]),
    row!(CoarseStepLength, Coarse, "coarse.wgsl", "step_length", 256,
        [0 U "u", 1 U "g", 13 W "cvec"]),
    row!(CoarseStepKappa, Coarse, "coarse.wgsl", "step_kappa", 256,
        [0 U "u", 1 U "g", 7 W "s", 9 W "warm", 13 W "cvec"]),
    row!(CoarseStepKappaV, Coarse, "coarse.wgsl", "step_kappa_v", 256,
        [0 U "u", 1 U "g", 7 W "s", 9 W "warm", 13 W "cvec"]),
    row!(Viscosity, Viscosity, "viscosity.wgsl", "main", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "vel", 5 R "s", 6 W "accel", 7 R "bpos", 8 R "bstart"]),
    row!(SurfaceNormal, SurfaceNormal, "surface_normal.wgsl", "main", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 5 R "s", 6 W "normal"]),
    row!(SurfaceTensionSet, SurfaceTension, "surface_tension.wgsl", "set_accel", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 5 R "s", 6 R "normal", 7 W "accel"]),
    row!(SurfaceTensionAdd, SurfaceTension, "surface_tension.wgsl", "add_accel", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 5 R "s", 6 R "normal", 7 W "accel"]),
    row!(SeedForces, SeedForces, "seed_forces.wgsl", "main", 256,
        [0 U "u", 1 U "g", 2 R "pos", 3 R "cell_start", 4 R "bpos", 5 R "bstart", 6 R "id", 7 R "vel", 8 R "s", 9 W "accel"]),
    row!(IntegrateKick, Integrate, "integrate.wgsl", "main", 256,
        [0 U "uk", 1 U "g", 2 R "obstacles", 3 R "accel", 4 W "warm", 5 W "vel", 6 W "pos", 7 W "flags", 8 W "s", 9 W "ctrl"]),
    row!(IntegrateDrift, Integrate, "integrate.wgsl", "main", 256,
        [0 U "ud", 1 U "g", 2 R "obstacles", 3 R "accel", 4 W "warm", 5 W "vel", 6 W "pos", 7 W "flags", 8 W "s", 9 W "ctrl"]),
    row!(IntegrateSeed, Integrate, "integrate.wgsl", "main", 256,
        [0 U "ukd", 1 U "g", 2 R "obstacles", 3 R "accel", 4 W "warm", 5 W "vel", 6 W "pos", 7 W "flags", 8 W "s", 9 W "ctrl"]),
    row!(ReduceErr, Reduce, "reduce.wgsl", "sum_err", 256, [0 U "u", 2 R "s", 4 W "partials"]),
    row!(ReduceExcess, Reduce, "reduce.wgsl", "sum_excess", 256, [0 U "u", 2 R "s", 3 R "amag", 4 W "partials", 5 W "ctrl", 6 R "warm"]),
    row!(ControlInit, Control, "control.wgsl", "solve_init", 1, [0 U "u", 3 W "ctrl", 4 W "args"]),
    row!(ControlDiv, Control, "control.wgsl", "check_div", 256, [0 U "u", 1 U "g", 2 R "partials", 3 W "ctrl", 4 W "args"]),
    row!(ControlDens, Control, "control.wgsl", "check_dens", 256, [0 U "u", 1 U "g", 2 R "partials", 3 W "ctrl", 4 W "args"]),
    row!(ControlFinish, Control, "control.wgsl", "finish_err", 256, [0 U "u", 2 R "partials", 3 W "ctrl"]),
    row!(Check, Check, "check.wgsl", "main", 256, [0 U "u", 2 R "pos", 3 R "vel", 4 W "ctrl"]),
    row!(EmitTest, Emit, "emit.wgsl", "test", 256,
        [0 U "u", 1 U "g", 2 R "cand", 3 R "cell_start", 4 R "obstacles", 5 W "cand_ok", 6 W "pos"]),
    row!(EmitCommit, Emit, "emit.wgsl", "commit", 1,
        [1 U "g", 2 R "cand", 5 W "cand_ok", 6 W "pos", 7 W "vel", 8 W "id", 9 W "warm", 10 W "ctrl"]),
    row!(SinkFlag, Sink, "sink.wgsl", "flag", 256, [1 U "g", 2 R "sinks", 3 R "pos", 7 W "keep", 8 W "ctrl"]),
    row!(SinkMovePv, Sink, "sink.wgsl", "move_pv", 256, [3 R "pos", 4 R "vel", 5 W "pos~", 6 W "vel~", 7 W "keep", 8 W "ctrl"]),
    row!(SinkMoveIw, Sink, "sink.wgsl", "move_iw", 256, [7 W "keep", 8 W "ctrl", 9 R "id", 10 R "warm", 11 W "id~", 12 W "warm~"]),
    row!(SinkFinish, Sink, "sink.wgsl", "finish", 1, [7 W "keep", 8 W "ctrl"]),
}

/// One buffer resource as WGSL sees it, by the resource name the stage table binds.
#[derive(Debug)]
pub struct Resource {
    /// Resource name, as in [`Row::bindings`].
    pub name: &'static str,
    /// The WGSL variable every stage file declares it as (generated by `gpu::wgsl`).
    pub var: &'static str,
    /// The WGSL type of that variable (`gpu::wgsl::ATOMIC_VIEWS` lists the few files that see
    /// the same bytes as `array<atomic<u32>>`).
    pub ty: &'static str,
    /// Bytes per element of an array, or of the whole struct; the smallest binding.
    pub bytes: u64,
}

const fn res(name: &'static str, var: &'static str, ty: &'static str, bytes: usize) -> Resource {
    Resource {
        name,
        var,
        ty,
        bytes: bytes as u64,
    }
}

const UNIFORMS: usize = std::mem::size_of::<crate::uniforms::SimUniforms>();
const VEC4: &str = "array<vec4<f32>>";
const U32S: &str = "array<u32>";
const F32S: &str = "array<f32>";

/// Every resource the table binds: its WGSL variable, WGSL type and bytes per element, declared
/// once here. `name~`, the other buffer of a ping-pong pair, is `name`'s row with the variable
/// `<var>_next`. A test checks each `bytes` against naga's layout of its type.
pub const RESOURCES: &[Resource] = &[
    // the step uniforms: slots of one buffer (base, kick, drift, kick+drift), all seen as `u`
    res("u", "u", "SimUniforms", UNIFORMS),
    res("uk", "u", "SimUniforms", UNIFORMS),
    res("ud", "u", "SimUniforms", UNIFORMS),
    res("ukd", "u", "SimUniforms", UNIFORMS),
    res(
        "g",
        "g",
        "GpuParams",
        std::mem::size_of::<super::layout::GpuParams>(),
    ),
    res(
        "scan",
        "sp",
        "ScanParams",
        std::mem::size_of::<super::layout::ScanParams>(),
    ),
    res("scan_data", "data", U32S, 4),
    res("scan_sums", "sums", U32S, 4),
    // the persistent per-particle arrays (ping-pong pairs)
    res("pos", "pos", VEC4, 16),
    res("vel", "vel", VEC4, 16),
    res("id", "id", U32S, 4),
    res("warm", "warm", "array<vec2<f32>>", 8),
    // per-particle scratch
    res("s", "s", VEC4, 16),
    res("accel", "accel", VEC4, 16),
    res("normal", "normal", VEC4, 16),
    res("cheb_x", "cheb_x", VEC4, 16),
    res("cheb_d", "cheb_d", VEC4, 16),
    res("cell", "cell", U32S, 4),
    res("slot", "slot", U32S, 4),
    res("tmp", "tmp", U32S, 4),
    res("order", "order", U32S, 4),
    res("nbr", "nbr", U32S, 4),
    res("surface", "surface", U32S, 4),
    res("flags", "flags", U32S, 4),
    res("amag", "amag", F32S, 4),
    res("keep", "keep", U32S, 4),
    // the grid and the boundary
    res("cell_start", "cell_start", U32S, 4),
    res("bstart", "bstart", U32S, 4),
    res("bpos", "bpos", VEC4, 16),
    res("bpr", "bpr", F32S, 4),
    res("bapplied", "bapplied", F32S, 4),
    res("bcheb", "bcheb", F32S, 4),
    // the coarse correction (allocated on its first use)
    res("cres", "cres", "array<vec2<f32>>", 8),
    res("cnode", "cnode", U32S, 4),
    res("cmat", "cmat", U32S, 4),
    res("cvec", "cvec", F32S, 4),
    res("cwall", "cwall", F32S, 4),
    // solver control
    res("partials", "partials", F32S, 4),
    res(
        "ctrl",
        "ctrl",
        "Control",
        std::mem::size_of::<super::layout::Control>(),
    ),
    res("args", "args", "array<u32, 12>", 48),
    // scene inputs (sinks and candidates: two vec4 per item)
    res(
        "obstacles",
        "obstacles",
        "array<Obstacle>",
        std::mem::size_of::<super::layout::GpuObstacle>(),
    ),
    res("sinks", "sinks", VEC4, 16),
    res("cand", "cand", VEC4, 16),
    res("cand_ok", "cand_ok", U32S, 4),
];

/// The resource row of `name` (`name~` gives `name`'s row), None for an unknown name.
pub fn resource(name: &str) -> Option<&'static Resource> {
    let base = name.strip_suffix('~').unwrap_or(name);
    RESOURCES.iter().find(|r| r.name == base)
}

/// Bytes per element of resource `name` (one array element, or the whole struct): the one
/// element-size table for bindings, allocation and copies.
///
/// # Panics
/// For a name missing from [`RESOURCES`] (a test checks every name the table binds).
pub fn elem_bytes(name: &str) -> u64 {
    match resource(name) {
        Some(r) => r.bytes,
        None => panic!("resource `{name}` is not in gpu::stages::RESOURCES"),
    }
}

/// Smallest size one binding of resource `name` may have (one element, or the whole struct).
pub fn min_size(name: &str) -> u64 {
    elem_bytes(name)
}

impl std::fmt::Display for Pipe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{self:?}")
    }
}

impl Pipe {
    /// The pipeline's row of the table.
    pub fn row(self) -> &'static Row {
        &TABLE[self as usize]
    }
}

/// A compiled pipeline: its row, bind-group layout and pipeline.
#[derive(Debug, Clone)]
pub struct Compiled {
    /// The table row.
    pub row: &'static Row,
    /// The layout, from the table.
    pub layout: wgpu::BindGroupLayout,
    /// The pipeline.
    pub pipeline: wgpu::ComputePipeline,
    /// `sph.<stage>`.
    pub label: String,
}

impl Compiled {
    /// Build one row with pipeline-overridable constants (WGSL `override`).
    pub fn build(
        ctx: &GpuContext,
        row: &'static Row,
        constants: &[(&str, f64)],
    ) -> GpuResult<Self> {
        let label = format!("sph.{}", row.stage);
        let module = wgsl::compile(ctx, &label, row.file)?;
        let entries: Vec<wgpu::BindGroupLayoutEntry> = row
            .bindings
            .iter()
            .map(|&(binding, kind, res)| {
                let ty = match kind {
                    Bind::Uniform => wgpu::BufferBindingType::Uniform,
                    Bind::Read => wgpu::BufferBindingType::Storage { read_only: true },
                    Bind::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                };
                wgpu::BindGroupLayoutEntry {
                    binding,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty,
                        has_dynamic_offset: false,
                        min_binding_size: NonZeroU64::new(min_size(res)),
                    },
                    count: None,
                }
            })
            .collect();
        let (layout, pipeline) = ctx.scoped(&label, || {
            let layout = ctx
                .device
                .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some(&label),
                    entries: &entries,
                });
            let pl = ctx
                .device
                .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some(&label),
                    bind_group_layouts: &[Some(&layout)],
                    immediate_size: 0,
                });
            let pipeline = ctx
                .device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(&label),
                    layout: Some(&pl),
                    module: &module,
                    entry_point: Some(row.entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants,
                        zero_initialize_workgroup_memory: true,
                    },
                    cache: None,
                });
            (layout, pipeline)
        })?;
        Ok(Self {
            row,
            layout,
            pipeline,
            label,
        })
    }
}

/// Every pipeline of the table, built once. A clone shares the compiled pipelines (wgpu handles
/// are reference counted), so a reset on the same device does not compile them again.
#[derive(Debug, Clone)]
pub struct Pipelines {
    /// By [`Pipe`] (`by_pipe[pipe as usize]`).
    pub by_pipe: Vec<Compiled>,
    /// Elements per scan workgroup (256 × `SCAN_PER_THREAD`).
    pub scan_block: u32,
    /// Largest workgroup count per dispatch dimension.
    pub max_groups_per_dim: u32,
}

/// Default elements per scan thread (block of 8192).
pub const DEFAULT_SCAN_PER_THREAD: u32 = 32;

impl Pipelines {
    /// Compile the whole table.
    pub fn new(ctx: &GpuContext) -> GpuResult<Self> {
        let per_thread = DEFAULT_SCAN_PER_THREAD;
        let mut by_pipe = Vec::with_capacity(TABLE.len());
        for r in TABLE {
            let constants: &[(&str, f64)] = if r.file == "cell_range.wgsl" {
                &[("SCAN_PER_THREAD", per_thread as f64)]
            } else {
                &[]
            };
            by_pipe.push(Compiled::build(ctx, r, constants)?);
        }
        Ok(Self {
            by_pipe,
            scan_block: 256 * per_thread,
            max_groups_per_dim: ctx.report.limits.max_compute_workgroups_per_dimension,
        })
    }

    /// The compiled pipeline of `pipe`.
    pub fn get(&self, pipe: Pipe) -> &Compiled {
        &self.by_pipe[pipe as usize]
    }
}
