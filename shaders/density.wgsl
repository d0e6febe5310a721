// density.wgsl (stage `density`): rho_i = sum_j m W_ij + sum_k Psi_k W_ik and the fluid
// neighbour count, over the 27 cells read as 9 contiguous row ranges, fluid first, then the
// boundary (the CPU twin's order). Cubic spline for dfsph / wcsph; poly6 and the seed's optional
// capped scan for `seed`. Reads: u, g, pos (sorted), cell_start, bpos (sorted, w = Psi),
// bstart, id. Writes: s[i] = (rho, 0, 0, 0), nbr[i]. CPU twin: cpu::density.

particle!(main) {
    let x = pos[i].xyz;
    let c = cell_coord(u, x);
    let h2 = u.h * u.h;
    let m = u.mass;
    var sum = 0.0;
    var cnt = 0u;
    if (u.method == 2u) {
        if (u.seed_cap == 0u) {
            neighbors!(fluid) {
                sum += m * poly6(u, g, sqrt(r2));
                cnt += 1u;
            }
        } else {
            let offset = hash(id[i] ^ hash(u.step)) % 27u;
            let forward = id[i] % 2u == 0u;
            var done = false;
            for (var t = 0u; t < 27u && !done; t++) {
                let cc = capped_cell(u, c, offset, forward, t);
                for (var j = cell_start[cc]; j < cell_start[cc + 1u]; j++) {
                    let d = x - pos[j].xyz;
                    let r2 = dot(d, d);
                    if (r2 < h2) {
                        sum += m * poly6(u, g, sqrt(r2));
                        cnt += 1u;
                        if (cnt >= u.seed_cap) {
                            done = true;
                            break;
                        }
                    }
                }
            }
        }
        neighbors!(boundary) {
            sum += q.w * poly6(u, g, sqrt(r2));
        }
    } else {
        neighbors!(fluid) {
            sum += m * cubic_w(g, sqrt(r2));
            cnt += 1u;
        }
        neighbors!(boundary) {
            sum += q.w * cubic_w(g, sqrt(r2));
        }
    }
    s[i] = vec4<f32>(sum, 0.0, 0.0, 0.0);
    nbr[i] = cnt;
}
