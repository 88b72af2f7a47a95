//! The command line: bad input is refused with a clear error and no output files.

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

#[test]
fn bad_input_is_refused_with_the_value_and_range() {
    let dir = std::env::temp_dir().join(format!("fv-cli-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    for (args, needle) in [
        (vec!["axisym", "--volume", "0"], "volume"),
        (vec!["axisym", "--volume", "-0.2"], "volume"),
        (vec!["axisym", "--volume", "1.1"], "v ≤ 1"),
        (vec!["axisym", "--area", "1.2", "--volume", "1"], "v = 1"),
        (vec!["axisym", "--area", "0"], "area"),
        (
            vec!["axisym", "--area", "0.5", "--volume", "0.4"],
            "a^(3/2)",
        ),
        (vec!["axisym", "--field", "nan"], "finite"),
        (vec!["axisym", "--area", "inf"], "finite"),
        (vec!["axisym", "--bogus"], "--bogus"),
    ] {
        let mut a = args.clone();
        a.extend(["--out", d]);
        let (code, _, err) = run(&a);
        assert_ne!(code, 0, "{args:?}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!dir.exists(), "{args:?} left {d}");
    }
}

#[test]
fn json_output_has_the_design_keys() {
    let (code, out, _) = run(&[
        "axisym", "--free", "--area", "1", "--volume", "0.85", "--branch", "prolate", "--json",
    ]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "method",
        "area",
        "volume",
        "field",
        "energy",
        "bending",
        "flexo",
        "sigma",
        "pressure",
        "converged",
        "residual",
        "status",
        "delta_p",
        "reduced_volume",
        "field_area",
        "contacts",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    assert_eq!(v["method"], "axisym");
    assert_eq!(v["converged"], true);
}
