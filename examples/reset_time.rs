//! Wall time of `Simulation::reset` on the GPU backend (the node's `reset` service), for the
//! embedded default scene: `WGPU_BACKEND=vulkan cargo run --release --example reset_time`.

use std::time::Instant;

use sph_fluid::choice::{BackendChoice, make_backend};
use sph_fluid::scene::Scene;
use sph_fluid::solver::Simulation;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut sim = Simulation::try_with_backend(Scene::default_scene(), |s, p| {
        make_backend(BackendChoice::Gpu, s, p)
    })?;
    println!("{} particles on {}", sim.len(), sim.backend_description());
    for _ in 0..3 {
        sim.step()?;
    }
    for _ in 0..3 {
        let t = Instant::now();
        sim.reset()?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        println!("reset {ms:.1} ms, then on {}", sim.backend_name());
        sim.step()?;
    }
    Ok(())
}
