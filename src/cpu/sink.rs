//! Stage `sink`: flags the active particles inside an enabled sink box for removal; the caller
//! compacts the arrays (stable). Mirrors `shaders/sink.wgsl`. Reads `pos`, sinks; writes `remove`.

use crate::emit::SinkDef;
use crate::uniforms::SimUniforms;
use glam::Vec4;
use rayon::prelude::*;

/// `remove[i] = pos[i]` is inside any enabled sink.
pub fn sink(u: &SimUniforms, sinks: &[SinkDef], pos: &[Vec4], remove: &mut [bool]) {
    let n = u.n as usize;
    remove[..n]
        .par_iter_mut()
        .zip(&pos[..n])
        .for_each(|(r, p)| *r = sinks.iter().any(|s| s.contains(p.truncate())));
}
