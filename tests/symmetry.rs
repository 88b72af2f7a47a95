//! The symmetry of a shape from the shape (docs/conventions.md §8): synthetic limit surfaces
//! of known point group (fitted by their control points), rigid-motion invariance, the slit
//! orientation of an elongated dent, and a relaxed method-(ii) state.

use flexovesicle::surface::{
    fit_limit_positions, refined_sphere, symmetry, Mesh, MirrorCount, SymmetryOptions,
};

/// The control points whose limit points are `shape` applied to the level-`level` sphere.
fn shaped(level: usize, shape: impl Fn([f64; 3]) -> [f64; 3]) -> (Mesh, Vec<[f64; 3]>) {
    let (mesh, x) = refined_sphere(level).unwrap();
    let limit = flexovesicle::surface::limit_positions(&mesh, &x);
    let targets: Vec<[f64; 3]> = limit
        .iter()
        .map(|&p| {
            let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            shape([p[0] / r, p[1] / r, p[2] / r])
        })
        .collect();
    let x = fit_limit_positions(&mesh, &targets).unwrap();
    (mesh, x)
}

fn group(mesh: &Mesh, x: &[[f64; 3]], f: [f64; 3]) -> flexovesicle::surface::Symmetry {
    symmetry(mesh, x, f, &SymmetryOptions::default()).unwrap()
}

fn along(a: Option<[f64; 3]>, d: [f64; 3]) -> bool {
    a.is_some_and(|a| (a[0] * d[0] + a[1] * d[1] + a[2] * d[2]).abs() > 0.999)
}

/// A rotation (rows) about a generic axis, for the rigid-motion checks.
fn generic_rotation() -> [[f64; 3]; 3] {
    let (a, b, c) = (0.3f64, 1.1f64, -0.7f64);
    let rx = [
        [1.0, 0.0, 0.0],
        [0.0, a.cos(), -a.sin()],
        [0.0, a.sin(), a.cos()],
    ];
    let ry = [
        [b.cos(), 0.0, b.sin()],
        [0.0, 1.0, 0.0],
        [-b.sin(), 0.0, b.cos()],
    ];
    let rz = [
        [c.cos(), -c.sin(), 0.0],
        [c.sin(), c.cos(), 0.0],
        [0.0, 0.0, 1.0],
    ];
    let mul = |p: [[f64; 3]; 3], q: [[f64; 3]; 3]| {
        let mut m = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = (0..3).map(|k| p[i][k] * q[k][j]).sum();
            }
        }
        m
    };
    mul(rz, mul(ry, rx))
}

fn apply(r: &[[f64; 3]; 3], p: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2])
}

#[test]
fn sphere_is_kh() {
    let (mesh, x) = refined_sphere(3).unwrap();
    let s = group(&mesh, &x, [0.0, 0.0, 1.0]);
    assert_eq!(s.group, "Kh", "{s:?}");
    assert_eq!(s.mirror_planes, MirrorCount::Infinite);
}

#[test]
fn spheroid_is_dinfh_and_pear_is_cinfv() {
    let z = [0.0, 0.0, 1.0];
    let (mesh, x) = shaped(3, |p| [0.8 * p[0], 0.8 * p[1], 1.3 * p[2]]);
    let s = group(&mesh, &x, z);
    assert_eq!(s.group, "D∞h", "{s:?}");
    assert!(along(s.axis, z), "{:?}", s.axis);
    assert_eq!(s.axis_order, None);
    assert_eq!(s.mirror_planes, MirrorCount::Infinite);
    assert!(s.slit_normal.is_none());
    // a pear: r(θ) = 1 + 0.15 P₃(cos θ) about z (no mirror normal to the axis; r = 1 +
    // ε cos θ would be a shifted sphere to first order, nearly D∞h)
    let (mesh, x) = shaped(3, |p| {
        let r = 1.0 + 0.15 * 0.5 * (5.0 * p[2].powi(3) - 3.0 * p[2]);
        [r * p[0], r * p[1], r * p[2]]
    });
    let s = group(&mesh, &x, z);
    assert_eq!(s.group, "C∞v", "{s:?}");
    assert!(along(s.axis, z));
    // the axis sign points along f
    assert!(s.axis.unwrap()[2] > 0.0);
}

#[test]
fn triaxial_ellipsoid_is_d2h_and_loses_planes_with_bumps() {
    let f = [0.0, 0.0, 1.0];
    let ell = |p: [f64; 3]| [1.3 * p[0], 1.0 * p[1], 0.7 * p[2]];
    let (mesh, x) = shaped(3, ell);
    let s = group(&mesh, &x, f);
    assert_eq!(s.group, "D2h", "{s:?}");
    assert_eq!(s.mirror_planes, MirrorCount::Finite(3));
    assert!(
        along(s.axis, f),
        "the 2-fold axis along f is chosen: {:?}",
        s.axis
    );
    // a bump on +x: C2v about x, mirror planes normal to y and z
    let bump = |p: [f64; 3], d: [f64; 3], a: f64| {
        let c = p[0] * d[0] + p[1] * d[1] + p[2] * d[2];
        1.0 + a * (-(1.0 - c) * 8.0).exp()
    };
    let (mesh, x) = shaped(3, |p| {
        let r = bump(p, [1.0, 0.0, 0.0], 0.3);
        ell([r * p[0], r * p[1], r * p[2]])
    });
    let s = group(&mesh, &x, f);
    assert_eq!(s.group, "C2v", "{s:?}");
    assert!(along(s.axis, [1.0, 0.0, 0.0]), "{:?}", s.axis);
    assert_eq!(s.mirror_planes, MirrorCount::Finite(2));
    // a second bump in the x–y plane: only the z mirror is left
    let d = [0.6f64.cos(), 0.6f64.sin(), 0.0];
    let (mesh, x) = shaped(3, |p| {
        let r = bump(p, [1.0, 0.0, 0.0], 0.3) * bump(p, d, 0.2);
        ell([r * p[0], r * p[1], r * p[2]])
    });
    let s = group(&mesh, &x, f);
    assert_eq!(s.group, "Cs", "{s:?}");
    assert_eq!(s.mirror_planes, MirrorCount::Finite(1));
    assert!(s.mirror_normals.iter().any(|&m| along(Some(m), f)));
    // and a third one out of it: nothing is left
    let d3 = [0.0, 0.5f64.sin(), 0.5f64.cos()];
    let (mesh, x) = shaped(3, |p| {
        let r = bump(p, [1.0, 0.0, 0.0], 0.3) * bump(p, d, 0.2) * bump(p, d3, 0.25);
        ell([r * p[0], r * p[1], r * p[2]])
    });
    let s = group(&mesh, &x, f);
    assert_eq!(s.group, "C1", "{s:?}");
}

/// Rotating the shape rotates its axis and mirror normals with it and keeps the group
/// (the frame of the input, DESIGN §8).
#[test]
fn symmetry_is_invariant_under_rigid_motion() {
    let r = generic_rotation();
    let ell = |p: [f64; 3]| {
        let b = 1.0 + 0.3 * (-(1.0 - p[0]) * 8.0).exp();
        [1.3 * b * p[0], b * p[1], 0.7 * b * p[2]]
    };
    let (mesh, x) = shaped(3, |p| {
        let q = ell(p);
        let q = apply(&r, q);
        [q[0] + 0.1, q[1] - 0.05, q[2] + 0.02]
    });
    let f = apply(&r, [0.0, 0.0, 1.0]);
    let s = group(&mesh, &x, f);
    assert_eq!(s.group, "C2v", "{s:?}");
    assert!(along(s.axis, apply(&r, [1.0, 0.0, 0.0])), "{:?}", s.axis);
    let want = [apply(&r, [0.0, 1.0, 0.0]), apply(&r, [0.0, 0.0, 1.0])];
    for w in want {
        assert!(s.mirror_normals.iter().any(|&m| along(Some(m), w)), "{s:?}");
    }
}

/// An elongated dent at the pole: its plane contains its long extent and the depth; the
/// angle to the field is 0 with f along the depth, 90 with f across the dent.
#[test]
fn slit_orientation_of_an_elongated_dent() {
    // dent at +z: elliptic footprint, long along x (0.5), short along y (0.12), depth 0.6
    let shape = |p: [f64; 3]| {
        let (u, v) = (p[0] / 0.5, p[1] / 0.12);
        let r = if p[2] > 0.0 {
            1.0 - 0.6 * (-(u * u + v * v)).exp()
        } else {
            1.0
        };
        [r * p[0], r * p[1], r * p[2]]
    };
    let (mesh, x) = shaped(5, shape);
    let s = group(&mesh, &x, [0.0, 0.0, 1.0]);
    assert_eq!(s.group, "C2v", "{s:?}");
    let n = s
        .slit_normal
        .unwrap_or_else(|| panic!("an elongated dent is a slit: {s:?}"));
    assert!(n[1].abs() > 0.95, "slit normal {n:?}");
    assert!(s.slit_angle_to_field.unwrap() < 5.0, "{s:?}");
    assert!(s.slit_aspect.unwrap() > 1.1, "{s:?}");
    let s = group(&mesh, &x, [0.0, 1.0, 0.0]);
    assert!(s.slit_angle_to_field.unwrap() > 85.0, "{s:?}");
}

/// Method (i)'s states: the surface of revolution is D∞h when its profile is its own
/// mirror image (the free prolate), C∞v otherwise (the stomatocyte); the JSON carries the
/// §8 keys, and the sweep records through it.
#[test]
fn method_i_profiles_are_dinfh_or_cinfv() {
    use flexovesicle::axisym::{solve, AxisymOptions, Branch};
    use flexovesicle::model::{Confinement, Params};
    let run = |v: f64, branch: Branch| {
        let p = Params::new(1.0, Some(v), 0.0, Confinement::Free).unwrap();
        let opts = AxisymOptions {
            branch: Some(branch),
            ..AxisymOptions::default()
        };
        solve(&p, &opts).unwrap().unwrap()
    };
    let prolate = run(0.8, Branch::Prolate);
    let js = flexovesicle::pipeline::report::axisym_json(&prolate);
    assert_eq!(js["symmetry"], "D∞h", "{}", js["symmetry_defect"]);
    assert!(js["symmetry_defect"].as_f64().unwrap() < 1e-5);
    assert_eq!(js["mirror_planes"], "infinite");
    assert!(js["stability_index"].is_null());
    let stomatocyte = run(0.6, Branch::Stomatocyte);
    let js = flexovesicle::pipeline::report::axisym_json(&stomatocyte);
    assert_eq!(js["symmetry"], "C∞v");
    assert!(js["symmetry_defect"].as_f64().unwrap() > 1e-3);
}
