//! Method (ii): equilibrium shapes on Loop-subdivision surfaces by true constrained
//! minimisation (docs/conventions.md §3, layer 4).
//!
//! - [`relax()`] / [`Relaxer`]: free vesicles at fixed area (and optionally volume) in a
//!   field, by an augmented Lagrangian ([`augmented`]) with Newton inner iterations on the
//!   exact sparse Hessian (faer LDLᵀ with an inertia check, proximal shift, Woodbury for the
//!   penalty's rank-m part, rigid modes projected out). Steps move the control points along
//!   their limit normals by default ([`Motion::Normal`]); [`Motion::Full`] uses all 3#V
//!   coordinates.
//! - [`Relaxer::lowest_eigenvalues`]: stability of a relaxed state (dense up to
//!   [`relax::DENSE_EIGEN_VERTICES`] vertices, above by shift-invert Lanczos on the sparse
//!   LDLᵀ).
//! - [`Relaxed::json`]: the `relax --json` object (docs/conventions.md §5 keys).
//! - [`start`]: starting shapes (sphere, spheroid, revolved axisymmetric profile).
//! - [`relax_damped`] ([`damped`]): the paper's method as a baseline on the same
//!   discretisation — damped Newtonian dynamics with fixed area / volume penalties and a soft
//!   container, stopped at a wall-clock cap; for timing comparisons, not for results.
//! - In the container ([`relax()`] with a confined [`crate::model::Params`]): Clarabel
//!   ([`container`]: one second-order cone per vertex limit point) chooses the contact set
//!   when it may change, an active-set Newton on the KKT system takes the steps
//!   ([`contact`]: stencils, forces, polar angles); [`ContactReport`] holds the wall forces.
//!   While the vesicle touches the wall the rigid translation is a step variable too, so
//!   the total wall force balances (to the volume quadrature's net pressure force).
//! - [`RelaxState`]: the solver's iterate; checkpoints and resume ([`Relaxer::relax_with`]).
//! - [`constraint`]: the [`ConstraintSet`] trait the solver talks to; the container wall
//!   ([`contact::Wall`]) is its one implementation.
//! - [`warmup`]: the argmin L-BFGS warm-up.
//!
//! - [`self_contact`]: the self-contact constraint set (rows, chained Hessians, continuous
//!   collision check, start checks, report numbers; docs/conventions.md §7), and
//!   [`self_term`]: the same rows as a Powell–Hestenes–Rockafellar term of Φ, opt-in
//!   ([`RelaxOptions::self_contact_gap`]).
//!
//! Not here yet: surface–surface self-contact rows (the rows sample one side at the fine
//! limit points), full (tangential) motion in the container.
//!
//! No I/O here: progress goes to an optional observer closure.

/// `Ok` if `v` is finite and > 0, else the option's error (shared by the solvers' option
/// checks).
pub(crate) fn positive_option(name: &'static str, v: f64) -> crate::error::Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(crate::error::Error::InvalidParameter {
            name,
            value: v,
            allowed: "must be a finite number > 0".into(),
        })
    }
}

pub mod augmented;
pub mod constraint;
pub mod contact;
pub mod container;
#[cfg(feature = "damped")]
pub mod damped;
mod linalg;
pub mod relax;
pub mod self_contact;
pub mod self_smooth;
pub mod self_term;
pub mod start;
pub mod warmup;

pub use augmented::{AugmentedLagrangian, Quantity};
pub use constraint::ConstraintSet;
#[cfg(feature = "damped")]
pub use damped::{relax_damped, Damped, DampedOptions, DampedSample, DampedStatus, DampedWall};
pub use relax::{
    lumped_areas, relax, rigid_modes, ContactReport, ContactSolver, EigenFailure, EigenOutcome,
    EigenPair, EigenPairOutcome, FieldPath, Motion, Progress, RelaxOptions, RelaxReason,
    RelaxState, Relaxed, Relaxer, AUTO_IPM_UNKNOWNS, CHECKPOINT_VERSION, CHECKPOINT_WALL_TOLERANCE,
    DENSE_EIGEN_VERTICES,
};
