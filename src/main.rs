//! The `flexovesicle` command line: parses, calls the library, writes. No physics here.

use clap::{Parser, Subcommand, ValueEnum};
use flexovesicle::axisym::{self, AxisymOptions, AxisymSolution, Branch, ContactMode};
use flexovesicle::io::{report, write_atomic};
use flexovesicle::model::{Confinement, Params};
use flexovesicle::render::profile::{render_profile, ProfileOptions, ProfilePoint};
use flexovesicle::Error;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "flexovesicle",
    version,
    about = "Equilibrium shapes of flexoelectric vesicles in a spherical container.\n\nWith no subcommand: the paper's case (a, v) = (1.2, 0.8) for e = 0, ±1, ±10 by the axisymmetric method."
)]
struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
}

#[derive(Clone, Copy, ValueEnum)]
enum ContactArg {
    /// Find the true non-adhesive contact set.
    Auto,
    /// The paper's single south cap (held even where the wall would pull).
    Cap,
}

#[derive(Clone, Copy, ValueEnum)]
enum BranchArg {
    Prolate,
    Oblate,
    Stomatocyte,
}

#[derive(Subcommand)]
enum Cmd {
    /// Axisymmetric equilibrium by the shape equations (method i).
    Axisym {
        /// Reduced area a = A/4π (container radius 1).
        #[arg(long, default_value_t = 1.2, allow_hyphen_values = true)]
        area: f64,
        /// Reduced volume v = V/(4π/3).
        #[arg(long, default_value_t = 0.8, allow_hyphen_values = true)]
        volume: f64,
        /// Field parameter e = E²R²/(Dκ) (may be negative).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        field: f64,
        /// No container (a, v still relative to the unit sphere).
        #[arg(long)]
        free: bool,
        /// Free-vesicle branch (default: the lowest energy found).
        #[arg(long, value_enum)]
        branch: Option<BranchArg>,
        /// Contact model for confined vesicles.
        #[arg(long, value_enum, default_value = "auto")]
        contact: ContactArg,
        /// Print the JSON object of DESIGN.md §5 on stdout.
        #[arg(long)]
        json: bool,
        /// Write summary.json, profile.csv and profile.png into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Integrator tolerance (relative and absolute, per step).
        #[arg(long, default_value_t = 1e-12)]
        rtol: f64,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode, Error> {
    match cli.cmd {
        None => paper_table(),
        Some(Cmd::Axisym {
            area,
            volume,
            field,
            free,
            branch,
            contact,
            json,
            out,
            rtol,
        }) => {
            if !(rtol > 0.0 && rtol < 1e-3) {
                return Err(Error::InvalidParameter {
                    name: "rtol",
                    value: rtol,
                    allowed: "must be in (0, 1e-3)".into(),
                });
            }
            let conf = if free {
                Confinement::Free
            } else {
                Confinement::Confined
            };
            let p = Params::new(area, Some(volume), field, conf)?;
            let mut opts = AxisymOptions::default();
            opts.newton.ode.rtol = rtol;
            opts.newton.ode.atol = rtol;
            opts.contact = match contact {
                ContactArg::Auto => ContactMode::Auto,
                ContactArg::Cap => ContactMode::Cap,
            };
            opts.branch = branch.map(|b| match b {
                BranchArg::Prolate => Branch::Prolate,
                BranchArg::Oblate => Branch::Oblate,
                BranchArg::Stomatocyte => Branch::Stomatocyte,
            });
            eprintln!(
                "solving a = {area}, v = {volume}, e = {field} ({}) ...",
                if free { "free" } else { "confined" }
            );
            let s = axisym::solve(&p, &opts)?;
            let js = report::axisym_json(&s);
            if let Some(dir) = out {
                write_outputs(&dir, &s, &js)?;
                eprintln!(
                    "wrote {}/summary.json, profile.csv, profile.png",
                    dir.display()
                );
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&js).unwrap());
            } else {
                print_summary(&s);
            }
            Ok(if s.status.is_valid() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
    }
}

fn write_outputs(dir: &Path, s: &AxisymSolution, js: &serde_json::Value) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|e| Error::Io {
        path: dir.display().to_string(),
        source: e,
    })?;
    let png = profile_picture(s);
    let png_path = dir.join("profile.png");
    png.save_png(&png_path).map_err(|e| Error::Io {
        path: png_path.display().to_string(),
        source: e,
    })?;
    write_atomic(&dir.join("profile.csv"), report::profile_csv(s).as_bytes())?;
    write_atomic(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(js).unwrap().as_bytes(),
    )?;
    Ok(())
}

fn profile_picture(s: &AxisymSolution) -> flexovesicle::render::canvas::Canvas {
    let samples: Vec<ProfilePoint> = s
        .eval
        .samples
        .iter()
        .map(|q| ProfilePoint {
            rho: q.rho,
            z: q.z,
            u: q.u,
            contact: q.contact,
        })
        .collect();
    let mut det = Vec::new();
    for c in &s.eval.contacts {
        for t in [c[0], c[1]] {
            if t > 1e-9 && t < std::f64::consts::PI - 1e-9 {
                det.push((t.sin(), -t.cos()));
            }
        }
    }
    let title = format!(
        "a={:.3} v={:.3} e={} E={:.6} {} [{}]",
        s.eval.area,
        s.eval.volume,
        s.params.field,
        s.eval.energy,
        s.topology.name(),
        serde_json::to_value(s.status)
            .unwrap()
            .as_str()
            .unwrap_or("")
    );
    render_profile(&ProfileOptions {
        samples,
        detachments: det,
        title,
        container: s.params.confinement == Confinement::Confined,
        ..Default::default()
    })
}

fn print_summary(s: &AxisymSolution) {
    let st = serde_json::to_value(s.status).unwrap();
    println!(
        "method     axisym ({})",
        if s.params.confinement == Confinement::Free {
            "free"
        } else {
            "confined"
        }
    );
    println!(
        "status     {}{}",
        st.as_str().unwrap_or(""),
        if s.reason.is_empty() {
            String::new()
        } else {
            format!(" ({})", s.reason)
        }
    );
    println!(
        "a, v, e    {:.12} {:.12} {}",
        s.eval.area, s.eval.volume, s.params.field
    );
    println!(
        "energy     {:.12}  (bending {:.12}, flexo {:.12}; E/8π = {:.8})",
        s.eval.energy,
        s.eval.bending,
        s.eval.flexo,
        s.eval.energy / (8.0 * std::f64::consts::PI)
    );
    println!("sigma, P   {:.10} {:.10}", s.sigma, s.pressure);
    println!(
        "contacts   {} {:?}",
        s.topology.name(),
        s.eval
            .contacts
            .iter()
            .map(|c| [c[0].to_degrees(), c[1].to_degrees()])
            .collect::<Vec<_>>()
    );
    println!(
        "reactions  pressure min {:?}, line force min {:?}, total wall force {:.2e}",
        s.eval.contact_pressure_min, s.eval.line_force_min, s.eval.wall_force_total
    );
    println!(
        "residual   {:.2e} (max |H| on free segments {:.2e})",
        s.residual, s.eval.hamiltonian_max
    );
    if s.candidates.len() > 1 {
        println!("stationary states found:");
        for c in &s.candidates {
            let st = serde_json::to_value(c.status).unwrap();
            println!(
                "  {:<18} E = {:>14.8}  {} {}",
                c.topology,
                c.energy,
                st.as_str().unwrap_or(""),
                c.reason
            );
        }
    }
}

fn paper_table() -> Result<ExitCode, Error> {
    println!("(a, v) = (1.2, 0.8), axisymmetric non-adhesive equilibria (angles in degrees from the south pole)");
    println!(
        "{:>6} {:>16} {:>12} {:>12} {:>14} {:>24} {:>10}",
        "e", "energy", "sigma", "P", "contacts", "angles", "status"
    );
    let mut all_ok = true;
    for e in [0.0, 1.0, -1.0, 10.0, -10.0] {
        let p = Params::new(1.2, Some(0.8), e, Confinement::Confined)?;
        let s = axisym::solve(&p, &AxisymOptions::default())?;
        let st = serde_json::to_value(s.status).unwrap();
        all_ok &= s.status.is_valid();
        let ang: Vec<String> = s
            .eval
            .contacts
            .iter()
            .map(|c| format!("{:.2}-{:.2}", c[0].to_degrees(), c[1].to_degrees()))
            .collect();
        println!(
            "{:>6} {:>16.10} {:>12.6} {:>12.6} {:>14} {:>24} {:>10}",
            e,
            s.eval.energy,
            s.sigma,
            s.pressure,
            s.topology.name(),
            ang.join(","),
            st.as_str().unwrap_or("")
        );
    }
    Ok(if all_ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
