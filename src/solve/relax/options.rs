//! The options of the 3D solver ([`super::Relaxer::relax_with`]): the step space
//! ([`Motion`]) and the tolerances, penalties, shifts and limits of the augmented
//! Lagrangian with Newton inner steps ([`RelaxOptions`]), validated once.

use crate::error::{Error, Result};

/// Which motions of the control points a Newton step may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Motion {
    /// Every step moves each control point along its vertex's limit normal (recomputed at
    /// every iterate): one unknown per vertex. Converged means the *normal* components of
    /// the optimality residual vanish; the tangential ones (soft modes of the control
    /// points, a discretisation effect) are reported in `tangential_residual`. The
    /// stationary shape depends on the start's vertex distribution at the level of the
    /// discretisation error. Default: with unrestricted motion the minimiser can drift
    /// tangentially into distorted control meshes whose quadrature underestimates the
    /// bending energy (observed at v = 0.8).
    Normal,
    /// Every coordinate of every control point (`3#V` unknowns): the discrete problem as
    /// it is; converged means the full residual vanishes.
    Full,
}

/// Which solver finds the working contact set when it has to change (the convex
/// subproblem of [`super::active_set`]; docs/conventions.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactSolver {
    /// Clarabel below [`AUTO_IPM_UNKNOWNS`] unknowns, the interior-point method of
    /// [`super::cone_ipm`] from there on (where Clarabel's sequential LDLᵀ dominates the run).
    #[default]
    Auto,
    /// Clarabel at every size.
    Clarabel,
    /// The interior-point method on the solver's own supernodal LDLᵀ at every size.
    InteriorPoint,
}

/// The size (unknowns of the normal step space) from which [`ContactSolver::Auto`] uses the
/// interior-point method.
pub const AUTO_IPM_UNKNOWNS: usize = 20_000;

/// Options of [`super::relax()`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RelaxOptions {
    /// Step space (default [`Motion::Normal`]).
    pub motion: Motion,
    /// Scaled optimality residual to reach (default 1e-8).
    pub tolerance: f64,
    /// Largest relative area / volume error (default 1e-10).
    pub constraint_tolerance: f64,
    /// Largest number of Newton steps in total (default 300).
    pub max_iterations: usize,
    /// Largest number of multiplier updates (default 40).
    pub max_outer_iterations: usize,
    /// Initial penalty ρ on the relative constraint violations (default 1e4).
    pub penalty: f64,
    /// Largest penalty (default 1e12).
    pub penalty_max: f64,
    /// Initial proximal shift τ, relative to the mean Hessian diagonal (default 1e-3).
    pub shift_init: f64,
    /// Smallest shift (default 1e-10).
    pub shift_min: f64,
    /// Largest shift before the solver reports `Stalled` (default 1e10).
    pub shift_max: f64,
    /// Largest displacement of a control point per step, relative to `√(A/4π)` (default 0.2).
    pub max_step: f64,
    /// Largest distance of a vertex limit point outside the container at convergence
    /// (default 1e-9).
    pub wall_tolerance: f64,
    /// Newton steps between checkpoints of [`super::Relaxer::relax_with`] (default 10; 0: never).
    pub checkpoint_every: usize,
    /// L-BFGS iterations (argmin, module [`crate::solve::warmup`]) before the Newton steps, free
    /// vesicles only (default 0: off).
    pub lbfgs_iterations: u64,
    /// [`Motion::Normal`] only: move every control point along the limit normal of the
    /// *start* shape, fixed for the whole run, instead of the normal at every iterate
    /// (default false). The step space is then one fixed affine space, the normal graph
    /// `x⁰ + N⁰ u` over the start, and the solver finds a stationary point of the energy on
    /// it: a well-defined function E*(a, v, e) of the parameters, whose derivatives are the
    /// multipliers exactly (the envelope identities of docs/conventions.md §1). Meant for small changes
    /// of the parameters from a relaxed start (continuation, derivatives); with moving normals
    /// the relaxed state depends on the path by the tangential residual times the drift.
    pub fixed_normals: bool,
    /// The solver of the contact subproblem (default [`ContactSolver::Auto`]).
    pub contact_solver: ContactSolver,
    /// Self-contact as a constraint of the solve (docs/conventions.md §7): distinct parts of
    /// the limit surface keep a distance ≥ d (the gap, container radii;
    /// [`crate::solve::self_term`]), every step is shortened before any crossing. None
    /// (default): no self-contact constraint.
    pub self_contact_gap: Option<f64>,
}

impl Default for RelaxOptions {
    fn default() -> Self {
        RelaxOptions {
            motion: Motion::Normal,
            tolerance: 1e-8,
            constraint_tolerance: 1e-10,
            max_iterations: 300,
            max_outer_iterations: 40,
            penalty: 1e4,
            penalty_max: 1e12,
            shift_init: 1e-3,
            shift_min: 1e-10,
            shift_max: 1e10,
            max_step: 0.2,
            wall_tolerance: 1e-9,
            checkpoint_every: 10,
            lbfgs_iterations: 0,
            fixed_normals: false,
            contact_solver: ContactSolver::Auto,
            self_contact_gap: None,
        }
    }
}

impl RelaxOptions {
    /// Checks every option against its range (`Err` naming the option and the range).
    pub(crate) fn validate(&self) -> Result<()> {
        let pos = crate::solve::positive_option;
        pos("tolerance", self.tolerance)?;
        pos("constraint_tolerance", self.constraint_tolerance)?;
        pos("penalty", self.penalty)?;
        pos("penalty_max", self.penalty_max)?;
        pos("shift_init", self.shift_init)?;
        pos("shift_min", self.shift_min)?;
        pos("shift_max", self.shift_max)?;
        pos("max_step", self.max_step)?;
        pos("wall_tolerance", self.wall_tolerance)?;
        if let Some(d) = self.self_contact_gap {
            pos("self_contact_gap", d)?;
            if self.motion != Motion::Normal {
                return Err(Error::Infeasible(
                    "self-contact (self_contact_gap) needs normal steps (Motion::Normal)".into(),
                ));
            }
        }
        if self.shift_min > self.shift_max {
            return Err(Error::InvalidParameter {
                name: "shift_min",
                value: self.shift_min,
                allowed: "must be ≤ shift_max".into(),
            });
        }
        Ok(())
    }
}
