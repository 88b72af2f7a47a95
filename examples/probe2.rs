use flexovesicle::axisym::{discover, discrete, shoot};
fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let (ar, v) = (a[0], a[1]);
    let init = discrete::from_polyline(&discrete::shapes::ellipsoid(0.8, 1.3), 64);
    let dp = discrete::minimize(&init, ar, v, 0.0, false);
    println!(
        "discrete E={} E/8pi={} conv={} viol={} sigma={} P={} L={}",
        dp.energy,
        dp.energy / (8.0 * std::f64::consts::PI),
        dp.converged,
        dp.violation,
        dp.sigma,
        dp.pressure,
        dp.length
    );
    let (topo, th) = discover::seed_free(&dp, 0.0);
    let lay = shoot::Layout::new(&topo, dp.z0);
    let tg = shoot::Targets {
        area: ar,
        volume: v,
    };
    println!("{:?}\n{:?}", lay.names, th);
    let r = shoot::residual(&lay, &th, &tg, &Default::default(), None);
    println!("R0 = {:?}", r);
    let mut o = shoot::NewtonOptions::default();
    o.max_iter = 8;
    let res = shoot::newton(&lay, &th, &tg, &o);
    let (r, j) = shoot::residual_jacobian(&lay, &res.theta, &tg, &Default::default()).unwrap();
    println!("R = {:?}", r);
    let jj = j.columns(0, lay.n).into_owned();
    let svd = jj.clone().svd(true, true);
    println!("sv = {:?}", svd.singular_values);
    println!("J = {}", jj);
    println!("Vt = {}", svd.v_t.unwrap());
    let mut o2 = o;
    o2.ode.rtol = 1e-13;
    o2.ode.atol = 1e-13;
    let r2 = shoot::residual(&lay, &res.theta, &tg, &o2.ode, None).unwrap();
    println!("R(tight) = {:?}", r2);
    for it in [1, 2, 3, 5, 10, 20] {
        o.max_iter = it;
        let res = shoot::newton(&lay, &th, &tg, &o);
        println!(
            "it {it}: {:?} {:e} {:?}",
            res.status, res.residual, res.theta
        );
    }
}
#[allow(dead_code)]
fn _x() {}
