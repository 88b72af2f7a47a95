//! The library's entry point (`pipeline::solve`): problems read from TOML and JSON, one
//! solution type for both methods, outcomes apart from errors, and the same numbers as the
//! methods called directly.

use flexovesicle::axisym::{self, AxisymOptions};
use flexovesicle::model::{Confinement, Params, Status};
use flexovesicle::pipeline::{self, FemMethod, Method, Problem, Reason, Start};
use flexovesicle::Error;
use std::f64::consts::PI;

fn write_temp(name: &str, text: &str) -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("fv-pipeline-{}-{name}", std::process::id()));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_problem_reads_from_toml_and_json_and_refuses_unknown_keys() {
    let toml = write_temp(
        "p.toml",
        "area = 1.2\nvolume = 0.8\nfield = -1.0\n\n[method]\nkind = \"fem\"\nlevel = 4\nstart = \"sphere\"\n[method.newton]\ntolerance = 1e-9\n",
    );
    let p = Problem::from_file(&toml).unwrap();
    assert_eq!(
        (p.area, p.volume, p.field, p.free),
        (1.2, Some(0.8), -1.0, false)
    );
    match &p.method {
        Method::Fem(m) => {
            assert_eq!((m.level, m.newton.tolerance), (4, 1e-9));
            assert_eq!(m.start, Some(Start::Sphere));
            let default = FemMethod::default().newton;
            assert_eq!(m.newton.checkpoint_every, default.checkpoint_every);
            assert_eq!(m.newton.penalty, default.penalty);
        }
        m => panic!("{m:?}"),
    }
    let json = write_temp(
        "p.json",
        r#"{"area": 1.0, "volume": 0.85, "free": true, "method": {"kind": "axisym", "branch": "prolate"}}"#,
    );
    let q = Problem::from_file(&json).unwrap();
    assert!(q.free && matches!(q.method, Method::Axisym(ref m) if m.branch.is_some()));
    // a misspelt key is named, with its line
    let bad = write_temp("bad.toml", "area = 1.2\nvolum = 0.8\n");
    match Problem::from_file(&bad) {
        Err(Error::Parse { line, msg, .. }) => {
            assert_eq!(line, 2);
            assert!(msg.contains("volum"), "{msg}");
        }
        r => panic!("{r:?}"),
    }
    // out-of-range values are bad input, with the value named
    let p = Problem {
        area: -1.0,
        ..Problem::axisym(1.2, 0.8, 0.0)
    };
    assert!(matches!(
        pipeline::solve(&p),
        Err(Error::InvalidParameter { name: "area", .. })
    ));
    let p = Problem::fem(1.2, Some(0.8), 0.0, 9);
    assert!(matches!(
        pipeline::solve(&p),
        Err(Error::InvalidParameter { name: "level", .. })
    ));
    for f in [toml, json, bad] {
        std::fs::remove_file(f).ok();
    }
}

/// Method (i) through the entry point gives exactly the numbers of the method called
/// directly, and its summary holds the named parts: E = bending + flexo, the area and volume
/// asked for, a non-adhesive wall (pressure and line forces ≥ 0, total wall force ≈ 0).
#[test]
fn method_i_through_the_entry_point_is_the_method_itself() {
    let s = pipeline::solve(&Problem::axisym(1.2, 0.8, -1.0)).unwrap();
    assert_eq!(s.status, Status::Converged);
    assert_eq!(s.reason, Reason::Converged);
    let direct = axisym::solve(
        &Params::new(1.2, Some(0.8), -1.0, Confinement::Confined).unwrap(),
        &AxisymOptions::default(),
    )
    .unwrap()
    .unwrap();
    let st = s.state.unwrap();
    assert_eq!(st.energy.total.to_bits(), direct.eval.energy.to_bits());
    assert_eq!(st.sigma.to_bits(), direct.sigma.to_bits());
    assert_eq!(st.energy.total, st.energy.bending + st.energy.flexo);
    assert!((st.area - 1.2).abs() < 1e-9 && (st.volume - 0.8).abs() < 1e-9);
    let w = st.wall.unwrap();
    assert!(w.pressure_min.unwrap_or(0.0) >= 0.0 && w.line_force_min.unwrap_or(0.0) >= 0.0);
    assert!(w.force_total < 1e-6, "{w:?}");
    let js = pipeline::report::json(&s);
    assert_eq!(js["method"], "axisym");
    assert_eq!(
        js["energy"].as_f64().unwrap().to_bits(),
        st.energy.total.to_bits()
    );
    assert_eq!(js["converged"], true);
}

/// Method (ii) through the entry point: the free prolate at v = 0.8 (level 2) converges, is
/// stable (the lowest non-rigid eigenvalue > 0), and its energy lies within the level's
/// discretisation error of method (i)'s free prolate.
#[test]
fn method_ii_through_the_entry_point_relaxes_and_classifies_stability() {
    let p = Problem::fem(1.0, Some(0.8), 0.0, 2).unconfined();
    let s = pipeline::solve(&p).unwrap();
    assert_eq!(s.status, Status::Converged, "{}", s.reason);
    let d = s.fem().unwrap();
    let ev = d.eigenvalues.as_ref().unwrap();
    assert_eq!(ev.len(), 6);
    assert!(ev[0] > 0.0, "{ev:?}");
    let st = s.state.unwrap();
    let reference = pipeline::solve(&Problem::axisym(1.0, 0.8, 0.0).unconfined()).unwrap();
    let e_i = reference.energy().unwrap();
    assert!(
        ((st.energy.total - e_i) / e_i).abs() < 0.05,
        "{} vs {e_i}",
        st.energy.total
    );
    assert!(st.energy.total > 8.0 * PI * 0.99);
    let js = pipeline::report::json(&s);
    assert_eq!(js["method"], "fem");
    assert_eq!(js["lowest_eigenvalues"].as_array().unwrap().len(), 6);
    assert_eq!(js["vertices"], d.mesh.n_vertices());
    // the stages of the solve, with their calls: one pattern, a factorisation per Newton
    // trial, nested stages inside their outer stage's time
    let t = &s.timings;
    for name in [
        "start shape",
        "start shape/method (i)",
        "set-up/hessian pattern",
        "set-up/symbolic analysis",
        "relax/hessian assembly",
        "relax/factorization",
        "eigenvalues",
    ] {
        let st = t
            .get(name)
            .unwrap_or_else(|| panic!("no stage {name}: {t:?}"));
        assert!(st.calls >= 1 && st.seconds >= 0.0, "{st:?}");
    }
    assert_eq!(t.get("set-up/hessian pattern").unwrap().calls, 1);
    assert!(t.get("relax/factorization").unwrap().calls >= d.relaxed.iterations);
    let inner: f64 = [
        "relax/energy and gradient",
        "relax/hessian assembly",
        "relax/factorization",
    ]
    .iter()
    .map(|n| t.get(n).unwrap().seconds)
    .sum();
    assert!(inner <= t.get("relax").unwrap().seconds);
    let names: Vec<&str> = t.stages().iter().map(|s| s.stage.as_str()).collect();
    let pos = |n: &str| names.iter().position(|&m| m == n).unwrap();
    assert!(pos("start shape") < pos("set-up") && pos("set-up") < pos("relax"));
    assert_eq!(js["timings"].as_array().unwrap().len(), t.stages().len());
}

/// A start mesh that does not exist is bad input; an option that does not apply is refused.
#[test]
fn conflicting_or_missing_inputs_are_errors() {
    let mut p = Problem::fem(1.2, Some(0.8), 0.0, 2);
    if let Method::Fem(m) = &mut p.method {
        m.start = Some(Start::Mesh("/nonexistent/shape.off".into()));
    }
    assert!(matches!(pipeline::solve(&p), Err(Error::Io { .. })));
    let mut p = Problem::fem(1.2, Some(0.8), 0.0, 2);
    if let Method::Fem(m) = &mut p.method {
        m.time_cap = Some(1.0);
    }
    assert!(matches!(pipeline::solve(&p), Err(Error::Infeasible(_))));
    let mut p = Problem::axisym(1.2, 0.8, 0.0);
    if let Method::Axisym(m) = &mut p.method {
        m.branch = Some(flexovesicle::axisym::Branch::Prolate);
    }
    assert!(matches!(pipeline::solve(&p), Err(Error::Infeasible(_))));
}

/// A search that finds nothing is an outcome, not an error: method (i) asked for the free
/// prolate branch at v = 0.5, where the state found has two necks (no prolate shape), ends
/// `NotFound` with the reason; method (ii) from a sphere start that does not fit the
/// container (a = 1.2) ends `NotFound` with the reason that it has no start shape; both keep
/// the parameters asked for. (The free sphere a = v = 1, which ended `NotFound` before, is
/// found by both methods: tests/analytic_limits.rs.)
#[test]
fn nothing_found_is_an_outcome_with_a_reason() {
    let mut p = Problem::axisym(1.0, 0.5, 0.0).unconfined();
    if let Method::Axisym(m) = &mut p.method {
        m.branch = Some(flexovesicle::axisym::Branch::Prolate);
    }
    let s = pipeline::solve(&p).unwrap();
    assert_eq!(s.status, Status::NotFound);
    assert!(s.reason.to_string().contains("necks"), "{}", s.reason);
    assert!(!s.is_valid());
    assert_eq!((s.params.area, s.params.volume), (1.0, Some(0.5)));
    let js = pipeline::report::json(&s);
    assert_eq!(js["status"], "not_found");
    assert_eq!(js["converged"], false);
    let mut pf = Problem::fem(1.2, Some(0.8), 0.0, 1);
    if let Method::Fem(m) = &mut pf.method {
        m.start = Some(flexovesicle::pipeline::Start::Sphere);
    }
    let f = pipeline::solve(&pf).unwrap();
    assert_eq!(f.status, Status::NotFound);
    assert!(
        matches!(f.reason, Reason::NoStartShape(_)),
        "{:?}",
        f.reason
    );
    assert_eq!(pipeline::report::json(&f)["method"], "fem");
}

/// `pipeline::solve_fem_from` (a sweep's method (ii) from its continued branch): given the
/// method-(i) state that `Start::Axisym` solves for itself, it is the same solve bit for bit;
/// a state at other parameters, or a problem that is not method (ii), is refused.
#[test]
fn method_ii_from_a_given_method_i_state_is_the_axisym_start() {
    let problem = Problem::fem(1.0, Some(0.8), -1.0, 2).unconfined();
    let own = pipeline::solve(&problem).unwrap();
    let p = Params::new(1.0, Some(0.8), -1.0, Confinement::Free).unwrap();
    let s = axisym::solve(&p, &AxisymOptions::default())
        .unwrap()
        .unwrap();
    let given = pipeline::solve_fem_from(&problem, &s).unwrap();
    assert_eq!(own.status, given.status);
    assert_eq!(
        own.energy().unwrap().to_bits(),
        given.energy().unwrap().to_bits()
    );
    let other = Params::new(1.0, Some(0.85), -1.0, Confinement::Free).unwrap();
    let s2 = axisym::solve(&other, &AxisymOptions::default())
        .unwrap()
        .unwrap();
    let e = pipeline::solve_fem_from(&problem, &s2).unwrap_err();
    assert!(e.to_string().contains("(a, v, e)"), "{e}");
    let e = pipeline::solve_fem_from(&Problem::axisym(1.0, 0.8, -1.0), &s).unwrap_err();
    assert!(e.to_string().contains("method (ii)"), "{e}");
}
