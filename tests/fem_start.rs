//! Starting shapes of `solve::relax`: spheres and spheroids of a given area, spheroids of a
//! given reduced volume, and axisymmetric profiles revolved into control meshes.

use flexovesicle::axisym::{self, AxisymOptions, Branch};
use flexovesicle::model::{Confinement, Params};
use flexovesicle::solve::start;
use flexovesicle::terms::score_mesh;
use std::f64::consts::PI;

#[test]
fn spheroid_aspect_inverts_the_reduced_volume() {
    for v in [0.95, 0.8, 0.65] {
        for prolate in [true, false] {
            let k = start::spheroid_aspect(v, prolate).unwrap();
            assert!(
                (start::spheroid_reduced_volume(k) - v).abs() < 1e-12,
                "v {v} prolate {prolate}"
            );
            assert_eq!(k > 1.0, prolate);
        }
    }
    assert!((start::spheroid_area(1.0, 1.0) - 4.0 * PI).abs() < 1e-12);
    assert!(start::spheroid_aspect(1.2, true).is_err());
}

/// The limit surfaces of the start meshes have the requested area (and the spheroid's
/// volume) up to the discretisation error, which falls with the level.
#[test]
fn sphere_and_spheroid_starts_have_the_requested_area() {
    let mut err = Vec::new();
    for l in [2usize, 3] {
        let (mesh, x) = start::sphere(l, 1.5).unwrap();
        let r = score_mesh(&mesh, &x, 0.0, [0.0, 0.0, 1.0]).unwrap();
        err.push((r.area - 1.5).abs() / 1.5);
        let k = start::spheroid_aspect(0.8, true).unwrap();
        let (mesh, x) = start::spheroid(l, 1.0, k).unwrap();
        let r = score_mesh(&mesh, &x, 0.0, [0.0, 0.0, 1.0]).unwrap();
        assert!((r.area - 1.0).abs() < 2e-3 && (r.volume / r.area.powf(1.5) - 0.8).abs() < 2e-3);
    }
    assert!(err[1] < err[0] && err[1] < 1e-4, "{err:?}");
}

/// A revolved axisymmetric solution (free prolate, a = 1, v = 0.8) is a control mesh whose
/// limit surface has that area, volume and energy up to the discretisation error.
#[test]
fn revolved_profile_reproduces_the_axisymmetric_shape() {
    let p = Params::new(1.0, Some(0.8), 0.0, Confinement::Free).unwrap();
    let ax = axisym::solve(
        &p,
        &AxisymOptions {
            branch: Some(Branch::Prolate),
            ..Default::default()
        },
    )
    .unwrap()
    .unwrap();
    let mut e = Vec::new();
    for l in [2usize, 3] {
        let (mesh, x) = start::revolve(l, &ax.eval.samples).unwrap();
        let r = score_mesh(&mesh, &x, 0.0, [0.0, 0.0, 1.0]).unwrap();
        eprintln!(
            "level {l}: a {:.6} v {:.6} E {:.6} (axisym {:.6})",
            r.area, r.volume, r.energy, ax.eval.energy
        );
        assert!((r.area - 1.0).abs() < 1e-3 && (r.volume - 0.8).abs() < 1e-3);
        e.push((r.energy - ax.eval.energy).abs() / ax.eval.energy);
    }
    assert!(e[1] < e[0] && e[1] < 1e-3, "{e:?}");
}
