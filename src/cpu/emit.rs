//! Stage `emit`: accepts the planned nozzle candidates that are clear and fit the capacity, and
//! activates them. A candidate is clear when it lies inside the domain and outside obstacles (by
//! dp/2), and no fluid particle (nor an earlier accepted candidate) is within
//! [`EMIT_CLEARANCE`]·dp. Mirrors `shaders/emit.wgsl`. Reads the fluid set (the grid of this step; the
//! drift since is below a cell), candidates; writes the particle arrays and the active count.

use super::common::{Set, neighbors};
use super::integrate::inside_fluid_region;
use crate::particles::Particles;
use crate::physics::EMIT_CLEARANCE;
use crate::scene::Obstacle;
use crate::uniforms::SimUniforms;
use glam::Vec3;

/// Returns (accepted, rejected).
pub fn emit(
    u: &SimUniforms,
    start: &[u32],
    obstacles: &[Obstacle],
    candidates: &[(Vec3, Vec3)],
    p: &mut Particles,
) -> (u32, u32) {
    let g = u.grid();
    let n0 = p.n;
    let clear = EMIT_CLEARANCE * u.dp;
    let mut accepted = Vec::new();
    let mut rejected = 0u32;
    {
        let fluid = Set {
            pos: &p.pos[..n0],
            start,
        };
        for &(x, v) in candidates {
            let mut ok = inside_fluid_region(x, u.dmin(), u.dmax(), obstacles, 0.5 * u.dp);
            if ok {
                neighbors(&g, u.h, fluid, x, |_, _, r| ok &= r >= clear);
            }
            if ok {
                ok = accepted
                    .iter()
                    .all(|(y, _): &(Vec3, Vec3)| (x - *y).length() >= clear);
            }
            if ok && n0 + accepted.len() < p.capacity {
                accepted.push((x, v));
            } else {
                rejected += 1;
            }
        }
    }
    for (x, v) in &accepted {
        p.push(*x, *v);
    }
    (accepted.len() as u32, rejected)
}
