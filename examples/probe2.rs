use flexovesicle::surface::*;
fn main() {
    for level in 2..=5 {
        let (mesh, pos) = icosphere(level).unwrap();
        let fitted = fit_limit_positions(&mesh, &pos).unwrap();
        let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
        let mut worst = [(0.0f64, 0.0f64); 2]; // (max |r-1|, max |H-1|) regular / irregular
        for (f, _w, g) in disc.point_geometries(&fitted) {
            let irr = mesh.faces()[f].iter().any(|&v| mesh.valence(v) != 6) as usize;
            let r = (g.x[0]*g.x[0]+g.x[1]*g.x[1]+g.x[2]*g.x[2]).sqrt();
            worst[irr].0 = worst[irr].0.max((r-1.0).abs());
            worst[irr].1 = worst[irr].1.max((g.h-1.0).abs());
        }
        println!("L{level} regular: r {:.2e} H {:.2e} | irregular: r {:.2e} H {:.2e}", worst[0].0, worst[0].1, worst[1].0, worst[1].1);
    }
}
