// sort.wgsl (stage `sort`): the stable counting sort's scatter and rank, after `cell_range`
// has scanned the counts. `scatter`: tmp[cell_start[cell[i]] + slot[i]] = i (arrival order,
// unstable). `rank`: a particle's place in its cell is the number of same-cell particles with a
// smaller index, so order[cell_start[c] + rank] = i equals the CPU's stable counting sort.
// Reads: u, cell, slot, cell_start, tmp. Writes: tmp, order. CPU twin: cpu::sort.

particle!(scatter) {
    tmp[cell_start[cell[i]] + slot[i]] = i;
}

particle!(rank) {
    let c = cell[i];
    let a = cell_start[c];
    let b = cell_start[c + 1u];
    var r = 0u;
    for (var k = a; k < b; k++) {
        r += u32(tmp[k] < i);
    }
    order[a + r] = i;
}
