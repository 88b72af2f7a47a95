//! What the 3D solver reports: [`Progress`] after every Newton step, the relaxed state
//! [`Relaxed`] with its [`ContactReport`] in the container, and why the run ended
//! ([`RelaxReason`], beside the [`Status`]). Outcomes, not errors: a run that misses the
//! tolerances or breaks down numerically still returns a `Relaxed`.

use super::state::FROZEN_STEPS;
use super::Motion;
use crate::model::Status;
use crate::solve::warmup::Warmup;

/// Smallest field step of [`super::Relaxer::relax_in_field`]: an attempt that fails at a
/// smaller step once halved ends the continuation.
pub const MIN_FIELD_STEP: f64 = 0.05;

/// Newton steps of an attempt of [`super::Relaxer::relax_in_field`] whose field step could
/// still be halved (converged relaxations from a nearby state take 10–60).
pub const FIELD_ATTEMPT_STEPS: usize = 100;

/// Outcome of [`super::Relaxer::relax_in_field`].
#[derive(Debug, Clone)]
pub struct FieldPath {
    /// The relaxation at the target, or at the field where the continuation stopped (not
    /// valid then).
    pub relaxed: Relaxed,
    /// The field of `relaxed`: the target unless the continuation stopped before it.
    pub field: f64,
    /// The fields of the valid states before `relaxed`, in order (the start field first).
    pub taken: Vec<f64>,
    /// The fields of the attempts that failed and were retried at half the step.
    pub failed: Vec<f64>,
}

/// One line of progress, passed to the observer after every Newton step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Newton steps so far.
    pub iteration: usize,
    /// Multiplier updates so far.
    pub outer: usize,
    /// Energy E (no penalty or regulariser).
    pub energy: f64,
    /// Scaled optimality residual with the current multipliers.
    pub residual: f64,
    /// Relative area error.
    pub area_error: f64,
    /// Relative volume error (0 when the volume is free).
    pub volume_error: f64,
    /// Current σ.
    pub sigma: f64,
    /// Current P.
    pub pressure: f64,
    /// Proximal shift τ of the last step.
    pub shift: f64,
    /// Line-search step length of the last step.
    pub step: f64,
    /// Vertices in contact with the container (multiplier > 0).
    pub contacts: usize,
    /// The contact set is fixed (active-set Newton) rather than chosen by Clarabel.
    pub polishing: bool,
}

/// A relaxed shape.
#[derive(Debug, Clone)]
pub struct Relaxed {
    /// Control points `#V × 3`.
    pub positions: Vec<[f64; 3]>,
    /// Energy E/κ = bending + flexo (no penalty or regulariser).
    pub energy: f64,
    /// `∫ 2H² dA`.
    pub bending: f64,
    /// `∫ (e/2)((f·n)² − 1) dA`.
    pub flexo: f64,
    /// Reduced area reached, A/4π.
    pub area: f64,
    /// Reduced volume reached, V/(4π/3).
    pub volume: f64,
    /// Tension σ (κ/R²): `∇E + σ∇A + P∇V = 0`.
    pub sigma: f64,
    /// Pressure multiplier P (κ/R³); 0 when the volume is free.
    pub pressure: f64,
    /// Final scaled optimality residual (its normal components for [`Motion::Normal`]).
    pub residual: f64,
    /// Scaled norm of the tangential components of the optimality residual (the soft
    /// modes of the control points).
    pub tangential_residual: f64,
    /// The step space used.
    pub motion: Motion,
    /// |A − Ā|/Ā.
    pub area_error: f64,
    /// |V − V̄|/V̄ (None when the volume is free).
    pub volume_error: Option<f64>,
    /// Newton steps.
    pub iterations: usize,
    /// Multiplier updates.
    pub outer_iterations: usize,
    /// Numeric Cholesky factorisations (including rejected shifts).
    pub factorizations: usize,
    /// Container contact (None for a free vesicle).
    pub contact: Option<ContactReport>,
    /// The L-BFGS warm-up, if one ran.
    pub warmup: Option<Warmup>,
    /// Face pairs of the limit surface's proxy that cross each other
    /// ([`crate::surface::self_intersections`]); a converged state with any is reported as
    /// [`Status::SelfIntersecting`].
    pub self_intersections: usize,
    /// The self-contact forces and pressures of the solve's self-contact rows (None
    /// without self-contact as a constraint, [`super::RelaxOptions::self_contact_gap`]).
    pub self_contact: Option<crate::solve::self_contact::SelfContactReport>,
    /// The gap d of the self-contact constraint (None: not a constraint).
    pub self_gap: Option<f64>,
    /// The largest relative gap violation `max(0, d − dist)/d` on the rows.
    pub self_violation: Option<f64>,
    /// The pressed self-contact rows at the state: each row's force `λ_p > 0` and its
    /// constraint (the stability analysis holds them as equalities and adds their
    /// curvature `λ_p ∇²c_p`, [`super::Relaxer::lowest_eigenvalues`]).
    pub self_rows: Vec<(f64, crate::solve::self_smooth::SmoothRow)>,
    /// How the solve ended (only `Converged` meets the tolerances).
    pub status: Status,
    /// Why it stopped (its `Display` is the text of the JSON `reason`).
    pub reason: RelaxReason,
}

/// The container's reactions at a relaxed confined state (module [`crate::solve::contact`]).
#[derive(Debug, Clone)]
pub struct ContactReport {
    /// Wall force magnitude λ_k on every vertex limit point (κ/R; 0 off contact); the
    /// force is `−λ_k p_k`, inward.
    pub forces: Vec<f64>,
    /// Contact pressure `λ_k / m_k` per vertex (κ/R³).
    pub pressures: Vec<f64>,
    /// `|p_k|` of every vertex limit point.
    pub radii: Vec<f64>,
    /// Total wall force `−Σ λ_k p_k` (≈ 0 at equilibrium, to discretisation accuracy).
    pub total_force: [f64; 3],
    /// `Σ λ_k` (the scale for `total_force`).
    pub force_sum: f64,
    /// `P ∂V_h/∂t = P Σ_i ∇_{x_i} V_h` (κ/R): the net force of the pressure on the discrete
    /// volume, nonzero only because the volume quadrature is not exactly translation
    /// invariant (`∫ n dA ≠ 0` under quadrature). The solver steps along rigid translations
    /// while the vesicle touches the wall, so stationarity under them gives
    /// `total_force = volume_force` (to the residual): the total wall force vanishes up to
    /// this quadrature error.
    pub volume_force: [f64; 3],
    /// Number of vertices in contact.
    pub contact_vertices: usize,
    /// Lumped area of the contact vertices over the total area.
    pub contact_fraction: f64,
    /// Contact segments as polar angles `[θ_min, θ_max]` of the contact vertices (radians,
    /// from the south pole of the field direction).
    pub segments: Vec<[f64; 2]>,
    /// Largest `|x| − 1` of the limit surface at the quadrature points (the bulge between
    /// constrained vertex limit points: a discretisation error).
    pub bulge: f64,
    /// Clarabel subproblem steps and active-set Newton steps taken.
    pub cone_steps: usize,
    /// Active-set Newton steps.
    pub polish_steps: usize,
}

impl ContactReport {
    /// The smallest pressure over the contact vertices (None without contact).
    pub fn min_pressure(&self) -> Option<f64> {
        self.pressures
            .iter()
            .zip(&self.forces)
            .filter(|(_, f)| **f > 0.0)
            .map(|(p, _)| *p)
            .reduce(f64::min)
    }
}

/// Why [`super::Relaxer::relax_with`] stopped; `Display` gives the words of the JSON
/// `reason` (empty for a converged run).
#[derive(Debug, Clone, PartialEq)]
pub enum RelaxReason {
    /// Every tolerance met.
    Converged,
    /// The energy or the optimality residual is not finite (`Status::NumericalError`).
    NonFinite,
    /// [`FROZEN_STEPS`] Newton steps without progress (`Status::Stalled`).
    Frozen {
        /// Scaled optimality residual.
        residual: f64,
        /// Largest relative constraint error.
        constraint_error: f64,
        /// Vertices in contact.
        contacts: usize,
        /// What held the iteration.
        cause: FrozenCause,
    },
    /// No descent step with a proximal shift up to the largest allowed (`Status::Stalled`).
    NoDescent {
        /// `RelaxOptions::shift_max`.
        shift_max: f64,
        /// Scaled optimality residual.
        residual: f64,
        /// Largest relative constraint error.
        constraint_error: f64,
    },
    /// The Newton step limit (`Status::MaxIterations`).
    NewtonLimit {
        /// Newton steps taken.
        iterations: usize,
        /// Scaled optimality residual.
        residual: f64,
        /// Largest relative constraint error.
        constraint_error: f64,
        /// Largest distance of a constraint point outside (`|x| − 1` for the wall).
        outside: f64,
    },
    /// The multiplier update limit (`Status::MaxIterations`).
    MultiplierLimit {
        /// Multiplier updates made.
        updates: usize,
        /// Largest relative constraint error.
        constraint_error: f64,
    },
    /// Converged, but the limit surface crosses itself (`Status::SelfIntersecting`).
    SelfIntersecting {
        /// Crossing face pairs of the surface's proxy.
        pairs: usize,
    },
    /// A computation inside the solve failed after it started (`Status::NumericalError`):
    /// an energy evaluation or a Hessian assembly or analysis.
    Breakdown {
        /// What failed.
        stage: Stage,
        /// Its error message.
        message: String,
    },
}

/// The part of a Newton step that broke down ([`RelaxReason::Breakdown`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The energy, constraints and gradients at an accepted iterate.
    Evaluation,
    /// The sparse Hessian of Φ.
    Hessian,
    /// The symbolic analysis of the step space with the rigid translation.
    Analysis,
}

/// What held a frozen run ([`RelaxReason::Frozen`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrozenCause {
    /// On a fixed contact set, the residual within 10× the gradient's rounding bound.
    RoundingFloor {
        /// The rounding bound `ε‖|H|ℓ‖` on the residual's scale.
        floor: f64,
    },
    /// On a fixed contact set, far above the rounding bound: blocked steps.
    Blocked {
        /// The rounding bound `ε‖|H|ℓ‖` on the residual's scale.
        floor: f64,
    },
    /// On a fixed contact set, before any Hessian was assembled.
    FixedSet,
    /// The contact set changes from step to step.
    Unsettled,
    /// A free vesicle (no container, so no contact set): the steps stopped lowering the
    /// energy above the tolerance.
    NoWall,
    /// In the container with no contact point active at the last step: the steps stopped
    /// lowering the energy above the tolerance.
    NoContact,
}

impl std::fmt::Display for FrozenCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            FrozenCause::RoundingFloor { floor: fl } => write!(
                f,
                "with the contact set fixed; the gradient's rounding bound \
                 ε‖|H|ℓ‖ is {fl:.1e} on the same scale, so the residual is \
                 at or near the rounding floor of this mesh"
            ),
            FrozenCause::Blocked { floor: fl } => write!(
                f,
                "with the contact set fixed, far above the gradient's rounding \
                 bound ε‖|H|ℓ‖ = {fl:.1e}: the steps are blocked (at the wall \
                 or by the line search)"
            ),
            FrozenCause::FixedSet => write!(f, "with the contact set fixed"),
            FrozenCause::Unsettled => write!(f, "the contact set does not settle"),
            FrozenCause::NoWall => write!(
                f,
                "a free vesicle has no contact set; the Newton steps no longer lower the \
                 energy while the residual stays above the tolerance"
            ),
            FrozenCause::NoContact => write!(
                f,
                "no contact point is active; the Newton steps no longer lower the energy \
                 while the residual stays above the tolerance"
            ),
        }
    }
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Stage::Evaluation => "the energy evaluation",
            Stage::Hessian => "the Hessian assembly",
            Stage::Analysis => "the symbolic analysis of the translated step space",
        })
    }
}

impl std::fmt::Display for RelaxReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RelaxReason::Converged => Ok(()),
            RelaxReason::NonFinite => write!(f, "non-finite energy or gradient"),
            RelaxReason::Frozen {
                residual: res,
                constraint_error: vmax,
                contacts: n_contact,
                cause: why,
            } => write!(
                f,
                "no progress in {FROZEN_STEPS} Newton steps (energy unchanged, residual {res:.3e}, constraint error {vmax:.3e}, {n_contact} contact points): {why}"
            ),
            RelaxReason::NoDescent {
                shift_max,
                residual: res,
                constraint_error: vmax,
            } => write!(
                f,
                "no descent step with proximal shift up to {shift_max:.1e}: residual {res:.3e}, constraint error {vmax:.3e}"
            ),
            RelaxReason::NewtonLimit {
                iterations: newton,
                residual: res,
                constraint_error: vmax,
                outside,
            } => write!(
                f,
                "{newton} Newton steps: residual {res:.3e}, constraint error {vmax:.3e}, largest |x| − 1 of a limit point {outside:.3e}"
            ),
            RelaxReason::MultiplierLimit {
                updates: outer,
                constraint_error: vmax,
            } => write!(f, "{outer} multiplier updates: constraint error {vmax:.3e}"),
            RelaxReason::SelfIntersecting {
                pairs: self_intersections,
            } => write!(
                f,
                "converged, but the limit surface crosses itself: {self_intersections} face \
                 pairs of its proxy (the once-subdivided mesh through its limit points) \
                 intersect"
            ),
            RelaxReason::Breakdown { stage, message } => {
                write!(f, "{stage} failed during the solve: {message}")
            }
        }
    }
}

/// As its `Display` text (the JSON `reason`).
impl serde::Serialize for RelaxReason {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The JSON `reason` texts are those of the solver before the reasons were typed.
    #[test]
    fn reasons_read_as_before() {
        let r = RelaxReason::NewtonLimit {
            iterations: 300,
            residual: 1.25e-7,
            constraint_error: 3e-11,
            outside: 0.0,
        };
        assert_eq!(
            r.to_string(),
            "300 Newton steps: residual 1.250e-7, constraint error 3.000e-11, largest |x| − 1 of a limit point 0.000e0"
        );
        let f = RelaxReason::Frozen {
            residual: 2e-8,
            constraint_error: 1e-12,
            contacts: 44,
            cause: FrozenCause::RoundingFloor { floor: 5.3e-9 },
        };
        assert_eq!(
            f.to_string(),
            "no progress in 10 Newton steps (energy unchanged, residual 2.000e-8, constraint error 1.000e-12, 44 contact points): with the contact set fixed; the gradient's rounding bound ε‖|H|ℓ‖ is 5.3e-9 on the same scale, so the residual is at or near the rounding floor of this mesh"
        );
        assert_eq!(RelaxReason::Converged.to_string(), "");
        assert_eq!(
            serde_json::to_value(RelaxReason::NonFinite).unwrap(),
            serde_json::json!("non-finite energy or gradient")
        );
    }
}
