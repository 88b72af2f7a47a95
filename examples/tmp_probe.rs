use flexovesicle::surface::*;
use flexovesicle::terms::*;
fn main() {
    let (mesh, pos) = icosphere(4).unwrap();
    let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
    let pat = HessianPattern::new(&disc).unwrap();
    let fl = Flexo::new(1.0, [0.0, 0.0, 1.0]);
    let terms: Vec<&dyn Term> = vec![&Bending, &fl];
    let none: Vec<&dyn Term> = vec![];
    let mode = std::env::args().nth(1).unwrap_or_default();
    let n = 10;
    for _ in 0..n {
        match mode.as_str() {
            "h" => { hessian(&disc, &pos, &terms, &pat).unwrap(); }
            "h0" => { hessian(&disc, &pos, &none, &pat).unwrap(); }
            "g" => { for _ in 0..20 { energy_gradient(&disc, &pos, &terms).unwrap(); } }
            _ => {}
        }
    }
}
