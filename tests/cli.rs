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

/// `sweep` continues the equilibrium in e and writes the path; on the way from 0 to −2 at
/// (1.2, 0.8) the equatorial ring opens into a band (the event is reported).
#[test]
fn sweep_writes_the_path_with_topology_switches() {
    let path = std::env::temp_dir().join(format!("fv-sweep-{}.csv", std::process::id()));
    let (code, _, err) = run(&[
        "sweep",
        "--param",
        "field",
        "--from",
        "0",
        "--to",
        "-2",
        "--csv",
        path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("opened into a band"), "{err}");
    let text = std::fs::read_to_string(&path).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert!(rows.len() > 3);
    assert!(rows.first().unwrap().contains(",ring,") && rows.last().unwrap().contains(",band,"));
    let last: f64 = rows
        .last()
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((last + 2.0).abs() < 1e-12);
    std::fs::remove_file(&path).ok();
}

/// `relax --free`: a free vesicle with only its area fixed relaxes to the round sphere
/// (E → 8π from above, Willmore), JSON with the fem keys; a confined vesicle with the
/// contact keys (a converged state, pressures ≥ 0, one contact segment).
#[test]
fn relax_free_sphere_and_a_confined_vesicle() {
    let (code, out, err) = run(&["relax", "--free", "--area", "1", "--level", "2", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["method"], "fem");
    let e = v["energy"].as_f64().unwrap();
    assert!(
        (8.0 * std::f64::consts::PI - 1e-10..8.0 * std::f64::consts::PI + 1e-2).contains(&e),
        "{e}"
    );
    for k in [
        "vertices",
        "faces",
        "sigma",
        "pressure",
        "residual",
        "status",
        "converged",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    // In the container (level 2 from the revolved method-(i) shape): the contact keys.
    let (code, out, err) = run(&[
        "relax", "--area", "1.2", "--volume", "0.8", "--field", "-1", "--level", "2", "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["status"], "converged");
    assert!(v["contact_pressure_min"].as_f64().unwrap() >= 0.0);
    assert!(v["wall_force_total"].as_f64().unwrap() < v["wall_force_sum"].as_f64().unwrap());
    let c = v["contacts"].as_array().unwrap();
    assert_eq!(c.len(), 1);
    let frac = v["contact_fraction"].as_f64().unwrap();
    assert!(frac > 0.0 && frac < 0.5, "{frac}");
}

/// `energy` scores a limit surface as it is: the DESIGN §5 keys, ∫K dA = 4π on an
/// icosphere, and a broken mesh refused with the offending element named.
#[test]
fn energy_scores_a_mesh_and_refuses_a_broken_one() {
    let (code, out, err) = run(&["energy", "--level", "2", "--field", "3", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "area",
        "volume",
        "area_abs",
        "volume_abs",
        "bending",
        "flexo",
        "energy",
        "gaussian_curvature_integral",
        "max_radius",
    ] {
        assert!(v.get(k).and_then(|x| x.as_f64()).is_some(), "missing {k}");
    }
    let gb = v["gaussian_curvature_integral"].as_f64().unwrap();
    assert!((gb - 4.0 * std::f64::consts::PI).abs() < 1e-2, "{gb}");
    let e = v["energy"].as_f64().unwrap()
        - v["bending"].as_f64().unwrap()
        - v["flexo"].as_f64().unwrap();
    assert!(e.abs() < 1e-12);
    let dir = std::env::temp_dir().join(format!("fv-open-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("open.off");
    std::fs::write(&path, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").unwrap();
    let (code, out, err) = run(&["energy", "--mesh", path.to_str().unwrap(), "--json"]);
    assert_eq!(code, 2);
    assert!(out.is_empty());
    assert!(err.contains("edge (0, 1)") && err.contains("open"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `relax --checkpoint` writes the solver state; `--resume` continues from it to the same
/// energy; a file that is not a checkpoint is refused with its name and no output.
#[test]
fn relax_checkpoint_and_resume() {
    let dir = std::env::temp_dir().join(format!("flexo-ckpt-{}", std::process::id()));
    let ck = dir.join("state.json");
    let ck_s = ck.to_str().unwrap();
    let base = [
        "relax", "--area", "1.2", "--volume", "0.8", "--field", "1", "--level", "2", "--json",
    ];
    let mut a: Vec<&str> = base.to_vec();
    a.extend(["--checkpoint", ck_s, "--checkpoint-every", "3"]);
    let (code, out, err) = run(&a);
    assert_eq!(code, 0, "{err}");
    let e1 = serde_json::from_str::<serde_json::Value>(&out).unwrap()["energy"]
        .as_f64()
        .unwrap();
    assert!(ck.exists());
    let mut b: Vec<&str> = base.to_vec();
    b.extend(["--resume", ck_s]);
    let (code, out, err) = run(&b);
    assert_eq!(code, 0, "{err}");
    let e2 = serde_json::from_str::<serde_json::Value>(&out).unwrap()["energy"]
        .as_f64()
        .unwrap();
    assert_eq!(e1.to_bits(), e2.to_bits());
    std::fs::write(&ck, "{\"not\": \"a checkpoint\"}").unwrap();
    let (code, out, err) = run(&b);
    assert_eq!(code, 2, "{err}");
    assert!(out.is_empty() && err.contains("state.json"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `relax` at (1.2, 0.8, e = −10): method (i)'s neck (radius ≈ 0.004) is narrower than the
/// mesh, so the revolved start is far off; the command starts from e = −1 and continues
/// method (ii) in e. The result is a converged equilibrium with a band across the equator,
/// pushing everywhere, within 5 % of method (i)'s energy at level 2 (4.2 % measured; 1.2 %
/// at level 3).
#[test]
fn relax_at_strong_negative_field_continues_in_e() {
    let (code, out, err) = run(&[
        "relax", "--area", "1.2", "--volume", "0.8", "--field", "-10", "--level", "2", "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("continuing in e"), "{err}");
    let js: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(js["status"], "converged");
    let (_, ax, _) = run(&[
        "axisym", "--area", "1.2", "--volume", "0.8", "--field", "-10", "--json",
    ]);
    let ax: serde_json::Value = serde_json::from_str(&ax).unwrap();
    let (e_fe, e_ax) = (
        js["energy"].as_f64().unwrap(),
        ax["energy"].as_f64().unwrap(),
    );
    assert!(
        ((e_fe - e_ax) / e_ax).abs() < 0.05,
        "FE {e_fe} against method (i) {e_ax}"
    );
    let c = js["contacts"].as_array().unwrap();
    assert_eq!(c.len(), 1, "{c:?}");
    let (lo, hi) = (c[0][0].as_f64().unwrap(), c[0][1].as_f64().unwrap());
    assert!(lo < std::f64::consts::FRAC_PI_2 && hi > std::f64::consts::FRAC_PI_2);
    assert!(js["contact_pressure_min"].as_f64().unwrap() >= 0.0);
}

/// `flexovesicle run problem.toml` prints what the equivalent subcommand prints.
#[test]
fn a_problem_file_runs_like_its_subcommand() {
    let path = std::env::temp_dir().join(format!("fv-cli-run-{}.toml", std::process::id()));
    std::fs::write(
        &path,
        "# the paper's case at e = -1\narea = 1.2\nvolume = 0.8\nfield = -1\n[method]\nkind = \"axisym\"\n",
    )
    .unwrap();
    let (code, out, err) = run(&["run", path.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let (code2, out2, _) = run(&[
        "axisym", "--area", "1.2", "--volume", "0.8", "--field", "-1", "--json",
    ]);
    assert_eq!(code2, 0);
    assert_eq!(out, out2);
    std::fs::write(&path, "area = 1.2\nvolume = 0.8\nfeild = 1\n").unwrap();
    let (code, _, err) = run(&["run", path.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("feild") && err.contains(":3:"), "{err}");
    std::fs::remove_file(&path).ok();
}

/// A legal input whose solve finds nothing prints its JSON and exits 1 (not 2, which is
/// for bad input).
#[test]
fn a_solve_that_finds_nothing_exits_1_with_its_json() {
    // (a = v = 1 is the sphere, found by both methods: tests/analytic_limits.rs)
    for args in [
        vec![
            "axisym", "--free", "--area", "1", "--volume", "0.5", "--branch", "prolate", "--json",
        ],
        vec![
            "relax", "--init", "sphere", "--area", "1.2", "--volume", "0.8", "--level", "1",
            "--json",
        ],
    ] {
        let (code, out, err) = run(&args);
        assert_eq!(code, 1, "{args:?}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["status"], "not_found", "{args:?}");
        assert_eq!(v["converged"], false);
    }
}
