use sph_fluid::validate::{CaseConfig, hydrostatic};
use sph_fluid::Method;
fn main() {
    let cfg = CaseConfig::new(if std::env::var("W").is_ok() {Method::Wcsph} else {Method::Dfsph}, 10);
    let mut sim = sph_fluid::Simulation::new(hydrostatic::scene(&cfg));
    println!("n {} nb {}", sim.particles().n, sim.statics().boundary.len());
    for s in 0..(std::env::var("NS").ok().and_then(|s| s.parse().ok()).unwrap_or(40)) {
        let st = sim.step().unwrap(); let pp = sim.particles(); let (mut im, mut vm) = (0, 0.0f32); for i in 0..pp.n { let v = pp.vel[i].truncate().length(); if v > vm { vm = v; im = i; } } let xm = pp.pos[im];
        let c = sim.cpu();
        let n = sim.particles().n;
        let dmin = c.density[..n].iter().cloned().fold(f32::MAX, f32::min);
        let dmax = c.density[..n].iter().cloned().fold(0.0, f32::max);
        let amin = c.alpha[..n].iter().cloned().fold(f32::MAX, f32::min);
        let amax = c.alpha[..n].iter().cloned().fold(0.0, f32::max);
        println!("step {s} dt {:.2e} rho [{dmin:.1},{dmax:.1}] alpha [{amin:.3e},{amax:.3e}] it {}/{} err {:.4}/{:.4} vmax {:.3} esc {}", st.dt, st.divergence_iterations, st.density_iterations, st.divergence_error_pct, st.density_error_pct, st.v_max, st.escapes); println!("   vmax at {:?} nbr {} rho {}", xm, sim.cpu().nbr[im], sim.cpu().density[im]);
    }
}
