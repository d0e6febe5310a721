// cell_range.wgsl (stage `cell_range`, the voxel index): the in-place exclusive prefix sum that
// turns the per-cell counts of `cell_id` into cell_start (n_cells + 1 entries); the same scan
// compacts `sink`'s keep flags. Multi-level (reduce-then-scan).
// Level l: `scan_blocks` scans each block of 256 * SCAN_PER_THREAD elements of data[0..n) in
// place and writes the block total to sums[block]; the next level scans `sums` the same way;
// then `add_block_sums` walks back down adding sums[block] to every element of its block.
// Deterministic (no atomics, no inter-workgroup waiting), any n < 2^32.
// SCAN_PER_THREAD is a pipeline-overridable constant (Rust: Pipelines::scan_block); tests lower
// it to exercise 3+ levels on small buffers. CPU twin: cpu::cell_range (a lower bound
// per cell in the sorted ids, which gives the same cell_start).

override SCAN_PER_THREAD: u32 = 32u;

var<workgroup> partial: array<u32, 256>;

@compute @workgroup_size(256)
fn scan_blocks(
    @builtin(local_invocation_id) lid: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let block_len = 256u * SCAN_PER_THREAD;
    let block = wid.x + wid.y * nwg.x;
    let n_blocks = (sp.n + block_len - 1u) / block_len;
    // Each thread owns SCAN_PER_THREAD consecutive elements: sum them...
    let base = block * block_len + lid.x * SCAN_PER_THREAD;
    var s = 0u;
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        if (base + k < sp.n) {
            s += data[base + k];
        }
    }
    partial[lid.x] = s;
    workgroupBarrier();
    // ...Hillis-Steele inclusive scan of the 256 thread sums...
    for (var off = 1u; off < 256u; off = off << 1u) {
        var t = 0u;
        if (lid.x >= off) {
            t = partial[lid.x - off];
        }
        workgroupBarrier();
        partial[lid.x] += t;
        workgroupBarrier();
    }
    // ...and rewrite them as an exclusive prefix (second read mostly hits the cache).
    var run = partial[lid.x] - s;
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        if (base + k < sp.n) {
            let x = data[base + k];
            data[base + k] = run;
            run += x;
        }
    }
    if (lid.x == 255u && block < n_blocks) {
        sums[block] = partial[255];
    }
}

@compute @workgroup_size(256)
fn add_block_sums(
    @builtin(local_invocation_id) lid: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let block_len = 256u * SCAN_PER_THREAD;
    let block = wid.x + wid.y * nwg.x;
    if (block * block_len >= sp.n) {
        return;
    }
    let add = sums[block];
    // Coalesced: neighbouring threads touch neighbouring words.
    for (var k = 0u; k < SCAN_PER_THREAD; k++) {
        let idx = block * block_len + k * 256u + lid.x;
        if (idx < sp.n) {
            data[idx] += add;
        }
    }
}
