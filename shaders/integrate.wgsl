// integrate.wgsl (stage `integrate`): semi-implicit Euler in two halves selected by u.flags.
// KICK: v = (v + dt (g + a)) / (1 + c dt) (a only with FLAG_ACCEL; c = u.damping, the settle
// phase's damping, 0 after it); for DFSPH the kick is fused with the density
// solve's warm start (kappa *= dens_warm, pr = kappa / rho, own index, as cpu/mod.rs does right
// after the kick).
// DRIFT: the optional speed clamp, the wall contact (within g.contact_reach of a wall face or an
// obstacle, the drift u into it limited so that the particle stops g.contact_gap from it),
// x += dt u, then the escape guard: outside the domain box or inside an obstacle, project back
// onto the surface and remove the outward velocity; each is counted (ctrl.escapes, ctrl.clamps,
// ctrl.contacts: integer atomics, exact).
// Reads: u, obstacles, accel. Writes: warm.x (kick), vel, pos (xyz; w kept), flags, s.z, ctrl.
// CPU twin: cpu::integrate.

const ESCAPED: u32 = 1u;
const CLAMPED: u32 = 2u;
const CONTACT: u32 = 4u;

const GUARD_PASSES: u32 = 4u;

struct PushOut {
    y: vec3<f32>,
    n: vec3<f32>,
    hit: bool,
}

// The wall contact (integrate.rs contact): limits the drift u so that after dt the centre stays
// gap from each face of [lo, hi] and each obstacle within reach, u_n >= -max(d - gap, 0) / dt,
// and removes a limited particle's velocity into the face (*v); hit when it acted.
struct Contact {
    u: vec3<f32>,
    hit: bool,
}

fn contact(x: vec3<f32>, v: ptr<function, vec3<f32>>, dt: f32, gap: f32, reach: f32, lo: vec3<f32>, hi: vec3<f32>) -> Contact {
    var c: Contact;
    c.u = *v;
    c.hit = false;
    var w = *v;
    for (var a = 0u; a < 3u; a++) {
        let low = -max(x[a] - lo[a] - gap, 0.0) / dt;
        let high = max(hi[a] - x[a] - gap, 0.0) / dt;
        if (x[a] - lo[a] < reach && c.u[a] < low) {
            c.u[a] = low;
            w[a] = 0.0;
            c.hit = true;
        } else if (hi[a] - x[a] < reach && c.u[a] > high) {
            c.u[a] = high;
            w[a] = 0.0;
            c.hit = true;
        }
    }
    for (var k = 0u; k < g.n_obstacles; k++) {
        let o = obstacles[k];
        let d = sdf(o, x);
        if (d < 0.0 || d >= reach) {
            continue;
        }
        let nrm = sdf_normal(o, x);
        let low = -max(d - gap, 0.0) / dt;
        let un = dot(c.u, nrm);
        if (un < low) {
            c.u += nrm * (low - un);
            w -= nrm * min(dot(w, nrm), 0.0);
            c.hit = true;
        }
    }
    *v = w;
    return c;
}

// If x is inside obstacle o: the nearest surface point inside the domain and the outward normal
// (integrate.rs push_out): boxes along the nearest face's axis, spheres radially.
fn push_out(o: Obstacle, x: vec3<f32>, lo: vec3<f32>, hi: vec3<f32>) -> PushOut {
    var r: PushOut;
    r.y = x;
    r.n = vec3<f32>(0.0, 0.0, 1.0);
    r.hit = false;
    if (o.kind == 0u) {
        let bmin = o.a.xyz;
        let bmax = o.b.xyz;
        if (!(all(x > bmin) && all(x < bmax))) {
            return r;
        }
        var best = 3.4e38;
        for (var a = 0u; a < 3u; a++) {
            for (var side = 0u; side < 2u; side++) {
                var face = bmin[a];
                var sgn = -1.0;
                if (side == 1u) {
                    face = bmax[a];
                    sgn = 1.0;
                }
                if (face < lo[a] || face > hi[a]) {
                    continue;
                }
                let d = abs(x[a] - face);
                if (d < best) {
                    best = d;
                    var y = x;
                    y[a] = face;
                    var n = vec3<f32>(0.0);
                    n[a] = sgn;
                    r.y = y;
                    r.n = n;
                    r.hit = true;
                }
            }
        }
        return r;
    }
    let c = o.a.xyz;
    let rad = o.a.w;
    let d = x - c;
    let l = length(d);
    if (l >= rad) {
        return r;
    }
    var n = vec3<f32>(0.0, 0.0, 1.0);
    if (l > 1e-12) {
        n = d / l;
    }
    r.y = c + n * rad;
    r.n = n;
    r.hit = true;
    if (any(r.y < lo) || any(r.y > hi)) {
        let w = sphere_within_walls(c, rad, x, r.y, lo, hi);
        if (w.hit) {
            r.y = w.y;
            r.n = w.n;
        }
    }
    return r;
}

// A sphere crossing a wall, its radial point y outside the domain: the nearest surface point
// inside the domain, on the circle where the sphere cuts the crossed wall planes
// (integrate.rs sphere_within_walls); hit = false when the domain corner is inside the sphere.
fn sphere_within_walls(c: vec3<f32>, rad: f32, x: vec3<f32>, y: vec3<f32>, lo: vec3<f32>, hi: vec3<f32>) -> PushOut {
    var r: PushOut;
    r.y = y;
    r.n = vec3<f32>(0.0, 0.0, 1.0);
    r.hit = false;
    var fixed = vec3<bool>(false, false, false);
    var wall = vec3<f32>(0.0);
    var p = y;
    for (var round = 0u; round < 4u; round++) {
        for (var a = 0u; a < 3u; a++) {
            if (p[a] < lo[a]) {
                fixed[a] = true;
                wall[a] = lo[a];
            } else if (p[a] > hi[a]) {
                fixed[a] = true;
                wall[a] = hi[a];
            }
        }
        if (round > 0u && all(p >= lo) && all(p <= hi)) {
            r.y = p;
            r.n = (p - c) / rad;
            r.hit = true;
            return r;
        }
        if (round == 3u) {
            break;
        }
        var cc = c;
        var q = x;
        var r2 = rad * rad;
        var first_free = 3u;
        for (var a = 0u; a < 3u; a++) {
            if (fixed[a]) {
                r2 -= (wall[a] - c[a]) * (wall[a] - c[a]);
                cc[a] = wall[a];
                q[a] = wall[a];
            } else if (first_free == 3u) {
                first_free = a;
            }
        }
        if (r2 <= 0.0 || first_free == 3u) {
            return r;
        }
        var dir = q - cc;
        let dl = length(dir);
        if (dl > 1e-12) {
            dir = dir / dl;
        } else {
            dir = vec3<f32>(0.0);
            dir[first_free] = 1.0;
        }
        p = cc + dir * sqrt(r2);
    }
    return r;
}

particle!(main) {
    let v4 = vel[i];
    var v = v4.xyz;
    var f = 0u;
    let dt = u.dt;
    if ((u.flags & FLAG_KICK) != 0u) {
        var a = vec3<f32>(u.g_x, u.g_y, u.g_z);
        if ((u.flags & FLAG_ACCEL) != 0u) {
            a = a + accel[i].xyz;
        }
        v = (v + a * dt) / (1.0 + u.damping * dt);
        if (u.method == 0u && (u.flags & FLAG_DRIFT) == 0u) {
            var w = warm[i];
            w.x = w.x * g.dens_warm;
            warm[i] = w;
            var si = s[i];
            si.z = w.x / si.x;
            s[i] = si;
        }
    }
    if ((u.flags & FLAG_DRIFT) != 0u) {
        if (u.max_speed > 0.0) {
            let sp = length(v);
            if (sp > u.max_speed) {
                v *= u.max_speed / sp;
                f |= CLAMPED;
            }
        }
        let p4 = pos[i];
        let lo = vec3<f32>(u.dmin_x, u.dmin_y, u.dmin_z);
        let hi = vec3<f32>(u.dmax_x, u.dmax_y, u.dmax_z);
        var drift = v;
        if (g.contact_gap >= 0.0) {
            let c = contact(p4.xyz, &v, dt, g.contact_gap, g.contact_reach, lo, hi);
            if (c.hit) {
                drift = c.u;
                f |= CONTACT;
            }
        }
        var x = p4.xyz + drift * dt;
        // the domain and the obstacles, alternately, until both hold (integrate.rs GUARD_PASSES)
        for (var round = 0u; round < GUARD_PASSES; round++) {
            var moved = false;
            for (var ax = 0u; ax < 3u; ax++) {
                if (x[ax] < lo[ax]) {
                    x[ax] = lo[ax];
                    v[ax] = max(v[ax], 0.0);
                    moved = true;
                } else if (x[ax] > hi[ax]) {
                    x[ax] = hi[ax];
                    v[ax] = min(v[ax], 0.0);
                    moved = true;
                }
            }
            for (var k = 0u; k < g.n_obstacles; k++) {
                let po = push_out(obstacles[k], x, lo, hi);
                if (po.hit) {
                    x = po.y;
                    let vn = dot(v, po.n);
                    if (vn < 0.0) {
                        v -= po.n * vn;
                    }
                    moved = true;
                }
            }
            if (!moved) {
                break;
            }
            f |= ESCAPED;
        }
        pos[i] = vec4<f32>(x, p4.w);
        if ((f & ESCAPED) != 0u) {
            atomicAdd(&ctrl[CTRL_ESCAPES], 1u);
        }
        if ((f & CLAMPED) != 0u) {
            atomicAdd(&ctrl[CTRL_CLAMPS], 1u);
        }
        if ((f & CONTACT) != 0u) {
            atomicAdd(&ctrl[CTRL_CONTACTS], 1u);
        }
    }
    vel[i] = vec4<f32>(v, v4.w);
    flags[i] = f;
}
