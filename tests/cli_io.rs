//! The command line's files: checkpoints refused on resume (exit 2, one line, nothing
//! written), the relaxed control mesh of `relax --out` scored by `energy --mesh` and
//! restarting `relax --init`, and `energy`'s validity report.

use std::path::PathBuf;

mod common;
use common::run;

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fv-cli-io-{}-{tag}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The checkpoint with positions at 5× their radius (it resumed into a run that
/// diverged for > 580 s) is refused at once: exit 2, one line naming the container, no
/// JSON, and no `--out` directory left behind.
#[test]
fn a_checkpoint_outside_the_container_is_refused_with_nothing_written() {
    let dir = scratch("outside");
    let mut v: serde_json::Value =
        serde_json::from_str(include_str!("data/checkpoint_main_level1.json")).unwrap();
    for p in v["positions"].as_array_mut().unwrap() {
        for c in p.as_array_mut().unwrap() {
            *c = serde_json::json!(5.0 * c.as_f64().unwrap());
        }
    }
    let ck = dir.join("far.json");
    std::fs::write(&ck, v.to_string()).unwrap();
    let out = dir.join("out");
    let t = std::time::Instant::now();
    let (code, stdout, err) = run(&[
        "relax",
        "--area",
        "1.2",
        "--volume",
        "0.8",
        "--field",
        "1",
        "--level",
        "1",
        "--json",
        "--resume",
        ck.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(t.elapsed().as_secs_f64() < 5.0);
    assert!(stdout.is_empty(), "{stdout}");
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(errors.len(), 1, "{err}");
    assert!(
        errors[0].contains("leaves the container") && errors[0].contains("|x| = 4.7"),
        "{err}"
    );
    assert!(!out.exists(), "the --out directory was left behind");
    std::fs::remove_dir_all(&dir).ok();
}

fn json(out: &str) -> serde_json::Value {
    serde_json::from_str(out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

/// `relax --out DIR` writes the relaxed control mesh (control.off, control.ply): the
/// control points of the Loop surface, as `energy --mesh` reads them, so that `energy`
/// scores it at the energy the relax reported (to round-off; bit for bit measured) and
/// calls it valid, and `relax --init DIR/control.off` restarts from it to a converged state
/// at the same energy (the multipliers start afresh: 13 Newton steps, 8e-10 relative).
#[test]
fn relax_out_writes_the_control_mesh_that_energy_scores_and_relax_restarts_from() {
    let dir = scratch("control");
    let out = dir.join("run");
    let o = out.to_str().unwrap();
    let base = [
        "relax", "--area", "1.2", "--volume", "0.8", "--field", "-1", "--level", "2", "--json",
    ];
    let mut a = base.to_vec();
    a.extend(["--out", o]);
    let (code, stdout, err) = run(&a);
    assert_eq!(code, 0, "{err}");
    let relaxed = json(&stdout);
    assert!(err.contains("control.off"), "{err}");
    let e0 = relaxed["energy"].as_f64().unwrap();
    for f in ["control.off", "control.ply"] {
        let path = out.join(f);
        let (code, stdout, err) = run(&[
            "energy",
            "--mesh",
            path.to_str().unwrap(),
            "--field",
            "-1",
            "--json",
        ]);
        assert_eq!(code, 0, "{f}: {err}");
        let scored = json(&stdout);
        for k in ["energy", "bending", "flexo"] {
            let (x, y) = (scored[k].as_f64().unwrap(), relaxed[k].as_f64().unwrap());
            assert!((x - y).abs() <= 1e-12 * y.abs(), "{f} {k}: {x} vs {y}");
        }
        assert_eq!(scored["valid"], true, "{stdout}");
        assert_eq!(scored["outside_vertices"], 0);
        assert_eq!(scored["self_intersections"], 0);
    }
    let init = out.join("control.off");
    // the mesh file brings its own level: --level is refused beside it
    let mut b: Vec<&str> = base
        .iter()
        .copied()
        .filter(|&w| w != "--level" && w != "2")
        .collect();
    b.extend(["--init", init.to_str().unwrap()]);
    let (code, stdout, err) = run(&b);
    assert_eq!(code, 0, "{err}");
    let again = json(&stdout);
    assert_eq!(again["status"], "converged");
    let e1 = again["energy"].as_f64().unwrap();
    assert!((e1 - e0).abs() < 1e-7 * e0, "{e1} vs {e0}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `energy` reports whether the surface leaves the container (vertex limit points beyond
/// 1 + 1e-9, and the finer samples) and whether it crosses itself, in JSON and text, and
/// exits 1 for an invalid surface (the JSON still printed); `--free` skips the container.
#[test]
fn energy_reports_leaving_the_container_and_crossing_itself() {
    use flexovesicle::meshio::save_mesh;
    use flexovesicle::surface::icosphere;
    let dir = scratch("validity");
    let (m, p) = icosphere(2).unwrap();
    // 1.5 times the unit icosphere: every limit point outside
    let big: Vec<[f64; 3]> = p.iter().map(|q| q.map(|c| 1.5 * c)).collect();
    let path = dir.join("big.off");
    save_mesh(&path, &m, &big).unwrap();
    let ps = path.to_str().unwrap();
    let (code, stdout, err) = run(&["energy", "--mesh", ps, "--json"]);
    assert_eq!(code, 1, "{err}");
    let v = json(&stdout);
    assert_eq!(v["valid"], false);
    assert_eq!(v["confined"], true);
    assert_eq!(v["outside_vertices"], 162);
    assert!(v["outside_samples"].as_u64().unwrap() > 162);
    assert!(v["max_radius"].as_f64().unwrap() > 1.4);
    let (code, stdout, _) = run(&["energy", "--mesh", ps]);
    assert_eq!(code, 1);
    assert!(
        stdout.contains("162 vertex limit points outside")
            && stdout.contains("no: the surface leaves the container"),
        "{stdout}"
    );
    let (code, stdout, err) = run(&["energy", "--mesh", ps, "--free", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v = json(&stdout);
    assert_eq!(v["valid"], true);
    assert!(v["outside_vertices"].is_null());
    // a vertex pulled through the opposite side: the limit surface crosses itself
    let mut q = p.clone();
    let top = (0..q.len())
        .max_by(|&i, &j| q[i][2].total_cmp(&q[j][2]))
        .unwrap();
    q[top] = [0.0, 0.0, -4.0];
    let path = dir.join("crossed.off");
    save_mesh(&path, &m, &q).unwrap();
    let cs = path.to_str().unwrap();
    let (code, stdout, err) = run(&["energy", "--mesh", cs, "--free", "--json"]);
    assert_eq!(code, 1, "{err}");
    let v = json(&stdout);
    assert!(v["self_intersections"].as_u64().unwrap() > 0, "{stdout}");
    assert_eq!(v["valid"], false);
    let (code, stdout, _) = run(&["energy", "--mesh", cs, "--free"]);
    assert_eq!(code, 1);
    assert!(
        stdout.contains("no: the surface crosses itself"),
        "{stdout}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A problem file that is not text is refused with a clear one-line message (it said
/// "stream did not contain valid UTF-8").
#[test]
fn a_problem_file_that_is_not_text_is_refused_clearly() {
    let dir = scratch("problem");
    let path = dir.join("p.toml");
    std::fs::write(&path, b"area = 1.2\nvolume = \xff\xfe\n").unwrap();
    let (code, stdout, err) = run(&["run", path.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(stdout.is_empty());
    assert!(
        err.contains("p.toml:2") && err.contains("not a text file") && err.lines().count() == 1,
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
