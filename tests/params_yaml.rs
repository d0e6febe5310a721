//! `launch_scripts/params/sph_fluid.yaml` documents every parameter at its default: it must be
//! what `sph_fluid_node --print-params` prints, and it must load back as start-up overrides.

use sph_fluid::ros::{node, store};

#[test]
fn params_file_is_current_and_loads() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/launch_scripts/params/sph_fluid.yaml"
    );
    let cfg = node::configure(Vec::new()).expect("default configuration");
    let want = store::params_yaml(cfg.table.store());
    let have = std::fs::read_to_string(path).expect("params file");
    assert!(
        have == want,
        "{path} is stale: regenerate with `cargo run --release -- --print-params > launch_scripts/params/sph_fluid.yaml`"
    );
    let cfg = node::configure(vec![
        "--ros-args".into(),
        "--params-file".into(),
        path.into(),
    ])
    .expect("the file loads");
    assert_eq!(
        store::params_yaml(cfg.table.store()),
        want,
        "loading the defaults changes nothing"
    );
}

#[test]
fn bad_overrides_fail_before_dds() {
    for (args, want) in [
        (vec!["--ros-args", "-p", "viscosity:=7"], "out of range"),
        (vec!["--ros-args", "-p", "no_such:=1"], "not declared"),
        (
            vec![
                "--ros-args",
                "-p",
                "emitters:=[a]",
                "-p",
                "emitters.a.position:=[9,9,9]",
            ],
            "outside the domain",
        ),
        (vec!["--scene", "/nonexistent.yaml"], "nonexistent"),
        (vec!["--bogus"], "unknown argument"),
        (
            vec!["--ros-args", "-p", "backend:=tpu"],
            "not one of: auto, gpu, cpu",
        ),
    ] {
        let err = node::configure(args.iter().map(|s| s.to_string()).collect())
            .err()
            .map(|e| e.to_string());
        assert!(
            err.as_deref().is_some_and(|e| e.contains(want)),
            "{args:?}: {err:?}"
        );
    }
}

#[test]
fn scenes_in_launch_scripts_load() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/launch_scripts/scenes");
    for f in ["dam_break.yaml", "nozzle_fill.yaml", "obstacles.yaml"] {
        let path = format!("{dir}/{f}");
        let cfg = node::configure(vec!["--scene".into(), path.clone()])
            .unwrap_or_else(|e| panic!("{path}: {e}"));
        assert!(!cfg.scene.positions.is_empty(), "{f}");
        if f == "nozzle_fill.yaml" {
            assert_eq!(cfg.table.store().emitter_names(), vec!["nozzle"]);
            assert_eq!(cfg.table.store().sinks().len(), 1);
        }
        if f == "obstacles.yaml" {
            assert_eq!(cfg.scene.file.obstacles.len(), 2);
        }
    }
}

#[test]
fn big_cloud_warning_names_the_sysctl() {
    let cfg = node::configure(Vec::new()).expect("default configuration");
    let s = &cfg.table.store().node;
    assert_eq!(
        node::cloud_size_warning(s, cfg.scene.capacity),
        None,
        "the default cloud fits a stock receiver"
    );
    let cfg = node::configure(vec![
        "--ros-args".into(),
        "-p".into(),
        "cloud_max_points:=0".into(),
    ])
    .expect("valid");
    let w =
        node::cloud_size_warning(&cfg.table.store().node, cfg.scene.capacity).expect("a warning");
    assert!(
        w.contains("sudo sysctl -w net.core.rmem_max=33554432 net.core.rmem_default=33554432"),
        "{w}"
    );
}
