//! The command line's files: checkpoints refused on resume (exit 2, one line, nothing
//! written), the relaxed control mesh of `relax --out` scored by `energy --mesh` and
//! restarting `relax --init`, and `energy`'s validity report.

use std::path::PathBuf;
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
