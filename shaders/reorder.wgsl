// reorder.wgsl (stage `reorder`, the sort's post pass): gathers the persistent particle arrays
// into sorted order, pos_next[p] = pos[order[p]], into the other buffer of each ping-pong pair
// (the solver then flips its parity: no copy back). `reorder_pv` moves pos and vel, `reorder_iw`
// id and warm (vec2: kappa, kappa_v). Reads: u, order, pos, vel, id, warm.
// Writes: pos_next, vel_next, id_next, warm_next.
// CPU twin: cpu::reorder.

@compute @workgroup_size(256)
fn reorder_pv(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let p = thread_index(gid, nwg);
    if (p >= u.n) {
        return;
    }
    let s = order[p];
    pos_next[p] = pos[s];
    vel_next[p] = vel[s];
}

@compute @workgroup_size(256)
fn reorder_iw(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let p = thread_index(gid, nwg);
    if (p >= u.n) {
        return;
    }
    let s = order[p];
    id_next[p] = id[s];
    warm_next[p] = warm[s];
}
