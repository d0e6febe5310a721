//! The bench subcommands end to end: `pareto --quick` writes a CSV with a row for every method
//! and case, a few stress cases pass, and `render` writes a PNG of the requested size.

use std::process::Command;

fn bench() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sph_bench"))
}

fn tmp(name: &str) -> String {
    let d = format!("{}/bench-tests/{name}", env!("CARGO_TARGET_TMPDIR"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

#[test]
fn pareto_quick_has_every_method_row() {
    let out = tmp("pareto");
    let o = bench()
        .args(["pareto", "--quick", "--json", "--out", &out])
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(format!("{out}/pareto.csv")).expect("pareto.csv");
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let mut expected = vec![
        ("dfsph", "tol=1%"),
        ("dfsph", "tol=0.1%"),
        ("dfsph", "tol=0.01%"),
        ("dfsph-twolevel", "tol=0.05%"),
        ("wcsph", "c0=10*v_max"),
        ("wcsph", "c0=20*v_max"),
        ("wcsph", "c0=40*v_max"),
        ("seed", "no cap"),
        ("seed", "cap=32"),
    ];
    if cfg!(feature = "salva") {
        expected.push(("salva3d", "tol=0.1%"));
    }
    for case in ["dam-break", "hydrostatic"] {
        for (m, s) in &expected {
            let r = rows
                .iter()
                .find(|r| r[0] == *m && r[1].starts_with(s) && r[3] == case)
                .unwrap_or_else(|| panic!("no row for {m} {s} {case} in\n{csv}"));
            let wall: f64 = r[7].parse().expect("wall_s");
            let per: f64 = r[9].parse().expect("wall_per_sim_s");
            assert!(wall > 0.0 && per > 0.0, "{r:?}");
            // the case's error metric is present and finite
            let col = if case == "dam-break" { 10 } else { 12 };
            let e: f64 = r[col]
                .parse()
                .unwrap_or_else(|_| panic!("metric missing: {r:?}"));
            assert!(e.is_finite() && e >= 0.0, "{r:?}");
        }
    }
    // one JSON object per row
    let stdout = String::from_utf8_lossy(&o.stdout);
    let objs: Vec<serde_json::Value> = stdout
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    assert_eq!(objs.len(), rows.len());
    for k in [
        "method",
        "settings",
        "backend",
        "resolution",
        "particles",
        "wall_s",
        "sim_s",
        "wall_per_sim_s",
    ] {
        assert!(objs.iter().all(|o| o.get(k).is_some()), "{k} missing");
    }
    let png = std::fs::metadata(format!("{out}/pareto.png")).expect("pareto.png");
    assert!(png.len() > 10_000);
    assert!(
        std::fs::read_to_string(format!("{out}/pareto.md"))
            .expect("md")
            .contains("| dam-break | dfsph |")
    );
}

/// A few cases pass with each DFSPH linear solver.
#[test]
fn stress_few_cases_pass() {
    for solver in ["auto", "jacobi", "twolevel"] {
        let o = bench()
            .args(["stress", "--cases", "6", "--seed", "1", "--json"])
            .args(["--linear-solver", solver])
            .output()
            .expect("runs");
        assert!(
            o.status.success(),
            "{solver}: {}\n{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json summary");
        assert_eq!(v["cases"], 6);
        assert_eq!(v["failures"], 0, "{solver}");
        assert!(v["steps"].as_u64().unwrap_or(0) > 100);
        assert!(v["worst"]["energy_ratio"].as_f64().is_some());
    }
}

#[test]
fn stress_failure_prints_seed_and_exits_nonzero() {
    // every known failure is fixed, so the failure path is driven by a bound no flow can meet:
    // kinetic energy at most a thousandth of its budget
    let o = bench()
        .args([
            "stress",
            "--cases",
            "1",
            "--seed",
            "3",
            "--energy-slack",
            "0.001",
            "--linear-solver",
            "twolevel",
        ])
        .output()
        .expect("runs");
    assert!(!o.status.success(), "a failing case must fail the run");
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("FAIL seed 3"), "{e}");
    assert!(e.contains("kinetic energy"), "{e}");
    assert!(
        e.contains(
            "reproduce: sph_bench stress --cases 1 --seed 3 --energy-slack 0.001 --linear-solver twolevel"
        ),
        "{e}"
    );
    let case = e
        .lines()
        .find_map(|l| l.strip_prefix("case: "))
        .expect("case JSON line");
    let v: serde_json::Value = serde_json::from_str(case).expect("case is JSON");
    assert_eq!(v["seed"], 3);
}

#[test]
fn render_writes_png_of_the_requested_size() {
    let dir = tmp("render");
    let scene = format!("{dir}/tank.yaml");
    std::fs::write(
        &scene,
        "name: tank\ndomain: {min: [0, 0, 0], max: [0.4, 0.1, 0.3]}\nparams: {particle_spacing: 0.02}\n\
         fluid_blocks: [{min: [0, 0, 0], max: [0.1, 0.1, 0.2]}]\nobstacles: [{type: sphere, center: [0.3, 0.05, 0.05], radius: 0.04}]\n",
    )
    .expect("scene");
    let png = format!("{dir}/tank.png");
    let o = bench()
        .args([
            "render", "--scene", &scene, "--time", "0.05", "--png", &png, "--size", "640x360",
            "--color", "pressure",
        ])
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(sph_bench::render::png_size(&png), Some((640, 360)));
    assert!(std::fs::metadata(&png).expect("png").len() > 2_000);
}

/// `scale --skip`: a feature costs its own stages and nothing else; switched off at run time it
/// leaves exactly the stages of the same scene without it (the timings are the benchmark's, not
/// asserted here).
#[test]
fn scale_skip_switched_off_features_run_no_stages() {
    let o = bench()
        .args([
            "scale",
            "--backend",
            "cpu",
            "--skip",
            "--sizes",
            "2000",
            "--solver",
            "wcsph",
            "--steps",
            "60",
            "--rounds",
            "1",
            "--json",
        ])
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON row"))
        .collect();
    let stages = |v: &str| -> i64 {
        rows.iter()
            .find(|r| r["variant"] == v)
            .unwrap_or_else(|| panic!("no {v} row"))["stages"]
            .as_i64()
            .expect("stages")
    };
    let base = stages("minimal");
    assert_eq!(stages("+viscosity"), base + 1);
    assert_eq!(stages("+surface_tension"), base + 2);
    assert_eq!(
        stages("+emitter"),
        base + 1,
        "a nozzle layer falls due within 60 steps (one per ~42 at this dt)"
    );
    assert_eq!(stages("+sink"), base + 1);
    assert_eq!(
        stages("+obstacle"),
        base,
        "an obstacle is geometry, not a stage"
    );
    assert_eq!(stages("+surface_flags"), base + 1);
    assert_eq!(stages("all"), base + 6);
    assert_eq!(stages("all, switched off"), base);
    for r in &rows {
        assert!(r["ms_per_step"].as_f64().expect("ms") > 0.0, "{r}");
    }
}

/// `sph_bench scale --backend cpu --sizes 2000 --solver dfsph` with `extra` arguments.
fn scale_dfsph_2000(extra: &[&str]) -> std::process::Output {
    bench()
        .args([
            "scale",
            "--backend",
            "cpu",
            "--sizes",
            "2000",
            "--solver",
            "dfsph",
        ])
        .args(extra)
        .output()
        .expect("runs")
}

/// The first JSON row of a successful `scale` run.
fn first_row(o: &std::process::Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    serde_json::from_str(out.lines().next().expect("a row")).expect("JSON")
}

/// `scale --salva` times salva3d on the same scene and reports the ratio.
#[cfg(feature = "salva")]
#[test]
fn scale_cpu_reports_the_salva3d_ratio() {
    let r = first_row(&scale_dfsph_2000(&[
        "--steps", "2", "--salva", "2", "--json",
    ]));
    let ours = r["ms_per_step"].as_f64().expect("ours");
    let theirs = r["salva_ms_per_step"].as_f64().expect("salva3d");
    let q = r["salva_ratio"].as_f64().expect("ratio");
    assert!(ours > 0.0 && theirs > 0.0);
    assert!((q - theirs / ours).abs() < 1e-9 * q.max(1.0), "{r}");
}

/// `scale --solver dfsph` times a developed flow by default: the row says from when and how fast
/// the fluid was moving there (the dam break is running; from rest nothing moves), with the
/// measured error and the real-time factor.
#[test]
fn scale_dfsph_times_the_developed_flow_by_default() {
    let developed = first_row(&scale_dfsph_2000(&["--steps", "2", "--json"]));
    let rest = first_row(&scale_dfsph_2000(&[
        "--steps", "2", "--json", "--from", "0",
    ]));
    assert_eq!(developed["from_s"].as_f64(), Some(0.3), "{developed}");
    assert_eq!(rest["from_s"].as_f64(), Some(0.0), "{rest}");
    let v = |r: &serde_json::Value| r["v_max_start"].as_f64().expect("v_max_start");
    assert!(
        v(&developed) > 0.5,
        "the wave runs at t = 0.3 s: {developed}"
    );
    assert_eq!(v(&rest), 0.0, "{rest}");
    for r in [&developed, &rest] {
        let rtf = r["sim_s_per_wall_s"].as_f64().expect("real-time factor");
        let ms = r["ms_per_step"].as_f64().expect("ms");
        assert!((rtf - r["dt_s"].as_f64().expect("dt") / (ms / 1e3)).abs() <= 1e-9 * rtf.max(1.0));
        assert!(
            r["measured_density_error_pct"].as_f64().expect("measured") > 0.0,
            "{r}"
        );
        assert!(r["solves_at_cap"].as_u64().is_some(), "{r}");
    }
    let o = scale_dfsph_2000(&["--salva", "1", "--from", "0.1"]);
    assert!(!o.status.success(), "salva3d is timed from rest only");
}
