//! Inequality constraint sets of method (ii) (docs/conventions.md §3): the interface the 3D solver
//! ([`super::relax`]) talks to, so that a new kind of contact is one more implementation
//! and not a change of the driver.
//!
//! A set is a family of constraints `c_k(x) ≤ 0`, `k = 0..len()`, each a function of one
//! point `p_k = L_k x` that is linear in the control points (for the container wall
//! [`super::contact::Wall`]: the vertex limit points, `c_k = (|p_k|² − 1)/2`). In the
//! normal step space `x_j = x_j⁰ + u_j n_j` the point moves as `p_k(u) = p_k + V_k u`
//! (`V_k` = [`ConstraintSet::normal_map`], 3 × #unknowns, sparse), so a set supplies:
//!
//! - the gap values `c_k(p)` and how far a point lies outside ([`ConstraintSet::value`],
//!   [`ConstraintSet::excess`], [`ConstraintSet::near`], [`ConstraintSet::beyond`]);
//! - its Jacobian rows on the step unknowns, `∇_u c_k = V_kᵀ ∇_p c_k`
//!   ([`ConstraintSet::step_gradient`]), and on the control points, `Σ_k λ_k ∇_x c_k`
//!   ([`ConstraintSet::force_gradient`]);
//! - its curvature `λ_k V_kᵀ ∇²_p c_k V_k` ([`ConstraintSet::add_curvature`]);
//! - the largest feasible step along a line ([`ConstraintSet::blocking_step`]) and the conic
//!   row of Clarabel's subproblem ([`ConstraintSet::cone`]);
//! - the report of its forces `F_k = −λ_k ∇_p c_k` ([`ConstraintSet::report`]).
//!
//! The multipliers `λ_k ≥ 0` are the solver's (its state); the active-set and Clarabel
//! machinery handles one set for now.

use super::container::BallConstraint;
use super::relax::ContactReport;
use crate::model::Params;
use crate::surface::Discretization;
use faer::sparse::SparseColMat;

/// `(step unknown j, 3-vector coefficient v_j)`: a sparse row block of `V_k`, the point's
/// displacement is `Σ_j v_j u_j`.
pub type PointMap = Vec<(usize, [f64; 3])>;

/// A set of inequality constraints `c_k(p_k(x)) ≤ 0` on points linear in the control
/// points (module docs).
pub trait ConstraintSet: std::fmt::Debug {
    /// Number of constraints.
    fn len(&self) -> usize;

    /// True when the set has no constraints.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The points `p_k = L_k x` of all constraints at control points `x` (`#V × 3`).
    fn points(&self, x: &[[f64; 3]]) -> Vec<[f64; 3]>;

    /// The gap function `c_k` at point `p` (≤ 0: feasible).
    fn value(&self, p: [f64; 3]) -> f64;

    /// How far `p` lies outside the feasible set (a length; ≤ 0 inside).
    fn excess(&self, p: [f64; 3]) -> f64;

    /// `p` lies within `band` (a length) of the boundary, or outside.
    fn near(&self, p: [f64; 3], band: f64) -> bool;

    /// `p` lies outside by more than `tol`.
    fn beyond(&self, p: [f64; 3], tol: f64) -> bool;

    /// `V_k` of constraint `k` in the normal step space (`normals` per vertex).
    fn normal_map(&self, k: usize, normals: &[[f64; 3]]) -> PointMap;

    /// `∇_u c_k = V_kᵀ ∇_p c_k(p)` as `(unknown, value)` pairs.
    fn step_gradient(&self, map: &[(usize, [f64; 3])], p: [f64; 3]) -> Vec<(usize, f64)>;

    /// [`ConstraintSet::step_gradient`] as a dense vector of length `n`.
    fn dense_step_gradient(&self, map: &[(usize, [f64; 3])], p: [f64; 3], n: usize) -> Vec<f64> {
        let mut b = vec![0.0; n];
        for (j, v) in self.step_gradient(map, p) {
            b[j] += v;
        }
        b
    }

    /// Adds `λ V_kᵀ ∇²_p c_k V_k` (the Hessian of `λ c_k` in the step space) to `h` (lower
    /// triangle; its entries lie in the pattern).
    fn add_curvature(
        &self,
        h: &mut SparseColMat<usize, f64>,
        map: &[(usize, [f64; 3])],
        lambda: f64,
    );

    /// The largest `α ∈ [0, α_max]` with `p + α q` feasible, for a feasible `p`.
    fn blocking_step(&self, p: [f64; 3], q: [f64; 3], alpha_max: f64) -> f64;

    /// The constraint `p + V_k y` feasible as a conic row of Clarabel's subproblem.
    fn cone(&self, p: [f64; 3], map: &[(usize, [f64; 3])]) -> BallConstraint;

    /// `Σ_k λ_k ∇_x c_k` on the control points (`3#V`): minus the forces of the set.
    fn force_gradient(&self, points: &[[f64; 3]], lambda: &[f64]) -> Vec<f64>;

    /// The forces of multipliers `lambda` at a relaxed state `x` (`points` = its
    /// [`ConstraintSet::points`], `mass` the lumped areas, `volume_force` = P ∂V_h/∂t,
    /// the step counts of the active-set solver).
    #[allow(clippy::too_many_arguments)]
    fn report(
        &self,
        disc: &Discretization,
        x: &[[f64; 3]],
        points: &[[f64; 3]],
        lambda: &[f64],
        mass: &[f64],
        params: &Params,
        volume_force: [f64; 3],
        cone_steps: usize,
        polish_steps: usize,
    ) -> ContactReport;
}
