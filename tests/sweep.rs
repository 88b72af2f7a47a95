//! Grid sweeps (issue 17, docs/conventions.md §9): continuation over (a, v) reaches the
//! equilibria independent cold solves find, the records satisfy the envelope identity
//! ∂E*/∂a = −4πσ between grid neighbours, a cut-off file resumes to the same table, and
//! shards merge into the one-process table.

mod common;

use common::run;
use flexovesicle::pipeline::{solve, Problem};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The small grid of these tests: a ∈ {1.15, 1.2, 1.25} × v ∈ {0.75, 0.8} at e = 0
/// (free states at v = 0.75, ring contacts at v = 0.8).
const GRID: [&str; 6] = [
    "--area",
    "1.15:1.25:0.05",
    "--volume",
    "0.75:0.8:0.05",
    "--field",
    "0",
];

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fv-sweep-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn records(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// (point, branch) → (energy, class), for comparing tables.
fn table(recs: &[Value]) -> Vec<(u64, u64, f64, String)> {
    let mut t: Vec<_> = recs
        .iter()
        .map(|r| {
            (
                r["point"].as_u64().unwrap(),
                r["branch"].as_u64().unwrap(),
                r["energy"].as_f64().unwrap(),
                r["class"].as_str().unwrap_or("-").to_string(),
            )
        })
        .collect();
    t.sort_by_key(|x| (x.0, x.1));
    t
}

fn same_tables(a: &[(u64, u64, f64, String)], b: &[(u64, u64, f64, String)]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!((x.0, x.1, &x.3), (y.0, y.1, &y.3));
        assert!((x.2 - y.2).abs() < 1e-9 * x.2.abs(), "{x:?} vs {y:?}");
    }
}

#[test]
fn a_grid_sweep_reaches_the_cold_solves_states_and_its_records_obey_the_envelope_identity() {
    let d = dir("grid");
    let f = d.join("g.jsonl");
    let mut args = vec!["sweep", "--records", f.to_str().unwrap()];
    args.extend(GRID);
    let (code, _, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("class of the lowest valid state"), "{err}");
    let recs = records(&f);
    assert_eq!(recs.len(), 6, "one branch per point here");
    let mut continued = 0;
    for r in &recs {
        for key in [
            "point",
            "grid_index",
            "from",
            "branch",
            "branches",
            "class",
            "time_s",
        ] {
            assert!(r.get(key).is_some(), "{key} missing: {r}");
        }
        assert_eq!(r["status"], "converged");
        continued += usize::from(r["from"] != "cold");
        // an independent cold solve at the same point finds the same state
        let (a, v) = (r["area"].as_f64().unwrap(), r["volume"].as_f64().unwrap());
        let (a, v) = ((a * 100.0).round() / 100.0, (v * 100.0).round() / 100.0);
        let cold = solve(&Problem::axisym(a, v, 0.0)).unwrap();
        let e = cold.state.unwrap().energy.total;
        let got = r["energy"].as_f64().unwrap();
        assert!((got - e).abs() < 1e-8 * e, "({a}, {v}): {got} vs cold {e}");
        let want = if v == 0.8 { "ring" } else { "free" };
        assert_eq!(r["class"], want, "({a}, {v})");
    }
    assert!(
        continued >= 4,
        "most points by continuation: {continued} of 6"
    );
    // envelope identity ∂E*/∂a = −4πσ along each row: E(1.25) − E(1.15) = ∫ −4πσ da by
    // Simpson's rule on the three points (σ varies by a factor 2 over the row; Simpson's
    // error is 1.4e-3 of the integral at v = 0.75; a sign or factor error is 100%)
    let at = |a: f64, v: f64| {
        recs.iter()
            .find(|r| {
                (r["area"].as_f64().unwrap() - a).abs() < 1e-6
                    && (r["volume"].as_f64().unwrap() - v).abs() < 1e-6
            })
            .unwrap()
    };
    for v in [0.75, 0.8] {
        let de = at(1.25, v)["energy"].as_f64().unwrap() - at(1.15, v)["energy"].as_f64().unwrap();
        let g = |a: f64| -4.0 * std::f64::consts::PI * at(a, v)["sigma"].as_f64().unwrap();
        let want = 0.1 / 6.0 * (g(1.15) + 4.0 * g(1.2) + g(1.25));
        assert!(
            (de - want).abs() < 5e-3 * want.abs(),
            "v = {v}: ΔE = {de}, ∫−4πσ da = {want}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_cut_off_sweep_resumes_and_shards_merge_into_the_one_process_table() {
    let d = dir("resume");
    let whole = d.join("whole.jsonl");
    let mut args = vec!["sweep", "--records", whole.to_str().unwrap()];
    args.extend(GRID);
    assert_eq!(run(&args).0, 0);
    let reference = table(&records(&whole));

    // an existing file is not overwritten without --resume
    let before = std::fs::read(&whole).unwrap();
    let (code, _, err) = run(&args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--resume"), "{err}");
    assert_eq!(std::fs::read(&whole).unwrap(), before);

    // cut off: the first two points whole, the third's line half written
    let text = String::from_utf8(before).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let cut = d.join("cut.jsonl");
    let kept = format!("{}\n{}\n", lines[0], lines[1]);
    std::fs::write(&cut, format!("{kept}{}", &lines[2][..lines[2].len() / 2])).unwrap();
    let mut args = vec!["sweep", "--resume", "--records", cut.to_str().unwrap()];
    args.extend(GRID);
    let (code, _, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("2 finished points kept"), "{err}");
    let resumed = std::fs::read_to_string(&cut).unwrap();
    assert!(
        resumed.starts_with(&kept),
        "finished points kept as they were"
    );
    same_tables(&table(&records(&cut)), &reference);

    // a resume of a file of another grid is refused
    let other = [
        "--area",
        "1.15:1.25:0.05",
        "--volume",
        "0.75:0.8:0.05",
        "--field",
        "1",
    ];
    let mut args = vec!["sweep", "--resume", "--records", cut.to_str().unwrap()];
    args.extend(other);
    let (code, _, err) = run(&args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("written for the grid"), "{err}");

    // shards: two by --shard, the third and fourth of four from SLURM's variables
    let mut files = Vec::new();
    for k in 1..=2 {
        let f = d.join(format!("s{k}.jsonl"));
        let shard = format!("{k}/4");
        let mut args = vec!["sweep", "--shard", &shard, "--records", f.to_str().unwrap()];
        args.extend(GRID);
        assert_eq!(run(&args).0, 0);
        files.push(f);
    }
    for id in [7, 8] {
        let f = d.join(format!("s{id}.jsonl"));
        let mut args = vec!["sweep", "--records", f.to_str().unwrap()];
        args.extend(GRID);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_flexovesicle"))
            .args(&args)
            .env("SLURM_ARRAY_TASK_ID", id.to_string())
            .env("SLURM_ARRAY_TASK_MIN", "5")
            .env("SLURM_ARRAY_TASK_COUNT", "4")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        assert!(err.contains(&format!("shard {}/4", id - 4)), "{err}");
        files.push(f);
    }
    let merged = d.join("merged.jsonl");
    let mut args = vec!["sweep", "merge", "--out", merged.to_str().unwrap()];
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    args.extend(names.iter().map(String::as_str));
    let (code, _, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    same_tables(&table(&records(&merged)), &reference);

    // a shard left out, and one given twice: reported, exit 1
    let mut args = vec!["sweep", "merge", "--out", merged.to_str().unwrap()];
    args.extend([names[0].as_str(), names[1].as_str(), names[1].as_str()]);
    let (code, _, err) = run(&args);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("missing points") && err.contains("duplicate points"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_grid_requests_are_refused_before_any_work() {
    let d = dir("bad");
    let f = d.join("x.jsonl");
    let fs = f.to_str().unwrap();
    for (args, says) in [
        (
            vec!["sweep", "--area", "1:1.2:0.07", "--records", fs],
            "whole number",
        ),
        (
            vec![
                "sweep",
                "--area",
                "1:1.2:0.1",
                "--shard",
                "3/2",
                "--records",
                fs,
            ],
            "k/N",
        ),
        (
            vec![
                "sweep",
                "--area",
                "1:1.2:0.1",
                "--volume",
                "1.5",
                "--records",
                fs,
            ],
            "volume",
        ),
        (
            vec!["sweep", "--area", "1:1.2:0.1", "--resume"],
            "--records",
        ),
        (
            vec![
                "sweep", "--param", "area", "--from", "1", "--to", "1.1", "--shard", "1/2",
            ],
            "grid",
        ),
        (vec!["sweep", "--area", "1.2"], "range"),
    ] {
        let (code, _, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!f.exists(), "{args:?} left a file");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_phase_boundary_is_bracketed_by_the_classes_it_separates() {
    // a = 1.1, v from 0.75 (free) to 0.8 (ring): the vesicle meets the wall in between
    let d = dir("bounds");
    let (f, b, png) = (d.join("r.jsonl"), d.join("b.jsonl"), d.join("p.png"));
    let (code, _, err) = run(&[
        "sweep",
        "--area",
        "1.1",
        "--volume",
        "0.75:0.8:0.05",
        "--records",
        f.to_str().unwrap(),
        "--boundaries",
        b.to_str().unwrap(),
        "--tol",
        "1e-4",
        "--png",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let bs = records(&b);
    assert_eq!(bs.len(), 1, "{bs:?}");
    let bp = &bs[0];
    assert_eq!(bp["classes"], serde_json::json!(["free", "ring"]));
    assert_eq!(bp["along"], "v");
    let lo = bp["bracket"][0].as_f64().unwrap();
    let hi = bp["bracket"][1].as_f64().unwrap();
    assert!(hi - lo <= 1e-4 && lo > 0.75 && hi < 0.8, "{bp}");
    // just outside the bracket: the free state continued from v = 0.75 (a cold solve there
    // finds the same state, E equal to 1e-11, but flags it a hair outside the wall: it is
    // tangent to it), and an independent cold solve on the ring side; the ring's line
    // force vanishes at the boundary (a touch: F grows from 0 with v − v*)
    use flexovesicle::axisym::continuation::{continue_to, Param};
    use flexovesicle::sweep::class_of;
    let cold = |v: f64| solve(&Problem::axisym(1.1, v, 0.0)).unwrap();
    let start = cold(0.75);
    let opts = flexovesicle::pipeline::AxisymMethod::default().options();
    let below = continue_to(start.axisym().unwrap(), Param::Volume, lo - 1e-3, &opts);
    assert!(below.reached);
    assert_eq!(class_of(&below.solution).as_deref(), Some("free"));
    let above = cold(hi + 1e-3);
    assert_eq!(class_of(above.axisym().unwrap()).as_deref(), Some("ring"));
    let f_near = above.axisym().unwrap().eval.line_force_min.unwrap();
    let f_grid = cold(0.8).axisym().unwrap().eval.line_force_min.unwrap();
    assert!(
        f_near > 0.0 && f_near < 0.1 * f_grid,
        "F = {f_near} at v* + 1e-3, {f_grid} at 0.8"
    );
    // the diagram: a PNG with cells of both classes' colours
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let _ = std::fs::remove_dir_all(&d);
}

/// Method (ii) in a grid sweep (`--fem-level`, `--fem-every`; docs/conventions.md §9): at
/// the free (1, 0.8) at e = −1 method (i) finds an axisymmetric state (D∞h, E = 38.868);
/// method (ii) from it (at level 2 the relaxation itself leaves the axisymmetric state)
/// reaches a D2h minimum 0.44 below it, which becomes the point's branch 0, class
/// `nonaxisymmetric` (validation/symmetry.md: e < 0 tilts a prolate off f). With
/// `--fem-every 2` only the points of even grid indices get a method-(ii) record; the file
/// resumes with them complete; `--fem-every` alone is refused.
#[test]
fn method_ii_in_a_sweep_marks_the_symmetry_broken_lowest_state() {
    let d = dir("fem");
    let f = d.join("fem.jsonl");
    // the free (1, 0.8:0.9) at e = −1
    let grid = [
        "sweep",
        "--area",
        "1.0",
        "--volume",
        "0.8:0.9:0.05",
        "--field",
        "-1",
        "--free",
    ];
    let mut a: Vec<&str> = grid.to_vec();
    a.extend(["--fem-level", "2", "--fem-every", "2", "--records"]);
    let fs = f.to_str().unwrap();
    a.push(fs);
    let (code, _, err) = run(&a);
    assert_eq!(code, 0, "{err}");
    let recs = records(&f);
    let fem: Vec<&Value> = recs.iter().filter(|r| r["method"] == "fem").collect();
    // v = 0.8 and 0.9 (grid indices 0 and 2), not 0.85
    let at: Vec<u64> = fem
        .iter()
        .map(|r| r["grid_index"][1].as_u64().unwrap())
        .collect();
    assert_eq!(at, vec![0, 2], "{err}");
    let r = fem[0];
    assert_eq!(r["status"], "converged");
    assert_eq!(r["class"], "nonaxisymmetric");
    assert_eq!(r["branch"], 0);
    assert_eq!(r["branches"], 2);
    assert_eq!(r["stability_index"], 0);
    assert!(!flexovesicle::sweep::axisymmetric_group(
        r["symmetry"].as_str().unwrap()
    ));
    // the method-(i) record of the point follows it, D∞h, 0.44 higher (1.1 %; level 2's
    // error is about a tenth of that: the D2h state at level 3 is 38.396, 0.030 lower,
    // validation/symmetry.md)
    let ax = recs
        .iter()
        .find(|q| q["point"] == r["point"] && q["method"] != "fem")
        .unwrap();
    assert_eq!(ax["branch"], 1);
    assert_eq!(ax["class"], "free");
    let (ef, ea) = (
        r["energy"].as_f64().unwrap(),
        ax["energy"].as_f64().unwrap(),
    );
    assert!(ef < ea - 0.2, "method (ii) {ef}, method (i) {ea}");
    // every point's lines complete: a resume solves nothing
    let (code, _, err) = run(&[&a[..], &["--resume"]].concat());
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("0 to solve"), "{err}");
    assert_eq!(records(&f).len(), recs.len());
    let (code, _, err) = run(&[&grid[..], &["--fem-every", "2"]].concat());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--fem-every"), "{err}");
}

/// The symmetry-breaking line of a sweep with method (ii) (`--fem-level` with
/// `--boundaries`; docs/conventions.md §9, `sweep::fem_boundaries`): the free a = 1 at
/// e = −1, level 2, is axisymmetric (D∞h) at v = 0.6 and not at v = 0.8 (D2h, a prolate
/// tilted off f); the boundary between them is bisected by method (ii) to 1e-3 in v
/// (measured: v = 0.7824, 4 s), and on either side of its final bracket method (ii) finds
/// the class the bisection says.
#[test]
fn the_symmetry_breaking_line_is_bisected_by_method_ii() {
    let d = dir("fem-line");
    let (f, b) = (d.join("recs.jsonl"), d.join("bounds.jsonl"));
    let (code, _, err) = run(&[
        "sweep",
        "--area",
        "1.0",
        "--volume",
        "0.6:0.8:0.2",
        "--field",
        "-1",
        "--free",
        "--fem-level",
        "2",
        "--records",
        f.to_str().unwrap(),
        "--boundaries",
        b.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let bounds = records(&b);
    let fem: Vec<&Value> = bounds.iter().filter(|x| x["method"] == "fem").collect();
    assert_eq!(fem.len(), 1, "{bounds:?}");
    let x = fem[0];
    assert_eq!(x["along"], "v");
    assert_eq!(x["resolved"], true);
    assert_eq!(x["classes"][0], "axisymmetric");
    assert_eq!(x["classes"][1], "nonaxisymmetric");
    let lo = x["bracket"][0].as_f64().unwrap();
    let hi = x["bracket"][1].as_f64().unwrap();
    assert!(
        0.6 < lo && lo < hi && hi < 0.8 && hi - lo <= 1e-3,
        "{lo} {hi}"
    );
    // either end of the bracket, solved on its own (method (i), then method (ii) from it)
    for (v, broken) in [(lo, false), (hi, true)] {
        let mut p = flexovesicle::pipeline::Problem::fem(1.0, Some(v), -1.0, 2);
        p.free = true;
        let axis = flexovesicle::pipeline::solve(&flexovesicle::pipeline::Problem {
            free: true,
            ..flexovesicle::pipeline::Problem::axisym(1.0, v, -1.0)
        })
        .unwrap();
        let s = axis.axisym().expect("a method-(i) state");
        let sol = flexovesicle::pipeline::solve_fem_from(&p, s).unwrap();
        assert!(sol.is_valid(), "v = {v}: {}", sol.reason);
        let g = flexovesicle::pipeline::report::json(&sol)["symmetry"]
            .as_str()
            .unwrap()
            .to_string();
        assert_eq!(
            !flexovesicle::sweep::axisymmetric_group(&g),
            broken,
            "v = {v}: {g}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}
