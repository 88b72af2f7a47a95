//! The container contact subproblem of method (ii) (docs/conventions.md §3): one step of the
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

/// One ball constraint `‖c + Σ_j v_j y_j‖ ≤ 1` on the variables `y` of a [`ConeQp`]: `c` is
/// the current limit point, `map` the sparse 3-vector coefficients `(j, v_j)` of the
/// linear map from the step to the limit point's displacement.
#[derive(Clone, Debug)]
pub struct BallConstraint {
    /// Current limit point c.
    pub center: [f64; 3],
    /// `(variable, coefficient)`: the displacement is `Σ_j v_j y_j`.
    pub map: Vec<(usize, [f64; 3])>,
}

impl BallConstraint {
    /// `c + Σ_j v_j y_j`.
    pub fn point(&self, y: &[f64]) -> [f64; 3] {
        let mut p = self.center;
        for &(j, v) in &self.map {
            for c in 0..3 {
                p[c] += v[c] * y[j];
            }
        }
        p
    }
}

/// A convex quadratic program with linear equalities and ball constraints:
///
/// ```text
/// min_y ½ yᵀ P y + qᵀ y   s.t.  a_iᵀ y = b_i,   ‖c_k + V_k y‖ ≤ 1.
/// ```
#[derive(Clone, Debug)]
pub struct ConeQp<'a> {
    /// Number of variables.
    pub n: usize,
    /// Upper triangle of P as (row, col, value), row ≤ col, duplicates summed; P ⪰ 0.
    pub p_upper: &'a [(usize, usize, f64)],
    /// Linear term q (n).
    pub q: &'a [f64],
    /// Equalities `(a_i as sparse (index, value), b_i)`.
    pub equalities: &'a [(Vec<(usize, f64)>, f64)],
    /// Ball constraints.
    pub balls: &'a [BallConstraint],
}

/// Solution of a [`ConeQp`].
#[derive(Clone, Debug)]
pub struct ConeQpSolution {
    /// The minimiser y.
    pub y: Vec<f64>,
    /// Force z⃗_k on each ball's point (the dual vector: `P y + q = Σ_k V_kᵀ z⃗_k − Σ_i ζ_i a_i`);
    /// at an active constraint it points inwards.
    pub forces: Vec<[f64; 3]>,
    /// Magnitude z₀ of each ball dual (≥ 0; = |z⃗| at an active constraint).
    pub magnitudes: Vec<f64>,
    /// `‖c_k + V_k y‖` at the solution.
    pub radii: Vec<f64>,
    /// Duals ζ_i of the equalities.
    pub equality_duals: Vec<f64>,
    /// max |P y + q − Σ V_kᵀ z⃗_k + Σ ζ_i a_i| (the KKT stationarity residual).
    pub kkt_residual: f64,
    /// How it ended.
    pub status: ContactStatus,
}

/// Solves a [`ConeQp`] with Clarabel: the equalities as a zero cone, each ball as a
/// second-order cone of dimension 4 (`s = b − A y`, first row A = 0, b = 1; then
/// A = −V_k, b = c_k). `tol`: Clarabel's gap and feasibility tolerances (about 1e-10 to
/// 1e-12 for this project; CRATES.md).
pub fn solve_cone_qp(qp: &ConeQp, tol: f64) -> Result<ConeQpSolution> {
    crate::timing::timed("contact subproblem", || solve_cone_qp_untimed(qp, tol))
}

fn solve_cone_qp_untimed(qp: &ConeQp, tol: f64) -> Result<ConeQpSolution> {
    let n = qp.n;
    if qp.q.len() != n {
        return Err(Error::Infeasible(format!(
            "cone QP: linear term has {} entries for {n} variables",
            qp.q.len()
        )));
    }
    for b in qp.balls {
        let r = norm3(b.center);
        if r.is_nan() {
            return Err(Error::Infeasible(
                "cone QP: a ball constraint has a non-finite point".into(),
            ));
        }
    }
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for &(i, j, v) in qp.p_upper {
        if i > j || j >= n {
            return Err(Error::Infeasible(format!(
                "cone QP: P entry ({i}, {j}) is not in the upper triangle of {n} × {n}"
            )));
        }
        pi.push(i);
        pj.push(j);
        pv.push(v);
    }
    let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
    let ne = qp.equalities.len();
    let m = ne + 4 * qp.balls.len();
    let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = vec![0.0; m];
    for (i, (row, rhs)) in qp.equalities.iter().enumerate() {
        b[i] = *rhs;
        for &(j, v) in row {
            if j >= n {
                return Err(Error::Infeasible(format!(
                    "cone QP: equality {i} refers to variable {j} of {n}"
                )));
            }
            ai.push(i);
            aj.push(j);
            av.push(v);
        }
    }
    for (k, ball) in qp.balls.iter().enumerate() {
        let r0 = ne + 4 * k;
        b[r0] = 1.0;
        for c in 0..3 {
            b[r0 + 1 + c] = ball.center[c];
            for &(j, v) in &ball.map {
                if j >= n {
                    return Err(Error::Infeasible(format!(
                        "cone QP: ball {k} refers to variable {j} of {n}"
                    )));
                }
                if v[c] != 0.0 {
                    ai.push(r0 + 1 + c);
                    aj.push(j);
                    av.push(-v[c]);
                }
            }
        }
    }
    let a = CscMatrix::new_from_triplets(m, n, ai, aj, av);
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    if ne > 0 {
        cones.push(SupportedConeT::ZeroConeT(ne));
    }
    cones.extend((0..qp.balls.len()).map(|_| SupportedConeT::SecondOrderConeT(4)));
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .max_iter(200)
        .build()
        .map_err(|e| Error::Infeasible(format!("clarabel settings: {e:?}")))?;
    let mut solver = DefaultSolver::new(&p, qp.q, &a, &b, &cones, settings)
        .map_err(|e| Error::Infeasible(format!("clarabel: {e:?}")))?;
    solver.solve();
    let sol = &solver.solution;
    let status = match sol.status {
        SolverStatus::Solved => ContactStatus::Solved,
        SolverStatus::AlmostSolved => ContactStatus::AlmostSolved,
        _ => ContactStatus::Failed,
    };
    let y = sol.x.clone();
    let equality_duals = sol.z[..ne].to_vec();
    let mut forces = Vec::with_capacity(qp.balls.len());
    let mut magnitudes = Vec::with_capacity(qp.balls.len());
    let mut radii = Vec::with_capacity(qp.balls.len());
    for (k, ball) in qp.balls.iter().enumerate() {
        let z = &sol.z[ne + 4 * k..ne + 4 * k + 4];
        forces.push([z[1], z[2], z[3]]);
        magnitudes.push(z[0]);
        radii.push(norm3(ball.point(&y)));
    }
    // KKT stationarity: P y + q + Aᵀ z = P y + q + Σ ζ_i a_i − Σ V_kᵀ z⃗_k
    let mut r = qp.q.to_vec();
    for &(i, j, v) in qp.p_upper {
        r[i] += v * y[j];
        if i != j {
            r[j] += v * y[i];
        }
    }
    for ((row, _), z) in qp.equalities.iter().zip(&equality_duals) {
        for &(j, v) in row {
            r[j] += z * v;
        }
    }
    for (k, ball) in qp.balls.iter().enumerate() {
        for &(j, v) in &ball.map {
            for c in 0..3 {
                r[j] -= v[c] * forces[k][c];
            }
        }
    }
    let kkt_residual = r.iter().fold(0.0f64, |acc, x| acc.max(x.abs()));
    Ok(ConeQpSolution {
        y,
        forces,
        magnitudes,
        radii,
        equality_duals,
        kkt_residual,
        status,
    })
}

use crate::vec3::norm as norm3;

/// Result of one contact subproblem in control-point coordinates ([`container_step`]).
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

/// The subproblem of the module documentation in control-point coordinates: `p_upper`
/// the upper triangle of P (3n × 3n), `g` the gradient, `points` the current limit points
/// c_k of the constrained vertices, `stencils` their limit-position stencils
/// (L_k = w_k ⊗ I₃). A start outside the container is refused.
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
        let r = norm3(*c);
        // NaN coordinates fail this test as well
        if r.is_nan() || r > 1.0 + 1e-12 {
            return Err(Error::Infeasible(format!(
                "container_step: limit point {k} is outside the container (|x| = {r})"
            )));
        }
    }
    let balls: Vec<BallConstraint> = stencils
        .iter()
        .zip(points)
        .map(|(st, &c)| BallConstraint {
            center: c,
            map: st
                .iter()
                .flat_map(|&(j, w)| {
                    [
                        (3 * j, [w, 0.0, 0.0]),
                        (3 * j + 1, [0.0, w, 0.0]),
                        (3 * j + 2, [0.0, 0.0, w]),
                    ]
                })
                .collect(),
        })
        .collect();
    let s = solve_cone_qp(
        &ConeQp {
            n,
            p_upper,
            q: g,
            equalities: &[],
            balls: &balls,
        },
        tol,
    )?;
    Ok(ContainerStep {
        d: s.y,
        forces: s.forces,
        magnitudes: s.magnitudes,
        radii: s.radii,
        kkt_residual: s.kkt_residual,
        status: s.status,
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
