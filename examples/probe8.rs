use flexovesicle::axisym::{discover, discrete, shoot, AxisymOptions};
fn main() {
    let e: f64 = std::env::args().nth(1).unwrap().parse().unwrap();
    let o = AxisymOptions::default();
    let t = std::time::Instant::now();
    let init = discrete::from_polyline(
        &discrete::shapes::stomatocyte(0.97, (1.2f64 - 0.97 * 0.97).sqrt()),
        64,
    );
    let dp = discrete::minimize(&init, 1.2, 0.8, e, true);
    println!("discrete {:?} E={}", t.elapsed(), dp.energy);
    let (t0, th0) = discover::seed(&dp, e);
    let mut att = vec![(t0.clone(), th0)];
    for alt in discover::neighbours(&t0) {
        att.push(discover::seed_topology(&dp, &alt, e));
    }
    att.push(discover::seed_topology(&dp, &shoot::Topology::none(), e));
    let tg = shoot::Targets {
        area: 1.2,
        volume: 0.8,
    };
    for (topo, th) in att {
        let lay = shoot::Layout::new(&topo, dp.z0);
        let t = std::time::Instant::now();
        let r = shoot::newton(&lay, &th, &tg, &o.newton);
        let t1 = t.elapsed();
        let t = std::time::Instant::now();
        let _ = shoot::residual_jacobian(&lay, &r.theta, &tg, &o.newton.ode);
        let tj = t.elapsed();
        let t = std::time::Instant::now();
        let _ = shoot::residual(&lay, &r.theta, &tg, &o.newton.ode, None);
        let tr = t.elapsed();
        println!(
            "{} {:?} res={:e} it={} time={:?} (jac {:?}, res {:?})",
            topo.name(),
            r.status,
            r.residual,
            r.iterations,
            t1,
            tj,
            tr
        );
    }
}
