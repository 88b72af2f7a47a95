//! The solution of a [`super::Problem`]: one type for both methods. How the solve ended is
//! its [`Status`] and [`Reason`] (outcomes, never errors); the equilibrium's energy parts,
//! multipliers and contact summary are named fields; what only one method has is in
//! [`Detail`].

use crate::axisym::AxisymSolution;
use crate::model::{Params, Status};
#[cfg(feature = "damped")]
use crate::solve::Damped;
use crate::solve::{EigenFailure, RelaxReason, Relaxed};
use crate::surface::Mesh;

/// Energy E/κ and its parts (no penalty or regulariser in any of them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyParts {
    /// E = bending + flexo.
    pub total: f64,
    /// `∫ 2H² dA`.
    pub bending: f64,
    /// `∫ (e/2)((f·n)² − 1) dA`.
    pub flexo: f64,
}

/// The container's reactions at a confined state (`docs/conventions.md` §2, §5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallSummary {
    /// The smallest wall reaction per unit area over the contact set (≥ 0 for a valid
    /// non-adhesive equilibrium; None without contact).
    pub pressure_min: Option<f64>,
    /// The smallest concentrated line force at contact edges and rings (method (i); None
    /// without, and for method (ii), whose wall forces are per vertex).
    pub line_force_min: Option<f64>,
    /// Norm of the summed wall force (≈ 0 at equilibrium).
    pub force_total: f64,
}

/// The state a solve ended in: what was computed, converged or not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Energy and its parts.
    pub energy: EnergyParts,
    /// Reduced area reached, A/4π.
    pub area: f64,
    /// Reduced volume reached, V/(4π/3).
    pub volume: f64,
    /// Tension σ (κ/R²): `δE + σ δA + P δV = 0`.
    pub sigma: f64,
    /// Pressure multiplier P (κ/R³); 0 when the volume is free.
    pub pressure: f64,
    /// Final optimality (method (ii)) or boundary-condition (method (i)) residual.
    pub residual: f64,
    /// Wall reactions (None for a free vesicle).
    pub wall: Option<WallSummary>,
}

/// Why a solve ended as it did (its `Display` is the `reason` of the JSON report).
#[derive(Debug, Clone, PartialEq)]
pub enum Reason {
    /// Converged, and the state is physically valid.
    Converged,
    /// Method (i)'s account of a state that is not valid (wall pulls, leaves the container,
    /// no convergence, ...).
    Axisym(String),
    /// Method (ii)'s account of how its solver stopped.
    Fem(RelaxReason),
    /// The damped-dynamics baseline's account.
    Damped(String),
    /// No stationary state was found (method (i)'s candidates all failed).
    NotFound(crate::axisym::NotFound),
    /// Method (ii) could not start: method (i) found no valid shape to revolve.
    NoStartShape(String),
    /// The growth path of `--init grow` stopped at a state that is not valid.
    GrowthPath {
        /// Its area.
        area: f64,
        /// Its field.
        field: f64,
        /// Why it is not valid.
        reason: String,
    },
    /// Method (ii)'s continuation in e stopped at `field` before the target, with the
    /// relaxation's own reason.
    FieldRamp {
        /// The field of the relaxation that failed.
        field: f64,
        /// Its reason.
        reason: RelaxReason,
    },
    /// A converged state whose stability analysis (lowest eigenvalues) broke down.
    Stability(EigenFailure),
    /// A converged state whose facing distinct parts come closer than the gap d
    /// (`Status::SelfContact`; method (ii) checks it after the solve).
    SelfContact {
        /// The gap d.
        gap: f64,
        /// The smallest distance between facing distinct parts.
        gap_min: f64,
    },
}

impl std::fmt::Display for Reason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Reason::Converged => Ok(()),
            Reason::Fem(r) => write!(f, "{r}"),
            Reason::NotFound(nf) => write!(f, "{nf}"),
            Reason::Axisym(s) | Reason::Damped(s) | Reason::NoStartShape(s) => f.write_str(s),
            Reason::GrowthPath {
                area,
                field,
                reason,
            } => write!(
                f,
                "the growth path stopped at a = {area:.6}, e = {field}: {reason}"
            ),
            Reason::FieldRamp { field, reason } => {
                write!(f, "the continuation in e stopped at e = {field}: {reason}")
            }
            Reason::Stability(s) => write!(f, "converged, but the stability analysis failed: {s}"),
            Reason::SelfContact { gap, gap_min } => write!(
                f,
                "self_contact: converged, but distinct parts of the limit surface face each \
                 other at {gap_min:.6} (measured one subdivision finer than the constraint \
                 points and between them on the limit surface), closer than the gap d = {gap} (without --self-contact the solve does \
                 not constrain the gap)"
            ),
        }
    }
}

/// Method (ii)'s detail: the mesh, the relaxed state, its stability.
#[derive(Debug, Clone)]
pub struct FemDetail {
    /// The control mesh (connectivity).
    pub mesh: Mesh,
    /// The relaxed state (control points, contact report, counters).
    pub relaxed: Relaxed,
    /// The lowest eigenvalues of the constrained Hessian (κ/R⁴), computed for a valid
    /// state only.
    pub eigenvalues: Option<Vec<f64>>,
    /// The field values method (ii) relaxed at before the target (continuation in e).
    pub ramp: Vec<f64>,
    /// The gap d of the self-contact check (docs/conventions.md §7), and the smallest
    /// distance between facing distinct parts of the relaxed limit surface below 2d (None:
    /// none that close, or not checked: a state that is not valid otherwise).
    pub gap: f64,
    /// See `gap`.
    pub gap_min: Option<f64>,
    /// The point group, mirror planes and slit orientation of a valid state
    /// (docs/conventions.md §8).
    pub symmetry: Option<crate::surface::Symmetry>,
    /// The number of negative constrained eigenvalues (rigid modes deflated).
    pub stability_index: Option<usize>,
    /// Every distinct equilibrium the solve met (the start's, and those reached by stepping
    /// off saddles or exploring), lowest first.
    pub equilibria: Vec<super::descend::Equilibrium>,
    /// The states of the growth path of `--init grow` before the target, and its events.
    pub path: Vec<super::descend::PathStep>,
    /// What the growth path started from: "spheroid" (`--init grow`, or `--init continue`
    /// where method (i) has no valid state on the path's line) or "axisym" (method (i)'s
    /// state at e = 0, `--init continue`); None without a path.
    pub path_start: Option<String>,
}

/// The damped baseline's detail.
#[cfg(feature = "damped")]
#[derive(Debug, Clone)]
pub struct DampedDetail {
    /// The control mesh.
    pub mesh: Mesh,
    /// The final state of the dynamics.
    pub damped: Damped,
}

/// What only one method has.
#[derive(Debug, Clone)]
pub enum Detail {
    /// No state (nothing was found).
    None,
    /// Method (i): the profile, its contact topology, the shooting unknowns, the candidates.
    Axisym(Box<AxisymSolution>),
    /// Method (ii) by Newton.
    Fem(Box<FemDetail>),
    /// Method (ii) by the damped baseline.
    #[cfg(feature = "damped")]
    Damped(Box<DampedDetail>),
}

/// Which method produced a solution (`method` in the JSON report).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MethodKind {
    /// Method (i), axisymmetric shooting.
    Axisym,
    /// Method (ii), finite elements.
    Fem,
}

/// The solution of a problem.
#[derive(Debug, Clone)]
pub struct Solution {
    /// The method that produced it.
    pub method: MethodKind,
    /// The parameters of the reported state (those asked for, except after a continuation
    /// in e that stopped early: then its field is where it stopped).
    pub params: Params,
    /// How the solve ended; only [`Status::Converged`] is a converged, valid equilibrium.
    pub status: Status,
    /// Why.
    pub reason: Reason,
    /// The state it ended in (None when no state was found).
    pub state: Option<Summary>,
    /// Method-specific detail.
    pub detail: Detail,
    /// Wall time and peak memory of the stages of the solve (set by
    /// [`super::solve_with`]; empty for a solution built otherwise).
    pub timings: crate::timing::Timings,
}

impl Solution {
    /// True for a converged and physically valid equilibrium.
    pub fn is_valid(&self) -> bool {
        self.status.is_valid()
    }

    /// Method (i)'s solution, if that is the method.
    pub fn axisym(&self) -> Option<&AxisymSolution> {
        match &self.detail {
            Detail::Axisym(s) => Some(s),
            _ => None,
        }
    }

    /// Method (ii)'s detail, if that is the method (Newton).
    pub fn fem(&self) -> Option<&FemDetail> {
        match &self.detail {
            Detail::Fem(d) => Some(d),
            _ => None,
        }
    }

    /// The damped baseline's detail, if that is the solver.
    #[cfg(feature = "damped")]
    pub fn damped(&self) -> Option<&DampedDetail> {
        match &self.detail {
            Detail::Damped(d) => Some(d),
            _ => None,
        }
    }

    /// The energy E/κ (None when no state was found).
    pub fn energy(&self) -> Option<f64> {
        self.state.map(|s| s.energy.total)
    }
}
