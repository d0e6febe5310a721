// emit.wgsl (stage `emit`): activates the nozzle candidates planned on the CPU (emit.rs) that are
// clear and fit the capacity. `test` (one thread per candidate): inside the domain and outside
// obstacles by dp/2, and no fluid particle of this step's grid within the clearance.
// `commit` (one thread, candidates in plan order): also clear of the candidates accepted before
// it, and room left; appends pos, vel, id = next_id++, warm = 0 at ctrl.n and counts.
// Reads: u, g, cand (pairs: position, velocity), pos, cell_start, obstacles.
// Writes: cand_ok, pos, vel, id, warm, ctrl (n, next_id, emitted, emit_blocked).
// CPU twin: cpu::emit.

@compute @workgroup_size(256)
fn test(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = thread_index(gid, nwg);
    if (k >= g.n_candidates) {
        return;
    }
    let x = cand[2u * k].xyz;
    let margin = 0.5 * u.dp;
    let lo = vec3<f32>(u.dmin_x, u.dmin_y, u.dmin_z) + vec3<f32>(margin);
    let hi = vec3<f32>(u.dmax_x, u.dmax_y, u.dmax_z) - vec3<f32>(margin);
    var ok = all(x >= lo) && all(x <= hi);
    for (var o = 0u; o < g.n_obstacles; o++) {
        ok = ok && sdf(obstacles[o], x) >= margin;
    }
    if (ok) {
        let c = cell_coord(u, x);
        let h2 = u.h * u.h;
        neighbors!(fluid) {
            if (sqrt(r2) < g.clearance) {
                ok = false;
            }
        }
    }
    cand_ok[k] = select(0u, 1u, ok);
}

@compute @workgroup_size(1)
fn commit() {
    let n0 = ctrl.n;
    var n = n0;
    var blocked = 0u;
    for (var k = 0u; k < g.n_candidates; k++) {
        let x = cand[2u * k].xyz;
        var ok = cand_ok[k] != 0u;
        for (var a = n0; a < n && ok; a++) {
            ok = length(x - pos[a].xyz) >= g.clearance;
        }
        if (ok && n < g.capacity) {
            pos[n] = vec4<f32>(x, 0.0);
            vel[n] = vec4<f32>(cand[2u * k + 1u].xyz, 0.0);
            id[n] = ctrl.next_id;
            warm[n] = vec2<f32>(0.0);
            ctrl.next_id = ctrl.next_id + 1u;
            n += 1u;
        } else {
            blocked += 1u;
        }
    }
    ctrl.emitted = n - n0;
    ctrl.emit_blocked = blocked;
    ctrl.n = n;
}
