// sink.wgsl (stage `sink`): removes the particles inside an enabled sink box, keeping the others
// in order (stable compaction). `flag` writes keep[i] = 1 for the survivors among the ctrl.n
// active particles and 0 for every other slot up to the capacity; `cell_range`'s scan turns keep
// into destinations; `move_pv` / `move_iw` gather the survivors into the other buffer of each
// ping-pong pair; `finish` sets ctrl.sunk and ctrl.n. Sink bounds arrive rounded inwards to f32
// so that the f32 comparison equals the CPU's f64 one. Reads: u, g, sinks (pairs: min, max),
// pos, vel, id, warm. Writes: keep, the other buffers, ctrl. CPU twin: cpu::sink +
// Particles::compact.

@compute @workgroup_size(256)
fn flag(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i > g.capacity) {
        return;
    }
    var k = 0u;
    if (i < ctrl.n) {
        let x = pos[i].xyz;
        k = 1u;
        for (var b = 0u; b < g.n_sinks; b++) {
            if (all(x >= sinks[2u * b].xyz) && all(x <= sinks[2u * b + 1u].xyz)) {
                k = 0u;
            }
        }
    }
    keep[i] = k;
}

@compute @workgroup_size(256)
fn move_pv(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= ctrl.n) {
        return;
    }
    let dst = keep[i];
    if (keep[i + 1u] != dst) {
        pos_next[dst] = pos[i];
        vel_next[dst] = vel[i];
    }
}

@compute @workgroup_size(256)
fn move_iw(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= ctrl.n) {
        return;
    }
    let dst = keep[i];
    if (keep[i + 1u] != dst) {
        id_next[dst] = id[i];
        warm_next[dst] = warm[i];
    }
}

@compute @workgroup_size(1)
fn finish() {
    let n = ctrl.n;
    let kept = keep[n];
    ctrl.sunk = n - kept;
    ctrl.n = kept;
}
