// sink.wgsl (stage `sink`): removes the particles inside an enabled sink box, keeping the others
// in order (stable compaction). `flag` writes keep[i] = 1 for the survivors among the ctrl.n
// active particles and 0 for every other slot up to the capacity; `cell_range`'s scan turns keep
// into destinations; `move_pv` / `move_iw` gather the survivors into the other buffer of each
// ping-pong pair; `finish` sets ctrl.sunk and ctrl.n. Sink bounds arrive rounded inwards to f32
// so that the f32 comparison equals the CPU's f64 one. Reads: u, g, sinks (pairs: min, max),
// pos, vel, id, warm. Writes: keep, the other buffers, ctrl. CPU twin: cpu::sink +
// Particles::compact.

@group(0) @binding(0) var<uniform> u: SimUniforms;
@group(0) @binding(1) var<uniform> g: GpuParams;
@group(0) @binding(2) var<storage, read> sinks: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> src_a: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> src_b: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> dst_a: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> dst_b: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> keep: array<u32>;
@group(0) @binding(8) var<storage, read_write> ctrl: Control;
@group(0) @binding(9) var<storage, read> src_id: array<u32>;
@group(0) @binding(10) var<storage, read> src_warm: array<vec2<f32>>;
@group(0) @binding(11) var<storage, read_write> dst_id: array<u32>;
@group(0) @binding(12) var<storage, read_write> dst_warm: array<vec2<f32>>;

@compute @workgroup_size(256)
fn flag(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i > g.capacity) {
        return;
    }
    var k = 0u;
    if (i < ctrl.n) {
        let x = src_a[i].xyz;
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
        dst_a[dst] = src_a[i];
        dst_b[dst] = src_b[i];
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
        dst_id[dst] = src_id[i];
        dst_warm[dst] = src_warm[i];
    }
}

@compute @workgroup_size(1)
fn finish() {
    let n = ctrl.n;
    let kept = keep[n];
    ctrl.sunk = n - kept;
    ctrl.n = kept;
}
