use flexovesicle::axisym::{self, continuation, discover, discrete, shoot, AxisymOptions};
use flexovesicle::model::{Confinement, Params};
fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let p = Params::new(1.2, Some(0.8), 0.0, Confinement::Confined).unwrap();
    let o = AxisymOptions::default();
    let s = axisym::solve(&p, &o).unwrap();
    let c = continuation::continue_to(&s, continuation::Param::Field, a[0], &o);
    let st = c.solution;
    let e = a[1];
    let pts: Vec<[f64; 2]> = st
        .eval
        .samples
        .iter()
        .map(|q| {
            let r = q.rho.hypot(q.z);
            let f = if r > 0.999 { 0.999 / r } else { 1.0 };
            [q.rho * f, q.z * f]
        })
        .collect();
    let init = discrete::from_polyline(&pts, 64);
    let dp = discrete::minimize(&init, 1.2, 0.8, e, true);
    println!(
        "discrete E={} conv={} viol={:e} sigma={} P={}",
        dp.energy, dp.converged, dp.violation, dp.sigma, dp.pressure
    );
    let fl = discover::contact_nodes(&dp, 2e-3);
    for (i, q) in dp.nodes().iter().enumerate() {
        if i % 3 == 0 || fl[i] {
            println!(
                "  {i} rho={:.4} z={:.4} r={:.4} lam={:.3} {}",
                q[0],
                q[1],
                q[0].hypot(q[1]),
                dp.wall[i],
                fl[i]
            );
        }
    }
    let (t0, th0) = discover::seed(&dp, e);
    let mut att = vec![(t0.clone(), th0)];
    for alt in discover::neighbours(&t0) {
        att.push(discover::seed_topology(&dp, &alt, e));
    }
    let tg = shoot::Targets {
        area: 1.2,
        volume: 0.8,
    };
    for (topo, th) in att {
        let lay = shoot::Layout::new(&topo, dp.z0);
        let r = shoot::newton(&lay, &th, &tg, &o.newton);
        let ev = shoot::evaluate(&lay, &r.theta, &tg, &o.newton.ode);
        println!(
            "{} {:?} res={:e} {:?}",
            topo.name(),
            r.status,
            r.residual,
            ev.map(|e| (
                e.energy,
                e.contacts,
                e.line_forces,
                e.contact_pressure_min,
                e.max_radius,
                e.self_intersecting
            ))
            .ok()
        );
    }
}
