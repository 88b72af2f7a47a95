//! `flexovesicle-validate`: runs the validation studies ([`studies`]) and writes
//! `REPORT.md` with its PNG plots (default into `validation/`), the studies that show how
//! far the numbers can be trusted. Every number is computed by the run.
//!
//! ```text
//! cargo run --release --bin flexovesicle-validate [-- --quick] [-- --out DIR]
//! ```
//!
//! The report's I/O lives here, beside the library: the studies return their Markdown,
//! pictures and checked numbers; this file writes them, stamps the date and the git
//! commit, and reads the last criterion medians.

mod axisym_self_contact;
#[path = "../../cli_error.rs"]
mod cli_error;
mod scaling;
mod self_contact;
mod strong_field;
mod studies;
mod symmetry;

use clap::Parser;
use flexovesicle::error::{Error, Result};
use flexovesicle::io::write_atomic;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use studies::Section;

#[derive(Parser)]
#[command(
    name = "flexovesicle-validate",
    version,
    about = "Run the validation studies of flexovesicle and write REPORT.md with plots."
)]
struct Cli {
    /// The quick subset (its numbers are also checked by `cargo test`).
    #[arg(long)]
    quick: bool,
    /// Output directory.
    #[arg(long, default_value = "validation")]
    out: PathBuf,
    /// Run one study only and write it as `<out>/<name>.md` with its pictures (REPORT.md is
    /// left as it is). Names: `near-sphere`, `confined-levels` (method (ii) confined at levels
    /// 4–6, about an hour), `symmetry` (point groups, a saddle and its descent,
    /// reorientation, `--init grow`; about two minutes).
    #[arg(long, value_name = "NAME")]
    section: Option<String>,
}

/// Refuses, before any study runs, an output directory that cannot be one (the path, or
/// its nearest existing ancestor, is not a directory).
fn check_out_dir(dir: &Path) -> Result<()> {
    match dir.ancestors().find(|d| d.exists()) {
        Some(d) if !d.is_dir() => Err(Error::Infeasible(format!(
            "--out {}: {} exists and is not a directory",
            dir.display(),
            d.display()
        ))),
        _ => Ok(()),
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return cli_error::exit_for(&e),
    };
    if let Err(e) = check_out_dir(&cli.out) {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let t0 = Instant::now();
    if let Some(name) = &cli.section {
        return match write_section(name, cli.quick, &cli.out) {
            Ok(path) => {
                eprintln!("wrote {}", path.display());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        };
    }
    let written = studies::studies(cli.quick, |what| eprintln!("[validate] {what} ..."))
        .and_then(|report| Ok(write_report(&report.sections, cli.quick, &cli.out, t0)?));
    match written {
        Ok(_) => {
            eprintln!("wrote {}/REPORT.md", cli.out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// Runs the one study `name` (see `--section`) and writes `<dir>/<name>.md` and its
/// pictures; returns the Markdown's path.
fn write_section(name: &str, quick: bool, dir: &Path) -> std::result::Result<PathBuf, String> {
    let mut data = studies::ReportData::default();
    let section = match name {
        "near-sphere" => studies::study_near_sphere(quick, &mut data),
        "confined-levels" => {
            scaling::study_confined_levels(quick, |what| eprintln!("[validate] {what} ..."))
        }
        "symmetry" => symmetry::study_symmetry(quick, |what| eprintln!("[validate] {what} ...")),
        "self-contact" => {
            self_contact::study_self_contact(quick, |what| eprintln!("[validate] {what} ..."))
        }
        "strong-field" => {
            strong_field::study_strong_field(quick, |what| eprintln!("[validate] {what} ..."))
        }
        "axisym-self-contact" => axisym_self_contact::study_axisym_self_contact(|what| {
            eprintln!("[validate] {what} ...")
        }),
        other => {
            return Err(format!(
                "--section {other}: unknown study (allowed: {})",
                STUDIES.map(|(n, _)| n).join(", ")
            ))
        }
    }
    .map_err(|e| e.to_string())?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for (file, canvas) in &section.images {
        let path = dir.join(file);
        canvas
            .save_png(&path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let md = format!(
        "## {}\n\nReproduce: `cargo run --release --bin flexovesicle-validate -- --section {name}{}`\n\n{}",
        section.title,
        if quick { " --quick" } else { "" },
        section.body
    );
    let path = dir.join(format!("{}.md", name.replace('-', "_")));
    write_atomic(&path, md.as_bytes()).map_err(|e| e.to_string())?;
    Ok(path)
}

/// The command that generates the report (quick or full).
fn command(quick: bool) -> &'static str {
    if quick {
        "cargo run --release --bin flexovesicle-validate -- --quick"
    } else {
        "cargo run --release --bin flexovesicle-validate"
    }
}

/// Writes `REPORT.md` and the pictures of `sections` into `dir` (each file written
/// atomically; the report last, so that it never refers to missing pictures) and returns
/// the report. `started`: when the run began (for the total wall time).
fn write_report(sections: &[Section], quick: bool, dir: &Path, started: Instant) -> Result<String> {
    std::fs::create_dir_all(dir).map_err(|e| Error::Io {
        path: dir.display().to_string(),
        source: e,
    })?;
    let cmd = command(quick);
    let mut md = String::new();
    let _ = writeln!(md, "# flexovesicle validation report\n\nGenerated {} at commit {} by `{cmd}` (every number below is computed by that run; reproduce with the same command). Energies in units of κ, lengths in container radii; conventions of docs/conventions.md §1.\n", utc_now(), git_commit());
    let mut timing = String::from("| study | wall time (s) |\n|---|---|\n");
    for (i, s) in sections.iter().enumerate() {
        let _ = writeln!(
            md,
            "## {}. {}\n\nReproduce: `{cmd}`\n\n{}",
            i + 1,
            s.title,
            s.body
        );
        for (name, canvas) in &s.images {
            let path = dir.join(name);
            canvas.save_png(&path).map_err(|e| Error::Io {
                path: path.display().to_string(),
                source: e,
            })?;
            if !s.body.contains(name.as_str()) {
                let _ = writeln!(md, "\n![{name}]({name})\n");
            }
        }
        let _ = writeln!(timing, "| {} | {:.2} |", s.title, s.seconds);
    }
    let _ = writeln!(md, "{}", separate_studies(sections.len() + 1, dir));
    let _ = writeln!(md, "## {}. Timing\n\nWall time of each study in this run (2-core machine, shared):\n\n{timing}\nTotal: {:.1} s.\n\nCriterion medians from the last `cargo bench` on this machine (`cargo bench`; noisy, shared machines — compare ratios within one run):\n\n{}", sections.len() + 2, started.elapsed().as_secs_f64(), criterion_medians(Path::new(".")));
    write_atomic(&dir.join("REPORT.md"), md.as_bytes())?;
    Ok(md)
}

/// The studies `--section` runs: name and what it computes.
const STUDIES: [(&str, &str); 6] = [
    (
        "near-sphere",
        "the near-sphere and the small-e expansion, both methods",
    ),
    (
        "confined-levels",
        "method (ii) confined at (1.2, 0.8, e = 0, ±1), levels 4–6, with Richardson \
         against method (i) (about an hour)",
    ),
    (
        "symmetry",
        "point groups, a saddle and its descent, reorientation, `--init grow`",
    ),
    (
        "self-contact",
        "the gap as a constraint: a pressed disc and the confined \
         invagination at (1.3, 0.7, e = 10), gaps, pressures, time",
    ),
    (
        "axisym-self-contact",
        "self-contact in method (i): the shell ring at (1.5, 0.7, 0), its gap, its branch \
         in a through the neck's and rings' events (a minute)",
    ),
    (
        "strong-field",
        "the paper's Fig. 4 shapes at e = 100 grown with self-contact, level 3 \
         (about 6 minutes)",
    ),
];

/// The studies run one at a time by `--section` (too long, or too separate, for the whole
/// report), as section `number` of REPORT.md: each with its command and a link to its file
/// in `dir` when that has been written.
fn separate_studies(number: usize, dir: &Path) -> String {
    let mut s = format!(
        "## {number}. Separate studies\n\nRun one at a time, each written to its own file \
         beside this report:\n\n"
    );
    for (name, what) in STUDIES {
        let file = format!("{}.md", name.replace('-', "_"));
        let link = if dir.join(&file).is_file() {
            format!("[{file}]({file})")
        } else {
            format!("{file} (not written yet)")
        };
        let _ = writeln!(
            s,
            "- {what}: {link}; `cargo run --release --bin flexovesicle-validate -- --section {name}`"
        );
    }
    s
}

fn criterion_medians(root: &Path) -> String {
    fn walk(dir: &Path, rel: &str, rows: &mut Vec<String>) {
        let est = dir.join("new/estimates.json");
        if let Ok(txt) = std::fs::read_to_string(&est) {
            if let Ok(v) = serde_json::from_str::<serde_json::Value>(&txt) {
                if let Some(m) = v["median"]["point_estimate"].as_f64() {
                    rows.push(format!("| {rel} | {:.4} ms |", m / 1e6));
                }
            }
            return;
        }
        if let Ok(entries) = std::fs::read_dir(dir) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().to_string();
                if e.path().is_dir() && name != "report" {
                    let r = if rel.is_empty() {
                        name
                    } else {
                        format!("{rel}/{name}")
                    };
                    walk(&e.path(), &r, rows);
                }
            }
        }
    }
    let dir = root.join("target/criterion");
    if !dir.is_dir() {
        return "No criterion results found (run `cargo bench`).\n".into();
    }
    let mut rows = Vec::new();
    walk(&dir, "", &mut rows);
    rows.sort();
    let mut out = String::from("| benchmark | median |\n|---|---|\n");
    for r in rows {
        out.push_str(&r);
        out.push('\n');
    }
    out
}

/// UTC date and time from the system clock (no time-zone database needed).
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let days = secs.div_euclid(86400);
    let rem = secs.rem_euclid(86400);
    // civil from days (Howard Hinnant's algorithm)
    let z = days + 719468;
    let era = z.div_euclid(146097);
    let doe = z - era * 146097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02} UTC",
        rem / 3600,
        (rem % 3600) / 60
    )
}

fn git_commit() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

#[cfg(test)]
mod tests {
    //! The quick subset of the report (what `--quick` writes): its checked numbers pass
    //! their checks, and the report is written with its pictures.

    use super::*;
    use flexovesicle::model::Status;
    use std::sync::OnceLock;
    use studies::Report;

    /// The quick studies, run once for all tests.
    fn quick() -> &'static Report {
        static REPORT: OnceLock<Report> = OnceLock::new();
        REPORT.get_or_init(|| studies::studies(true, |_| {}).unwrap())
    }

    #[test]
    fn quick_report_is_written_with_its_pictures() {
        let dir = std::env::temp_dir().join(format!("fv-validate-{}", std::process::id()));
        let md = write_report(&quick().sections, true, &dir, Instant::now()).unwrap();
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
        std::fs::remove_dir_all(&dir).ok();
    }

    /// The near-sphere limit: method (i)'s energies within O(δ²) of second-order theory and
    /// the field splitting of ∂E*/∂e within O(δ^{3/2}), both errors falling with δ.
    #[test]
    fn near_sphere_limit_matches_second_order_theory() {
        let rows = &quick().data.near_sphere;
        assert_eq!(rows.len(), 2);
        for r in rows {
            for e in r.energy_error {
                assert!(e.abs() < 40.0 * r.delta * r.delta, "{r:?}");
            }
            assert!(
                (r.split - r.split_theory).abs() < 20.0 * r.delta.powf(1.5),
                "{r:?}"
            );
            assert!(
                (r.split_finite - r.split).abs() < 1e-3 * r.split.abs(),
                "{r:?}"
            );
        }
        let (oe, os) = quick().data.near_sphere_orders.unwrap();
        assert!(oe > 1.7 && os > 1.2, "orders {oe} {os}");
        // the confined one-dimple state: its energy error of order δ
        let oc = quick().data.confined_near_sphere_order.unwrap();
        assert!(oc > 0.9 && oc < 1.1, "confined order {oc}");
    }

    /// Free-vesicle energies within 1 % of those read off SBL 1991 (read to about 1 %).
    #[test]
    fn free_branches_agree_with_sbl_1991() {
        let rows = &quick().data.sbl;
        assert_eq!(rows.len(), 4);
        for r in rows {
            assert!(r.difference_percent.abs() < 1.0, "{r:?}");
        }
    }

    /// Method (i)'s envelope identities at e = 0: relative residuals below 1e-6.
    #[test]
    fn envelope_identities_hold() {
        let rows = &quick().data.envelope;
        assert_eq!(rows.len(), 1, "{rows:?}");
        assert_eq!(rows[0].e, 0.0);
        for r in rows {
            assert!(r.residuals.iter().all(|&x| x < 1e-6), "{r:?}");
        }
        assert!(quick().data.fe_envelope.is_empty());
    }

    /// Confined method (ii) against method (i) (level 2, e = 0): converged, energy within
    /// 10 % (and above: not exactly equal).
    #[test]
    fn confined_fe_energy_is_near_method_i() {
        let rows = &quick().data.fe_confined;
        assert_eq!(rows.len(), 1, "{rows:?}");
        let r = &rows[0];
        assert_eq!((r.e, r.level), (0.0, 2));
        assert_eq!(r.status, Status::Converged, "{r:?}");
        assert!(
            r.relative_difference > 0.0 && r.relative_difference < 0.1,
            "{r:?}"
        );
    }

    /// Its wall forces: no adhesion, no penetration, some contact, and the total wall force
    /// balanced up to the volume quadrature's net pressure force.
    #[test]
    fn confined_fe_wall_forces_balance() {
        let rows = &quick().data.fe_wall_forces;
        assert_eq!(rows.len(), 1, "{rows:?}");
        let r = &rows[0];
        let k = r.contact.as_ref().expect("a contact report");
        assert!(
            k.contact_vertices > 0 && k.min_pressure >= 0.0 && r.penetration < 1e-9,
            "{r:?}"
        );
        let total = k.total_force.expect("a wall force");
        let unexplained = k.unexplained_force.expect("a wall force");
        assert!(total < 1e-6 && unexplained < 1e-9, "{r:?}");
    }
}
