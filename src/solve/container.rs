//! The container contact subproblem of method (ii) (DESIGN.md §3): one step of the
//! minimiser on a convexified quadratic model, with every constrained vertex limit point
//! kept inside the unit ball. Limit points are linear in the control points
//! (`p_k = Σ_j w_kj x_j`, the limit-position stencil), so the feasible set is convex:
//!
//! ```text
//! min_d  ½ dᵀ P d + gᵀ d     s.t.  ‖c_k + L_k d‖ ≤ 1   for every constrained vertex k,
//! ```
//!
//! with P ⪰ 0 (the Hessian made positive definite, H + τI), g the gradient, c_k the current
//! limit point and L_k = w_k ⊗ I₃ (3 × 3n). Each constraint is one second-order cone of
//! dimension 4 for Clarabel (`s = b − A d`, first row A = 0, b = 1; then A = −L_k,
//! b = c_k). Its dual z_k = (z₀, z⃗) is the wall force on limit point k: at an active
//! contact z⃗ = −z₀ p̂_k (pointing inwards, magnitude z₀ ≥ 0: the wall only pushes), and
//! the KKT condition reads P d + g = Σ_k L_kᵀ z⃗_k. Interior-point duals are not exact at
//! the solver's tolerance; [`ContainerStep::kkt_residual`] reports how well this holds.

use crate::error::{Error, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// One weight of a limit-position stencil: control point `j` with weight `w`.
pub type StencilEntry = (usize, f64);

/// How the subproblem ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactStatus {
    /// Solved to the requested tolerance.
    Solved,
    /// Solved to reduced accuracy.
    AlmostSolved,
    /// Infeasible (cannot happen for a feasible current state), iteration limit or
    /// numerical trouble.
    Failed,
}

/// Result of one contact subproblem.
#[derive(Clone, Debug)]
pub struct ContainerStep {
    /// The step d (3n, x-major per control point).
    pub d: Vec<f64>,
    /// Wall force on each constrained limit point (the dual vector z⃗_k).
    pub forces: Vec<[f64; 3]>,
    /// Magnitude z₀ of each dual (≥ 0).
    pub magnitudes: Vec<f64>,
    /// |c_k + L_k d| after the step.
    pub radii: Vec<f64>,
    /// max |P d + g − Σ L_kᵀ z⃗_k| (the KKT stationarity residual).
    pub kkt_residual: f64,
    /// How it ended.
    pub status: ContactStatus,
}

fn limit_of(st: &[StencilEntry], d: &[f64]) -> [f64; 3] {
    let mut y = [0.0; 3];
    for &(j, w) in st {
        for c in 0..3 {
            y[c] += w * d[3 * j + c];
        }
    }
    y
}

/// Solves the subproblem. `p_upper`: the upper triangle of P as (row, col, value) with
/// row ≤ col (duplicates are summed); `g`: gradient (3n); `points`: current limit points
/// c_k of the constrained vertices; `stencils`: their limit-position stencils. `tol`: the
/// solver tolerances (about 1e-12 for this project's accuracy; CRATES.md).
pub fn container_step(
    n_ctrl: usize,
    p_upper: &[(usize, usize, f64)],
    g: &[f64],
    points: &[[f64; 3]],
    stencils: &[Vec<StencilEntry>],
    tol: f64,
) -> Result<ContainerStep> {
    let n = 3 * n_ctrl;
    if g.len() != n || points.len() != stencils.len() {
        return Err(Error::Infeasible(format!(
            "container_step: gradient has {} entries for {n_ctrl} control points, {} points for {} stencils",
            g.len(),
            points.len(),
            stencils.len()
        )));
    }
    for (k, c) in points.iter().enumerate() {
        let r = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        // NaN coordinates fail this test as well
        if r.is_nan() || r > 1.0 + 1e-12 {
            return Err(Error::Infeasible(format!(
                "container_step: limit point {k} is outside the container (|x| = {r})"
            )));
        }
    }
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for &(i, j, v) in p_upper {
        if i > j || j >= n {
            return Err(Error::Infeasible(format!(
                "container_step: P entry ({i}, {j}) is not in the upper triangle of {n} × {n}"
            )));
        }
        pi.push(i);
        pj.push(j);
        pv.push(v);
    }
    let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
    let m = 4 * points.len();
    let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = vec![0.0; m];
    for (k, st) in stencils.iter().enumerate() {
        b[4 * k] = 1.0;
        for c in 0..3 {
            b[4 * k + 1 + c] = points[k][c];
            for &(j, w) in st {
                ai.push(4 * k + 1 + c);
                aj.push(3 * j + c);
                av.push(-w);
            }
        }
    }
    let a = CscMatrix::new_from_triplets(m, n, ai, aj, av);
    let cones: Vec<SupportedConeT<f64>> = (0..points.len())
        .map(|_| SupportedConeT::SecondOrderConeT(4))
        .collect();
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .max_iter(200)
        .build()
        .map_err(|e| Error::Infeasible(format!("clarabel settings: {e:?}")))?;
    let mut solver = DefaultSolver::new(&p, g, &a, &b, &cones, settings)
        .map_err(|e| Error::Infeasible(format!("clarabel: {e:?}")))?;
    solver.solve();
    let sol = &solver.solution;
    let status = match sol.status {
        SolverStatus::Solved => ContactStatus::Solved,
        SolverStatus::AlmostSolved => ContactStatus::AlmostSolved,
        _ => ContactStatus::Failed,
    };
    let d = sol.x.clone();
    let mut forces = Vec::with_capacity(points.len());
    let mut magnitudes = Vec::with_capacity(points.len());
    let mut radii = Vec::with_capacity(points.len());
    for (k, st) in stencils.iter().enumerate() {
        let z = &sol.z[4 * k..4 * k + 4];
        forces.push([z[1], z[2], z[3]]);
        magnitudes.push(z[0]);
        let y = limit_of(st, &d);
        let q = [
            points[k][0] + y[0],
            points[k][1] + y[1],
            points[k][2] + y[2],
        ];
        radii.push((q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt());
    }
    // KKT stationarity: P d + g − Σ L_kᵀ z⃗_k
    let mut r = g.to_vec();
    for &(i, j, v) in p_upper {
        r[i] += v * d[j];
        if i != j {
            r[j] += v * d[i];
        }
    }
    for (k, st) in stencils.iter().enumerate() {
        for &(j, w) in st {
            for c in 0..3 {
                r[3 * j + c] -= w * forces[k][c];
            }
        }
    }
    let kkt_residual = r.iter().fold(0.0f64, |acc, x| acc.max(x.abs()));
    Ok(ContainerStep {
        d,
        forces,
        magnitudes,
        radii,
        kkt_residual,
        status,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// P = I, identity stencils: the step moves each point to argmin ½|d|² + g·d inside
    /// the ball, i.e. projects c − g onto the unit ball; the force on a point pushed out
    /// points inwards with magnitude |c − g| − 1; free points feel no force.
    #[test]
    fn projection_onto_the_ball_with_inward_forces() {
        let pts = [[0.5, 0.0, 0.0], [0.0, 0.2, 0.1], [0.0, 0.0, -0.9]];
        let g = [-1.0, 0.0, 0.0, 0.1, -0.1, 0.0, 0.0, 0.3, 0.6];
        let n_ctrl = 3;
        let p_upper: Vec<(usize, usize, f64)> = (0..9).map(|i| (i, i, 1.0)).collect();
        let stencils: Vec<Vec<StencilEntry>> = (0..3).map(|k| vec![(k, 1.0)]).collect();
        let s = container_step(n_ctrl, &p_upper, &g, &pts, &stencils, 1e-12).unwrap();
        assert_eq!(s.status, ContactStatus::Solved);
        for k in 0..3 {
            let target = [
                pts[k][0] - g[3 * k],
                pts[k][1] - g[3 * k + 1],
                pts[k][2] - g[3 * k + 2],
            ];
            let r = (target[0].powi(2) + target[1].powi(2) + target[2].powi(2)).sqrt();
            let expect: Vec<f64> = if r > 1.0 {
                target.iter().map(|t| t / r).collect()
            } else {
                target.to_vec()
            };
            for c in 0..3 {
                assert!(
                    (pts[k][c] + s.d[3 * k + c] - expect[c]).abs() < 1e-7,
                    "point {k}"
                );
            }
            let fmag = if r > 1.0 { r - 1.0 } else { 0.0 };
            assert!(
                (s.magnitudes[k] - fmag).abs() < 1e-7,
                "force {k}: {} vs {fmag}",
                s.magnitudes[k]
            );
            if r > 1.0 {
                // inward: antiparallel to the point
                let dot: f64 = (0..3).map(|c| s.forces[k][c] * expect[c]).sum();
                assert!((dot + fmag).abs() < 1e-7);
            }
            assert!(s.radii[k] <= 1.0 + 1e-9);
        }
        assert!(s.kkt_residual < 1e-7, "{}", s.kkt_residual);
    }

    /// A shared stencil (a limit point that averages two control points) and a coupled P:
    /// KKT holds and the constraint is met.
    #[test]
    fn coupled_stencil_satisfies_kkt() {
        let pts = [[0.0, 0.0, 0.95]];
        let stencils = vec![vec![(0, 0.5), (1, 0.5)]];
        let p_upper = vec![
            (0, 0, 2.0),
            (1, 1, 2.0),
            (2, 2, 2.0),
            (3, 3, 2.0),
            (4, 4, 2.0),
            (5, 5, 2.0),
            (2, 5, 0.5),
        ];
        let g = [0.0, 0.0, -1.0, 0.0, 0.0, -1.0];
        let s = container_step(2, &p_upper, &g, &pts, &stencils, 1e-12).unwrap();
        assert_eq!(s.status, ContactStatus::Solved);
        assert!((s.radii[0] - 1.0).abs() < 1e-8, "{}", s.radii[0]);
        assert!(s.magnitudes[0] > 0.0);
        assert!(s.forces[0][2] < 0.0);
        assert!(s.kkt_residual < 1e-7, "{}", s.kkt_residual);
    }

    #[test]
    fn refuses_a_start_outside_the_container() {
        let err = container_step(
            1,
            &[(0, 0, 1.0)],
            &[0.0; 3],
            &[[1.5, 0.0, 0.0]],
            &[vec![(0, 1.0)]],
            1e-12,
        )
        .unwrap_err();
        assert!(err.to_string().contains("outside"));
    }
}
