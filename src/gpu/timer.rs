//! Per-pass GPU timing with pass timestamp writes. Owns a timestamp `QuerySet`, its resolve
//! buffer and the stage of every timed pass (the recipe's vocabulary names the buckets). Reads ticks back and converts them with
//! `queue.get_timestamp_period()` (ns per tick).

use super::device::GpuContext;
use super::error::{GpuError, GpuResult};
use crate::recipe::Stage;

/// Records begin/end timestamps of up to `capacity` compute passes per submit.
#[derive(Debug)]
pub struct PassTimer {
    query_set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    capacity: u32,
    names: Vec<Stage>,
}

impl PassTimer {
    /// `None` when the device lacks `TIMESTAMP_QUERY`.
    pub fn new(ctx: &GpuContext, capacity: u32) -> GpuResult<Option<Self>> {
        if !ctx.has_timestamps() {
            return Ok(None);
        }
        if capacity == 0 || capacity * 2 > wgpu::QUERY_SET_MAX_QUERIES {
            return Err(GpuError::Capacity(format!("{capacity} timed passes")));
        }
        let query_set = ctx.scoped("sph.timer", || {
            ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("sph.timer"),
                ty: wgpu::QueryType::Timestamp,
                count: capacity * 2,
            })
        })?;
        let resolve = ctx.create_buffer(
            "sph.timer.resolve",
            u64::from(capacity) * 2 * u64::from(wgpu::QUERY_SIZE),
            wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
        )?;
        Ok(Some(Self {
            query_set,
            resolve,
            capacity,
            names: Vec::new(),
        }))
    }

    /// Forget the passes recorded so far (call before encoding a new submit).
    pub fn reset(&mut self) {
        self.names.clear();
    }

    /// Timestamp writes for the next pass, a pass of `stage`; `None` once full.
    pub fn writes(&mut self, stage: Stage) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        let k = self.names.len() as u32;
        if k >= self.capacity {
            return None;
        }
        self.names.push(stage);
        Some(wgpu::ComputePassTimestampWrites {
            query_set: &self.query_set,
            beginning_of_pass_write_index: Some(2 * k),
            end_of_pass_write_index: Some(2 * k + 1),
        })
    }

    /// Resolve the recorded queries into the resolve buffer (end of the encoder).
    pub fn resolve(&self, enc: &mut wgpu::CommandEncoder) {
        let n = self.names.len() as u32;
        if n > 0 {
            enc.resolve_query_set(&self.query_set, 0..2 * n, &self.resolve, 0);
        }
    }

    /// (stage, milliseconds) for each recorded pass, after the submit finished.
    pub fn read(&self, ctx: &GpuContext) -> GpuResult<Vec<(Stage, f64)>> {
        let n = self.names.len() as u64;
        let ticks: Vec<u64> = ctx.read_buffer(&self.resolve, 0, 2 * n)?;
        let period = f64::from(ctx.queue.get_timestamp_period());
        Ok(self
            .names
            .iter()
            .enumerate()
            .map(|(k, name)| {
                let dt = ticks[2 * k + 1].wrapping_sub(ticks[2 * k]);
                (*name, dt as f64 * period * 1e-6)
            })
            .collect())
    }
}
