use sph_fluid::Scene;
fn main() {
    let solver = std::env::var("S").unwrap_or("dfsph".into());
    let g = std::env::var("G").unwrap_or("0".into());
    let mi = std::env::var("MI").unwrap_or("2".into());
    let tol = std::env::var("TOL").unwrap_or("0.05".into());
    let vx = std::env::var("VX").unwrap_or("0.3".into());
    let y = format!("domain: {{min: [0,0,0], max: [0.2,0.2,0.2]}}\nparams: {{particle_spacing: 0.02, solver: {solver}, viscosity: 0.0, gravity: [0,0,{g}], dt_max: 0.002, dfsph_min_iterations: {mi}, dfsph_max_density_error: {tol}, dfsph_max_divergence_error: {tol}}}\nfluid_blocks:\n  - {{min: [0,0,0], max: [0.2,0.2,0.1], velocity: [{vx},0.0,0]}}\n");
    let mut sim = sph_fluid::Simulation::new(Scene::from_yaml(&y).unwrap());
    for s in 0..1000 {
        let st = sim.step().unwrap();
        let p = sim.particles();
        let ke: f64 = (0..p.n).map(|i| p.vel[i].truncate().length_squared() as f64).sum::<f64>() * 0.5 / p.n as f64;
        let pe: f64 = (0..p.n).map(|i| p.pos[i].z as f64).sum::<f64>() * (-g.parse::<f64>().unwrap()) / p.n as f64;
        if s % 50 == 0 { let c = sim.cpu(); let rm: f32 = c.density[..p.n].iter().sum::<f32>() / p.n as f32; let rx = c.density[..p.n].iter().cloned().fold(0.0f32, f32::max); let zmax = p.pos[..p.n].iter().map(|x| x.z).fold(0.0f32, f32::max); let (mut km, mut ik) = (0.0f32, 0); for i in 0..p.n { if p.kappa[i] > km { km = p.kappa[i]; ik = i; } } let kx = p.pos[ik]; let kr = c.density[ik]; let kn = c.nbr[ik]; println!("t {:.3} ke {:.5} pe {:.5} tot {:.5} it {}/{} esc {} rho mean {rm:.1} max {rx:.1} zmax {zmax:.4} kmax {km:.3} at {kx:?} rho {kr} nbr {kn}", st.t, ke, pe, ke+pe, st.divergence_iterations, st.density_iterations, sim.totals.escapes); }
    }
}
