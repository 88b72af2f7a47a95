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

#[derive(Clone, Copy, ValueEnum)]
enum SweepParam {
    /// The field e.
    Field,
    /// The reduced area a.
    Area,
    /// The reduced volume v.
    Volume,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MethodArg {
    /// Augmented Lagrangian with Newton steps on the exact Hessian (ours).
    Newton,
    /// The paper's damped Newtonian dynamics with fixed penalties (a baseline; stops at
    /// --time-cap).
    Damped,
}

#[derive(Clone, ValueEnum)]
enum InitArg {
    /// A sphere of the requested area.
    Sphere,
    /// The axisymmetric solution of method (i), revolved into a mesh.
    Axisym,
}

#[derive(Subcommand)]
enum Cmd {
    /// 3D equilibrium by finite elements on Loop subdivision surfaces (method ii).
    Relax {
        /// Reduced area a = A/4π.
        #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
        area: f64,
        /// Reduced volume v = V/(4π/3); omit (with --free) to leave the volume free.
        #[arg(long, allow_hyphen_values = true)]
        volume: Option<f64>,
        /// Field parameter e.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        field: f64,
        /// Field direction x,y,z (normalised).
        #[arg(long, value_delimiter = ',', num_args = 3, allow_hyphen_values = true, default_values_t = [0.0, 0.0, 1.0])]
        field_dir: Vec<f64>,
        /// Mesh level (icosphere connectivity: 10·4^L + 2 vertices), 1..6.
        #[arg(long, default_value_t = 3)]
        level: usize,
        /// Starting shape: sphere, axisym (revolved method-(i) solution), or a mesh file.
        #[arg(long)]
        init: Option<String>,
        /// No container.
        #[arg(long)]
        free: bool,
        /// Print the JSON object of DESIGN.md §5 on stdout.
        #[arg(long)]
        json: bool,
        /// Write summary.json, shape.vtu and shape.png into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write the solver state to this file every --checkpoint-every Newton steps
        /// (atomically; default DIR/checkpoint.json with --out).
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// Newton steps between checkpoints.
        #[arg(long, default_value_t = 10)]
        checkpoint_every: usize,
        /// L-BFGS warm-up iterations before Newton (free vesicles; default 20 from a
        /// sphere, 0 from a revolved method-(i) shape or a file).
        #[arg(long)]
        lbfgs: Option<u64>,
        /// Scaled optimality residual to reach (‖∇E + σ∇A + P∇V + wall‖_{M⁻¹} A / E_ref;
        /// method newton).
        #[arg(long, default_value_t = 1e-8)]
        tolerance: f64,
        /// Continue from a checkpoint written by --checkpoint (same parameters and level);
        /// the result is the one the uninterrupted run gives.
        #[arg(long)]
        resume: Option<PathBuf>,
        /// Solver: newton (augmented Lagrangian + Newton) or damped (the paper's damped
        /// dynamics with fixed penalties, as a baseline).
        #[arg(long, value_enum, default_value = "newton")]
        method: MethodArg,
        /// Wall-clock cap in seconds for --method damped (set-up included; default 60).
        #[arg(long, allow_hyphen_values = true)]
        time_cap: Option<f64>,
    },
    /// Continuation of the axisymmetric equilibrium in one parameter (method i), with
    /// contact-topology switches on events; a table (or CSV) of the path.
    Sweep {
        /// Which parameter to vary.
        #[arg(long, value_enum)]
        param: SweepParam,
        /// Start value.
        #[arg(long, allow_hyphen_values = true)]
        from: f64,
        /// End value.
        #[arg(long, allow_hyphen_values = true)]
        to: f64,
        /// Reduced area (fixed unless swept).
        #[arg(long, default_value_t = 1.2, allow_hyphen_values = true)]
        area: f64,
        /// Reduced volume (fixed unless swept).
        #[arg(long, default_value_t = 0.8, allow_hyphen_values = true)]
        volume: f64,
        /// Field (fixed unless swept).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        field: f64,
        /// No container.
        #[arg(long)]
        free: bool,
        /// Write the path as CSV to this file (atomically).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Pass through N equal steps from --from to --to, each grid value a point of the
        /// path (default: adaptive steps, only the event points and the end are certain).
        #[arg(long)]
        steps: Option<usize>,
    },
    /// Score the limit surface of a control mesh as it is (no solving).
    Energy {
        /// Control mesh file (.off, .obj, .ply).
        #[arg(long, conflicts_with = "level", required_unless_present = "level")]
        mesh: Option<PathBuf>,
        /// Icosphere level 0..6 as the control mesh (vertices on the unit sphere).
        #[arg(long)]
        level: Option<usize>,
        /// Field parameter e.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        field: f64,
        /// Field direction x,y,z (normalised).
        #[arg(long, value_delimiter = ',', num_args = 3, allow_hyphen_values = true, default_values_t = [0.0, 0.0, 1.0])]
        field_dir: Vec<f64>,
        /// Print the JSON object (DESIGN.md §5) on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Run the validation studies and write REPORT.md with plots.
    Validate {
        /// The quick subset (also run by `cargo test`).
        #[arg(long)]
        quick: bool,
        /// Output directory.
        #[arg(long, default_value = "validation")]
        out: PathBuf,
    },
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
        Some(Cmd::Relax {
            area,
            volume,
            field,
            field_dir,
            level,
            init,
            free,
            json,
            out,
            checkpoint,
            checkpoint_every,
            resume,
            lbfgs,
            tolerance,
            method,
            time_cap,
        }) => run_relax(
            area,
            volume,
            field,
            [field_dir[0], field_dir[1], field_dir[2]],
            level,
            init,
            free,
            json,
            out,
            (checkpoint, checkpoint_every, resume, lbfgs, tolerance),
            method,
            time_cap,
        ),
        Some(Cmd::Sweep {
            param,
            from,
            to,
            area,
            volume,
            field,
            free,
            csv,
            steps,
        }) => {
            if steps == Some(0) {
                return Err(flexovesicle::error::Error::InvalidParameter {
                    name: "--steps",
                    value: 0.0,
                    allowed: "the number of steps must be at least 1".into(),
                });
            }
            let (mut a, mut v, mut e) = (area, volume, field);
            let cp = match param {
                SweepParam::Field => {
                    e = from;
                    axisym::continuation::Param::Field
                }
                SweepParam::Area => {
                    a = from;
                    axisym::continuation::Param::Area
                }
                SweepParam::Volume => {
                    v = from;
                    axisym::continuation::Param::Volume
                }
            };
            let conf = if free {
                Confinement::Free
            } else {
                Confinement::Confined
            };
            // validate both ends before any work
            let end = match param {
                SweepParam::Field => Params::new(a, Some(v), to, conf),
                SweepParam::Area => Params::new(to, Some(v), e, conf),
                SweepParam::Volume => Params::new(a, Some(to), e, conf),
            };
            end?;
            let p = Params::new(a, Some(v), e, conf)?;
            eprintln!("solving the start point ...");
            let s = axisym::solve(&p, &AxisymOptions::default())?;
            if !s.status.is_valid() {
                eprintln!(
                    "error: no valid equilibrium at the start point: {}",
                    s.reason
                );
                return Ok(ExitCode::from(1));
            }
            eprintln!("continuing ...");
            let c = match steps {
                Some(n) => {
                    let grid: Vec<f64> = (1..=n)
                        .map(|i| from + (to - from) * i as f64 / n as f64)
                        .collect();
                    axisym::continuation::sweep(&s, cp, &grid, &AxisymOptions::default())
                }
                None => axisym::continuation::continue_to(&s, cp, to, &AxisymOptions::default()),
            };
            let mut text = String::from("value,energy,sigma,pressure,flexo_integral,topology,contacts_deg,contact_pressure_min,line_force_min\n");
            for q in &c.path {
                let ang: Vec<String> = q
                    .contacts
                    .iter()
                    .map(|x| format!("{:.6}-{:.6}", x[0].to_degrees(), x[1].to_degrees()))
                    .collect();
                let opt = |x: Option<f64>| x.map_or(String::new(), |y| format!("{y:.10e}"));
                text.push_str(&format!(
                    "{:.10e},{:.12e},{:.10e},{:.10e},{:.10e},{},{},{},{}\n",
                    q.value,
                    q.energy,
                    q.sigma,
                    q.pressure,
                    q.flexo_integral,
                    q.topology,
                    ang.join(" "),
                    opt(q.contact_pressure_min),
                    opt(q.line_force_min)
                ));
            }
            for ev in &c.events {
                eprintln!("event: {ev}");
            }
            match csv {
                Some(path) => {
                    write_atomic(&path, text.as_bytes())?;
                    eprintln!("wrote {} ({} points)", path.display(), c.path.len());
                }
                None => print!("{text}"),
            }
            Ok(if c.reached {
                ExitCode::SUCCESS
            } else {
                eprintln!(
                    "the path stopped before the end value ({})",
                    c.solution.reason
                );
                ExitCode::from(1)
            })
        }
        Some(Cmd::Energy {
            mesh,
            level,
            field,
            field_dir,
            json,
        }) => {
            // validates e and the direction (a, v are irrelevant here)
            let fd = [field_dir[0], field_dir[1], field_dir[2]];
            Params::with_direction(1.0, None, field, fd, Confinement::Free)?;
            let (m, pos) = match (mesh, level) {
                (Some(path), _) => flexovesicle::meshio::load_mesh(&path)?,
                (None, Some(l)) => {
                    if l > 6 {
                        return Err(Error::InvalidParameter {
                            name: "level",
                            value: l as f64,
                            allowed: "icosphere levels are 0..6".into(),
                        });
                    }
                    flexovesicle::surface::icosphere::icosphere(l)?
                }
                (None, None) => unreachable!("clap requires --mesh or --level"),
            };
            let r = flexovesicle::terms::score::score_mesh(&m, &pos, field, fd)?;
            for w in &r.warnings {
                eprintln!("warning: {w}");
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&r).unwrap());
            } else {
                println!("vertices   {}  faces {}", pos.len(), m.n_faces());
                println!("area       {:.12} (A = {:.12})", r.area, r.area_abs);
                println!("volume     {:.12} (V = {:.12})", r.volume, r.volume_abs);
                println!("bending    {:.12}", r.bending);
                println!("flexo      {:.12}", r.flexo);
                println!("energy     {:.12}", r.energy);
                println!(
                    "∫K dA      {:.12}  (4π = {:.12})",
                    r.gaussian_curvature_integral,
                    4.0 * std::f64::consts::PI
                );
                println!("max |x|    {:.12}", r.max_radius);
            }
            Ok(ExitCode::SUCCESS)
        }
        Some(Cmd::Validate { quick, out }) => {
            let opts = flexovesicle::validate::ValidateOptions { quick };
            flexovesicle::validate::run(&opts, &out, |what| eprintln!("[validate] {what} ..."))?;
            eprintln!("wrote {}/REPORT.md", out.display());
            Ok(ExitCode::SUCCESS)
        }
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
            let s = match axisym::solve(&p, &opts) {
                Ok(s) => s,
                Err(Error::NotFound(why)) => {
                    // a solver outcome, not bad input: report it in the JSON contract
                    let js = serde_json::json!({
                        "method": "axisym", "area": area, "volume": volume, "field": field,
                        "converged": false, "status": "not_found", "reason": why,
                    });
                    if json {
                        println!("{}", serde_json::to_string_pretty(&js).unwrap());
                    }
                    eprintln!("no equilibrium found: {why}");
                    return Ok(ExitCode::from(1));
                }
                Err(e) => return Err(e),
            };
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

#[allow(clippy::too_many_arguments)]
fn run_relax(
    area: f64,
    volume: Option<f64>,
    field: f64,
    fd: [f64; 3],
    level: usize,
    init: Option<String>,
    free: bool,
    json: bool,
    out: Option<PathBuf>,
    (checkpoint, checkpoint_every, resume, lbfgs, tolerance): (
        Option<PathBuf>,
        usize,
        Option<PathBuf>,
        Option<u64>,
        f64,
    ),
    method: MethodArg,
    time_cap: Option<f64>,
) -> Result<ExitCode, Error> {
    use flexovesicle::solve::{self, RelaxOptions, RelaxState};
    if method == MethodArg::Newton && time_cap.is_some() {
        return Err(Error::Infeasible(
            "--time-cap applies to --method damped only".into(),
        ));
    }
    let mut damped_opts = solve::DampedOptions::default();
    if let Some(t) = time_cap {
        damped_opts.time_cap = t;
    }
    let conf = if free {
        Confinement::Free
    } else {
        Confinement::Confined
    };
    let p = Params::with_direction(area, volume, field, fd, conf)?;
    if !(1..=6).contains(&level) {
        return Err(Error::InvalidParameter {
            name: "level",
            value: level as f64,
            allowed: "mesh levels are 1..6".into(),
        });
    }
    let init = init.unwrap_or_else(|| {
        if volume.is_some() {
            "axisym".into()
        } else {
            "sphere".into()
        }
    });
    let state: Option<RelaxState> = match &resume {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
                path: path.display().to_string(),
                source: e,
            })?;
            Some(serde_json::from_str(&text).map_err(|e| Error::Parse {
                path: path.display().to_string(),
                line: e.line(),
                msg: format!("not a relax checkpoint: {e}"),
            })?)
        }
        None => None,
    };
    // field values to pass through before the target (a continuation in e of method (ii)),
    // when the revolved start at the target field is not resolved by the mesh
    let mut ramp: Vec<f64> = Vec::new();
    let (mesh, x0) = match init.as_str() {
        // Resuming: the mesh of the level; the positions come from the checkpoint.
        _ if state.is_some() => {
            let (mesh, x) = flexovesicle::surface::refined_sphere(level)?;
            (mesh, x)
        }
        "sphere" if free => solve::start::sphere(level, area)?,
        // In the container: the sphere of area a pushed inside (radius 0.98); the
        // augmented Lagrangian then brings area and volume to their targets.
        "sphere" => solve::start::sphere(level, 4.0 * std::f64::consts::PI * 0.98f64.powi(2))?,
        "axisym" => {
            let v =
                volume.ok_or_else(|| Error::Infeasible("--init axisym needs --volume".into()))?;
            let pa = Params::new(area, Some(v), field, conf)?;
            eprintln!(
                "starting shape: method (i) {} vesicle at a = {area}, v = {v}, e = {field} ...",
                if free { "free" } else { "confined" }
            );
            let s = axisym::solve(&pa, &AxisymOptions::default())?;
            if !s.status.is_valid() {
                return Err(Error::Infeasible(format!(
                    "method (i) found no valid start shape: {}",
                    s.reason
                )));
            }
            // A feature narrower than the mesh (at (1.2, 0.8, e = −10) a neck of radius
            // 0.004) makes the revolved start far too bent, and Newton's method from there
            // far too slow: start instead from e = ±1 and continue method (ii) in e.
            let pz = Params::new(area, Some(v), field, conf)?;
            let st = solve::start::axisym_start(level, &pz, &s)?;
            if !st.ramp.is_empty() {
                eprintln!(
                    "the revolved start has {:.1}x method (i)'s bending energy (a feature \
                     narrower than the mesh): starting from e = {} and continuing in e \
                     through {:?}",
                    st.bending_ratio,
                    st.ramp[0],
                    &st.ramp[1..]
                );
            }
            ramp = st.ramp;
            let (mesh, x) = (st.mesh, st.x);
            // The profile runs along z; the field direction may differ.
            (mesh, solve::start::rotate_z_to(&x, p.field_dir))
        }
        path => flexovesicle::meshio::load_mesh(path)?,
    };
    if method == MethodArg::Damped {
        return run_damped(&mesh, &x0, &p, &damped_opts, json, out);
    }
    eprintln!("relaxing {} vertices ...", x0.len());
    let mut last_print = std::time::Instant::now();
    let mut obs = |pr: &solve::Progress| {
        if last_print.elapsed().as_secs_f64() > 0.5 {
            eprintln!(
                "  iter {:>4}  E = {:.10}  residual {:.2e}  |ΔA|/A {:.1e}  |ΔV|/V {:.1e}  contacts {}{}",
                pr.iteration,
                pr.energy,
                pr.residual,
                pr.area_error,
                pr.volume_error,
                pr.contacts,
                if pr.polishing { " (active set fixed)" } else { "" }
            );
            last_print = std::time::Instant::now();
        }
    };
    let mut relaxer = solve::Relaxer::new(&mesh)?;
    let ckpt_path = checkpoint.or_else(|| out.as_ref().map(|d| d.join("checkpoint.json")));
    if let Some(path) = &ckpt_path {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::Io {
                path: dir.display().to_string(),
                source: e,
            })?;
        }
    }
    let mut ckpt_error: Option<Error> = None;
    let mut save = |st: &RelaxState| {
        if let (Some(path), None) = (&ckpt_path, &ckpt_error) {
            let text = serde_json::to_string(st).expect("a state serialises");
            if let Err(e) = write_atomic(path, text.as_bytes()) {
                ckpt_error = Some(e);
            }
        }
    };
    let opts = RelaxOptions {
        checkpoint_every,
        tolerance,
        lbfgs_iterations: lbfgs.unwrap_or(if init == "sphere" { 20 } else { 0 }),
        ..Default::default()
    };
    if !ramp.is_empty() {
        eprintln!("relaxing at e = {ramp:?} first (continuation in e) ...");
    }
    let x0 = match relaxer.relax_through_fields(&x0, &p, &ramp, &opts, Some(&mut obs))? {
        Ok(x) => x,
        Err((ek, rk)) => {
            eprintln!(
                "error: the continuation in e stopped at e = {ek}: {:?} ({})",
                rk.status, rk.reason
            );
            if json {
                let pk = Params { field: ek, ..p };
                println!(
                    "{}",
                    serde_json::to_string_pretty(&rk.json(&pk, &mesh)).unwrap()
                );
            }
            return Ok(ExitCode::from(1));
        }
    };
    let r = relaxer.relax_with(
        &x0,
        &p,
        &opts,
        Some(&mut obs),
        state.as_ref(),
        Some(&mut save),
    )?;
    if let Some(e) = ckpt_error {
        return Err(e);
    }
    let mut js = r.json(&p, &mesh);
    // Stability: the lowest eigenvalues of the constrained second variation (dense up to
    // a thousand vertices, sparse shift-invert above).
    // A failed eigen-solve is an outcome: reported, exit 1.
    let mut eig_failure = None;
    let eig = if r.status.is_valid() {
        match relaxer.lowest_eigenvalues(&r, &p, 6)? {
            Ok(ev) => Some(ev),
            Err(f) => {
                eprintln!("error: {f}");
                js["stability_failure"] = serde_json::json!(f.to_string());
                eig_failure = Some(f);
                None
            }
        }
    } else {
        None
    };
    if let Some(ev) = &eig {
        js["lowest_eigenvalues"] = serde_json::json!(ev);
    }
    if let Some(dir) = out {
        std::fs::create_dir_all(&dir).map_err(|e| Error::Io {
            path: dir.display().to_string(),
            source: e,
        })?;
        // Confined: the limit points of the control vertices with the contact pressure
        // and wall force per vertex (extra data need the unrefined surface).
        let extra: Vec<(&str, Vec<f64>)> = match &r.contact {
            Some(c) => vec![
                ("contact_pressure", c.pressures.clone()),
                ("wall_force", c.forces.clone()),
            ],
            None => Vec::new(),
        };
        flexovesicle::io::vtu::write_limit_surface_vtu(
            &dir.join("shape.vtu"),
            &mesh,
            &r.positions,
            field,
            p.field_dir,
            if extra.is_empty() { 1 } else { 0 },
            &extra,
        )?;
        let lim = flexovesicle::surface::limit_positions(&mesh, &r.positions);
        let (_, u) = flexovesicle::io::vtu::vertex_fields(&mesh, &r.positions, field, p.field_dir)?;
        let mut mo = flexovesicle::render::MeshOptions::new(&lim, mesh.faces());
        mo.values = Some(&u);
        mo.value_label = "u".into();
        mo.title = format!(
            "a={area} v={:.4} e={field} E={:.6} ({} vertices)",
            r.volume,
            r.energy,
            lim.len()
        );
        let clip = flexovesicle::render::ClipPlane::facing(mo.view_from);
        let pic = flexovesicle::render::render_mesh_panels(&mo, clip);
        let png = dir.join("shape.png");
        pic.save_png(&png).map_err(|e| Error::Io {
            path: png.display().to_string(),
            source: e,
        })?;
        write_atomic(
            &dir.join("summary.json"),
            serde_json::to_string_pretty(&js).unwrap().as_bytes(),
        )?;
        eprintln!("wrote {}/summary.json, shape.vtu, shape.png", dir.display());
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&js).unwrap());
    } else {
        println!(
            "method     fem ({}), {} vertices",
            if free { "free" } else { "confined" },
            r.positions.len()
        );
        println!("status     {:?} ({})", r.status, r.reason);
        println!("a, v, e    {:.12} {:.12} {}", r.area, r.volume, field);
        println!(
            "energy     {:.12}  (bending {:.12}, flexo {:.12}; E/8π = {:.8})",
            r.energy,
            r.bending,
            r.flexo,
            r.energy / (8.0 * std::f64::consts::PI)
        );
        println!("sigma, P   {:.10} {:.10}", r.sigma, r.pressure);
        println!(
            "residual   {:.2e} (tangential {:.2e}), {} Newton steps",
            r.residual, r.tangential_residual, r.iterations
        );
        match &eig {
            Some(ev) => println!(
                "stability  lowest eigenvalues {}{}",
                ev.iter()
                    .map(|v| format!("{v:.4e}"))
                    .collect::<Vec<_>>()
                    .join(" "),
                if ev.first().is_some_and(|v| *v < 0.0) {
                    "  (negative: a saddle)"
                } else {
                    ""
                }
            ),
            None => match &eig_failure {
                Some(f) => println!("stability  not computed ({f})"),
                None => println!("stability  not computed (dense analysis up to 1000 vertices)"),
            },
        }
        if let Some(c) = &r.contact {
            let segs: Vec<String> = c
                .segments
                .iter()
                .map(|s| format!("[{:.2}°, {:.2}°]", s[0].to_degrees(), s[1].to_degrees()))
                .collect();
            let pmin = c.min_pressure().unwrap_or(f64::NAN);
            let ft =
                (c.total_force[0].powi(2) + c.total_force[1].powi(2) + c.total_force[2].powi(2))
                    .sqrt();
            println!(
                "contact    {} vertices, polar angles {}",
                c.contact_vertices,
                if segs.is_empty() {
                    "none".to_string()
                } else {
                    segs.join(" ")
                }
            );
            if c.contact_vertices > 0 {
                let vf = c.volume_force;
                let dev = ((c.total_force[0] - vf[0]).powi(2)
                    + (c.total_force[1] - vf[1]).powi(2)
                    + (c.total_force[2] - vf[2]).powi(2))
                .sqrt();
                println!(
                    "wall       Σ forces {:.6e}, |total force| {:.2e} (volume quadrature's P ∂V_h/∂t accounts for all but {:.1e}), min pressure {:.4e}",
                    c.force_sum, ft, dev, pmin
                );
            }
            println!(
                "bulge      limit surface up to |x| − 1 = {:.2e} between vertices; {} Clarabel + {} active-set steps",
                c.bulge, c.cone_steps, c.polish_steps
            );
        }
    }
    Ok(if r.status.is_valid() && eig_failure.is_none() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// `relax --method damped`: the baseline's summary / JSON (and summary.json, shape.vtu with
/// `--out`).
fn run_damped(
    mesh: &flexovesicle::surface::Mesh,
    x0: &[[f64; 3]],
    p: &Params,
    opts: &flexovesicle::solve::DampedOptions,
    json: bool,
    out: Option<PathBuf>,
) -> Result<ExitCode, Error> {
    use flexovesicle::solve;
    eprintln!(
        "damped dynamics on {} vertices (cap {} s) ...",
        x0.len(),
        opts.time_cap
    );
    let mut last_print = std::time::Instant::now();
    let mut obs = |s: &solve::DampedSample| {
        if last_print.elapsed().as_secs_f64() > 0.5 {
            eprintln!(
                "  {:>7.2} s  step {:>7}  E = {:.10}  residual {:.2e}  kinetic {:.1e}  ΔA/A {:.1e}  ΔV/V {:.1e}",
                s.wall_time, s.step, s.energy, s.residual, s.kinetic, s.area_error, s.volume_error
            );
            last_print = std::time::Instant::now();
        }
    };
    let r = solve::relax_damped(mesh, x0, p, opts, Some(&mut obs))?;
    let js = r.json(p, mesh);
    if let Some(dir) = out {
        std::fs::create_dir_all(&dir).map_err(|e| Error::Io {
            path: dir.display().to_string(),
            source: e,
        })?;
        flexovesicle::io::vtu::write_limit_surface_vtu(
            &dir.join("shape.vtu"),
            mesh,
            &r.positions,
            p.field,
            p.field_dir,
            1,
            &[],
        )?;
        write_atomic(
            &dir.join("summary.json"),
            serde_json::to_string_pretty(&js).unwrap().as_bytes(),
        )?;
        eprintln!("wrote {}/summary.json, shape.vtu", dir.display());
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&js).unwrap());
    } else {
        let free = p.confinement == Confinement::Free;
        println!(
            "method     fem, damped dynamics with fixed penalties ({}), {} vertices",
            if free { "free" } else { "confined" },
            r.positions.len()
        );
        println!("status     {:?} ({})", r.status, r.reason);
        println!("a, v, e    {:.12} {:.12} {}", r.area, r.volume, p.field);
        println!(
            "energy     {:.12}  (bending {:.12}, flexo {:.12}; no penalty)",
            r.energy, r.bending, r.flexo
        );
        println!(
            "errors     ΔA/A {:.3e}  ΔV/V {}",
            r.area_error,
            r.volume_error
                .map_or("free".to_string(), |e| format!("{e:.3e}"))
        );
        println!(
            "sigma, P   {:.10} {:.10}  (penalty estimates k_A ΔA/Ā², k_V ΔV/V̄²)",
            r.sigma, r.pressure
        );
        println!(
            "steps      {} in {:.3} s wall (cap {} s), Δt {:.3e} → {:.3e}, γ = {}, {} restarts",
            r.steps, r.wall_time, r.time_cap, r.dt[0], r.dt[1], r.damping, r.restarts
        );
        println!(
            "residual   {:.2e}, kinetic energy {:.2e}",
            r.residual, r.kinetic
        );
        if let Some(w) = &r.wall {
            println!(
                "wall       max penetration {:.2e}, {} vertices outside, Σ forces {:.4e}, |total force| {:.2e}",
                w.max_penetration,
                w.contact_vertices,
                w.force_sum,
                (w.total_force[0].powi(2) + w.total_force[1].powi(2) + w.total_force[2].powi(2))
                    .sqrt()
            );
        }
    }
    Ok(if r.is_stationary() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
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
        eprintln!("  solving e = {e} (contact-set discovery) ...");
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
