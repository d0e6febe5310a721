//! The GPU backend: every stage of the step as a wgpu compute pipeline (`shaders/<stage>.wgsl`),
//! state in device buffers sized once from the capacity, and the host side reduced to encoding
//! passes and one small readback per step.
//!
//! - [`device`]: adapter choice (`WGPU_BACKEND`, [`AdapterPolicy`]), the device with the
//!   adapter's limits, error scopes, typed errors ([`GpuError`]).
//! - [`stages`]: the stage table (bindings declared once) and the compiled pipelines.
//! - [`buffers`]: the buffers, by resource name; [`sort`]: the scan of `cell_range` and `sink`.
//! - [`layout`]: Pod twins of the WGSL structs; [`wgsl`]: the sources and naga reflection.
//! - [`timer`]: pass timestamps for the stage shares of `sph_bench scale`.
//!
//! The step is the named list of passes in [`GpuSolver`]'s `encode_step`, in the order of
//! `Features::stages`, with three GPU-only helpers: `reduce` and `control` (the DFSPH
//! convergence check, see below) and `check` (the NaN/Inf guard and v_max, reduced on the GPU).
//!
//! **DFSPH convergence without a readback per iteration.** Every iteration of a solve is four
//! indirect dispatches (predict, reduce, apply = wall_pressure + pressure_accel) plus one direct
//! `control` dispatch that adds the reduced error and, once converged, zeroes the indirect
//! arguments, so every iteration recorded after that dispatches no workgroup. The host records
//! the iterations in chunks: the first chunk has the last step's iteration count + 2, and each
//! further chunk ([`SPECULATIVE_ITERS`]) is submitted *before* the host waits on the previous
//! chunk's `Control` word, so the queue never runs dry while the host reads it. The cost is at
//! most one chunk of empty dispatches per solve.

pub mod buffers;
pub mod device;
pub mod error;
pub mod layout;
pub mod sort;
pub mod stages;
pub mod timer;
pub mod wgsl;

pub use device::{AdapterPolicy, GpuContext};
pub use error::{GpuError, GpuResult};

use crate::cpu::CpuSolver;
use crate::emit::SinkDef;
use crate::params::Method;
use crate::particles::Particles;
use crate::solver::{
    Backend, BackendReport, FLAG_ACCEL, FLAG_DRIFT, FLAG_KICK, Features, Frame, SimUniforms,
    SolveSettings, Statics,
};
use buffers::{Buffers, PAIRS, Sizes, elem_bytes};
use device::dispatch_dims;
use glam::{Vec3, Vec4};
use layout::{Control, GpuObstacle, GpuParams, f32_down, f32_up};
use sort::ScanPlan;
use stages::Pipelines;
use std::collections::HashMap;
use std::sync::mpsc;
use timer::PassTimer;

/// Iterations recorded per extra chunk of a DFSPH solve (after the first).
pub const SPECULATIVE_ITERS: u32 = 2;
/// Most emitter candidates one step uploads (more are counted as blocked).
pub const MAX_CANDIDATES: u32 = 16384;
/// Most enabled sink boxes.
pub const MAX_SINKS: u32 = 64;
/// Passes one submit can time.
const TIMED_PASSES: u32 = 2000;

/// Which backend a simulation runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BackendChoice {
    /// A real GPU (discrete or integrated) when there is one, else the CPU backend (on a
    /// CPU-only adapter such as lavapipe the CPU backend is faster: see the README).
    #[default]
    Auto,
    /// wgpu on any adapter, lavapipe included.
    Gpu,
    /// The CPU reference.
    Cpu,
}

impl std::str::FromStr for BackendChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(Self::Auto),
            "gpu" => Ok(Self::Gpu),
            "cpu" => Ok(Self::Cpu),
            o => Err(format!("unknown backend `{o}` (want auto|gpu|cpu)")),
        }
    }
}

/// Builds the backend `choice` asks for. `auto` falls back to the CPU backend when no real GPU
/// exists or when bringing the GPU backend up fails (the typed error is logged); `gpu` returns
/// the error instead.
pub fn make_backend(
    choice: BackendChoice,
    statics: &Statics,
    p: Particles,
) -> Result<Box<dyn Backend>, GpuError> {
    match choice {
        BackendChoice::Cpu => Ok(Box::new(CpuSolver::new(statics, p))),
        BackendChoice::Gpu => {
            let ctx = GpuContext::new(AdapterPolicy::Auto)?;
            Ok(Box::new(GpuSolver::new(ctx, statics, &p)?))
        }
        BackendChoice::Auto => match GpuContext::new(AdapterPolicy::Gpu)
            .and_then(|ctx| GpuSolver::new(ctx, statics, &p))
        {
            Ok(g) => Ok(Box::new(g)),
            Err(e) => {
                if matches!(e, GpuError::NoAdapter { .. }) {
                    // what auto is for: no real GPU here
                    log::info!("backend auto: using the CPU backend ({e})");
                } else {
                    log::warn!("backend auto: the GPU backend failed, using the CPU backend ({e})");
                }
                Ok(Box::new(CpuSolver::new(statics, p)))
            }
        },
    }
}

/// How one dispatch is sized.
#[derive(Debug, Clone, Copy)]
enum Work {
    /// One thread per element.
    Threads(u32),
    /// This many workgroups.
    Groups(u32),
    /// Workgroup counts read from `args` at this byte offset (zeroed by `control`).
    Indirect(u64),
}

/// Byte offsets of the indirect argument triples in `args`.
const ARGS_PARTICLES: u64 = 0;
const ARGS_BOUNDARY: u64 = 12;
const ARGS_REDUCE: u64 = 24;

#[derive(Debug)]
struct Readback {
    buf: wgpu::Buffer,
    rx: Option<mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>>,
}

#[derive(Debug)]
struct Saved {
    bufs: [wgpu::Buffer; 4],
    n: u32,
    next_id: u32,
}

/// Bytes per particle of a frame snapshot: pos, vel, id, warm, s, nbr.
const FRAME_FIELDS: [(&str, u64); 6] = [
    ("pos", 16),
    ("vel", 16),
    ("id", 4),
    ("warm", 8),
    ("s", 16),
    ("nbr", 4),
];

#[derive(Debug)]
struct Snapshot {
    buf: wgpu::Buffer,
    rx: Option<mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>>,
    /// (step counter, n) of the state it holds.
    holds: Option<(u64, u32)>,
}

/// Per-stage GPU time from pass timestamps (ms, summed over the profiled steps).
#[derive(Debug, Clone, Default)]
pub struct Profile {
    /// Stage → milliseconds.
    pub ms: HashMap<&'static str, f64>,
    /// Steps profiled.
    pub steps: u64,
}

/// The GPU backend.
pub struct GpuSolver {
    ctx: GpuContext,
    pipes: Pipelines,
    bufs: Buffers,
    groups: HashMap<&'static str, [wgpu::BindGroup; 2]>,
    scan_cells: ScanPlan,
    scan_keep: ScanPlan,
    sizes: Sizes,
    parity: usize,
    n: u32,
    next_id: u32,
    ctrl_slots: Vec<Readback>,
    last_iters: [u32; 2],
    saved: Option<Saved>,
    save_pending: bool,
    snapshots: Vec<Snapshot>,
    want_frame: bool,
    /// Bumped by every change of the state (step, restore, load): what a snapshot holds.
    version: u64,
    timer: Option<PassTimer>,
    /// Stage times of profiled steps.
    pub profile: Option<Profile>,
    trace: Vec<&'static str>,
    error: Option<GpuError>,
    obstacles: Vec<GpuObstacle>,
}

impl std::fmt::Debug for GpuSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuSolver")
            .field("adapter", &self.ctx.report.name)
            .field("n", &self.n)
            .finish()
    }
}

fn encoder(ctx: &GpuContext, label: &str) -> wgpu::CommandEncoder {
    ctx.device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
}

impl GpuSolver {
    /// A GPU backend on `ctx` for the statics and initial particles: compiles every stage and
    /// allocates every buffer once.
    pub fn new(ctx: GpuContext, statics: &Statics, p: &Particles) -> GpuResult<Self> {
        let pipes = Pipelines::new(&ctx)?;
        Self::with_pipelines(ctx, pipes, statics, p)
    }

    /// Like [`GpuSolver::new`] with pipelines already compiled on `ctx`'s device (a reset).
    fn with_pipelines(
        ctx: GpuContext,
        pipes: Pipelines,
        statics: &Statics,
        p: &Particles,
    ) -> GpuResult<Self> {
        let capacity = u32::try_from(p.capacity)
            .map_err(|_| GpuError::Capacity(format!("capacity {}", p.capacity)))?;
        let cells = u32::try_from(statics.grid.num_cells())
            .map_err(|_| GpuError::Capacity("grid cells".into()))?;
        let boundary = statics.boundary.len() as u32;
        let u_align = u64::from(ctx.report.limits.min_uniform_buffer_offset_alignment);
        let usz = std::mem::size_of::<SimUniforms>() as u64;
        let uslot = usz.div_ceil(u_align) * u_align;
        let sizes = Sizes {
            capacity,
            boundary,
            cells,
            candidates: MAX_CANDIDATES,
            obstacles: statics.obstacles.len() as u32,
            sinks: MAX_SINKS,
            uslot,
        };
        let bufs = Buffers::new(&ctx, sizes)?;
        let mut groups = HashMap::new();
        for row in stages::TABLE {
            if row.file == "cell_range.wgsl" {
                continue;
            }
            let stage = pipes.get(row.key)?;
            let mut pair = Vec::with_capacity(2);
            for parity in 0..2 {
                let mut entries = Vec::new();
                for &(binding, _, res) in row.bindings {
                    entries.push(wgpu::BindGroupEntry {
                        binding,
                        resource: bufs.resolve(res, parity, uslot)?,
                    });
                }
                let label = format!("sph.{}.{parity}", row.key);
                let bg = ctx.scoped(&label, || {
                    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some(&label),
                        layout: &stage.layout,
                        entries: &entries,
                    })
                })?;
                pair.push(bg);
            }
            let b = pair.pop().expect("two bind groups were pushed");
            let a = pair.pop().expect("two bind groups were pushed");
            groups.insert(row.key, [a, b]);
        }
        let scan_cells = ScanPlan::new(&ctx, &pipes, bufs.get("cell_start")?, cells + 1)?;
        let scan_keep = ScanPlan::new(&ctx, &pipes, bufs.get("keep")?, capacity + 1)?;
        let obstacles: Vec<GpuObstacle> = statics.obstacles.iter().map(GpuObstacle::new).collect();
        if !obstacles.is_empty() {
            ctx.queue
                .write_buffer(bufs.get("obstacles")?, 0, bytemuck::cast_slice(&obstacles));
        }
        let mut ctrl_slots = Vec::new();
        for k in 0..4 {
            let buf = ctx.create_buffer(
                &format!("sph.ctrl.read{k}"),
                64,
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            )?;
            ctrl_slots.push(Readback { buf, rx: None });
        }
        let timer = PassTimer::new(&ctx, TIMED_PASSES)?;
        let mut s = GpuSolver {
            ctx,
            pipes,
            bufs,
            groups,
            scan_cells,
            scan_keep,
            sizes,
            parity: 0,
            n: 0,
            next_id: 0,
            ctrl_slots,
            last_iters: [0; 2],
            saved: None,
            save_pending: false,
            snapshots: Vec::new(),
            want_frame: false,
            version: 0,
            timer,
            profile: None,
            trace: Vec::new(),
            error: None,
            obstacles,
        };
        s.upload_statics(statics)?;
        s.upload(p)?;
        s.ctx.wait()?;
        Ok(s)
    }

    /// Uploads the sorted boundary (w = Ψ) and its cell index: at start-up, and again when Ψ
    /// changes ([`Backend::update_statics`], a solver switch to or from the seed's kernel). The
    /// boundary count and grid are fixed for the scene, so the buffers keep their sizes.
    fn upload_statics(&mut self, statics: &Statics) -> GpuResult<()> {
        if statics.boundary.len() != self.sizes.boundary as usize
            || statics.boundary_start.len() != self.sizes.cells as usize + 1
        {
            return Err(GpuError::Capacity(format!(
                "statics changed size: {} boundary particles (buffers for {}), {} cell starts",
                statics.boundary.len(),
                self.sizes.boundary,
                statics.boundary_start.len()
            )));
        }
        if !statics.boundary.is_empty() {
            self.ctx.queue.write_buffer(
                self.bufs.get("bpos")?,
                0,
                bytemuck::cast_slice(&statics.boundary),
            );
        }
        self.ctx.queue.write_buffer(
            self.bufs.get("bstart")?,
            0,
            bytemuck::cast_slice(&statics.boundary_start),
        );
        Ok(())
    }

    /// The adapter report (name, backend, limits).
    pub fn adapter(&self) -> &device::AdapterReport {
        &self.ctx.report
    }

    /// The device context.
    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// Bytes of GPU memory the solver allocated (excluding lazily made save/frame buffers).
    pub fn device_bytes(&self) -> u64 {
        self.bufs.bytes
    }

    /// Capacity.
    pub fn capacity(&self) -> u32 {
        self.sizes.capacity
    }

    /// The stage names of the dispatches recorded by the last step, in order.
    pub fn last_dispatches(&self) -> &[&'static str] {
        &self.trace
    }

    /// Turns per-stage timestamp profiling on (it waits after every submit, so wall time is
    /// then not representative) or off.
    pub fn set_profiling(&mut self, on: bool) {
        self.profile = if on && self.timer.is_some() {
            Some(Profile::default())
        } else {
            None
        };
    }

    /// A single buffer by resource name (tests feed stages and read them back through this).
    pub fn buffer(&self, name: &str) -> GpuResult<&wgpu::Buffer> {
        if PAIRS.contains(&name) {
            self.bufs.pair(name, self.parity)
        } else {
            self.bufs.get(name)
        }
    }

    /// Reads `count` elements of a buffer back (blocking; tests and tools).
    pub fn read<T: bytemuck::Pod>(&self, name: &str, count: usize) -> GpuResult<Vec<T>> {
        self.ctx.read_buffer(self.buffer(name)?, 0, count as u64)
    }

    /// Reads `count` elements of the other half of a ping-pong pair (after `reorder`; tests).
    pub fn read_other<T: bytemuck::Pod>(&self, name: &str, count: usize) -> GpuResult<Vec<T>> {
        self.ctx
            .read_buffer(self.bufs.pair(name, self.parity ^ 1)?, 0, count as u64)
    }

    /// Writes a buffer (queued before the next submit; tests).
    pub fn write<T: bytemuck::Pod>(&self, name: &str, data: &[T]) -> GpuResult<()> {
        self.ctx
            .queue
            .write_buffer(self.buffer(name)?, 0, bytemuck::cast_slice(data));
        Ok(())
    }

    /// Runs one pipeline of the table by key on the current state with uniforms `u`
    /// (per-stage parity tests). `threads` sizes the dispatch.
    pub fn run_stage(
        &mut self,
        key: &'static str,
        u: &SimUniforms,
        solve: &SolveSettings,
        threads: u32,
    ) -> GpuResult<()> {
        self.write_uniforms(u, solve, (0, 0, self.obstacles.len() as u32))?;
        let mut enc = encoder(&self.ctx, "sph.test");
        if key == "cell_range" {
            self.scan(&mut enc, false);
        } else {
            self.dispatch(&mut enc, key, Work::Threads(threads))?;
        }
        self.ctx.queue.submit([enc.finish()]);
        self.ctx.wait()
    }

    fn upload(&mut self, p: &Particles) -> GpuResult<()> {
        let n = p.n.min(p.capacity);
        let q = &self.ctx.queue;
        let warm: Vec<[f32; 2]> = (0..n).map(|i| [p.kappa[i], p.kappa_v[i]]).collect();
        q.write_buffer(
            self.bufs.pair("pos", self.parity)?,
            0,
            bytemuck::cast_slice(&p.pos[..n]),
        );
        q.write_buffer(
            self.bufs.pair("vel", self.parity)?,
            0,
            bytemuck::cast_slice(&p.vel[..n]),
        );
        q.write_buffer(
            self.bufs.pair("id", self.parity)?,
            0,
            bytemuck::cast_slice(&p.id[..n]),
        );
        q.write_buffer(
            self.bufs.pair("warm", self.parity)?,
            0,
            bytemuck::cast_slice(&warm),
        );
        self.n = n as u32;
        self.next_id = p.next_id;
        Ok(())
    }

    fn write_uniforms(
        &self,
        u: &SimUniforms,
        solve: &SolveSettings,
        counts: (u32, u32, u32),
    ) -> GpuResult<()> {
        let ub = self.bufs.get("u")?;
        let accel = u.flags & FLAG_ACCEL;
        let slots = [
            0,
            FLAG_KICK | accel,
            FLAG_DRIFT,
            FLAG_KICK | FLAG_DRIFT | FLAG_ACCEL,
        ];
        for (k, fl) in slots.iter().enumerate() {
            let mut v = *u;
            v.flags = *fl;
            self.ctx
                .queue
                .write_buffer(ub, k as u64 * self.sizes.uslot, bytemuck::bytes_of(&v));
        }
        let g = GpuParams::new(u, solve, self.sizes.capacity, counts);
        self.ctx
            .queue
            .write_buffer(self.bufs.get("g")?, 0, bytemuck::bytes_of(&g));
        Ok(())
    }

    /// Records one dispatch in its own compute pass labelled `sph.<stage>` (timed if profiling).
    fn dispatch(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        key: &'static str,
        w: Work,
    ) -> GpuResult<()> {
        let stage = self.pipes.get(key)?;
        let bg = &self.groups.get(key).ok_or_else(|| GpuError::Validation {
            label: key.into(),
            message: "no bind group".into(),
        })?[self.parity];
        let max = self.pipes.max_groups_per_dim;
        let dims = match w {
            Work::Threads(0) | Work::Groups(0) => return Ok(()),
            Work::Threads(t) => Some(dispatch_dims(t.div_ceil(stage.row.workgroup), max)),
            Work::Groups(g) => Some(dispatch_dims(g, max)),
            Work::Indirect(_) => None,
        };
        let args = self.bufs.get("args")?;
        let tw = match (&self.profile, self.timer.as_mut()) {
            (Some(_), Some(t)) => t.writes(stage.row.stage),
            _ => None,
        };
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(&stage.label),
            timestamp_writes: tw,
        });
        pass.set_pipeline(&stage.pipeline);
        pass.set_bind_group(0, bg, &[]);
        match (w, dims) {
            (Work::Indirect(off), _) => pass.dispatch_workgroups_indirect(args, off),
            (_, Some((x, y))) => pass.dispatch_workgroups(x, y, 1),
            _ => {}
        }
        drop(pass);
        self.trace.push(stage.row.stage);
        Ok(())
    }

    /// The `cell_range` scan of the cell counts (`keep = false`) or of sink's keep flags.
    fn scan(&mut self, enc: &mut wgpu::CommandEncoder, keep: bool) {
        let tw = match (&self.profile, self.timer.as_mut()) {
            (Some(_), Some(t)) => t.writes(if keep { "sink" } else { "cell_range" }),
            _ => None,
        };
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("sph.cell_range"),
            timestamp_writes: tw,
        });
        let plan = if keep {
            &self.scan_keep
        } else {
            &self.scan_cells
        };
        if let Err(e) = plan.encode(&self.pipes, &mut pass) {
            self.error.get_or_insert(e);
        }
        drop(pass);
        for _ in 0..plan.dispatches() {
            self.trace.push(if keep { "sink" } else { "cell_range" });
        }
    }

    /// Copies `ctrl` into a free readback slot, submits `enc` and starts mapping the slot.
    fn submit_ctrl(
        &mut self,
        mut enc: wgpu::CommandEncoder,
    ) -> GpuResult<(usize, wgpu::SubmissionIndex)> {
        let k = self
            .ctrl_slots
            .iter()
            .position(|s| s.rx.is_none())
            .ok_or_else(|| GpuError::Map {
                label: "sph.ctrl".into(),
                message: "no free readback slot".into(),
            })?;
        enc.copy_buffer_to_buffer(
            self.bufs.get("ctrl")?,
            0,
            &self.ctrl_slots[k].buf,
            0,
            Some(64),
        );
        let idx = self.submit(enc)?;
        let (tx, rx) = mpsc::channel();
        self.ctrl_slots[k]
            .buf
            .map_async(wgpu::MapMode::Read, 0..64, move |r| {
                // the receiver waits for this unless the solver is dropped first
                let _ = tx.send(r);
            });
        self.ctrl_slots[k].rx = Some(rx);
        Ok((k, idx))
    }

    /// Submits an encoder (resolving and, when profiling, reading the pass timestamps).
    fn submit(&mut self, mut enc: wgpu::CommandEncoder) -> GpuResult<wgpu::SubmissionIndex> {
        let profiling = self.profile.is_some();
        if profiling && let Some(t) = &self.timer {
            t.resolve(&mut enc);
        }
        let idx = self.ctx.queue.submit([enc.finish()]);
        if profiling && let Some(t) = &mut self.timer {
            self.ctx.wait()?;
            let times = t.read(&self.ctx)?;
            t.reset();
            if let Some(p) = &mut self.profile {
                for (name, ms) in times {
                    let key = stages::TABLE
                        .iter()
                        .find(|r| r.stage == name)
                        .map_or("other", |r| r.stage);
                    let key = if name == "sink" { "sink" } else { key };
                    *p.ms.entry(key).or_insert(0.0) += ms;
                }
            }
        }
        Ok(idx)
    }

    /// Waits for the submission behind readback slot `k` and returns its `Control`.
    fn wait_ctrl(&mut self, k: usize, idx: wgpu::SubmissionIndex) -> GpuResult<Control> {
        self.ctx.device.poll(wgpu::PollType::Wait {
            submission_index: Some(idx),
            timeout: None,
        })?;
        self.finish_slot(k)
    }

    fn finish_slot(&mut self, k: usize) -> GpuResult<Control> {
        let slot = &mut self.ctrl_slots[k];
        let Some(rx) = slot.rx.take() else {
            return Ok(Control::default());
        };
        let map_err = |m: String| GpuError::Map {
            label: "sph.ctrl".into(),
            message: m,
        };
        match rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(map_err(e.to_string())),
            Err(e) => return Err(map_err(e.to_string())),
        }
        let c = {
            let view = slot
                .buf
                .get_mapped_range(0..64)
                .map_err(|e| map_err(e.to_string()))?;
            bytemuck::pod_read_unaligned::<Control>(&view[..64])
        };
        slot.buf.unmap();
        Ok(c)
    }

    /// Records `k` Jacobi iterations of one DFSPH solve.
    fn encode_iters(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        density: bool,
        k: u32,
    ) -> GpuResult<()> {
        let (predict, check, wall) = if density {
            ("pressure", "control.dens", "wall_pressure.kappa")
        } else {
            ("divergence", "control.div", "wall_pressure.kappa_v")
        };
        for _ in 0..k {
            self.dispatch(enc, predict, Work::Indirect(ARGS_PARTICLES))?;
            self.dispatch(enc, "reduce.err", Work::Indirect(ARGS_REDUCE))?;
            self.dispatch(enc, check, Work::Groups(1))?;
            self.dispatch(enc, wall, Work::Indirect(ARGS_BOUNDARY))?;
            self.dispatch(enc, "pressure_accel", Work::Indirect(ARGS_PARTICLES))?;
        }
        Ok(())
    }

    /// One DFSPH solve (divergence or density): chunks of iterations, converged on the GPU.
    fn solve(
        &mut self,
        mut enc: wgpu::CommandEncoder,
        density: bool,
        solve: &SolveSettings,
    ) -> GpuResult<wgpu::CommandEncoder> {
        let which = usize::from(density);
        let total = solve.max_iters + 1;
        self.dispatch(&mut enc, "control.init", Work::Groups(1))?;
        let first = (self.last_iters[which] + 2)
            .max(solve.min_iters + 1)
            .min(total);
        self.encode_iters(&mut enc, density, first)?;
        let mut encoded = first;
        let mut pending = self.submit_ctrl(enc)?;
        let c = loop {
            if encoded >= total {
                break self.wait_ctrl(pending.0, pending.1)?;
            }
            let k = SPECULATIVE_ITERS.min(total - encoded);
            let mut next = encoder(&self.ctx, "sph.solve");
            self.encode_iters(&mut next, density, k)?;
            encoded += k;
            let b = self.submit_ctrl(next)?;
            let c = self.wait_ctrl(pending.0, pending.1)?;
            if c.converged != 0 {
                break c;
            }
            pending = b;
        };
        self.last_iters[which] = if density { c.dens_iters } else { c.div_iters };
        Ok(encoder(&self.ctx, "sph.step"))
    }

    fn copy_state(&self, enc: &mut wgpu::CommandEncoder, to_saved: bool) -> GpuResult<()> {
        let Some(s) = &self.saved else { return Ok(()) };
        for (k, name) in PAIRS.iter().enumerate() {
            let live = self.bufs.pair(name, self.parity)?;
            let bytes = u64::from(if to_saved { self.n } else { s.n }) * elem_bytes(name);
            if bytes == 0 {
                continue;
            }
            if to_saved {
                enc.copy_buffer_to_buffer(live, 0, &s.bufs[k], 0, Some(bytes));
            } else {
                enc.copy_buffer_to_buffer(&s.bufs[k], 0, live, 0, Some(bytes));
            }
        }
        Ok(())
    }

    fn snapshot_slot(&mut self) -> GpuResult<usize> {
        if self.snapshots.is_empty() {
            let bytes: u64 = FRAME_FIELDS.iter().map(|(_, b)| b).sum::<u64>()
                * u64::from(self.sizes.capacity.max(1));
            for k in 0..2 {
                let buf = self.ctx.create_buffer(
                    &format!("sph.frame{k}"),
                    bytes,
                    wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                )?;
                self.snapshots.push(Snapshot {
                    buf,
                    rx: None,
                    holds: None,
                });
            }
        }
        // the half not holding the newest snapshot; a stale mapping there is released first
        let newest = (0..2)
            .max_by_key(|&k| self.snapshots[k].holds.map_or(0, |h| h.0 + 1))
            .unwrap_or(0);
        let k = if self.snapshots[newest].holds.is_some() {
            1 - newest
        } else {
            newest
        };
        self.release_snapshot(k)?;
        Ok(k)
    }

    fn release_snapshot(&mut self, k: usize) -> GpuResult<()> {
        if self.snapshots[k].holds.is_some() {
            if let Some(rx) = self.snapshots[k].rx.take() {
                self.ctx.device.poll(wgpu::PollType::wait_indefinitely())?;
                let _ = rx.recv();
            }
            self.snapshots[k].buf.unmap();
            self.snapshots[k].holds = None;
        }
        Ok(())
    }

    /// Records the copy of the current state into snapshot half `k`.
    fn encode_snapshot(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        k: usize,
        n: u32,
    ) -> GpuResult<()> {
        let cap = u64::from(self.sizes.capacity.max(1));
        let mut off = 0;
        for (name, b) in FRAME_FIELDS {
            let src = self.buffer(name)?;
            let bytes = u64::from(n) * b;
            if bytes > 0 {
                enc.copy_buffer_to_buffer(src, 0, &self.snapshots[k].buf, off, Some(bytes));
            }
            off += cap * b;
        }
        Ok(())
    }

    fn map_snapshot(&mut self, k: usize, holds: (u64, u32)) {
        let (tx, rx) = mpsc::channel();
        let size = self.snapshots[k].buf.size();
        self.snapshots[k]
            .buf
            .map_async(wgpu::MapMode::Read, 0..size, move |r| {
                let _ = tx.send(r);
            });
        self.snapshots[k].rx = Some(rx);
        self.snapshots[k].holds = Some(holds);
    }

    fn read_snapshot(&mut self, k: usize, u: &SimUniforms, out: &mut Frame) -> GpuResult<()> {
        self.ctx.device.poll(wgpu::PollType::wait_indefinitely())?;
        let cap = self.sizes.capacity.max(1) as usize;
        let snap = &mut self.snapshots[k];
        let n = snap.holds.map_or(0, |h| h.1) as usize;
        let map_err = |m: String| GpuError::Map {
            label: "sph.frame".into(),
            message: m,
        };
        if let Some(rx) = snap.rx.take() {
            match rx.recv() {
                Ok(Ok(())) => {}
                Ok(Err(e)) => return Err(map_err(e.to_string())),
                Err(e) => return Err(map_err(e.to_string())),
            }
        }
        {
            let view = snap
                .buf
                .get_mapped_range(..)
                .map_err(|e| map_err(e.to_string()))?;
            let bytes: &[u8] = &view;
            let mut off = 0usize;
            let mut field = |b: usize| {
                let s = &bytes[off..off + n * b];
                off += cap * b;
                s
            };
            let pos: Vec<Vec4> = bytemuck::pod_collect_to_vec(field(16));
            let vel: Vec<Vec4> = bytemuck::pod_collect_to_vec(field(16));
            let id: Vec<u32> = bytemuck::pod_collect_to_vec(field(4));
            let warm: Vec<[f32; 2]> = bytemuck::pod_collect_to_vec(field(8));
            let s: Vec<Vec4> = bytemuck::pod_collect_to_vec(field(16));
            let nbr: Vec<u32> = bytemuck::pod_collect_to_vec(field(4));
            out.n = n;
            out.pos = pos.iter().map(|p| p.truncate().extend(0.0)).collect();
            out.vel = vel.iter().map(|v| v.truncate().extend(0.0)).collect();
            out.id = id;
            out.density = s.iter().map(|x| x.x).collect();
            out.nbr = nbr;
            out.pressure = (0..n)
                .map(|i| {
                    let rho = s[i].x;
                    match u.method {
                        0 => warm[i][0] * rho,
                        1 => crate::cpu::pressure::tait(u, rho),
                        _ => crate::cpu::seed_forces::seed_pressure(u, rho),
                    }
                })
                .collect();
        }
        snap.buf.unmap();
        snap.holds = None;
        Ok(())
    }

    /// One full step (see the module docs); the backend's `step` wraps it.
    pub fn try_step(
        &mut self,
        u0: &SimUniforms,
        f: &Features,
        solve: &SolveSettings,
        sinks: &[SinkDef],
        candidates: &[(Vec3, Vec3)],
    ) -> GpuResult<BackendReport> {
        self.ctx.check()?;
        self.trace.clear();
        let mut u = *u0;
        u.n = self.n;
        u.n_boundary = self.sizes.boundary;
        let n = self.n;
        let nb = self.sizes.boundary;
        let cap = self.sizes.capacity;
        let viscosity = f.viscosity && f.method != Method::Seed;
        if viscosity || f.surface_tension {
            u.flags = FLAG_ACCEL;
        }
        // host → device: candidates, sinks, constants, control
        let use_cand = if f.emitters {
            candidates.len().min(MAX_CANDIDATES as usize)
        } else {
            0
        };
        let dropped = if f.emitters {
            (candidates.len() - use_cand) as u32
        } else {
            0
        };
        if use_cand > 0 {
            let c: Vec<Vec4> = candidates[..use_cand]
                .iter()
                .flat_map(|(x, v)| [x.extend(0.0), v.extend(0.0)])
                .collect();
            self.ctx
                .queue
                .write_buffer(self.bufs.get("cand")?, 0, bytemuck::cast_slice(&c));
        }
        let mut boxes = Vec::new();
        if f.sinks {
            for s in sinks.iter().filter(|s| s.enabled).take(MAX_SINKS as usize) {
                boxes.push(Vec4::new(
                    f32_up(s.min[0]),
                    f32_up(s.min[1]),
                    f32_up(s.min[2]),
                    0.0,
                ));
                boxes.push(Vec4::new(
                    f32_down(s.max[0]),
                    f32_down(s.max[1]),
                    f32_down(s.max[2]),
                    0.0,
                ));
            }
            if !boxes.is_empty() {
                self.ctx.queue.write_buffer(
                    self.bufs.get("sinks")?,
                    0,
                    bytemuck::cast_slice(&boxes),
                );
            }
        }
        let n_obst = if f.obstacles {
            self.obstacles.len() as u32
        } else {
            0
        };
        self.write_uniforms(
            &u,
            solve,
            (use_cand as u32, (boxes.len() / 2) as u32, n_obst),
        )?;
        let ctrl0 = Control {
            n,
            next_id: self.next_id,
            ..Default::default()
        };
        self.ctx
            .queue
            .write_buffer(self.bufs.get("ctrl")?, 0, bytemuck::bytes_of(&ctrl0));

        let mut enc = encoder(&self.ctx, "sph.step");
        if self.save_pending {
            self.copy_state(&mut enc, true)?;
            if let Some(s) = &mut self.saved {
                s.n = self.n;
                s.next_id = self.next_id;
            }
            self.save_pending = false;
        }
        // neighbourhood: cell_id → cell_range → sort → reorder
        enc.clear_buffer(self.bufs.get("cell_start")?, 0, None);
        self.dispatch(&mut enc, "cell_id", Work::Threads(n))?;
        self.scan(&mut enc, false);
        self.dispatch(&mut enc, "sort.scatter", Work::Threads(n))?;
        self.dispatch(&mut enc, "sort.rank", Work::Threads(n))?;
        self.dispatch(&mut enc, "reorder.pv", Work::Threads(n))?;
        self.dispatch(&mut enc, "reorder.iw", Work::Threads(n))?;
        self.parity ^= 1;
        self.dispatch(&mut enc, "density", Work::Threads(n))?;
        if f.method == Method::Dfsph {
            self.dispatch(&mut enc, "dfsph_alpha", Work::Threads(n))?;
            // divergence solve: Wall::begin, then apply the warm start (fused into dfsph_alpha)
            enc.clear_buffer(self.bufs.get("bapplied")?, 0, None);
            self.dispatch(&mut enc, "wall_pressure.kappa_v", Work::Threads(nb))?;
            self.dispatch(&mut enc, "pressure_accel", Work::Threads(n))?;
            enc = self.solve(enc, false, solve)?;
        }
        if viscosity {
            self.dispatch(&mut enc, "viscosity", Work::Threads(n))?;
        }
        if f.surface_tension {
            self.dispatch(&mut enc, "surface_normal", Work::Threads(n))?;
            self.dispatch(
                &mut enc,
                if viscosity {
                    "surface_tension.add"
                } else {
                    "surface_tension.set"
                },
                Work::Threads(n),
            )?;
        }
        let reduce_groups = n.div_ceil(2048);
        match f.method {
            Method::Dfsph | Method::Wcsph => {
                self.dispatch(&mut enc, "integrate.kick", Work::Threads(n))?;
                if f.method == Method::Dfsph {
                    // density solve: warm start (fused into the kick), Wall::begin, apply,
                    // then iterate
                    enc.clear_buffer(self.bufs.get("bapplied")?, 0, None);
                    self.dispatch(&mut enc, "wall_pressure.kappa", Work::Threads(nb))?;
                    self.dispatch(&mut enc, "pressure_accel", Work::Threads(n))?;
                    enc = self.solve(enc, true, solve)?;
                } else {
                    self.dispatch(&mut enc, "pressure", Work::Threads(n))?;
                    self.dispatch(&mut enc, "wall_pressure.pr", Work::Threads(nb))?;
                    self.dispatch(&mut enc, "pressure_accel", Work::Threads(n))?;
                    self.dispatch(&mut enc, "reduce.excess", Work::Groups(reduce_groups))?;
                    self.dispatch(&mut enc, "control.finish", Work::Groups(1))?;
                }
                self.dispatch(&mut enc, "integrate.drift", Work::Threads(n))?;
            }
            Method::Seed => {
                self.dispatch(&mut enc, "seed_forces", Work::Threads(n))?;
                self.dispatch(&mut enc, "integrate.seed", Work::Threads(n))?;
                self.dispatch(&mut enc, "reduce.excess", Work::Groups(reduce_groups))?;
                self.dispatch(&mut enc, "control.finish", Work::Groups(1))?;
            }
        }
        let upper = (n + use_cand as u32).min(cap);
        if use_cand > 0 {
            self.dispatch(&mut enc, "emit.test", Work::Threads(use_cand as u32))?;
            self.dispatch(&mut enc, "emit.commit", Work::Groups(1))?;
        }
        if f.sinks {
            self.dispatch(&mut enc, "sink.flag", Work::Threads(cap + 1))?;
            self.scan(&mut enc, true);
            self.dispatch(&mut enc, "sink.move_pv", Work::Threads(upper))?;
            self.dispatch(&mut enc, "sink.move_iw", Work::Threads(upper))?;
            self.dispatch(&mut enc, "sink.finish", Work::Groups(1))?;
            self.parity ^= 1;
        }
        self.dispatch(&mut enc, "check", Work::Threads(upper))?;
        let snap = if self.want_frame {
            let k = self.snapshot_slot()?;
            self.encode_snapshot(&mut enc, k, upper)?;
            Some(k)
        } else {
            None
        };
        let (k, idx) = self.submit_ctrl(enc)?;
        let c = self.wait_ctrl(k, idx)?;
        self.ctx.device.poll(wgpu::PollType::wait_indefinitely())?;
        for s in 0..self.ctrl_slots.len() {
            self.finish_slot(s)?;
        }
        self.ctx.check()?;
        self.n = c.n.min(cap);
        self.next_id = c.next_id;
        self.version += 1;
        if let Some(k) = snap {
            self.want_frame = false;
            self.map_snapshot(k, (self.version, self.n));
        }
        if let Some(p) = &mut self.profile {
            p.steps += 1;
        }
        let v_max = f32::from_bits(c.v_max_bits);
        Ok(BackendReport {
            div_iters: c.div_iters,
            dens_iters: c.dens_iters,
            dens_err: f64::from(c.dens_err),
            div_err: f64::from(c.div_err),
            escapes: c.escapes,
            clamps: c.clamps,
            emitted: c.emitted,
            emit_blocked: c.emit_blocked + dropped,
            sunk: c.sunk,
            v_max,
            a_max: f32::from_bits(c.a_max_bits),
            finite: c.nonfinite == 0 && v_max.is_finite(),
        })
    }

    /// Takes the error a failed step left (device loss, validation), if any.
    pub fn take_gpu_error(&mut self) -> Option<GpuError> {
        self.error.take()
    }

    fn frame_impl(&mut self, u: &SimUniforms, out: &mut Frame) -> GpuResult<()> {
        let ready = (0..self.snapshots.len())
            .find(|&k| self.snapshots[k].holds.is_some_and(|h| h.0 == self.version));
        let k = match ready {
            Some(k) => k,
            None => {
                let k = self.snapshot_slot()?;
                let mut enc = encoder(&self.ctx, "sph.frame");
                self.encode_snapshot(&mut enc, k, self.n)?;
                self.ctx.queue.submit([enc.finish()]);
                self.map_snapshot(k, (self.version, self.n));
                k
            }
        };
        // an older snapshot still mapped is released
        self.release_snapshot(1 - k)?;
        self.read_snapshot(k, u, out)
    }
}

impl Backend for GpuSolver {
    fn name(&self) -> &'static str {
        "gpu"
    }
    fn dispatch_count(&self) -> Option<usize> {
        Some(self.trace.len())
    }
    fn describe(&self) -> String {
        let r = &self.ctx.report;
        format!("gpu ({}, {:?}, {:?})", r.name, r.backend, r.device_type)
    }
    fn remake(&self, statics: &Statics, p: &Particles) -> Result<Box<dyn Backend>, String> {
        if let Some(e) = self.ctx.lost_reason() {
            return Err(format!("the device was lost: {e}"));
        }
        GpuSolver::with_pipelines(self.ctx.clone(), self.pipes.clone(), statics, p)
            .map(|g| Box::new(g) as Box<dyn Backend>)
            .map_err(|e| e.to_string())
    }
    fn step(
        &mut self,
        u: &SimUniforms,
        f: &Features,
        solve: &SolveSettings,
        _statics: &Statics,
        sinks: &[SinkDef],
        candidates: &[(Vec3, Vec3)],
    ) -> BackendReport {
        match self.try_step(u, f, solve, sinks, candidates) {
            Ok(r) => r,
            Err(e) => {
                log::error!("GPU step failed: {e}");
                self.error = Some(e);
                BackendReport {
                    finite: false,
                    ..Default::default()
                }
            }
        }
    }
    fn len(&self) -> usize {
        self.n as usize
    }
    fn save(&mut self) {
        if self.saved.is_none() {
            let cap = u64::from(self.sizes.capacity.max(1));
            let mut bufs = Vec::new();
            for name in PAIRS {
                match self.ctx.create_buffer(
                    &format!("sph.saved.{name}"),
                    cap * elem_bytes(name),
                    wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
                ) {
                    Ok(b) => bufs.push(b),
                    Err(e) => {
                        self.error.get_or_insert(e);
                        return;
                    }
                }
            }
            let arr: [wgpu::Buffer; 4] = match bufs.try_into() {
                Ok(a) => a,
                Err(_) => return,
            };
            self.saved = Some(Saved {
                bufs: arr,
                n: self.n,
                next_id: self.next_id,
            });
        }
        self.save_pending = true;
    }
    fn restore_saved(&mut self) {
        if self.save_pending || self.saved.is_none() {
            return;
        }
        let mut enc = encoder(&self.ctx, "sph.restore");
        if let Err(e) = self.copy_state(&mut enc, false) {
            self.error.get_or_insert(e);
            return;
        }
        self.ctx.queue.submit([enc.finish()]);
        if let Some(s) = &self.saved {
            self.n = s.n;
            self.next_id = s.next_id;
        }
        self.version += 1;
    }
    fn clear_warm_start(&mut self) {
        let mut enc = encoder(&self.ctx, "sph.clear_warm");
        for parity in 0..2 {
            if let Ok(b) = self.bufs.pair("warm", parity) {
                enc.clear_buffer(b, 0, None);
            }
        }
        self.ctx.queue.submit([enc.finish()]);
        self.last_iters = [0; 2];
    }
    fn frame(&mut self, u: &SimUniforms, out: &mut Frame) {
        if let Err(e) = self.frame_impl(u, out) {
            log::error!("GPU frame readback failed: {e}");
            self.error.get_or_insert(e);
        }
    }
    fn load(&mut self, p: &Particles) {
        if let Err(e) = self.upload(p) {
            self.error.get_or_insert(e);
        }
        self.version += 1;
        self.last_iters = [0; 2];
    }
    fn request_frame(&mut self) {
        self.want_frame = true;
    }
    fn update_statics(&mut self, statics: &Statics) {
        if let Err(e) = self.upload_statics(statics) {
            self.error.get_or_insert(e);
        }
    }
    fn take_error(&mut self) -> Option<String> {
        self.error.take().map(|e| e.to_string())
    }
}
