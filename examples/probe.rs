use flexovesicle::axisym::{self, AxisymOptions, Branch, ContactMode};
use flexovesicle::model::{Confinement, Params};
fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let (ar, v, e): (f64, f64, f64) = (
        a[0].parse().unwrap(),
        a[1].parse().unwrap(),
        a[2].parse().unwrap(),
    );
    let mode = a.get(3).map(|s| s.as_str()).unwrap_or("auto");
    let mut opts = AxisymOptions::default();
    let conf = if mode.starts_with("free") {
        Confinement::Free
    } else {
        Confinement::Confined
    };
    if mode == "cap" {
        opts.contact = ContactMode::Cap;
    }
    if mode == "free-prolate" {
        opts.branch = Some(Branch::Prolate);
    }
    if mode == "free-oblate" {
        opts.branch = Some(Branch::Oblate);
    }
    if mode == "free-stom" {
        opts.branch = Some(Branch::Stomatocyte);
    }
    let p = Params::new(ar, Some(v), e, conf).unwrap();
    let t0 = std::time::Instant::now();
    let s = axisym::solve(&p, &opts).unwrap();
    println!("t={:?} topo={} status={:?} reason={} res={:.2e} it={} E={:.10} E/8pi={:.6} sigma={:.6} P={:.6} a={:.12} v={:.12}", t0.elapsed(), s.topology.name(), s.status, s.reason, s.residual, s.iterations, s.eval.energy, s.eval.energy/(8.0*std::f64::consts::PI), s.sigma, s.pressure, s.eval.area, s.eval.volume);
    println!(
        "contacts={:?} lf={:?} pmin={:?} fz={:.2e} H={:.2e} rmax={:.6}",
        s.eval.contacts,
        s.eval.line_forces,
        s.eval.contact_pressure_min,
        s.eval.wall_force_total,
        s.eval.hamiltonian_max,
        s.eval.max_radius
    );
    for c in &s.candidates {
        println!(
            "  cand {} {:?} E={:.8} {:?} {} res={:.2e}",
            c.topology, c.branch, c.energy, c.status, c.reason, c.residual
        );
    }
}
