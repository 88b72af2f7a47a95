use flexovesicle::surface::*;
use flexovesicle::terms::*;
fn main() {
    for level in 1..=3 {
        let (mesh, pos) = icosphere(level).unwrap();
        let fitted = fit_limit_positions(&mesh, &pos).unwrap();
        let (m2, p2) = loop_subdivide(&mesh, &fitted).unwrap();
        let (m3, p3) = loop_subdivide(&m2, &p2).unwrap();
        for (m, p) in [(&mesh, &fitted), (&m2, &p2), (&m3, &p3)] {
            let r = score_mesh(m, p, 1.0, [0.0, 0.0, 1.0]).unwrap();
            let r2 = score_mesh_with(m, p, 1.0, [0.0, 0.0, 1.0], &QuadratureSpec{rule: Rule::collapsed_gauss(8), extraordinary_depth: 4, singular_depth: 8}).unwrap();
            println!("L{level} V{}: A {:.12} V {:.12} B {:.12} F {:.12} K {:.3e} | hi B {:.12} K {:.3e}", m.n_vertices(), r.area_abs, r.volume_abs, r.bending, r.flexo, r.gaussian_curvature_integral - 4.0*std::f64::consts::PI, r2.bending, r2.gaussian_curvature_integral- 4.0*std::f64::consts::PI);
        }
    }
}
