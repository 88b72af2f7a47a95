//! The paper's damped dynamics with fixed penalties (`solve::relax_damped`), the baseline
//! for the Newton solver: a free sphere of fixed area comes to rest near 8π (and near the
//! Newton result on the same mesh), the penalty leaves the constraint errors `c ≈ σĀ/k` that
//! a penalty must (σ, P estimates agree with the Newton multipliers), the soft container
//! pushes back with small penetration, the time cap is honoured and reported, bad options are
//! refused; the CLI's `--method damped`.
#![cfg(feature = "damped")]

use flexovesicle::model::{Confinement, Params};
use flexovesicle::solve::{
    relax, relax_damped, start, Damped, DampedOptions, DampedStatus, RelaxOptions,
};
use std::f64::consts::PI;

mod common;
use common::run;

fn damped(level: usize, area: f64, k: f64, volume: Option<f64>, opts: &DampedOptions) -> Damped {
    let (mesh, x0) = start::spheroid(level, area, k).unwrap();
    let p = Params::new(area, volume, 0.0, Confinement::Free).unwrap();
    relax_damped(&mesh, &x0, &p, opts, None).unwrap()
}

/// Level 2, area only, e = 0, from a spheroid 1 : 1.3: at rest within the default tolerances
/// (constraint errors ≤ 1e-4) in well under the cap; E ≥ 8π and E − 8π below the level-2
/// discretisation error of the Newton solver (3.2e-3); within 2e-4 of Newton's E on the same
/// start (measured 1.1e-4: with normal motion the stationary shape depends on the path at the
/// level of the discretisation error, and σ = 0 here so the penalty adds nothing); σ ≈ 0.
#[test]
fn free_sphere_of_fixed_area_comes_to_rest_near_8pi() {
    let opts = DampedOptions {
        tolerance: 1e-4,
        kinetic_tolerance: 1e-10,
        time_cap: 120.0,
        ..Default::default()
    };
    let r = damped(2, 1.0, 1.3, None, &opts);
    assert_eq!(r.status, DampedStatus::Stationary, "{}", r.reason);
    assert!(r.is_stationary());
    assert!(r.wall_time < r.time_cap);
    assert!(r.area_error.abs() <= 1e-4, "{}", r.area_error);
    assert!(r.volume_error.is_none() && r.pressure == 0.0);
    let de = r.energy - 8.0 * PI;
    assert!((0.0..3.3e-3).contains(&de), "E − 8π = {de}");
    let (mesh, x0) = start::spheroid(2, 1.0, 1.3).unwrap();
    let p = Params::new(1.0, None, 0.0, Confinement::Free).unwrap();
    let n = relax(&mesh, &x0, &p, &RelaxOptions::default(), None).unwrap();
    assert!(
        (r.energy - n.energy).abs() <= 2e-4,
        "damped {} vs Newton {}",
        r.energy,
        n.energy
    );
    assert!(r.sigma.abs() <= 1e-3, "σ = {}", r.sigma);
    // The history runs from the start to the final state, energy falling overall.
    let (h0, h1) = (r.history[0], *r.history.last().unwrap());
    assert_eq!(h0.step, 0);
    assert_eq!(h1.step, r.steps);
    assert!(h1.energy < h0.energy && h1.wall_time <= r.wall_time);
}

/// Level 1, a = 1, v = 0.9 (σ, P ≠ 0): at rest for k = 1e4 and 1e5; the relative errors
/// scale as 1/k (ratio 10 within 5%), the penalty estimates σ = k c_A/Ā, P = k c_V/V̄ agree
/// with the Newton multipliers within 5% (the path dependence of normal motion), and the
/// signs follow `∇E + σ∇A + P∇V = 0`: c_A has the sign of σ, c_V that of P.
#[test]
fn penalty_constraint_errors_scale_as_one_over_the_penalty() {
    let k_shape = start::spheroid_aspect(0.9, true).unwrap();
    let (mesh, x0) = start::spheroid(1, 1.0, k_shape).unwrap();
    let p = Params::new(1.0, Some(0.9), 0.0, Confinement::Free).unwrap();
    let n = relax(&mesh, &x0, &p, &RelaxOptions::default(), None).unwrap();
    assert!(n.status.is_valid(), "{}", n.reason);
    let mut errs = Vec::new();
    for k in [1e4, 1e5] {
        let opts = DampedOptions {
            area_penalty: k,
            volume_penalty: k,
            tolerance: 1e-6,
            constraint_tolerance: 0.1,
            time_cap: 120.0,
            ..Default::default()
        };
        let r = relax_damped(&mesh, &x0, &p, &opts, None).unwrap();
        assert_eq!(r.status, DampedStatus::Stationary, "k = {k}: {}", r.reason);
        let cv = r.volume_error.unwrap();
        assert_eq!(r.area_error.signum(), n.sigma.signum());
        assert_eq!(cv.signum(), n.pressure.signum());
        assert!((r.sigma - k * r.area_error / (4.0 * PI)).abs() <= 1e-12 * r.sigma.abs());
        for (est, exact) in [(r.sigma, n.sigma), (r.pressure, n.pressure)] {
            assert!(
                (est - exact).abs() <= 0.05 * exact.abs(),
                "k = {k}: penalty estimate {est} vs multiplier {exact}"
            );
        }
        errs.push((r.area_error, cv));
    }
    for (lo, hi) in [(errs[0].0, errs[1].0), (errs[0].1, errs[1].1)] {
        let ratio = lo / hi;
        assert!((ratio - 10.0).abs() <= 0.5, "error ratio {ratio}");
    }
}

/// A confined vesicle (a = 1, v = 0.9, level 1, prolate start of the right area poking out of
/// the unit ball): the soft wall pushes it in; at rest the vertex limit points penetrate by
/// less than 1e-3 (pressure/k_w), some vertices touch, and the wall forces balance to 10% of
/// their sum (measured 5%: with normal motion only the normal components of the forces are in
/// equilibrium, so the tangential parts of the wall forces need not cancel).
#[test]
fn soft_container_pushes_the_vesicle_in() {
    let k_shape = start::spheroid_aspect(0.9, true).unwrap();
    let (mesh, x0) = start::spheroid(1, 1.0, k_shape).unwrap();
    let p = Params::new(1.0, Some(0.9), 0.0, Confinement::Confined).unwrap();
    let r0 = flexovesicle::surface::limit_positions(&mesh, &x0)
        .iter()
        .map(|q| (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt())
        .fold(0.0, f64::max);
    assert!(r0 > 1.05, "the start should poke out: {r0}");
    let opts = DampedOptions {
        time_cap: 120.0,
        constraint_tolerance: 1e-3,
        ..Default::default()
    };
    let r = relax_damped(&mesh, &x0, &p, &opts, None).unwrap();
    assert_eq!(r.status, DampedStatus::Stationary, "{}", r.reason);
    let w = r.wall.as_ref().unwrap();
    assert!(w.max_penetration > 0.0 && w.max_penetration < 1e-3, "{w:?}");
    assert!(w.contact_vertices > 0);
    let t = w.total_force;
    let tn = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
    assert!(tn <= 0.1 * w.force_sum, "{w:?}");
    let js = flexovesicle::pipeline::report::damped_json(&r, &p, &mesh);
    assert_eq!(js["solver"], "damped");
    assert!(js["max_penetration"].as_f64().unwrap() > 0.0);
}

/// A cap of 0.5 s with unreachable tolerances: the run stops on the cap (checked before every
/// step, so it overshoots by at most one step, or by the set-up when that alone exceeds the
/// cap on a loaded machine), says so, and its JSON is not converged.
#[test]
fn time_cap_is_honoured_and_reported() {
    let k = start::spheroid_aspect(0.8, true).unwrap();
    let (mesh, x0) = start::spheroid(2, 1.0, k).unwrap();
    let p = Params::new(1.0, Some(0.8), 0.0, Confinement::Free).unwrap();
    let opts = DampedOptions {
        time_cap: 0.5,
        tolerance: 1e-30,
        ..Default::default()
    };
    let r = relax_damped(&mesh, &x0, &p, &opts, None).unwrap();
    assert_eq!(r.status, DampedStatus::TimeCap, "{}", r.reason);
    assert!(r.reason.contains("time cap"), "{}", r.reason);
    assert!(
        r.wall_time >= 0.5 && r.wall_time < 2.5,
        "wall {}",
        r.wall_time
    );
    assert_eq!(r.time_cap, 0.5);
    let js = flexovesicle::pipeline::report::damped_json(&r, &p, &mesh);
    assert_eq!(js["status"], "time_cap");
    assert_eq!(js["converged"], false);
    assert_eq!(js["time_cap"], 0.5);
    assert!(!js["history"].as_array().unwrap().is_empty());
}

#[test]
fn bad_options_are_refused() {
    let (mesh, x0) = start::sphere(1, 1.0).unwrap();
    let p = Params::new(1.0, None, 0.0, Confinement::Free).unwrap();
    let d = DampedOptions::default;
    for (opts, needle) in [
        (
            DampedOptions {
                area_penalty: -1.0,
                ..d()
            },
            "area_penalty",
        ),
        (
            DampedOptions {
                volume_penalty: 0.0,
                ..d()
            },
            "volume_penalty",
        ),
        (
            DampedOptions {
                damping: -0.1,
                ..d()
            },
            "damping",
        ),
        (DampedOptions { safety: 1.5, ..d() }, "safety"),
        (
            DampedOptions {
                time_cap: f64::NAN,
                ..d()
            },
            "time-cap",
        ),
        (
            DampedOptions {
                time_cap: 0.0,
                ..d()
            },
            "time-cap",
        ),
        (
            DampedOptions {
                sample_every: 0,
                ..d()
            },
            "sample_every",
        ),
    ] {
        let err = relax_damped(&mesh, &x0, &p, &opts, None)
            .unwrap_err()
            .to_string();
        assert!(err.contains(needle), "{err}");
    }
    assert!(relax_damped(&mesh, &x0[1..], &p, &d(), None).is_err());
}

/// `relax --method damped --time-cap` prints the damped JSON (exit 1 when capped, 0 at
/// rest); `--time-cap` with the Newton method and a bad cap are refused.
#[test]
fn cli_relax_method_damped() {
    let (code, out, _) = run(&[
        "relax",
        "--free",
        "--area",
        "1",
        "--level",
        "1",
        "--method",
        "damped",
        "--time-cap",
        "30",
        "--json",
    ]);
    let js: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(js["solver"], "damped");
    assert_eq!(js["method"], "fem");
    assert_eq!(code, if js["converged"] == true { 0 } else { 1 });
    assert!((js["energy"].as_f64().unwrap() - 8.0 * PI).abs() < 0.1);
    let (code, out, _) = run(&[
        "relax",
        "--free",
        "--area",
        "1",
        "--volume",
        "0.8",
        "--level",
        "2",
        "--method",
        "damped",
        "--time-cap",
        "0.2",
    ]);
    assert_eq!(code, 1);
    // the status by its JSON name, the time cap in the reason (no Rust debug text)
    assert!(
        out.contains("status     max_iterations (time cap 0.200 s reached"),
        "{out}"
    );
    assert!(!out.contains("TimeCap"), "{out}");
    let (code, _, err) = run(&["relax", "--free", "--level", "1", "--time-cap", "5"]);
    assert_eq!(code, 2);
    assert!(err.contains("--method damped"), "{err}");
    let (code, _, err) = run(&[
        "relax",
        "--free",
        "--level",
        "1",
        "--method",
        "damped",
        "--time-cap",
        "-1",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("time-cap"), "{err}");
}
