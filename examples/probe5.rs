use flexovesicle::surface::*;
use flexovesicle::terms::*;
fn main() {
    let tet = Mesh::new(4, vec![[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]]).unwrap();
    let tp = vec![[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]];
    let (t2, tp2) = loop_subdivide(&tet, &tp).unwrap();
    let (t3, tp3) = loop_subdivide(&t2, &tp2).unwrap();
    for d in [4, 8, 12, 16, 24] {
        for rule in [Rule::strang_fix6(), Rule::collapsed_gauss(8)] {
            let r = score_mesh_with(&t3, &tp3, 0.0, [0.0,0.0,1.0], &QuadratureSpec{rule, extraordinary_depth: 4, singular_depth: d}).unwrap();
            println!("depth {d}: K err {:.3e} A {:.12} B {:.12}", r.gaussian_curvature_integral - 4.0*std::f64::consts::PI, r.area_abs, r.bending);
        }
    }
}
