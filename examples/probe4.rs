use flexovesicle::axisym::{self, continuation, AxisymOptions};
use flexovesicle::model::{Confinement, Params};
fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let p = Params::new(args[0], Some(args[1]), 0.0, Confinement::Confined).unwrap();
    let o = AxisymOptions::default();
    let s = axisym::solve(&p, &o).unwrap();
    println!(
        "start {} {:?} E={}",
        s.topology.name(),
        s.status,
        s.eval.energy
    );
    for tgt in [args[2], args[3]] {
        let t0 = std::time::Instant::now();
        let c = continuation::continue_to(&s, continuation::Param::Field, tgt, &o);
        println!(
            "-> target {tgt}: reached={} in {:?}, {} points",
            c.reached,
            t0.elapsed(),
            c.path.len()
        );
        for ev in &c.events {
            println!("   event: {ev}");
        }
        for pt in c.path.iter().step_by((c.path.len() / 12).max(1)) {
            println!(
                "   e={:.4} E={:.8} {} {:?} pmin={:?} lfmin={:?}",
                pt.value,
                pt.energy,
                pt.topology,
                pt.contacts,
                pt.contact_pressure_min,
                pt.line_force_min
            );
        }
        let l = c.path.last().unwrap();
        println!(
            "   last e={:.4} E={:.8} {} {:?} pmin={:?} lfmin={:?} status={:?} {}",
            l.value,
            l.energy,
            l.topology,
            l.contacts,
            l.contact_pressure_min,
            l.line_force_min,
            c.solution.status,
            c.solution.reason
        );
    }
}
