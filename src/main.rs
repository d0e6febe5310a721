//! `sph_fluid_node`: runs the solver on a scene (the embedded default dam break when no scene is
//! given) and logs what it does. The ROS 2 interface (PointCloud2, parameter services) is added
//! by the ROS node issue; until then this binary publishes nothing and says so.

use anyhow::{Context, Result};
use sph_fluid::{Scene, Simulation};
use std::time::Instant;

fn main() -> Result<()> {
    let mut scene_path = None;
    let mut duration = f64::INFINITY;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--scene" => scene_path = Some(args.next().context("--scene needs a file")?),
            "--duration" => duration = args.next().context("--duration needs seconds")?.parse()?,
            "--ros-args" => break,
            "-h" | "--help" => {
                println!("sph_fluid_node [--scene FILE.yaml] [--duration SIM_SECONDS]");
                return Ok(());
            }
            other => anyhow::bail!("unknown argument `{other}` (try --help)"),
        }
    }
    let scene = match &scene_path {
        Some(p) => Scene::load(p)?,
        None => Scene::default_scene(),
    };
    let name = if scene.file.name.is_empty() {
        "unnamed".to_string()
    } else {
        scene.file.name.clone()
    };
    let mut sim = Simulation::new(scene);
    eprintln!(
        "sph_fluid_node: scene `{name}`, {} particles ({} boundary), solver {}, backend {}; \
         no ROS interface yet: nothing is published",
        sim.len(),
        sim.statics().boundary.len(),
        sim.params().solver,
        sim.backend_name()
    );
    let start = Instant::now();
    let mut last = Instant::now();
    while sim.time() < duration {
        let st = sim.step()?;
        if last.elapsed().as_secs_f64() >= 1.0 || sim.time() >= duration {
            last = Instant::now();
            eprintln!(
                "t = {:.4} s  steps {}  dt {:.2e} s  particles {}  iterations {}/{}  density error {:.3} %  \
                 v_max {:.3} m/s  step {:.1} ms  ({:.3}x real time)",
                st.t,
                st.steps,
                st.dt,
                st.particles,
                st.divergence_iterations,
                st.density_iterations,
                st.density_error_pct,
                st.v_max,
                st.wall_ms,
                st.t / start.elapsed().as_secs_f64()
            );
        }
    }
    Ok(())
}
