//! The library's entry point: a [`Problem`] → [`solve`] → a [`Solution`], for both methods.
//! The CLI, the validation studies, the benchmarks and a user's program all go through it.
//!
//! - [`problem`]: the description (parameters, method and its options, start, container),
//!   serde-readable from TOML or JSON.
//! - [`solution`]: one solution type (energy parts, σ, P, contact summary, status and typed
//!   reason, method detail).
//! - [`report`]: the JSON report of a solution, produced in this one place.
//! - `axisym` and `fem` (private): how each method is run — for method (ii) the start
//!   choice, the continuation in e where the mesh does not resolve the start, the relaxation
//!   with checkpoints, and the stability step.
//!
//! `Err` is returned for bad input only (a value out of range, conflicting options, an
//! unreadable file); a solve that ran and ended otherwise than converged is an `Ok`
//! solution with its status and reason.
//!
//! ```
//! use flexovesicle::pipeline::{solve, Problem};
//! // method (i), the paper's case (a, v) = (1.2, 0.8) at e = −1
//! let s = solve(&Problem::axisym(1.2, 0.8, -1.0)).unwrap();
//! assert!(s.is_valid());
//! let st = s.state.unwrap();
//! assert!((st.area - 1.2).abs() < 1e-9 && (st.volume - 0.8).abs() < 1e-9);
//! ```

mod axisym;
pub mod descend;
mod fem;
mod fem_sphere;
pub mod output;
pub mod problem;
pub mod report;
pub mod solution;

pub use fem::{check_checkpoint, parse_checkpoint};
pub use problem::{AxisymMethod, FemMethod, FemSolver, Method, Problem, ProblemFormat, Start};
#[cfg(feature = "damped")]
pub use solution::DampedDetail;
pub use solution::{
    Detail, EnergyParts, FemDetail, MethodKind, Reason, Solution, Summary, WallSummary,
};

use crate::error::Result;
use crate::solve::Progress;

/// Receives progress of a long solve (what it is doing, and every solver step); all
/// methods have empty defaults, so an observer implements only what it shows.
pub trait Observer {
    /// A stage begins (e.g. "solving the start shape by method (i)").
    fn stage(&mut self, _what: &str) {}
    /// A Newton step of method (ii) ended.
    fn relax_step(&mut self, _progress: &Progress) {}
    /// A sample of the damped baseline.
    #[cfg(feature = "damped")]
    fn damped_step(&mut self, _sample: &crate::solve::DampedSample) {}
}

/// An observer that shows nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Observer for Silent {}

/// Solves `problem` without progress output: [`solve_with`] with [`Silent`].
///
/// ```
/// use flexovesicle::model::Status;
/// use flexovesicle::pipeline::{solve, Problem};
/// // method (ii): a free vesicle at v = 0.95 on the coarsest mesh (42 vertices)
/// let s = solve(&Problem::fem(1.0, Some(0.95), 0.0, 1).unconfined()).unwrap();
/// assert_eq!(s.status, Status::Converged);
/// let e = s.energy().unwrap();
/// assert!(e > 8.0 * std::f64::consts::PI); // above the sphere's 8π
/// ```
pub fn solve(problem: &Problem) -> Result<Solution> {
    solve_with(problem, &mut Silent)
}

/// Solves `problem`, reporting progress to `observer`.
///
/// Errors: bad input only ([`Problem::validate`], an unreadable start mesh or checkpoint, a
/// checkpoint for another problem, a checkpoint file that cannot be written).
pub fn solve_with(problem: &Problem, observer: &mut dyn Observer) -> Result<Solution> {
    let params = problem.validate()?;
    let (sol, timings) = crate::timing::scope(|| match &problem.method {
        Method::Axisym(m) => {
            crate::timing::timed("method (i)", || axisym::solve(&params, m, observer))
        }
        Method::Fem(m) => fem::solve(&params, m, observer),
    });
    let mut sol = sol?;
    sol.timings = timings;
    Ok(sol)
}

/// Method (ii) of `problem` (a [`Method::Fem`] one) started from the given method-(i)
/// equilibrium `from` at the same parameters (its revolved profile, as
/// [`Start::Axisym`] starts from method (i)'s own cold solve): a sweep starts method (ii)
/// from the branch its continuation found.
///
/// Errors: bad input, as [`solve`]; `from` at other parameters; a problem that is not
/// method (ii) with the axisymmetric start.
pub fn solve_fem_from(problem: &Problem, from: &crate::axisym::AxisymSolution) -> Result<Solution> {
    let params = problem.validate()?;
    let Method::Fem(m) = &problem.method else {
        return Err(crate::error::Error::Infeasible(
            "solve_fem_from needs a method (ii) problem".into(),
        ));
    };
    if !matches!(m.start, None | Some(Start::Axisym)) {
        return Err(crate::error::Error::Infeasible(
            "solve_fem_from starts from a method-(i) state: the start must be axisym".into(),
        ));
    }
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(1.0);
    let p = &from.params;
    if !(same(p.area, params.area)
        && same(p.volume.unwrap_or(1.0), params.volume.unwrap_or(1.0))
        && same(p.field, params.field)
        && p.confinement == params.confinement)
    {
        return Err(crate::error::Error::Infeasible(format!(
            "solve_fem_from: the method-(i) state is at (a, v, e) = ({}, {:?}, {}), the \
             problem at ({}, {:?}, {})",
            p.area, p.volume, p.field, params.area, params.volume, params.field
        )));
    }
    let (sol, timings) =
        crate::timing::scope(|| fem::solve_given(&params, m, &mut Silent, Some(from)));
    let mut sol = sol?;
    sol.timings = timings;
    Ok(sol)
}
