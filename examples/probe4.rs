use flexovesicle::surface::*;
use flexovesicle::terms::*;
fn main() {
    for level in [4usize, 5] {
        let (mesh, pos) = icosphere(level).unwrap();
        let t = std::time::Instant::now();
        let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
        println!("disc {:?}", t.elapsed());
        let fl = Flexo::new(1.0, [0.0, 0.0, 1.0]);
        let terms: [&dyn Term; 2] = [&Bending, &fl];
        let t = std::time::Instant::now();
        for _ in 0..10 { energy_gradient(&disc, &pos, &terms).unwrap(); }
        println!("L{level} e+g {:?}", t.elapsed() / 10);
        if level == 4 {
            let t = std::time::Instant::now();
            let pat = HessianPattern::new(&disc).unwrap();
            println!("pattern {:?}", t.elapsed());
            let t = std::time::Instant::now();
            for _ in 0..3 { hessian(&disc, &pos, &terms, &pat).unwrap(); }
            println!("hess {:?}", t.elapsed() / 3);
        }
    }
}
