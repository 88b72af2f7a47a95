//! Checkpoints: the format version, old files resuming bit for bit, and every kind of bad
//! content refused on resume with a message naming it (before any step is taken).
//!
//! `tests/data/checkpoint_main_level1.json` was written by the main build of commit
//! 12756ee (before checkpoints had a `format_version`): `run` of (a, v, e) = (1.2, 0.8, 1)
//! at level 1 with `checkpoint_every = 3`, `max_iterations = 7`, so it holds the state at
//! Newton step 6 (contact set fixed, 17 vertices).

use flexovesicle::pipeline::{self, FemMethod, Method, Problem};
use flexovesicle::solve::{RelaxState, CHECKPOINT_VERSION};
use serde_json::{json, Value};
use std::path::PathBuf;

const OLD: &str = include_str!("data/checkpoint_main_level1.json");

fn problem(resume: Option<PathBuf>, level: usize) -> Problem {
    let mut p = Problem::fem(1.2, Some(0.8), 1.0, level);
    if let Method::Fem(m) = &mut p.method {
        *m = FemMethod {
            resume,
            eigenvalues: 0,
            ..m.clone()
        };
    }
    p
}

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fv-ckpt-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("state.json")
}

/// Resumes from `v` written to a file; the error message, or "" if it resumed.
fn resume_error(v: &Value, level: usize, tag: &str) -> String {
    let path = scratch(tag);
    std::fs::write(&path, serde_json::to_string(v).unwrap()).unwrap();
    let r = pipeline::solve(&problem(Some(path.clone()), level));
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
    match r {
        Err(e) => e.to_string(),
        Ok(_) => String::new(),
    }
}

/// A checkpoint written before checkpoints had a version reads as version 1 and resumes
/// exactly as the same state written by today's build (with its `format_version`): energy,
/// positions, counts and σ bit for bit, and both valid. (Against today's uninterrupted run
/// the result is not bit for bit once the solver's steps change: the old file holds step 6
/// of the build that wrote it. After the changes to the pinned rigid modes of e68173b and
/// 82f2a2a the resumed and uninterrupted runs end at level 1, 42 vertices, in neighbouring
/// equilibria 1.1e-4 apart (relative); they were bit for bit at 7fe8846.)
#[test]
fn an_old_checkpoint_without_a_version_resumes_bit_for_bit() {
    let st: RelaxState = serde_json::from_str(OLD).unwrap();
    assert!(!OLD.contains("format_version"));
    assert_eq!(st.format_version, 1);
    assert_eq!(CHECKPOINT_VERSION, 1);
    // today's files carry the version
    let now = serde_json::to_value(&st).unwrap();
    assert_eq!(now["format_version"], json!(CHECKPOINT_VERSION));
    let resume = |text: &str, tag: &str| {
        let path = scratch(tag);
        std::fs::write(&path, text).unwrap();
        let r = pipeline::solve(&problem(Some(path.clone()), 1)).unwrap();
        std::fs::remove_dir_all(path.parent().unwrap()).ok();
        r
    };
    let old = resume(OLD, "old");
    let new = resume(&serde_json::to_string(&now).unwrap(), "new");
    let (a, b) = (old.fem().unwrap(), new.fem().unwrap());
    assert!(old.is_valid() && new.is_valid());
    assert_eq!(a.relaxed.energy.to_bits(), b.relaxed.energy.to_bits());
    assert_eq!(a.relaxed.positions, b.relaxed.positions);
    assert_eq!(a.relaxed.iterations, b.relaxed.iterations);
    assert_eq!(a.relaxed.sigma.to_bits(), b.relaxed.sigma.to_bits());
    // and it is an equilibrium of the same problem as the uninterrupted run's, up to the
    // path dependence of the coarse level-1 mesh
    let whole = pipeline::solve(&problem(None, 1)).unwrap();
    assert!(whole.is_valid());
    let (ew, eo) = (whole.fem().unwrap().relaxed.energy, a.relaxed.energy);
    assert!(
        (ew - eo).abs() < 1e-3 * ew,
        "E {ew} (whole) vs {eo} (resumed)"
    );
}

/// Every kind of bad content is refused with a message naming it: the version, the
/// container (the vertex at 5× its radius diverged for > 580 s), the contact index
/// (an out-of-range `polish` index panicked), parameters, lengths, ranges, the level.
#[test]
fn bad_checkpoints_are_refused_naming_what_is_wrong() {
    let old: Value = serde_json::from_str(OLD).unwrap();
    let with = |f: &dyn Fn(&mut Value)| {
        let mut v = old.clone();
        f(&mut v);
        v
    };
    let cases: Vec<(&str, Value, &str)> = vec![
        (
            "version",
            with(&|v| v["format_version"] = json!(2)),
            "format version 2",
        ),
        (
            "outside",
            with(&|v| {
                let p = v["positions"][7].as_array().unwrap().clone();
                let q: Vec<f64> = p.iter().map(|c| 5.0 * c.as_f64().unwrap()).collect();
                v["positions"][7] = json!(q);
            }),
            "the checkpoint leaves the container",
        ),
        (
            "polish",
            with(&|v| v["polish"] = json!([3, 99999])),
            "`polish` holds vertex 99999; the mesh has 42",
        ),
        (
            "polish twice",
            with(&|v| v["polish"] = json!([3, 3])),
            "holds vertex 3 twice",
        ),
        (
            "area",
            with(&|v| v["area"] = json!(1.3)),
            "the checkpoint is for a = 1.3, v = 0.8, e = 1, f = (0, 0, 1), confined; this run is for a = 1.2",
        ),
        ("field", with(&|v| v["field"] = json!(-1.0)), "e = -1"),
        ("volume", with(&|v| v["volume"] = Value::Null), "v = free"),
        (
            "direction",
            with(&|v| v["field_dir"] = json!([1.0, 0.0, 0.0])),
            "f = (1, 0, 0)",
        ),
        ("container", with(&|v| v["confined"] = json!(false)), "free; this run"),
        (
            "lambda",
            with(&|v| {
                v["lambda"].as_array_mut().unwrap().pop();
            }),
            "`lambda` has 41 entries for its 42 control points",
        ),
        (
            "multipliers",
            with(&|v| v["multipliers"] = json!([1.0])),
            "`multipliers` has 1 entries; the run has 2 constraints",
        ),
        (
            "penalty",
            with(&|v| v["penalty"] = json!(-1.0)),
            "`penalty` = -1 must be > 0",
        ),
        (
            "shift",
            with(&|v| v["shift"] = json!(-0.5)),
            "`shift` = -0.5 must be ≥ 0",
        ),
        (
            "huge position",
            with(&|v| v["positions"][3] = json!([1e300, 0.0, 0.0])),
            "vertex 3 at (1e300",
        ),
        (
            "low part",
            with(&|v| v["positions_lo"][4] = json!([0.5, 0.0, 0.0])),
            "`positions_lo` of vertex 4",
        ),
    ];
    for (tag, v, want) in &cases {
        let e = resume_error(v, 1, &tag.replace(' ', "_"));
        assert!(e.contains(want), "{tag}: {e}");
        assert!(!e.contains('\n'), "{tag}: one line: {e}");
    }
    // the control point count against the level, naming both
    let e = resume_error(&old, 2, "level");
    assert!(
        e.contains("the checkpoint has 42 control points; level 2 has 162"),
        "{e}"
    );
    // a number JSON cannot hold finitely is refused by the reader
    let text = OLD.replacen("\"penalty\":10000.0", "\"penalty\":1e999", 1);
    assert_ne!(text, OLD);
    let path = scratch("inf");
    std::fs::write(&path, &text).unwrap();
    let r = pipeline::solve(&problem(Some(path.clone()), 1));
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
    let e = match r {
        Err(e) => e.to_string(),
        Ok(_) => panic!("an infinite penalty was accepted"),
    };
    assert!(e.contains("not a relax checkpoint"), "{e}");
}

/// The library refuses non-finite values that a caller builds in code (JSON cannot hold
/// them), naming the field.
#[test]
fn non_finite_state_values_are_refused_by_validate() {
    let st: RelaxState = serde_json::from_str(OLD).unwrap();
    let p = problem(None, 1).validate().unwrap();
    assert!(st.validate(&p, 42).is_ok());
    let mut s = st.clone();
    s.lambda[2] = f64::NAN;
    let e = s.validate(&p, 42).unwrap_err().to_string();
    assert!(e.contains("`lambda` is not finite"), "{e}");
    let mut s = st.clone();
    s.positions[9][1] = f64::INFINITY;
    let e = s.validate(&p, 42).unwrap_err().to_string();
    assert!(e.contains("`positions` of vertex 9 is not finite"), "{e}");
    let mut s = st.clone();
    s.frozen.reference = Some((f64::NAN, 1.0));
    assert!(s.validate(&p, 42).is_err());
    let mut s = st;
    s.omega = 0.0;
    let e = s.validate(&p, 42).unwrap_err().to_string();
    assert!(e.contains("`omega` = 0 must be > 0"), "{e}");
}
