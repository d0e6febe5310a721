//! Interop tests against a real ROS 2 peer: rclpy (Kilted, Fast DDS) from the PyPI wheels in
//! `target/ros-venv`, with our `sph_fluid_msgs` built into `target/sph_fluid_msgs` (both made by
//! `tests/run.sh`). Each case runs `tests/interop/harness.sh` (start the node, run one rclpy
//! script, stop the node, look for panics) inside its own network namespace that holds only
//! loopback with multicast routed on it, with a ROS_DOMAIN_ID of its own. A missing peer FAILS
//! (it does not skip). Cases run one at a time: the machine has two cores.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn require(path: &Path, what: &str) {
    assert!(
        path.exists(),
        "{what} missing at {}: run tests/run.sh (it installs the rclpy peer and builds sph_fluid_msgs)",
        path.display()
    );
}

/// Runs one rclpy script against a node started with `node_args`, in a fresh network namespace.
fn case(domain: u16, script: &str, node: &str, node_args: &[&str]) {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let root = root();
    let venv = std::env::var("VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|_| root.join("target/ros-venv"));
    let msgs = std::env::var("MSGS")
        .map(PathBuf::from)
        .unwrap_or_else(|_| root.join("target/sph_fluid_msgs/install"));
    require(&venv.join("bin/python"), "the rclpy venv");
    require(
        &msgs.join("lib/python3.11/site-packages/sph_fluid_msgs"),
        "the built sph_fluid_msgs package",
    );
    let harness = root.join("tests/interop/harness.sh");
    let status = Command::new("unshare")
        .args(["-n", "bash", "-c"])
        .arg(
            "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && exec \"$0\" \"$@\"",
        )
        .arg(&harness)
        .arg(script)
        .args(node_args)
        .current_dir(&root)
        .env("SPH_NODE_BIN", env!("CARGO_BIN_EXE_sph_fluid_node"))
        .env("VENV", &venv)
        .env("MSGS", &msgs)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("SPH_NODE", node)
        .status()
        .expect("run unshare (util-linux) for a private network namespace");
    assert!(
        status.success(),
        "interop case {script} failed ({status}); its output is above"
    );
}

/// A lighter scene for the cases that do not need the full default: the default dam break at
/// 2 cm spacing (about 3 100 particles).
const LIGHT: &[&str] = &["--ros-args", "-p", "particle_spacing:=0.02"];
/// The embedded default scene at its full 1 cm (25 000 particles) on every backend.
const FULL: &[&str] = &["--ros-args", "-p", "particle_spacing:=0.01"];

/// The default scene at its full size (on a machine without a GPU it would otherwise run at
/// 2 cm): 25 000 particles, more than the cloud's cap.
#[test]
fn cloud_from_the_default_node() {
    case(101, "test_cloud.py", "/sph_fluid", FULL);
}

/// SIGINT and SIGTERM each end the node in ≤ 1 s in the middle of a long first step (the
/// default scene at full size on the CPU backend).
#[test]
fn sigint_ends_the_node_during_a_step() {
    case(
        121,
        "test_signals.py",
        "/sig_int",
        &[
            "--ros-args",
            "-r",
            "__node:=sig_int",
            "-p",
            "backend:=cpu",
            "-p",
            "particle_spacing:=0.01",
        ],
    );
}

#[test]
fn sigterm_ends_the_node_during_a_step() {
    case(
        122,
        "test_signals.py",
        "/sig_term",
        &[
            "--ros-args",
            "-r",
            "__node:=sig_term",
            "-p",
            "backend:=cpu",
            "-p",
            "particle_spacing:=0.01",
        ],
    );
}

/// pause and reset answer within 100 ms in the middle of a long step (the default scene at full
/// size on the CPU backend): the step is interrupted at its next pass and taken again after the command.
#[test]
fn pause_and_reset_answer_during_a_step() {
    case(
        123,
        "test_control_latency.py",
        "/sph_fluid",
        &[
            "--ros-args",
            "-p",
            "backend:=cpu",
            "-p",
            "particle_spacing:=0.01",
        ],
    );
}

/// `--lifecycle`: the standard lifecycle_msgs services and events, driven as `ros2 lifecycle`
/// does; clouds only while active.
#[test]
fn a_managed_node_follows_the_lifecycle() {
    case(
        124,
        "test_lifecycle.py",
        "/sph_fluid",
        &["--lifecycle", "--ros-args", "-p", "particle_spacing:=0.02"],
    );
}

/// `fluid/fill_levels` for a scene with a region (the shipped nozzle_fill.yaml).
#[test]
fn fill_levels_of_the_scenes_regions() {
    case(
        125,
        "test_fill_levels.py",
        "/sph_fluid",
        &[
            "--scene",
            "launch_scripts/scenes/nozzle_fill.yaml",
            "--ros-args",
            "-p",
            "particle_spacing:=0.02",
        ],
    );
}

/// `fluid/bodies/box/wrench` (the obstacle's name) for a box under water (the shipped buoyancy.yaml): the
/// buoyancy, with the cloud's frame and stamp.
#[test]
fn a_submerged_box_reports_its_wrench() {
    case(
        127,
        "test_wrench.py",
        "/sph_fluid",
        &[
            "--scene",
            "launch_scripts/scenes/buoyancy.yaml",
            "--ros-args",
            "-p",
            "particle_spacing:=0.02",
        ],
    );
}

/// A 100 000-point cloud at 10 Hz reaches a stock rclpy subscriber at the default socket
/// buffers whole, in tiles, and again within 1 s after the subscriber was stopped for 2 s (the
/// rates against an rclpy publisher are a benchmark: docs/ros.md).
#[test]
fn a_large_cloud_arrives_whole_at_the_default_buffers() {
    case(
        128,
        "test_large_cloud.py",
        "/sph_fluid",
        &[
            "--scene",
            "tests/interop/large_cloud_100k.yaml",
            "--ros-args",
            "-p",
            "cloud_max_points:=0",
            "-p",
            "publish_rate:=10",
        ],
    );
}

/// `cloud_mode = surface`: the free surface only, and the switch at run time.
#[test]
fn a_surface_cloud_of_the_default_scene() {
    case(
        126,
        "test_surface_cloud.py",
        "/sph_fluid",
        &[
            "--ros-args",
            "-p",
            "particle_spacing:=0.02",
            "-p",
            "cloud_mode:=surface",
        ],
    );
}

#[test]
fn stats_and_diagnostics() {
    case(102, "test_stats.py", "/sph_fluid", LIGHT);
}

#[test]
fn parameters_list_get_set_describe() {
    case(
        103,
        "test_params.py",
        "/sph_fluid",
        &[
            "--ros-args",
            "-p",
            "particle_spacing:=0.02",
            "-p",
            "dfsph_max_iterations:=25",
            "-p",
            "gravity:=[0,0,-9]",
        ],
    );
}

#[test]
fn emitters_reset_and_pause() {
    case(
        104,
        "test_emitters.py",
        "/sph_fluid",
        &[
            "--ros-args",
            "-p",
            "particle_spacing:=0.02",
            "-p",
            "cloud_max_points:=0",
        ],
    );
}

#[test]
fn names_remaps_and_params_file() {
    case(
        105,
        "test_names.py",
        "/sim/fluid",
        &[
            "--ros-args",
            "-r",
            "__node:=fluid",
            "-r",
            "__ns:=/sim",
            "-r",
            "fluid/stats:=/custom/stats",
            "--params-file",
            "tests/interop/names_params.yaml",
            "-p",
            "particle_spacing:=0.02",
        ],
    );
}

#[test]
fn recording_with_rosbags_and_built_in() {
    case(
        106,
        "test_record.py",
        "/sph_fluid",
        &[
            "--record",
            "$SPH_WORK/bag",
            "--ros-args",
            "-p",
            "particle_spacing:=0.02",
        ],
    );
}

#[test]
fn robustness_under_parameter_load() {
    case(107, "test_robustness.py", "/sph_fluid", LIGHT);
}

#[test]
fn clock_driven_by_the_node() {
    case(
        108,
        "test_clock.py",
        "/sph_fluid",
        &[
            "--ros-args",
            "-p",
            "particle_spacing:=0.02",
            "-p",
            "publish_clock:=true",
            "-p",
            "use_sim_time:=true",
        ],
    );
}

#[test]
fn sim_time_from_an_external_clock() {
    case(109, "test_sim_time.py", "/sph_fluid", LIGHT);
}

#[test]
fn rosout_logging() {
    case(110, "test_rosout.py", "/sph_fluid", LIGHT);
}

/// The node on the GPU backend (lavapipe here and in CI: `tests/gpu_env.sh` exports
/// WGPU_BACKEND=vulkan; a missing adapter makes the node exit, and the case fails).
#[test]
fn node_on_the_gpu_backend() {
    case(
        111,
        "test_gpu_node.py",
        "/sph_fluid",
        &[
            "--ros-args",
            "-p",
            "particle_spacing:=0.02",
            "-p",
            "backend:=gpu",
        ],
    );
}
