use sph_fluid::validate::{CaseConfig, dam_break};
use sph_fluid::Method;
fn main() {
    let cfg = CaseConfig::new(Method::Dfsph, 10);
    let mut sim = sph_fluid::Simulation::new(dam_break::scene(&cfg));
    let (lo, hi) = sim.scene().domain();
    let mut hist = [0u32; 6];
    let mut k = 0;
    while sim.time() < dam_break::t_end() {
        let st = sim.step().unwrap();
        k += 1;
        let f = sim.frame();
        for i in 0..f.n { for a in 0..3 { if f.pos[i][a] <= lo[a] { hist[2*a] += 1; if k % 40 == 0 && a == 2 { println!("t {:.3} floor x {:.3} v {:?} nbr {} rho {:.0}", st.t, f.pos[i].x, f.vel[i], f.nbr[i], f.density[i]); } } if f.pos[i][a] >= hi[a] { hist[2*a+1] += 1; } } }
    }
    println!("x-/x+/y-/y+/z-/z+ {:?}", hist);
}
