//! Every stress failure found, as a test named after its seed (`sph_bench stress --cases 1
//! --seed S` reproduces it). Open ones are `#[ignore]`d with the reason and the place the fix
//! belongs; remove the `ignore` with the fix.

use sph_bench::stress::{Limits, generate, run_case_caught};
use sph_fluid::Simulation;

fn check(seed: u64) {
    let r = run_case_caught(&generate(seed), &Simulation::new, &Limits::default());
    assert!(r.failures.is_empty(), "seed {seed}: {:?}", r.failures);
}

#[test]
fn seed_59() {
    check(59);
}

#[test]
fn seed_115() {
    check(115);
}

#[test]
fn seed_124() {
    check(124);
}

#[test]
fn seed_133() {
    check(133);
}

#[test]
fn seed_182() {
    check(182);
}

#[test]
fn seed_241() {
    check(241);
}

#[test]
fn seed_272() {
    check(272);
}

#[test]
fn seed_308() {
    check(308);
}

#[test]
fn seed_359() {
    check(359);
}

#[test]
fn seed_483() {
    check(483);
}

#[test]
fn seed_509() {
    check(509);
}

#[test]
fn seed_553() {
    check(553);
}

#[test]
fn seed_575() {
    check(575);
}

#[test]
fn seed_583() {
    check(583);
}

#[test]
fn seed_975() {
    check(975);
}

/// The first 20 seeds of the CI run (`--seed 1`) pass.
#[test]
fn ci_seeds_pass() {
    for seed in 1..=20 {
        check(seed);
    }
}

/// Found by `sph_bench stress --cases 1000 --seed 1001` (2026-12-17): a 4.6 m/s nozzle in a
/// small tank on the seed method, then a switch to WCSPH at step 67, reached 2.045 ρ0. The
/// seed's time step now includes the flow speed (0.25 h / (√k + v_max)).
#[test]
fn seed_1383() {
    check(1383);
}

/// Found by `sph_bench stress --cases 1000 --seed 30001` (2026-12-18): a DFSPH nozzle at
/// cfl 0.8 whose new layers were placed into splash coming back from an obstacle reached 30 ρ0.
/// Emitted particles now keep 0.9 dp from existing ones (`physics::EMIT_CLEARANCE`, was 0.7).
#[test]
fn seed_30253() {
    check(30253);
}

/// Found by the same range: a 3.2 m/s WCSPH nozzle 0.7 dp from a wall; its second layer was
/// placed 0.7 dp from the first one's rebound and the overlap's pressure made kinetic energy
/// 1.8× its budget. Fixed by the same clearance.
#[test]
fn seed_30980() {
    check(30980);
}

/// Found on 2026-12-25 by seeds 1–2000 (the first failure of that range since 2026-12-18; it
/// failed with every linear solve). A particle alone in a 0.86-dp slot between the domain's
/// y_min wall and a box obstacle's lower face (no fluid neighbour, 20 wall neighbours whose
/// gradients cancel) had a DFSPH denominator of 1e-3 (α 23 000× the bulk's). In the divergence
/// solve its κ, extrapolated by the walls it shares with the other lone particles under the
/// box, drove them and itself to 150 m/s and beyond at every dt tried. Fixed by the
/// denominator's floor (`physics::ALPHA_FLOOR`).
#[test]
fn seed_1674() {
    check(1674);
}
