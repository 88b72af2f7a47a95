use flexovesicle::surface::*;
use flexovesicle::terms::*;
fn main() {
    for level in 1..=5 {
        let (mesh, pos) = icosphere(level).unwrap();
        let fitted = fit_limit_positions(&mesh, &pos).unwrap();
        let t = std::time::Instant::now();
        let r = score_mesh(&mesh, &fitted, 1.0, [0.0, 0.0, 1.0]).unwrap();
        let r0 = score_mesh(&mesh, &pos, 1.0, [0.0, 0.0, 1.0]).unwrap();
        let pi = std::f64::consts::PI;
        println!("L{level} fit: dA {:.3e} dV {:.3e} dB {:.3e} dF {:.3e} K {:.3e} maxr-1 {:.3e} | plain: dA {:.3e} dB {:.3e}  ({:?})",
          r.area_abs - 4.0*pi, r.volume_abs - 4.0*pi/3.0, r.bending - 8.0*pi, r.flexo + 4.0*pi/3.0, r.gaussian_curvature_integral - 4.0*pi, r.max_radius - 1.0,
          r0.area_abs - 4.0*pi, r0.bending - 8.0*pi, t.elapsed());
    }
}
