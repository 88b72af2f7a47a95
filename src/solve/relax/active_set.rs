//! The contact active set of the 3D solver in the container (docs/conventions.md §3), for one
//! [`ConstraintSet`]: while the contact set may change, Clarabel solves the convex
//! subproblem `min ½uᵀ(K + UWUᵀ)u + gᵀu` subject to the set's cone rows and names the
//! active constraints ([`identify_contacts`]); the step itself is an active-set Newton step
//! on the bordered KKT system with the working contacts as linearised equalities
//! `∇c_kᵀu = −c_k` ([`polish_step`], releasing negative multipliers). Free points that
//! the step would push out block it ([`blocking`]) and join the working set
//! ([`pushed_out`]); after an accepted step the contact multipliers and the fixed set are
//! updated by one rule ([`accept_contacts`]).

use super::cone_ipm::{solve_ball_qp, IpmStatus};
use super::kkt::{model_step, StepFailure, TurnOperator};
use super::options::{ContactSolver, AUTO_IPM_UNKNOWNS};
use crate::solve::constraint::ConstraintSet;
use crate::solve::container::{solve_cone_qp, BallConstraint, ConeQp, ContactStatus};
use crate::solve::linalg::ShiftedCholesky;
use faer::sparse::SparseColMat;

/// Candidates of a Clarabel step: vertices whose limit point lies within this distance of
/// the wall (others that would leave are added on the fly).
pub(super) const CANDIDATE_BAND: f64 = 0.03;
/// A candidate whose limit point ends within this distance of the wall is active.
pub(super) const ACTIVE_BAND: f64 = 1e-7;
/// Clarabel's tolerances for the contact subproblem.
pub(super) const CONE_TOL: f64 = 1e-11;

/// One step of the confined solver in the normal step space.
pub(super) struct ContactStep {
    /// Normal displacements.
    pub(super) u: Vec<f64>,
    /// The active contacts after the step and their multipliers λ_k.
    pub(super) active: Vec<usize>,
    pub(super) lambda: Vec<f64>,
    /// On a fixed contact set (else on the working set Clarabel just chose).
    pub(super) polish: bool,
}

/// The working contact set from Clarabel: the candidates active at the solution of
/// `min ½uᵀ(K + UWUᵀ)u + gᵀu` subject to the set's cone rows (`‖p_k + V_k u‖ ≤ 1` for the wall), with `t = Uᵀu` as
/// auxiliary variables. Clarabel needs `K = hn + shift·s·I` positive semidefinite on its
/// own: `cone_shift` (relative to `s`) is raised until the factorisation shows it, and
/// lowered after. If Clarabel fails: the candidates now at the wall.
///
/// `solver` chooses Clarabel or the interior-point method of [`super::cone_ipm`] (the same
/// problem on faer's supernodal LDLᵀ of its quasi-definite KKT matrix;
/// [`ContactSolver::Auto`]: from [`AUTO_IPM_UNKNOWNS`] unknowns on). The interior-point
/// method names the active cones by its identification function
/// ([`super::cone_ipm::IpmSolution::active`]); where it does not converge, Clarabel solves
/// the problem.
///
/// Cost, super-linear in the mesh size, and why: Clarabel's interior-point method
/// factorises its whole KKT matrix (the #V × #V Hessian with the cone rows of every
/// candidate) once per iteration, 20–30 iterations, by its own sparse LDLᵀ (qdldl, one
/// thread, AMD ordering): a direct factorisation of a surface-mesh matrix, whose flops grow
/// at best as n^1.5 (nested dissection; ours, faer's supernodal LDLᵀ, measured n^1.5–1.9 at
/// levels 5–7, REPORT §12). Measured at (1.2, 0.8, e = 0): 168 s a call at level 6
/// (40962 vertices, 2 calls, loaded machine). It is called only when the contact set has
/// to change (2 calls at level 6, 17–20 through the e-ramp at e = −10, level 4); the steps
/// on a fixed set use the bordered Newton step instead.
#[allow(clippy::too_many_arguments)]
pub(super) fn identify_contacts(
    set: &dyn ConstraintSet,
    chol: &mut ShiftedCholesky,
    hn: &mut SparseColMat<usize, f64>,
    cone_shift: &mut f64,
    scale: f64,
    g: &[f64],
    wc: &[(Vec<f64>, f64)],
    cands: &[usize],
    maps: &[Vec<(usize, [f64; 3])>],
    points: &[[f64; 3]],
    solver: ContactSolver,
) -> Vec<usize> {
    let at_wall = || -> Vec<usize> {
        cands
            .iter()
            .copied()
            .filter(|&k| set.near(points[k], ACTIVE_BAND))
            .collect()
    };
    let mut ok = false;
    for _ in 0..60 {
        if let Some((0, 0)) = chol.factor(hn, *cone_shift * scale) {
            ok = true;
            break;
        }
        *cone_shift = (*cone_shift * 3.0).max(1e-10);
    }
    if !ok {
        return at_wall();
    }
    let shift = *cone_shift * scale;
    *cone_shift /= 2.0;
    let nv = g.len();
    let ipm = match solver {
        ContactSolver::Auto => nv >= AUTO_IPM_UNKNOWNS,
        ContactSolver::Clarabel => false,
        ContactSolver::InteriorPoint => true,
    };
    let balls: Vec<BallConstraint> = cands
        .iter()
        .map(|&k| set.cone(points[k], &maps[k]))
        .collect();
    let active = |y: &[f64]| -> Vec<usize> {
        cands
            .iter()
            .zip(&balls)
            .filter(|(_, b)| set.near(b.point(y), ACTIVE_BAND))
            .map(|(&k, _)| k)
            .collect()
    };
    if ipm {
        if let Some(sol) = solve_ball_qp(hn, shift, g, wc, &balls, CONE_TOL) {
            crate::axisym::trace::trace(|| {
                format!(
                    "cone ipm: {:?} after {} iterations, residuals {:.2e} {:.2e} {:.2e}",
                    sol.status,
                    sol.iterations,
                    sol.residuals[0],
                    sol.residuals[1],
                    sol.residuals[2]
                )
            });
            if sol.status != IpmStatus::Failed {
                return cands
                    .iter()
                    .zip(sol.active(ACTIVE_BAND))
                    .filter(|(_, a)| *a)
                    .map(|(&k, _)| k)
                    .collect();
            }
        }
    }
    match clarabel_step(hn, shift, g, wc, &balls) {
        Some(y) => active(&y),
        None => at_wall(),
    }
}

/// The step `u` of the contact subproblem by Clarabel (None if it fails): `P` is the
/// shifted Hessian with `t = Uᵀu` as auxiliary variables of weights `W`.
pub(super) fn clarabel_step(
    hn: &SparseColMat<usize, f64>,
    shift: f64,
    g: &[f64],
    wc: &[(Vec<f64>, f64)],
    balls: &[BallConstraint],
) -> Option<Vec<f64>> {
    let nv = g.len();
    let m = wc.len();
    let hr = hn.as_ref();
    let (cp, ri, val) = (hr.symbolic().col_ptr(), hr.symbolic().row_idx(), hr.val());
    let mut p_upper = Vec::with_capacity(val.len() / 2 + nv + m);
    for j in 0..nv {
        for k in cp[j]..cp[j + 1] {
            let i = ri[k];
            if i < j {
                p_upper.push((i, j, val[k]));
            } else if i == j {
                p_upper.push((i, j, val[k] + shift));
            }
        }
    }
    for (r, c) in wc.iter().enumerate() {
        p_upper.push((nv + r, nv + r, c.1));
    }
    let mut q = g.to_vec();
    q.extend(std::iter::repeat_n(0.0, m));
    let equalities: Vec<(Vec<(usize, f64)>, f64)> = wc
        .iter()
        .enumerate()
        .map(|(r, c)| {
            let mut row: Vec<(usize, f64)> =
                c.0.iter()
                    .enumerate()
                    .filter(|(_, v)| **v != 0.0)
                    .map(|(j, v)| (j, -v))
                    .collect();
            row.push((nv + r, 1.0));
            (row, 0.0)
        })
        .collect();
    let sol = match solve_cone_qp(
        &ConeQp {
            n: nv + m,
            p_upper: &p_upper,
            q: &q,
            equalities: &equalities,
            balls,
        },
        CONE_TOL,
    ) {
        Ok(s) if s.status != ContactStatus::Failed && s.y.iter().all(|v| v.is_finite()) => s,
        _ => return None,
    };
    let mut y = sol.y;
    y.truncate(nv);
    Some(y)
}

/// An active-set Newton step: [`model_step`] with the working contacts as linearised
/// equalities `∇c_kᵀu = −c_k`. The contacts with a negative multiplier are released and
/// the step recomputed (at most 10 times); a released contact that the new step would push
/// out of the container (its linearised radius > 1: released together, the coupled points
/// push each other out, block the next step at the wall and rejoin, and the contact set
/// cycles) rejoins the working set and stays in it for this step. `fixed`: the working set
/// is the fixed set of the previous steps; the step counts as on a fixed set only if
/// nothing was released. `turn`: the turning of the normals ([`model_step`]). `pins`: the
/// normal traces of the rigid modes, held as equalities `qᵀu = 0` beside the contacts
/// (their multipliers are dropped: only the contacts' are returned).
#[allow(clippy::too_many_arguments)]
pub(super) fn polish_step(
    set: &dyn ConstraintSet,
    chol: &mut ShiftedCholesky,
    hn: &mut SparseColMat<usize, f64>,
    shift: f64,
    g: &[f64],
    wc: &[(Vec<f64>, f64)],
    pins: &[Vec<f64>],
    working: &[usize],
    maps: &[Vec<(usize, [f64; 3])>],
    points: &[[f64; 3]],
    fixed: bool,
    turn: Option<TurnOperator<'_>>,
) -> std::result::Result<ContactStep, StepFailure> {
    let nv = g.len();
    let mut act = working.to_vec();
    let mut released = false;
    let mut out: Vec<usize> = Vec::new(); // released in this call
    let mut sticky: Vec<usize> = Vec::new(); // rejoined: not released again
    for _ in 0..10 {
        let mut eq: Vec<(Vec<f64>, f64)> = act
            .iter()
            .map(|&k| {
                let p = points[k];
                (set.dense_step_gradient(&maps[k], p, nv), -set.value(p))
            })
            .collect();
        eq.extend(pins.iter().map(|q| (q.clone(), 0.0)));
        let (u, mut lam) = model_step(chol, hn, shift, g, wc, &eq, turn)?;
        lam.truncate(act.len());
        // released points the step pushes out: back into the working set, for good
        let back: Vec<usize> = out
            .iter()
            .copied()
            .filter(|&k| {
                let q = maps[k].iter().fold(points[k], |mut q, &(j, v)| {
                    for c in 0..3 {
                        q[c] += v[c] * u[j];
                    }
                    q
                });
                set.beyond(q, 1e-12)
            })
            .collect();
        let release: Vec<bool> = act
            .iter()
            .zip(&lam)
            .map(|(k, &l)| l < 0.0 && !sticky.contains(k))
            .collect();
        if back.is_empty() && !release.iter().any(|&r| r) {
            return Ok(ContactStep {
                u,
                active: act,
                lambda: lam,
                polish: fixed && !released,
            });
        }
        released = true;
        let mut next: Vec<usize> = Vec::with_capacity(act.len() + back.len());
        for (&k, &r) in act.iter().zip(&release) {
            if r {
                out.push(k);
            } else {
                next.push(k);
            }
        }
        for k in back {
            out.retain(|&o| o != k);
            sticky.push(k);
            next.push(k);
        }
        next.sort_unstable();
        act = next;
    }
    Err(StepFailure::NotConvex)
}

/// The point `p_k + α V_k u` of constraint `k` after a step `u` of length `α`.
fn moved(map: &[(usize, [f64; 3])], p: [f64; 3], u: &[f64], alpha: f64) -> [f64; 3] {
    map.iter().fold(p, |mut q, &(j, v)| {
        for c in 0..3 {
            q[c] += alpha * v[c] * u[j];
        }
        q
    })
}

/// The free points (not active in step `s`) that block it: the largest `α ≤ alpha` that
/// keeps every one feasible, and the points that stop it there (ties within 1e-12).
pub(super) fn blocking(
    set: &dyn ConstraintSet,
    s: &ContactStep,
    active: &[bool],
    maps: &[Vec<(usize, [f64; 3])>],
    points: &[[f64; 3]],
    mut alpha: f64,
) -> (f64, Vec<usize>) {
    let mut blockers: Vec<usize> = Vec::new();
    for k in (0..active.len()).filter(|&k| !active[k]) {
        let q = maps[k].iter().fold([0.0; 3], |mut q, &(j, v)| {
            for c in 0..3 {
                q[c] += v[c] * s.u[j];
            }
            q
        });
        let ab = set.blocking_step(points[k], q, alpha);
        if ab < alpha * (1.0 - 1e-12) {
            alpha = ab;
            blockers = vec![k];
        } else if ab < alpha {
            blockers.push(k);
        }
    }
    (alpha, blockers)
}

/// The free points that the step `s` of length `alpha` would push out of the feasible set.
pub(super) fn pushed_out(
    set: &dyn ConstraintSet,
    s: &ContactStep,
    active: &[bool],
    maps: &[Vec<(usize, [f64; 3])>],
    points: &[[f64; 3]],
    alpha: f64,
) -> Vec<usize> {
    (0..active.len())
        .filter(|&k| !active[k])
        .filter(|&k| set.beyond(moved(&maps[k], points[k], &s.u, alpha), 0.0))
        .collect()
}

/// The contact state after an accepted step `s` of length `alpha` (`alpha_full`: the
/// length before the line search; `blockers`: the points that stopped it): the
/// multipliers λ are the step's (clipped at 0); on a fixed set the points that stopped the
/// step join it (one already at the wall blocks with α = 0: only joining lets the iteration
/// move on); a full step on Clarabel's set fixes that set (the active-set Newton returns to
/// Clarabel when the set has to change); points that blocked a Clarabel step are forced
/// into its later subproblems. Counts the steps on a fixed set in `n_polish`.
#[allow(clippy::too_many_arguments)]
pub(super) fn accept_contacts(
    s: ContactStep,
    alpha: f64,
    alpha_full: f64,
    blockers: &[usize],
    lambda: &mut [f64],
    polish: &mut Option<Vec<usize>>,
    forced: &mut [bool],
    n_polish: &mut usize,
) {
    lambda.iter_mut().for_each(|l| *l = 0.0);
    for (&k, &l) in s.active.iter().zip(&s.lambda) {
        lambda[k] = l.max(0.0);
    }
    let full = blockers.is_empty() && alpha >= alpha_full && alpha_full >= 1.0;
    if s.polish {
        *n_polish += 1;
    }
    if polish.is_some() {
        let mut act = s.active.clone();
        act.extend(blockers.iter().copied());
        act.sort_unstable();
        act.dedup();
        *polish = Some(act);
    } else if full {
        *polish = Some(s.active.clone());
    }
    if !s.polish {
        for &k in blockers {
            forced[k] = true;
        }
    }
}
