//! The analytic limits of method (i) (issue 18): the sphere, free and confined, where σ and
//! P are not unique; the near-sphere against second-order shape theory (docs/near-sphere.md);
//! branch labels checked against the shapes they name; honest outcomes of the single-cap
//! family past its fold and of the confined sphere start of method (ii).

use flexovesicle::axisym::{self, sphere, AxisymOptions, AxisymSolution, Branch};
use flexovesicle::model::{Confinement, Params, Status};
use flexovesicle::pipeline::report::axisym_json;
use std::f64::consts::PI;
use std::process::Command;

fn solve(a: f64, v: f64, e: f64, c: Confinement, b: Option<Branch>) -> AxisymSolution {
    let p = Params::new(a, Some(v), e, c).unwrap();
    let opts = AxisymOptions {
        branch: b,
        ..Default::default()
    };
    axisym::solve(&p, &opts).unwrap().unwrap()
}

#[test]
fn confined_sphere_is_converged_with_documented_multipliers() {
    for e in [0.0, 3.0, -3.0] {
        let s = solve(1.0, 1.0, e, Confinement::Confined, None);
        assert_eq!(s.status, Status::Converged, "e = {e}: {}", s.reason);
        let exact = 8.0 * PI - 4.0 * PI / 3.0 * e;
        assert!((s.eval.energy - exact).abs() < 1e-12, "{}", s.eval.energy);
        // the wall reaction f(t) = −(2σ + P − 2e cos²t) is ≥ 0 with minimum 0, P = 12
        let c = 2.0 * s.sigma + s.pressure;
        let fmin = (0..=100)
            .map(|i| {
                let t = PI * i as f64 / 100.0;
                -(c - 2.0 * e * t.cos().powi(2))
            })
            .fold(f64::INFINITY, f64::min);
        assert!(fmin.abs() < 1e-12, "e = {e}: min f = {fmin}");
        assert_eq!(s.pressure, 12.0);
        let j = axisym_json(&s);
        assert_eq!(j["multipliers_unique"], false);
        assert!(j["multipliers_note"]
            .as_str()
            .unwrap()
            .contains("not unique"));
        assert_eq!(j["contacts"][0][1], PI);
    }
    // a state that is not the sphere keeps unique multipliers
    let s = solve(1.0, 0.9, 0.0, Confinement::Free, Some(Branch::Prolate));
    assert_eq!(axisym_json(&s)["multipliers_unique"], true);
}

#[test]
fn free_sphere_and_its_near_sphere_limit() {
    for e in [0.0, 2.0] {
        let s = solve(1.0, 1.0, e, Confinement::Free, None);
        assert_eq!(s.status, Status::Converged);
        assert!((s.eval.energy - (8.0 * PI - 4.0 * PI / 3.0 * e)).abs() < 1e-12);
    }
    // the near-sphere family at e = 0 tends to the sphere's reported (σ, P) = (−6, 12)
    let s = solve(1.0, 0.99999, 0.0, Confinement::Free, None);
    assert_eq!(s.status, Status::Converged, "{}", s.reason);
    assert_eq!(s.branch, Some(Branch::Prolate));
    assert!((s.sigma + 6.0).abs() < 0.02 && (s.pressure - 12.0).abs() < 0.03);
    let th = sphere::energy(1.0, 1e-5, 0.0, 1.0);
    assert!((s.eval.energy - th).abs() < 1e-6, "{} {th}", s.eval.energy);
}

/// E* of both near-sphere branches against the second-order theory: the error of the
/// energy falls like δ² (the first neglected order), and the field splitting
/// ∂E*/∂e|prolate − ∂E*/∂e|oblate = −(32π/15)√(5δ/3) holds to O(δ^{3/2}).
#[test]
fn near_sphere_branches_follow_second_order_theory() {
    let mut errs = Vec::new();
    for d in [4e-3, 1e-3] {
        let v = 1.0 - d;
        let mut de = [0.0; 2];
        for (k, (b, sg)) in [(Branch::Prolate, 1.0), (Branch::Oblate, -1.0)]
            .into_iter()
            .enumerate()
        {
            let s = solve(1.0, v, 0.0, Confinement::Free, Some(b));
            assert_eq!(s.status, Status::Converged, "{b:?} {d}: {}", s.reason);
            let err = (s.eval.energy - sphere::energy(1.0, d, 0.0, sg)).abs();
            assert!(err < 40.0 * d * d, "{b:?} δ = {d}: error {err}");
            errs.push(err);
            de[k] = s.eval.flexo_integral;
        }
        let split = de[0] - de[1];
        let theory = -32.0 * PI / 15.0 * (5.0 * d / 3.0).sqrt();
        assert!(
            (split - theory).abs() < 20.0 * d.powf(1.5),
            "δ = {d}: split {split}, theory {theory}"
        );
    }
    // the energy error falls by ≈ 16 for δ / 4 (order δ²): at least by 8
    assert!(
        errs[0] / errs[2] > 8.0 && errs[1] / errs[3] > 8.0,
        "{errs:?}"
    );
}

#[test]
fn branch_labels_are_checked_against_the_shape() {
    // the oblate shape is not returned as a stomatocyte, nor a two-necked state as prolate
    let s = solve(1.0, 0.5, 0.0, Confinement::Free, Some(Branch::Prolate));
    assert_eq!(s.status, Status::NotFound);
    assert!(s.reason.contains("necks"), "{}", s.reason);
    // a correct label passes; the label is the shape's
    let s = solve(1.0, 0.85, 0.0, Confinement::Free, Some(Branch::Oblate));
    assert_eq!(s.status, Status::Converged);
    assert!(axisym::branch::check(&s.eval.samples, Branch::Oblate).is_ok());
    assert!(axisym::branch::check(&s.eval.samples, Branch::Stomatocyte).is_err());
    // without --branch the answer carries the label of its shape (v = 0.95: prolate)
    let s = solve(1.0, 0.95, 0.0, Confinement::Free, None);
    assert_eq!(s.branch, Some(Branch::Prolate));
    assert_eq!(
        axisym::branch::classify(&s.eval.samples),
        Some(Branch::Prolate)
    );
}

fn cli(args: &[&str]) -> (i32, serde_json::Value) {
    let out = Command::new(env!("CARGO_BIN_EXE_flexovesicle"))
        .args(args)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let v = serde_json::from_str(&text).unwrap_or(serde_json::Value::Null);
    (out.status.code().unwrap_or(-1), v)
}

#[test]
fn stomatocyte_label_on_an_oblate_shape_is_not_found() {
    let (code, j) = cli(&[
        "axisym",
        "--free",
        "--area",
        "1",
        "--volume",
        "0.85",
        "--branch",
        "stomatocyte",
        "--json",
    ]);
    assert_eq!(code, 1);
    assert_eq!(j["status"], "not_found");
    assert!(j["reason"].as_str().unwrap().contains("no invagination"));
}

#[test]
fn cap_family_reports_the_field_it_reached() {
    let (code, j) = cli(&["axisym", "--contact", "cap", "--field", "10", "--json"]);
    assert_eq!(code, 1);
    assert_eq!(j["status"], "no_solution_on_branch");
    assert_eq!(j["field_requested"], 10.0);
    let e = j["field"].as_f64().unwrap();
    assert!(e > 0.0 && e < 0.31, "field reached {e}");
    assert!(j["reason"].as_str().unwrap().contains("folds"));
}

#[test]
fn confined_sphere_start_uses_the_reduced_area() {
    let (mesh, x) = flexovesicle::solve::start::confined_sphere(2, 0.9)
        .unwrap()
        .unwrap();
    let r = flexovesicle::surface::limit_positions(&mesh, &x)
        .iter()
        .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
        .fold(0.0, f64::max);
    assert!((r - 0.9f64.sqrt()).abs() < 1e-9, "{r}");
    // a > 1: no sphere of that area fits; an outcome, not bad input
    let why = flexovesicle::solve::start::confined_sphere(2, 1.2)
        .unwrap()
        .unwrap_err();
    assert!(why.contains("does not fit"), "{why}");
    let (code, j) = cli(&[
        "relax", "--init", "sphere", "--area", "1.2", "--volume", "0.8", "--level", "1", "--json",
    ]);
    assert_eq!(code, 1);
    assert_eq!(j["status"], "not_found");
    assert!(j["reason"].as_str().unwrap().contains("does not fit"));
}

/// Method (ii) at the sphere: the Loop sphere of the level, converged, E within the
/// discretisation error of 8π − (4π/3)e a, σ and P the same documented choice as method (i).
#[test]
fn fem_sphere_is_converged_and_agrees_with_method_i() {
    use flexovesicle::pipeline::{self, report, Problem};
    for (free, e) in [(true, 0.0), (false, 3.0), (false, -3.0)] {
        let mut pb = Problem::fem(1.0, Some(1.0), e, 2);
        if free {
            pb = pb.unconfined();
        }
        let s = pipeline::solve(&pb).unwrap();
        assert_eq!(s.status, Status::Converged, "{}", s.reason);
        let st = s.state.as_ref().unwrap();
        let exact = 8.0 * PI - 4.0 * PI / 3.0 * e;
        assert!(
            (st.energy.total - exact).abs() < 1e-3 * exact,
            "{}",
            st.energy.total
        );
        let c = if free {
            Confinement::Free
        } else {
            Confinement::Confined
        };
        let ax = solve(1.0, 1.0, e, c, None);
        assert_eq!((st.sigma, st.pressure), (ax.sigma, ax.pressure));
        let j = report::json(&s);
        assert_eq!(j["multipliers_unique"], false);
        assert!(j["residual"].is_null());
    }
}

/// Near the sphere (a = 1, v = 0.999, free): both methods converge and agree.
#[test]
fn near_sphere_free_both_methods_agree() {
    use flexovesicle::pipeline::{self, Problem};
    let ax = solve(1.0, 0.999, 0.0, Confinement::Free, None);
    assert_eq!(ax.status, Status::Converged);
    let s = pipeline::solve(&Problem::fem(1.0, Some(0.999), 0.0, 2).unconfined()).unwrap();
    assert_eq!(s.status, Status::Converged, "{}", s.reason);
    let st = s.state.unwrap();
    let rel = (st.energy.total - ax.eval.energy).abs() / ax.eval.energy;
    assert!(
        rel < 1e-4,
        "FE {} vs method (i) {}",
        st.energy.total,
        ax.eval.energy
    );
    assert!(
        (st.sigma - ax.sigma).abs() < 0.05 * ax.sigma.abs(),
        "{} {}",
        st.sigma,
        ax.sigma
    );
}

/// Near the sphere in the container (a = 1, v = 0.999): method (ii) keeps the dimple of
/// method (i) and converges to a minimum (stability index 0) within the level-3
/// discretisation error of method (i) (0.4 % in E, 8 % in σ: the dimple's radius 0.30 spans
/// two edges of 642 vertices). Without the compressed start (multipliers from 0, ρ = 1e4)
/// the first steps pressed the dimple onto the wall and the run ended `max_iterations` with
/// the area 4.6e-4 short.
#[test]
fn near_sphere_confined_both_methods_agree() {
    use flexovesicle::pipeline::{self, Problem};
    let ax = solve(1.0, 0.999, 0.0, Confinement::Confined, None);
    assert_eq!(ax.status, Status::Converged);
    let s = pipeline::solve(&Problem::fem(1.0, Some(0.999), 0.0, 3)).unwrap();
    assert_eq!(s.status, Status::Converged, "{}", s.reason);
    let j = flexovesicle::pipeline::report::json(&s);
    assert_eq!(j["stability_index"], 0, "{}", j["lowest_eigenvalues"]);
    let st = s.state.unwrap();
    let rel = (st.energy.total - ax.eval.energy).abs() / ax.eval.energy;
    assert!(
        rel < 1e-2,
        "FE {} vs method (i) {}",
        st.energy.total,
        ax.eval.energy
    );
    // the dimple is kept: E* − 8π = 1.64 by method (i), ≈ 0 once pressed onto the wall
    assert!(st.energy.total - 8.0 * PI > 1.5, "{}", st.energy.total);
    assert!(
        (st.sigma - ax.sigma).abs() < 0.1 * ax.sigma.abs()
            && (st.pressure - ax.pressure).abs() < 0.1 * ax.pressure,
        "σ {} {}, P {} {}",
        st.sigma,
        ax.sigma,
        st.pressure,
        ax.pressure
    );
}

/// J₂(x) by its power series (|x| ≲ 10: 40 terms are far below f64 resolution).
fn bessel_j2(x: f64) -> f64 {
    let mut term = (x / 2.0).powi(2) / 2.0;
    let mut sum = term;
    for m in 1..40 {
        term *= -(x / 2.0).powi(2) / (m as f64 * (m + 2) as f64);
        sum += term;
    }
    sum
}

/// The confined near-sphere a = 1, v = 1 − δ (docs/near-sphere.md §6): method (i) finds the
/// one-dimple state (a contact cap over all but a polar cap of radius ≈ (8δ)^{1/4}), and it
/// tends to the clamped-plate theory: the energy's error falls like δ (the first neglected
/// order: tenfold per decade), σ and P are right to O(1) while they grow like δ^{−1/2}, and
/// ∂E*/∂v = −(4π/3)P holds along the branch.
#[test]
fn confined_near_sphere_follows_the_dimple_theory() {
    assert!(bessel_j2(sphere::J2_FIRST_ZERO).abs() < 1e-15);
    let mut errs = Vec::new();
    for d in [1e-3, 1e-4, 1e-5] {
        let s = solve(1.0, 1.0 - d, 0.0, Confinement::Confined, None);
        assert_eq!(s.status, Status::Converged, "δ = {d}: {}", s.reason);
        let th = sphere::confined_dimple(d);
        let err = s.eval.energy - th.energy;
        // E* − 8π against its leading term: within 1 % at δ = 1e-3
        assert!(
            err.abs() < 0.01 * (th.energy - 8.0 * PI),
            "δ = {d}: error {err}"
        );
        errs.push(err.abs());
        assert!(
            (s.sigma - th.sigma).abs() < 20.0,
            "δ = {d}: σ {} {}",
            s.sigma,
            th.sigma
        );
        assert!(
            (s.pressure - th.pressure).abs() < 3.0,
            "δ = {d}: P {} {}",
            s.pressure,
            th.pressure
        );
        // one contact interval from a pole; the free part is the dimple about the other
        let c = &s.eval.contacts;
        assert_eq!(c.len(), 1, "δ = {d}: contacts {c:?}");
        let free = if c[0][0] < 1e-9 {
            PI - c[0][1]
        } else {
            c[0][0]
        };
        assert!(
            (free - th.radius).abs() < 0.02 * th.radius,
            "δ = {d}: free cap {free}, theory {}",
            th.radius
        );
    }
    // order 1 in δ: the error falls about tenfold per decade (at least sevenfold)
    assert!(
        errs[0] / errs[1] > 7.0 && errs[1] / errs[2] > 7.0,
        "{errs:?}"
    );
    // the envelope identity ∂E*/∂v = −(4π/3)P by central differences at δ = 1e-3
    let h = 1e-5;
    let (sp, sm, s0) = (
        solve(1.0, 0.999 + h, 0.0, Confinement::Confined, None),
        solve(1.0, 0.999 - h, 0.0, Confinement::Confined, None),
        solve(1.0, 0.999, 0.0, Confinement::Confined, None),
    );
    let de_dv = (sp.eval.energy - sm.eval.energy) / (2.0 * h);
    let want = -4.0 * PI / 3.0 * s0.pressure;
    assert!(
        (de_dv - want).abs() < 1e-4 * want.abs(),
        "∂E*/∂v = {de_dv}, −(4π/3)P = {want}"
    );
}
