// surface_normal.wgsl (stage `surface_normal`): Akinci 2013 normals n_i = h sum_j (m/rho_j) gradW_ij.
// Dispatched only when surface tension is on. Reads: u, g, pos, cell_start, s.x.
// Writes: normal. CPU twin: cpu::surface_normal.

particle!(main) {
    let x = pos[i].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let m = u.mass;
    var acc = vec3<f32>(0.0);
    neighbors!(fluid) {
        acc += cubic_grad(u, g, d, sqrt(r2)) * (m / s[j].x);
    }
    normal[i] = vec4<f32>(acc * u.h, 0.0);
}
