//! Offline checks of the WGSL (naga, no device): every stage parses and validates, every Rust
//! `Pod` struct shared with WGSL has the WGSL's size and field offsets, and the stage table
//! keeps each pipeline within 8 storage buffers with bindings that exist in its shader.

use sph_fluid::gpu::layout::{self, Control, GpuObstacle, GpuParams, ScanParams};
use sph_fluid::gpu::stages::{self, Bind, TABLE};
use sph_fluid::gpu::wgsl;
use sph_fluid::uniforms::SimUniforms;

#[test]
fn every_stage_validates() {
    let mut bad = Vec::new();
    for (name, _) in wgsl::FILES {
        if let Err(e) = wgsl::validate(name) {
            bad.push(format!("{name}: {e}"));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// Offsets of the fields of a `#[repr(C)]` value, computed from field addresses.
macro_rules! offsets {
    ($t:ty, [$($f:ident),* $(,)?]) => {{
        let v: $t = bytemuck::Zeroable::zeroed();
        let base = &v as *const $t as usize;
        vec![$((stringify!($f).to_string(), (&v.$f as *const _ as usize - base) as u32)),*]
    }};
}

fn check(name: &str, size: usize, rust: Vec<(String, u32)>) {
    let l = wgsl::struct_layout(wgsl::COMMON, name).expect("reflect");
    assert_eq!(
        l.size as usize, size,
        "{name}: WGSL size {} vs Rust {size}",
        l.size
    );
    assert_eq!(l.members, rust, "{name}: member offsets differ");
}

#[test]
fn sim_uniforms_layout_matches_wgsl() {
    let rust = offsets!(
        SimUniforms,
        [
            origin_x,
            origin_y,
            origin_z,
            cell,
            nx,
            ny,
            nz,
            n_cells,
            dmin_x,
            dmin_y,
            dmin_z,
            dp,
            dmax_x,
            dmax_y,
            dmax_z,
            h,
            g_x,
            g_y,
            g_z,
            dt,
            n,
            n_boundary,
            method,
            flags,
            mass,
            rho0,
            viscosity,
            xsph,
            surface_tension,
            stiffness,
            max_speed,
            seed_cap,
            step,
            damping,
            no_slip
        ]
    );
    check("SimUniforms", std::mem::size_of::<SimUniforms>(), rust);
}

#[test]
fn gpu_params_layout_matches_wgsl() {
    let rust = offsets!(
        GpuParams,
        [
            n_candidates,
            n_sinks,
            n_obstacles,
            capacity,
            min_iters,
            max_iters,
            density_tol,
            divergence_tol,
            sigma,
            inv_h,
            poly6,
            spiky,
            visc_lap,
            alpha_floor,
            cohesion,
            cohesion_off,
            omega,
            div_warm,
            clearance,
            min_div_nbr,
            eta2,
            c_visc,
            inv_rho0,
            dens_warm,
            cheb_t,
            cheb_delay,
            c_nx,
            c_ny,
            c_nz,
            c_spacing,
            c_unit_m,
            c_unit_r,
            c_min_weight,
            c_tol,
            c_accept,
            surf_grad,
            surf_nbr,
            contact_gap,
            contact_reach
        ]
    );
    check("GpuParams", std::mem::size_of::<GpuParams>(), rust);
}

#[test]
fn control_layout_matches_wgsl() {
    let rust = offsets!(
        Control,
        [
            n,
            next_id,
            converged,
            iters,
            div_iters,
            dens_iters,
            div_err,
            dens_err,
            escapes,
            clamps,
            emitted,
            emit_blocked,
            sunk,
            nonfinite,
            v_max_bits,
            a_max_bits,
            meas_err,
            meas_max_bits,
            contacts,
            kappa_max_bits
        ]
    );
    check("Control", std::mem::size_of::<Control>(), rust);
}

#[test]
fn obstacle_and_scan_layouts_match_wgsl() {
    let l = wgsl::struct_layout(wgsl::COMMON, "Obstacle").expect("reflect");
    assert_eq!(l.size as usize, std::mem::size_of::<GpuObstacle>());
    let o = offsets!(GpuObstacle, [a, b, kind]);
    assert_eq!(&l.members[..3], &o[..]);
    let l = wgsl::struct_layout(wgsl::COMMON, "ScanParams").expect("reflect");
    assert_eq!(l.size as usize, std::mem::size_of::<ScanParams>());
    assert_eq!(l.members[0], ("n".to_string(), 0));
}

#[test]
fn stage_table_within_default_limits() {
    for r in TABLE {
        let storage = r.bindings.iter().filter(|b| b.1 != Bind::Uniform).count();
        assert!(storage <= 8, "{:?} uses {storage} storage buffers", r.key);
        let src = wgsl::source(r.file).expect("assembles");
        assert!(
            src.contains(&format!("fn {}(", r.entry)),
            "{:?}: no entry {}",
            r.key,
            r.entry
        );
        for (_, _, res) in r.bindings {
            assert!(
                stages::resource(res).is_some(),
                "{:?}: resource `{res}` has no row in stages::RESOURCES",
                r.key
            );
        }
    }
}

/// The assembled stage files, validated, with their rows.
fn assembled() -> Vec<(&'static str, naga::Module, naga::valid::ModuleInfo)> {
    wgsl::FILES
        .iter()
        .map(|(name, _)| {
            let (m, info) = wgsl::validate(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            (*name, m, info)
        })
        .collect()
}

#[test]
fn every_binding_an_entry_point_uses_is_in_its_row() {
    for (name, module, info) in assembled() {
        for (k, ep) in module.entry_points.iter().enumerate() {
            let uses = info.get_entry_point(k);
            for (h, var) in module.global_variables.iter() {
                let Some(b) = &var.binding else { continue };
                if uses[h].is_empty() {
                    continue;
                }
                for r in TABLE
                    .iter()
                    .filter(|r| r.file == name && r.entry == ep.name)
                {
                    assert!(
                        r.bindings.iter().any(|x| x.0 == b.binding),
                        "{name}: entry {} uses binding {} ({}) that row `{}` does not bind",
                        ep.name,
                        b.binding,
                        var.name.as_deref().unwrap_or("?"),
                        r.key
                    );
                }
            }
        }
    }
}

#[test]
fn resource_bytes_match_the_wgsl_types() {
    for (name, module, _) in assembled() {
        for (_, var) in module.global_variables.iter() {
            let Some(b) = &var.binding else { continue };
            let res = TABLE
                .iter()
                .filter(|r| r.file == name)
                .flat_map(|r| r.bindings.iter())
                .find(|x| x.0 == b.binding)
                .map(|x| x.2)
                .expect("a generated binding comes from a row");
            if wgsl::ATOMIC_VIEWS.contains(&(name, res.trim_end_matches('~'))) {
                continue;
            }
            let wgsl_bytes = module.types[var.ty].inner.size(module.to_ctx());
            assert_eq!(
                u64::from(wgsl_bytes),
                stages::elem_bytes(res),
                "{name}: `{res}` is {wgsl_bytes} bytes per element in WGSL"
            );
        }
    }
}

/// The coarse solve's `cvec` tail as coarse.wgsl declares it: `gpu::layout`'s twins of its
/// scalar count, the scalars the tests read and the node steps' workgroup; and the step
/// length's trust bound (`physics::COARSE_TRUST_H`).
#[test]
fn coarse_scalars_match_wgsl() {
    let src = wgsl::file("coarse.wgsl").expect("coarse.wgsl");
    for (name, value) in [
        ("N_SCALARS", layout::COARSE_SCALARS),
        ("S_BEST", layout::COARSE_S_BEST),
        ("S_ITERS", layout::COARSE_S_ITERS),
        ("S_LAMBDA", layout::COARSE_S_LAMBDA),
        ("NW", layout::COARSE_NODE_GROUP),
        ("NL", layout::COARSE_NODE_LANES),
    ] {
        let decl = format!("const {name}: u32 = {value}u;");
        assert!(src.contains(&decl), "coarse.wgsl does not declare `{decl}`");
    }
    let decl = format!(
        "const TRUST_H: f32 = {:?};",
        sph_fluid::physics::COARSE_TRUST_H
    );
    assert!(src.contains(&decl), "coarse.wgsl does not declare `{decl}`");
}
