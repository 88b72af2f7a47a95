use flexovesicle::axisym::{self, AxisymOptions, Branch};
use flexovesicle::model::{sphere_energy, Confinement, Params};
fn main() {
    let e: f64 = std::env::args().nth(1).unwrap().parse().unwrap();
    let p = Params::new(1.0, Some(0.99), e, Confinement::Free).unwrap();
    let o = AxisymOptions {
        branch: Some(Branch::Prolate),
        ..Default::default()
    };
    let mut s = axisym::solve(&p, &o).unwrap();
    for v in [0.99, 0.993, 0.996, 0.998, 0.999, 0.9995] {
        s = s.resolve(1.0, v, e, &o).unwrap();
        let zs: Vec<f64> = s.eval.samples.iter().map(|q| q.z).collect();
        let h = zs.iter().cloned().fold(f64::MIN, f64::max)
            - zs.iter().cloned().fold(f64::MAX, f64::min);
        let w = s.eval.samples.iter().map(|q| q.rho).fold(0.0, f64::max);
        println!("v={v} {:?} E={:.8} Esph={:.8} diff={:.3e} height={:.5} width={:.5} sigma={:.4} P={:.4} J={:.6} Eb={:.6}", s.status, s.eval.energy, sphere_energy(1.0, e), s.eval.energy - sphere_energy(1.0, e), h, 2.0*w, s.sigma, s.pressure, s.eval.flexo_integral, s.eval.bending);
    }
}
