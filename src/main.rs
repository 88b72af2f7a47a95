//! The `flexovesicle` command line: parses, calls the library, writes. No physics here.

mod cli_error;
use clap::{Parser, Subcommand, ValueEnum};
use flexovesicle::axisym::{self, AxisymSolution, Branch, ContactMode};
use flexovesicle::io::write_atomic;
use flexovesicle::model::{Confinement, Params};
use flexovesicle::pipeline::problem::{MAX_LBFGS, MAX_LEVEL, MAX_NEWTON_STEPS};
use flexovesicle::pipeline::{
    self, AxisymMethod, FemMethod, FemSolver, Method, Observer, Problem, Solution, Start,
};
use flexovesicle::solve::ContactSolver;
use flexovesicle::sweep;
use flexovesicle::Error;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Largest `sweep --steps`: 10⁵ grid points, each one continuation step. Measured: 10⁴
/// steps of e from 0 to −1 at (1.2, 0.8) in 6.6 s, so the bound is about a minute of a
/// sweep that reports no progress until it ends (10⁶ would be some 11 minutes).
const MAX_SWEEP_STEPS: usize = 100_000;

/// The value parser of every real option: a decimal number that is finite (NaN and ±∞
/// are refused at parse time, before any work).
fn finite(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err("must be a finite number".into()),
        Err(_) => Err("not a number".into()),
    }
}

/// The value parser of a count option: a whole number in `lo..=hi` (a negative or larger
/// value is refused naming the range, not taken for another option).
fn count(lo: usize, hi: usize) -> impl Fn(&str) -> Result<usize, String> + Clone + Send + Sync {
    move |s: &str| match s.trim().parse::<i128>() {
        Ok(n) if n >= lo as i128 && n <= hi as i128 => Ok(n as usize),
        _ => Err(format!("must be a whole number in {lo}..={hi}")),
    }
}

/// The value parser of `--field-dir`: three finite components `x,y,z`, not all zero (the
/// direction is normalised later).
fn direction(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').collect();
    let allowed = "the field direction is three finite numbers x,y,z, not all zero";
    if parts.len() != 3 {
        return Err(format!("{} component(s) given; {allowed}", parts.len()));
    }
    let mut d = [0.0; 3];
    for (k, p) in parts.iter().enumerate() {
        d[k] =
            finite(p).map_err(|_| format!("component '{}' is not finite; {allowed}", p.trim()))?;
    }
    if d.iter().all(|&c| c == 0.0) {
        return Err(format!("the zero vector has no direction; {allowed}"));
    }
    Ok(d)
}

/// `--field-dir x y z` (three words) rewritten as `--field-dir=x,y,z`, the one-word form
/// the parser takes: up to three numeric words after `--field-dir` are joined by commas
/// (fewer than three, or one word holding commas, reach [`direction`] as they are).
fn join_field_dir(args: Vec<OsString>) -> Vec<OsString> {
    let mut out = Vec::with_capacity(args.len());
    let mut it = args.into_iter().peekable();
    while let Some(a) = it.next() {
        if a != "--field-dir" {
            out.push(a);
            continue;
        }
        let mut words: Vec<String> = Vec::new();
        while words.len() < 3 {
            match it.peek().and_then(|w| w.to_str()) {
                Some(w) if !w.contains(',') && w.trim().parse::<f64>().is_ok() => {
                    words.push(w.to_string());
                    it.next();
                }
                _ => break,
            }
        }
        if words.is_empty() {
            out.push(a);
        } else {
            out.push(format!("--field-dir={}", words.join(",")).into());
        }
    }
    out
}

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

#[derive(Subcommand)]
enum SweepAction {
    /// Join the record files of a sharded grid sweep into one table (sorted by point and
    /// branch), reporting missing and duplicate points (exit 1 if there are any).
    Merge {
        /// The shard files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// The merged table (written atomically).
        #[arg(long)]
        out: PathBuf,
    },
    /// Draw the phase diagram of a sweep file at one field: cells coloured by the class of
    /// each point's lowest valid state, boundary files drawn over it (the first in black,
    /// e.g. those of e = 10 and −10 after those of e = 0, as in the paper's Fig. 2b).
    Diagram {
        /// The sweep records.
        #[arg(long)]
        records: PathBuf,
        /// Boundary files (from `sweep --boundaries`), drawn in order.
        #[arg(long)]
        boundaries: Vec<PathBuf>,
        /// The field of the regions drawn (default: the records' first).
        #[arg(long, allow_hyphen_values = true, value_parser = finite)]
        field: Option<f64>,
        /// The PNG to write.
        #[arg(long)]
        png: PathBuf,
    },
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MethodArg {
    /// Augmented Lagrangian with Newton steps on the exact Hessian (ours).
    Newton,
    /// The paper's damped Newtonian dynamics with fixed penalties (a baseline; stops at
    /// --time-cap).
    Damped,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ContactSolverArg {
    /// Clarabel on small meshes, the interior-point method from 20,000 vertices on.
    Auto,
    /// Clarabel (its own sequential LDLᵀ) at every size.
    Clarabel,
    /// The interior-point method on the solver's supernodal LDLᵀ at every size.
    Ipm,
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
        #[arg(long, default_value_t = 1.0, allow_hyphen_values = true, value_parser = finite)]
        area: f64,
        /// Reduced volume v = V/(4π/3); omit (with --free) to leave the volume free.
        #[arg(long, allow_hyphen_values = true, value_parser = finite)]
        volume: Option<f64>,
        /// Field parameter e (|e| ≤ 200).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = finite)]
        field: f64,
        /// Field direction x,y,z (normalised; also three values: --field-dir 1 0 0).
        #[arg(long, value_name = "X,Y,Z", default_value = "0,0,1", allow_hyphen_values = true, value_parser = direction)]
        field_dir: [f64; 3],
        /// Mesh level (icosphere connectivity: 10·4^L + 2 vertices), 1..=7 (default 3; level
        /// 7: 163,842 vertices, about 4 GB; not with a mesh file as --init, which brings its own).
        #[arg(long, allow_hyphen_values = true, value_parser = count(1, MAX_LEVEL))]
        level: Option<usize>,
        /// Starting shape: sphere, axisym (revolved method-(i) solution), grow (without method
        /// (i): a small near-sphere grown along a path in (a, v), then e, to the target, each
        /// state an equilibrium of its own parameters; the path in the JSON), continue (the
        /// same path from method (i)'s state at e = 0 where it has one: the target's (a, v),
        /// else the nearest of the 8 path states back along the line; grow where it has
        /// none), or a mesh file.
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
        /// Newton steps between checkpoints, 1..=100000 (default 10; needs --checkpoint or
        /// --out).
        #[arg(long, allow_hyphen_values = true, value_parser = count(1, MAX_NEWTON_STEPS))]
        checkpoint_every: Option<usize>,
        /// L-BFGS warm-up iterations before Newton, 0..=10000 (free vesicles only; default
        /// 20 from a sphere, 0 from a revolved method-(i) shape or a file).
        #[arg(long, allow_hyphen_values = true, value_parser = count(0, MAX_LBFGS as usize))]
        lbfgs: Option<usize>,
        /// Scaled optimality residual to reach, > 0 (‖∇E + σ∇A + P∇V + wall‖_{M⁻¹} A / E_ref;
        /// method newton; default 1e-8).
        #[arg(long, allow_hyphen_values = true, value_parser = finite)]
        tolerance: Option<f64>,
        /// Continue from a checkpoint written by --checkpoint (same parameters and level);
        /// the result is the one the uninterrupted run gives.
        #[arg(long)]
        resume: Option<PathBuf>,
        /// Solver: newton (augmented Lagrangian + Newton) or damped (the paper's damped
        /// dynamics with fixed penalties, as a baseline).
        #[arg(long, value_enum, default_value = "newton")]
        method: MethodArg,
        /// Wall-clock cap in seconds for --method damped, in (0, 86400] (set-up included;
        /// default 60).
        #[arg(long, allow_hyphen_values = true, value_parser = finite)]
        time_cap: Option<f64>,
        /// Gap d between distinct parts of the membrane (bilayer thickness, container
        /// radii), in (0, 0.1]: a relaxed state whose facing parts come closer is not valid
        /// (checked after the solve; method newton; default 0.01).
        #[arg(long, allow_hyphen_values = true, value_parser = finite)]
        gap: Option<f64>,
        /// Self-contact as a constraint of the solve (method newton): distinct parts keep the
        /// gap d, every step is shortened before the surface could cross itself, and the
        /// JSON reports the self-contact forces (docs/conventions.md §7). Off by default.
        #[arg(long)]
        self_contact: bool,
        /// Keep a saddle: do not step along its unstable modes to a lower state (by default a
        /// converged state of stability index k > 0 is left along each unstable mode, both
        /// signs, and relaxed again; docs/conventions.md §8).
        #[arg(long)]
        no_descend: bool,
        /// Solver of the contact subproblem that picks the working contact set (method
        /// newton, in the container; default auto).
        #[arg(long, value_enum)]
        contact_solver: Option<ContactSolverArg>,
        /// From a minimum, also step along this many softest modes (both signs) and relax,
        /// looking for lower states (at most 20; default 0).
        #[arg(long, value_name = "M")]
        explore: Option<usize>,
        /// Amplitude of the --explore steps (largest normal displacement, container radii),
        /// in (0, 0.5] (default 0.05).
        #[arg(long, allow_hyphen_values = true, value_parser = finite)]
        explore_amplitude: Option<f64>,
    },
    /// Continuation of the axisymmetric equilibrium in one parameter (method i), with
    /// contact-topology switches on events (a table or CSV of the path); or, with a range
    /// `from:to:step` for --area, --volume or --field and no --param, a grid sweep for phase
    /// diagrams: one JSON line per point and branch (docs/conventions.md §9).
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Sweep {
        #[command(subcommand)]
        action: Option<SweepAction>,
        /// Which parameter to vary (one-parameter continuation).
        #[arg(long, value_enum)]
        param: Option<SweepParam>,
        /// Start value (with --param).
        #[arg(long, allow_hyphen_values = true, value_parser = finite)]
        from: Option<f64>,
        /// End value (with --param).
        #[arg(long, allow_hyphen_values = true, value_parser = finite)]
        to: Option<f64>,
        /// Reduced area: a value (default 1.2), or a grid axis `from:to:step`.
        #[arg(long, allow_hyphen_values = true)]
        area: Option<String>,
        /// Reduced volume: a value (default 0.8), or a grid axis `from:to:step`.
        #[arg(long, allow_hyphen_values = true)]
        volume: Option<String>,
        /// Field: a value (default 0), or a grid axis `from:to:step`.
        #[arg(long, allow_hyphen_values = true)]
        field: Option<String>,
        /// No container.
        #[arg(long)]
        free: bool,
        /// Write the path as CSV to this file (atomically; with --param).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Pass through N equal steps from --from to --to, 1..=100000, each grid value a
        /// point of the path (default: adaptive steps, only the event points and the end are
        /// certain; with --param).
        #[arg(long, allow_hyphen_values = true, value_parser = count(1, MAX_SWEEP_STEPS))]
        steps: Option<usize>,
        /// Grid sweep: append the JSON records to this file, each point whole (default:
        /// stdout).
        #[arg(long)]
        records: Option<PathBuf>,
        /// Grid sweep: keep the finished points of --records and solve the rest.
        #[arg(long)]
        resume: bool,
        /// Grid sweep: solve shard k of N (k/N, 1 ≤ k ≤ N), a contiguous block of the
        /// solving order (default from SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and
        /// SLURM_ARRAY_TASK_COUNT when set).
        #[arg(long)]
        shard: Option<String>,
        /// Grid sweep: solve every point cold as well as by continuation, so that a lower
        /// branch that continuation does not reach is found (slower: a cold solve takes
        /// 0.01-10 s).
        #[arg(long)]
        cold_check: bool,
        /// Grid sweep: locate the phase boundaries between neighbours of different class
        /// by bisection along the grid line and write them to this file (JSON lines).
        #[arg(long)]
        boundaries: Option<PathBuf>,
        /// Grid sweep: bisect boundaries to this width in a or v, in (0, 0.1] (default
        /// 1e-3).
        #[arg(long, allow_hyphen_values = true, value_parser = finite)]
        tol: Option<f64>,
        /// Grid sweep: draw the phase diagram of this run (and its boundaries) as a PNG.
        #[arg(long)]
        png: Option<PathBuf>,
        /// Grid sweep: container radius R in µm for the physical σ and P of the records
        /// (default 0.5).
        #[arg(long, allow_hyphen_values = true, value_parser = finite)]
        radius_um: Option<f64>,
        /// Grid sweep: bending rigidity κ in k_BT at 298.15 K (default 20).
        #[arg(long, allow_hyphen_values = true, value_parser = finite)]
        kappa_kt: Option<f64>,
        /// Grid sweep: rupture tension in mN/m; records above it are flagged (default 5).
        #[arg(long, allow_hyphen_values = true, value_parser = finite)]
        rupture_mn: Option<f64>,
        /// Grid sweep: method (ii) as well, at this mesh level (1..=5), from each point's
        /// revolved method-(i) state with the descent from saddles; a non-axisymmetric
        /// state below it is the point's lowest (class nonaxisymmetric).
        #[arg(long, allow_hyphen_values = true, value_parser = count(1, sweep::FemSweep::MAX_LEVEL))]
        fem_level: Option<usize>,
        /// Grid sweep with --fem-level: method (ii) only at the points whose grid indices in
        /// a and v are multiples of K (default 1: every point).
        #[arg(long, value_name = "K", allow_hyphen_values = true, value_parser = count(1, 1000))]
        fem_every: Option<usize>,
    },
    /// Score the limit surface of a control mesh as it is (no solving).
    Energy {
        /// Control mesh file (.off, .obj, .ply).
        #[arg(long, conflicts_with = "level", required_unless_present = "level")]
        mesh: Option<PathBuf>,
        /// Icosphere level 0..=7 as the control mesh (vertices on the unit sphere).
        #[arg(long, allow_hyphen_values = true, value_parser = count(0, MAX_LEVEL))]
        level: Option<usize>,
        /// Field parameter e (|e| ≤ 200).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = finite)]
        field: f64,
        /// Field direction x,y,z (normalised; also three values: --field-dir 1 0 0).
        #[arg(long, value_name = "X,Y,Z", default_value = "0,0,1", allow_hyphen_values = true, value_parser = direction)]
        field_dir: [f64; 3],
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
        #[arg(long, default_value_t = 1.2, allow_hyphen_values = true, value_parser = finite)]
        area: f64,
        /// Reduced volume v = V/(4π/3).
        #[arg(long, default_value_t = 0.8, allow_hyphen_values = true, value_parser = finite)]
        volume: f64,
        /// Field parameter e = E²R²/(Dκ) (may be negative; |e| ≤ 200).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = finite)]
        field: f64,
        /// No container (a, v still relative to the unit sphere).
        #[arg(long)]
        free: bool,
        /// Free-vesicle branch (default: the lowest energy found).
        #[arg(long, value_enum)]
        branch: Option<BranchArg>,
        /// Contact model for confined vesicles (cap: not with --free).
        #[arg(long, value_enum, default_value = "auto")]
        contact: ContactArg,
        /// Print the JSON object of docs/conventions.md §5 on stdout.
        #[arg(long)]
        json: bool,
        /// Write summary.json, profile.csv and profile.png into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Integrator tolerance (relative and absolute, per step), in (0, 1e-3).
        #[arg(long, default_value_t = 1e-12, allow_hyphen_values = true, value_parser = finite)]
        rtol: f64,
        /// Gap d between distinct parts of the membrane (bilayer thickness, container
        /// radii), in (0, 0.1]: a state whose distinct parts come closer is not valid.
        #[arg(long, default_value_t = 0.01, allow_hyphen_values = true, value_parser = finite)]
        gap: f64,
    },
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse_from(join_field_dir(std::env::args_os().collect())) {
        Ok(cli) => cli,
        Err(e) => return cli_error::exit_for(&e),
    };
    let mut created = Created::default();
    match run(cli, &mut created) {
        Ok(code) => code,
        Err(e) => {
            created.remove();
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// The paths a run may create (an `--out` directory, a checkpoint file, their missing
/// parent directories) that did not exist when it began; removed again when the run ends
/// with bad input (exit 2), so that no file or directory is left behind.
#[derive(Default)]
struct Created {
    dirs: Vec<PathBuf>,
    files: Vec<PathBuf>,
}

impl Created {
    /// Records the outermost missing directory of `dir`, if any.
    fn dir(&mut self, dir: &Path) {
        let missing = dir
            .ancestors()
            .take_while(|d| !d.as_os_str().is_empty() && !d.exists())
            .last();
        if let Some(d) = missing {
            self.dirs.push(d.to_path_buf());
        }
    }

    /// Records `file` if it does not exist, and its missing directories.
    fn file(&mut self, file: &Path) {
        if !file.exists() {
            self.files.push(file.to_path_buf());
        }
        if let Some(p) = file.parent() {
            self.dir(p);
        }
    }

    /// Removes what was recorded (the directories with their contents: they did not
    /// exist before this run).
    fn remove(&self) {
        for f in &self.files {
            let _ = std::fs::remove_file(f);
        }
        for d in &self.dirs {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}

/// Refuses, before any work, an `--out` directory that cannot be one: the path, or its
/// nearest existing ancestor, is not a directory.
fn check_out_dir(out: &Option<PathBuf>) -> Result<(), Error> {
    let Some(dir) = out else { return Ok(()) };
    if let Some(d) = dir.ancestors().find(|d| d.exists()) {
        if !d.is_dir() {
            return Err(Error::Infeasible(format!(
                "--out {}: {} exists and is not a directory",
                dir.display(),
                d.display()
            )));
        }
    }
    Ok(())
}

fn run(cli: Cli, created: &mut Created) -> Result<ExitCode, Error> {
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
            gap,
            self_contact,
            no_descend,
            contact_solver,
            explore,
            explore_amplitude,
        }) => {
            let start = init.map(|i| match i.as_str() {
                "sphere" => Start::Sphere,
                "axisym" => Start::Axisym,
                "grow" => Start::Grow,
                "continue" => Start::Continue,
                path => Start::Mesh(PathBuf::from(path)),
            });
            let refuse = |what: &str| Err(Error::Infeasible(what.into()));
            if matches!(start, Some(Start::Mesh(_))) && level.is_some() {
                return refuse(
                    "--level sets the icosphere of a sphere or revolved start; a mesh file \
                     given as --init brings its own (drop --level)",
                );
            }
            if method == MethodArg::Damped {
                for (given, name) in [
                    (tolerance.is_some(), "--tolerance"),
                    (lbfgs.is_some(), "--lbfgs"),
                    (checkpoint.is_some(), "--checkpoint"),
                    (checkpoint_every.is_some(), "--checkpoint-every"),
                    (gap.is_some(), "--gap"),
                    (self_contact, "--self-contact"),
                    (no_descend, "--no-descend"),
                    (contact_solver.is_some(), "--contact-solver"),
                    (explore.is_some(), "--explore"),
                    (explore_amplitude.is_some(), "--explore-amplitude"),
                ] {
                    if given {
                        return refuse(&format!(
                            "{name} is an option of --method newton; the damped baseline \
                             has no use for it"
                        ));
                    }
                }
            }
            if checkpoint_every.is_some() && checkpoint.is_none() && out.is_none() {
                return refuse(
                    "--checkpoint-every needs a file to write (--checkpoint FILE, or --out DIR)",
                );
            }
            if lbfgs.is_some() && !free {
                return refuse(
                    "--lbfgs is a warm-up of free vesicles (--free); a confined one starts \
                     with Newton steps",
                );
            }
            // With --out, checkpoints go to DIR/checkpoint.json unless named (the damped
            // baseline writes none).
            let checkpoint = checkpoint.or_else(|| {
                out.as_ref()
                    .filter(|_| method == MethodArg::Newton)
                    .map(|d| d.join("checkpoint.json"))
            });
            let defaults = flexovesicle::solve::RelaxOptions::default();
            let problem = Problem {
                area,
                volume,
                field,
                field_dir,
                free,
                method: Method::Fem(FemMethod {
                    level: level.unwrap_or(FemMethod::default().level),
                    start,
                    solver: match method {
                        MethodArg::Newton => FemSolver::Newton,
                        MethodArg::Damped => FemSolver::Damped,
                    },
                    newton: flexovesicle::solve::RelaxOptions {
                        tolerance: tolerance.unwrap_or(defaults.tolerance),
                        checkpoint_every: checkpoint_every.unwrap_or(defaults.checkpoint_every),
                        contact_solver: match contact_solver {
                            None | Some(ContactSolverArg::Auto) => ContactSolver::Auto,
                            Some(ContactSolverArg::Clarabel) => ContactSolver::Clarabel,
                            Some(ContactSolverArg::Ipm) => ContactSolver::InteriorPoint,
                        },
                        self_contact_gap: self_contact
                            .then(|| gap.unwrap_or(FemMethod::default().gap)),
                        ..defaults
                    },
                    lbfgs: lbfgs.map(|n| n as u64),
                    checkpoint,
                    resume,
                    time_cap,
                    gap: gap.unwrap_or(FemMethod::default().gap),
                    descend: !no_descend,
                    explore: explore.unwrap_or(0),
                    explore_amplitude: explore_amplitude
                        .unwrap_or(FemMethod::default().explore_amplitude),
                    ..FemMethod::default()
                }),
            };
            // Bad input is refused before any work or any file.
            validate_and_run(&problem, json, out, created)
        }
        Some(Cmd::Sweep {
            action: Some(SweepAction::Merge { files, out }),
            ..
        }) => merge_cmd(&files, &out, created),
        Some(Cmd::Sweep {
            action:
                Some(SweepAction::Diagram {
                    records,
                    boundaries,
                    field,
                    png,
                }),
            ..
        }) => diagram_cmd(&records, &boundaries, field, &png, created),
        Some(Cmd::Sweep {
            action: None,
            param,
            from,
            to,
            area,
            volume,
            field,
            free,
            csv,
            steps,
            records,
            resume,
            shard,
            cold_check,
            boundaries,
            tol,
            png,
            radius_um,
            kappa_kt,
            rupture_mn,
            fem_level,
            fem_every,
        }) => match param {
            Some(param) => {
                for (given, name) in [
                    (records.is_some(), "--records"),
                    (resume, "--resume"),
                    (shard.is_some(), "--shard"),
                    (cold_check, "--cold-check"),
                    (boundaries.is_some(), "--boundaries"),
                    (tol.is_some(), "--tol"),
                    (png.is_some(), "--png"),
                    (radius_um.is_some(), "--radius-um"),
                    (kappa_kt.is_some(), "--kappa-kt"),
                    (rupture_mn.is_some(), "--rupture-mn"),
                    (fem_level.is_some(), "--fem-level"),
                    (fem_every.is_some(), "--fem-every"),
                ] {
                    if given {
                        return Err(Error::Infeasible(format!(
                            "{name} belongs to a grid sweep (ranges from:to:step, no --param)"
                        )));
                    }
                }
                let one = |name: &'static str, x: Option<String>| -> Result<Option<f64>, Error> {
                    x.map(|s| {
                        let ax = sweep::Axis::parse(name, &s)?;
                        match ax.values.as_slice() {
                            [x] => Ok(*x),
                            _ => Err(Error::Infeasible(format!(
                                "--{} {s}: a range makes a grid sweep, which has no --param",
                                sweep::long_name(name)
                            ))),
                        }
                    })
                    .transpose()
                };
                let (Some(from), Some(to)) = (from, to) else {
                    return Err(Error::Infeasible(
                        "--param needs --from and --to (the start and end values)".into(),
                    ));
                };
                sweep_cmd(
                    param,
                    from,
                    to,
                    one("a", area)?,
                    one("v", volume)?,
                    one("e", field)?,
                    free,
                    csv,
                    steps,
                    created,
                )
            }
            None => {
                for (given, name) in [
                    (from.is_some(), "--from"),
                    (to.is_some(), "--to"),
                    (csv.is_some(), "--csv"),
                    (steps.is_some(), "--steps"),
                ] {
                    if given {
                        return Err(Error::Infeasible(format!(
                            "{name} belongs to a one-parameter sweep (--param)"
                        )));
                    }
                }
                grid_cmd(
                    GridArgs {
                        area,
                        volume,
                        field,
                        free,
                        records,
                        resume,
                        shard,
                        cold_check,
                        boundaries,
                        tol,
                        png,
                        units: (radius_um, kappa_kt, rupture_mn),
                        fem: (fem_level, fem_every),
                    },
                    created,
                )
            }
        },
        Some(Cmd::Energy {
            mesh,
            level,
            field,
            field_dir,
            json,
            free,
        }) => {
            // validates e and the direction (a, v are irrelevant here)
            let fd = field_dir;
            Params::with_direction(1.0, None, field, fd, Confinement::Free)?;
            let (m, pos) = match (mesh, level) {
                (Some(path), _) => flexovesicle::meshio::load_mesh(&path)?,
                // the level is in 0..=MAX_LEVEL (the parser's range)
                (None, Some(l)) => flexovesicle::surface::icosphere::icosphere(l)?,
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
            gap,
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
                    gap,
                }),
            };
            problem.validate()?;
            check_out_dir(&out)?;
            if let Some(d) = &out {
                created.dir(d);
            }
            run_problem(&problem, json, out)
        }
        Some(Cmd::Run { file, json, out }) => {
            let problem = Problem::from_file(&file)?;
            validate_and_run(&problem, json, out, created)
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

/// `flexovesicle sweep`: method (i) at the start point, then continuation in the swept
/// parameter to `to` (through a grid of `steps` values when given), the path as CSV.
#[allow(clippy::too_many_arguments)]
fn sweep_cmd(
    param: SweepParam,
    from: f64,
    to: f64,
    area: Option<f64>,
    volume: Option<f64>,
    field: Option<f64>,
    free: bool,
    csv: Option<PathBuf>,
    steps: Option<usize>,
    created: &mut Created,
) -> Result<ExitCode, Error> {
    let swept = match param {
        SweepParam::Field => (field.is_some(), "--field"),
        SweepParam::Area => (area.is_some(), "--area"),
        SweepParam::Volume => (volume.is_some(), "--volume"),
    };
    if swept.0 {
        return Err(Error::Infeasible(format!(
            "{} is the swept parameter: its values are --from and --to (drop {})",
            swept.1, swept.1
        )));
    }
    let (mut a, mut v, mut e) = (
        area.unwrap_or(1.2),
        volume.unwrap_or(0.8),
        field.unwrap_or(0.0),
    );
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
    let start_problem = Problem {
        free,
        ..Problem::axisym(a, v, e)
    };
    start_problem.validate()?;
    if let Some(path) = csv.as_ref().filter(|p| p.is_dir()) {
        return Err(Error::Infeasible(format!(
            "--csv {}: a directory, not a file",
            path.display()
        )));
    }
    if let Some(path) = &csv {
        created.file(path);
    }
    eprintln!("solving the start point ...");
    let start = pipeline::solve(&start_problem)?;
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
            // progress on stderr once the sweep has run a second, at most once
            // a second
            let t0 = std::time::Instant::now();
            let mut last = 0.0;
            let n = grid.len();
            let mut progress = |i: usize, g: f64| {
                let t = t0.elapsed().as_secs_f64();
                if i > 0 && t >= 1.0 && t - last >= 1.0 {
                    last = t;
                    let left = t / i as f64 * (n - i) as f64;
                    eprintln!(
                        "  {i}/{n} grid values done, next {cp} = {g} ({t:.1} s, about \
                         {left:.0} s left)"
                    );
                }
            };
            axisym::continuation::sweep_observed(s, cp, &grid, &opts, &mut progress)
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

/// `--shard k/N`, else from SLURM's array variables, else the whole grid (1/1).
fn shard_of(arg: Option<&str>) -> Result<(usize, usize), Error> {
    let parse = |s: &str, what: &str| -> Result<(usize, usize), Error> {
        let bad = || {
            Error::Infeasible(format!(
                "{what} {s:?}: a shard is k/N with whole numbers 1 ≤ k ≤ N ≤ 100000"
            ))
        };
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if k >= 1 && k <= n && n <= 100_000 {
            Ok((k, n))
        } else {
            Err(bad())
        }
    };
    if let Some(s) = arg {
        return parse(s, "--shard");
    }
    let var = |n: &str| std::env::var(n).ok();
    match (
        var("SLURM_ARRAY_TASK_ID"),
        var("SLURM_ARRAY_TASK_COUNT"),
        var("SLURM_ARRAY_TASK_MIN"),
    ) {
        (Some(id), Some(count), min) => {
            let num = |x: &str| x.trim().parse::<usize>().ok();
            let (Some(id), Some(count)) = (num(&id), num(&count)) else {
                return Err(Error::Infeasible(format!(
                    "SLURM_ARRAY_TASK_ID = {id:?}, SLURM_ARRAY_TASK_COUNT = {count:?}: not whole \
                     numbers (give --shard k/N)"
                )));
            };
            let min = min.as_deref().and_then(num).unwrap_or(0);
            parse(
                &format!("{}/{count}", id.saturating_sub(min) + 1),
                "the SLURM array task",
            )
        }
        _ => Ok((1, 1)),
    }
}

/// `flexovesicle sweep` over a grid: method (i) at every point by continuation from solved
/// neighbours (the library's `sweep`), records appended point by point to `--records` (or
/// printed), progress with ETA on stderr, and the table of classes at the end. Exit 1 when
/// a point has no valid state (its record says why).
/// The options of a grid sweep.
struct GridArgs {
    area: Option<String>,
    volume: Option<String>,
    field: Option<String>,
    free: bool,
    records: Option<PathBuf>,
    resume: bool,
    shard: Option<String>,
    cold_check: bool,
    boundaries: Option<PathBuf>,
    tol: Option<f64>,
    png: Option<PathBuf>,
    /// R in µm, κ in k_BT, rupture tension in mN/m.
    units: (Option<f64>, Option<f64>, Option<f64>),
    /// Method (ii): level and sub-grid spacing.
    fem: (Option<usize>, Option<usize>),
}

fn grid_cmd(g: GridArgs, created: &mut Created) -> Result<ExitCode, Error> {
    let GridArgs {
        area,
        volume,
        field,
        free,
        records,
        resume,
        shard,
        cold_check,
        boundaries,
        tol,
        png,
        units,
        fem,
    } = g;
    let fem = match fem {
        (Some(level), every) => Some(sweep::FemSweep {
            level,
            every: every.unwrap_or(1),
        }),
        (None, Some(_)) => {
            return Err(Error::Infeasible(
                "--fem-every chooses the points of --fem-level; give it".into(),
            ))
        }
        (None, None) => None,
    };
    let mut u = sweep::Units::default();
    for (x, name, slot, scale) in [
        (units.0, "radius-um", &mut u.radius, 1e-6),
        (units.1, "kappa-kt", &mut u.kappa, sweep::KBT_298),
        (units.2, "rupture-mn", &mut u.rupture, 1e-3),
    ] {
        if let Some(x) = x {
            if !(x > 0.0 && x < 1e9) {
                return Err(Error::InvalidParameter {
                    name,
                    value: x,
                    allowed: "must be in (0, 1e9)".into(),
                });
            }
            *slot = x * scale;
        }
    }
    let so = sweep::SweepOptions {
        cold_check,
        fem,
        units: u,
    };
    let tol = tol.unwrap_or(1e-3);
    if !(tol > 0.0 && tol <= 0.1) {
        return Err(Error::InvalidParameter {
            name: "tol",
            value: tol,
            allowed: "must be in (0, 0.1]".into(),
        });
    }
    for (path, name) in [(&boundaries, "--boundaries"), (&png, "--png")] {
        if let Some(p) = path.as_ref().filter(|p| p.is_dir()) {
            return Err(Error::Infeasible(format!(
                "{name} {}: a directory, not a file",
                p.display()
            )));
        }
    }
    #[cfg(not(feature = "render"))]
    if png.is_some() {
        return Err(Error::Infeasible(
            "--png needs the `render` feature (built without it)".into(),
        ));
    }
    let axis = |name: &'static str, x: Option<String>, default: &str| {
        sweep::Axis::parse(name, x.as_deref().unwrap_or(default))
    };
    let grid = sweep::Grid::new(
        axis("a", area, "1.2")?,
        axis("v", volume, "0.8")?,
        axis("e", field, "0")?,
        free,
    )?;
    if grid.len() == 1 {
        return Err(Error::Infeasible(
            "a sweep needs a range: --param with --from/--to, or from:to:step for --area, \
             --volume or --field"
                .into(),
        ));
    }
    let (k, n) = shard_of(shard.as_deref())?;
    if resume && records.is_none() {
        return Err(Error::Infeasible(
            "--resume continues a --records file; give it".into(),
        ));
    }
    if let Some(path) = records.as_ref().filter(|p| p.is_dir()) {
        return Err(Error::Infeasible(format!(
            "--records {}: a directory, not a file",
            path.display()
        )));
    }
    let points = grid.shard(k, n);
    let (mut file, done) = match &records {
        Some(path) => {
            created.file(path);
            let (f, d) = sweep::prepare_file(path, &grid, resume)?;
            (Some(f), d)
        }
        None => (None, Default::default()),
    };
    let todo = points
        .iter()
        .filter(|p| !done.contains_key(&p.index))
        .count();
    eprintln!(
        "sweep: {} points ({} a × {} v × {} e){}, {} to solve{}",
        grid.len(),
        grid.a.values.len(),
        grid.v.values.len(),
        grid.e.values.len(),
        if n > 1 {
            format!(", shard {k}/{n}: {} points", points.len())
        } else {
            String::new()
        },
        todo,
        if done.is_empty() {
            String::new()
        } else {
            format!(" ({} finished points kept)", done.len())
        }
    );
    let mut table: std::collections::BTreeMap<usize, Vec<serde_json::Value>> = done
        .iter()
        .filter(|(p, _)| points.iter().any(|q| q.index == **p))
        .map(|(p, l)| (*p, l.clone()))
        .collect();
    let path_name = records
        .as_ref()
        .map_or("stdout".to_string(), |p| p.display().to_string());
    let mut sink = |lines: &[serde_json::Value]| -> Result<(), Error> {
        match file.as_mut() {
            Some(f) => sweep::append_point(f, lines).map_err(|e| Error::Io {
                path: path_name.clone(),
                source: e,
            })?,
            None => {
                for l in lines {
                    println!("{l}");
                }
            }
        }
        if let Some(p) = lines.first().and_then(|l| l["point"].as_u64()) {
            table.insert(p as usize, lines.to_vec());
        }
        Ok(())
    };
    let mut last = Instant::now();
    let mut progress = |p: &sweep::SweepProgress| {
        let v = p.last.point.values;
        match p.fem {
            Some(None) => {
                eprintln!(
                    "  {}/{} (a, v, e) = ({}, {}, {}): method (ii) at level {} ...",
                    p.done + 1,
                    p.total,
                    v[0],
                    v[1],
                    v[2],
                    fem.map_or(0, |f| f.level)
                );
                return;
            }
            Some(Some(r)) => eprintln!(
                "  {}/{} (a, v, e) = ({}, {}, {}): method (ii) {}, E = {}, {}, class {} [{:.1} s]",
                p.done,
                p.total,
                v[0],
                v[1],
                v[2],
                r["status"].as_str().unwrap_or("?"),
                r["energy"],
                r["symmetry"].as_str().unwrap_or("-"),
                r["class"].as_str().unwrap_or("-"),
                r["time_s"].as_f64().unwrap_or(0.0)
            ),
            None => {}
        }
        if last.elapsed().as_secs_f64() >= 1.0 || p.done == p.total {
            last = Instant::now();
            let rate = p.elapsed / p.solved.max(1) as f64;
            let left = rate * (p.total - p.done) as f64;
            let v = p.last.point.values;
            let what = match p.last.branches.first() {
                Some((s, _)) => format!(
                    "E = {:.8}, {}",
                    s.eval.energy,
                    sweep::class_of(s).unwrap_or_default()
                ),
                None => "no valid state".into(),
            };
            eprintln!(
                "  {}/{} (a, v, e) = ({}, {}, {}): {what}  [{:.1} s, about {left:.0} s left]",
                p.done, p.total, v[0], v[1], v[2], p.elapsed
            );
        }
    };
    let opts = pipeline::AxisymMethod::default().options();
    let t0 = Instant::now();
    let sum = sweep::run(&grid, &points, &opts, &so, &done, &mut sink, &mut progress)?;
    eprintln!(
        "sweep: {} points solved in {:.1} s ({} cold, {} warmed up from earlier points, {} \
         with a second branch, {} without a valid state{}){}",
        sum.solved,
        t0.elapsed().as_secs_f64(),
        sum.cold,
        sum.warm_up,
        sum.multi_branch,
        sum.failed,
        if so.fem.is_some() {
            format!(", {} with method (ii)", sum.fem)
        } else {
            String::new()
        },
        records
            .as_ref()
            .map_or(String::new(), |p| format!("; records in {}", p.display()))
    );
    print_class_table(&grid, &table);
    let bounds: Vec<serde_json::Value> = match &boundaries {
        None => Vec::new(),
        Some(path) => {
            let t1 = Instant::now();
            let mut last = Instant::now();
            let mut b = sweep::boundaries(&grid, &sum.states, &opts, tol, &mut |k, n| {
                if last.elapsed().as_secs_f64() >= 1.0 {
                    last = Instant::now();
                    eprintln!("  boundaries: {k}/{n} brackets bisected");
                }
            });
            // with method (ii): the symmetry-breaking line, bisected by method (ii)
            if let Some(fem) = so.fem.as_ref() {
                b.extend(sweep::fem_boundaries(
                    &grid,
                    &table,
                    &sum.states,
                    fem,
                    &opts,
                    tol,
                    &mut |k, n| {
                        eprintln!(
                            "  symmetry-breaking line: bracket {}/{n} (method (ii))",
                            k + 1
                        )
                    },
                ));
            }
            let bounds: Vec<serde_json::Value> = b.iter().map(|x| serde_json::json!(x)).collect();
            let text: String = bounds.iter().map(|x| format!("{x}\n")).collect();
            created.file(path);
            write_atomic(path, text.as_bytes())?;
            eprintln!(
                "boundaries: {} points ({} unresolved) to {tol} in {:.1} s; in {}",
                b.len(),
                b.iter().filter(|x| !x.resolved).count(),
                t1.elapsed().as_secs_f64(),
                path.display()
            );
            bounds
        }
    };
    #[cfg(not(feature = "render"))]
    let _ = bounds;
    #[cfg(feature = "render")]
    if let Some(path) = &png {
        let recs: Vec<serde_json::Value> = table.values().flatten().cloned().collect();
        let step = grid_step(&grid);
        for (ie, e) in grid.e.values.iter().enumerate() {
            let p = if grid.e.values.len() == 1 {
                path.clone()
            } else {
                path.with_extension(format!("e{ie}.png"))
            };
            let at_e: Vec<serde_json::Value> = bounds
                .iter()
                .filter(|b| (b["at"][2].as_f64().unwrap_or(f64::NAN) - e).abs() < 1e-9)
                .cloned()
                .collect();
            let canvas = flexovesicle::render::phase::render_phase_diagram(
                &format!("phase diagram at e = {e} (method (i))"),
                &recs,
                *e,
                &[(format!("boundaries, e = {e}"), at_e)],
                step,
                900,
                700,
            );
            created.file(&p);
            canvas.save_png(&p).map_err(|err| Error::Io {
                path: p.display().to_string(),
                source: err,
            })?;
            eprintln!("wrote {}", p.display());
        }
    }
    let failed = table.values().filter(|l| l[0]["class"].is_null()).count();
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The class of the lowest valid state at each point, a table per field (rows a, columns
/// v; `-` no valid state, blank: not in this run).
fn print_class_table(
    grid: &sweep::Grid,
    table: &std::collections::BTreeMap<usize, Vec<serde_json::Value>>,
) {
    for (ie, e) in grid.e.values.iter().enumerate() {
        eprintln!("class of the lowest valid state at e = {e} (rows a, columns v; - none):");
        let mut head = format!("{:>8}", "a \\ v");
        for v in &grid.v.values {
            head.push_str(&format!(" {v:>9}"));
        }
        eprintln!("{head}");
        for (ia, a) in grid.a.values.iter().enumerate() {
            let mut row = format!("{a:>8}");
            for iv in 0..grid.v.values.len() {
                let p = grid.point([ia, iv, ie]).index;
                let cell = match table.get(&p) {
                    Some(l) => l[0]["class"].as_str().unwrap_or("-").to_string(),
                    None => String::new(),
                };
                row.push_str(&format!(" {cell:>9}"));
            }
            eprintln!("{row}");
        }
    }
}

/// The smallest step of a grid's a and v axes (the boundary joining distance).
#[cfg(feature = "render")]
fn grid_step(grid: &sweep::Grid) -> f64 {
    [&grid.a.values, &grid.v.values]
        .iter()
        .flat_map(|v| v.windows(2).map(|w| (w[1] - w[0]).abs()))
        .fold(f64::INFINITY, f64::min)
        .min(1.0)
}

/// `flexovesicle sweep diagram`: the phase diagram of a sweep file with boundary files
/// drawn over it, as a PNG.
fn diagram_cmd(
    records: &Path,
    boundaries: &[PathBuf],
    field: Option<f64>,
    png: &Path,
    created: &mut Created,
) -> Result<ExitCode, Error> {
    #[cfg(not(feature = "render"))]
    {
        let _ = (records, boundaries, field, png, created);
        Err(Error::Infeasible(
            "sweep diagram needs the `render` feature (built without it)".into(),
        ))
    }
    #[cfg(feature = "render")]
    {
        let read = |p: &Path| -> Result<Vec<serde_json::Value>, Error> {
            let text = std::fs::read_to_string(p).map_err(|e| Error::Io {
                path: p.display().to_string(),
                source: e,
            })?;
            text.lines()
                .enumerate()
                .filter(|(_, l)| !l.trim().is_empty())
                .map(|(i, l)| {
                    serde_json::from_str(l).map_err(|e| Error::Parse {
                        path: p.display().to_string(),
                        line: i + 1,
                        msg: e.to_string(),
                    })
                })
                .collect()
        };
        let recs = read(records)?;
        let first = recs
            .first()
            .ok_or_else(|| Error::Infeasible(format!("{}: no records", records.display())))?;
        let sig = first["sweep_grid"]
            .as_str()
            .ok_or_else(|| Error::Infeasible(format!("{}: not a sweep file", records.display())))?;
        let grid = sweep::grid_of(sig)?;
        let e = field.unwrap_or(grid.e.values[0]);
        if !grid.e.values.iter().any(|x| (x - e).abs() < 1e-9) {
            return Err(Error::Infeasible(format!(
                "--field {e}: the sweep's fields are {:?}",
                grid.e.values
            )));
        }
        let mut sets = Vec::new();
        for b in boundaries {
            let pts = read(b)?;
            let es: Vec<String> = {
                let mut v: Vec<String> = pts
                    .iter()
                    .filter_map(|p| p["at"][2].as_f64())
                    .map(|x| x.to_string())
                    .collect();
                v.dedup();
                v
            };
            sets.push((format!("boundaries, e = {}", es.join(", ")), pts));
        }
        if png.is_dir() {
            return Err(Error::Infeasible(format!(
                "--png {}: a directory, not a file",
                png.display()
            )));
        }
        let canvas = flexovesicle::render::phase::render_phase_diagram(
            &format!("phase diagram at e = {e} (method (i))"),
            &recs,
            e,
            &sets,
            grid_step(&grid),
            900,
            700,
        );
        created.file(png);
        canvas.save_png(png).map_err(|err| Error::Io {
            path: png.display().to_string(),
            source: err,
        })?;
        eprintln!("wrote {}", png.display());
        Ok(ExitCode::SUCCESS)
    }
}

/// `flexovesicle sweep merge`: the shard files joined into one table (atomically), missing
/// and duplicate points reported; exit 1 if there are any.
fn merge_cmd(files: &[PathBuf], out: &Path, created: &mut Created) -> Result<ExitCode, Error> {
    if out.is_dir() {
        return Err(Error::Infeasible(format!(
            "--out {}: a directory, not a file",
            out.display()
        )));
    }
    let paths: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    let m = sweep::merge(&paths)?;
    let text: String = m.records.iter().map(|r| format!("{r}\n")).collect();
    created.file(out);
    write_atomic(out, text.as_bytes())?;
    let shown = |v: &[usize]| {
        let s: Vec<String> = v.iter().take(20).map(|x| x.to_string()).collect();
        format!(
            "{}{}",
            s.join(", "),
            if v.len() > 20 { ", ..." } else { "" }
        )
    };
    eprintln!(
        "merged {} files: {} of {} points ({} records) into {}",
        files.len(),
        m.grid_points - m.missing.len(),
        m.grid_points,
        m.records.len(),
        out.display()
    );
    if !m.missing.is_empty() {
        eprintln!(
            "missing points ({}): {}",
            m.missing.len(),
            shown(&m.missing)
        );
    }
    if !m.duplicates.is_empty() {
        eprintln!(
            "duplicate points ({}, the first file's records kept): {}",
            m.duplicates.len(),
            shown(&m.duplicates)
        );
    }
    Ok(if m.missing.is_empty() && m.duplicates.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Refuses bad input before any work or any file ([`Problem::validate`], an `--out` that
/// is not a directory), records the checkpoint file and `--out` directory the run may
/// create (removed again on an exit-2 path), then [`run_problem`].
fn validate_and_run(
    problem: &Problem,
    json: bool,
    out: Option<PathBuf>,
    created: &mut Created,
) -> Result<ExitCode, Error> {
    problem.validate()?;
    if let Method::Fem(FemMethod {
        checkpoint: Some(c),
        ..
    }) = &problem.method
    {
        created.file(c);
    }
    check_out_dir(&out)?;
    if let Some(d) = &out {
        created.dir(d);
    }
    run_problem(problem, json, out)
}

/// Solves `problem` through the library's entry point, writes `--out`, prints the JSON or
/// the summary; exit 0 for a converged valid equilibrium, 1 otherwise (the report is still
/// printed).
fn run_problem(problem: &Problem, json: bool, out: Option<PathBuf>) -> Result<ExitCode, Error> {
    if let Method::Axisym(_) = problem.method {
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
            eprintln!(
                "  u = 2H² + (e/2)((f·n)² − 1) is the energy density (κ/R²) of the pictures' \
                 colours and the files' u; contact = 1 marks points on the wall"
            );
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

/// `x` with `prec` decimals; a value that rounds to zero is printed without a sign
/// (`0.000`, not `-0.000`).
fn fx(x: f64, prec: usize) -> String {
    unsign_zero(format!("{x:.prec$}"))
}

/// `x` in scientific notation with `prec` decimals, unsigned when it rounds to zero.
fn ex(x: f64, prec: usize) -> String {
    unsign_zero(format!("{x:.prec$e}"))
}

/// A number as `{}` prints it (the user's own input, e.g. e), `0` for −0.
fn num(x: f64) -> String {
    unsign_zero(format!("{x}"))
}

/// Drops the minus sign of a formatted number whose digits are all zero.
fn unsign_zero(t: String) -> String {
    match t.strip_prefix('-') {
        Some(rest)
            if !rest
                .split(['e', 'E'])
                .next()
                .unwrap_or("")
                .contains(|c: char| c.is_ascii_digit() && c != '0') =>
        {
            rest.to_string()
        }
        _ => t,
    }
}

/// The status line: the status's name and, if there is one, the reason.
fn status_line(status: flexovesicle::model::Status, reason: &str) -> String {
    if reason.is_empty() {
        status_name(status)
    } else {
        format!("{} ({reason})", status_name(status))
    }
}

/// Contact intervals [from, to] (polar angles in rad from the south pole) in degrees; a
/// ring (from = to) as its one angle.
fn contact_list(contacts: &[[f64; 2]]) -> String {
    if contacts.is_empty() {
        return "none".into();
    }
    contacts
        .iter()
        .map(|c| {
            let (a, b) = (c[0].to_degrees(), c[1].to_degrees());
            if a == b {
                format!("at {}°", fx(a, 6))
            } else {
                format!("[{}°, {}°]", fx(a, 6), fx(b, 6))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The units of the summary, printed under its numbers.
const UNITS: &str =
    "units      energies in κ, σ in κ/R², P and wall pressures in κ/R³ (κ: bending rigidity, R: container radius)";

fn print_axisym(s: &AxisymSolution) {
    println!(
        "method     axisym ({})",
        if s.params.confinement == Confinement::Free {
            "free"
        } else {
            "confined"
        }
    );
    println!("status     {}", status_line(s.status, &s.reason));
    println!(
        "a, v, e    {} {} {}",
        fx(s.eval.area, 12),
        fx(s.eval.volume, 12),
        num(s.params.field)
    );
    println!(
        "energy     {}  (bending {}, flexo {}; E/8π = {})",
        fx(s.eval.energy, 12),
        fx(s.eval.bending, 12),
        fx(s.eval.flexo, 12),
        fx(s.eval.energy / (8.0 * std::f64::consts::PI), 8)
    );
    println!("sigma, P   {} {}", fx(s.sigma, 10), fx(s.pressure, 10));
    if s.eval.contacts.is_empty() {
        println!("contacts   {}", s.topology.name());
    } else {
        println!(
            "contacts   {} {}",
            s.topology.name(),
            contact_list(&s.eval.contacts)
        );
    }
    let opt = |x: Option<f64>, none: &str| x.map_or(none.to_string(), |y| ex(y, 6));
    println!(
        "reactions  pressure min {}, line force min {}, total wall force {}",
        opt(s.eval.contact_pressure_min, "none (no contact area)"),
        opt(s.eval.line_force_min, "none (no contact edge or ring)"),
        ex(s.eval.wall_force_total, 2)
    );
    println!(
        "residual   {} (max |H| on free segments {})",
        ex(s.residual, 2),
        ex(s.eval.hamiltonian_max, 2)
    );
    println!("{UNITS}");
    if s.candidates.len() > 1 {
        println!("stationary states found:");
        for c in &s.candidates {
            println!(
                "  {:<18} E = {:>14}  {}",
                c.topology,
                fx(c.energy, 8),
                status_line(c.status, &c.reason)
            );
        }
    }
}

/// The legend of the residuals of method (ii).
const RESIDUAL_LEGEND: &str = "           (residual: ‖∇E + σ∇A + P∇V + wall‖ over the normal motions the steps use, scaled by A/E_ref; tangential: the same over the tangential motions of the control points, soft modes of the mesh that are not stepped)";

/// The `self` line of a solve with the gap as a constraint (`relax --self-contact`).
fn print_self_contact(r: &flexovesicle::solve::Relaxed) {
    if let Some(gap) = r.self_gap {
        match &r.self_contact {
            Some(sc) if sc.pairs > 0 => println!(
                "self       gap d = {gap} held: {} rows pressed, pressure {} to {}, forces Σλ = {} \
                 (total {}), largest violation {} d",
                sc.pairs,
                ex(sc.pressure_min.unwrap_or(0.0), 3),
                ex(sc.pressures.iter().cloned().fold(0.0f64, f64::max), 3),
                ex(sc.force_sum, 3),
                ex(sc.force_total, 1),
                ex(r.self_violation.unwrap_or(0.0), 1)
            ),
            _ => println!("self       gap d = {gap} held: no self-contact row pressed"),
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
    println!(
        "status     {}",
        status_line(s.status, &s.reason.to_string())
    );
    println!(
        "a, v, e    {} {} {}",
        fx(r.area, 12),
        fx(r.volume, 12),
        num(s.params.field)
    );
    println!(
        "energy     {}  (bending {}, flexo {}; E/8π = {})",
        fx(r.energy, 12),
        fx(r.bending, 12),
        fx(r.flexo, 12),
        fx(r.energy / (8.0 * std::f64::consts::PI), 8)
    );
    println!("sigma, P   {} {}", fx(r.sigma, 10), fx(r.pressure, 10));
    println!(
        "residual   {} (tangential {}), {} Newton steps",
        ex(r.residual, 2),
        ex(r.tangential_residual, 2),
        r.iterations
    );
    println!("{RESIDUAL_LEGEND}");
    match &d.eigenvalues {
        Some(ev) => println!(
            "stability  lowest eigenvalues {}{}",
            ev.iter().map(|v| ex(*v, 4)).collect::<Vec<_>>().join(" "),
            if ev.first().is_some_and(|v| *v < 0.0) {
                "  (negative: a saddle)"
            } else {
                ""
            }
        ),
        None if r.self_contact.as_ref().is_some_and(|sc| sc.pairs > 0) => println!(
            "stability  not analysed (self-contact rows are pressed; the second variation with \
             their constraints is not built)"
        ),
        None => println!("stability  not computed (dense analysis up to 1000 vertices)"),
    }
    print_self_contact(r);
    if let Some(k) = d.stability_index {
        println!(
            "index      {k} ({})",
            if k == 0 { "a minimum" } else { "a saddle" }
        );
    }
    if let Some(sym) = &d.symmetry {
        let planes = match sym.mirror_planes {
            flexovesicle::surface::MirrorCount::Finite(n) => n.to_string(),
            flexovesicle::surface::MirrorCount::Infinite => "infinitely many".into(),
        };
        let axis = sym.axis.map_or("none".to_string(), |a| {
            format!("({}, {}, {})", fx(a[0], 4), fx(a[1], 4), fx(a[2], 4))
        });
        let slit = sym.slit_angle_to_field.map_or(String::new(), |t| {
            format!("; slit at {}° to the field", fx(t, 1))
        });
        println!(
            "symmetry   {} (axis {axis}, {planes} mirror planes{slit})",
            sym.group
        );
    }
    if !d.path.is_empty() {
        let events: Vec<String> = flexovesicle::pipeline::descend::path_events(&d.path)
            .iter()
            .map(|(e, i)| {
                let p = &d.path[*i].params;
                format!(
                    "{} at a = {}, v = {}, e = {}",
                    e.replace('_', " "),
                    fx(p.area, 4),
                    p.volume.map_or("free".into(), |v| fx(v, 4)),
                    p.field
                )
            })
            .collect();
        println!(
            "path       {} states before the target{}",
            d.path.len(),
            if events.is_empty() {
                String::new()
            } else {
                format!("; {}", events.join("; "))
            }
        );
    }
    if d.equilibria.len() > 1 {
        println!("equilibria {} met (lowest first):", d.equilibria.len());
        for e in &d.equilibria {
            println!(
                "           E = {}  {}  index {}  {}  from {}",
                fx(e.energy, 10),
                e.status,
                e.stability_index.map_or("—".into(), |i| i.to_string()),
                e.symmetry.as_ref().map_or("—".into(), |s| s.group.clone()),
                e.origin
            );
        }
    }
    if let Some(c) = &r.contact {
        let segs: Vec<String> = c
            .segments
            .iter()
            .map(|s| {
                format!(
                    "[{}°, {}°]",
                    fx(s[0].to_degrees(), 2),
                    fx(s[1].to_degrees(), 2)
                )
            })
            .collect();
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
                "wall       Σ forces {}, |total force| {} (volume quadrature's P ∂V_h/∂t accounts for all but {}), min pressure {}",
                ex(c.force_sum, 6),
                ex(ft, 2),
                ex(dev, 1),
                c.min_pressure().map_or("none".to_string(), |p| ex(p, 4))
            );
        }
        println!(
            "bulge      limit surface up to |x| − 1 = {} between vertices; {} Clarabel + {} active-set steps",
            ex(c.bulge, 2),
            c.cone_steps,
            c.polish_steps
        );
    }
    println!("{UNITS}");
}

#[cfg(feature = "damped")]
fn print_damped(s: &Solution, r: &flexovesicle::solve::Damped) {
    let free = s.params.confinement == Confinement::Free;
    println!(
        "method     fem, damped dynamics with fixed penalties ({}), {} vertices",
        if free { "free" } else { "confined" },
        r.positions.len()
    );
    println!("status     {}", status_line(s.status, &r.reason));
    println!(
        "a, v, e    {} {} {}",
        fx(r.area, 12),
        fx(r.volume, 12),
        num(s.params.field)
    );
    println!(
        "energy     {}  (bending {}, flexo {}; no penalty)",
        fx(r.energy, 12),
        fx(r.bending, 12),
        fx(r.flexo, 12)
    );
    println!(
        "errors     ΔA/A {}  ΔV/V {}",
        ex(r.area_error, 3),
        r.volume_error.map_or("free".to_string(), |e| ex(e, 3))
    );
    println!(
        "sigma, P   {} {}  (penalty estimates k_A ΔA/Ā², k_V ΔV/V̄²)",
        fx(r.sigma, 10),
        fx(r.pressure, 10)
    );
    println!(
        "steps      {} in {:.3} s wall (cap {} s), Δt {} → {}, γ = {}, {} restarts",
        r.steps,
        r.wall_time,
        num(r.time_cap),
        ex(r.dt[0], 3),
        ex(r.dt[1], 3),
        num(r.damping),
        r.restarts
    );
    println!(
        "residual   {}, kinetic energy {}",
        ex(r.residual, 2),
        ex(r.kinetic, 2)
    );
    if let Some(w) = &r.wall {
        println!(
            "wall       max penetration {}, {} vertices outside, Σ forces {}, |total force| {}",
            ex(w.max_penetration, 2),
            w.contact_vertices,
            ex(w.force_sum, 4),
            ex(
                (w.total_force[0].powi(2) + w.total_force[1].powi(2) + w.total_force[2].powi(2))
                    .sqrt(),
                2
            )
        );
    }
    println!("{UNITS}");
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
            "{:>6} {:>16} {:>12} {:>12} {:>14} {:>24} {:>10}",
            e,
            fx(s.eval.energy, 10),
            fx(s.sigma, 6),
            fx(s.pressure, 6),
            s.topology.name(),
            ang.join(","),
            status_name(s.status)
        );
    }
    println!("{UNITS}");
    Ok(if all_ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_number_that_rounds_to_zero_is_printed_without_a_sign() {
        assert_eq!(fx(-0.0, 12), "0.000000000000");
        assert_eq!(fx(-1e-14, 12), "0.000000000000");
        assert_eq!(fx(-0.4, 0), "0");
        assert_eq!(fx(-1e-12, 12), "-0.000000000001");
        assert_eq!(fx(-1.5, 1), "-1.5");
        assert_eq!(ex(-0.0, 2), "0.00e0");
        assert_eq!(ex(-2.5e-3, 1), "-2.5e-3");
        assert_eq!(num(-0.0), "0");
        assert_eq!(num(-1.0), "-1");
    }

    #[test]
    fn three_numeric_words_after_field_dir_become_one() {
        let words = |v: &[&str]| v.iter().map(OsString::from).collect::<Vec<_>>();
        assert_eq!(
            join_field_dir(words(&[
                "fv",
                "energy",
                "--field-dir",
                "1",
                "-2e-3",
                "0",
                "--json"
            ])),
            words(&["fv", "energy", "--field-dir=1,-2e-3,0", "--json"])
        );
        // the one-word form and fewer words reach the value parser as they are
        assert_eq!(
            join_field_dir(words(&["fv", "--field-dir", "1,0,0", "3"])),
            words(&["fv", "--field-dir", "1,0,0", "3"])
        );
        assert_eq!(
            join_field_dir(words(&["fv", "--field-dir", "1", "0", "--level", "2"])),
            words(&["fv", "--field-dir=1,0", "--level", "2"])
        );
    }
}
