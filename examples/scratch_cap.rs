use flexovesicle::axisym::{self, discover, shoot, AxisymOptions};
use flexovesicle::model::{Confinement, Params};
fn main() {
    let e: f64 = std::env::args().nth(1).unwrap().parse().unwrap();
    let o = AxisymOptions::default();
    let p = Params::new(1.2, Some(0.8), e, Confinement::Confined).unwrap();
    let s = axisym::solve(&p, &o).unwrap();
    let pts: Vec<[f64; 2]> = s.eval.samples.iter().map(|q| [q.rho, q.z]).collect();
    let tg = shoot::Targets {
        area: 1.2,
        volume: 0.8,
    };
    let topo = shoot::Topology::south_cap();
    for al in [0.6, 1.0, 1.4, 1.6, 1.8, 2.0, 2.2, 2.4, 2.6] {
        let th = discover::seed_with_angles(&pts, &topo, &[(0.0, al)], s.sigma, s.pressure, e);
        let lay = shoot::Layout::new(&topo, pts[0][1]);
        let r = shoot::newton(&lay, &th, &tg, &o.newton);
        let ev = shoot::evaluate(&lay, &r.theta, &tg, &o.newton.ode).unwrap();
        println!("seed {al}: {:?} res={:.1e} E={:.8} alpha={:.5} lf={:?} pmin={:?} rmax={:.6} selfx={} sigma={:.4} P={:.4}", r.status, r.residual, ev.energy, ev.contacts[0][1], ev.line_forces, ev.contact_pressure_min, ev.max_radius, ev.self_intersecting, r.theta[0], r.theta[1]);
    }
}
