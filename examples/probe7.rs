use flexovesicle::surface::*;
use flexovesicle::terms::*;
fn main() {
    let (mesh, pos) = icosphere(4).unwrap();
    let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
    let pat = HessianPattern::new(&disc).unwrap();
    let fl = Flexo::new(1.0, [0.0, 0.0, 1.0]);
    let sets: Vec<(&str, Vec<&dyn Term>)> = vec![("none", vec![]), ("area", vec![&Area]), ("bending", vec![&Bending]), ("flexo", vec![&fl]), ("b+f", vec![&Bending, &fl])];
    for (name, terms) in &sets {
        let t = std::time::Instant::now();
        for _ in 0..5 { energy_gradient(&disc, &pos, terms).unwrap(); }
        let eg = t.elapsed() / 5;
        let t = std::time::Instant::now();
        for _ in 0..2 { hessian(&disc, &pos, terms, &pat).unwrap(); }
        println!("{name}: e+g {:?} hess {:?}", eg, t.elapsed() / 2);
    }
}
