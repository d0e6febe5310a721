//! The GPU state: every buffer, sized once from the capacity (fluid plus emitter room), the
//! boundary count and the grid, looked up by the resource names of the stage table. The four
//! persistent arrays (`pos vel id warm`) are ping-pong pairs: `reorder` and `sink` gather into
//! the other half and the solver flips its parity, so nothing is copied back.

use std::collections::HashMap;
use std::num::NonZeroU64;

use super::device::GpuContext;
use super::error::{GpuError, GpuResult};
use crate::physics::COARSE_STENCIL;

/// Bind `len` bytes of a buffer from `offset`.
pub fn range(b: &wgpu::Buffer, offset: u64, len: u64) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer: b,
        offset,
        size: NonZeroU64::new(len),
    })
}

/// The persistent arrays that move with the particles (ping-pong pairs).
pub const PAIRS: [&str; 4] = ["pos", "vel", "id", "warm"];

/// Bytes per element, by resource name: the one table in `gpu::stages::RESOURCES`.
pub use super::stages::elem_bytes;

/// All buffers of one solver.
#[derive(Debug)]
pub struct Buffers {
    single: HashMap<&'static str, wgpu::Buffer>,
    pairs: HashMap<&'static str, [wgpu::Buffer; 2]>,
    /// Bytes allocated on the device.
    pub bytes: u64,
    /// Whether [`Buffers::grow_coarse`] has sized the coarse correction's buffers.
    coarse: bool,
}

/// Sizes the buffers are allocated for.
#[derive(Debug, Clone, Copy)]
pub struct Sizes {
    /// Particle capacity.
    pub capacity: u32,
    /// Boundary particles.
    pub boundary: u32,
    /// Grid cells.
    pub cells: u32,
    /// Most emitter candidates per step.
    pub candidates: u32,
    /// Obstacles.
    pub obstacles: u32,
    /// Sink boxes.
    pub sinks: u32,
    /// Uniform slot stride (bytes).
    pub uslot: u64,
}

const STORAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE
    .union(wgpu::BufferUsages::COPY_DST)
    .union(wgpu::BufferUsages::COPY_SRC);

impl Buffers {
    /// Allocate everything once.
    pub fn new(ctx: &GpuContext, s: Sizes) -> GpuResult<Self> {
        let cap = u64::from(s.capacity.max(1));
        let max_bind = ctx.report.limits.max_storage_buffer_binding_size;
        let mut b = Buffers {
            single: HashMap::new(),
            pairs: HashMap::new(),
            bytes: 0,
            coarse: false,
        };
        let make = |name: &'static str,
                    bytes: u64,
                    usage: wgpu::BufferUsages|
         -> GpuResult<wgpu::Buffer> {
            if usage.contains(wgpu::BufferUsages::STORAGE) && bytes > max_bind {
                return Err(GpuError::Capacity(format!(
                    "'sph.{name}' needs {bytes} bytes, over the adapter's storage binding limit {max_bind}"
                )));
            }
            ctx.create_buffer(&format!("sph.{name}"), bytes, usage)
        };
        for name in PAIRS {
            let bytes = cap * elem_bytes(name);
            let a = make(name, bytes, STORAGE)?;
            let c = make(name, bytes, STORAGE)?;
            b.bytes += 2 * bytes;
            b.pairs.insert(name, [a, c]);
        }
        let per_particle = [
            "cell", "slot", "tmp", "order", "s", "nbr", "amag", "accel", "normal", "flags",
            "cheb_x", "cheb_d", "surface",
        ];
        for name in per_particle {
            let bytes = cap * elem_bytes(name);
            b.bytes += bytes;
            let buf = make(name, bytes, STORAGE)?;
            b.single.insert(name, buf);
        }
        let nb = u64::from(s.boundary.max(1));
        let nc = u64::from(s.cells) + 1;
        let cand = u64::from(s.candidates.max(1));
        // (name, elements, usage); sinks and candidates are two vec4 each
        let singles: [(&'static str, u64, wgpu::BufferUsages); 19] = [
            ("cell_start", nc, STORAGE),
            ("bpos", nb, STORAGE),
            ("bstart", nc, STORAGE),
            ("bpr", nb, STORAGE),
            ("bapplied", nb, STORAGE),
            ("bcheb", nb, STORAGE),
            ("partials", cap.div_ceil(2048).max(1), STORAGE),
            ("ctrl", 1, STORAGE),
            ("args", 1, STORAGE.union(wgpu::BufferUsages::INDIRECT)),
            ("obstacles", u64::from(s.obstacles.max(1)), STORAGE),
            ("sinks", u64::from(s.sinks.max(1)) * 2, STORAGE),
            ("cand", cand * 2, STORAGE),
            ("cand_ok", cand, STORAGE),
            ("keep", cap + 1, STORAGE),
            // one element each until the coarse correction first runs ([`Buffers::grow_coarse`])
            ("cres", 1, STORAGE),
            ("cnode", 1, STORAGE),
            ("cmat", 1, STORAGE),
            ("cvec", 1, STORAGE),
            ("cwall", 1, STORAGE),
        ];
        for (name, elems, usage) in singles {
            let bytes = elems * elem_bytes(name);
            b.bytes += bytes;
            let buf = make(name, bytes, usage)?;
            b.single.insert(name, buf);
        }
        let ubytes = 4 * s.uslot;
        let ubuf = make(
            "u",
            ubytes,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        )?;
        b.single.insert("u", ubuf);
        let gbuf = make(
            "g",
            256,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        )?;
        b.single.insert("g", gbuf);
        Ok(b)
    }

    /// Sizes the buffers of the coarse correction for `cap` particles, `walls` boundary
    /// particles and `nodes` lattice nodes (the bind groups that hold the old ones must be made
    /// again).
    pub fn grow_coarse(
        &mut self,
        ctx: &GpuContext,
        cap: u64,
        walls: u64,
        nodes: u64,
    ) -> GpuResult<()> {
        let max_bind = ctx.report.limits.max_storage_buffer_binding_size;
        // (name, elements): cnode holds the weights and the 64-bit restricted residual, cmat the
        // 7³-point stencil of each node in 64-bit fixed point, cvec the solve's vectors and
        // scalars, cwall each wall particle's 3³ node weights
        let sizes = [
            ("cres", cap),
            ("cnode", 3 * nodes),
            ("cmat", 2 * COARSE_STENCIL as u64 * nodes),
            ("cvec", super::layout::coarse_vec_len(nodes, cap)),
            ("cwall", 27 * walls),
        ];
        for (name, elems) in sizes {
            let bytes = elems.max(1) * elem_bytes(name);
            if bytes > max_bind {
                return Err(GpuError::Capacity(format!(
                    "the coarse correction's 'sph.{name}' needs {bytes} bytes ({nodes} lattice nodes), over the adapter's storage binding limit {max_bind}"
                )));
            }
            let buf = ctx.create_buffer(&format!("sph.{name}"), bytes, STORAGE)?;
            if let Some(old) = self.single.insert(name, buf) {
                self.bytes -= old.size();
            }
            self.bytes += bytes;
        }
        self.coarse = true;
        Ok(())
    }

    /// Whether [`Buffers::grow_coarse`] has sized the coarse correction's buffers.
    pub fn has_coarse(&self) -> bool {
        self.coarse
    }

    /// A single buffer by name.
    pub fn get(&self, name: &str) -> GpuResult<&wgpu::Buffer> {
        self.single.get(name).ok_or_else(|| GpuError::Validation {
            label: format!("sph.{name}"),
            message: "no such buffer".into(),
        })
    }

    /// One half of a ping-pong pair.
    pub fn pair(&self, name: &str, parity: usize) -> GpuResult<&wgpu::Buffer> {
        self.pairs
            .get(name)
            .map(|p| &p[parity & 1])
            .ok_or_else(|| GpuError::Validation {
                label: format!("sph.{name}"),
                message: "no such buffer pair".into(),
            })
    }

    /// The resource a table binding names, for the state of parity `parity`.
    pub fn resolve(
        &self,
        name: &str,
        parity: usize,
        uslot: u64,
    ) -> GpuResult<wgpu::BindingResource<'_>> {
        let usize_ = std::mem::size_of::<crate::uniforms::SimUniforms>() as u64;
        let slot = match name {
            "u" => Some(0),
            "uk" => Some(1),
            "ud" => Some(2),
            "ukd" => Some(3),
            _ => None,
        };
        if let Some(k) = slot {
            return Ok(range(self.get("u")?, k * uslot, usize_));
        }
        if name == "g" {
            return Ok(range(
                self.get("g")?,
                0,
                std::mem::size_of::<super::layout::GpuParams>() as u64,
            ));
        }
        if let Some(base) = name.strip_suffix('~') {
            return Ok(self.pair(base, parity ^ 1)?.as_entire_binding());
        }
        if PAIRS.contains(&name) {
            return Ok(self.pair(name, parity)?.as_entire_binding());
        }
        Ok(self.get(name)?.as_entire_binding())
    }
}
