//! L-BFGS warm-up far from the solution (argmin): a few quasi-Newton steps on the
//! augmented Lagrangian `Φ(x; ν, ρ)` before the Newton iterations of [`super::relax`],
//! which need the exact Hessian (assembly + factorisation, ~15× a gradient at level 4).
//!
//! Unknowns are normal displacements from the start, `x(u) = x₀ + N₀ u` (N₀ the limit
//! normals at x₀, fixed during the warm-up), so that, like the Newton steps, the warm-up
//! does not move control points tangentially: `∇_u Φ = N₀ᵀ ∇Φ`. Free vesicles only (the
//! container is an inequality that L-BFGS does not know).

use super::augmented::AugmentedLagrangian;
use crate::error::{Error, Result};
use argmin::core::{CostFunction, Executor, Gradient, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;

struct NormalProblem<'a> {
    al: &'a AugmentedLagrangian<'a>,
    x0: &'a [[f64; 3]],
    n0: &'a [[f64; 3]],
}

impl NormalProblem<'_> {
    fn positions(&self, u: &[f64]) -> Vec<[f64; 3]> {
        self.x0
            .iter()
            .zip(self.n0)
            .zip(u)
            .map(|((x, n), &ui)| [x[0] + ui * n[0], x[1] + ui * n[1], x[2] + ui * n[2]])
            .collect()
    }
}

fn to_argmin(e: Error) -> argmin::core::Error {
    argmin::core::Error::msg(e.to_string())
}

impl CostFunction for NormalProblem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        self.al.value(&self.positions(u)).map_err(to_argmin)
    }
}

impl Gradient for NormalProblem<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, u: &Vec<f64>) -> std::result::Result<Vec<f64>, argmin::core::Error> {
        let ev = self.al.evaluate(&self.positions(u)).map_err(to_argmin)?;
        let g = self.al.gradient(&ev);
        Ok(self
            .n0
            .iter()
            .enumerate()
            .map(|(i, n)| g[3 * i] * n[0] + g[3 * i + 1] * n[1] + g[3 * i + 2] * n[2])
            .collect())
    }
}

/// What the warm-up did.
#[derive(Debug, Clone, PartialEq)]
pub struct Warmup {
    /// L-BFGS iterations taken.
    pub iterations: u64,
    /// Φ before and after.
    pub phi_start: f64,
    /// Φ after.
    pub phi_end: f64,
    /// How argmin ended (its termination status, or the error that stopped it: the
    /// More–Thuente "not a descent direction" failure then keeps the start).
    pub termination: String,
}

/// Runs at most `iterations` L-BFGS steps (memory 7, More–Thuente line search) on Φ from
/// `x0` with normals `n0`; returns the best point found (never worse than `x0`).
pub fn lbfgs_warmup(
    al: &AugmentedLagrangian,
    x0: &[[f64; 3]],
    n0: &[[f64; 3]],
    iterations: u64,
) -> Result<(Vec<[f64; 3]>, Warmup)> {
    let problem = NormalProblem { al, x0, n0 };
    let phi_start = al.value(x0)?;
    let solver = LBFGS::new(MoreThuenteLineSearch::new(), 7);
    let run = Executor::new(problem, solver)
        .configure(|s| s.param(vec![0.0; x0.len()]).max_iters(iterations))
        .run();
    let problem = NormalProblem { al, x0, n0 };
    match run {
        Ok(res) => {
            let st = res.state();
            let best = st
                .get_best_param()
                .cloned()
                .unwrap_or_else(|| vec![0.0; x0.len()]);
            let x = problem.positions(&best);
            let phi_end = al.value(&x)?;
            if phi_end.is_finite() && phi_end <= phi_start {
                Ok((
                    x,
                    Warmup {
                        iterations: st.get_iter(),
                        phi_start,
                        phi_end,
                        termination: format!("{:?}", st.get_termination_status()),
                    },
                ))
            } else {
                Ok((
                    x0.to_vec(),
                    Warmup {
                        iterations: st.get_iter(),
                        phi_start,
                        phi_end: phi_start,
                        termination: "no decrease: start kept".into(),
                    },
                ))
            }
        }
        Err(e) => Ok((
            x0.to_vec(),
            Warmup {
                iterations: 0,
                phi_start,
                phi_end: phi_start,
                termination: format!("stopped: {e}; start kept"),
            },
        )),
    }
}
