use sph_fluid::validate::{CaseConfig, hydrostatic};
use sph_fluid::{Method, ParamValue};
fn main() {
    let res: usize = std::env::var("R").ok().and_then(|s| s.parse().ok()).unwrap_or(10);
    let m = if std::env::var("W").is_ok() {Method::Wcsph} else {Method::Dfsph};
    let cfg = CaseConfig::new(m, res);
    let mut sc = hydrostatic::scene(&cfg);
    if let Ok(v) = std::env::var("VISC") { sc.params.viscosity = v.parse().unwrap(); }
    if let Ok(v) = std::env::var("DTMAX") { sc.params.dt_max = v.parse().unwrap(); }
    if let Ok(v) = std::env::var("MINIT") { sc.params.dfsph_min_iterations = v.parse().unwrap(); }
    let mut sim = sph_fluid::Simulation::new(sc);
    let _ = ParamValue::Bool(true);
    let mut k = 0;
    while sim.time() < 1.0 {
        let st = sim.step().unwrap();
        k += 1;
        if std::env::var("LOW").is_ok() && st.escapes > 0 { println!("step {k} t {:.3} esc {}", st.t, st.escapes); low(&sim); if k > 150 { break; } }
        if k % 20 == 0 {
            let p = sim.particles();
            let ke: f64 = (0..p.n).map(|i| p.vel[i].truncate().length_squared() as f64).sum::<f64>() / p.n as f64;
            println!("t {:.3} dt {:.1e} vmax {:.4} vrms {:.4} it {}/{} err {:.4} esc {}", st.t, st.dt, st.v_max, ke.sqrt(), st.divergence_iterations, st.density_iterations, st.density_error_pct, sim.totals.escapes);
        }
    }
}
#[allow(dead_code)]
fn low(sim: &sph_fluid::Simulation) {
    let p = sim.particles(); let c = sim.cpu();
    for i in 0..p.n { let x = p.pos[i]; let lo = x.x.min(x.y).min(x.z); let hi = (0.1 - x.x).min(0.1-x.y); if lo.min(hi) < 0.003 { println!("   low i {i} x {:?} v {:?} rho {:.1} alpha {:.3e} kappa {:.3} nbr {}", x, p.vel[i], c.density[i], c.alpha[i], p.kappa[i], c.nbr[i]); } }
}
