//! The `flexovesicle` command line: parses, calls the library, writes. No physics here.

use clap::{Parser, Subcommand, ValueEnum};
use flexovesicle::axisym::{self, AxisymSolution, Branch, ContactMode};
use flexovesicle::io::write_atomic;
use flexovesicle::model::{Confinement, Params};
use flexovesicle::pipeline::{
    self, AxisymMethod, FemMethod, FemSolver, Method, Observer, Problem, Solution, Start,
};
use flexovesicle::Error;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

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
    /// Solve the problem stated in a TOML or JSON file (keys: area, volume, field,
    /// field_dir, free, [method] kind = "axisym" | "fem" and its options).
    Run {
        /// The problem file (.toml, or JSON).
        file: PathBuf,
        /// Print the JSON report on stdout.
        #[arg(long)]
        json: bool,
        /// Write summary.json and the method's files into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
    },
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
        /// Print the JSON object of docs/conventions.md §5 on stdout.
        #[arg(long)]
        json: bool,
        /// Write summary.json, shape.vtu, shape.png and the relaxed control mesh
        /// (control.off, control.ply) into this directory.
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
        /// Print the JSON object (docs/conventions.md §5) on stdout.
        #[arg(long)]
        json: bool,
        /// No container: do not check the surface against the unit sphere.
        #[arg(long)]
        free: bool,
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
        /// Print the JSON object of docs/conventions.md §5 on stdout.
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
        }) => {
            let start = init.map(|i| match i.as_str() {
                "sphere" => Start::Sphere,
                "axisym" => Start::Axisym,
                path => Start::Mesh(PathBuf::from(path)),
            });
            // With --out, checkpoints go to DIR/checkpoint.json unless named.
            let checkpoint = checkpoint.or_else(|| out.as_ref().map(|d| d.join("checkpoint.json")));
            let problem = Problem {
                area,
                volume,
                field,
                field_dir: [field_dir[0], field_dir[1], field_dir[2]],
                free,
                method: Method::Fem(FemMethod {
                    level,
                    start,
                    solver: match method {
                        MethodArg::Newton => FemSolver::Newton,
                        MethodArg::Damped => FemSolver::Damped,
                    },
                    newton: flexovesicle::solve::RelaxOptions {
                        tolerance,
                        checkpoint_every,
                        ..Default::default()
                    },
                    lbfgs,
                    checkpoint,
                    resume,
                    time_cap,
                    ..FemMethod::default()
                }),
            };
            run_problem(&problem, json, out)
        }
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
            eprintln!("solving the start point ...");
            let start = pipeline::solve(&Problem {
                free,
                ..Problem::axisym(a, v, e)
            })?;
            let Some(s) = start.axisym().filter(|s| s.status.is_valid()) else {
                eprintln!(
                    "error: no valid equilibrium at the start point: {}",
                    start.reason
                );
                return Ok(ExitCode::from(1));
            };
            let opts = pipeline::AxisymMethod::default().options();
            eprintln!("continuing ...");
            let c = match steps {
                Some(n) => {
                    let grid: Vec<f64> = (1..=n)
                        .map(|i| from + (to - from) * i as f64 / n as f64)
                        .collect();
                    axisym::continuation::sweep(s, cp, &grid, &opts)
                }
                None => axisym::continuation::continue_to(s, cp, to, &opts),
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
            free,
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
            let r = flexovesicle::terms::score_mesh_checked(&m, &pos, field, fd, !free)?;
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
            // Exit 1 for a surface that leaves the container or crosses itself.
            let v = r.validity.as_ref().expect("score_mesh_checked fills it");
            if !json {
                print_validity(v);
            }
            Ok(if v.valid {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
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
            let problem = Problem {
                area,
                volume: Some(volume),
                field,
                field_dir: [0.0, 0.0, 1.0],
                free,
                method: Method::Axisym(AxisymMethod {
                    contact: match contact {
                        ContactArg::Auto => ContactMode::Auto,
                        ContactArg::Cap => ContactMode::Cap,
                    },
                    branch: branch.map(|b| match b {
                        BranchArg::Prolate => Branch::Prolate,
                        BranchArg::Oblate => Branch::Oblate,
                        BranchArg::Stomatocyte => Branch::Stomatocyte,
                    }),
                    rtol,
                }),
            };
            run_problem(&problem, json, out)
        }
        Some(Cmd::Run { file, json, out }) => {
            let problem = Problem::from_file(&file)?;
            run_problem(&problem, json, out)
        }
    }
}

/// The validity lines of `energy`'s summary.
fn print_validity(v: &flexovesicle::terms::Validity) {
    match (v.outside_vertices, v.outside_samples) {
        (Some(ov), Some(os)) => println!(
            "container  {ov} vertex limit points outside |x| = 1 + {:e}; {os} of the finer samples",
            flexovesicle::terms::score::WALL_TOLERANCE
        ),
        _ => println!("container  not checked (--free)"),
    }
    println!(
        "crossings  {} self-intersecting face pairs",
        v.self_intersections
    );
    println!(
        "valid      {}",
        if v.valid {
            "yes"
        } else if v.self_intersections > 0 {
            "no: the surface crosses itself"
        } else {
            "no: the surface leaves the container"
        }
    );
}

/// Progress on stderr: stages as they begin, solver steps at most twice a second.
struct CliObserver {
    last_print: Instant,
}

impl CliObserver {
    fn new() -> CliObserver {
        CliObserver {
            last_print: Instant::now(),
        }
    }

    fn due(&mut self) -> bool {
        let due = self.last_print.elapsed().as_secs_f64() > 0.5;
        if due {
            self.last_print = Instant::now();
        }
        due
    }
}

impl Observer for CliObserver {
    fn stage(&mut self, what: &str) {
        eprintln!("{what} ...");
    }

    fn relax_step(&mut self, pr: &flexovesicle::solve::Progress) {
        if self.due() {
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
        }
    }

    #[cfg(feature = "damped")]
    fn damped_step(&mut self, s: &flexovesicle::solve::DampedSample) {
        if self.due() {
            eprintln!(
                "  {:>7.2} s  step {:>7}  E = {:.10}  residual {:.2e}  kinetic {:.1e}  ΔA/A {:.1e}  ΔV/V {:.1e}",
                s.wall_time, s.step, s.energy, s.residual, s.kinetic, s.area_error, s.volume_error
            );
        }
    }
}

/// Solves `problem` through the library's entry point, writes `--out`, prints the JSON or
/// the summary; exit 0 for a converged valid equilibrium, 1 otherwise (the report is still
/// printed).
fn run_problem(problem: &Problem, json: bool, out: Option<PathBuf>) -> Result<ExitCode, Error> {
    if let Method::Axisym(_) = problem.method {
        problem.validate()?;
        eprintln!(
            "solving a = {}, v = {}, e = {} ({}) ...",
            problem.area,
            problem.volume.map_or("free".to_string(), |v| v.to_string()),
            problem.field,
            if problem.free { "free" } else { "confined" }
        );
    }
    let s = pipeline::solve_with(problem, &mut CliObserver::new())?;
    if let pipeline::Reason::FieldRamp { .. } = s.reason {
        eprintln!("error: {}", s.reason);
    }
    if s.state.is_none() {
        eprintln!("no equilibrium found: {}", s.reason);
    }
    if let Some(dir) = &out {
        if s.state.is_some() {
            let names = pipeline::output::write_outputs(dir, &s)?;
            eprintln!("wrote {}/{}", dir.display(), names.join(", "));
        }
    }
    if json {
        let js = pipeline::report::json(&s);
        println!(
            "{}",
            serde_json::to_string_pretty(&js).expect("a report serialises")
        );
    } else if s.state.is_some() {
        print_summary(&s);
    }
    Ok(if s.is_valid() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The readable summary of a solution on stdout.
fn print_summary(s: &Solution) {
    match &s.detail {
        pipeline::Detail::Axisym(a) => print_axisym(a),
        pipeline::Detail::Fem(d) => print_fem(s, d),
        #[cfg(feature = "damped")]
        pipeline::Detail::Damped(d) => print_damped(s, &d.damped),
        pipeline::Detail::None => {}
    }
}

fn status_name(st: flexovesicle::model::Status) -> String {
    serde_json::to_value(st)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_default()
}

fn print_axisym(s: &AxisymSolution) {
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
        status_name(s.status),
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
            println!(
                "  {:<18} E = {:>14.8}  {} {}",
                c.topology,
                c.energy,
                status_name(c.status),
                c.reason
            );
        }
    }
}

fn print_fem(s: &Solution, d: &pipeline::FemDetail) {
    let r = &d.relaxed;
    let free = s.params.confinement == Confinement::Free;
    println!(
        "method     fem ({}), {} vertices",
        if free { "free" } else { "confined" },
        r.positions.len()
    );
    println!("status     {:?} ({})", s.status, s.reason);
    println!(
        "a, v, e    {:.12} {:.12} {}",
        r.area, r.volume, s.params.field
    );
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
    match &d.eigenvalues {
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
        None => println!("stability  not computed (dense analysis up to 1000 vertices)"),
    }
    if let Some(c) = &r.contact {
        let segs: Vec<String> = c
            .segments
            .iter()
            .map(|s| format!("[{:.2}°, {:.2}°]", s[0].to_degrees(), s[1].to_degrees()))
            .collect();
        let pmin = c.min_pressure().unwrap_or(f64::NAN);
        let ft =
            (c.total_force[0].powi(2) + c.total_force[1].powi(2) + c.total_force[2].powi(2)).sqrt();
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

#[cfg(feature = "damped")]
fn print_damped(s: &Solution, r: &flexovesicle::solve::Damped) {
    let free = s.params.confinement == Confinement::Free;
    println!(
        "method     fem, damped dynamics with fixed penalties ({}), {} vertices",
        if free { "free" } else { "confined" },
        r.positions.len()
    );
    println!("status     {:?} ({})", r.status, r.reason);
    println!(
        "a, v, e    {:.12} {:.12} {}",
        r.area, r.volume, s.params.field
    );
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

/// The default job: the paper's case (a, v) = (1.2, 0.8) at e = 0, ±1, ±10 by method (i).
fn paper_table() -> Result<ExitCode, Error> {
    println!("(a, v) = (1.2, 0.8), axisymmetric non-adhesive equilibria (angles in degrees from the south pole)");
    println!(
        "{:>6} {:>16} {:>12} {:>12} {:>14} {:>24} {:>10}",
        "e", "energy", "sigma", "P", "contacts", "angles", "status"
    );
    let mut all_ok = true;
    for e in [0.0, 1.0, -1.0, 10.0, -10.0] {
        eprintln!("  solving e = {e} (contact-set discovery) ...");
        let sol = pipeline::solve(&Problem::axisym(1.2, 0.8, e))?;
        all_ok &= sol.is_valid();
        let Some(s) = sol.axisym() else {
            println!("{:>6} {:>16} {}", e, "—", sol.reason);
            continue;
        };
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
            status_name(s.status)
        );
    }
    Ok(if all_ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
