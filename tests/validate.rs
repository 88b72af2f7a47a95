//! `flexovesicle validate --quick` (the subset of the validation report that the test suite
//! runs): the report is written, with its pictures, and its numbers pass their checks.

use flexovesicle::validate::{run, ValidateOptions};

#[test]
fn quick_validation_report_is_written_and_sound() {
    let dir = std::env::temp_dir().join(format!("fv-validate-{}", std::process::id()));
    let md = run(&ValidateOptions { quick: true }, &dir, |_| {}).unwrap();
    let on_disk = std::fs::read_to_string(dir.join("REPORT.md")).unwrap();
    assert_eq!(md, on_disk);
    for pic in [
        "tolerance.png",
        "free_branches.png",
        "energy_vs_field.png",
        "contact_angles.png",
        "profiles_overlay.png",
        "profile_e0.png",
    ] {
        let meta = std::fs::metadata(dir.join(pic)).unwrap();
        assert!(meta.len() > 1000, "{pic}");
        assert!(md.contains(pic), "{pic} not referenced");
    }
    assert!(!dir.join("REPORT.md.tmp").exists());
    // SBL comparison rows: every difference within 1 %
    for line in md
        .lines()
        .filter(|l| l.contains("| Prolate |") || l.contains("| Oblate |"))
    {
        let pct: f64 = line
            .split('|')
            .nth(5)
            .unwrap()
            .trim()
            .trim_end_matches('%')
            .trim()
            .parse()
            .unwrap();
        assert!(pct.abs() < 1.0, "{line}");
    }
    // envelope identities: residuals below 1e-6
    let env = md
        .split("## 2.")
        .nth(1)
        .unwrap()
        .split("## 3.")
        .next()
        .unwrap();
    for line in env.lines().filter(|l| l.starts_with("| 0 |")) {
        for cell in line.split('|').skip(3).take(3) {
            let r: f64 = cell.trim().parse().unwrap();
            assert!(r < 1e-6, "{line}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
