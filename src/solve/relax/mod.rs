//! `relax`: the equilibrium shape of a vesicle at fixed area (and, optionally, volume), free
//! or in the spherical container, by an augmented Lagrangian with Newton inner iterations
//! on the exact sparse Hessian (docs/conventions.md §3, method (ii)).
//!
//! Outer loop (Bertsekas, *Constrained optimization and Lagrange multiplier methods*, 1982,
//! §2): minimise `Φ(x; ν, ρ)` of [`crate::solve::augmented`] to a tolerance `ω`, then
//! `ν ← ν + ρ c(x)`; `ρ ← 10ρ` when `max|c|` fell by less than a factor 4; `ω ← ω/100`.
//! Inner loop: Newton on `Φ` with a proximal shift (module [`step`]). Rigid modes
//! (translations, rotations about the field axis, all rotations at e = 0) leave `Φ`
//! exactly invariant and are projected out of or pinned in every step.
//!
//! Stopping: the scaled optimality residual `‖∇E + σ∇A + P∇V‖_{M⁻¹} · A / E_ref ≤ tolerance`
//! (`M` = lumped limit-surface areas, `E_ref = 8π + |e| A`, σ and P the reported
//! multipliers) and every relative constraint violation `≤ constraint_tolerance`.
//! Otherwise the status and [`RelaxReason`] say why the solver stopped.
//!
//! The parts, one job each:
//! - [`options`]: [`RelaxOptions`], [`Motion`];
//! - [`state`]: the iterate [`RelaxState`] (checkpoints are `serde(state)`);
//! - [`driver`]: the loop — checkpoints, observer, termination, multiplier updates
//!   (and why it is not argmin's `Executor`);
//! - [`step`]: one Newton step;
//! - [`kkt`]: the step of one convex quadratic model (Woodbury, bordered KKT, refinement);
//! - [`normal_space`]: the normal step space and the rigid modes;
//! - [`residual`]: the scaled residual norms and the rounding bound;
//! - [`active_set`]: the contact set of a [`crate::solve::constraint::ConstraintSet`]
//!   (Clarabel's working set, the active-set Newton step, blocking);
//! - [`line_search`]: backtracking on the merit function;
//! - [`eigen`]: the lowest eigenvalues of the constrained second variation;
//! - [`result`]: [`Relaxed`], [`ContactReport`], [`Progress`], [`RelaxReason`].

mod active_set;
mod cone_ipm;
mod driver;
pub mod eigen;
mod kkt;
mod line_search;
mod normal_space;
pub mod options;
mod residual;
pub mod result;
pub mod state;
mod step;
mod vecops;

pub use eigen::{
    EigenFailure, EigenOutcome, EigenPair, EigenPairOutcome, DENSE_EIGEN_VERTICES,
    DENSE_FALLBACK_VERTICES,
};
pub use normal_space::rigid_modes;
pub use options::{ContactSolver, Motion, RelaxOptions, AUTO_IPM_UNKNOWNS};
pub use residual::lumped_areas;
pub use result::{
    ContactReport, FieldPath, FrozenCause, Progress, RelaxReason, Relaxed, Stage,
    FIELD_ATTEMPT_STEPS, MIN_FIELD_STEP,
};
pub use state::{
    FrozenDetector, RelaxState, CHECKPOINT_VERSION, CHECKPOINT_WALL_TOLERANCE,
    TRANSLATION_FROZEN_STEPS,
};

use crate::error::{Error, Result};
use crate::model::{Confinement, Params, Status};
use crate::solve::augmented::{AugmentedLagrangian, Evaluation, Quantity};
use crate::solve::constraint::ConstraintSet;
use crate::solve::contact::Wall;
use crate::solve::linalg::ShiftedCholesky;
use crate::solve::self_contact::SelfContactSet;
use crate::solve::self_term::SelfTerm;
use crate::solve::warmup::lbfgs_warmup;
use crate::surface::{limit_normals, Discretization, Mesh, QuadratureSpec};
use crate::terms::HessianPattern;
use crate::timing::timed;
use driver::Problem;
use normal_space::{step_normals, translation_part, wall_holds, NormalPattern};
use residual::{scaled_norm, split_norms, translation_norm};
use std::f64::consts::PI;
use vecops::axpy;

/// A reusable solver for one control mesh: discretisation, Hessian pattern and symbolic
/// Cholesky analysis are built once (for continuation and warm starts).
#[derive(Debug)]
pub struct Relaxer {
    mesh: Mesh,
    disc: Discretization,
    pattern: HessianPattern,
    normal: NormalPattern,
    factors: Factors,
    wall: Wall,
    /// σ and P for the multipliers of the next fresh relaxation ([`Relaxer::warm_start`]).
    warm: Option<[f64; 2]>,
    /// The self-contact rows of this mesh (built at the first run with self-contact).
    self_set: Option<SelfContactSet>,
}

/// The initial self-contact penalty ρ times the gap d (a pressure): a row pressed with
/// pressure π is violated by π/ρ = π d / 10⁴ at the first multipliers.
pub const SELF_PENALTY: f64 = 1e4;

/// The factorisations of the step spaces (symbolic analysis once per mesh, numeric per
/// trial step).
#[derive(Debug)]
struct Factors {
    /// The `3#V` space ([`Motion::Full`]).
    chol: ShiftedCholesky,
    /// The normal space.
    chol_normal: ShiftedCholesky,
    /// The confined step space's pattern (normal displacements and one rigid translation,
    /// [`NormalPattern::with_translation`]) and its analysis, built at the first step in
    /// contact.
    translated: Option<(NormalPattern, ShiftedCholesky)>,
    /// The normal step space's pattern with the self-contact couplings met so far and its
    /// analysis ([`normal_space::ExtendedPattern`]).
    extended: Option<normal_space::ExtendedPattern>,
}

impl Relaxer {
    /// Prepares the solver for `mesh` with the default quadrature.
    pub fn new(mesh: &Mesh) -> Result<Relaxer> {
        Relaxer::with_quadrature(mesh, &QuadratureSpec::default())
    }

    /// Prepares the solver for `mesh` with a given quadrature.
    pub fn with_quadrature(mesh: &Mesh, spec: &QuadratureSpec) -> Result<Relaxer> {
        let disc = timed("quadrature", || Discretization::new(mesh, spec))?;
        let pattern = timed("hessian pattern", || HessianPattern::new(&disc))?;
        let (chol, normal, chol_normal) = timed("symbolic analysis", || {
            let chol = ShiftedCholesky::new(pattern.symbolic())?;
            let normal = NormalPattern::new(pattern.symbolic())?;
            let chol_normal = ShiftedCholesky::new(&normal.symbolic)?;
            Ok::<_, crate::error::Error>((chol, normal, chol_normal))
        })?;
        Ok(Relaxer {
            mesh: mesh.clone(),
            disc,
            pattern,
            normal,
            factors: Factors {
                chol,
                chol_normal,
                translated: None,
                extended: None,
            },
            wall: Wall::new(mesh),
            warm: None,
            self_set: None,
        })
    }

    /// Starts the augmented Lagrangian of the next [`Relaxer::relax_with`] without a
    /// checkpoint at the multipliers of σ and P (`ν_A = σ Ā`, `ν_V = P V̄` of that run's
    /// targets) instead of 0: for a continuation step from a neighbouring equilibrium, whose
    /// multipliers are close, so that the first outer iteration already holds the constraints
    /// near their targets. Used once, then cleared.
    pub fn warm_start(&mut self, sigma: f64, pressure: f64) {
        self.warm = Some([sigma, pressure]);
    }

    /// The discretisation in use.
    pub fn discretization(&self) -> &Discretization {
        &self.disc
    }

    /// The control mesh.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Relaxes from control points `x0` (`#V × 3`) to an equilibrium at `params`: area,
    /// optional volume, field e along f; inside the unit-sphere container when
    /// `params.confinement` is `Confined` (then only [`Motion::Normal`]). `observer` is
    /// called after every Newton step.
    ///
    /// Container (module [`crate::solve::contact`]): every vertex limit point stays in the ball.
    /// While the contact set may change, a step is the solution of the convex subproblem
    /// `min ½uᵀ(K + UWUᵀ)u + gᵀu, ‖p_k + V_k u‖ ≤ 1` by Clarabel (the ALM's rank-m part and
    /// the rigid-mode pins enter through auxiliary variables `t = Uᵀu` with weights W).
    /// When two consecutive full subproblem steps identify the same active set, the solver
    /// switches to a primal active-set Newton ("polish"): the bordered KKT system of
    /// [`kkt::model_step`] with the contacts as linearised equalities and `Σ λ_k V_kᵀV_k` (the
    /// constraints' curvature) in the Hessian; a negative multiplier releases its contact,
    /// a free point that reaches the wall blocks the step and joins the active set, a
    /// failed line search (on `Φ + Σ λ_k c_k`) returns to Clarabel.
    ///
    /// Errors: bad input (wrong number of points, non-finite values, a start outside the
    /// container, invalid options). Outcomes that miss the tolerances are not errors: see
    /// `status`.
    pub fn relax(
        &mut self,
        x0: &[[f64; 3]],
        params: &Params,
        opts: &RelaxOptions,
        observer: Option<&mut dyn FnMut(&Progress)>,
    ) -> Result<Relaxed> {
        self.relax_with(x0, params, opts, observer, None, None)
    }

    /// Continuation of method (ii) in the field with an adaptive step, from `x0` (a start
    /// for the field `e0`) to the target `params.field`: relaxes at `e0`, then tries the
    /// target directly. An attempt that does not end in a valid equilibrium is repeated
    /// from the last valid state at half its field step; a valid intermediate state becomes
    /// the start of the next attempt, which aims at the target again. Each attempt starts
    /// at the multipliers σ, P of the last valid state ([`Relaxer::warm_start`]). Attempts
    /// that could still be halved get at most [`FIELD_ATTEMPT_STEPS`] Newton steps; an
    /// attempt whose step is below [`MIN_FIELD_STEP`] when halved ends the continuation,
    /// with that attempt's result. `checkpoint` is handed to the attempts at the target.
    ///
    /// Why adaptive: a fixed ramp (steps of 1.8 in e) cost five converged intermediate
    /// states at (1.2, 0.8, e = −10), 70 of the run's 126 Newton steps at level 4, where
    /// the direct step from e = −1 converges (21 steps at the target).
    pub fn relax_in_field(
        &mut self,
        x0: &[[f64; 3]],
        params: &Params,
        e0: f64,
        opts: &RelaxOptions,
        mut observer: Option<&mut dyn FnMut(&Progress)>,
        mut checkpoint: Option<&mut dyn FnMut(&RelaxState)>,
    ) -> Result<FieldPath> {
        let target = params.field;
        let at = |e: f64| Params {
            field: e,
            ..*params
        };
        let mut taken = Vec::new();
        let mut failed = Vec::new();
        let mut relaxed = {
            let obs: Option<&mut dyn FnMut(&Progress)> = match observer.as_mut() {
                Some(o) => Some(&mut **o),
                None => None,
            };
            self.relax_with(x0, &at(e0), opts, obs, None, None)?
        };
        let mut last = e0;
        let mut step = target - e0;
        while relaxed.status.is_valid() && last != target {
            taken.push(last);
            let x = relaxed.positions.clone();
            let warm = [relaxed.sigma, relaxed.pressure];
            loop {
                let next = if step.abs() >= (target - last).abs() {
                    target
                } else {
                    last + step
                };
                let can_halve = (0.5 * step).abs() >= MIN_FIELD_STEP;
                let o = RelaxOptions {
                    max_iterations: if can_halve {
                        opts.max_iterations.min(FIELD_ATTEMPT_STEPS)
                    } else {
                        opts.max_iterations
                    },
                    ..opts.clone()
                };
                self.warm = Some(warm);
                let obs: Option<&mut dyn FnMut(&Progress)> = match observer.as_mut() {
                    Some(o) => Some(&mut **o),
                    None => None,
                };
                let ck: Option<&mut dyn FnMut(&RelaxState)> = match checkpoint.as_mut() {
                    Some(c) if next == target => Some(&mut **c),
                    _ => None,
                };
                let r = self.relax_with(&x, &at(next), &o, obs, None, ck)?;
                if r.status.is_valid() || !can_halve {
                    relaxed = r;
                    last = next;
                    step = target - last;
                    break;
                }
                failed.push(next);
                step *= 0.5;
            }
        }
        Ok(FieldPath {
            relaxed,
            field: last,
            taken,
            failed,
        })
    }

    /// [`Relaxer::relax`] with checkpoints: `checkpoint` receives the complete solver state
    /// every `opts.checkpoint_every` Newton steps (at the top of an iteration), and
    /// `resume` restarts from such a state (then `x0` is ignored). A resumed run repeats
    /// the uninterrupted one bit for bit: the state holds every quantity the iteration
    /// reads (positions, multipliers, penalty, shifts, tolerances, counters, the contact
    /// set). A state made for other parameters or another mesh size is refused.
    pub fn relax_with(
        &mut self,
        x0: &[[f64; 3]],
        params: &Params,
        opts: &RelaxOptions,
        observer: Option<&mut dyn FnMut(&Progress)>,
        resume: Option<&RelaxState>,
        checkpoint: Option<&mut dyn FnMut(&RelaxState)>,
    ) -> Result<Relaxed> {
        // the warm start is this run's, whether or not it gets past the checks below
        let warm = self.warm.take();
        opts.validate()?;
        let x0: &[[f64; 3]] = match resume {
            Some(st) => {
                st.validate(params, self.mesh.n_vertices())?;
                &st.positions
            }
            None => x0,
        };
        self.mesh.check_positions(x0)?;
        let confined = params.confinement == Confinement::Confined;
        if confined && opts.motion != Motion::Normal {
            return Err(Error::Infeasible(
                "a confined vesicle is relaxed with normal steps only (Motion::Normal)".into(),
            ));
        }
        if opts.fixed_normals && opts.motion != Motion::Normal {
            return Err(Error::Infeasible(
                "fixed_normals applies to normal steps (Motion::Normal) only".into(),
            ));
        }
        let nv = x0.len();
        let contact: Option<&dyn ConstraintSet> = if confined { Some(&self.wall) } else { None };
        // A start shape is inside to the wall tolerance; a checkpoint's iterate may sit
        // outside by a linearisation error (its contacts are enforced to first order per
        // step), up to CHECKPOINT_WALL_TOLERANCE.
        if let Some(set) = contact {
            match resume {
                Some(st) => st.check_container(&self.mesh)?,
                None => {
                    if let Some((k, e)) = set
                        .points(x0)
                        .iter()
                        .map(|q| set.excess(*q))
                        .enumerate()
                        .find(|&(_, e)| e > opts.wall_tolerance)
                    {
                        return Err(Error::Infeasible(format!(
                            "the start shape leaves the container: vertex {k} has its limit point at |x| = {:.12} > 1",
                            1.0 + e
                        )));
                    }
                }
            }
        }
        let a_bar = params.area_abs();
        let mut constraints = vec![(Quantity::Area, a_bar)];
        if let Some(v) = params.volume_abs() {
            constraints.push((Quantity::Volume, v));
        }
        let e_ref = 8.0 * PI + params.field.abs() * a_bar;
        let length = (a_bar / (4.0 * PI)).sqrt();
        let axis = if params.field == 0.0 {
            None
        } else {
            Some(params.field_dir)
        };
        let mut al = AugmentedLagrangian::new(
            &self.disc,
            params.field,
            params.field_dir,
            constraints,
            opts.penalty,
        );
        let mut warmup = None;
        let mut st = match resume {
            Some(st) => {
                let mut st = st.clone();
                // The iterate is `positions + positions_lo`; zero low parts in checkpoints
                // written before they existed.
                if st.positions_lo.is_empty() {
                    st.positions_lo = vec![[0.0; 3]; nv];
                }
                if opts.fixed_normals {
                    if st.fixed_normals.as_ref().map(|n| n.len()) != Some(nv) {
                        return Err(Error::Infeasible(
                            "the checkpoint holds no fixed normals for this run (fixed_normals)"
                                .into(),
                        ));
                    }
                } else {
                    st.fixed_normals = None;
                }
                st
            }
            None => {
                let mut x = x0.to_vec();
                if !confined && opts.lbfgs_iterations > 0 {
                    let n0 = limit_normals(&self.mesh, &x);
                    let (xw, w) = lbfgs_warmup(&al, &x, &n0, opts.lbfgs_iterations)?;
                    x = xw;
                    warmup = Some(w);
                }
                RelaxState {
                    format_version: CHECKPOINT_VERSION,
                    area: params.area,
                    volume: params.volume,
                    field: params.field,
                    field_dir: params.field_dir,
                    confined,
                    // The iterate is kept in two parts, x + x_lo (x_lo the low parts,
                    // |x_lo| ≤ ulp(x)/2): near convergence the Newton corrections are
                    // below f64's resolution ε|x| of the control points, and rounding the
                    // iterate to f64 perturbs the residual by about ‖H δx‖ (at 10242
                    // vertices ~1e-8, the tolerance). The energy is evaluated from
                    // position differences within each face
                    // ([`crate::terms::energy_split`]), so the split iterate is resolved
                    // on the scale of the stencil instead.
                    positions_lo: vec![[0.0; 3]; nv],
                    // the graph's normals: those of the start after any warm-up
                    fixed_normals: opts.fixed_normals.then(|| limit_normals(&self.mesh, &x)),
                    positions: x,
                    multipliers: al.multipliers.clone(),
                    penalty: al.penalty,
                    shift: opts.shift_init,
                    omega: (1e-2f64).max(opts.tolerance),
                    prev_violation: None,
                    newton: 0,
                    outer: 0,
                    factorizations: 0,
                    last_step: 0.0,
                    lambda: vec![0.0; nv],
                    polish: None,
                    forced: vec![false; nv],
                    cone_shift: opts.shift_init,
                    cone_steps: 0,
                    polish_steps: 0,
                    translation_off: false,
                    translation_returns: 0,
                    frozen: FrozenDetector::new(),
                    last_translating: false,
                    last_floor: None,
                    self_multipliers: Vec::new(),
                    self_penalty: 0.0,
                    self_prev_violation: None,
                    self_weights: Vec::new(),
                }
            }
        };
        // Self-contact (docs/conventions.md §7): the term S of Φ (solve::self_term) on the
        // fine-point rows; the start must not cross itself or violate the gap.
        if let Some(gap) = opts.self_contact_gap {
            if self.self_set.is_none() {
                self.self_set = Some(SelfContactSet::for_solve(&self.mesh)?);
            }
            let set = self.self_set.as_ref().expect("built above");
            let n_fine = set.fine_mesh().n_vertices();
            if resume.is_none() {
                set.check_start(&self.mesh, &st.positions, gap)?;
            }
            if st.self_weights.len() != n_fine {
                st.self_weights = set.point_areas(&st.positions);
            }
            if st.self_multipliers.len() != 2 * n_fine {
                st.self_multipliers = vec![0.0; 2 * n_fine];
            }
            if st.self_penalty <= 0.0 {
                st.self_penalty = SELF_PENALTY / gap;
            }
            al.self_contact = Some(SelfTerm {
                set,
                gap,
                weights: st.self_weights.clone(),
                multipliers: st.self_multipliers.clone(),
                penalty: st.self_penalty,
            });
        }
        if let (Some([sigma, pressure]), None) = (warm, resume) {
            st.multipliers = al
                .constraints
                .iter()
                .map(|&(q, t)| match q {
                    Quantity::Area => sigma * t,
                    Quantity::Volume => pressure * t,
                })
                .collect();
        }
        al.multipliers.clone_from(&st.multipliers);
        al.penalty = st.penalty;
        let ev: Evaluation = al.evaluate_split(&st.positions, Some(&st.positions_lo))?;
        let mut problem = Problem {
            mesh: &self.mesh,
            disc: &self.disc,
            pattern: &self.pattern,
            normal: &self.normal,
            factors: &mut self.factors,
            contact,
            al,
            opts,
            e_ref,
            length,
            axis,
        };
        if resume.is_none() {
            st.polish = problem.initial_contacts(x0);
        }
        let (status, reason, ev) = problem.run(&mut st, ev, resume.is_some(), observer, checkpoint);
        let al = &problem.al;
        let x = st.positions;
        let lambda = st.lambda;

        let mu = al.first_order_multipliers(&ev);
        let viol = al.violations(&ev);
        let mut g = al.gradient(&ev);
        let mass = lumped_areas(&self.disc, &x);
        let normals = step_normals(&self.mesh, &x, st.fixed_normals.as_deref());
        // the modes of the step and of the residual (`Problem::assess`): with a translation
        // of a contact-free confined shape among them
        let held = wall_holds(confined, &lambda);
        let modes = rigid_modes(&x, axis, held);
        let contact = match contact {
            Some(set) => {
                let points = set.points(&x);
                axpy(1.0, &set.force_gradient(&points, &lambda), &mut g);
                // P Σ_i ∇V_h (the volume constraint's column is ∇V_h / V̄)
                let volume_force = match (al.constraint_columns(&ev).get(1), mu.get(1)) {
                    (Some(col), Some(&p)) => {
                        let t = translation_part(col);
                        let v_bar = params.volume_abs().unwrap_or(0.0);
                        t.map(|c| p * c * v_bar)
                    }
                    _ => [0.0; 3],
                };
                Some(set.report(
                    &self.disc,
                    &x,
                    &points,
                    &lambda,
                    &mass,
                    params,
                    volume_force,
                    st.cone_steps,
                    st.polish_steps,
                ))
            }
            None => None,
        };
        // the self-contact forces λ_p of the rows (already in g through ∇S)
        let self_contact = match (&al.self_contact, &ev.self_contact) {
            (Some(t), Some(s)) => Some(t.report(&x, s)),
            _ => None,
        };
        let self_violation = ev.self_contact.as_ref().map(|s| s.violation);
        let self_rows = ev.self_contact.as_ref().map_or_else(Vec::new, |s| {
            s.rows
                .iter()
                .filter(|r| r.force > 0.0)
                .map(|r| (r.force, r.constraint.clone()))
                .collect()
        });
        let (res_n, res_t) = split_norms(&g, &normals, &modes, &mass, ev.values[0], e_ref);
        let residual = match opts.motion {
            Motion::Full => scaled_norm(&g, &mass, ev.values[0], e_ref),
            Motion::Normal if held => res_n.hypot(translation_norm(&g, ev.values[0], e_ref)),
            Motion::Normal => res_n,
        };
        // These evaluate at an iterate the solve evaluated already: they fail only for
        // input refused before it started.
        let (bending, flexo) = al.energy_parts(&x)?;
        let area_abs = ev.values[0];
        let volume_abs = match ev.values.get(1) {
            Some(&v) => v,
            None => crate::terms::energy(&self.disc, &x, &[&crate::terms::Volume])?,
        };
        // The model forbids self-intersection (docs/conventions.md §1); no constraint keeps the
        // surface from passing through itself yet, so a converged state is checked.
        let self_intersections = timed("self-intersection check", || {
            crate::surface::self_intersections(&self.mesh, &x)
        })?
        .len();
        let (status, reason) = if status == Status::Converged && self_intersections > 0 {
            (
                Status::SelfIntersecting,
                RelaxReason::SelfIntersecting {
                    pairs: self_intersections,
                },
            )
        } else {
            (status, reason)
        };
        Ok(Relaxed {
            positions: x,
            energy: bending + flexo,
            bending,
            flexo,
            area: area_abs / (4.0 * PI),
            volume: volume_abs / (4.0 * PI / 3.0),
            sigma: mu[0],
            pressure: mu.get(1).copied().unwrap_or(0.0),
            residual,
            tangential_residual: res_t,
            motion: opts.motion,
            area_error: viol[0].abs(),
            volume_error: viol.get(1).map(|c| c.abs()),
            iterations: st.newton,
            outer_iterations: st.outer,
            factorizations: st.factorizations,
            contact,
            warmup,
            self_intersections,
            self_contact,
            self_gap: opts.self_contact_gap,
            self_violation,
            self_rows,
            status,
            reason,
        })
    }
}

/// One-off [`Relaxer::relax`] on `mesh` with the default quadrature.
pub fn relax(
    mesh: &Mesh,
    x0: &[[f64; 3]],
    params: &Params,
    opts: &RelaxOptions,
    observer: Option<&mut dyn FnMut(&Progress)>,
) -> Result<Relaxed> {
    Relaxer::new(mesh)?.relax(x0, params, opts, observer)
}
