//! Self-contact in method (i) (docs/conventions.md §7, docs/self-contact.md): the gap
//! between distinct parts of the profile as a validity condition, and the coarse
//! discretised minimisation with the gap as an inequality.

use flexovesicle::axisym::{self, AxisymOptions};
use flexovesicle::model::{Confinement, Params, Status};
use std::process::Command;

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_flexovesicle"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

/// (1.2, 0.8, 0), the paper's invagination, is valid with the default gap d = 0.01: its
/// closest facing parts are the two sides of its neck, 2ρ_n ≈ 0.273 apart across the axis.
/// The same state re-solved with d above that is `self_contact` (reason: gap_min and
/// where), and with d just below it valid again.
#[test]
fn the_gap_is_a_validity_condition_of_a_solved_state() {
    let p = Params::new(1.2, Some(0.8), 0.0, Confinement::Confined).unwrap();
    let s = axisym::solve(&p, &AxisymOptions::default())
        .unwrap()
        .unwrap();
    assert_eq!(s.status, Status::Converged, "{}", s.reason);
    let g = s.gap.expect("facing parts");
    assert_eq!(g.d, 0.01);
    assert!(g.across_axis, "{g:?}");
    assert!((g.gap_min - 0.2734).abs() < 1e-3, "{}", g.gap_min);
    for (d, valid) in [(g.gap_min + 0.01, false), (g.gap_min - 0.01, true)] {
        let o = AxisymOptions {
            gap: d,
            ..Default::default()
        };
        let r = s.resolve(1.2, 0.8, 0.0, &o).unwrap();
        assert!(r.residual < 1e-10);
        if valid {
            assert_eq!(r.status, Status::Converged, "d = {d}: {}", r.reason);
        } else {
            assert_eq!(r.status, Status::SelfContact, "d = {d}");
            assert!(
                r.reason.starts_with("self_contact: ") && r.reason.contains("gap_min = 0.27"),
                "{}",
                r.reason
            );
        }
    }
}

/// `--gap` outside (0, 0.1], or not finite, is refused in one line naming the value and
/// range, exit 2, nothing written; a valid `--gap` is reported as `gap` with `gap_min`.
#[test]
fn a_bad_gap_is_refused_and_a_good_one_reported() {
    let dir = std::env::temp_dir().join(format!("fv-gap-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    for (g, needle) in [
        ("0", "gap = 0"),
        ("-0.01", "gap = -0.01"),
        ("0.5", "(0, 0.1]"),
        ("nan", "finite"),
        ("inf", "finite"),
    ] {
        let (code, out, err) = run(&["axisym", "--gap", g, "--out", d]);
        assert_eq!(code, 2, "{g}: {err}");
        assert!(out.is_empty());
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{g}: {err}");
        assert!(!dir.exists());
    }
    let (code, out, err) = run(&[
        "axisym", "--area", "1.2", "--volume", "0.8", "--gap", "0.02", "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["gap"], 0.02);
    assert!(v["gap_min"].as_f64().unwrap() > 0.02);
    assert_eq!(v["contact_zones"][0]["kind"], "wall");
    assert_eq!(v["self_contact_pairs"], 0);
}
