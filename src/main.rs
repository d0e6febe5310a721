//! `sph_fluid_node`: the ROS 2 node. With no arguments it simulates the embedded default scene
//! (a dam break) and publishes it on `/fluid/particles`. See `sph_fluid_node --help` and the
//! README's ROS section.

use sph_fluid::ros::{args::Severity, logging, node};

fn main() -> std::process::ExitCode {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    // Logging first (stderr until the node exists), at --log-level if it parses, under the node's
    // final name (namespace included) from the first line on.
    let ros = sph_fluid::ros::args::RosArgs::parse(argv.clone(), node::NODE_NAME).ok();
    let level = ros
        .as_ref()
        .and_then(|a| a.log_level)
        .unwrap_or(Severity::Info);
    logging::init(level);
    if let Some(name) = ros.and_then(|a| node::node_name(&a, node::NODE_NAME).ok()) {
        logging::set_name(node::logger_name(&name));
    }
    let cfg = match node::configure(argv) {
        Ok(c) => c,
        Err(node::NodeError::Help(text)) => {
            print!("{text}");
            return std::process::ExitCode::SUCCESS;
        }
        Err(e) => {
            eprintln!("sph_fluid_node: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    if cfg.app.print_params {
        print!("{}", sph_fluid::ros::store::params_yaml(cfg.table.store()));
        return std::process::ExitCode::SUCCESS;
    }
    if cfg.app.check {
        if let Some(w) = node::cloud_size_warning(&cfg.table.store().node, cfg.scene.capacity) {
            eprintln!("warning: {w}");
        }
        println!(
            "configuration ok: {} particles, capacity {}",
            cfg.scene.positions.len(),
            cfg.scene.capacity
        );
        return std::process::ExitCode::SUCCESS;
    }
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("sph_fluid_node: cannot start the runtime: {e}");
            return std::process::ExitCode::FAILURE;
        }
    };
    match rt.block_on(node::run(cfg)) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sph_fluid_node: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
