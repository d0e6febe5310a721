// coarse.wgsl (stage `coarse`): the coarse-grid correction of the two-level DFSPH solve
// (dfsph_linear_solver = twolevel). CPU twin: cpu::coarse, which documents the method: the same
// lattice (g.c_*, physics::Lattice), field, Galerkin operator M = P^T D G P and
// Jacobi-preconditioned BiCGSTAB. What differs on the GPU: M is assembled afresh for every
// correction (the CPU keeps it while the particles barely move), from per-particle outer
// products added with 64-bit fixed-point atomics (WGSL has neither f64 nor float atomics), and
// the coarse system is solved in f32 by one workgroup.
// Entries, in recording order (gpu::record, Pass::Coarse):
//   residual_density | residual_divergence: cres = (r / rho0 | r dt / rho0, interior);
//   field_kappa | field_kappa_v: the complementarity with kappa, cres = (res, inside); node
//     weights and the restricted residual into cnode;
//   assemble: M into cmat;
//   solve: BiCGSTAB on the active nodes, the best iterate (0 if its relative residual is above
//     g.c_accept) into cvec[BEST];
//   prolong_kappa | prolong_kappa_v: kappa += rho P x, projected at 0; s.z = the change / rho.
// Reads: u, g, pos, cell_start, bpos, bstart, vel, s, nbr, warm. Writes: cres, cnode, cmat,
// cvec, warm, s.z.

const CR: i32 = 3;             // a node couples to the 7 x 7 x 7 around it (physics::COARSE_REACH)
const CW: i32 = 7;
const CST: u32 = 343u;         // stencil entries per node (physics::COARSE_STENCIL)
const CCENTRE: u32 = 171u;     // the diagonal
const TWO32: f32 = 4294967296.0;
const WEIGHT_ONE: f32 = 1048576.0;     // node weights in units of 2^-20
const B_UNIT: f32 = 9.094947e-13;      // the restricted residual in units of 2^-40

// cvec: vectors of n_nodes() f32 each
const BEST: u32 = 0u;
const VX: u32 = 1u;
const VR: u32 = 2u;
const VR0: u32 = 3u;
const VP: u32 = 4u;
const VV: u32 = 5u;
const VS: u32 = 6u;
const VT: u32 = 7u;
const VPH: u32 = 8u;
const VSH: u32 = 9u;
const VDINV: u32 = 10u;

fn n_nodes() -> u32 {
    return g.c_nx * g.c_ny * g.c_nz;
}

fn lat_dims() -> vec3<i32> {
    return vec3<i32>(i32(g.c_nx), i32(g.c_ny), i32(g.c_nz));
}

fn in_lattice(c: vec3<i32>) -> bool {
    return all(c >= vec3<i32>(0)) && all(c < lat_dims());
}

fn node_of(c: vec3<i32>) -> u32 {
    return u32(c.x + i32(g.c_nx) * (c.y + i32(g.c_ny) * c.z));
}

fn lat_floor(x: vec3<f32>) -> vec3<i32> {
    return vec3<i32>(floor((x - grid_origin(u)) / g.c_spacing));
}

fn corner(c: u32) -> vec3<i32> {
    return vec3<i32>(i32(c & 1u), i32((c >> 1u) & 1u), i32((c >> 2u) & 1u));
}

// Entry a of a w x w x w block (x fastest).
fn unflatten(a: u32, w: u32) -> vec3<i32> {
    return vec3<i32>(i32(a % w), i32((a / w) % w), i32(a / (w * w)));
}

// The trilinear weight of corner c for the fraction f (cpu::coarse hat).
fn hat_w(f: vec3<f32>, c: u32) -> f32 {
    let wx = select(1.0 - f.x, f.x, (c & 1u) != 0u);
    let wy = select(1.0 - f.y, f.y, (c & 2u) != 0u);
    let wz = select(1.0 - f.z, f.z, (c & 4u) != 0u);
    return wx * wy * wz;
}

// The lattice coordinates of x: (floor, fraction).
fn lat_pos(x: vec3<f32>) -> vec3<f32> {
    return (x - grid_origin(u)) / g.c_spacing;
}

// v / unit as a two's-complement 64-bit fixed-point number (lo, hi); |v / unit| < 2^62.
fn split64(v: f32, unit: f32) -> vec2<u32> {
    let q = v / unit;
    let hi = floor(q / TWO32);
    let lo = q - hi * TWO32;
    return vec2<u32>(u32(lo), bitcast<u32>(i32(hi)));
}

fn join64(lo: u32, hi: u32, unit: f32) -> f32 {
    return (f32(bitcast<i32>(hi)) * TWO32 + f32(lo)) * unit;
}

fn add_m(e: u32, v: f32) {
    let p = split64(v, g.c_unit_m);
    let old = atomicAdd(&cmat[2u * e], p.x);
    let carry = select(0u, 1u, old + p.x < old);
    atomicAdd(&cmat[2u * e + 1u], p.y + carry);
}

fn add_b(node: u32, v: f32) {
    let p = split64(v, B_UNIT);
    let e = n_nodes() + 2u * node;
    let old = atomicAdd(&cnode[e], p.x);
    let carry = select(0u, 1u, old + p.x < old);
    atomicAdd(&cnode[e + 1u], p.y + carry);
}

// ---- residual: the running solve's residual per particle (cpu::Coarse::residual) ----

// (drho/dt, interior) of particle i.
fn divergence_of(i: u32) -> vec2<f32> {
    let x = pos[i].xyz;
    let vi = vel[i].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let m = u.mass;
    var drho = 0.0;
    neighbors!(fluid) {
        drho += m * dot(vi - vel[j].xyz, cubic_grad(u, g, d, sqrt(r2)));
    }
    var walls = 0u;
    neighbors!(boundary) {
        drho += q.w * dot(vi, cubic_grad(u, g, d, sqrt(r2)));
        walls += 1u;
    }
    return vec2<f32>(drho, select(0.0, 1.0, nbr[i] + walls >= g.min_div_nbr));
}

particle!(residual_density) {
    let dv = divergence_of(i);
    let r = s[i].x + u.dt * dv.x - u.rho0;
    cres[i] = vec2<f32>(r / u.rho0, dv.y);
}

particle!(residual_divergence) {
    let dv = divergence_of(i);
    cres[i] = vec2<f32>(select(0.0, dv.x * u.dt / u.rho0, dv.y > 0.5), dv.y);
}

// ---- field: the particles of the coarse field, node weights, the restricted residual ----

fn field(i: u32, kappa: f32) {
    let c = cres[i];
    let live = kappa > 0.0 || c.x > 0.0;
    let inside = c.y > 0.5 && live;
    let res = select(0.0, c.x, live);
    cres[i] = vec2<f32>(res, select(0.0, 1.0, inside));
    if (!inside) {
        return;
    }
    let sp = lat_pos(pos[i].xyz);
    let b = vec3<i32>(floor(sp));
    let f = sp - floor(sp);
    for (var k = 0u; k < 8u; k++) {
        let q = b + corner(k);
        if (!in_lattice(q)) {
            continue;
        }
        let w = hat_w(f, k);
        atomicAdd(&cnode[node_of(q)], u32(w * WEIGHT_ONE + 0.5));
        if (res != 0.0) {
            add_b(node_of(q), w * res);
        }
    }
}

particle!(field_kappa) {
    field(i, warm[i].x);
}

particle!(field_kappa_v) {
    field(i, warm[i].y);
}

// ---- assemble: M = P^T D G P, one particle's outer product at a time (cpu::Coarse::build) ----

// Adds a row of the lattice block at `lo` (4 x 4 x 4): the hat weights of x times v.
fn add_hat(x: vec3<f32>, v: vec3<f32>, lo: vec3<i32>, gr: ptr<function, array<vec3<f32>, 64>>,
           dr: ptr<function, array<vec3<f32>, 64>>) {
    let sp = lat_pos(x);
    let b = vec3<i32>(floor(sp));
    let f = sp - floor(sp);
    for (var k = 0u; k < 8u; k++) {
        let l = b + corner(k) - lo;
        let a = u32(l.x + 4 * (l.y + 4 * l.z));
        let w = hat_w(f, k);
        (*gr)[a] -= v * w;
        (*dr)[a] += v * w;
    }
}

// The wall particle b's pressure, extrapolated from the coarse field (wall_pressure's rule,
// linearised), times gk, subtracted from gr.
fn add_wall(b: u32, gk: vec3<f32>, lo: vec3<i32>, gr: ptr<function, array<vec3<f32>, 64>>) {
    let x = bpos[b].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let wlo = lat_floor(x - vec3<f32>(u.h));
    var cw: array<f32, 27>;
    var sw = 0.0;
    neighbors!(fluid) {
        let w = cubic_w(g, sqrt(r2));
        sw += w;
        if (cres[j].y > 0.5) {
            let rho = s[j].x;
            let wf = w * rho * rho * g.inv_rho0 * g.inv_rho0;
            let sp = lat_pos(pos[j].xyz);
            let hb = vec3<i32>(floor(sp));
            let f = sp - floor(sp);
            for (var k = 0u; k < 8u; k++) {
                let l = hb + corner(k) - wlo;
                cw[u32(l.x + 3 * (l.y + 3 * l.z))] += wf * hat_w(f, k);
            }
        }
    }
    if (sw <= 0.0) {
        return;
    }
    for (var l = 0u; l < 27u; l++) {
        if (cw[l] != 0.0) {
            let t = wlo + unflatten(l, 3u) - lo;
            (*gr)[u32(t.x + 4 * (t.y + 4 * t.z))] -= gk * (cw[l] / sw);
        }
    }
}

particle!(assemble) {
    let x = pos[i].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let m = u.mass;
    let lo = lat_floor(x - vec3<f32>(2.0 * u.h));
    var gr: array<vec3<f32>, 64>;
    var dr: array<vec3<f32>, 64>;
    var own = vec3<f32>(0.0);
    neighbors!(fluid) {
        let gm = cubic_grad(u, g, d, sqrt(r2)) * m;
        own += gm;
        if (j != i && cres[j].y > 0.5) {
            add_hat(pos[j].xyz, gm, lo, &gr, &dr);
        }
    }
    neighbors!(boundary) {
        let gk = cubic_grad(u, g, d, sqrt(r2)) * q.w;
        own += gk;
        add_wall(k, gk, lo, &gr);
    }
    if (cres[i].y > 0.5) {
        add_hat(x, own, lo, &gr, &dr);
    }
    for (var a = 0u; a < 64u; a++) {
        let da = dr[a];
        if (all(da == vec3<f32>(0.0))) {
            continue;
        }
        let ua = unflatten(a, 4u);
        let na = lo + ua;
        if (!in_lattice(na)) {
            continue;
        }
        let row = node_of(na) * CST;
        for (var b = 0u; b < 64u; b++) {
            let gb = gr[b];
            if (all(gb == vec3<f32>(0.0))) {
                continue;
            }
            let o = unflatten(b, 4u) - ua + vec3<i32>(CR);
            add_m(row + u32(o.x + CW * (o.y + CW * o.z)), dot(da, gb));
        }
    }
}

// ---- solve: BiCGSTAB on the active nodes, by one workgroup (cpu::Coarse::solve) ----

const SW: u32 = 256u;   // the workgroup of `solve` (its row in gpu::stages)
var<workgroup> red: array<f32, 256>;

// The sum of v over the workgroup, the same value in every thread.
fn wsum(lid: u32, v: f32) -> f32 {
    red[lid] = v;
    workgroupBarrier();
    for (var w = SW / 2u; w > 0u; w = w / 2u) {
        if (lid < w) {
            red[lid] += red[lid + w];
        }
        workgroupBarrier();
    }
    let total = workgroupUniformLoad(&red[0]);
    workgroupBarrier();
    return total;
}

fn at(v: u32, q: u32) -> u32 {
    return v * n_nodes() + q;
}

// Entry st of row q, once `solve` has converted the row to f32 in place (its low word).
fn m_entry(q: u32, st: u32) -> f32 {
    return bitcast<f32>(atomicLoad(&cmat[2u * (q * CST + st)]));
}

// Converts row q from the assembly's fixed point to f32, in its low words.
fn convert_row(q: u32) {
    for (var st = 0u; st < CST; st++) {
        let e = 2u * (q * CST + st);
        let v = join64(atomicLoad(&cmat[e]), atomicLoad(&cmat[e + 1u]), g.c_unit_m);
        atomicStore(&cmat[e], bitcast<u32>(v));
    }
}

// dst = M src on the active nodes (0 elsewhere).
fn apply(lid: u32, src: u32, dst: u32) {
    let nn = n_nodes();
    for (var q = lid; q < nn; q += SW) {
        var acc = 0.0;
        if (cvec[at(VDINV, q)] != 0.0) {
            let cq = unflatten_node(q);
            for (var st = 0u; st < CST; st++) {
                let nq = cq + unflatten(st, u32(CW)) - vec3<i32>(CR);
                if (in_lattice(nq)) {
                    let x = cvec[at(src, node_of(nq))];
                    if (x != 0.0) {
                        acc += m_entry(q, st) * x;
                    }
                }
            }
        }
        cvec[at(dst, q)] = acc;
    }
    storageBarrier();
}

fn unflatten_node(q: u32) -> vec3<i32> {
    return vec3<i32>(i32(q % g.c_nx), i32((q / g.c_nx) % g.c_ny), i32(q / (g.c_nx * g.c_ny)));
}

// Σ a_q b_q over the active nodes (the inactive entries are 0).
fn dot_nodes(lid: u32, a: u32, b: u32) -> f32 {
    var acc = 0.0;
    for (var q = lid; q < n_nodes(); q += SW) {
        acc += cvec[at(a, q)] * cvec[at(b, q)];
    }
    return wsum(lid, acc);
}

@compute @workgroup_size(256)
fn solve(@builtin(local_invocation_index) lid: u32) {
    let nn = n_nodes();
    let bscale = -u.rho0 / (u.dt * u.dt);
    for (var q = lid; q < nn; q += SW) {
        convert_row(q);
        let w = f32(atomicLoad(&cnode[q])) / WEIGHT_ONE;
        let d = m_entry(q, CCENTRE);
        let live = w >= g.c_min_weight && d != 0.0;
        let e = n_nodes() + 2u * q;
        let b = select(0.0, join64(atomicLoad(&cnode[e]), atomicLoad(&cnode[e + 1u]), B_UNIT) * bscale, live);
        cvec[at(VDINV, q)] = select(0.0, 1.0 / d, live);
        cvec[at(VR, q)] = b;
        cvec[at(VR0, q)] = b;
        for (var v = 0u; v < 10u; v++) {
            if (v != VR && v != VR0) {
                cvec[at(v, q)] = 0.0;
            }
        }
    }
    storageBarrier();
    let bnorm = sqrt(dot_nodes(lid, VR, VR));
    if (bnorm == 0.0) {
        return;
    }
    var best = 1.0;
    var rho = 1.0;
    var alpha = 1.0;
    var omega = 1.0;
    for (var it = 0u; it < g.c_max_iters; it++) {
        let rho1 = dot_nodes(lid, VR0, VR);
        if (rho1 == 0.0) {
            break;
        }
        let beta = (rho1 / rho) * (alpha / omega);
        rho = rho1;
        for (var q = lid; q < nn; q += SW) {
            let p = cvec[at(VR, q)] + beta * (cvec[at(VP, q)] - omega * cvec[at(VV, q)]);
            cvec[at(VP, q)] = p;
            cvec[at(VPH, q)] = cvec[at(VDINV, q)] * p;
        }
        storageBarrier();
        apply(lid, VPH, VV);
        let r0v = dot_nodes(lid, VR0, VV);
        if (r0v == 0.0) {
            break;
        }
        alpha = rho / r0v;
        for (var q = lid; q < nn; q += SW) {
            let sv = cvec[at(VR, q)] - alpha * cvec[at(VV, q)];
            cvec[at(VS, q)] = sv;
            cvec[at(VSH, q)] = cvec[at(VDINV, q)] * sv;
        }
        storageBarrier();
        apply(lid, VSH, VT);
        let tt = dot_nodes(lid, VT, VT);
        let ts = dot_nodes(lid, VT, VS);
        omega = select(0.0, ts / tt, tt > 0.0);
        for (var q = lid; q < nn; q += SW) {
            cvec[at(VX, q)] += alpha * cvec[at(VPH, q)] + omega * cvec[at(VSH, q)];
            cvec[at(VR, q)] = cvec[at(VS, q)] - omega * cvec[at(VT, q)];
        }
        storageBarrier();
        let rel = sqrt(dot_nodes(lid, VR, VR)) / bnorm;
        if (rel < best) {
            best = rel;
            for (var q = lid; q < nn; q += SW) {
                cvec[at(BEST, q)] = cvec[at(VX, q)];
            }
        }
        // rel != rel: NaN
        if (rel != rel || rel <= g.c_tol || omega == 0.0) {
            break;
        }
    }
    if (best > g.c_accept) {
        // no usable correction: the Jacobi iterations go on alone
        for (var q = lid; q < nn; q += SW) {
            cvec[at(BEST, q)] = 0.0;
        }
    }
}

// ---- prolong: the correction on the particles of the field ----

// The new kappa of particle i (writes s.z, the change over rho).
fn prolong(i: u32, kappa: f32) -> f32 {
    var si = s[i];
    si.z = 0.0;
    var out = kappa;
    if (cres[i].y > 0.5) {
        let sp = lat_pos(pos[i].xyz);
        let b = vec3<i32>(floor(sp));
        let f = sp - floor(sp);
        var y = 0.0;
        for (var k = 0u; k < 8u; k++) {
            let q = b + corner(k);
            if (in_lattice(q)) {
                y += hat_w(f, k) * cvec[at(BEST, node_of(q))];
            }
        }
        out = max(kappa + y * si.x, 0.0);
        si.z = (out - kappa) / si.x;
    }
    s[i] = si;
    return out;
}

particle!(prolong_kappa) {
    let w = warm[i];
    warm[i] = vec2<f32>(prolong(i, w.x), w.y);
}

particle!(prolong_kappa_v) {
    let w = warm[i];
    warm[i] = vec2<f32>(w.x, prolong(i, w.y));
}
