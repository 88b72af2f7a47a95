use flexovesicle::surface::*;
use flexovesicle::terms::*;
fn main() {
    let pi = std::f64::consts::PI;
    let (mut mesh, p) = icosphere(1).unwrap();
    let mut x = fit_limit_positions(&mesh, &p).unwrap();
    let mut prev = [0.0f64; 2];
    for k in 0..4 {
        let (m2, x2) = loop_subdivide(&mesh, &x).unwrap();
        let lp = limit_positions(&m2, &x2);
        let targets: Vec<[f64;3]> = lp.iter().map(|q| { let r = (q[0]*q[0]+q[1]*q[1]+q[2]*q[2]).sqrt(); [q[0]/r, q[1]/r, q[2]/r] }).collect();
        let x3 = fit_limit_positions(&m2, &targets).unwrap();
        let r = score_mesh(&m2, &x3, 1.0, [0.0,0.0,1.0]).unwrap();
        let e = [(r.area_abs - 4.0*pi).abs(), (r.bending - 8.0*pi).abs()];
        println!("V {} area err {:.3e} bending err {:.3e} orders {:.2} {:.2}", m2.n_vertices(), e[0], e[1], (prev[0]/e[0]).log2(), (prev[1]/e[1]).log2());
        prev = e;
        mesh = m2; x = x3;
        let _ = k;
    }
}
