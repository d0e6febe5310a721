// coarse.wgsl (stage `coarse`): the coarse-grid correction of the two-level DFSPH solve
// (dfsph_linear_solver = twolevel). CPU twin: cpu::coarse, which documents the method: the same
// lattice (g.c_*, physics::Lattice), field, Galerkin operator M = P^T D G P and
// Jacobi-preconditioned BiCGSTAB. What differs on the GPU: M is assembled afresh for every
// correction (the CPU keeps it while the particles barely move), summed per lattice cell and
// added with 64-bit fixed-point atomics (WGSL has neither f64 nor float atomics), and the
// coarse system is solved in f32, with every step of an iteration a dispatch over all nodes.
// Entries, in recording order (gpu::record, Pass::Coarse):
//   residual_density | residual_divergence: cres = (r / rho0 | r dt / rho0, interior);
//   field_kappa | field_kappa_v: the complementarity with kappa, cres = (res, inside); node
//     weights and the restricted residual into cnode;
//   wall_field: each wall particle's weights of the coarse field into cwall;
//   assemble: M into cmat, one workgroup per lattice cell;
//   prepare: M in f32, the preconditioner and the right-hand side, per node;
//   bicg_start, then physics::COARSE_GPU_ITERS times bicg_p, bicg_v, bicg_alpha, bicg_s, bicg_t,
//     bicg_omega, bicg_x, bicg_check (in one compute pass), then bicg_finish: BiCGSTAB on the
//     active nodes, the best iterate (0 if its relative residual is above g.c_accept) into
//     cvec[BEST];
//   prolong_kappa | prolong_kappa_v: kappa += rho P x, projected at 0; s.z = the change / rho;
//   then, after the wall_pressure and pressure_accel that apply it (Pass::CoarseStep):
//   step_density | step_divergence, step_sums, step_length, step_kappa | step_kappa_v: the
//   step length.
// Reads: u, g, pos, cell_start, bpos, bstart, vel, s, nbr, warm. Writes: cres, cnode, cwall,
// cmat, cvec, args[9..12], warm, s.z.

const CR: i32 = 3;             // a node couples to the 7 x 7 x 7 around it (physics::COARSE_REACH)
const CW: i32 = 7;
const CST: u32 = 343u;         // stencil entries per node (physics::COARSE_STENCIL)
const CCENTRE: u32 = 171u;     // the diagonal
const TWO32: f32 = 4294967296.0;
const WEIGHT_ONE: f32 = 1048576.0;     // node weights in units of 2^-20
const B_UNIT: f32 = 9.094947e-13;      // the restricted residual in units of 2^-40

// cvec: vectors of n_nodes() f32 each, then the solve's scalars and partial sums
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

// cmat: entry st of node q's row, stencil-major so that the solve's threads (one per node) read
// consecutive words: its low word at m_lo(q, st), its high word n_nodes() words after it.
fn m_lo(q: u32, st: u32) -> u32 {
    return 2u * st * n_nodes() + q;
}

fn add_m(q: u32, st: u32, v: f32) {
    let p = split64(v, g.c_unit_m);
    let e = m_lo(q, st);
    let old = atomicAdd(&cmat[e], p.x);
    let carry = select(0u, 1u, old + p.x < old);
    atomicAdd(&cmat[e + n_nodes()], p.y + carry);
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

// ---- assemble: M = P^T D G P (cpu::Coarse::build), one workgroup per lattice cell ----
// The lattice and the grid share their origin and the spacing is two cells
// (physics::COARSE_SPACING_H supports, a cell being one), so the particles of lattice cell L
// are those of grid cells 2L + {0, 1}^3, and every one of them touches only the 4 x 4 x 4 node
// block from L - 1. AB particles at a time, AT threads each share a particle's neighbours and
// add their parts of its rows over the block into workgroup memory: d, its divergence of the hat
// functions, and wl, the walls' part of their pressure gradient g = -(d + wl). The rows are
// 32-bit fixed point there (g.c_unit_r, integer atomics: WGSL has no float atomics), so no
// thread keeps a row of its own. Thread t then sums the entries (a, b) = (t / 64 + 2 k, t % 64),
// k < AE, over the AB particles, and after the last batch the cell adds each nonzero entry of
// its block once (64-bit atomics into cmat).

const AW: u32 = 128u;  // the workgroup of `assemble` (its row in gpu::stages)
const AB: u32 = 8u;    // particles whose rows are built at once
const AT: u32 = 16u;   // threads per particle: AW / AB
const AE: u32 = 32u;   // block entries per thread: 64 * 64 / AW
var<workgroup> rows_d: array<atomic<i32>, 1536>;  // [slot][axis][node]: (p * 3 + axis) * 64 + a
var<workgroup> rows_w: array<atomic<i32>, 1536>;
var<workgroup> owns: array<vec3<f32>, 128>;       // each thread's part of its particle's Σ ∇W
var<workgroup> span: array<u32, 9>;       // the cell's 4 runs of particles: first[4], len[4], total

// Node a of the block at lo (4 x 4 x 4, x fastest) for lattice coordinates l; a coordinate a
// rounding off the block (a particle on a cell face) goes to the nearest block node, where its
// hat weight is ~0.
fn block_entry(l: vec3<i32>) -> u32 {
    let c = clamp(l, vec3<i32>(0), vec3<i32>(3));
    return u32(c.x + 4 * (c.y + 4 * c.z));
}

fn row_units(v: f32) -> i32 {
    return i32(round(v / g.c_unit_r));
}

// Adds v to entry a of slot p's row d.
fn add_d(p: u32, a: u32, v: vec3<f32>) {
    let o = p * 192u + a;
    atomicAdd(&rows_d[o], row_units(v.x));
    atomicAdd(&rows_d[o + 64u], row_units(v.y));
    atomicAdd(&rows_d[o + 128u], row_units(v.z));
}

fn add_w(p: u32, a: u32, v: vec3<f32>) {
    let o = p * 192u + a;
    atomicAdd(&rows_w[o], row_units(v.x));
    atomicAdd(&rows_w[o + 64u], row_units(v.y));
    atomicAdd(&rows_w[o + 128u], row_units(v.z));
}

// Adds the hat weights of x times v to slot p's row d (block at lo).
fn add_hat(p: u32, x: vec3<f32>, v: vec3<f32>, lo: vec3<i32>) {
    let sp = lat_pos(x);
    let b = vec3<i32>(floor(sp));
    let f = sp - floor(sp);
    for (var k = 0u; k < 8u; k++) {
        add_d(p, block_entry(b + corner(k) - lo), v * hat_w(f, k));
    }
}

// ---- wall_field: each wall particle's weights of the coarse field, once per correction ----

// Wall particle b's pressure, extrapolated from the coarse field (wall_pressure's rule,
// linearised), is Σ_l cwall[27 b + l] y_{wlo + l} over the 3 x 3 x 3 nodes from
// wlo = lat_floor(x_b - h): the Shepard weights of its field neighbours times their hat weights.
// Stored once per wall particle, so the assembly reads 27 numbers per wall neighbour instead of
// running the wall particle's neighbour loop again for every fluid particle beside it.
@compute @workgroup_size(256)
fn wall_field(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let b = thread_index(gid, nwg);
    if (b >= u.n_boundary) {
        return;
    }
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
            let l = clamp(vec3<i32>(floor(sp)) - wlo, vec3<i32>(0), vec3<i32>(1));
            let f = sp - floor(sp);
            for (var k = 0u; k < 8u; k++) {
                let e = l + corner(k);
                cw[u32(e.x + 3 * (e.y + 3 * e.z))] += wf * hat_w(f, k);
            }
        }
    }
    let inv = select(0.0, 1.0 / sw, sw > 0.0);
    for (var l = 0u; l < 27u; l++) {
        cwall[27u * b + l] = cw[l] * inv;
    }
}

// Adds wall particle b's pressure (cwall) times gk to slot p's row wl (block at lo).
fn add_wall(p: u32, b: u32, gk: vec3<f32>, lo: vec3<i32>) {
    let wlo = lat_floor(bpos[b].xyz - vec3<f32>(u.h));
    for (var l = 0u; l < 27u; l++) {
        let cw = cwall[27u * b + l];
        if (cw != 0.0) {
            add_w(p, block_entry(wlo + unflatten(l, 3u) - lo), gk * cw);
        }
    }
}

// Thread `sub` of particle i's AT threads: its share of i's neighbours added to slot p's rows,
// and its part of i's Σ m ∇W + Σ Ψ ∇W (returned).
fn particle_part(p: u32, sub: u32, i: u32, lo: vec3<i32>) -> vec3<f32> {
    let x = pos[i].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let m = u.mass;
    var own = vec3<f32>(0.0);
    neighbors!(fluid; sub, AT) {
        let gm = cubic_grad(u, g, d, sqrt(r2)) * m;
        own += gm;
        if (j != i && cres[j].y > 0.5) {
            add_hat(p, pos[j].xyz, gm, lo);
        }
    }
    neighbors!(boundary; sub, AT) {
        let gk = cubic_grad(u, g, d, sqrt(r2)) * q.w;
        own += gk;
        add_wall(p, k, gk, lo);
    }
    return own;
}

// The lattice cells the grid's cells fall in, per axis.
fn lattice_cells() -> vec3<u32> {
    return (vec3<u32>(u.nx, u.ny, u.nz) + vec3<u32>(1u)) / 2u;
}

// Particle k of the cell's runs (k < span[8]).
fn cell_particle(k: u32) -> u32 {
    var p = k;
    var run = 0u;
    while (p >= span[4u + run]) {
        p -= span[4u + run];
        run++;
    }
    return span[run] + p;
}

@compute @workgroup_size(128)
fn assemble(@builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wid: vec3<u32>,
            @builtin(num_workgroups) nwg: vec3<u32>) {
    let lc = lattice_cells();
    let cell = wid.x + wid.y * nwg.x;
    if (cell >= lc.x * lc.y * lc.z) {
        return;
    }
    let cl = vec3<u32>(cell % lc.x, (cell / lc.x) % lc.y, cell / (lc.x * lc.y));
    let lo = vec3<i32>(cl) - vec3<i32>(1);
    if (lid < 4u) {
        // run (y, z) of the cell: grid cells 2L.x .. 2L.x + 1 of one row, consecutive
        let gc = 2u * cl + vec3<u32>(0u, lid & 1u, lid >> 1u);
        var first = 0u;
        var len = 0u;
        if (gc.y < u.ny && gc.z < u.nz) {
            let c0 = cell_index(u, gc.x, gc.y, gc.z);
            first = cell_start[c0];
            len = cell_start[c0 + min(2u, u.nx - gc.x)] - first;
        }
        span[lid] = first;
        span[4u + lid] = len;
    }
    workgroupBarrier();
    if (lid == 0u) {
        span[8u] = span[4u] + span[5u] + span[6u] + span[7u];
    }
    let total = workgroupUniformLoad(&span[8u]);
    if (total == 0u) {
        return;
    }
    var acc: array<f32, 32>;
    let eb = lid % 64u;
    let ea = lid / 64u;
    let p = lid / AT;
    let sub = lid % AT;
    for (var bt = 0u; bt < total; bt += AB) {
        for (var e = lid; e < AB * 192u; e += AW) {
            atomicStore(&rows_d[e], 0);
            atomicStore(&rows_w[e], 0);
        }
        workgroupBarrier();
        let k = bt + p;
        var i = 0u;
        var own = vec3<f32>(0.0);
        if (k < total) {
            i = cell_particle(k);
            own = particle_part(p, sub, i, lo);
        }
        owns[lid] = own;
        workgroupBarrier();
        if (sub == 0u && k < total && cres[i].y > 0.5) {
            var sum = vec3<f32>(0.0);
            for (var t = 0u; t < AT; t++) {
                sum += owns[lid + t];
            }
            add_hat(p, pos[i].xyz, sum, lo);
        }
        workgroupBarrier();
        for (var q = 0u; q < min(AB, total - bt); q++) {
            let o = q * 192u;
            let d = vec3<f32>(f32(atomicLoad(&rows_d[o + eb])), f32(atomicLoad(&rows_d[o + 64u + eb])),
                              f32(atomicLoad(&rows_d[o + 128u + eb])));
            let w = vec3<f32>(f32(atomicLoad(&rows_w[o + eb])), f32(atomicLoad(&rows_w[o + 64u + eb])),
                              f32(atomicLoad(&rows_w[o + 128u + eb])));
            let gb = -(d + w);
            if (all(gb == vec3<f32>(0.0))) {
                continue;
            }
            for (var k2 = 0u; k2 < AE; k2++) {
                let a = ea + 2u * k2;
                let da = vec3<f32>(f32(atomicLoad(&rows_d[o + a])), f32(atomicLoad(&rows_d[o + 64u + a])),
                                   f32(atomicLoad(&rows_d[o + 128u + a])));
                acc[k2] += dot(da, gb);
            }
        }
        workgroupBarrier();
    }
    // the sums are in row units squared
    let unit2 = g.c_unit_r * g.c_unit_r;
    let ub = unflatten(eb, 4u);
    for (var k2 = 0u; k2 < AE; k2++) {
        if (acc[k2] == 0.0) {
            continue;
        }
        let a = ea + 2u * k2;
        let ua = unflatten(a, 4u);
        let na = lo + ua;
        if (in_lattice(na)) {
            let o = ub - ua + vec3<i32>(CR);
            add_m(node_of(na), u32(o.x + CW * (o.y + CW * o.z)), acc[k2] * unit2);
        }
    }
}

// ---- the coarse system: prepare, then BiCGSTAB as a chain of dispatches ----
// Jacobi-preconditioned BiCGSTAB (cpu::Coarse::solve) with its vectors over all nodes and its
// scalars in cvec's tail. Every step of an iteration is a dispatch, recorded
// physics::COARSE_GPU_ITERS times: the per-node steps (bicg_p, bicg_v, bicg_s, bicg_t, bicg_x,
// one thread per node, indirect on args[9..12]) write the partial sums of their dot products per
// workgroup, and the one-workgroup steps (bicg_start, bicg_alpha, bicg_omega, bicg_check) sum
// them in a fixed order, update the scalars and, once the solve has converged, stagnated or
// broken down, zero args[9..12], so the iterations already recorded dispatch no workgroup. No
// readback: bicg_finish takes the best iterate.

const NW: u32 = 256u;   // the node and scalar steps' workgroup (layout::COARSE_NODE_GROUP)
const NL: u32 = 4u;     // threads per node of the node steps (layout::COARSE_NODE_LANES)
var<workgroup> red: array<f32, 256>;
var<workgroup> red2: array<f32, 256>;
var<workgroup> lanes: array<f32, 256>;

// cvec's tail after the 11 vectors: the scalars, then two partial sums per node workgroup
const S_BNORM: u32 = 0u;
const S_RHO: u32 = 1u;
const S_ALPHA: u32 = 2u;
const S_OMEGA: u32 = 3u;
const S_BETA: u32 = 4u;
const S_BEST: u32 = 5u;      // the best relative residual so far (gpu::layout::COARSE_S_BEST)
const S_IMPROVED: u32 = 6u;  // 1: the last check found a new best, X is to be kept
const S_DONE: u32 = 7u;      // 1: no further iteration
const S_ITERS: u32 = 8u;     // iterations checked (gpu::layout::COARSE_S_ITERS)
const S_LAMBDA: u32 = 9u;    // the correction's step length (gpu::layout::COARSE_S_LAMBDA)
const N_SCALARS: u32 = 10u;  // gpu::layout::COARSE_SCALARS

fn at(v: u32, q: u32) -> u32 {
    return v * n_nodes() + q;
}

fn scalar(k: u32) -> u32 {
    return 11u * n_nodes() + k;
}

fn node_groups() -> u32 {
    return (n_nodes() * NL + NW - 1u) / NW;
}

// Partial sum k (0 or 1) of node workgroup w.
fn partial(k: u32, w: u32) -> u32 {
    return 11u * n_nodes() + N_SCALARS + k * node_groups() + w;
}

fn unflatten_node(q: u32) -> vec3<i32> {
    return vec3<i32>(i32(q % g.c_nx), i32((q / g.c_nx) % g.c_ny), i32(q / (g.c_nx * g.c_ny)));
}

// Entry st of row q, once `prepare` has converted the row to f32 in place (its low word).
fn m_entry(q: u32, st: u32) -> f32 {
    return bitcast<f32>(atomicLoad(&cmat[m_lo(q, st)]));
}

// Converts row q from the assembly's fixed point to f32, in its low words.
fn convert_row(q: u32) {
    for (var st = 0u; st < CST; st++) {
        let e = m_lo(q, st);
        let v = join64(atomicLoad(&cmat[e]), atomicLoad(&cmat[e + n_nodes()]), g.c_unit_m);
        atomicStore(&cmat[e], bitcast<u32>(v));
    }
}

// Lane `lane`'s part of (M src)_q on an active node (0 elsewhere): the stencil's x-rows
// (y, z) whose index is lane modulo NL.
fn apply_part(q: u32, lane: u32, src: u32) -> f32 {
    var acc = 0.0;
    if (q >= n_nodes() || cvec[at(VDINV, q)] == 0.0) {
        return acc;
    }
    let cq = unflatten_node(q);
    let lo = max(cq.x - CR, 0);
    let hi = min(cq.x + CR, i32(g.c_nx) - 1);
    for (var r = lane; r < u32(CW * CW); r += NL) {
        let y = cq.y + i32(r % u32(CW)) - CR;
        let z = cq.z + i32(r / u32(CW)) - CR;
        if (y < 0 || z < 0 || y >= i32(g.c_ny) || z >= i32(g.c_nz)) {
            continue;
        }
        // entry x of this row of the stencil, and node x of this row of the lattice
        let row = CW * i32(r) - cq.x + CR;
        let first = i32(g.c_nx) * (y + i32(g.c_ny) * z);
        for (var x = lo; x <= hi; x++) {
            acc += m_entry(q, u32(row + x)) * cvec[at(src, u32(first + x))];
        }
    }
    return acc;
}

// (M src)_q in lane 0 of node q's threads (every thread calls it).
fn apply_row(lid: u32, q: u32, lane: u32, src: u32) -> f32 {
    lanes[lid] = apply_part(q, lane, src);
    workgroupBarrier();
    var acc = 0.0;
    if (lane == 0u) {
        for (var k = 0u; k < NL; k++) {
            acc += lanes[lid + k];
        }
    }
    return acc;
}

// Writes the workgroup's sums of a and b as its partials (every thread calls it).
fn write_partials(lid: u32, wid: u32, a: f32, b: f32) {
    let t = sum_pair(lid, a, b);
    if (lid == 0u) {
        cvec[partial(0u, wid)] = t.x;
        cvec[partial(1u, wid)] = t.y;
    }
}

// The workgroup's sums of a and b (a fixed tree), in thread 0 (every thread calls it).
fn sum_pair(lid: u32, a: f32, b: f32) -> vec2<f32> {
    red[lid] = a;
    red2[lid] = b;
    for (var w = NW / 2u; w > 0u; w = w / 2u) {
        workgroupBarrier();
        if (lid < w) {
            red[lid] += red[lid + w];
            red2[lid] += red2[lid + w];
        }
    }
    return vec2<f32>(red[0], red2[0]);
}

// The totals of the two partial sums (fixed order), in thread 0.
fn totals(lid: u32) -> vec2<f32> {
    var a = 0.0;
    var b = 0.0;
    for (var w = lid; w < node_groups(); w += NW) {
        a += cvec[partial(0u, w)];
        b += cvec[partial(1u, w)];
    }
    return sum_pair(lid, a, b);
}

// Whether thread gid of a node step is the lane 0 of a node (node gid / NL), the one that
// updates the node's vectors.
fn node_lane0(gid: u32) -> bool {
    return gid / NL < n_nodes() && gid % NL == 0u;
}

// Ends the solve: no further node step runs.
fn stop() {
    cvec[scalar(S_DONE)] = 1.0;
    args[9] = 0u;
}

// ---- prepare: node q = gid.x / NL, its lane 0 ----

// Converts node q's row of M to f32, and sets its diagonal preconditioner, the right-hand
// side r = r0 = b and the other vectors to 0 (inactive nodes: too little field weight, or no
// diagonal, get 0); partials: b . b.
@compute @workgroup_size(256)
fn prepare(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
           @builtin(workgroup_id) wid: vec3<u32>) {
    let q = gid.x / NL;
    var bb = 0.0;
    if (node_lane0(gid.x)) {
        convert_row(q);
        let w = f32(atomicLoad(&cnode[q])) / WEIGHT_ONE;
        let d = m_entry(q, CCENTRE);
        let live = w >= g.c_min_weight && d != 0.0;
        let e = n_nodes() + 2u * q;
        let bscale = -u.rho0 / (u.dt * u.dt);
        let b = select(0.0, join64(atomicLoad(&cnode[e]), atomicLoad(&cnode[e + 1u]), B_UNIT) * bscale, live);
        cvec[at(VDINV, q)] = select(0.0, 1.0 / d, live);
        for (var v = 0u; v < 11u; v++) {
            if (v != VDINV) {
                cvec[at(v, q)] = select(0.0, b, v == VR || v == VR0);
            }
        }
        bb = b * b;
    }
    write_partials(lid, wid.x, bb, 0.0);
}

// ---- the scalar steps: one workgroup ----

// The start: |b|, rho = (r0, r) = |b|^2 and beta for the first iteration; arms args[9..12].
@compute @workgroup_size(256)
fn bicg_start(@builtin(local_invocation_index) lid: u32) {
    let t = totals(lid);
    if (lid != 0u) {
        return;
    }
    let bnorm = sqrt(t.x);
    cvec[scalar(S_BNORM)] = bnorm;
    cvec[scalar(S_RHO)] = t.x;
    cvec[scalar(S_ALPHA)] = 1.0;
    cvec[scalar(S_OMEGA)] = 1.0;
    cvec[scalar(S_BETA)] = t.x;   // (rho1 / rho) (alpha / omega) with rho = alpha = omega = 1
    cvec[scalar(S_BEST)] = 1.0;
    cvec[scalar(S_IMPROVED)] = 0.0;
    cvec[scalar(S_DONE)] = 0.0;
    cvec[scalar(S_ITERS)] = 0.0;
    args[9] = node_groups();
    args[10] = 1u;
    args[11] = 1u;
    if (bnorm == 0.0) {
        stop();
    }
}

// alpha = rho / (r0, v).
@compute @workgroup_size(256)
fn bicg_alpha(@builtin(local_invocation_index) lid: u32) {
    let t = totals(lid);
    if (lid != 0u || cvec[scalar(S_DONE)] != 0.0) {
        return;
    }
    cvec[scalar(S_IMPROVED)] = 0.0;
    if (t.x == 0.0) {
        stop();
        return;
    }
    cvec[scalar(S_ALPHA)] = cvec[scalar(S_RHO)] / t.x;
}

// omega = (t, s) / (t, t).
@compute @workgroup_size(256)
fn bicg_omega(@builtin(local_invocation_index) lid: u32) {
    let t = totals(lid);
    if (lid != 0u || cvec[scalar(S_DONE)] != 0.0) {
        return;
    }
    cvec[scalar(S_OMEGA)] = select(0.0, t.y / t.x, t.x > 0.0);
}

// The residual |r| / |b| against the best so far and the tolerance; rho and beta for the next
// iteration.
@compute @workgroup_size(256)
fn bicg_check(@builtin(local_invocation_index) lid: u32) {
    let t = totals(lid);
    if (lid != 0u || cvec[scalar(S_DONE)] != 0.0) {
        return;
    }
    let rel = sqrt(t.x) / cvec[scalar(S_BNORM)];
    cvec[scalar(S_ITERS)] += 1.0;
    if (rel < cvec[scalar(S_BEST)]) {
        cvec[scalar(S_BEST)] = rel;
        cvec[scalar(S_IMPROVED)] = 1.0;
    }
    let rho1 = t.y;
    let omega = cvec[scalar(S_OMEGA)];
    cvec[scalar(S_BETA)] = (rho1 / cvec[scalar(S_RHO)]) * (cvec[scalar(S_ALPHA)] / omega);
    cvec[scalar(S_RHO)] = rho1;
    // rel != rel: NaN
    if (rel != rel || rel <= g.c_tol || omega == 0.0 || rho1 == 0.0) {
        stop();
    }
}

// ---- the node steps: NL threads per node (node gid.x / NL), indirect ----
// The vector updates run in lane 0; the products split each row over the lanes.

// Keeps x if the last check improved on the best; p = r + beta (p - omega v), ph = Dinv p.
@compute @workgroup_size(256)
fn bicg_p(@builtin(global_invocation_id) gid: vec3<u32>) {
    let q = gid.x / NL;
    if (!node_lane0(gid.x)) {
        return;
    }
    if (cvec[scalar(S_IMPROVED)] != 0.0) {
        cvec[at(BEST, q)] = cvec[at(VX, q)];
    }
    let beta = cvec[scalar(S_BETA)];
    let omega = cvec[scalar(S_OMEGA)];
    let p = cvec[at(VR, q)] + beta * (cvec[at(VP, q)] - omega * cvec[at(VV, q)]);
    cvec[at(VP, q)] = p;
    cvec[at(VPH, q)] = cvec[at(VDINV, q)] * p;
}

// v = M ph; partials: (r0, v).
@compute @workgroup_size(256)
fn bicg_v(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
          @builtin(workgroup_id) wid: vec3<u32>) {
    let q = gid.x / NL;
    let v = apply_row(lid, q, gid.x % NL, VPH);
    var r0v = 0.0;
    if (node_lane0(gid.x)) {
        cvec[at(VV, q)] = v;
        r0v = cvec[at(VR0, q)] * v;
    }
    write_partials(lid, wid.x, r0v, 0.0);
}

// s = r - alpha v, sh = Dinv s.
@compute @workgroup_size(256)
fn bicg_s(@builtin(global_invocation_id) gid: vec3<u32>) {
    let q = gid.x / NL;
    if (!node_lane0(gid.x)) {
        return;
    }
    let sv = cvec[at(VR, q)] - cvec[scalar(S_ALPHA)] * cvec[at(VV, q)];
    cvec[at(VS, q)] = sv;
    cvec[at(VSH, q)] = cvec[at(VDINV, q)] * sv;
}

// t = M sh; partials: (t, t), (t, s).
@compute @workgroup_size(256)
fn bicg_t(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
          @builtin(workgroup_id) wid: vec3<u32>) {
    let q = gid.x / NL;
    let t = apply_row(lid, q, gid.x % NL, VSH);
    var tt = 0.0;
    var ts = 0.0;
    if (node_lane0(gid.x)) {
        cvec[at(VT, q)] = t;
        tt = t * t;
        ts = t * cvec[at(VS, q)];
    }
    write_partials(lid, wid.x, tt, ts);
}

// x += alpha ph + omega sh, r = s - omega t; partials: (r, r), (r0, r).
@compute @workgroup_size(256)
fn bicg_x(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
          @builtin(workgroup_id) wid: vec3<u32>) {
    let q = gid.x / NL;
    var rr = 0.0;
    var r0r = 0.0;
    if (node_lane0(gid.x)) {
        let omega = cvec[scalar(S_OMEGA)];
        cvec[at(VX, q)] += cvec[scalar(S_ALPHA)] * cvec[at(VPH, q)] + omega * cvec[at(VSH, q)];
        let r = cvec[at(VS, q)] - omega * cvec[at(VT, q)];
        cvec[at(VR, q)] = r;
        rr = r * r;
        r0r = cvec[at(VR0, q)] * r;
    }
    write_partials(lid, wid.x, rr, r0r);
}

// The best iterate (kept if the last check improved on it), 0 if its relative residual is
// above g.c_accept: the Jacobi iterations then go on alone.
@compute @workgroup_size(256)
fn bicg_finish(@builtin(global_invocation_id) gid: vec3<u32>) {
    let q = gid.x / NL;
    if (!node_lane0(gid.x)) {
        return;
    }
    if (cvec[scalar(S_IMPROVED)] != 0.0) {
        cvec[at(BEST, q)] = cvec[at(VX, q)];
    }
    if (cvec[scalar(S_BEST)] > g.c_accept) {
        cvec[at(BEST, q)] = 0.0;
    }
}

// ---- step: the correction's step length (cpu::Coarse::step_length) ----
// After `prolong` and the `wall_pressure` and `pressure_accel` that apply it: step_density |
// step_divergence take the solve's residual r' on the field's particles (cres.y) against r
// (cres.x) and leave d r and d (r' - r), d = s.z the applied change, in cres; step_sums writes
// each workgroup's sums of them and its largest |a| (amag, `pressure_accel`'s) to the step
// partials (one workgroup per 256 particles, after the node partials); step_length sums those
// in a fixed order into S_LAMBDA (cpu::coarse::step_lambda's rule); step_kappa | step_kappa_v
// scale the change back by it: s.z = (lambda - 1) s.z for the `wall_pressure` and
// `pressure_accel` after them (0 where lambda = 1; s.z is 0 outside the field).

const TRUST_H: f32 = 0.2;     // physics::COARSE_TRUST_H

// Step partial k (0, 1: the sums; 2: the largest |a|) of particle workgroup w.
fn step_partial(k: u32, w: u32) -> u32 {
    return 11u * n_nodes() + N_SCALARS + 2u * node_groups() + k * ((g.capacity + WG - 1u) / WG) + w;
}

// The workgroup's largest a (a fixed tree), in thread 0 (every thread calls it).
fn max_of(lid: u32, a: f32) -> f32 {
    lanes[lid] = a;
    for (var w = NW / 2u; w > 0u; w = w / 2u) {
        workgroupBarrier();
        if (lid < w) {
            lanes[lid] = max(lanes[lid], lanes[lid + w]);
        }
    }
    return lanes[0];
}

// The products of particle i's step, d r and d (r' - r) (0 outside the field), in place of
// its (r, inside) in cres.
fn step_products(i: u32, now: f32) {
    var c = vec2<f32>(0.0);
    if (cres[i].y > 0.5) {
        let d = s[i].z;
        c = vec2<f32>(d * cres[i].x, d * (now - cres[i].x));
    }
    cres[i] = c;
}

particle!(step_density) {
    step_products(i, (s[i].x + u.dt * divergence_of(i).x - u.rho0) / u.rho0);
}

particle!(step_divergence) {
    step_products(i, divergence_of(i).x * u.dt / u.rho0);
}

// The workgroup's sums of the products and its largest |a| (amag) into the step partials.
@compute @workgroup_size(256)
fn step_sums(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
             @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    var c = vec2<f32>(0.0);
    var am = 0.0;
    if (i < u.n) {
        c = cres[i];
        am = amag[i];
    }
    let t = sum_pair(lid, c.x, c.y);
    let a = max_of(lid, am);
    if (lid == 0u) {
        let w = wid.x + wid.y * nwg.x;
        cvec[step_partial(0u, w)] = t.x;
        cvec[step_partial(1u, w)] = t.y;
        cvec[step_partial(2u, w)] = a;
    }
}

// slope = d r, curvature = d A d = -d (r' - r): on the energy, lambda = 1 unless curvature >
// 2 slope, then slope / curvature in [0, 1] (0 for a curvature <= 0); at most the fraction that
// moves no particle more than TRUST_H h (cpu::coarse::trust).
@compute @workgroup_size(256)
fn step_length(@builtin(local_invocation_index) lid: u32) {
    var a = 0.0;
    var b = 0.0;
    var am = 0.0;
    let groups = (u.n + WG - 1u) / WG;
    for (var w = lid; w < groups; w += NW) {
        a += cvec[step_partial(0u, w)];
        b += cvec[step_partial(1u, w)];
        am = max(am, cvec[step_partial(2u, w)]);
    }
    let t = sum_pair(lid, a, b);
    let a_max = max_of(lid, am);
    if (lid == 0u) {
        let slope = t.x;
        let curvature = -t.y;
        var lambda = 1.0;
        if (curvature > 2.0 * slope) {
            lambda = select(0.0, clamp(slope / curvature, 0.0, 1.0), curvature > 0.0);
        }
        let reach = TRUST_H * u.h;
        let moved = a_max * u.dt * u.dt;
        if (moved > reach) {
            lambda = min(lambda, reach / moved);
        }
        cvec[scalar(S_LAMBDA)] = lambda;
    }
}

// The scaled kappa of particle i (writes s.z, the change still to apply over rho).
fn step_back(i: u32, kappa: f32) -> f32 {
    let back = cvec[scalar(S_LAMBDA)] - 1.0;
    var si = s[i];
    var out = kappa;
    if (back == 0.0 || si.z == 0.0) {
        si.z = 0.0;
    } else {
        si.z = back * si.z;
        out = max(kappa + si.z * si.x, 0.0);
    }
    s[i] = si;
    return out;
}

particle!(step_kappa) {
    let w = warm[i];
    warm[i] = vec2<f32>(step_back(i, w.x), w.y);
}

particle!(step_kappa_v) {
    let w = warm[i];
    warm[i] = vec2<f32>(w.x, step_back(i, w.y));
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
