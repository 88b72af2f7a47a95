//! The problem description: what to solve (parameters), by which method (and its options),
//! from which start, in or out of the container. A value you build in code, or read from a
//! TOML or JSON file (`flexovesicle run problem.toml`); [`super::solve`] turns it into a
//! [`super::Solution`].
//!
//! ```toml
//! area = 1.2
//! volume = 0.8
//! field = -1.0
//!
//! [method]
//! kind = "fem"      # or "axisym"
//! level = 3
//! start = "axisym"  # "sphere", "axisym" or { mesh = "shape.off" }
//!
//! [method.newton]   # any field of RelaxOptions
//! tolerance = 1e-9
//! ```

use crate::axisym::{Branch, ContactMode};
use crate::error::{Error, Result};
use crate::model::{Confinement, Params};
use crate::solve::RelaxOptions;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// One equilibrium problem: the physical parameters (reduced area a = A/4π, reduced volume
/// v = V/(4π/3), field e along the unit direction f; conventions in `docs/conventions.md`
/// §1) and the method that solves it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Problem {
    /// Reduced area a = A/4π (> 0).
    pub area: f64,
    /// Reduced volume v = V/(4π/3); `None` leaves the volume free (free vesicles, method
    /// (ii) only).
    #[serde(default)]
    pub volume: Option<f64>,
    /// Field parameter e = E²R²/(Dκ) (any sign).
    #[serde(default)]
    pub field: f64,
    /// Field direction f (normalised when validated; default +z).
    #[serde(default = "z_axis")]
    pub field_dir: [f64; 3],
    /// No container (a and v are still measured against the unit sphere).
    #[serde(default)]
    pub free: bool,
    /// The method and its options (default: method (i) with its defaults).
    #[serde(default)]
    pub method: Method,
}

/// The syntax of a problem file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProblemFormat {
    /// TOML (`.toml`).
    Toml,
    /// JSON.
    Json,
}

/// A parser's message on one line (line breaks become "; ").
fn one_line(msg: &str) -> String {
    msg.trim().replace('\n', "; ")
}

fn z_axis() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

/// Which method solves the problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
// One value per run: the size difference between the variants costs nothing, and a box
// would complicate building problems in code.
#[allow(clippy::large_enum_variant)]
pub enum Method {
    /// Method (i): the axisymmetric Hamiltonian shape equations (shooting, Newton,
    /// continuation; `src/axisym/`).
    Axisym(AxisymMethod),
    /// Method (ii): finite elements on Loop subdivision surfaces (`src/solve/`).
    Fem(FemMethod),
}

impl Default for Method {
    fn default() -> Self {
        Method::Axisym(AxisymMethod::default())
    }
}

/// Options of method (i).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AxisymMethod {
    /// Contact model of a confined vesicle (default: the true non-adhesive contact set).
    pub contact: ContactMode,
    /// Free-vesicle branch (default: the lowest energy found). Confined vesicles have none.
    pub branch: Option<Branch>,
    /// Integrator tolerance, relative and absolute per step, in (0, 1e-3) (default 1e-12).
    pub rtol: f64,
    /// Gap d between distinct parts of the membrane, mid-surface to mid-surface, in
    /// container radii, in (0, [`MAX_GAP`]] (default 0.01; docs/conventions.md §7): a state
    /// whose distinct parts come closer is not valid (`self_contact`).
    pub gap: f64,
}

/// Largest gap d accepted (container radii): a tenth of the container radius, far above a
/// bilayer's thickness in any container the model describes; a larger d leaves no room
/// for an invagination in the container.
pub const MAX_GAP: f64 = 0.1;

/// The most softest modes `explore` steps along.
pub const MAX_EXPLORE: usize = 20;

/// The largest `explore` amplitude (container radii).
pub const MAX_EXPLORE_AMPLITUDE: f64 = 0.5;

/// `Ok` for a gap d in (0, [`MAX_GAP`]].
fn check_gap(gap: f64) -> Result<()> {
    if gap > 0.0 && gap <= MAX_GAP {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: "gap",
            value: gap,
            allowed: format!("must be in (0, {MAX_GAP}]"),
        })
    }
}

impl Default for AxisymMethod {
    fn default() -> Self {
        AxisymMethod {
            contact: ContactMode::Auto,
            branch: None,
            rtol: 1e-12,
            gap: crate::axisym::gap::DEFAULT_GAP,
        }
    }
}

/// The start shape of method (ii).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// A sphere of the requested area (free); in the container the sphere of radius 0.98,
    /// the augmented Lagrangian then brings area and volume to their targets.
    Sphere,
    /// Method (i)'s equilibrium at the same parameters, revolved into a mesh graded by
    /// curvature (needs a volume). Where the mesh does not resolve it, the start is taken
    /// at e = ±1 and method (ii) is continued in e to the target.
    Axisym,
    /// Without method (i): the oblate spheroid of the target's volume, grown at that volume
    /// to the target area and then brought to the target field, each state an equilibrium
    /// of its own parameters (needs a volume; pipeline::descend::grow_path).
    Grow,
    /// Method (i) where it has a valid state on the growth path's line in (a, v) at e = 0
    /// (the target's (a, v) first, then back along the line), revolved and continued by
    /// method (ii) along the rest of the path to the target; the spheroid of
    /// [`Start::Grow`] where method (i) has none (needs a volume).
    Continue,
    /// A control mesh from a file (OFF, OBJ or PLY).
    Mesh(PathBuf),
}

/// The solver of method (ii).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FemSolver {
    /// Augmented Lagrangian with Newton steps on the exact Hessian.
    Newton,
    /// The paper's damped Newtonian dynamics with fixed penalties (a baseline; stops at
    /// `time_cap`).
    Damped,
}

/// Options of method (ii).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FemMethod {
    /// Mesh level: icosphere connectivity with 10·4^L + 2 vertices, 1..=7 (default 3).
    pub level: usize,
    /// Start shape (default: [`Start::Axisym`] with a volume, [`Start::Sphere`] without).
    pub start: Option<Start>,
    /// Solver (default Newton).
    pub solver: FemSolver,
    /// The Newton solver's options (tolerances, penalties, shifts, step limits, checkpoint
    /// interval; defaults of [`RelaxOptions`]). Its `lbfgs_iterations` is overridden by
    /// `lbfgs`.
    pub newton: RelaxOptions,
    /// L-BFGS warm-up iterations before Newton, free vesicles only (default: 20 from a
    /// sphere, 0 otherwise).
    pub lbfgs: Option<u64>,
    /// Write the solver state to this file every `newton.checkpoint_every` Newton steps
    /// (atomically).
    pub checkpoint: Option<PathBuf>,
    /// Continue from a checkpoint written for the same parameters and level: the result is
    /// the one the uninterrupted run gives.
    pub resume: Option<PathBuf>,
    /// Wall-clock cap in seconds of the damped baseline (default 60; damped only).
    pub time_cap: Option<f64>,
    /// Lowest eigenvalues of the constrained Hessian to report after a converged solve
    /// (default 6; 0: no stability analysis).
    pub eigenvalues: usize,
    /// Gap d between distinct parts of the membrane, in (0, [`MAX_GAP`]] (default 0.01;
    /// docs/conventions.md §7): a relaxed state whose facing distinct parts come closer is
    /// not valid (`self_contact`). Checked after the solve; a constraint of it only with
    /// `newton.self_contact_gap` (`relax --self-contact`).
    pub gap: f64,
    /// From a saddle (stability index > 0), step along each unstable mode and relax to a
    /// lower state (default true; pipeline::descend).
    pub descend: bool,
    /// From a minimum, also step along this many softest modes looking for lower states
    /// (default 0).
    pub explore: usize,
    /// The amplitude of the `explore` steps (container radii, default 0.05).
    pub explore_amplitude: f64,
}

impl Default for FemMethod {
    fn default() -> Self {
        FemMethod {
            level: 3,
            start: None,
            solver: FemSolver::Newton,
            newton: RelaxOptions::default(),
            lbfgs: None,
            checkpoint: None,
            resume: None,
            time_cap: None,
            eigenvalues: 6,
            gap: crate::axisym::gap::DEFAULT_GAP,
            descend: true,
            explore: 0,
            explore_amplitude: 0.05,
        }
    }
}

/// Largest mesh level of method (ii) (and of the command line's `--level` options): the
/// one constant to change when a larger level becomes practical.
pub const MAX_LEVEL: usize = 7;

/// Largest number of Newton steps (`newton.max_iterations`) and of Newton steps between
/// checkpoints (`newton.checkpoint_every`) a problem may ask for.
pub const MAX_NEWTON_STEPS: usize = 100_000;

/// Largest number of multiplier updates (`newton.max_outer_iterations`).
pub const MAX_MULTIPLIER_UPDATES: usize = 10_000;

/// Largest number of L-BFGS warm-up iterations (`lbfgs`).
pub const MAX_LBFGS: u64 = 10_000;

/// Largest wall-clock cap of the damped baseline (`time_cap`), in seconds: one day (its
/// step limit, 10⁷ steps, would otherwise let it run for hours).
pub const MAX_TIME_CAP: f64 = 86_400.0;

/// Largest number of eigenvalues of the stability analysis (`eigenvalues`).
pub const MAX_EIGENVALUES: usize = 100;

/// `Err` naming `name` when `value > max`.
fn at_most(name: &'static str, value: f64, max: f64) -> Result<()> {
    if value > max {
        return Err(Error::InvalidParameter {
            name,
            value,
            allowed: format!("must be ≤ {max}"),
        });
    }
    Ok(())
}

impl Problem {
    /// Method (i) at (a, v, e) in the container, with its default options.
    pub fn axisym(area: f64, volume: f64, field: f64) -> Problem {
        Problem {
            area,
            volume: Some(volume),
            field,
            field_dir: z_axis(),
            free: false,
            method: Method::Axisym(AxisymMethod::default()),
        }
    }

    /// Method (ii) at (a, v, e) on a mesh of `level`, in the container, with its default
    /// options.
    pub fn fem(area: f64, volume: Option<f64>, field: f64, level: usize) -> Problem {
        Problem {
            area,
            volume,
            field,
            field_dir: z_axis(),
            free: false,
            method: Method::Fem(FemMethod {
                level,
                ..FemMethod::default()
            }),
        }
    }

    /// The same problem without the container.
    pub fn unconfined(self) -> Problem {
        Problem { free: true, ..self }
    }

    /// Confined or free.
    pub fn confinement(&self) -> Confinement {
        if self.free {
            Confinement::Free
        } else {
            Confinement::Confined
        }
    }

    /// Reads a problem from a TOML (`.toml`) or JSON (any other extension) file.
    ///
    /// Errors: the file cannot be read; it is not UTF-8 text; it does not parse (the
    /// message names the line); unknown keys.
    pub fn from_file(path: &std::path::Path) -> Result<Problem> {
        let bytes = std::fs::read(path).map_err(|e| Error::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        let format = if path.extension().is_some_and(|x| x == "toml") {
            ProblemFormat::Toml
        } else {
            ProblemFormat::Json
        };
        Problem::parse(&bytes, format, &path.display().to_string())
    }

    /// Parses the bytes of a problem file in `format` (`name` is used in error messages).
    ///
    /// Errors: [`Error::Parse`] with the line: not UTF-8 text, not TOML / JSON, unknown
    /// keys, values of the wrong type.
    pub fn parse(bytes: &[u8], format: ProblemFormat, name: &str) -> Result<Problem> {
        let line_of = |at: usize| {
            bytes[..at.min(bytes.len())]
                .iter()
                .filter(|&&c| c == b'\n')
                .count()
                + 1
        };
        let text = std::str::from_utf8(bytes).map_err(|e| Error::Parse {
            path: name.to_string(),
            line: line_of(e.valid_up_to()),
            msg: format!(
                "not a text file: byte {} is not UTF-8 text",
                e.valid_up_to()
            ),
        })?;
        match format {
            ProblemFormat::Toml => toml::from_str(text).map_err(|e| Error::Parse {
                path: name.to_string(),
                line: e.span().map_or(0, |s| line_of(s.start)),
                msg: one_line(e.message()),
            }),
            ProblemFormat::Json => serde_json::from_str(text).map_err(|e| Error::Parse {
                path: name.to_string(),
                line: e.line(),
                msg: one_line(&e.to_string()),
            }),
        }
    }

    /// The validated physical parameters, and every option checked against its range and
    /// against the others (conflicting options are refused, not ignored).
    ///
    /// Errors: [`Error::InvalidParameter`] naming the value and its range, or
    /// [`Error::Infeasible`] naming the conflict.
    pub fn validate(&self) -> Result<Params> {
        if let Method::Fem(m) = &self.method {
            if m.solver == FemSolver::Newton && m.time_cap.is_some() {
                return Err(Error::Infeasible(
                    "--time-cap applies to --method damped only".into(),
                ));
            }
            if let Some(t) = m.time_cap {
                if !(t > 0.0 && t <= MAX_TIME_CAP) {
                    return Err(Error::InvalidParameter {
                        name: "time-cap",
                        value: t,
                        allowed: format!(
                            "the wall-clock cap must be in (0, {MAX_TIME_CAP}] seconds"
                        ),
                    });
                }
            }
            if m.solver == FemSolver::Damped && m.resume.is_some() {
                return Err(Error::Infeasible(
                    "--resume continues a Newton run; the damped baseline has no checkpoints"
                        .into(),
                ));
            }
            if m.resume.is_some() && m.start.is_some() {
                return Err(Error::Infeasible(
                    "--resume takes the shape from the checkpoint; --init would be ignored".into(),
                ));
            }
            if m.checkpoint.is_some() && m.newton.checkpoint_every == 0 {
                return Err(Error::InvalidParameter {
                    name: "checkpoint-every",
                    value: 0.0,
                    allowed: "a checkpoint file needs an interval of at least 1 Newton step".into(),
                });
            }
            if !self.free && m.lbfgs.is_some_and(|n| n > 0) {
                return Err(Error::Infeasible(
                    "--lbfgs is a warm-up of free vesicles (--free); a confined one starts \
                     with Newton steps"
                        .into(),
                ));
            }
            m.newton.validate()?;
            let n = &m.newton;
            at_most(
                "max_iterations",
                n.max_iterations as f64,
                MAX_NEWTON_STEPS as f64,
            )?;
            at_most(
                "checkpoint-every",
                n.checkpoint_every as f64,
                MAX_NEWTON_STEPS as f64,
            )?;
            at_most(
                "max_outer_iterations",
                n.max_outer_iterations as f64,
                MAX_MULTIPLIER_UPDATES as f64,
            )?;
            at_most("lbfgs", n.lbfgs_iterations as f64, MAX_LBFGS as f64)?;
            at_most("lbfgs", m.lbfgs.unwrap_or(0) as f64, MAX_LBFGS as f64)?;
            at_most("eigenvalues", m.eigenvalues as f64, MAX_EIGENVALUES as f64)?;
            check_gap(m.gap)?;
            at_most("explore", m.explore as f64, MAX_EXPLORE as f64)?;
            if !(m.explore_amplitude > 0.0 && m.explore_amplitude <= MAX_EXPLORE_AMPLITUDE) {
                return Err(Error::InvalidParameter {
                    name: "explore_amplitude",
                    value: m.explore_amplitude,
                    allowed: format!("must be in (0, {MAX_EXPLORE_AMPLITUDE}] (container radii)"),
                });
            }
            if m.explore > 0 && m.eigenvalues == 0 {
                return Err(Error::Infeasible(
                    "--explore steps along the softest modes of the stability analysis; it                      needs --eigenvalues > 0"
                        .into(),
                ));
            }
        }
        if let Method::Axisym(m) = &self.method {
            if !(m.rtol > 0.0 && m.rtol < 1e-3) {
                return Err(Error::InvalidParameter {
                    name: "rtol",
                    value: m.rtol,
                    allowed: "must be in (0, 1e-3)".into(),
                });
            }
            check_gap(m.gap)?;
            if self.free && m.contact == ContactMode::Cap {
                return Err(Error::Infeasible(
                    "--contact cap is the paper's model of a confined vesicle; a free one \
                     (--free) has no wall"
                        .into(),
                ));
            }
            if !self.free && m.branch.is_some() {
                return Err(Error::Infeasible(
                    "--branch selects a free-vesicle branch; a confined vesicle has none (use \
                     --free)"
                        .into(),
                ));
            }
        }
        let p = Params::with_direction(
            self.area,
            self.volume,
            self.field,
            self.field_dir,
            self.confinement(),
        )?;
        match &self.method {
            Method::Axisym(_) => {
                if self.volume.is_none() {
                    return Err(Error::Infeasible(
                        "method (i) needs a volume (--volume)".into(),
                    ));
                }
            }
            Method::Fem(m) => {
                if !(1..=MAX_LEVEL).contains(&m.level) {
                    return Err(Error::InvalidParameter {
                        name: "level",
                        value: m.level as f64,
                        allowed: format!("mesh levels are 1..={MAX_LEVEL}"),
                    });
                }
            }
        }
        Ok(p)
    }
}
