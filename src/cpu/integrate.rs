//! Stage `integrate`: semi-implicit Euler in two halves selected by the uniform flags.
//! KICK: vᵢ ← (vᵢ + dt (g + aᵢ)) / (1 + c dt) (aᵢ only when a non-pressure pass ran; c the settle
//! phase's damping, 0 after it). DRIFT: the optional speed clamp, the wall contact ([`contact`]:
//! the drift into a wall face or an obstacle is limited so that the particle stops
//! `physics::WALL_CONTACT_GAP` dp from it, and then keeps no velocity into it), xᵢ += dt uᵢ,
//! then the escape guard: a particle
//! outside the domain box, or inside an obstacle, is projected back onto the surface and its
//! outward velocity removed. Each contact and each correction is counted.
//! Mirrors `shaders/integrate.wgsl`. Reads `accel`, obstacles; writes `vel`, `pos`, `flags`
//! (bit 0: escape corrected, bit 1: speed clamped, bit 2: wall contact).

use crate::scene::Obstacle;
use crate::uniforms::{FLAG_ACCEL, FLAG_DRIFT, FLAG_KICK, SimUniforms};
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// Bit in `flags`: the escape guard fired.
pub const ESCAPED: u32 = 1;
/// Bit in `flags`: the speed clamp fired.
pub const CLAMPED: u32 = 2;
/// Bit in `flags`: the wall contact limited the velocity.
pub const CONTACT: u32 = 4;

/// The stage for `i < u.n`.
pub fn integrate(
    u: &SimUniforms,
    obstacles: &[Obstacle],
    accel: &[Vec4],
    vel: &mut [Vec4],
    pos: &mut [Vec4],
    flags: &mut [u32],
) {
    let n = u.n as usize;
    let dt = u.dt;
    let gr = u.gravity();
    let (lo, hi) = (u.dmin(), u.dmax());
    let wall = crate::physics::wall_contact(u);
    vel[..n]
        .par_iter_mut()
        .zip(pos[..n].par_iter_mut())
        .zip(flags[..n].par_iter_mut())
        .enumerate()
        .for_each(|(i, ((v4, x4), fl))| {
            let mut v = v4.truncate();
            let mut f = 0u32;
            if u.flags & FLAG_KICK != 0 {
                let a = if u.flags & FLAG_ACCEL != 0 {
                    gr + accel[i].truncate()
                } else {
                    gr
                };
                v = (v + a * dt) / (1.0 + u.damping * dt);
            }
            if u.flags & FLAG_DRIFT != 0 {
                if u.max_speed > 0.0 {
                    let s = v.length();
                    if s > u.max_speed {
                        v *= u.max_speed / s;
                        f |= CLAMPED;
                    }
                }
                let mut drift = v;
                if let Some(gr) = wall
                    && let Some(u) = contact(x4.truncate(), &mut v, dt, gr, (lo, hi), obstacles)
                {
                    drift = u;
                    f |= CONTACT;
                }
                let mut x = x4.truncate() + drift * dt;
                // the domain and the obstacles, alternately, until both hold (an obstacle may
                // touch or cross a wall)
                for _ in 0..GUARD_PASSES {
                    let mut moved = false;
                    for a in 0..3 {
                        if x[a] < lo[a] {
                            x[a] = lo[a];
                            v[a] = v[a].max(0.0);
                            moved = true;
                        } else if x[a] > hi[a] {
                            x[a] = hi[a];
                            v[a] = v[a].min(0.0);
                            moved = true;
                        }
                    }
                    for o in obstacles {
                        if let Some((y, nrm)) = push_out(o, x, lo, hi) {
                            x = y;
                            let vn = v.dot(nrm);
                            if vn < 0.0 {
                                v -= nrm * vn;
                            }
                            moved = true;
                        }
                    }
                    if !moved {
                        break;
                    }
                    f |= ESCAPED;
                }
                *x4 = x.extend(0.0);
            }
            *v4 = v.extend(0.0);
            *fl = f;
        });
}

/// The wall contact of a particle at `x` with velocity `v`, before a drift of `dt`. The drift
/// into each face of the domain `(lo, hi)` and each obstacle is limited so that the particle's
/// centre stops `gap` from it: uₙ ≥ −max(d − gap, 0)/dt (d the distance to the face, or the
/// obstacle's signed distance along its outward normal). A particle so limited arrives at the
/// gap and stays: its velocity keeps no normal part towards the face, an inelastic contact; the
/// tangential part is kept. A particle already inside an obstacle, or `reach` or farther from a
/// face, is left to the escape guard. Returns the drift velocity u when the contact acted (`v`
/// then holds the velocity after it).
pub fn contact(
    x: Vec3,
    v: &mut Vec3,
    dt: f32,
    (gap, reach): (f32, f32),
    (lo, hi): (Vec3, Vec3),
    obstacles: &[Obstacle],
) -> Option<Vec3> {
    let mut u = *v;
    let mut hit = false;
    for a in 0..3 {
        let low = -(x[a] - lo[a] - gap).max(0.0) / dt;
        let high = (hi[a] - x[a] - gap).max(0.0) / dt;
        if x[a] - lo[a] < reach && u[a] < low {
            u[a] = low;
            v[a] = 0.0;
            hit = true;
        } else if hi[a] - x[a] < reach && u[a] > high {
            u[a] = high;
            v[a] = 0.0;
            hit = true;
        }
    }
    for o in obstacles {
        let d = o.sdf(x);
        if !(0.0..reach).contains(&d) {
            continue;
        }
        let nrm = o.normal(x);
        let low = -(d - gap).max(0.0) / dt;
        let un = u.dot(nrm);
        if un < low {
            u += nrm * (low - un);
            *v -= nrm * v.dot(nrm).min(0.0);
            hit = true;
        }
    }
    hit.then_some(u)
}

/// Rounds of domain clamp + obstacle push-out the guard may take.
pub const GUARD_PASSES: usize = 4;

/// If `x` is inside obstacle `o`, the nearest point of its surface that lies in the domain
/// `[lo, hi]` and the outward normal there. Boxes move along the axis of the nearest face (exact
/// at edges, where a finite-difference normal is not), spheres radially.
pub fn push_out(o: &Obstacle, x: Vec3, lo: Vec3, hi: Vec3) -> Option<(Vec3, Vec3)> {
    match o {
        Obstacle::Box { min, max, .. } => {
            let (bmin, bmax) = (crate::scene::v3(min), crate::scene::v3(max));
            if !(x.cmpgt(bmin).all() && x.cmplt(bmax).all()) {
                return None;
            }
            let mut best: Option<(f32, Vec3, Vec3)> = None;
            for a in 0..3 {
                for (face, sign) in [(bmin[a], -1.0f32), (bmax[a], 1.0)] {
                    if face < lo[a] || face > hi[a] {
                        continue;
                    }
                    let d = (x[a] - face).abs();
                    if best.is_none_or(|b| d < b.0) {
                        let mut y = x;
                        y[a] = face;
                        let mut n = Vec3::ZERO;
                        n[a] = sign;
                        best = Some((d, y, n));
                    }
                }
            }
            best.map(|(_, y, n)| (y, n))
        }
        Obstacle::Sphere { center, radius, .. } => {
            let c = crate::scene::v3(center);
            let r = *radius as f32;
            let d = x - c;
            let l = d.length();
            if l >= r {
                return None;
            }
            let n = if l > 1e-12 { d / l } else { Vec3::Z };
            let y = c + n * r;
            if y.cmpge(lo).all() && y.cmple(hi).all() {
                return Some((y, n));
            }
            Some(sphere_within_walls(c, r, x, y, lo, hi).unwrap_or((y, n)))
        }
    }
}

/// A sphere (centre `c`, radius `r`) that crosses a wall: the radial surface point `y` of `x`
/// lies outside the domain. Returns the nearest surface point inside the domain: on the circle
/// where the sphere cuts the crossed wall planes (both planes at an edge), with the sphere's
/// outward normal there; `None` when the domain corner itself is inside the sphere.
fn sphere_within_walls(
    c: Vec3,
    r: f32,
    x: Vec3,
    y: Vec3,
    lo: Vec3,
    hi: Vec3,
) -> Option<(Vec3, Vec3)> {
    let mut wall: [Option<f32>; 3] = [None; 3];
    let mark = |wall: &mut [Option<f32>; 3], p: Vec3| {
        for a in 0..3 {
            if p[a] < lo[a] {
                wall[a] = Some(lo[a]);
            } else if p[a] > hi[a] {
                wall[a] = Some(hi[a]);
            }
        }
    };
    mark(&mut wall, y);
    for _ in 0..3 {
        // the sphere's section by the fixed planes: centre `cc`, radius √r2, in the free axes
        let (mut cc, mut q, mut r2) = (c, x, r * r);
        for a in 0..3 {
            if let Some(w) = wall[a] {
                r2 -= (w - c[a]) * (w - c[a]);
                cc[a] = w;
                q[a] = w;
            }
        }
        let first_free = (0..3).find(|&a| wall[a].is_none())?;
        if r2 <= 0.0 {
            return None;
        }
        let mut dir = q - cc;
        let dl = dir.length();
        if dl > 1e-12 {
            dir /= dl;
        } else {
            dir = Vec3::ZERO;
            dir[first_free] = 1.0;
        }
        let p = cc + dir * r2.sqrt();
        if p.cmpge(lo).all() && p.cmple(hi).all() {
            let nrm = (p - c) / r;
            return Some((p, nrm));
        }
        mark(&mut wall, p);
    }
    None
}

/// Projects a point out of the obstacles and into the domain (used for emitted particles too).
pub fn inside_fluid_region(
    x: Vec3,
    lo: Vec3,
    hi: Vec3,
    obstacles: &[Obstacle],
    margin: f32,
) -> bool {
    x.cmpge(lo + Vec3::splat(margin)).all()
        && x.cmple(hi - Vec3::splat(margin)).all()
        && obstacles.iter().all(|o| o.sdf(x) >= margin)
}
