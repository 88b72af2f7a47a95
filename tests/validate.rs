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
        "fe_vs_axisym_confined.png",
        "fe_shape_e0.png",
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
    let env = section(&md, "Envelope identities");
    let rows: Vec<&str> = env.lines().filter(|l| l.starts_with("| 0 |")).collect();
    assert_eq!(rows.len(), 1, "{env}");
    for line in rows {
        for cell in line.split('|').skip(3).take(3) {
            let r: f64 = cell.trim().parse().unwrap();
            assert!(r < 1e-6, "{line}");
        }
    }
    // confined FE against method (i) (level 2, e = 0): converged, energy within 10 %
    let fe = table(&md, "| e | level | vertices | E (FE) |");
    assert_eq!(fe.len(), 1, "{md}");
    assert_eq!(fe[0][8], "Converged", "{:?}", fe[0]);
    let d: f64 = fe[0][6].parse().unwrap();
    assert!(d > 0.0 && d < 0.1, "{:?}", fe[0]);
    // its wall forces: no adhesion, no penetration, some contact, and the total wall force
    // balanced up to the volume quadrature's net pressure force
    let wf = table(&md, "| e | level | contact vertices | Σ λ_k |");
    assert_eq!(wf.len(), 1, "{md}");
    let nc: usize = wf[0][2].parse().unwrap();
    let total: f64 = wf[0][4].parse().unwrap();
    let unexplained: f64 = wf[0][5].parse().unwrap();
    let pmin: f64 = wf[0][6].parse().unwrap();
    let pen: f64 = wf[0][9].parse().unwrap();
    assert!(nc > 0 && pmin >= 0.0 && pen < 1e-9, "{:?}", wf[0]);
    assert!(total < 1e-6 && unexplained < 1e-9, "{:?}", wf[0]);
    std::fs::remove_dir_all(&dir).ok();
}

/// The body of the report section whose heading contains `title`.
fn section<'a>(md: &'a str, title: &str) -> &'a str {
    let start = md
        .match_indices("\n## ")
        .map(|(i, _)| i + 1)
        .find(|&i| md[i..].lines().next().unwrap().contains(title))
        .unwrap_or_else(|| panic!("no section {title}"));
    let rest = &md[start + 3..];
    &md[start..start + 3 + rest.find("\n## ").unwrap_or(rest.len())]
}

/// The rows (trimmed cells, without the outer empty ones) of the table whose header line
/// starts with `header`.
fn table(md: &str, header: &str) -> Vec<Vec<String>> {
    md.lines()
        .skip_while(|l| !l.starts_with(header))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let c: Vec<&str> = l.split('|').collect();
            c[1..c.len() - 1]
                .iter()
                .map(|x| x.trim().to_string())
                .collect()
        })
        .collect()
}
