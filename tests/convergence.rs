//! Convergence to analytic surfaces: the unit sphere and prolate / oblate spheroids, with
//! control meshes whose limit surface passes through the exact surface at every vertex
//! (solved with the limit-position stencil), and plain icospheres for comparison.

mod common;
use common::orders;
use flexovesicle::surface::quadrature::gauss_legendre;
use flexovesicle::surface::{fit_limit_positions, icosphere, refined_sphere};
use flexovesicle::terms::score_mesh;
use std::f64::consts::PI;

const E: f64 = 1.0;

/// Exact (area, volume, bending, flexo with f = z) of the spheroid ρ = a sin θ, z = c cos θ,
/// by 1-D Gauss–Legendre quadrature in θ (200 points; the integrands are smooth).
fn spheroid_exact(a: f64, c: f64) -> [f64; 4] {
    let (x, w) = gauss_legendre(200);
    let mut out = [0.0, 4.0 * PI * a * a * c / 3.0, 0.0, 0.0];
    for (xi, wi) in x.iter().zip(&w) {
        let th = 0.5 * PI * (xi + 1.0);
        let wt = 0.5 * PI * wi;
        let (st, ct) = th.sin_cos();
        let sp = (a * a * ct * ct + c * c * st * st).sqrt(); // |dx/dθ|
        let rho = a * st;
        let da = 2.0 * PI * rho * sp * wt;
        let k1 = a * c / sp.powi(3); // meridian curvature
        let k2 = c / (a * sp); // parallel curvature
        let h = 0.5 * (k1 + k2);
        let nz = a * ct / sp;
        out[0] += da;
        out[2] += 2.0 * h * h * da;
        out[3] += 0.5 * E * (nz * nz - 1.0) * da;
    }
    out
}

/// Errors (area, volume, bending, flexo) of the spheroid (a, a, c) at icosphere levels.
fn errors(a: f64, c: f64, levels: &[usize], fit: bool) -> Vec<[f64; 4]> {
    let exact = spheroid_exact(a, c);
    levels
        .iter()
        .map(|&l| {
            let (mesh, p) = icosphere(l).unwrap();
            let targets: Vec<[f64; 3]> = p.iter().map(|q| [a * q[0], a * q[1], c * q[2]]).collect();
            let x = if fit {
                fit_limit_positions(&mesh, &targets).unwrap()
            } else {
                targets
            };
            let r = score_mesh(&mesh, &x, E, [0.0, 0.0, 1.0]).unwrap();
            let got = [r.area_abs, r.volume_abs, r.bending, r.flexo];
            let mut e = [0.0; 4];
            for k in 0..4 {
                e[k] = (got[k] - exact[k]).abs();
            }
            e
        })
        .collect()
}

const NAMES: [&str; 4] = ["area", "volume", "bending", "flexo"];

/// Prints errors and orders, and asserts the order of the last pair of levels for each
/// quantity against `[lo, hi]` ranges, plus monotone decrease.
fn report(label: &str, levels: &[usize], err: &[[f64; 4]], ranges: [(f64, f64); 4]) {
    for k in 0..4 {
        let e: Vec<f64> = err.iter().map(|r| r[k]).collect();
        eprintln!(
            "{label} {}: errors {:?} at levels {:?}; orders {:?}",
            NAMES[k],
            e.iter().map(|v| format!("{v:.2e}")).collect::<Vec<_>>(),
            levels,
            orders(&e)
                .iter()
                .map(|v| format!("{v:.2}"))
                .collect::<Vec<_>>()
        );
    }
    for k in 0..4 {
        let e: Vec<f64> = err.iter().map(|r| r[k]).collect();
        let o = orders(&e);
        assert!(
            e.windows(2).all(|w| w[1] < w[0]),
            "{label} {}: errors do not decrease",
            NAMES[k]
        );
        let last = *o.last().unwrap();
        let (lo, hi) = ranges[k];
        assert!(
            (lo..=hi).contains(&last),
            "{label} {}: order {last} not in [{lo}, {hi}]",
            NAMES[k]
        );
    }
}

#[test]
fn spheroid_reference_is_the_sphere_for_a_equal_c() {
    let s = spheroid_exact(1.0, 1.0);
    assert!((s[0] - 4.0 * PI).abs() < 1e-13);
    assert!((s[2] - 8.0 * PI).abs() < 1e-12);
    assert!((s[3] + 4.0 * PI * E / 3.0).abs() < 1e-13);
}

#[test]
fn sphere_with_limit_points_on_the_sphere_converges() {
    let levels = [2, 3, 4, 5];
    let err = errors(1.0, 1.0, &levels, true);
    report(
        "fitted sphere",
        &levels,
        &err,
        [(2.7, 3.3), (2.7, 3.3), (0.9, 1.3), (2.7, 3.3)],
    );
}

#[test]
fn plain_icosphere_for_comparison() {
    let levels = [2, 3, 4, 5];
    let err = errors(1.0, 1.0, &levels, false);
    report(
        "plain icosphere",
        &levels,
        &err,
        [(1.8, 2.2), (1.8, 2.2), (0.9, 1.3), (1.8, 2.2)],
    );
}

#[test]
fn prolate_spheroid_converges() {
    let levels = [2, 3, 4, 5];
    let err = errors(0.8, 1.25, &levels, true);
    report(
        "prolate 0.8:1.25",
        &levels,
        &err,
        [(2.7, 3.3), (2.7, 3.3), (0.9, 1.3), (2.7, 3.3)],
    );
}

#[test]
fn oblate_spheroid_converges() {
    let levels = [2, 3, 4, 5];
    let err = errors(1.2, 0.7, &levels, true);
    report(
        "oblate 1.2:0.7",
        &levels,
        &err,
        [(2.7, 3.3), (2.7, 3.3), (0.9, 1.3), (2.7, 3.3)],
    );
}

/// Control meshes with a smooth vertex distribution ([`refined_sphere`]): the same
/// connectivity as the icospheres, limit points on the sphere, higher orders.
#[test]
fn sphere_on_loop_refined_control_meshes_converges_faster() {
    let levels = [2usize, 3, 4, 5];
    let err: Vec<[f64; 4]> = levels
        .iter()
        .map(|&l| {
            let (mesh, x) = refined_sphere(l).unwrap();
            assert_eq!(mesh.n_vertices(), icosphere(l).unwrap().0.n_vertices());
            let r = score_mesh(&mesh, &x, E, [0.0, 0.0, 1.0]).unwrap();
            [
                (r.area_abs - 4.0 * PI).abs(),
                (r.volume_abs - 4.0 * PI / 3.0).abs(),
                (r.bending - 8.0 * PI).abs(),
                (r.flexo + 4.0 * PI * E / 3.0).abs(),
            ]
        })
        .collect();
    report(
        "refined sphere",
        &levels,
        &err,
        [(3.6, 4.4), (3.6, 4.4), (2.0, 2.8), (3.6, 4.4)],
    );
}

/// Spheroids on smoothly distributed control meshes: refined sphere meshes mapped by
/// (x, y, z) ↦ (a x, a y, c z) at the limit points, then refitted.
#[test]
fn spheroids_on_loop_refined_control_meshes_converge_faster() {
    for (a, c) in [(0.8, 1.25), (1.2, 0.7)] {
        let exact = spheroid_exact(a, c);
        let levels = [2usize, 3, 4, 5];
        let err: Vec<[f64; 4]> = levels
            .iter()
            .map(|&l| {
                let (mesh, x) = refined_sphere(l).unwrap();
                let lp = flexovesicle::surface::limit_positions(&mesh, &x);
                let t: Vec<[f64; 3]> = lp.iter().map(|q| [a * q[0], a * q[1], c * q[2]]).collect();
                let y = fit_limit_positions(&mesh, &t).unwrap();
                let r = score_mesh(&mesh, &y, E, [0.0, 0.0, 1.0]).unwrap();
                let got = [r.area_abs, r.volume_abs, r.bending, r.flexo];
                let mut e = [0.0; 4];
                for k in 0..4 {
                    e[k] = (got[k] - exact[k]).abs();
                }
                e
            })
            .collect();
        report(
            &format!("refined spheroid {a}:{c}"),
            &levels,
            &err,
            [(3.0, 4.6), (3.0, 4.6), (1.8, 3.0), (3.0, 4.6)],
        );
    }
}
