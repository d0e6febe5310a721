//! Runs a hydrostatic case for N steps on CPU and GPU and prints both statistics.
use sph_fluid::Method;
use sph_fluid::choice::{BackendChoice, make_backend};
use sph_fluid::solver::Simulation;
use sph_fluid::validate::{CaseConfig, dam_break};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let method = Method::parse(args.get(1).map_or("dfsph", |s| s.as_str())).expect("method");
    let steps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(50);
    let res: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(10);
    let cfg = CaseConfig::new(method, res);
    for choice in [BackendChoice::Cpu, BackendChoice::Gpu] {
        let mut sim =
            Simulation::try_with_backend(dam_break::scene(&cfg), |s, p| make_backend(choice, s, p))
                .expect("backend");
        let t0 = std::time::Instant::now();
        let mut it = 0;
        for _ in 0..steps {
            let st = sim.step().expect("step");
            it += st.density_iterations + st.divergence_iterations;
        }
        let wall = t0.elapsed().as_secs_f64();
        let f = sim.frame().clone();
        let n = f.n;
        let rho: f64 = f.density.iter().map(|&x| x as f64).sum::<f64>() / n as f64;
        let ke: f64 = f
            .vel
            .iter()
            .map(|v| v.truncate().length_squared() as f64)
            .sum::<f64>();
        let front = f.pos.iter().map(|p| p.x).fold(f32::MIN, f32::max);
        println!(
            "{:?}: n={n} t={:.4} mean_rho={rho:.4} ke={ke:.6e} front={front:.5} iters={it} wall={wall:.2}s",
            choice,
            sim.time()
        );
    }
}
