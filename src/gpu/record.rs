//! Records a step's [`Recipe`] into wgpu command encoders: each [`Pass`] becomes its pipelines'
//! dispatches (labelled and timed by their [`Stage`]), each solve loop is recorded in chunks that
//! converge on the GPU (see the module docs of `gpu`), and the step ends with one readback of
//! [`Control`].

use super::layout::{CONTROL_BYTES, Control, f32_down, f32_up};
use super::stages::Pipe;
use super::{GpuError, device::dispatch_dims};
use super::{GpuResult, GpuSolver, MAX_CANDIDATES, MAX_SINKS, SPECULATIVE_ITERS, encoder};
use crate::backend::{BackendReport, StepInput};
use crate::recipe::{Pass, Phase, Recipe, Solve, Stage, Total};
use crate::uniforms::SimUniforms;
use glam::Vec4;
use std::sync::mpsc;

/// How one dispatch is sized.
#[derive(Debug, Clone, Copy)]
pub(super) enum Work {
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
/// The coarse solve's node steps (set by `coarse.wgsl`'s scalar steps).
const ARGS_COARSE: u64 = 36;

/// The sizes of one step's dispatches.
#[derive(Debug, Clone, Copy)]
pub(super) struct StepSizes {
    /// Active particles at the start of the step.
    pub(super) n: u32,
    /// Boundary particles.
    pub(super) nb: u32,
    /// Particle capacity.
    pub(super) cap: u32,
    /// Emitter candidates uploaded.
    pub(super) cand: u32,
    /// Particles a pass after `emit` may see: n + candidates, at most the capacity.
    pub(super) upper: u32,
}

impl GpuSolver {
    /// One full step: uploads its inputs, records `input.recipe` and reads back its statistics.
    pub fn try_step(&mut self, input: &StepInput<'_>) -> GpuResult<BackendReport> {
        self.ctx.check()?;
        self.trace.clear();
        self.surface_flags = input.recipe.contains(|p| matches!(p, Pass::Surface));
        let mut u = *input.u;
        u.n = self.n;
        u.n_boundary = self.sizes.boundary;
        let (cand, dropped) = self.upload_inputs(&u, input)?;
        let cap = self.sizes.capacity;
        let z = StepSizes {
            n: self.n,
            nb: self.sizes.boundary,
            cap,
            cand,
            upper: (self.n + cand).min(cap),
        };
        let mut enc = encoder(&self.ctx, "sph.step");
        if self.save_pending {
            self.copy_state(&mut enc, true)?;
            if let Some(s) = &mut self.saved {
                s.n = self.n;
                s.next_id = self.next_id;
            }
            self.save_pending = false;
        }
        for &pass in &input.recipe.passes {
            enc = match pass {
                Pass::Iterate { solve, body } => {
                    if input.interrupted() {
                        self.submit(enc)?;
                        return self.abandon_step();
                    }
                    match self.solve(enc, solve, body, input, z)? {
                        Some(next) => next,
                        None => return self.abandon_step(),
                    }
                }
                _ => {
                    self.record(&mut enc, pass, z, false)?;
                    enc
                }
            };
        }
        self.finish_step(enc, z.upper, dropped)
    }

    /// Ends a step that `StepInput::interrupt` stopped: waits for what was submitted (the state
    /// saved at its start among it) and frees the readback slots; the caller restores the saved
    /// state and takes the step again later.
    fn abandon_step(&mut self) -> GpuResult<BackendReport> {
        self.drain()?;
        Ok(BackendReport {
            finite: true,
            interrupted: true,
            ..Default::default()
        })
    }

    /// Uploads a step's candidates, sink boxes, constants and initial control; returns the
    /// candidates uploaded and those dropped for lack of room.
    fn upload_inputs(&mut self, u: &SimUniforms, input: &StepInput<'_>) -> GpuResult<(u32, u32)> {
        let recipe = input.recipe;
        let candidates = input.candidates;
        let use_cand = if recipe.contains(|p| *p == Pass::Emit) {
            candidates.len().min(MAX_CANDIDATES as usize)
        } else {
            0
        };
        let dropped = if use_cand > 0 {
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
        if recipe.contains(|p| *p == Pass::Sink) {
            for s in input
                .sinks
                .iter()
                .filter(|s| s.enabled)
                .take(MAX_SINKS as usize)
            {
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
        let kick = recipe.passes.iter().find_map(|p| match p {
            Pass::Integrate(ph @ Phase::Kick { .. }) => Some(*ph),
            _ => None,
        });
        self.write_uniforms(
            u,
            input.solve,
            (
                use_cand as u32,
                (boxes.len() / 2) as u32,
                self.obstacles.len() as u32,
            ),
            kick.unwrap_or(Phase::Kick { accel: false }),
        )?;
        let ctrl0 = Control {
            n: self.n,
            next_id: self.next_id,
            ..Default::default()
        };
        self.ctx
            .queue
            .write_buffer(self.bufs.get("ctrl")?, 0, bytemuck::bytes_of(&ctrl0));

        Ok((use_cand as u32, dropped))
    }

    /// Records one pass; `looped`: inside a solve loop, where the sizes come from `args` so that
    /// a converged solve's remaining iterations dispatch nothing.
    pub(super) fn record(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        pass: Pass,
        z: StepSizes,
        looped: bool,
    ) -> GpuResult<()> {
        self.current = pass;
        let over = |args: u64, threads: u32| {
            if looped {
                Work::Indirect(args)
            } else {
                Work::Threads(threads)
            }
        };
        let particles = over(ARGS_PARTICLES, z.n);
        let reduce_groups = Work::Groups(z.n.div_ceil(2048));
        match pass {
            Pass::CellId => {
                enc.clear_buffer(self.bufs.get("cell_start")?, 0, None);
                self.dispatch(enc, Pipe::CellId, particles)?;
            }
            Pass::CellRange => self.scan(enc, false),
            Pass::Sort => {
                self.dispatch(enc, Pipe::SortScatter, particles)?;
                self.dispatch(enc, Pipe::SortRank, particles)?;
            }
            Pass::Reorder => {
                self.dispatch(enc, Pipe::ReorderPv, particles)?;
                self.dispatch(enc, Pipe::ReorderIw, particles)?;
                self.parity ^= 1;
            }
            Pass::Density => self.dispatch(enc, Pipe::Density, particles)?,
            // fused into the pass before it: dfsph_alpha (κᵛ) and the kick (κ)
            Pass::DfsphAlpha => self.dispatch(enc, Pipe::DfsphAlpha, particles)?,
            Pass::WarmStart(_) => {}
            Pass::Coarse(solve) => {
                self.ensure_coarse()?;
                enc.clear_buffer(self.bufs.get("cnode")?, 0, None);
                enc.clear_buffer(self.bufs.get("cmat")?, 0, None);
                let (residual, field, prolong) = match solve {
                    Solve::Divergence => (
                        Pipe::CoarseResidualDivergence,
                        Pipe::CoarseFieldKappaV,
                        Pipe::CoarseProlongKappaV,
                    ),
                    Solve::Density => (
                        Pipe::CoarseResidualDensity,
                        Pipe::CoarseFieldKappa,
                        Pipe::CoarseProlongKappa,
                    ),
                };
                self.dispatch(enc, residual, particles)?;
                self.dispatch(enc, field, particles)?;
                self.dispatch(enc, Pipe::CoarseWallField, Work::Threads(z.nb))?;
                self.dispatch(enc, Pipe::CoarseAssemble, Work::Groups(self.lattice_cells))?;
                let threads = self.lattice.nodes() as u32 * super::layout::COARSE_NODE_LANES as u32;
                // the solve: one pass of COARSE_GPU_ITERS iterations of eight dispatches
                let (each, one) = (Work::Indirect(ARGS_COARSE), Work::Groups(1));
                let mut solve = vec![
                    (Pipe::CoarsePrepare, Work::Threads(threads)),
                    (Pipe::CoarseStart, one),
                ];
                for _ in 0..crate::physics::COARSE_GPU_ITERS {
                    solve.extend([
                        (Pipe::CoarseP, each),
                        (Pipe::CoarseV, each),
                        (Pipe::CoarseAlpha, one),
                        (Pipe::CoarseS, each),
                        (Pipe::CoarseT, each),
                        (Pipe::CoarseOmega, one),
                        (Pipe::CoarseX, each),
                        (Pipe::CoarseCheck, one),
                    ]);
                }
                solve.push((Pipe::CoarseFinish, Work::Threads(threads)));
                self.dispatch_all(enc, &solve)?;
                self.dispatch(enc, prolong, particles)?;
            }
            Pass::CoarseStep(solve) => {
                let (products, scale) = match solve {
                    Solve::Divergence => (Pipe::CoarseStepDivergence, Pipe::CoarseStepKappaV),
                    Solve::Density => (Pipe::CoarseStepDensity, Pipe::CoarseStepKappa),
                };
                self.dispatch(enc, products, particles)?;
                self.dispatch(enc, Pipe::CoarseStepSums, particles)?;
                self.dispatch(enc, Pipe::CoarseStepLength, Work::Groups(1))?;
                self.dispatch(enc, scale, particles)?;
            }
            Pass::ResetWalls => enc.clear_buffer(self.bufs.get("bapplied")?, 0, None),
            Pass::WallPressure(total) => {
                let pipe = match total {
                    Total::KappaV => Pipe::WallPressureKappaV,
                    Total::Kappa => Pipe::WallPressureKappa,
                    Total::Pr => Pipe::WallPressurePr,
                };
                self.dispatch(enc, pipe, over(ARGS_BOUNDARY, z.nb))?;
            }
            Pass::PressureAccel => self.dispatch(enc, Pipe::PressureAccel, particles)?,
            Pass::ChebyshevStart(solve) => {
                enc.clear_buffer(self.bufs.get("bcheb")?, 0, None);
                let pipe = match solve {
                    Solve::Divergence => Pipe::ChebyshevStartKappaV,
                    Solve::Density => Pipe::ChebyshevStartKappa,
                };
                self.dispatch(enc, pipe, particles)?;
            }
            Pass::Chebyshev(solve) => {
                let pipe = match solve {
                    Solve::Divergence => Pipe::ChebyshevKappaV,
                    Solve::Density => Pipe::ChebyshevKappa,
                };
                self.dispatch(enc, pipe, particles)?;
                self.dispatch(enc, Pipe::ChebyshevWalls, over(ARGS_BOUNDARY, z.nb))?;
            }
            Pass::Predict(Solve::Divergence) => self.dispatch(enc, Pipe::Divergence, particles)?,
            Pass::Predict(Solve::Density) | Pass::Tait => {
                self.dispatch(enc, Pipe::Pressure, particles)?
            }
            Pass::Converged(solve) => {
                let reduce = if looped {
                    Work::Indirect(ARGS_REDUCE)
                } else {
                    reduce_groups
                };
                self.dispatch(enc, Pipe::ReduceErr, reduce)?;
                let check = match solve {
                    Solve::Divergence => Pipe::ControlDiv,
                    Solve::Density => Pipe::ControlDens,
                };
                self.dispatch(enc, check, Work::Groups(1))?;
            }
            Pass::Iterate { .. } => {
                return Err(GpuError::Validation {
                    label: "sph.step".into(),
                    message: "a solve loop inside a solve loop".into(),
                });
            }
            Pass::Viscosity => self.dispatch(enc, Pipe::Viscosity, particles)?,
            Pass::Surface => self.dispatch(enc, Pipe::Surface, particles)?,
            Pass::SurfaceNormal => self.dispatch(enc, Pipe::SurfaceNormal, particles)?,
            Pass::SurfaceTension { add } => {
                let pipe = if add {
                    Pipe::SurfaceTensionAdd
                } else {
                    Pipe::SurfaceTensionSet
                };
                self.dispatch(enc, pipe, particles)?;
            }
            Pass::SeedForces => self.dispatch(enc, Pipe::SeedForces, particles)?,
            Pass::Integrate(phase) => {
                let pipe = match phase {
                    Phase::Kick { .. } => Pipe::IntegrateKick,
                    Phase::Drift => Pipe::IntegrateDrift,
                    Phase::KickDrift => Pipe::IntegrateSeed,
                };
                self.dispatch(enc, pipe, particles)?;
            }
            Pass::Excess => {
                self.dispatch(enc, Pipe::ReduceExcess, reduce_groups)?;
                self.dispatch(enc, Pipe::ControlFinish, Work::Groups(1))?;
            }
            Pass::Emit => {
                if z.cand > 0 {
                    self.dispatch(enc, Pipe::EmitTest, Work::Threads(z.cand))?;
                    self.dispatch(enc, Pipe::EmitCommit, Work::Groups(1))?;
                }
            }
            Pass::Sink => {
                self.dispatch(enc, Pipe::SinkFlag, Work::Threads(z.cap + 1))?;
                self.scan(enc, true);
                self.dispatch(enc, Pipe::SinkMovePv, Work::Threads(z.upper))?;
                self.dispatch(enc, Pipe::SinkMoveIw, Work::Threads(z.upper))?;
                self.dispatch(enc, Pipe::SinkFinish, Work::Groups(1))?;
                self.parity ^= 1;
            }
            Pass::Check => self.dispatch(enc, Pipe::Check, Work::Threads(z.upper))?,
        }
        Ok(())
    }

    /// Sizes the coarse correction's buffers on its first use (a simulation that never runs
    /// `twolevel` never pays for them) and makes the bind groups that hold them again.
    fn ensure_coarse(&mut self) -> GpuResult<()> {
        if self.bufs.has_coarse() {
            return Ok(());
        }
        let nodes = self.lattice.nodes() as u64;
        // the solve's node steps index their nodes along x only
        let groups = super::layout::coarse_node_groups(nodes);
        if groups > u64::from(self.pipes.max_groups_per_dim) {
            return Err(GpuError::Capacity(format!(
                "the coarse solve's {nodes} lattice nodes need {groups} workgroups along x, over the adapter's {}",
                self.pipes.max_groups_per_dim
            )));
        }
        let cap = u64::from(self.sizes.capacity.max(1));
        let walls = u64::from(self.sizes.boundary);
        self.bufs.grow_coarse(&self.ctx, cap, walls, nodes)?;
        self.groups = super::bind_groups(&self.ctx, &self.pipes, &self.bufs, self.sizes.uslot)?;
        Ok(())
    }

    /// One DFSPH solve loop: `control.init`, then chunks of iterations of `body`, converged on
    /// the GPU. The first chunk has the last step's iteration count + 2; each further chunk
    /// ([`SPECULATIVE_ITERS`]) is submitted before the host waits on the previous chunk's
    /// `Control`, so the queue never runs dry. Each of those waits is where a raised
    /// `input.interrupt` stops the step (`None`; the last chunk submitted still runs).
    fn solve(
        &mut self,
        mut enc: wgpu::CommandEncoder,
        solve: Solve,
        body: &'static [Pass],
        input: &StepInput<'_>,
        z: StepSizes,
    ) -> GpuResult<Option<wgpu::CommandEncoder>> {
        let settings = input.solve;
        let which = usize::from(solve == Solve::Density);
        let total = settings.max_iters + 1;
        self.current = Pass::Iterate { solve, body };
        self.dispatch(&mut enc, Pipe::ControlInit, Work::Groups(1))?;
        let first = (self.last_iters[which] + 2)
            .max(settings.min_iters + 1)
            .min(total);
        self.encode_iters(&mut enc, body, first, z)?;
        let mut encoded = first;
        let mut pending = self.submit_ctrl(enc)?;
        let c = loop {
            if encoded >= total {
                break self.wait_ctrl(pending.0, pending.1)?;
            }
            let k = SPECULATIVE_ITERS.min(total - encoded);
            let mut next = encoder(&self.ctx, "sph.solve");
            self.encode_iters(&mut next, body, k, z)?;
            encoded += k;
            let b = self.submit_ctrl(next)?;
            let c = self.wait_ctrl(pending.0, pending.1)?;
            if c.converged != 0 {
                break c;
            }
            if input.interrupted() {
                return Ok(None);
            }
            pending = b;
        };
        self.last_iters[which] = match solve {
            Solve::Divergence => c.div_iters,
            Solve::Density => c.dens_iters,
        };
        self.last_encoded[which] = encoded;
        Ok(Some(encoder(&self.ctx, "sph.step")))
    }

    /// Records `k` iterations of a solve loop's `body`.
    fn encode_iters(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        body: &[Pass],
        k: u32,
        z: StepSizes,
    ) -> GpuResult<()> {
        for _ in 0..k {
            for &pass in body {
                self.record(enc, pass, z, true)?;
            }
        }
        Ok(())
    }

    /// Records one dispatch of `pipe` in its own compute pass labelled `sph.<stage>` (timed if
    /// profiling), and notes it in the trace under the pass being recorded.
    pub(super) fn dispatch(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        pipe: Pipe,
        w: Work,
    ) -> GpuResult<()> {
        self.dispatch_all(enc, &[(pipe, w)])
    }

    /// Records the dispatches `list` in order in one compute pass, labelled and timed as the
    /// first one's stage (wgpu orders the dispatches of a pass: each is its own usage scope), and
    /// notes each in the trace. For long chains of small dispatches, where a pass each would cost
    /// more host time than the GPU spends on them.
    pub(super) fn dispatch_all(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        list: &[(Pipe, Work)],
    ) -> GpuResult<()> {
        let max = self.pipes.max_groups_per_dim;
        let mut todo = list
            .iter()
            .copied()
            .filter(|(_, w)| !matches!(w, Work::Threads(0) | Work::Groups(0)))
            .peekable();
        let Some(&(first, _)) = todo.peek() else {
            return Ok(());
        };
        let head = self.pipes.get(first);
        let tw = match (&self.profile, self.timer.as_mut()) {
            (Some(_), Some(t)) => t.writes(head.row.stage),
            _ => None,
        };
        let args = self.bufs.get("args")?;
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(&head.label),
            timestamp_writes: tw,
        });
        for (pipe, w) in todo {
            let stage = self.pipes.get(pipe);
            let bg = &self.groups[pipe as usize]
                .as_ref()
                .ok_or_else(|| GpuError::Validation {
                    label: stage.label.clone(),
                    message: "no bind group".into(),
                })?[self.parity];
            pass.set_pipeline(&stage.pipeline);
            pass.set_bind_group(0, bg, &[]);
            match w {
                Work::Indirect(off) => pass.dispatch_workgroups_indirect(args, off),
                Work::Threads(t) => {
                    let (x, y) = dispatch_dims(t.div_ceil(stage.row.workgroup), max);
                    pass.dispatch_workgroups(x, y, 1);
                }
                Work::Groups(g) => {
                    let (x, y) = dispatch_dims(g, max);
                    pass.dispatch_workgroups(x, y, 1);
                }
            }
            self.trace.push((self.current, stage.row.stage));
        }
        Ok(())
    }

    /// The multi-level scan of the cell counts (`cell_range`) or of sink's keep flags (`sink`),
    /// labelled and timed as that stage.
    pub(super) fn scan(&mut self, enc: &mut wgpu::CommandEncoder, keep: bool) {
        let stage = if keep { Stage::Sink } else { Stage::CellRange };
        let tw = match (&self.profile, self.timer.as_mut()) {
            (Some(_), Some(t)) => t.writes(stage),
            _ => None,
        };
        let label = format!("sph.{stage}");
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(&label),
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
            self.trace.push((self.current, stage));
        }
    }

    /// Submits the step's last encoder (with the frame snapshot, when one was asked for), waits
    /// for its `Control` and turns it into the step's report.
    fn finish_step(
        &mut self,
        mut enc: wgpu::CommandEncoder,
        upper: u32,
        dropped: u32,
    ) -> GpuResult<BackendReport> {
        let cap = self.sizes.capacity;
        let snap = if self.want_frame {
            let k = self.snapshot_slot()?;
            self.encode_snapshot(&mut enc, k, upper)?;
            Some(k)
        } else {
            None
        };
        let (k, idx) = self.submit_ctrl(enc)?;
        let c = self.wait_ctrl(k, idx)?;
        self.drain()?;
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
            contacts: c.contacts,
            emitted: c.emitted,
            emit_blocked: c.emit_blocked + dropped,
            sunk: c.sunk,
            v_max,
            a_max: f32::from_bits(c.a_max_bits),
            meas_err: f64::from(c.meas_err),
            meas_max: f32::from_bits(c.meas_max_bits),
            kappa_max: f32::from_bits(c.kappa_max_bits),
            finite: c.nonfinite == 0 && v_max.is_finite(),
            interrupted: false,
        })
    }

    /// Waits for everything submitted, frees every readback slot still mapping (a speculative
    /// chunk's) and reports what went wrong meanwhile.
    fn drain(&mut self) -> GpuResult<()> {
        self.ctx.device.poll(wgpu::PollType::wait_indefinitely())?;
        for s in 0..self.ctrl_slots.len() {
            self.finish_slot(s)?;
        }
        self.ctx.check()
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
            Some(CONTROL_BYTES),
        );
        let idx = self.submit(enc)?;
        let (tx, rx) = mpsc::channel();
        self.ctrl_slots[k]
            .buf
            .map_async(wgpu::MapMode::Read, 0..CONTROL_BYTES, move |r| {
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
                for (stage, ms) in times {
                    *p.ms.entry(stage).or_insert(0.0) += ms;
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
                .get_mapped_range(0..CONTROL_BYTES)
                .map_err(|e| map_err(e.to_string()))?;
            bytemuck::pod_read_unaligned::<Control>(&view[..CONTROL_BYTES as usize])
        };
        slot.buf.unmap();
        Ok(c)
    }
}

/// The recipe's passes are recorded by [`GpuSolver::try_step`]; this names the ones that record
/// no dispatch of their own on the GPU (fused into a neighbour, or a buffer clear).
pub fn records_no_dispatch(pass: &Pass) -> bool {
    matches!(pass, Pass::WarmStart(_) | Pass::ResetWalls)
}

/// The passes of `recipe` as the GPU records them, with `encoded[solve]` iterations encoded per
/// solve loop (the trace's pass sequence; tests compare it with [`GpuSolver::last_dispatches`]).
pub fn recorded_passes(recipe: &Recipe, encoded: impl Fn(Solve) -> u32) -> Vec<Pass> {
    let mut out = Vec::new();
    for p in &recipe.passes {
        out.push(*p);
        if let Pass::Iterate { solve, body } = p {
            for _ in 0..encoded(*solve) {
                out.extend_from_slice(body);
            }
        }
    }
    out.retain(|p| !records_no_dispatch(p));
    out
}
