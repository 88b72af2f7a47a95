//! Invariances: translation and rotation (flexo: rotations about f only), bending under
//! scaling, flexo even in f.

mod common;
use common::perturbed;
use flexovesicle::surface::{Discretization, QuadratureSpec};
use flexovesicle::terms::*;

fn rot(axis: [f64; 3], ang: f64) -> [[f64; 3]; 3] {
    let r = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let [x, y, z] = [axis[0] / r, axis[1] / r, axis[2] / r];
    let (s, c) = ang.sin_cos();
    let t = 1.0 - c;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

fn apply(m: &[[f64; 3]; 3], p: &[[f64; 3]]) -> Vec<[f64; 3]> {
    p.iter()
        .map(|q| {
            let mut o = [0.0; 3];
            for i in 0..3 {
                o[i] = m[i][0] * q[0] + m[i][1] * q[1] + m[i][2] * q[2];
            }
            o
        })
        .collect()
}

struct Setup {
    disc: Discretization,
    x: Vec<[f64; 3]>,
}

fn setup() -> Setup {
    let (mesh, x) = perturbed(3, 0.2, 77);
    Setup {
        disc: Discretization::new(&mesh, &QuadratureSpec::default()).unwrap(),
        x,
    }
}

fn e(s: &Setup, x: &[[f64; 3]], t: &dyn Term) -> f64 {
    energy(&s.disc, x, &[t]).unwrap()
}

const F: [f64; 3] = [0.36, 0.48, 0.8];

#[test]
fn all_terms_are_translation_invariant() {
    let s = setup();
    let y: Vec<[f64; 3]> =
        s.x.iter()
            .map(|p| [p[0] + 0.7, p[1] - 1.9, p[2] + 3.1])
            .collect();
    let fl = Flexo::new(2.5, F);
    for t in [&Area as &dyn Term, &Volume, &Bending, &fl] {
        let (a, b) = (e(&s, &s.x, t), e(&s, &y, t));
        // The volume integrand (1/3) x·n changes by (1/3) c·n, whose integral vanishes
        // exactly only for exact integration: invariant to quadrature accuracy.
        let tol = if t.name() == "volume" { 1e-6 } else { 1e-12 };
        assert!(
            (a - b).abs() < tol * a.abs().max(1.0),
            "{}: {a} vs {b}",
            t.name()
        );
    }
}

#[test]
fn area_volume_bending_are_rotation_invariant_flexo_only_about_f() {
    let s = setup();
    let r = rot([0.2, -0.7, 0.4], 0.9);
    let y = apply(&r, &s.x);
    for t in [&Area as &dyn Term, &Volume, &Bending] {
        let (a, b) = (e(&s, &s.x, t), e(&s, &y, t));
        assert!((a - b).abs() < 1e-12 * a.abs(), "{}: {a} vs {b}", t.name());
    }
    let fl = Flexo::new(2.5, F);
    let (a, b) = (e(&s, &s.x, &fl), e(&s, &y, &fl));
    assert!(
        (a - b).abs() > 1e-4 * a.abs(),
        "flexo must change under a general rotation"
    );
    let yf = apply(&rot(F, 1.3), &s.x);
    let c = e(&s, &yf, &fl);
    assert!((a - c).abs() < 1e-12 * a.abs(), "flexo about f: {a} vs {c}");
}

#[test]
fn bending_is_scale_invariant_area_and_volume_scale() {
    let s = setup();
    let k = 2.7;
    let y: Vec<[f64; 3]> = s.x.iter().map(|p| [k * p[0], k * p[1], k * p[2]]).collect();
    let (a, b) = (e(&s, &s.x, &Bending), e(&s, &y, &Bending));
    assert!((a - b).abs() < 1e-12 * a);
    let (a, b) = (e(&s, &s.x, &Area), e(&s, &y, &Area));
    assert!((b - k * k * a).abs() < 1e-12 * b);
    let (a, b) = (e(&s, &s.x, &Volume), e(&s, &y, &Volume));
    assert!((b - k * k * k * a).abs() < 1e-12 * b);
}

#[test]
fn flexo_is_even_in_the_field_direction() {
    let s = setup();
    let (p, m) = (Flexo::new(-4.0, F), Flexo::new(-4.0, [-F[0], -F[1], -F[2]]));
    let (a, b) = (e(&s, &s.x, &p), e(&s, &s.x, &m));
    assert!((a - b).abs() < 1e-13 * a.abs(), "{a} vs {b}");
    let (_, ga) = energy_gradient(&s.disc, &s.x, &[&p]).unwrap();
    let (_, gb) = energy_gradient(&s.disc, &s.x, &[&m]).unwrap();
    assert!(ga.iter().zip(&gb).all(|(x, y)| (x - y).abs() < 1e-12));
}

#[test]
fn gradient_of_rigid_motions_vanishes() {
    // Translations: Σ_v ∂E/∂x_v = 0 for every term (volume: to quadrature accuracy).
    let s = setup();
    let fl = Flexo::new(2.5, F);
    for t in [&Area as &dyn Term, &Volume, &Bending, &fl] {
        let (_, g) = energy_gradient(&s.disc, &s.x, &[t]).unwrap();
        let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        for c in 0..3 {
            let sum: f64 = (0..s.x.len()).map(|v| g[3 * v + c]).sum();
            let tol = if t.name() == "volume" { 1e-6 } else { 1e-11 };
            assert!(
                sum.abs() < tol * norm,
                "{} translation {c}: {sum}",
                t.name()
            );
        }
    }
}
