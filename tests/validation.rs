//! The validation cases at CI resolution on the CPU backend, against the bars of issue 2
//! (PHYSICS.md "Targets": the CI bars are looser than the goals, which the README reports at
//! higher resolution).

mod common;
use sph_fluid::validate::{CaseConfig, archimedes, dam_break, hydrostatic};
use sph_fluid::{Method, ParamValue};

#[test]
fn hydrostatic_dfsph_low_resolution() {
    let (r, _) =
        hydrostatic::run(&CaseConfig::new(Method::Dfsph, 12), hydrostatic::DURATION).expect("runs");
    eprintln!("{r:?}");
    assert!(
        r.pressure_error_pct <= 2.0,
        "pressure error {} %",
        r.pressure_error_pct
    );
    assert!(
        r.density_error_avg_pct <= 0.1,
        "density error {} %",
        r.density_error_avg_pct
    );
    assert_eq!(r.boundary_corrections, 0);
    assert_eq!(r.nan_count, 0);
}

/// Archimedes at CI resolution (H/dp = 12, 1 s): the fluid's force on a box held fixed in the
/// resting tank is ρ0 g V upwards within 5 % (measured 2.6 %; the goal of 2 % is not met,
/// docs/bodies.md) and has no horizontal part beyond 1 % of it. A box sampled with its high faces
/// a layer short (what a 0.01 dp shrink did) read +27 % and 68 % sideways.
#[test]
fn a_submerged_box_feels_its_buoyancy() {
    let (r, _) = archimedes::run(&CaseConfig::new(Method::Dfsph, 12), 1.0).expect("runs");
    eprintln!("{r:?}");
    assert!(
        r.buoyancy_error_pct.abs() <= 5.0,
        "buoyancy {:?} N against {} N",
        r.force,
        r.expected_force_z
    );
    assert!(r.horizontal_pct <= 1.0, "sideways {:?} N", r.force);
    assert!(r.frames >= 50, "{} frames averaged", r.frames);
    assert_eq!((r.escaped, r.nan_count), (0, 0));
}

#[test]
fn hydrostatic_wcsph_low_resolution() {
    let (r, _) =
        hydrostatic::run(&CaseConfig::new(Method::Wcsph, 10), hydrostatic::DURATION).expect("runs");
    eprintln!("{r:?}");
    assert!(
        r.pressure_error_pct <= 3.0,
        "pressure error {} %",
        r.pressure_error_pct
    );
    assert_eq!(r.nan_count, 0);
}

#[test]
fn dam_break_dfsph_matches_martin_and_moyce() {
    let (r, _) = dam_break::run(&CaseConfig::new(Method::Dfsph, 16)).expect("runs");
    eprintln!(
        "front error mean {} % max {} %, with the shift {} % (best shift {}), height {} %",
        r.front_error_mean_pct,
        r.front_error_max_pct,
        r.front_error_mean_shifted_pct,
        r.best_shift,
        r.height_error_mean_pct
    );
    // On the no-slip floor the front no longer runs ahead: 4.2 % with a best shift of 0.015
    // (on a free-slip floor 9.5 % and 0.19, which the gate's lifting was thought to explain)
    assert!(
        r.front_error_mean_pct <= 6.0,
        "mean front error {} %",
        r.front_error_mean_pct
    );
    assert!(r.best_shift <= 0.1, "best shift {}", r.best_shift);
    assert!(
        r.height_error_mean_pct <= 10.0,
        "height error {} %",
        r.height_error_mean_pct
    );
    assert_eq!(r.escaped, 0, "escape corrections");
    assert_eq!(r.mass_loss_pct, 0.0);
    assert_eq!(r.nan_count, 0);
}

#[test]
fn seed_method_runs_the_dam_break_with_its_neighbour_cap() {
    let mut cfg = CaseConfig::new(Method::Seed, 8);
    cfg.seed_cap = Some(32);
    let (r, _) = dam_break::run(&cfg).expect("runs");
    assert!(r.front_error_mean_pct.is_finite());
    assert_eq!(r.nan_count, 0);
}

/// The DFSPH resting tank at H/dp = `res` with the parameter overrides `extra`, built (and
/// settled, if `extra` asks for it) on the CPU.
fn resting_tank(res: usize, extra: &[(&str, ParamValue)]) -> sph_fluid::Simulation {
    let mut cfg = CaseConfig::new(Method::Dfsph, res);
    cfg.extra = extra
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    cfg.simulation(hydrostatic::scene(&cfg)).expect("builds")
}

/// The free-surface flags of `cloud_mode = surface` (issue 15) on the CPU backend: in the resting
/// tank at H/dp = 12 after 0.2 s, the whole top layer is flagged and nothing deeper than 2 dp
/// away from the walls; off, the frame carries no flags.
#[test]
fn the_surface_flags_hold_the_top_layer_of_a_resting_tank() {
    let mut sim = resting_tank(12, &[]);
    sim.run_until(0.1, |_, _| {}).expect("steps");
    assert!(sim.frame().surface.is_empty(), "no flags unless asked for");
    sim.set_surface_flags(true);
    sim.run_until(0.2, |_, _| {}).expect("steps");
    common::assert_resting_surface(sim.frame(), 12);
}

/// The resting column's pressure from step to step, and the density iterations against the
/// resolution (issue 13): the bottom layer's mean pressure stays within 5 % of ρ0 g (H − z̄) at every
/// step from 0.1 s to 0.3 s, no solve stops at its cap there, and the mean density iterations at
/// H/dp = 24 are at most 2.2 times those at 12 (linear growth, 10 % slack). Before the density
/// warm start was weighted and the divergence tolerance tightened, the bottom pressure swung from
/// 1253 to 2219 Pa (exact 1880 Pa) at 12 and from 0 to 8200 Pa within 0.07 s at 24.
/// Runs the resting tank at H/dp = `res` with the parameter overrides `extra` to 0.3 s; from
/// 0.1 s on, every step's bottom pressure is within 5 % of ρ0 g (H − z) and no solve stops at its
/// cap. Returns the mean density iterations per step.
fn resting_column(res: usize, extra: &[(&str, ParamValue)]) -> f64 {
    let mut sim = resting_tank(res, extra);
    let dp = hydrostatic::HEIGHT / res as f64;
    let (rho0, g) = (1000.0, 9.81);
    let (mut its, mut steps, mut worst) = (0u64, 0u64, 0.0f64);
    loop {
        sim.request_frame();
        let st = sim.step().expect("steps");
        its += u64::from(st.density_iterations);
        steps += 1;
        if st.t < 0.1 {
            continue;
        }
        assert_eq!(
            st.cap_hits, 0,
            "H/dp = {res} {extra:?}: a solve hit its cap at t = {}",
            st.t
        );
        let f = sim.frame();
        let (mut p, mut z, mut k) = (0.0f64, 0.0f64, 0usize);
        for i in 0..f.n {
            if (f.pos[i].z as f64) < dp {
                p += f.pressure[i] as f64;
                z += f.pos[i].z as f64;
                k += 1;
            }
        }
        let (p, z) = (p / k as f64, z / k as f64);
        let exact = rho0 * g * (hydrostatic::HEIGHT - z);
        let err = (p - exact).abs() / exact;
        worst = worst.max(err);
        assert!(
            err <= 0.05,
            "H/dp = {res} {extra:?}, t = {:.3} s: bottom pressure {p:.0} Pa against {exact:.0} Pa",
            st.t
        );
        if st.t >= 0.3 {
            break;
        }
    }
    let mean = its as f64 / steps as f64;
    eprintln!(
        "H/dp = {res} {extra:?}: worst bottom pressure error {:.2} %, {mean:.1} density iterations per step",
        100.0 * worst
    );
    mean
}

/// `dfsph_linear_solver = chebyshev` keeps the small tank's pressure (the bars of
/// [`resting_column`]) with at most 0.6 times the Jacobi iterations (measured, 2-core VM: 9.3
/// against 20.6 per step at ρ = 0.9). It is not the default: at H/dp = 24 it misses the
/// pressure bar (docs/solver).
#[test]
fn chebyshev_cuts_the_iterations_of_a_small_resting_tank() {
    let jacobi = resting_column(12, &[]);
    let cheb = resting_column(
        12,
        &[(
            "dfsph_linear_solver",
            ParamValue::String("chebyshev".into()),
        )],
    );
    assert!(
        cheb <= 0.6 * jacobi,
        "chebyshev: {cheb:.1} density iterations per step against jacobi's {jacobi:.1}"
    );
}

/// `dfsph_linear_solver = twolevel` holds the tank (the bars of [`resting_column`]) at H/dp = 12
/// and 24 in at most 3 density iterations per step at both: the coarse correction takes the
/// column's level, so the count does not grow with the resolution (measured, 2-core VM: 2.1 and
/// 2.0; Jacobi 20.6 and 25.2).
#[test]
fn twolevel_holds_the_column_in_a_few_iterations_at_every_resolution() {
    let twolevel = [("dfsph_linear_solver", ParamValue::String("twolevel".into()))];
    for res in [12, 24] {
        let its = resting_column(res, &twolevel);
        assert!(
            its <= 3.0,
            "H/dp = {res}: {its:.1} density iterations per step"
        );
    }
}

#[test]
fn a_resting_column_holds_its_pressure_at_every_step_and_resolution() {
    let iterations: Vec<f64> = [12usize, 24]
        .into_iter()
        .map(|res| resting_column(res, &[]))
        .collect();
    assert!(
        iterations[1] <= 2.2 * iterations[0],
        "density iterations grow faster than the resolution: {:.1} at H/dp = 12, {:.1} at 24",
        iterations[0],
        iterations[1]
    );
}

/// The speeds of the resting tank at H/dp = `res` over its last 0.5 s to `t_end`: (RMS over the
/// particles and those steps, the largest at the end) over √(gH).
fn resting_speeds(res: usize, extra: &[(&str, ParamValue)], t_end: f64) -> (f64, f64) {
    let mut sim = resting_tank(res, extra);
    assert_eq!(sim.time(), 0.0, "the settle phase leaves the clock at 0");
    assert_eq!(
        sim.steps(),
        0,
        "the settle phase leaves the step count at 0"
    );
    let from = t_end - 0.5;
    let (mut sum2, mut count, mut vmax) = (0.0f64, 0usize, 0.0f64);
    sim.run_until(t_end, |s, st| {
        if st.t + 2.0 * st.dt >= from {
            s.request_frame();
        }
        if st.t >= from {
            let f = s.frame();
            vmax = 0.0;
            for v in &f.vel[..f.n] {
                let v = v.truncate().length() as f64;
                sum2 += v * v;
                vmax = vmax.max(v);
            }
            count += f.n;
        }
    })
    .expect("runs");
    let u = (9.81 * hydrostatic::HEIGHT).sqrt();
    ((sum2 / count as f64).sqrt() / u, vmax / u)
}

#[test]
fn a_settled_tank_starts_closer_to_rest() {
    let solve = ("dfsph_linear_solver", ParamValue::String("twolevel".into()));
    let (rms0, max0) = resting_speeds(12, std::slice::from_ref(&solve), 2.0);
    let (rms1, max1) = resting_speeds(12, &[solve, ("settle_time", ParamValue::Double(1.0))], 2.0);
    eprintln!(
        "H/dp = 12 over 2 s: RMS {rms0:.5} -> {rms1:.5}, max {max0:.5} -> {max1:.5} sqrt(gH)"
    );
    assert!(
        rms1 <= 0.6 * rms0 && max1 < max0,
        "settling for 1 s did not calm the tank: RMS speed {rms0:.5} -> {rms1:.5}, largest {max0:.5} -> {max1:.5} sqrt(gH)"
    );
}
