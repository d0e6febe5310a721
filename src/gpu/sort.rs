//! The multi-level in-place exclusive scan used by `cell_range` (counts → cell_start) and by
//! `sink` (keep flags → destinations). Levels: n, ⌈n/block⌉, … until one block (with the default
//! block of 8192, two levels cover 67M elements, three any u32 count). Per level `scan_blocks`,
//! then walking back down `scan_add`. Deterministic: no atomics, no inter-workgroup waiting.

use super::buffers::range;
use super::device::{GpuContext, dispatch_dims};
use super::error::GpuResult;
use super::layout::ScanParams;
use super::stages::{Pipe, Pipelines};

fn align_up(x: u64, a: u64) -> u64 {
    x.div_ceil(a) * a
}

/// Element counts of the scan levels of `n` elements with blocks of `block`.
pub fn scan_levels(n: u32, block: u32) -> Vec<u32> {
    let mut sizes = vec![n.max(1)];
    while let Some(&last) = sizes.last() {
        if last <= block || block < 2 {
            break;
        }
        sizes.push(last.div_ceil(block));
    }
    sizes
}

/// A planned scan of the first `n` u32 of one buffer, with its bind groups.
#[derive(Debug)]
pub struct ScanPlan {
    levels: Vec<(u32, wgpu::BindGroup)>,
    _aux: wgpu::Buffer,
    _uniforms: wgpu::Buffer,
}

impl ScanPlan {
    /// Plan a scan of the first `n` u32 of `data`.
    pub fn new(
        ctx: &GpuContext,
        pipes: &Pipelines,
        data: &wgpu::Buffer,
        n: u32,
    ) -> GpuResult<Self> {
        let limits = &ctx.report.limits;
        let s_align = u64::from(limits.min_storage_buffer_offset_alignment);
        let u_align = u64::from(limits.min_uniform_buffer_offset_alignment);
        let block = pipes.scan_block;
        let sizes = scan_levels(n, block);
        let mut seg_off = Vec::new();
        let mut seg_len = Vec::new();
        let mut total = 0u64;
        for &s in &sizes {
            let len = u64::from(s.div_ceil(block)) * 4;
            seg_off.push(total);
            seg_len.push(len);
            total = align_up(total + len, s_align);
        }
        let aux = ctx.create_buffer(
            "sph.scan.aux",
            total,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        )?;
        let psize = std::mem::size_of::<ScanParams>() as u64;
        let uslot = align_up(psize, u_align);
        let uniforms = ctx.create_buffer(
            "sph.scan.params",
            uslot * sizes.len() as u64,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        )?;
        let blocks = pipes.get(Pipe::ScanBlocks);
        let mut levels = Vec::new();
        for (l, &s) in sizes.iter().enumerate() {
            let p = ScanParams {
                n: s,
                ..Default::default()
            };
            ctx.queue
                .write_buffer(&uniforms, uslot * l as u64, bytemuck::bytes_of(&p));
            let (dbuf, doff, dlen) = if l == 0 {
                (data, 0, u64::from(s) * 4)
            } else {
                (&aux, seg_off[l - 1], seg_len[l - 1])
            };
            let label = format!("sph.cell_range.level{l}");
            let entries = [
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: range(&uniforms, uslot * l as u64, psize),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: range(dbuf, doff, dlen),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: range(&aux, seg_off[l], seg_len[l]),
                },
            ];
            let bg = ctx.scoped(&label, || {
                ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some(&label),
                    layout: &blocks.layout,
                    entries: &entries,
                })
            })?;
            levels.push((s, bg));
        }
        Ok(Self {
            levels,
            _aux: aux,
            _uniforms: uniforms,
        })
    }

    /// Dispatches this scan records.
    pub fn dispatches(&self) -> usize {
        2 * self.levels.len() - 1
    }

    /// Record the scan into an open pass.
    pub fn encode(&self, pipes: &Pipelines, pass: &mut wgpu::ComputePass<'_>) -> GpuResult<()> {
        let blocks = pipes.get(Pipe::ScanBlocks);
        let add = pipes.get(Pipe::ScanAdd);
        let groups = |n: u32| dispatch_dims(n.div_ceil(pipes.scan_block), pipes.max_groups_per_dim);
        for (n, bg) in &self.levels {
            let (x, y) = groups(*n);
            pass.set_pipeline(&blocks.pipeline);
            pass.set_bind_group(0, bg, &[]);
            pass.dispatch_workgroups(x, y, 1);
        }
        let top = self.levels.len() - 1;
        for (n, bg) in self.levels[..top].iter().rev() {
            let (x, y) = groups(*n);
            pass.set_pipeline(&add.pipeline);
            pass.set_bind_group(0, bg, &[]);
            pass.dispatch_workgroups(x, y, 1);
        }
        Ok(())
    }
}
