use flexovesicle::axisym::{self, continuation, AxisymOptions};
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
    let mut st = c.solution;
    st.params.field = a[1];
    for i in 0..st.theta.len() {
        if i == st.theta.len() - 1 {
            st.theta[i] = a[1];
        }
    }
    let t0 = std::time::Instant::now();
    match axisym::rediscover_pub(&st, &o) {
        Some(ns) => println!(
            "found {} {:?} E={} contacts={:?} lf={:?} pmin={:?} t={:?}",
            ns.topology.name(),
            ns.status,
            ns.eval.energy,
            ns.eval.contacts,
            ns.eval.line_forces,
            ns.eval.contact_pressure_min,
            t0.elapsed()
        ),
        None => println!("none found {:?}", t0.elapsed()),
    }
}
