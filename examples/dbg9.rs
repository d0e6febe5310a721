use sph_fluid::validate::{CaseConfig, hydrostatic};
use sph_fluid::Method;
fn main() {
    let res: usize = std::env::var("R").ok().and_then(|s| s.parse().ok()).unwrap_or(10);
    let t: f64 = std::env::var("T").ok().and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let m = Method::parse(&std::env::var("S").unwrap_or("dfsph".into())).unwrap();
    let cfg = CaseConfig::new(m, res);
    let mut sc = hydrostatic::scene(&cfg);
    if let Ok(v) = std::env::var("VISC") { sc.params.viscosity = v.parse().unwrap(); }
    let mut sim = sph_fluid::Simulation::new(sc);
    sim.run_until(t, |_, _| {}).unwrap();
    let p = sim.particles(); let c = sim.cpu(); let u = sim.uniforms(0.0);
    let dp = 0.2 / res as f32;
    for l in 0..res { let lo = l as f32 * dp; let sel: Vec<usize> = (0..p.n).filter(|&i| p.pos[i].z >= lo && p.pos[i].z < lo + dp).collect();
      if sel.is_empty() { continue; }
      let pm: f32 = sel.iter().map(|&i| c.pressure(&u, i)).sum::<f32>() / sel.len() as f32;
      let zm: f32 = sel.iter().map(|&i| p.pos[i].z).sum::<f32>() / sel.len() as f32;
      let rm: f32 = sel.iter().map(|&i| c.density[i]).sum::<f32>() / sel.len() as f32;
      let vm: f32 = sel.iter().map(|&i| p.vel[i].truncate().length()).fold(0.0, f32::max);
      println!("z {zm:.4} n {:4} p {pm:8.1} exact {:8.1} rho {rm:.1} vmax {vm:.4}", sel.len(), 1000.0*9.81*(0.2-zm)); }
    let r = hydrostatic::measure(&sim); println!("{}", serde_json::to_string(&r).unwrap());
}
