use sph_fluid::validate::{CaseConfig, hydrostatic};
use sph_fluid::Method;
fn main() {
    let r: usize = std::env::var("R").ok().and_then(|s| s.parse().ok()).unwrap_or(10);
    let mut sc = hydrostatic::scene(&CaseConfig::new(Method::Dfsph, r)); if let Ok(v) = std::env::var("VISC") { sc.params.viscosity = v.parse().unwrap(); } if let Ok(v) = std::env::var("XSPH") { sc.params.xsph = v.parse().unwrap(); } if let Ok(v) = std::env::var("DTMAX") { sc.params.dt_max = v.parse().unwrap(); }
    let mut sim = sph_fluid::Simulation::new(sc);
    let mut k = 0;
    while sim.time() < 2.0 {
        let st = sim.step().unwrap(); k += 1;
        if k % 25 == 0 {
            let f = sim.frame();
            let (mut im, mut vm) = (0, 0.0f32); let mut ke = 0.0f64;
            for i in 0..f.n { let v = f.vel[i].truncate().length(); ke += (v*v) as f64; if v > vm { vm = v; im = i; } }
            println!("t {:.2} vmax {:.4} vrms {:.4} at {:.3?} nbr {} it {}/{}", st.t, vm, (ke/f.n as f64).sqrt(), f.pos[im].truncate(), f.nbr[im], st.divergence_iterations, st.density_iterations);
        }
    }
}
