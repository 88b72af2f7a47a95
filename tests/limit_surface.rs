//! The Loop limit surface: exact evaluation at extraordinary vertices (agreement with the
//! box spline, with the subdivided control mesh, C¹ continuity), quadrature, Gauss–Bonnet,
//! limit stencils.
#![allow(clippy::needless_range_loop)]

mod common;
use common::perturbed;
use flexovesicle::surface::geometry::jet_from;
use flexovesicle::surface::loop_basis::{regular_stencil, SLOTS};
use flexovesicle::surface::quadrature::adaptive_points;
use flexovesicle::surface::*;
use flexovesicle::terms::score_mesh_with;
use std::f64::consts::PI;

fn jet_at(mesh: &Mesh, pos: &[[f64; 3]], f: usize, s: [f64; 2], force: bool) -> Jet {
    let fb = if force {
        face_basis_by_subdivision(mesh, f, &[s]).unwrap()
    } else {
        face_basis(mesh, f, &[s]).unwrap()
    };
    let local: Vec<[f64; 3]> = fb.stencil.iter().map(|&v| pos[v]).collect();
    jet_from(&fb.values, fb.stencil.len(), &local, [0.0; 3])
}

fn close(a: &Jet, b: &Jet, tol: f64) -> f64 {
    let mut m: f64 = 0.0;
    for q in 0..SLOTS {
        for c in 0..3 {
            m = m.max((a[q][c] - b[q][c]).abs());
        }
    }
    assert!(m <= tol, "jets differ by {m}");
    m
}

#[test]
fn subdivision_evaluation_reproduces_the_box_spline_on_regular_faces() {
    let (mesh, pos) = perturbed(3, 0.2, 21);
    let mut checked = 0;
    for f in 0..mesh.n_faces() {
        if regular_stencil(&mesh, f).is_none() || f % 37 != 0 {
            continue;
        }
        for s in [[0.2, 0.3], [0.05, 0.9], [0.6, 0.35], [0.01, 0.02]] {
            close(
                &jet_at(&mesh, &pos, f, s, false),
                &jet_at(&mesh, &pos, f, s, true),
                1e-11,
            );
            checked += 1;
        }
    }
    assert!(checked > 20);
}

/// The subdivided control mesh has the same limit surface: compare jets at corresponding
/// points of a face at a valence-5 vertex and of its children (first derivatives scale by
/// ±2, second by 4). Level 0 (the icosahedron) has three extraordinary vertices per face.
#[test]
fn extraordinary_patch_agrees_with_its_subdivided_control_mesh() {
    subdivided_agreement(1);
}

#[test]
fn faces_with_three_extraordinary_vertices_agree_with_the_subdivided_mesh() {
    subdivided_agreement(0);
}

fn subdivided_agreement(level: usize) {
    let (mesh, pos) = perturbed(level, 0.2, 5);
    let (fine, fpos) = loop_subdivide(&mesh, &pos).unwrap();
    let mut n = 0;
    for f in 0..mesh.n_faces() {
        if regular_stencil(&mesh, f).is_some() {
            continue;
        }
        for s in [
            [0.1, 0.15],
            [0.3, 0.1],
            [0.7, 0.2],
            [0.1, 0.6],
            [0.3, 0.3],
            [0.02, 0.01],
        ] {
            let (child, t, sign) = if s[0] + s[1] <= 0.5 {
                (0, [2.0 * s[0], 2.0 * s[1]], 1.0)
            } else if s[0] >= 0.5 {
                (1, [2.0 * s[0] - 1.0, 2.0 * s[1]], 1.0)
            } else if s[1] >= 0.5 {
                (2, [2.0 * s[0], 2.0 * s[1] - 1.0], 1.0)
            } else {
                (3, [1.0 - 2.0 * s[0], 1.0 - 2.0 * s[1]], -1.0)
            };
            let a = jet_at(&mesh, &pos, f, s, false);
            let mut b = jet_at(&fine, &fpos, 4 * f + child, t, false);
            let scale = [1.0, 2.0 * sign, 2.0 * sign, 4.0, 4.0, 4.0];
            for q in 0..SLOTS {
                for c in 0..3 {
                    b[q][c] *= scale[q];
                }
            }
            close(&a, &b, 1e-10);
            n += 1;
        }
    }
    assert!(n >= 60);
}

/// Positions and normals agree from both sides of every edge at a valence-5 vertex.
#[test]
fn patches_next_to_an_extraordinary_vertex_are_c1_across_shared_edges() {
    let (mesh, pos) = perturbed(2, 0.3, 9);
    let param = |f: usize, bary: &[(usize, f64)]| {
        let fv = mesh.faces()[f];
        let l = |v: usize| bary.iter().find(|b| b.0 == v).map_or(0.0, |b| b.1);
        [l(fv[1]), l(fv[2])]
    };
    let mut edges = 0;
    for v in 0..mesh.n_vertices() {
        if mesh.valence(v) != 5 {
            continue;
        }
        for &w in mesh.ring(v) {
            let [fa, fb] = mesh.edge_faces(v, w).unwrap();
            for t in [0.05, 0.25, 0.5, 0.8, 0.97] {
                let bary = [(v, 1.0 - t), (w, t)];
                let ga = point_geometry(&jet_at(&mesh, &pos, fa, param(fa, &bary), false));
                let gb = point_geometry(&jet_at(&mesh, &pos, fb, param(fb, &bary), false));
                for c in 0..3 {
                    assert!((ga.x[c] - gb.x[c]).abs() < 1e-13, "C0 at edge ({v},{w})");
                    assert!((ga.n[c] - gb.n[c]).abs() < 1e-11, "C1 at edge ({v},{w})");
                }
            }
            edges += 1;
        }
    }
    assert_eq!(edges, 60);
}

#[test]
fn quadrature_rules_integrate_polynomials_to_their_degree() {
    let fact = |n: usize| (1..=n).map(|k| k as f64).product::<f64>();
    for rule in [
        Rule::strang_fix6(),
        Rule::radon7(),
        Rule::collapsed_gauss(6),
    ] {
        let d = rule.degree;
        for a in 0..=d + 1 {
            for b in 0..=d + 1 - a {
                let exact = fact(a) * fact(b) / fact(a + b + 2);
                let q: f64 = rule
                    .points
                    .iter()
                    .zip(&rule.weights)
                    .map(|(p, w)| w * p[0].powi(a as i32) * p[1].powi(b as i32))
                    .sum();
                if a + b <= d {
                    assert!(
                        (q - exact).abs() < 1e-14,
                        "degree {d}: x^{a} y^{b}: {q} vs {exact}"
                    );
                } else if a + b == d + 1 && a == d + 1 {
                    assert!(
                        (q - exact).abs() > 1e-12,
                        "degree {d} is not the exact degree"
                    );
                }
            }
        }
    }
    let (_, w) = adaptive_points(&Rule::strang_fix6(), [3, 0, 5]);
    assert!((w.iter().sum::<f64>() - 0.5).abs() < 1e-15);
}

fn spec(rule: Rule) -> QuadratureSpec {
    QuadratureSpec {
        rule,
        ..QuadratureSpec::default()
    }
}

/// The default rule's error (against a degree-18 rule) is far below the discretisation
/// error (against the exact sphere) for every quantity.
#[test]
fn quadrature_error_is_below_the_discretisation_error() {
    let mut meshes = Vec::new();
    for level in [2, 3, 4] {
        let (mesh, p) = icosphere(level).unwrap();
        let x = fit_limit_positions(&mesh, &p).unwrap();
        meshes.push((format!("icosphere {level}"), mesh, x));
        if level < 4 {
            let (mesh, x) = refined_sphere(level).unwrap();
            meshes.push((format!("refined sphere {level}"), mesh, x));
        }
    }
    for (level, mesh, x) in meshes {
        let lo =
            score_mesh_with(&mesh, &x, 1.0, [0.0, 0.0, 1.0], &QuadratureSpec::default()).unwrap();
        let mid = score_mesh_with(&mesh, &x, 1.0, [0.0, 0.0, 1.0], &spec(Rule::radon7())).unwrap();
        let hi = score_mesh_with(
            &mesh,
            &x,
            1.0,
            [0.0, 0.0, 1.0],
            &spec(Rule::collapsed_gauss(10)),
        )
        .unwrap();
        let rows = [
            ("area", lo.area_abs, mid.area_abs, hi.area_abs, 4.0 * PI),
            (
                "volume",
                lo.volume_abs,
                mid.volume_abs,
                hi.volume_abs,
                4.0 * PI / 3.0,
            ),
            ("bending", lo.bending, mid.bending, hi.bending, 8.0 * PI),
            ("flexo", lo.flexo, mid.flexo, hi.flexo, -4.0 * PI / 3.0),
        ];
        for (name, l, m, h, exact) in rows {
            let (q, q7, d) = ((l - h).abs(), (m - h).abs(), (h - exact).abs());
            eprintln!("level {level} {name}: quadrature 6-pt {q:.2e}, 7-pt {q7:.2e}, discretisation {d:.2e}");
            assert!(
                q < 0.1 * d,
                "level {level} {name}: quadrature error {q} vs discretisation {d}"
            );
        }
    }
}

#[test]
fn gauss_bonnet_on_perturbed_meshes() {
    for (level, amp, tol) in [(2usize, 0.2, 3e-3), (3, 0.2, 3e-3), (4, 0.1, 1e-3)] {
        let (mesh, x) = perturbed(level, amp, 100 + level as u64);
        let r =
            score_mesh_with(&mesh, &x, 0.0, [0.0, 0.0, 1.0], &QuadratureSpec::default()).unwrap();
        let hi = score_mesh_with(
            &mesh,
            &x,
            0.0,
            [0.0, 0.0, 1.0],
            &spec(Rule::collapsed_gauss(10)),
        )
        .unwrap();
        let (e, eh) = (
            r.gaussian_curvature_integral - 4.0 * PI,
            hi.gaussian_curvature_integral - 4.0 * PI,
        );
        eprintln!("Gauss–Bonnet level {level}: 6-pt error {e:.2e}, degree-18 error {eh:.2e}");
        assert!(e.abs() < tol, "level {level}: {e}");
        assert!(eh.abs() < 1e-5, "level {level}: {eh}");
    }
}

#[test]
fn gauss_bonnet_with_singular_valences_3_and_7() {
    // Subdivided bipyramids: valence 7 apexes (unbounded curvature) and the octahedron-like
    // equator; and a mesh with a valence-3 vertex (a tetrahedron corner, subdivided).
    let k = 7;
    let mut pos = vec![[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
    let mut faces = Vec::new();
    for i in 0..k {
        let a = 2.0 * PI * i as f64 / k as f64;
        pos.push([a.cos(), a.sin(), 0.1 * (i as f64).sin()]);
        let (p, q) = (2 + i, 2 + (i + 1) % k);
        faces.push([0, p, q]);
        faces.push([1, q, p]);
    }
    let m = Mesh::new(pos.len(), faces).unwrap();
    let (m, pos) = loop_subdivide(&m, &pos).unwrap();
    let (m, pos) = loop_subdivide(&m, &pos).unwrap();
    let tet = Mesh::new(4, vec![[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]]).unwrap();
    let tp = vec![
        [1.0, 1.0, 1.0],
        [1.0, -1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, 1.0],
    ];
    let (t2, tp2) = loop_subdivide(&tet, &tp).unwrap();
    let (t3, tp3) = loop_subdivide(&t2, &tp2).unwrap();
    let (t4, tp4) = loop_subdivide(&t3, &tp3).unwrap();
    for (mesh, x) in [(m, pos), (t4, tp4)] {
        let r =
            score_mesh_with(&mesh, &x, 0.0, [0.0, 0.0, 1.0], &QuadratureSpec::default()).unwrap();
        let hi = score_mesh_with(
            &mesh,
            &x,
            0.0,
            [0.0, 0.0, 1.0],
            &spec(Rule::collapsed_gauss(8)),
        )
        .unwrap();
        assert!(!r.warnings.is_empty());
        let (e, eh) = (
            r.gaussian_curvature_integral - 4.0 * PI,
            hi.gaussian_curvature_integral - 4.0 * PI,
        );
        eprintln!("Gauss–Bonnet with singular vertices ({} warnings): 6-pt error {e:.2e}, degree-14 error {eh:.2e}", r.warnings.len());
        assert!(e.abs() < 5e-4, "{e}");
        assert!(eh.abs() < 1e-6, "{eh}");
        assert!(r.bending.is_finite() && r.area_abs > 0.0);
    }
}

#[test]
fn limit_stencil_gives_the_limit_points_and_normals() {
    let (mesh, pos) = perturbed(2, 0.2, 3);
    let lp = limit_positions(&mesh, &pos);
    let ln = limit_normals(&mesh, &pos);
    for (_, w) in limit_position_stencil(&mesh, 0).iter().skip(1) {
        assert_eq!(*w, limit_position_weights(5).1);
    }
    assert!((limit_position_weights(6).0 - 0.5).abs() < 1e-15);
    for f in [0usize, 17, 101, 200] {
        let v = mesh.faces()[f][0];
        // Approach the corner: the surface point tends to the limit point (C¹: error ∝ dist).
        let g = point_geometry(&jet_at(&mesh, &pos, f, [1e-7, 1e-7], false));
        for c in 0..3 {
            assert!((g.x[c] - lp[v][c]).abs() < 1e-5, "face {f} position");
            assert!((g.n[c] - ln[v][c]).abs() < 1e-3, "face {f} normal");
        }
    }
    // Fitting: control points whose limit points are the given targets.
    let (m2, p2) = icosphere(3).unwrap();
    let x = fit_limit_positions(&m2, &p2).unwrap();
    let l = limit_positions(&m2, &x);
    for (a, b) in l.iter().zip(&p2) {
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() < 1e-14);
        }
    }
}
