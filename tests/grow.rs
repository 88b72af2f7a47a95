//! `--init grow` (issue 16 item 0): a start that does not need method (i). The path in
//! (a, v, e) from a small near-sphere to the target, each state an equilibrium of its own
//! parameters, with its events.

use flexovesicle::model::{Confinement, Params};
use flexovesicle::pipeline::descend::{grow_path, GROW_DA, GROW_DE, GROW_START_VOLUME};
use flexovesicle::pipeline::{self, Detail, FemMethod, Method, Problem, Start};

/// A minimum (index 0) in contact with the wall at reduced area `a` and volume `v` (to
/// 1e-8).
fn assert_confined_minimum(sol: &pipeline::Solution, d: &pipeline::FemDetail, a: f64, v: f64) {
    let st = sol.state.as_ref().unwrap();
    assert!((st.area - a).abs() < 1e-8, "reduced area {}", st.area);
    assert!((st.volume - v).abs() < 1e-8, "reduced volume {}", st.volume);
    assert_eq!(d.stability_index, Some(0));
    assert!(d
        .relaxed
        .contact
        .as_ref()
        .is_some_and(|c| c.contact_vertices > 0));
}

#[test]
fn the_growth_path_starts_inside_and_ends_at_the_target_in_small_steps() {
    for (a, v, e) in [
        (1.3, 0.7, 100.0),
        (1.1, 0.7, -50.0),
        (0.5, 0.3, 2.0),
        (1.2, 0.95, 0.0),
    ] {
        let t = Params::new(a, Some(v), e, Confinement::Confined).unwrap();
        let path = grow_path(&t);
        assert_eq!(*path.last().unwrap(), t);
        let first = path[0];
        let (a1, v1) = (first.area, first.volume.unwrap());
        assert!(v1 <= GROW_START_VOLUME && first.field == 0.0);
        // own reduced volume 0.985 (a near-sphere), radius below 0.85
        let nu = v1 / a1.powf(1.5);
        assert!((nu - 1.01f64.powf(-1.5)).abs() < 1e-12, "{nu}");
        assert!(a1.sqrt() < 0.86, "{a1}");
        for w in path.windows(2) {
            let (p, q) = (w[0], w[1]);
            let da = (q.area - p.area).abs();
            let dv = (q.volume.unwrap() - p.volume.unwrap()).abs();
            let de = (q.field - p.field).abs();
            assert!(da <= GROW_DA + 1e-12 && dv <= GROW_DA + 1e-12 && de <= GROW_DE + 1e-12);
            // area and volume first, then the field
            assert!(de == 0.0 || (da == 0.0 && dv == 0.0), "{p:?} → {q:?}");
            assert!(q.area >= p.area - 1e-15 && q.field.abs() >= p.field.abs());
        }
    }
}

/// (0.5, 0.3, 2) at level 3: the revolved method-(i) start does not converge there (300
/// Newton steps, residual 0.35, measured; 5e5 before the rigid modes were equalities of the
/// active-set step); the grown start reaches a valid minimum, with
/// first contact on the way.
#[test]
fn grow_reaches_a_confined_minimum_without_method_i() {
    let mut p = Problem::fem(0.5, Some(0.3), 2.0, 3);
    p.method = Method::Fem(FemMethod {
        level: 3,
        start: Some(Start::Grow),
        ..FemMethod::default()
    });
    let sol = pipeline::solve(&p).unwrap();
    assert!(sol.is_valid(), "{}", sol.reason);
    let Detail::Fem(d) = &sol.detail else {
        panic!("a method-(ii) solution")
    };
    // the states before the target, each converged at its own parameters
    let path = grow_path(&p.validate().unwrap());
    assert_eq!(d.path.len(), path.len() - 1);
    for (s, q) in d.path.iter().zip(&path) {
        assert_eq!(s.params, *q);
        assert!(s.state.valid, "{:?}", s.state);
        assert_eq!(s.state.stability_index, Some(0));
    }
    assert_eq!(
        d.path[0].state.contact_vertices, 0,
        "the start does not touch the wall"
    );
    let events = pipeline::descend::path_events(&d.path);
    assert!(
        events.iter().any(|(e, _)| *e == "first_contact"),
        "{events:?}"
    );
    // the answer: a minimum in contact, at the target's constraints
    assert_confined_minimum(&sol, d, 0.5, 0.3);
    let js = pipeline::report::json(&sol);
    assert_eq!(js["path"].as_array().unwrap().len(), d.path.len());
    assert_eq!(js["path_events"][0]["event"], "first_contact");
}

/// A state of the growth path that runs out of Newton steps where its step cannot be
/// halved (the first state, or the halvings used up) is resumed from its last solver state
/// (`PATH_CONTINUATIONS` times, each with as many steps more): with 15 Newton steps per
/// relaxation, the first state of the path to
/// (0.4763, 0.3) (the near-sphere at a = 0.4526, which needs more than 15 steps from the
/// spheroid) converges after a resume; without it the path stopped there (the first
/// state has no step to halve). (The target, out of 15 steps from there, is reached
/// through midpoints, which join the path.)
#[test]
fn a_path_state_out_of_newton_steps_is_continued() {
    struct Stages(Vec<String>);
    impl pipeline::Observer for Stages {
        fn stage(&mut self, what: &str) {
            self.0.push(what.to_string());
        }
    }
    let mut p = Problem::fem(0.4763, Some(0.3), 0.0, 3);
    let mut m = FemMethod {
        level: 3,
        start: Some(Start::Grow),
        eigenvalues: 0,
        ..FemMethod::default()
    };
    m.newton.max_iterations = 15;
    p.method = Method::Fem(m);
    let mut stages = Stages(Vec::new());
    let sol = pipeline::solve_with(&p, &mut stages).unwrap();
    let Detail::Fem(d) = &sol.detail else {
        panic!("a method-(ii) solution")
    };
    // the path's one state (the target, not valid in 15 steps from it, is then reached
    // through midpoints that join the path, each between the last and the target)
    assert!(!d.path.is_empty(), "{}", sol.reason);
    for w in d.path.windows(2) {
        let (q, r) = (w[0].params.area, w[1].params.area);
        assert!(
            q < r && r < 0.4763,
            "{:?}",
            d.path.iter().map(|s| s.params.area).collect::<Vec<_>>()
        );
    }
    let s = &d.path[0];
    assert_eq!(s.params.area, grow_path(&p.validate().unwrap())[0].area);
    assert!(s.state.valid, "{:?}", s.state);
    assert_eq!(s.state.status, "converged");
    assert!(
        stages.0.iter().any(|w| w.starts_with("growth path 1/1")
            && w.contains("out of Newton steps, continued (1/")),
        "{:?}",
        stages.0
    );
}

/// `--init continue` (issue 16 item 0): where method (i) has no valid state at the target
/// — at (1.2, 0.7, 10) its profile crosses itself, and the revolved start is refused —
/// the growth path starts from method (i)'s state at the target's (a, v) and e = 0,
/// revolved (its method-(ii) relaxation within the level-3 discretisation error of method
/// (i)'s energy, measured 1.1 % high), and continues in e by method (ii) to a valid
/// minimum at the target's constraints (measured: E = −2.9762600, 33 contact vertices,
/// C∞v, 7 s; the spheroid's path (`--init grow`) passes the first wall contact on the way
/// and takes minutes).
#[test]
fn continue_starts_from_method_i_at_zero_field_where_the_target_has_none() {
    let target = |start: Start| {
        let mut p = Problem::fem(1.2, Some(0.7), 10.0, 3);
        p.method = Method::Fem(FemMethod {
            level: 3,
            start: Some(start),
            ..FemMethod::default()
        });
        p
    };
    let refused = pipeline::solve(&target(Start::Axisym)).unwrap();
    assert!(!refused.is_valid());
    assert!(
        refused
            .reason
            .to_string()
            .contains("method (i) found no valid start shape"),
        "{}",
        refused.reason
    );
    let sol = pipeline::solve(&target(Start::Continue)).unwrap();
    assert!(sol.is_valid(), "{}", sol.reason);
    let Detail::Fem(d) = &sol.detail else {
        panic!("a method-(ii) solution")
    };
    assert_eq!(d.path_start.as_deref(), Some("axisym"));
    // the path: the revolved state at e = 0, then e to the target in steps of GROW_DE
    let first = &d.path[0];
    assert_eq!((first.params.area, first.params.volume), (1.2, Some(0.7)));
    assert_eq!(first.params.field, 0.0);
    assert!(first.state.valid && first.state.stability_index == Some(0));
    let p0 = Params::new(1.2, Some(0.7), 0.0, Confinement::Confined).unwrap();
    let ax = flexovesicle::axisym::solve(&p0, &Default::default())
        .unwrap()
        .unwrap();
    let rel = (first.state.energy - ax.eval.energy) / ax.eval.energy;
    assert!(
        rel > 0.0 && rel < 0.02,
        "FE {} against method (i) {}",
        first.state.energy,
        ax.eval.energy
    );
    for w in d.path.windows(2) {
        assert!(w[1].params.field - w[0].params.field <= GROW_DE + 1e-12);
    }
    // the answer: a minimum in contact, at the target's constraints
    assert_confined_minimum(&sol, d, 1.2, 0.7);
    let js = pipeline::report::json(&sol);
    assert_eq!(js["path_start"], "axisym");
}
