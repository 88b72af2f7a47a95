//! The command line: bad input is refused with a clear error and no output files.

mod common;
use common::run;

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
    // the events name the parameter by its symbol
    assert!(err.contains("event: at e = -1.78"), "{err}");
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
    // the same JSON but for the wall times of the stages
    let strip = |s: &str| {
        let mut v: serde_json::Value = serde_json::from_str(s).unwrap();
        assert!(v["timings"].is_array(), "{s}");
        v.as_object_mut().unwrap().remove("timings");
        v
    };
    assert_eq!(strip(&out), strip(&out2));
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

/// A scratch directory for one test (removed at its end by the test).
fn scratch(tag: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("fv-cli-{tag}-{}", std::process::id()))
}

/// Runs `args` and asserts the bad-input contract: exit 2, nothing on stdout, exactly one
/// line on stderr containing every needle; returns that line.
fn refused(args: &[&str], needles: &[&str]) -> String {
    let (code, out, err) = run(args);
    assert_eq!(code, 2, "{args:?}: {err}");
    assert!(out.is_empty(), "{args:?}: stdout {out}");
    assert_eq!(err.lines().count(), 1, "{args:?}: not one line: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: {n:?} not in {err}");
    }
    err
}

/// `--field-dir` takes `x,y,z` as one word (as README and help say) and as three words;
/// the sign of the direction does not matter; a zero, non-finite or incomplete direction
/// is refused in one line. The mesh is an octahedron stretched along z, so the flexo
/// energy depends on the direction (an icosphere's does not: its second moments are
/// isotropic).
#[test]
fn field_dir_is_one_word_or_three_and_a_zero_direction_is_refused() {
    let dir = scratch("fdir");
    std::fs::create_dir_all(&dir).unwrap();
    let mesh = dir.join("oct.off");
    std::fs::write(
        &mesh,
        "OFF\n6 8 0\n1 0 0\n-1 0 0\n0 1 0\n0 -1 0\n0 0 2\n0 0 -2\n\
         3 0 2 4\n3 2 1 4\n3 1 3 4\n3 3 0 4\n3 2 0 5\n3 1 2 5\n3 3 1 5\n3 0 3 5\n",
    )
    .unwrap();
    let m = mesh.to_str().unwrap();
    let flexo = |d: &[&str]| {
        let mut a = vec![
            "energy",
            "--mesh",
            m,
            "--field",
            "3",
            "--json",
            "--field-dir",
        ];
        a.extend(d);
        let (code, out, err) = run(&a);
        assert_eq!(code, 0, "{d:?}: {err}");
        serde_json::from_str::<serde_json::Value>(&out).unwrap()["flexo"]
            .as_f64()
            .unwrap()
    };
    let x = flexo(&["1,0,0"]);
    for d in [
        &["1", "0", "0"][..],
        &["-1,0,0"],
        &["-1", "0", "0"],
        &["2,0,0"],
    ] {
        assert_eq!(flexo(d).to_bits(), x.to_bits(), "{d:?}");
    }
    let z = flexo(&["0,0,1"]);
    assert!((x - z).abs() > 1e-3 * z.abs(), "x {x} z {z}");
    // `--field-dir=x,y,z` and three words before another option
    let (code, out, _) = run(&[
        "energy",
        "--mesh",
        m,
        "--field-dir",
        "0",
        "0",
        "1",
        "--field",
        "3",
        "--json",
    ]);
    assert_eq!(code, 0);
    let z3 = serde_json::from_str::<serde_json::Value>(&out).unwrap()["flexo"]
        .as_f64()
        .unwrap();
    assert_eq!(z3.to_bits(), z.to_bits());
    for (d, needle) in [
        ("0,0,0", "zero"),
        ("0 0 0", "zero"),
        ("nan,0,1", "finite"),
        ("1,inf,0", "finite"),
        ("1,0", "2 component"),
    ] {
        let mut a = vec![
            "relax",
            "--free",
            "--area",
            "1",
            "--level",
            "1",
            "--field-dir",
        ];
        a.extend(d.split(' '));
        refused(&a, &["--field-dir", needle]);
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Counts given as negative or too large numbers are refused naming the option, the
/// value and the allowed range (not "unexpected argument '-1'").
#[test]
fn negative_and_huge_counts_name_the_option_value_and_range() {
    for (args, needles) in [
        (
            vec!["relax", "--level", "-1"],
            vec!["--level", "'-1'", "1..=7"],
        ),
        (
            vec!["relax", "--level", "8"],
            vec!["--level", "'8'", "1..=7"],
        ),
        (
            vec!["energy", "--level", "-1"],
            vec!["--level", "'-1'", "0..=7"],
        ),
        (
            vec![
                "sweep", "--param", "field", "--from", "0", "--to", "1", "--steps", "-1",
            ],
            vec!["--steps", "'-1'", "1..=100000"],
        ),
        (
            vec![
                "sweep",
                "--param",
                "field",
                "--from",
                "0",
                "--to",
                "1",
                "--steps",
                "100000000000",
            ],
            vec!["--steps", "100000000000", "1..=100000"],
        ),
        (
            vec![
                "sweep", "--param", "field", "--from", "0", "--to", "1", "--steps", "100001",
            ],
            vec!["--steps", "100001", "1..=100000"],
        ),
        (
            vec!["relax", "--checkpoint-every", "-1"],
            vec!["--checkpoint-every", "'-1'", "1..=100000"],
        ),
        (
            vec!["relax", "--free", "--lbfgs", "-3"],
            vec!["--lbfgs", "'-3'", "0..=10000"],
        ),
        (vec!["relax", "--level", "2.5"], vec!["--level", "'2.5'"]),
    ] {
        refused(&args, &needles);
    }
}

/// clap's errors are one line (the essential text kept: the option, the value, the
/// allowed values, a suggestion); `--help` and `--version` print in full and exit 0.
#[test]
fn parse_errors_are_one_line_and_help_prints_in_full() {
    refused(&["axisym", "--bogus"], &["--bogus"]);
    refused(&["axisym", "--aera", "1"], &["--aera", "--area"]);
    refused(&["axisym", "--area"], &["--area", "value is required"]);
    refused(
        &["axisym", "--contact", "foo"],
        &["--contact", "'foo'", "auto, cap"],
    );
    refused(
        &["relax", "--method", "fast"],
        &["'fast'", "newton, damped"],
    );
    refused(&["sweep", "--from", "0", "--to", "1"], &["--param"]);
    refused(
        &["axisym", "--area", "x"],
        &["--area", "'x'", "not a number"],
    );
    let (code, out, _) = run(&["relax", "--help"]);
    assert_eq!(code, 0);
    assert!(out.contains("Usage:") && out.lines().count() > 20, "{out}");
    // the help states the bounds the parser applies (the constants, not copies)
    let level = format!("1..={}", flexovesicle::pipeline::problem::MAX_LEVEL);
    let field = format!("|e| ≤ {}", flexovesicle::model::MAX_FIELD);
    assert!(out.contains(&level) && out.contains(&field), "{out}");
    refused(&["relax", "--level", "99"], &[&level]);
    let (code, out, _) = run(&["--version"]);
    assert_eq!(code, 0);
    assert!(out.starts_with("flexovesicle "), "{out}");
}

/// The readable summaries carry no Rust debug text (`None`, `Some(..)`, `Converged ()`,
/// `[[..]]`, a negative zero) and state their units and the meaning of the residuals.
#[test]
fn summaries_have_no_debug_text_and_state_units() {
    let debug = ["None", "Some(", "()", "[[", "-0.000", "Converged"];
    // free, no contact, e = 0 (the flexo energy is −0 in f64)
    let (code, out, err) = run(&[
        "axisym", "--free", "--area", "1", "--volume", "0.85", "--branch", "prolate",
    ]);
    assert_eq!(code, 0, "{err}");
    for d in debug {
        assert!(!out.contains(d), "{d:?} in {out}");
    }
    assert!(out.contains("flexo 0.000000000000"), "{out}");
    assert!(out.contains("σ in κ/R²") && out.contains("P and wall pressures in κ/R³"));
    // confined, a ring at the equator: its angle, and the line force as a number
    let (code, out, err) = run(&[
        "axisym", "--area", "1.2", "--volume", "0.8", "--field", "-1",
    ]);
    assert_eq!(code, 0, "{err}");
    for d in debug {
        assert!(!out.contains(d), "{d:?} in {out}");
    }
    assert!(out.contains("contacts   ring at 90.000000°"), "{out}");
    assert!(out.contains("line force min 9.0369"), "{out}");
    // method (ii): the status by its name, the residual legend
    let (code, out, err) = run(&["relax", "--free", "--area", "1", "--level", "1"]);
    assert_eq!(code, 0, "{err}");
    for d in debug {
        assert!(!out.contains(d), "{d:?} in {out}");
    }
    assert!(out.contains("status     converged\n"), "{out}");
    assert!(
        out.contains("tangential: ") && out.contains("units "),
        "{out}"
    );
}

/// Options that a combination would silently ignore are refused, each in one line and
/// before any file is written.
#[test]
fn options_that_would_be_ignored_are_refused() {
    let dir = scratch("ignored");
    let d = dir.to_str().unwrap();
    let fem = ["relax", "--area", "1.2", "--volume", "0.8", "--level", "1"];
    let with = |extra: &[&'static str]| {
        let mut a: Vec<&str> = fem.to_vec();
        a.extend(extra);
        a
    };
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            with(&["--checkpoint-every", "0"]),
            vec!["--checkpoint-every", "'0'"],
        ),
        (
            vec!["relax", "--free", "--area", "1", "--checkpoint-every", "5"],
            vec!["--checkpoint-every", "--checkpoint"],
        ),
        (
            with(&["--method", "damped", "--resume", "x.json"]),
            vec!["--resume"],
        ),
        (
            with(&["--method", "damped", "--tolerance", "1e-6"]),
            vec!["--tolerance"],
        ),
        (
            with(&["--method", "damped", "--lbfgs", "5"]),
            vec!["--lbfgs"],
        ),
        (
            with(&["--method", "damped", "--checkpoint", "c.json"]),
            vec!["--checkpoint"],
        ),
        (with(&["--time-cap", "5"]), vec!["--time-cap"]),
        (with(&["--lbfgs", "5"]), vec!["--lbfgs", "--free"]),
        (
            with(&["--init", "axisym", "--resume", "x.json"]),
            vec!["--resume", "--init"],
        ),
        (
            vec![
                "relax",
                "--free",
                "--area",
                "1",
                "--init",
                "shape.off",
                "--level",
                "2",
            ],
            vec!["--level", "--init"],
        ),
        (
            vec![
                "axisym",
                "--free",
                "--area",
                "1",
                "--volume",
                "0.8",
                "--contact",
                "cap",
            ],
            vec!["--contact cap", "--free"],
        ),
        (
            vec!["axisym", "--branch", "prolate"],
            vec!["--branch", "--free"],
        ),
        (
            vec![
                "sweep", "--param", "area", "--from", "1.1", "--to", "1.2", "--area", "1.3",
            ],
            vec!["--area", "swept"],
        ),
        (
            vec![
                "sweep", "--param", "field", "--from", "0", "--to", "1", "--field", "2",
            ],
            vec!["--field", "swept"],
        ),
    ];
    for (mut args, needles) in cases {
        if args[0] != "sweep" && !args.contains(&"--checkpoint-every") {
            args.extend(["--out", d]);
        }
        refused(&args, &needles);
        assert!(!dir.exists(), "{args:?} left {d}");
    }
}

/// A problem file is held to the same rules: a checkpoint without an interval, the
/// L-BFGS warm-up of a confined vesicle, unbounded step counts are refused.
#[test]
fn a_problem_file_with_ignored_or_unbounded_options_is_refused() {
    let path = scratch("problem").with_extension("toml");
    let p = path.to_str().unwrap();
    let head = "area = 1.2\nvolume = 0.8\n[method]\nkind = \"fem\"\nlevel = 1\n";
    for (extra, needle) in [
        (
            "checkpoint = \"c.json\"\n[method.newton]\ncheckpoint_every = 0\n",
            "checkpoint-every",
        ),
        ("lbfgs = 5\n", "--lbfgs"),
        (
            "[method.newton]\nmax_iterations = 1000000000\n",
            "max_iterations",
        ),
        ("[method.newton]\ntolerance = -1.0\n", "tolerance"),
        ("eigenvalues = 100000\n", "eigenvalues"),
    ] {
        std::fs::write(&path, format!("{head}{extra}")).unwrap();
        refused(&["run", p], &[needle]);
    }
    std::fs::remove_file(&path).ok();
}

/// Bad numbers are refused before any work: exactly one line on stderr (no progress line
/// of a start shape), at once, and no `--out` directory; the validation binary refuses an
/// `--out` that is a file before any study runs.
#[test]
fn bad_numbers_are_refused_before_any_work_and_leave_nothing() {
    let dir = scratch("early");
    let d = dir.to_str().unwrap();
    let fem = ["relax", "--area", "1.2", "--volume", "0.8", "--level", "3"];
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--tolerance", "0"], "tolerance"),
        (vec!["--tolerance", "-1"], "tolerance"),
        (vec!["--tolerance", "nan"], "finite"),
        (vec!["--method", "damped", "--time-cap", "-1"], "time-cap"),
        (vec!["--method", "damped", "--time-cap", "0"], "time-cap"),
        (vec!["--method", "damped", "--time-cap", "1e300"], "86400"),
        (vec!["--method", "damped", "--time-cap", "inf"], "finite"),
        (vec!["--field", "nan"], "finite"),
        (vec!["--field", "-inf"], "finite"),
        (vec!["--free", "--lbfgs", "nan"], "--lbfgs"),
        (vec!["--checkpoint-every", "1e9"], "--checkpoint-every"),
        (vec!["--field", "1e300"], "|e| ≤ 200"),
        (vec!["--field", "-1000"], "|e| ≤ 200"),
    ];
    for (extra, needle) in cases {
        let mut a: Vec<&str> = fem.to_vec();
        a.extend(extra);
        a.extend(["--out", d]);
        let t = std::time::Instant::now();
        refused(&a, &[needle]);
        assert!(
            t.elapsed().as_secs_f64() < 2.0,
            "{a:?} took {:?}",
            t.elapsed()
        );
        assert!(!dir.exists(), "{a:?} left {d}");
    }
    for a in [
        vec!["axisym", "--field", "1e300", "--out", d],
        vec!["axisym", "--rtol", "nan", "--out", d],
        vec!["sweep", "--param", "field", "--from", "0", "--to", "1000"],
        vec!["sweep", "--param", "volume", "--from", "0.8", "--to", "inf"],
        vec!["energy", "--level", "1", "--field", "1e300"],
    ] {
        let t = std::time::Instant::now();
        let (code, _, err) = run(&a);
        assert_eq!(code, 2, "{a:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{a:?}: {err}");
        assert!(
            t.elapsed().as_secs_f64() < 2.0,
            "{a:?} took {:?}",
            t.elapsed()
        );
        assert!(!dir.exists(), "{a:?} left {d}");
    }
    // an --out that is a file is refused before the solve
    let file = scratch("early-file");
    std::fs::write(&file, "x").unwrap();
    let f = file.to_str().unwrap();
    refused(&["axisym", "--out", f], &["not a directory"]);
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
    #[cfg(feature = "render")]
    {
        let t = std::time::Instant::now();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_flexovesicle-validate"))
            .args(["--quick", "--out", f])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&out.stderr).contains("not a directory"));
        assert!(t.elapsed().as_secs_f64() < 2.0, "took {:?}", t.elapsed());
        // the validation binary's parse errors are one line too
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_flexovesicle-validate"))
            .args(["--quik"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2));
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains("--quik") && err.contains("--quick"), "{err}");
    }
    std::fs::remove_file(&file).ok();
}

/// An error that arises after the run created its `--out` directory (a checkpoint of
/// another problem, refused when the solver reads it) leaves no directory behind.
#[test]
fn an_error_after_the_out_directory_was_made_removes_it() {
    let dir = scratch("late");
    let ck = scratch("late-ck.json");
    let d = dir.to_str().unwrap();
    let c = ck.to_str().unwrap();
    let base = ["relax", "--free", "--area", "1", "--level", "1", "--json"];
    let mut a: Vec<&str> = base.to_vec();
    a.extend(["--checkpoint", c, "--checkpoint-every", "1"]);
    let (code, _, err) = run(&a);
    assert_eq!(code, 0, "{err}");
    assert!(ck.exists());
    // the same checkpoint for another area
    let (code, out, err) = run(&[
        "relax", "--free", "--area", "1.1", "--level", "1", "--resume", c, "--out", d,
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(out.is_empty());
    assert!(err.contains("checkpoint"), "{err}");
    assert!(!dir.exists(), "left {d}: {err}");
    std::fs::remove_file(&ck).ok();
}

/// The volume bound quoted is the one that binds: the container's v ≤ 1 at a = 1.2
/// confined, the isoperimetric v ≤ a^(3/2) for a free vesicle.
#[test]
fn the_volume_bound_quoted_is_the_one_that_binds() {
    let e = refused(&["axisym", "--area", "1.2", "--volume", "1.5"], &["v ≤ 1"]);
    assert!(!e.contains("a^(3/2)"), "{e}");
    refused(
        &["axisym", "--free", "--area", "1.2", "--volume", "1.5"],
        &["a^(3/2) = 1.3145"],
    );
}

/// `profile.csv` marks a ring contact: at (1.2, 0.8, e = −1) the vesicle touches the wall
/// along the equator, and the samples there have `contact` 1 (it was 0 all along).
#[test]
fn the_profile_csv_marks_a_ring_contact() {
    let dir = scratch("ring");
    let (code, _, err) = run(&[
        "axisym",
        "--area",
        "1.2",
        "--volume",
        "0.8",
        "--field",
        "-1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("u = 2H²"), "{err}");
    let text = std::fs::read_to_string(dir.join("profile.csv")).unwrap();
    let on_wall: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap())
                .collect::<Vec<f64>>()
        })
        .filter(|r| r[5] == 1.0)
        .collect();
    assert!(!on_wall.is_empty());
    for r in &on_wall {
        assert!((r[1] - 1.0).abs() < 1e-6 && r[2].abs() < 1e-6, "{r:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A free vesicle that stalls is not told its "contact set does not settle": it has none.
#[test]
fn a_stalled_free_vesicle_is_not_blamed_on_a_contact_set() {
    let (_, out, err) = run(&[
        "relax", "--free", "--area", "1", "--volume", "0.99999", "--init", "sphere", "--level",
        "2", "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|_| panic!("{err}"));
    let reason = v["reason"].as_str().unwrap_or("");
    assert!(!reason.contains("contact set does not settle"), "{reason}");
    if v["status"] == "stalled" {
        assert!(reason.contains("no contact set"), "{reason}");
    }
}
