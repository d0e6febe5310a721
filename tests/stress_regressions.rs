//! Every stress failure found, as a test named after its seed (`sph_bench stress --cases 1
//! --seed S` reproduces it). Open ones are `#[ignore]`d with the reason and the place the fix
//! belongs; remove the `ignore` with the fix.

use sph_fluid::Simulation;
use sph_fluid::bench::stress::{generate, run_case_caught};

fn check(seed: u64) {
    let r = run_case_caught(&generate(seed), &Simulation::new);
    assert!(r.failures.is_empty(), "seed {seed}: {:?}", r.failures);
}

#[test]
#[ignore = "open, reported to the lead: a sphere poking through the x-max wall; integrate.rs clamps to the domain before projecting out of obstacles, so the projection leaves a particle 0.028 dp outside the domain (src/cpu)"]
fn seed_59() {
    check(59);
}

#[test]
#[ignore = "open, reported to the lead: two boxes, one touching the y-max and x-min walls; a particle stays 0.022 dp inside a box after the one-pass obstacle projection (src/cpu/integrate.rs)"]
fn seed_115() {
    check(115);
}

#[test]
#[ignore = "open, reported to the lead: two boxes; a particle 0.014 dp inside a box after the one-pass obstacle projection (src/cpu/integrate.rs)"]
fn seed_124() {
    check(124);
}

#[test]
#[ignore = "open, reported to the lead: a box touching the x-min wall, gravity flipped three times; a particle 0.021 dp inside it (src/cpu/integrate.rs)"]
fn seed_133() {
    check(133);
}

#[test]
#[ignore = "open, reported to the lead: wcsph -> seed at stiffness x0.1 under sideways gravity 12.6 m/s^2 reaches rho = 2.04 rho0 (bound 2) (seed method, src/cpu or solver.rs)"]
fn seed_182() {
    check(182);
}

#[test]
#[ignore = "open, reported to the lead: step 30 (t = 0.1550 s): a particle 0.015 dp inside an obstacle; the one-pass obstacle projection of the escape guard (src/cpu/integrate.rs)"]
fn seed_241() {
    check(241);
}

#[test]
#[ignore = "open, reported to the lead: step 52 (t = 0.2650 s): a particle 0.015 dp inside an obstacle; the one-pass obstacle projection of the escape guard (src/cpu/integrate.rs)"]
fn seed_272() {
    check(272);
}

#[test]
#[ignore = "open, reported to the lead: step 15 (t = 0.0800 s): a particle 0.016 dp inside an obstacle; the one-pass obstacle projection of the escape guard (src/cpu/integrate.rs)"]
fn seed_308() {
    check(308);
}

#[test]
#[ignore = "open, reported to the lead: step 58 (t = 0.2950 s): a particle 0.011 dp inside an obstacle; the one-pass obstacle projection of the escape guard (src/cpu/integrate.rs)"]
fn seed_359() {
    check(359);
}

#[test]
#[ignore = "open, reported to the lead: step 94 (t = 0.1623 s): a particle 0.014 dp outside the domain; the one-pass obstacle projection of the escape guard (src/cpu/integrate.rs)"]
fn seed_483() {
    check(483);
}

#[test]
#[ignore = "open, reported to the lead: step 70 (t = 0.3163 s): a particle 0.012 dp inside an obstacle; the one-pass obstacle projection of the escape guard (src/cpu/integrate.rs)"]
fn seed_509() {
    check(509);
}

#[test]
#[ignore = "open, reported to the lead: step 59 (t = 0.3000 s): a particle 0.031 dp inside an obstacle; the one-pass obstacle projection of the escape guard (src/cpu/integrate.rs)"]
fn seed_553() {
    check(553);
}

#[test]
#[ignore = "open, reported to the lead: step 24 (t = 0.1250 s): a particle 0.012 dp inside an obstacle; the one-pass obstacle projection of the escape guard (src/cpu/integrate.rs)"]
fn seed_575() {
    check(575);
}

#[test]
#[ignore = "open, reported to the lead: step 105 (t = 0.3229 s): a particle 0.032 dp outside the domain; the one-pass obstacle projection of the escape guard (src/cpu/integrate.rs)"]
fn seed_583() {
    check(583);
}

#[test]
#[ignore = "open, reported to the lead: step 53 (t = 0.2700 s): a particle 0.016 dp inside an obstacle; the one-pass obstacle projection of the escape guard (src/cpu/integrate.rs)"]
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
