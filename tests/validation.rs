//! The validation cases at CI resolution on the CPU backend, against the bars of issue 2
//! (PHYSICS.md "Targets": the CI bars are looser than the goals, which the README reports at
//! higher resolution).

use sph_fluid::Method;
use sph_fluid::validate::{CaseConfig, dam_break, hydrostatic};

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
    // SPH runs ahead of the experiment, whose gate took time to lift: the stated shift helps
    assert!(
        r.front_error_mean_shifted_pct < r.front_error_mean_pct,
        "shifted {} % against unshifted {} %",
        r.front_error_mean_shifted_pct,
        r.front_error_mean_pct
    );
    assert!(
        r.front_error_mean_pct <= 10.0,
        "mean front error {} %",
        r.front_error_mean_pct
    );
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
