use flexovesicle::axisym::{self, continuation, AxisymOptions};
use flexovesicle::model::{Confinement, Params};
fn main() {
    let tgt: f64 = std::env::args().nth(1).unwrap().parse().unwrap();
    let p = Params::new(1.2, Some(0.8), 0.0, Confinement::Confined).unwrap();
    let o = AxisymOptions::default();
    let s = axisym::solve(&p, &o).unwrap();
    let c = continuation::continue_to(&s, continuation::Param::Field, tgt, &o);
    let s = c.solution;
    println!("{} {:?} {}", s.topology.name(), s.status, s.reason);
    for (n, v) in s.names.iter().zip(&s.theta) {
        println!("  {n} = {v}");
    }
    let smp = &s.eval.samples;
    for q in smp.iter().step_by(smp.len() / 40) {
        println!(
            "  s={:.3} rho={:.4} z={:.4} r={:.5} psi={:.3} u={:.3} c={}",
            q.s,
            q.rho,
            q.z,
            q.rho.hypot(q.z),
            q.psi,
            q.u,
            q.contact
        );
    }
}
