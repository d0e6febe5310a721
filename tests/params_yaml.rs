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
        (
            vec!["--strict-params", "--ros-args", "-p", "no_such:=1"],
            "not declared",
        ),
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
    for f in [
        "dam_break.yaml",
        "nozzle_fill.yaml",
        "obstacles.yaml",
        "buoyancy.yaml",
    ] {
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
    let every = |extra: &[&str]| {
        let mut args = vec![
            "--ros-args".to_string(),
            "-p".into(),
            "cloud_max_points:=0".into(),
        ];
        for a in extra {
            args.extend(["-p".to_string(), a.to_string()]);
        }
        node::configure(args).expect("valid")
    };
    let cfg = every(&[]);
    assert_eq!(
        node::cloud_size_warning(&cfg.table.store().node, cfg.scene.capacity),
        None,
        "every particle, in tiles"
    );
    let cfg = every(&["cloud_tile_bytes:=200000"]);
    assert!(node::cloud_size_warning(&cfg.table.store().node, cfg.scene.capacity).is_some());
    let cfg = every(&["cloud_tile_bytes:=0"]);
    let w =
        node::cloud_size_warning(&cfg.table.store().node, cfg.scene.capacity).expect("a warning");
    assert!(
        w.contains("sudo sysctl -w net.core.rmem_max=33554432 net.core.rmem_default=33554432")
            && w.contains("cloud_tile_bytes:=64000"),
        "{w}"
    );
}

/// A params file shared by a whole stack: `/**` keys for other nodes (`robot_radius`) are
/// ignored, as rclcpp ignores them, while the node's own keys in the same file apply;
/// `--strict-params` rejects the foreign key.
#[test]
fn a_shared_params_file_with_foreign_keys_starts_the_node() {
    let dir = std::env::temp_dir().join(format!("sph-shared-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("stack.yaml");
    std::fs::write(
        &path,
        "/**:\n  ros__parameters:\n    robot_radius: 0.3\n    use_sim_time: false\n    viscosity: 0.002\n",
    )
    .expect("write");
    let file = path.to_str().expect("utf-8").to_string();
    let args = |strict: bool| {
        let mut a: Vec<String> = Vec::new();
        if strict {
            a.push("--strict-params".into());
        }
        a.extend(["--ros-args".into(), "--params-file".into(), file.clone()]);
        a
    };
    let cfg = node::configure(args(false)).expect("foreign keys are ignored");
    assert_eq!(cfg.table.store().fluid.viscosity, 0.002, "own keys apply");
    let err = node::configure(args(true)).err().map(|e| e.to_string());
    assert!(
        err.as_deref()
            .is_some_and(|e| e.contains("robot_radius") && e.contains("not declared")),
        "{err:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--help` is the whole map: every option the parser takes and every parameter with its default.
#[test]
fn help_lists_every_option_and_parameter() {
    let err = node::configure(vec!["--help".into()]).err();
    let Some(node::NodeError::Help(text)) = err else {
        panic!("--help gives the help text, got {err:?}");
    };
    for opt in [
        "--scene",
        "--record",
        "--run-secs",
        "--check",
        "--print-params",
        "--strict-params",
        "--params-file",
        "--log-level",
    ] {
        assert!(text.contains(opt), "--help lacks {opt}");
    }
    let specs = sph_fluid::params::FLUID_PARAMS
        .iter()
        .chain(store::NODE_PARAMS.iter());
    for spec in specs {
        assert!(
            text.contains(&format!("  {} ", spec.name)),
            "--help lacks {}",
            spec.name
        );
    }
}

/// The embedded default scene runs at 2 cm on the CPU backend unless the user chose a spacing
/// (an override or a scene file); the parameter then says so.
#[test]
fn the_default_scene_runs_coarser_on_the_cpu_unless_a_spacing_was_chosen() {
    use sph_fluid::choice::BackendChoice;
    use sph_fluid::ros::config::CPU_DEFAULT_SPACING;
    let mut cfg = node::configure(Vec::new()).expect("default configuration");
    assert_eq!(cfg.scene.positions.len(), 25_000);
    assert!(
        !cfg.fit_to_backend(BackendChoice::Gpu).expect("fits"),
        "the GPU backend keeps the full size"
    );
    assert_eq!(cfg.scene.positions.len(), 25_000);
    assert!(
        cfg.fit_to_backend(BackendChoice::Cpu).expect("fits"),
        "the embedded scene is coarsened"
    );
    assert_eq!(
        cfg.table.store().fluid.particle_spacing,
        CPU_DEFAULT_SPACING
    );
    let n = cfg.scene.positions.len();
    assert!((2_000..5_000).contains(&n), "{n} particles at 2 cm");
    let emitter_room = cfg.table.store().node.emitter_capacity;
    assert_eq!(
        cfg.scene.capacity,
        n + emitter_room,
        "the capacity follows the count"
    );
    assert!(
        !cfg.fit_to_backend(BackendChoice::Cpu).expect("fits"),
        "once only"
    );
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/launch_scripts/scenes/dam_break.yaml"
    );
    for args in [
        vec!["--ros-args", "-p", "particle_spacing:=0.01"],
        vec!["--scene", scene],
    ] {
        let mut cfg =
            node::configure(args.iter().map(|s| s.to_string()).collect()).expect("configuration");
        assert!(
            !cfg.fit_to_backend(BackendChoice::Cpu).expect("fits"),
            "{args:?}: kept as chosen"
        );
        assert_eq!(cfg.scene.positions.len(), 25_000, "{args:?}");
        assert_eq!(cfg.table.store().fluid.particle_spacing, 0.01, "{args:?}");
    }
}
