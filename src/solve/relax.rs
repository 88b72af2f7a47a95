//! `relax`: the equilibrium shape of a free vesicle at fixed area (and, optionally, volume)
//! by an augmented Lagrangian with Newton inner iterations (DESIGN.md §3).
//!
//! Outer loop (Bertsekas, *Constrained optimization and Lagrange multiplier methods*, 1982,
//! §2): minimise `Φ(x; ν, ρ)` of [`super::augmented`] to a tolerance `ω`, then
//! `ν ← ν + ρ c(x)`; `ρ ← 10ρ` when `max|c|` fell by less than a factor 4; `ω ← ω/100`.
//!
//! Inner loop: Newton on `Φ` with the exact Hessian. The sparse part is factorised by
//! sparse Cholesky (symbolic analysis once per mesh) with a shift,
//! `K = ∇²E + Σ μ_k ∇²Q_k + τ s I` (`s` = mean |diagonal|), the rank-`m` part `ρ C Cᵀ` by
//! Sherman–Morrison–Woodbury. The shift is the Hessian of a proximal term
//! `(τ s/2)|x − x_k|²` re-centred at every iterate: it changes the step, never the
//! stationary point, so the converged shape and energy do not depend on it. `τ` is raised
//! ×10 until `K` is positive definite (and after a failed line search) and lowered ÷10 after
//! each full step, down to `shift_min`. It damps the soft tangential modes of the control
//! points far from the solution and vanishes (relative to them) near it.
//!
//! Rigid modes: translations, and rotations about the field axis (all rotations at e = 0)
//! leave `Φ` exactly invariant; they are projected out of every step (so the shape does not
//! drift and `K` needs no shift for them beyond `shift_min`).
//!
//! Stopping: the scaled optimality residual `‖∇E + σ∇A + P∇V‖_{M⁻¹} · A / E_ref ≤ tolerance`
//! (`M` = lumped limit-surface areas `m_i = ∫ N_i dA`, `E_ref = 8π + |e| A`, σ and P the
//! reported multipliers) and every relative constraint violation `≤ constraint_tolerance`.
//! Otherwise the status says why the solver stopped.

use super::augmented::{AugmentedLagrangian, Evaluation, Quantity};
use super::contact::{
    angle_segments, blocking_step, dense_normal_gradient, normal_gradient, polar_angle, Wall,
};
use super::container::{solve_cone_qp, BallConstraint, ConeQp, ContactStatus};
use super::linalg::ShiftedCholesky;
use super::warmup::{lbfgs_warmup, Warmup};
use crate::error::{Error, Result};
use crate::model::{Confinement, Params, Status};
use crate::surface::{limit_normals, Discretization, Mesh, QuadratureSpec};
use crate::terms::HessianPattern;
use faer::sparse::SparseColMat;
use std::f64::consts::PI;

/// Which motions of the control points a Newton step may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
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

/// Options of [`relax`].
#[derive(Debug, Clone, PartialEq)]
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
    /// Newton steps between checkpoints of [`Relaxer::relax_with`] (default 10; 0: never).
    pub checkpoint_every: usize,
    /// L-BFGS iterations (argmin, module [`super::warmup`]) before the Newton steps, free
    /// vesicles only (default 0: off).
    pub lbfgs_iterations: u64,
    /// [`Motion::Normal`] only: move every control point along the limit normal of the
    /// *start* shape, fixed for the whole run, instead of the normal at every iterate
    /// (default false). The step space is then one fixed affine space, the normal graph
    /// `x⁰ + N⁰ u` over the start, and the solver finds a stationary point of the energy on
    /// it: a well-defined function E*(a, v, e) of the parameters, whose derivatives are the
    /// multipliers exactly (the envelope identities of DESIGN.md §1). Meant for small changes
    /// of the parameters from a relaxed start (continuation, derivatives); with moving normals
    /// the relaxed state depends on the path by the tangential residual times the drift.
    pub fixed_normals: bool,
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
        }
    }
}

impl RelaxOptions {
    fn validate(&self) -> Result<()> {
        let pos = super::positive_option;
        pos("tolerance", self.tolerance)?;
        pos("constraint_tolerance", self.constraint_tolerance)?;
        pos("penalty", self.penalty)?;
        pos("penalty_max", self.penalty_max)?;
        pos("shift_init", self.shift_init)?;
        pos("shift_min", self.shift_min)?;
        pos("shift_max", self.shift_max)?;
        pos("max_step", self.max_step)?;
        pos("wall_tolerance", self.wall_tolerance)?;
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

/// Outcome of [`Relaxer::relax_through_fields`]: the last positions, or the field at which
/// the continuation stopped with that relaxation.
pub type FieldContinuation = std::result::Result<Vec<[f64; 3]>, (f64, Relaxed)>;

/// Newton steps without progress after which [`Relaxer::relax_with`] stops as stalled.
const FROZEN_STEPS: usize = 10;
/// Frozen steps after which the rigid translation leaves the confined step space for
/// good. With t in it, so are the tangential parts of the translations (`d = N u + 1⊗t`,
/// `u = −Nᵀ(1⊗t)`), whose curvature is that of tangential motions: of the size of the
/// discretisation error and of either sign. At 10242 vertices, e = −1, one is slightly
/// concave (the model needs a proximal shift ≥ 1e-8 of the diagonal with t, 2e-9 without);
/// the proximal steps then drift along it, the residual growing from 4e-8 by 5 % a step
/// with the energy unchanged. By then t has balanced the wall forces (translation part of
/// the residual 3e-14); the normal steps without it converge in one step, the total wall
/// force still P ∂V_h/∂t to 2e-10 of Σ λ.
pub const TRANSLATION_FROZEN_STEPS: usize = 3;
/// Relative energy change below which a Newton step counts as making no progress (with a
/// residual not halved since the streak began).
const FROZEN_ENERGY_TOLERANCE: f64 = 1e-13;

/// Detects a frozen iteration: [`FROZEN_STEPS`] Newton steps in a row that leave the
/// energy unchanged (relative change ≤ [`FROZEN_ENERGY_TOLERANCE`] against the energy where
/// the streak began) without halving the residual reached there (e.g. a contact set that
/// does not settle, each step undoing the last).
#[derive(Debug, Clone, Copy)]
struct FrozenDetector {
    streak: usize,
    reference: (f64, f64),
}

impl FrozenDetector {
    fn new() -> FrozenDetector {
        FrozenDetector {
            streak: 0,
            reference: (f64::NAN, f64::INFINITY),
        }
    }

    /// Records a step that reached `energy` with optimality residual `res`; true when the
    /// run is frozen.
    fn observe(&mut self, energy: f64, res: f64) -> bool {
        let unchanged =
            (energy - self.reference.0).abs() <= FROZEN_ENERGY_TOLERANCE * energy.abs().max(1.0);
        if unchanged && res > 0.5 * self.reference.1 {
            self.streak += 1;
        } else {
            self.streak = 0;
            self.reference = (energy, res);
        }
        self.streak >= FROZEN_STEPS
    }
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
    /// How the solve ended (only `Converged` meets the tolerances).
    pub status: Status,
    /// Why it stopped, in words.
    pub reason: String,
}

/// The complete state of [`Relaxer::relax_with`] at the top of a Newton step: enough to
/// resume the run exactly (JSON via serde; floats round-trip exactly).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RelaxState {
    /// The problem it belongs to: a, v, e, f, container.
    pub area: f64,
    /// Reduced volume (None: free).
    pub volume: Option<f64>,
    /// Field e.
    pub field: f64,
    /// Field direction.
    pub field_dir: [f64; 3],
    /// In the container.
    pub confined: bool,
    /// Control points.
    pub positions: Vec<[f64; 3]>,
    /// Their low parts (the iterate is `positions + positions_lo`, see [`Relaxer::relax_with`];
    /// empty in checkpoints written before they existed: zero).
    #[serde(default)]
    pub positions_lo: Vec<[f64; 3]>,
    /// Augmented-Lagrangian multipliers ν and penalty ρ.
    pub multipliers: Vec<f64>,
    /// Penalty ρ.
    pub penalty: f64,
    /// Proximal shift τ.
    pub shift: f64,
    /// Inner tolerance ω.
    pub omega: f64,
    /// Constraint violation at the last multiplier update (None before the first).
    pub prev_violation: Option<f64>,
    /// Newton steps, multiplier updates, factorisations so far.
    pub newton: usize,
    /// Multiplier updates so far.
    pub outer: usize,
    /// Factorisations so far.
    pub factorizations: usize,
    /// Last line-search step.
    pub last_step: f64,
    /// Contact multipliers per vertex.
    pub lambda: Vec<f64>,
    /// The fixed contact set, if any.
    pub polish: Option<Vec<usize>>,
    /// Candidates forced into Clarabel's subproblem.
    pub forced: Vec<bool>,
    /// Clarabel's convexifying shift.
    pub cone_shift: f64,
    /// Clarabel and active-set step counts.
    pub cone_steps: usize,
    /// Active-set steps.
    pub polish_steps: usize,
    /// The start's limit normals of a run with `fixed_normals` (None otherwise).
    #[serde(default)]
    pub fixed_normals: Option<Vec<[f64; 3]>>,
    /// The rigid translation has left the confined step space
    /// ([`TRANSLATION_FROZEN_STEPS`]).
    #[serde(default)]
    pub translation_off: bool,
}

impl RelaxState {
    /// Refuses a state made for other parameters or another mesh.
    fn check(&self, p: &Params, n_vertices: usize) -> Result<()> {
        let same = self.area == p.area
            && self.volume == p.volume
            && self.field == p.field
            && self.field_dir == p.field_dir
            && self.confined == (p.confinement == Confinement::Confined);
        if !same {
            return Err(Error::Infeasible(format!(
                "the checkpoint is for a = {}, v = {:?}, e = {}, f = {:?}, {}; not for this run",
                self.area,
                self.volume,
                self.field,
                self.field_dir,
                if self.confined { "confined" } else { "free" }
            )));
        }
        let n = n_vertices;
        let lo_ok = self.positions_lo.is_empty() || self.positions_lo.len() == n;
        if self.positions.len() != n || !lo_ok || self.lambda.len() != n || self.forced.len() != n {
            return Err(Error::Infeasible(format!(
                "the checkpoint has {} control points; the mesh has {n}",
                self.positions.len()
            )));
        }
        Ok(())
    }
}

/// The container's reactions at a relaxed confined state (module [`super::contact`]).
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

/// A reusable solver for one control mesh: discretisation, Hessian pattern and symbolic
/// Cholesky analysis are built once (for continuation and warm starts).
#[derive(Debug)]
pub struct Relaxer {
    mesh: Mesh,
    disc: Discretization,
    pattern: HessianPattern,
    chol: ShiftedCholesky,
    normal: NormalPattern,
    chol_normal: ShiftedCholesky,
    /// The confined step space's pattern (normal displacements and one rigid translation,
    /// [`NormalPattern::with_translation`]) and its analysis, built at the first step in
    /// contact.
    translated: Option<(NormalPattern, ShiftedCholesky)>,
    wall: Wall,
}

/// The vertex-level pattern (`#V × #V`) of `Nᵀ H N` (N: one unit normal per vertex) and,
/// for every entry of the `3#V` pattern, the index of its vertex block in it.
#[derive(Debug)]
struct NormalPattern {
    symbolic: faer::sparse::SymbolicSparseColMat<usize>,
    /// For every stored entry of the full Hessian: the index of its (row vertex, column
    /// vertex) entry in the reduced values.
    target: Vec<usize>,
}

impl NormalPattern {
    fn new(full: &faer::sparse::SymbolicSparseColMat<usize>) -> Result<NormalPattern> {
        NormalPattern::build(full, false)
    }

    /// The pattern of the step space `d = N u + 1 ⊗ t` (normal displacements u and a rigid
    /// translation t): `#V + 3` unknowns, the last 3 rows and columns dense. The Hessian of
    /// Φ has no entries there (Φ is translation invariant, `H (1 ⊗ t) = 0`); the contacts'
    /// curvature fills them.
    fn with_translation(full: &faer::sparse::SymbolicSparseColMat<usize>) -> Result<NormalPattern> {
        NormalPattern::build(full, true)
    }

    fn build(
        full: &faer::sparse::SymbolicSparseColMat<usize>,
        translation: bool,
    ) -> Result<NormalPattern> {
        let cp = full.col_ptr();
        let ri = full.row_idx();
        let nv = full.ncols() / 3;
        let extra = if translation { 3 } else { 0 };
        let mut col_ptr = vec![0usize];
        let mut rows = Vec::new();
        for b in 0..nv {
            for &r in &ri[cp[3 * b]..cp[3 * b + 1]] {
                if r % 3 == 0 {
                    rows.push(r / 3);
                }
            }
            rows.extend(nv..nv + extra);
            col_ptr.push(rows.len());
        }
        for _ in 0..extra {
            rows.extend(0..nv + extra);
            col_ptr.push(rows.len());
        }
        let mut target = vec![0usize; ri.len()];
        for j in 0..full.ncols() {
            let b = j / 3;
            let vr = &rows[col_ptr[b]..col_ptr[b + 1]];
            for k in cp[j]..cp[j + 1] {
                let a = ri[k] / 3;
                let t = vr.binary_search(&a).map_err(|_| {
                    Error::Mesh("Hessian pattern: vertex blocks are not dense".into())
                })?;
                target[k] = col_ptr[b] + t;
            }
        }
        let n = nv + extra;
        let symbolic = faer::sparse::SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows);
        Ok(NormalPattern { symbolic, target })
    }

    /// `Nᵀ H N` with unit normals `n` (`#V`).
    fn reduce(&self, h: &SparseColMat<usize, f64>, n: &[[f64; 3]]) -> SparseColMat<usize, f64> {
        let hr = h.as_ref();
        let mut vals = vec![0.0; self.symbolic.row_idx().len()];
        let hv = hr.val();
        let cp = hr.symbolic().col_ptr();
        let ri = hr.symbolic().row_idx();
        for j in 0..hr.ncols() {
            let nb = n[j / 3][j % 3];
            for k in cp[j]..cp[j + 1] {
                let r = ri[k];
                vals[self.target[k]] += n[r / 3][r % 3] * hv[k] * nb;
            }
        }
        SparseColMat::new(self.symbolic.clone(), vals)
    }
}

/// Why a trial shift gave no step.
enum StepFailure {
    /// The factorisation broke down or the model `K + U W Uᵀ` is not convex.
    NotConvex,
}

/// Newton direction of a convex model `(K + Σ_k w_k u_k u_kᵀ) d = −g`, `K = h + shift·I`
/// factorised sparsely, the rank-m part by Sherman–Morrison–Woodbury. Convexity is checked
/// through the inertia (Haynsworth): `neg(K + UWUᵀ) = neg(K) − neg(W⁻¹ + UᵀK⁻¹U)`.
///
/// With equality rows `eq = [(b_i, h_i)]` it solves the bordered (KKT) system of
/// `min ½dᵀ(K + UWUᵀ)d + gᵀd  s.t.  b_iᵀd = h_i` instead: with `Y = [U G]`,
///
/// ```text
/// [W⁻¹ + UᵀK⁻¹U   UᵀK⁻¹G] [z]   [−UᵀK⁻¹g    ]
/// [GᵀK⁻¹U         GᵀK⁻¹G] [λ] = [−GᵀK⁻¹g − h],   d = −K⁻¹(g + U z + G λ),
/// ```
///
/// and returns the multipliers λ of `K̃d + g + Gλ = 0` as well.
fn model_step(
    chol: &mut ShiftedCholesky,
    h: &mut SparseColMat<usize, f64>,
    shift: f64,
    g: &[f64],
    cols: &[(Vec<f64>, f64)],
    eq: &[(Vec<f64>, f64)],
) -> std::result::Result<(Vec<f64>, Vec<f64>), StepFailure> {
    let (neg, zero) = chol.factor(h, shift).ok_or(StepFailure::NotConvex)?;
    if zero > 0 {
        return Err(StepFailure::NotConvex);
    }
    let mut rhs: Vec<Vec<f64>> = vec![g.iter().map(|v| -v).collect()];
    rhs.extend(cols.iter().map(|c| c.0.clone()));
    rhs.extend(eq.iter().map(|c| c.0.clone()));
    chol.solve(&mut rhs);
    let m = cols.len();
    let na = eq.len();
    let y = |i: usize| -> &[f64] {
        if i < m {
            &cols[i].0
        } else {
            &eq[i - m].0
        }
    };
    let mut s = vec![vec![0.0; m]; m];
    for i in 0..m {
        for j in 0..m {
            s[i][j] = 0.5 * (dotv(y(i), &rhs[1 + j]) + dotv(y(j), &rhs[1 + i]));
        }
        s[i][i] += 1.0 / cols[i].1;
    }
    if small_negative_count(&s) != Some(neg) {
        return Err(StepFailure::NotConvex);
    }
    let t = m + na;
    let mut big = nalgebra::DMatrix::<f64>::zeros(t, t);
    let mut b = nalgebra::DVector::<f64>::zeros(t);
    for i in 0..t {
        for j in 0..t {
            big[(i, j)] = if i < m && j < m {
                s[i][j]
            } else {
                0.5 * (dotv(y(i), &rhs[1 + j]) + dotv(y(j), &rhs[1 + i]))
            };
        }
        b[i] = dotv(y(i), &rhs[0]);
        if i >= m {
            b[i] -= eq[i - m].1;
        }
    }
    let lu = big.lu();
    let mut z = lu.solve(&b).ok_or(StepFailure::NotConvex)?;
    let mut d = rhs[0].clone();
    for j in 0..t {
        axpy(-z[j], &rhs[1 + j], &mut d);
    }
    // Iterative refinement on the exact operator: K is nearly singular along the rigid
    // translations (zero modes of Φ that only the contact rows fix; the shift can be
    // 1e-10 of the diagonal), and the bordered solve above loses digits to it — at 10242
    // vertices enough to leave the multipliers, and so the optimality residual, at 2e-7.
    // Residuals r_u = −g − (K + Y W Yᵀ) u − Σ λ_k a_k, r_k = b_k − a_kᵀ u, and the same
    // factorisations solve for the correction.
    for _ in 0..REFINEMENT_STEPS {
        let mut ru: Vec<f64> = sym_lower_matvec(h, &d);
        axpy(shift, &d, &mut ru);
        for c in cols {
            axpy(c.1 * dotv(&c.0, &d), &c.0, &mut ru);
        }
        for (k, c) in eq.iter().enumerate() {
            axpy(z[m + k], &c.0, &mut ru);
        }
        for (r, gi) in ru.iter_mut().zip(g) {
            *r = -gi - *r;
        }
        let rc: Vec<f64> = eq.iter().map(|c| c.1 - dotv(&c.0, &d)).collect();
        let mut corr = vec![ru];
        chol.solve(&mut corr);
        let mut bc = nalgebra::DVector::<f64>::zeros(t);
        for i in 0..t {
            bc[i] = dotv(y(i), &corr[0]);
            if i >= m {
                bc[i] -= rc[i - m];
            }
        }
        let Some(dz) = lu.solve(&bc) else { break };
        let mut du = corr.pop().expect("one column");
        for j in 0..t {
            axpy(-dz[j], &rhs[1 + j], &mut du);
        }
        axpy(1.0, &du, &mut d);
        z += dz;
    }
    if d.iter().all(|v| v.is_finite()) && z.iter().all(|v| v.is_finite()) {
        Ok((d, z.iter().skip(m).copied().collect()))
    } else {
        Err(StepFailure::NotConvex)
    }
}

/// Iterative-refinement steps of [`model_step`]'s solve.
const REFINEMENT_STEPS: usize = 2;

/// `H v` for a symmetric `H` given by its lower triangle (entries above the diagonal, if
/// stored, are ignored).
fn sym_lower_matvec(h: &SparseColMat<usize, f64>, v: &[f64]) -> Vec<f64> {
    sym_lower_apply(h, v, |a| a)
}

/// `F(H) v` with `F` applied to every entry of the symmetric `H` (lower triangle).
fn sym_lower_apply(h: &SparseColMat<usize, f64>, v: &[f64], f: impl Fn(f64) -> f64) -> Vec<f64> {
    let s = h.symbolic();
    let (cp, ri) = (s.col_ptr(), s.row_idx());
    let vals = h.val();
    let mut y = vec![0.0; v.len()];
    for j in 0..v.len() {
        for t in cp[j]..cp[j + 1] {
            let i = ri[t];
            let a = f(vals[t]);
            if i > j {
                y[i] += a * v[j];
                y[j] += a * v[i];
            } else if i == j {
                y[i] += a * v[j];
            }
        }
    }
    y
}

/// Candidates of a Clarabel step: vertices whose limit point lies within this distance of
/// the wall (others that would leave are added on the fly).
const CANDIDATE_BAND: f64 = 0.03;
/// A candidate whose limit point ends within this distance of the wall is active.
const ACTIVE_BAND: f64 = 1e-7;
/// Clarabel's tolerances for the contact subproblem.
const CONE_TOL: f64 = 1e-11;

fn norm3(p: [f64; 3]) -> f64 {
    (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()
}

/// One step of the confined solver in the normal step space.
struct ContactStep {
    /// Normal displacements.
    u: Vec<f64>,
    /// The active contacts after the step and their multipliers λ_k.
    active: Vec<usize>,
    lambda: Vec<f64>,
    /// On a fixed contact set (else on the working set Clarabel just chose).
    polish: bool,
}

/// Adds `λ V_kᵀ V_k` (the Hessian of `λ c_k` in the normal step space) to `h`; its entries
/// lie in the pattern (the one-ring of k is inside the stencil of every face at k).
fn add_gram(h: &mut SparseColMat<usize, f64>, map: &[(usize, [f64; 3])], lambda: f64) {
    if lambda == 0.0 {
        return;
    }
    let (cp, ri) = {
        let s = h.symbolic();
        (s.col_ptr().to_vec(), s.row_idx().to_vec())
    };
    let vals = h.val_mut();
    for &(j, vj) in map {
        let rows = &ri[cp[j]..cp[j + 1]];
        for &(i, vi) in map {
            if let Ok(t) = rows.binary_search(&i) {
                vals[cp[j] + t] += lambda * (vi[0] * vj[0] + vi[1] * vj[1] + vi[2] * vj[2]);
            }
        }
    }
}

/// The working contact set from Clarabel: the candidates active at the solution of
/// `min ½uᵀ(K + UWUᵀ)u + gᵀu` subject to `‖p_k + V_k u‖ ≤ 1`, with `t = Uᵀu` as
/// auxiliary variables. Clarabel needs `K = hn + shift·s·I` positive semidefinite on its
/// own: `cone_shift` (relative to `s`) is raised until the factorisation shows it, and
/// lowered after. If Clarabel fails: the candidates now at the wall.
#[allow(clippy::too_many_arguments)]
fn identify_contacts(
    chol: &mut ShiftedCholesky,
    hn: &mut SparseColMat<usize, f64>,
    cone_shift: &mut f64,
    scale: f64,
    g: &[f64],
    wc: &[(Vec<f64>, f64)],
    cands: &[usize],
    maps: &[Vec<(usize, [f64; 3])>],
    points: &[[f64; 3]],
) -> Vec<usize> {
    let at_wall = || -> Vec<usize> {
        cands
            .iter()
            .copied()
            .filter(|&k| norm3(points[k]) >= 1.0 - ACTIVE_BAND)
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
    let balls: Vec<BallConstraint> = cands
        .iter()
        .map(|&k| BallConstraint {
            center: points[k],
            map: maps[k].clone(),
        })
        .collect();
    let sol = match solve_cone_qp(
        &ConeQp {
            n: nv + m,
            p_upper: &p_upper,
            q: &q,
            equalities: &equalities,
            balls: &balls,
        },
        CONE_TOL,
    ) {
        Ok(s) if s.status != ContactStatus::Failed && s.y.iter().all(|v| v.is_finite()) => s,
        _ => return at_wall(),
    };
    cands
        .iter()
        .zip(&sol.radii)
        .filter(|(_, &r)| r >= 1.0 - ACTIVE_BAND)
        .map(|(&k, _)| k)
        .collect()
}

/// An active-set Newton step: [`model_step`] with the working contacts as linearised
/// equalities `∇c_kᵀu = −c_k`. The contacts with a negative multiplier are released and
/// the step recomputed (at most 10 times); a released contact that the new step would push
/// out of the container (its linearised radius > 1: released together, the coupled points
/// push each other out, block the next step at the wall and rejoin, and the contact set
/// cycles) rejoins the working set and stays in it for this step. `fixed`: the working set
/// is the fixed set of the previous steps; the step counts as on a fixed set only if
/// nothing was released.
#[allow(clippy::too_many_arguments)]
fn polish_step(
    chol: &mut ShiftedCholesky,
    hn: &mut SparseColMat<usize, f64>,
    shift: f64,
    g: &[f64],
    wc: &[(Vec<f64>, f64)],
    working: &[usize],
    maps: &[Vec<(usize, [f64; 3])>],
    points: &[[f64; 3]],
    fixed: bool,
) -> std::result::Result<ContactStep, StepFailure> {
    let nv = g.len();
    let mut act = working.to_vec();
    let mut released = false;
    let mut out: Vec<usize> = Vec::new(); // released in this call
    let mut sticky: Vec<usize> = Vec::new(); // rejoined: not released again
    for _ in 0..10 {
        let eq: Vec<(Vec<f64>, f64)> = act
            .iter()
            .map(|&k| {
                let p = points[k];
                (
                    dense_normal_gradient(&maps[k], p, nv),
                    0.5 * (1.0 - (p[0] * p[0] + p[1] * p[1] + p[2] * p[2])),
                )
            })
            .collect();
        let (u, lam) = model_step(chol, hn, shift, g, wc, &eq)?;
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
                norm3(q) > 1.0 + 1e-12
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

/// `Nᵀ v`: the normal component of `v` (`3#V`) at every vertex.
fn normal_part(v: &[f64], n: &[[f64; 3]]) -> Vec<f64> {
    n.iter()
        .enumerate()
        .map(|(i, n)| v[3 * i] * n[0] + v[3 * i + 1] * n[1] + v[3 * i + 2] * n[2])
        .collect()
}

/// `Σ_i v_i` (3): the component of `v` (`3#V`) along the rigid translations.
fn translation_part(v: &[f64]) -> [f64; 3] {
    let mut t = [0.0; 3];
    for (i, vi) in v.iter().enumerate() {
        t[i % 3] += vi;
    }
    t
}

/// The translation part of a residual on the residual's scale: `|Σ_i r_i| / √A · A / E_ref`
/// (a net force over the whole area, as `‖·‖_{M⁻¹}` weighs a vertex's by its own). In the
/// container, `Σ_i r_i` is minus the total wall force plus `Σ_i ∇Φ_i` (zero by translation
/// invariance up to the volume quadrature's).
fn translation_norm(r: &[f64], area: f64, e_ref: f64) -> f64 {
    let t = translation_part(r);
    norm3(t) / area.sqrt() * area / e_ref
}

/// Smallest `|Nᵀ r|` (of a unit rigid mode `r`) for which its normal trace counts as a
/// mode: rotations of a (nearly) rotation-invariant shape about its axis are tangential,
/// their traces are noise and must not be pinned or deflated.
const MIN_TRACE: f64 = 1e-2;

/// Orthonormal basis of the normal traces `Nᵀ r` of the (unit) rigid modes `r`, skipping
/// those with `|Nᵀ r| < MIN_TRACE`.
fn normal_traces(modes: &[Vec<f64>], n: &[[f64; 3]]) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = Vec::new();
    for r in modes {
        let mut v = normal_part(r, n);
        let n0 = dotv(&v, &v).sqrt();
        if n0 < MIN_TRACE * dotv(r, r).sqrt() {
            continue;
        }
        for _ in 0..2 {
            for q in &out {
                let a = dotv(q, &v);
                axpy(-a, q, &mut v);
            }
        }
        let nv = dotv(&v, &v).sqrt();
        if nv > 1e-8 * n0.max(1e-300) && nv > 0.0 {
            v.iter_mut().for_each(|x| *x /= nv);
            out.push(v);
        }
    }
    out
}

/// Scaled norms of the normal part of `r` (`3#V`) — without its components along the
/// normal traces of the rigid motions, which a normal step cannot change — and of the
/// tangential part.
fn split_norms(
    r: &[f64],
    n: &[[f64; 3]],
    modes: &[Vec<f64>],
    mass: &[f64],
    area: f64,
    e_ref: f64,
) -> (f64, f64) {
    let mut rn = normal_part(r, n);
    let full: Vec<f64> = (0..mass.len())
        .map(|i| r[3 * i].powi(2) + r[3 * i + 1].powi(2) + r[3 * i + 2].powi(2))
        .collect();
    let st: f64 = (0..mass.len())
        .map(|i| (full[i] - rn[i] * rn[i]).max(0.0) / mass[i])
        .sum();
    project_out(&normal_traces(modes, n), &mut rn);
    let sn: f64 = (0..mass.len()).map(|i| rn[i] * rn[i] / mass[i]).sum();
    (sn.sqrt() * area / e_ref, st.sqrt() * area / e_ref)
}

/// A bound on the rounding error of the gradient on the scale of the residual:
/// `ε ‖ |H| ℓ ‖_{M⁻¹} · A / E_ref` (`|H|` entrywise, `H` given by its lower triangle; `ℓ_i`
/// = twice the longest control edge at vertex i, in each component: the size of the
/// stencils the jets are differenced over, [`crate::terms::energy_split`]). The gradient is
/// a sum of terms of the size of `H (x − o)` that cancel, so its rounding error grows with
/// the stiffness. At (1.2, 0.8, e = −1), 10242 vertices, this is 5.3e-8 against an observed
/// residual floor of 4e-10 (with f64 positions and absolute jets the floor was 1.3e-8).
fn rounding_bound(
    h: &SparseColMat<usize, f64>,
    mesh: &Mesh,
    x: &[[f64; 3]],
    mass: &[f64],
    area: f64,
    e_ref: f64,
) -> f64 {
    let ell: Vec<f64> = (0..x.len())
        .flat_map(|i| {
            let l = mesh
                .ring(i)
                .iter()
                .map(|&j| norm3([x[j][0] - x[i][0], x[j][1] - x[i][1], x[j][2] - x[i][2]]))
                .fold(0.0f64, f64::max);
            [2.0 * l; 3]
        })
        .collect();
    let y = sym_lower_apply(h, &ell, f64::abs);
    f64::EPSILON * scaled_norm(&y, mass, area, e_ref)
}

/// Scaled residual `‖r‖_{M⁻¹} · A / E_ref`.
fn scaled_norm(r: &[f64], mass: &[f64], area: f64, e_ref: f64) -> f64 {
    let s: f64 = mass
        .iter()
        .enumerate()
        .map(|(i, &m)| (r[3 * i].powi(2) + r[3 * i + 1].powi(2) + r[3 * i + 2].powi(2)) / m)
        .sum();
    s.sqrt() * area / e_ref
}

/// Lumped limit-surface areas `m_i = ∫ N_i dA` (`Σ m_i = A`).
pub fn lumped_areas(disc: &Discretization, x: &[[f64; 3]]) -> Vec<f64> {
    let mut m = vec![0.0; disc.n_vertices()];
    let mut local = Vec::new();
    for f in 0..disc.n_faces() {
        let o = disc.gather(f, x, &mut local);
        let st = disc.stencil(f);
        let n = st.len();
        disc.for_each_point(f, &local, o, |_, w, rows, jet| {
            let c = crate::surface::mesh::cross(jet[1], jet[2]);
            let j = crate::surface::mesh::dot(c, c).sqrt();
            for k in 0..n {
                m[st[k]] += w * j * rows[k];
            }
        });
    }
    m
}

/// Orthonormal basis (`3#V` each) of the rigid motions that leave the energy invariant:
/// translations and rotations about the centroid about `axis` (every rotation when `axis`
/// is None); in the container (`confined`), only rotations about its centre.
pub fn rigid_modes(x: &[[f64; 3]], axis: Option<[f64; 3]>, confined: bool) -> Vec<Vec<f64>> {
    let n = x.len();
    let mut c = [0.0; 3];
    if !confined {
        for p in x {
            for d in 0..3 {
                c[d] += p[d] / n as f64;
            }
        }
    }
    let mut modes: Vec<Vec<f64>> = Vec::new();
    for d in 0..3 {
        if confined {
            break;
        }
        let mut t = vec![0.0; 3 * n];
        for i in 0..n {
            t[3 * i + d] = 1.0;
        }
        modes.push(t);
    }
    let axes: Vec<[f64; 3]> = match axis {
        Some(a) => vec![a],
        None => vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    };
    for w in axes {
        let mut r = vec![0.0; 3 * n];
        for i in 0..n {
            let p = [x[i][0] - c[0], x[i][1] - c[1], x[i][2] - c[2]];
            let v = crate::surface::mesh::cross(w, p);
            r[3 * i..3 * i + 3].copy_from_slice(&v);
        }
        modes.push(r);
    }
    // Modified Gram–Schmidt (twice), dropping dependent vectors (e.g. a shape on the axis).
    let mut out: Vec<Vec<f64>> = Vec::new();
    for mut v in modes {
        let norm0 = dotv(&v, &v).sqrt();
        for _ in 0..2 {
            for q in &out {
                let a = dotv(q, &v);
                axpy(-a, q, &mut v);
            }
        }
        let nv = dotv(&v, &v).sqrt();
        if nv > 1e-8 * norm0 {
            v.iter_mut().for_each(|x| *x /= nv);
            out.push(v);
        }
    }
    out
}

fn dotv(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

fn project_out(modes: &[Vec<f64>], v: &mut [f64]) {
    for q in modes {
        let a = dotv(q, v);
        axpy(-a, q, v);
    }
}

/// Number of negative eigenvalues of a small symmetric matrix (m ≤ 2 here; general m by
/// symmetric Gaussian elimination without pivoting, None if a pivot vanishes).
#[allow(clippy::needless_range_loop)]
fn small_negative_count(s: &[Vec<f64>]) -> Option<usize> {
    let m = s.len();
    let mut a: Vec<Vec<f64>> = s.to_vec();
    let mut neg = 0;
    for k in 0..m {
        let p = a[k][k];
        if p == 0.0 || !p.is_finite() {
            return None;
        }
        if p < 0.0 {
            neg += 1;
        }
        for i in k + 1..m {
            let f = a[i][k] / p;
            for j in k..m {
                a[i][j] -= f * a[k][j];
            }
        }
    }
    Some(neg)
}

/// The step directions at iterate `x`: the fixed normals of a `fixed_normals` run, else the
/// limit normals at `x`.
fn step_normals<'a>(
    mesh: &Mesh,
    x: &[[f64; 3]],
    fixed: Option<&'a [[f64; 3]]>,
) -> std::borrow::Cow<'a, [[f64; 3]]> {
    match fixed {
        Some(n) => std::borrow::Cow::Borrowed(n),
        None => std::borrow::Cow::Owned(limit_normals(mesh, x)),
    }
}

/// `x + α d` for a split iterate `x = hi + lo`: per coordinate `t = lo + α d`, then
/// `(hi', lo') = TwoSum(hi, t)` (Knuth), so `hi' + lo' = hi + t` exactly and `hi'` is the
/// iterate rounded to f64.
fn shifted_split(
    hi: &[[f64; 3]],
    lo: &[[f64; 3]],
    d: &[f64],
    alpha: f64,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let mut h = hi.to_vec();
    let mut l = lo.to_vec();
    for i in 0..hi.len() {
        for c in 0..3 {
            let t = lo[i][c] + alpha * d[3 * i + c];
            let a = hi[i][c];
            let s = a + t;
            let bb = s - a;
            h[i][c] = s;
            l[i][c] = (a - (s - bb)) + (t - bb);
        }
    }
    (h, l)
}

impl Relaxer {
    /// Prepares the solver for `mesh` with the default quadrature.
    pub fn new(mesh: &Mesh) -> Result<Relaxer> {
        Relaxer::with_quadrature(mesh, &QuadratureSpec::default())
    }

    /// Prepares the solver for `mesh` with a given quadrature.
    pub fn with_quadrature(mesh: &Mesh, spec: &QuadratureSpec) -> Result<Relaxer> {
        let disc = Discretization::new(mesh, spec)?;
        let pattern = HessianPattern::new(&disc)?;
        let chol = ShiftedCholesky::new(pattern.symbolic())?;
        let normal = NormalPattern::new(pattern.symbolic())?;
        let chol_normal = ShiftedCholesky::new(&normal.symbolic)?;
        Ok(Relaxer {
            mesh: mesh.clone(),
            disc,
            pattern,
            chol,
            normal,
            chol_normal,
            translated: None,
            wall: Wall::new(mesh),
        })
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
    /// Container (module [`super::contact`]): every vertex limit point stays in the ball.
    /// While the contact set may change, a step is the solution of the convex subproblem
    /// `min ½uᵀ(K + UWUᵀ)u + gᵀu, ‖p_k + V_k u‖ ≤ 1` by Clarabel (the ALM's rank-m part and
    /// the rigid-mode pins enter through auxiliary variables `t = Uᵀu` with weights W).
    /// When two consecutive full subproblem steps identify the same active set, the solver
    /// switches to a primal active-set Newton ("polish"): the bordered KKT system of
    /// [`model_step`] with the contacts as linearised equalities and `Σ λ_k V_kᵀV_k` (the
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

    /// Continuation of method (ii) in the field: relaxes at each value of `fields` in turn
    /// (the other parameters those of `params`), each from the last result, starting from
    /// `x0`. Returns the last positions, or the first relaxation that did not end in a
    /// valid equilibrium together with its field.
    pub fn relax_through_fields(
        &mut self,
        x0: &[[f64; 3]],
        params: &Params,
        fields: &[f64],
        opts: &RelaxOptions,
        mut observer: Option<&mut dyn FnMut(&Progress)>,
    ) -> Result<FieldContinuation> {
        let mut x = x0.to_vec();
        for &e in fields {
            let pk = Params {
                field: e,
                ..*params
            };
            let obs: Option<&mut dyn FnMut(&Progress)> = match observer.as_mut() {
                Some(o) => Some(&mut **o),
                None => None,
            };
            let r = self.relax_with(&x, &pk, opts, obs, None, None)?;
            if !r.status.is_valid() {
                return Ok(Err((e, r)));
            }
            x = r.positions;
        }
        Ok(Ok(x))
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
        mut observer: Option<&mut dyn FnMut(&Progress)>,
        resume: Option<&RelaxState>,
        mut checkpoint: Option<&mut dyn FnMut(&RelaxState)>,
    ) -> Result<Relaxed> {
        opts.validate()?;
        let x0: &[[f64; 3]] = match resume {
            Some(st) => {
                st.check(params, self.mesh.n_vertices())?;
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
        // A checkpoint's iterate may sit outside by a linearisation error (its contacts
        // are enforced to first order per step): only a start shape is checked.
        if confined && resume.is_none() {
            let p = self.wall.points(x0);
            if let Some((k, r)) = p
                .iter()
                .map(|q| norm3(*q))
                .enumerate()
                .find(|&(_, r)| r > 1.0 + opts.wall_tolerance)
            {
                return Err(Error::Infeasible(format!(
                    "the start shape leaves the container: vertex {k} has its limit point at |x| = {r:.12} > 1"
                )));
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

        let mut x = x0.to_vec();
        // The iterate is kept in two parts, x + x_lo (x_lo the low parts, |x_lo| ≤ ulp(x)/2):
        // near convergence the Newton corrections are below f64's resolution ε|x| of the
        // control points, and rounding the iterate to f64 perturbs the residual by about
        // ‖H δx‖ (at 10242 vertices ~1e-8, the tolerance). The energy is evaluated from
        // position differences within each face ([`crate::terms::energy_split`]), so the
        // split iterate is resolved on the scale of the stencil instead.
        let mut x_lo = vec![[0.0; 3]; nv];
        let mut warmup = None;
        if !confined && resume.is_none() && opts.lbfgs_iterations > 0 {
            let n0 = limit_normals(&self.mesh, &x);
            let (xw, w) = lbfgs_warmup(&al, &x, &n0, opts.lbfgs_iterations)?;
            x = xw;
            warmup = Some(w);
        }
        // the graph's normals: those of the start after any warm-up
        let mut fixed_normals: Option<Vec<[f64; 3]>> =
            opts.fixed_normals.then(|| limit_normals(&self.mesh, &x));
        let mut ev: Evaluation = al.evaluate_split(&x, Some(&x_lo))?;
        let mut shift = opts.shift_init;
        let mut omega = (1e-2f64).max(opts.tolerance);
        let mut prev_viol = f64::INFINITY;
        let (mut newton, mut outer, mut nfact) = (0usize, 0usize, 0usize);
        let mut last_step = 0.0;
        // ε‖|H|ℓ‖ at the last Hessian: the scale of the gradient's rounding error
        let mut last_floor: Option<f64> = None;
        // Newton steps in a row that left the energy unchanged (to round-off) without
        // halving the residual: a frozen iteration (e.g. a contact set that does not
        // settle), stopped as stalled instead of running to the iteration limit.
        let mut frozen = FrozenDetector::new();
        let (status, reason);
        // Contact state: multipliers per vertex, the polish active set (None: Clarabel
        // chooses the working set), candidates forced into Clarabel's subproblem.
        let mut lambda = vec![0.0; nv];
        // Start on the active-set Newton with the points now at the wall: Clarabel is
        // called only when that set has to change.
        let mut polish: Option<Vec<usize>> = confined.then(|| {
            self.wall
                .points(x0)
                .iter()
                .enumerate()
                .filter(|(_, p)| norm3(**p) >= 1.0 - ACTIVE_BAND)
                .map(|(k, _)| k)
                .collect()
        });
        let mut forced = vec![false; nv];
        // the rigid translation has left the step space; the last step used it
        let (mut translation_off, mut last_translating) = (false, false);
        let mut cone_shift = opts.shift_init;
        let (mut n_cone, mut n_polish) = (0usize, 0usize);
        let mut resumed_at = None;
        if let Some(st) = resume {
            al.multipliers = st.multipliers.clone();
            al.penalty = st.penalty;
            if !st.positions_lo.is_empty() {
                x_lo = st.positions_lo.clone();
            }
            if opts.fixed_normals {
                fixed_normals = st.fixed_normals.clone();
                if fixed_normals.as_ref().map(|n| n.len()) != Some(nv) {
                    return Err(Error::Infeasible(
                        "the checkpoint holds no fixed normals for this run (fixed_normals)".into(),
                    ));
                }
            }
            ev = al.evaluate_split(&x, Some(&x_lo))?;
            shift = st.shift;
            omega = st.omega;
            prev_viol = st.prev_violation.unwrap_or(f64::INFINITY);
            (newton, outer, nfact) = (st.newton, st.outer, st.factorizations);
            last_step = st.last_step;
            lambda = st.lambda.clone();
            polish = st.polish.clone();
            forced = st.forced.clone();
            translation_off = st.translation_off;
            cone_shift = st.cone_shift;
            (n_cone, n_polish) = (st.cone_steps, st.polish_steps);
            resumed_at = Some(st.newton);
        }

        'outer: loop {
            // ---- inner minimisation of Φ(·; ν, ρ) ----
            loop {
                if let Some(cb) = checkpoint.as_deref_mut() {
                    if opts.checkpoint_every > 0
                        && newton % opts.checkpoint_every == 0
                        && resumed_at != Some(newton)
                    {
                        cb(&RelaxState {
                            area: params.area,
                            volume: params.volume,
                            field: params.field,
                            field_dir: params.field_dir,
                            confined,
                            positions: x.clone(),
                            positions_lo: x_lo.clone(),
                            multipliers: al.multipliers.clone(),
                            penalty: al.penalty,
                            shift,
                            omega,
                            prev_violation: prev_viol.is_finite().then_some(prev_viol),
                            newton,
                            outer,
                            factorizations: nfact,
                            last_step,
                            lambda: lambda.clone(),
                            polish: polish.clone(),
                            forced: forced.clone(),
                            cone_shift,
                            cone_steps: n_cone,
                            polish_steps: n_polish,
                            fixed_normals: fixed_normals.clone(),
                            translation_off,
                        });
                    }
                }
                resumed_at = None;
                let mu = al.first_order_multipliers(&ev);
                let viol = al.violations(&ev);
                let g = al.gradient(&ev);
                let points = if confined {
                    self.wall.points(&x)
                } else {
                    Vec::new()
                };
                // Optimality residual of the Lagrangian, contact forces included.
                let mut gres = g.clone();
                if confined {
                    axpy(
                        1.0,
                        &self.wall.constraint_gradient(&points, &lambda),
                        &mut gres,
                    );
                }
                let outside = points
                    .iter()
                    .map(|p| norm3(*p) - 1.0)
                    .fold(0.0f64, f64::max);
                let mass = lumped_areas(&self.disc, &x);
                let area_now = ev.values[0];
                let normals = step_normals(&self.mesh, &x, fixed_normals.as_deref());
                let modes = rigid_modes(&x, axis, confined);
                let res = match opts.motion {
                    Motion::Full => scaled_norm(&gres, &mass, area_now, e_ref),
                    Motion::Normal => {
                        let rn = split_norms(&gres, &normals, &modes, &mass, area_now, e_ref).0;
                        if confined && lambda.iter().any(|&l| l > 0.0) {
                            rn.hypot(translation_norm(&gres, area_now, e_ref))
                        } else {
                            rn
                        }
                    }
                };
                let vmax = viol.iter().fold(0.0f64, |m, c| m.max(c.abs()));
                if let Some(obs) = observer.as_deref_mut() {
                    obs(&Progress {
                        iteration: newton,
                        outer,
                        energy: ev.energy,
                        residual: res,
                        area_error: viol[0].abs(),
                        volume_error: viol.get(1).map_or(0.0, |c| c.abs()),
                        sigma: mu[0],
                        pressure: mu.get(1).copied().unwrap_or(0.0),
                        shift,
                        step: last_step,
                        contacts: lambda.iter().filter(|&&l| l > 0.0).count(),
                        polishing: polish.is_some(),
                    });
                }
                if !res.is_finite() || !ev.energy.is_finite() {
                    status = Status::NumericalError;
                    reason = "non-finite energy or gradient".to_string();
                    break 'outer;
                }
                if res <= opts.tolerance
                    && vmax <= opts.constraint_tolerance
                    && outside <= opts.wall_tolerance
                {
                    status = Status::Converged;
                    reason = String::new();
                    break 'outer;
                }
                if res <= omega && outside <= opts.wall_tolerance {
                    break;
                }
                let frozen_now = frozen.observe(ev.energy, res);
                if last_translating && frozen.streak >= TRANSLATION_FROZEN_STEPS {
                    // Frozen with t in the step space: the last steps go on without it.
                    translation_off = true;
                    frozen = FrozenDetector::new();
                } else if frozen_now {
                    status = Status::Stalled;
                    let n_contact = lambda.iter().filter(|&&l| l > 0.0).count();
                    let why = match (polish.is_some(), last_floor) {
                        (true, Some(fl)) if res <= 10.0 * fl => format!(
                            "with the contact set fixed; the gradient's rounding bound \
                             ε‖|H|ℓ‖ is {fl:.1e} on the same scale, so the residual is \
                             at or near the rounding floor of this mesh"
                        ),
                        (true, Some(fl)) => format!(
                            "with the contact set fixed, far above the gradient's rounding \
                             bound ε‖|H|ℓ‖ = {fl:.1e}: the steps are blocked (at the wall \
                             or by the line search)"
                        ),
                        (true, None) => "with the contact set fixed".to_string(),
                        (false, _) => "the contact set does not settle".to_string(),
                    };
                    reason = format!(
                        "no progress in {FROZEN_STEPS} Newton steps (energy unchanged, residual {res:.3e}, constraint error {vmax:.3e}, {n_contact} contact points): {why}"
                    );
                    break 'outer;
                }
                if newton >= opts.max_iterations {
                    status = Status::MaxIterations;
                    reason = format!(
                        "{newton} Newton steps: residual {res:.3e}, constraint error {vmax:.3e}, largest |x| − 1 of a limit point {outside:.3e}"
                    );
                    break 'outer;
                }
                // Newton step on Φ.
                let mut h = al.sparse_hessian(&x, &mu, &self.pattern)?;
                last_floor = Some(rounding_bound(&h, &self.mesh, &x, &mass, area_now, e_ref));
                let scale = self.chol.mean_diagonal(&h).max(f64::MIN_POSITIVE);
                // The normal step space; in the container with the rigid translation t as
                // three more unknowns (u_{#V..#V+3}): Φ does not depend on t, the contacts do,
                // so at a stationary point the wall forces add up to zero.
                // Only with contact forces (λ > 0 from the last step): without them t is a zero
                // mode of Φ but for the volume quadrature's ∂V_h/∂t (~1e-9 at 2562 vertices),
                // which would push the shape along t into the wall; a contact-free shape keeps
                // its place (t pinned).
                let translating = confined && !translation_off && lambda.iter().any(|&l| l > 0.0);
                last_translating = translating;
                if translating && self.translated.is_none() {
                    // built once per mesh, at the first step in contact
                    let pat = NormalPattern::with_translation(self.pattern.symbolic())?;
                    let chol = ShiftedCholesky::new(&pat.symbolic)?;
                    self.translated = Some((pat, chol));
                }
                let (npat, nchol) = match self.translated.as_mut() {
                    Some((p, c)) if translating => (&*p, c),
                    _ => (&self.normal, &mut self.chol_normal),
                };
                let mut hn = match opts.motion {
                    Motion::Normal => Some(npat.reduce(&h, &normals)),
                    Motion::Full => None,
                };
                let scale_n = hn
                    .as_ref()
                    .map_or(scale, |m| nchol.mean_diagonal(m).max(f64::MIN_POSITIVE));
                let maps: Vec<Vec<(usize, [f64; 3])>> = if confined {
                    (0..nv)
                        .map(|k| {
                            let mut m = self.wall.normal_map(k, &normals);
                            if translating {
                                m.extend([
                                    (nv, [1.0, 0.0, 0.0]),
                                    (nv + 1, [0.0, 1.0, 0.0]),
                                    (nv + 2, [0.0, 0.0, 1.0]),
                                ]);
                            }
                            m
                        })
                        .collect()
                } else {
                    Vec::new()
                };
                if let (Some(hn), Some(active)) = (hn.as_mut(), polish.as_ref()) {
                    // The curvature of the active contacts: Σ λ_k V_kᵀ V_k.
                    for &k in active {
                        add_gram(hn, &maps[k], lambda[k]);
                    }
                }
                let cols = al.constraint_columns(&ev);
                let mut gp = g.clone();
                if !confined {
                    project_out(&modes, &mut gp);
                }
                let phi0 = al.phi(&ev);
                let mut accepted = None;
                // This iteration's Clarabel working set, and points added to it because
                // they blocked the step.
                let mut cone_ws: Option<Vec<usize>> = None;
                let mut extra: Vec<usize> = Vec::new();
                let mut passes = 0usize;
                while accepted.is_none() {
                    if shift > opts.shift_max {
                        status = Status::Stalled;
                        reason = format!(
                            "no descent step with proximal shift up to {:.1e}: residual {res:.3e}, constraint error {vmax:.3e}",
                            opts.shift_max
                        );
                        break 'outer;
                    }
                    nfact += 1;
                    let mut contact_step: Option<ContactStep> = None;
                    let step = match opts.motion {
                        Motion::Full => {
                            let wc: Vec<(Vec<f64>, f64)> =
                                cols.iter().map(|c| (c.clone(), al.penalty)).collect();
                            model_step(&mut self.chol, &mut h, shift * scale, &gp, &wc, &[])
                                .map(|r| r.0)
                        }
                        Motion::Normal => {
                            let hn = hn.as_mut().expect("reduced Hessian");
                            // (N, 1⊗I)ᵀ v in the container (the translation's part Σ_i v_i)
                            let red = |v: &[f64]| {
                                let mut r = normal_part(v, &normals);
                                if translating {
                                    r.extend(translation_part(v));
                                }
                                r
                            };
                            let mut wc: Vec<(Vec<f64>, f64)> =
                                cols.iter().map(|c| (red(c), al.penalty)).collect();
                            // Pin the normal parts of the rigid motions (near-zero modes of
                            // Nᵀ H N) with a stiff rank-one term each.
                            for mut q in normal_traces(&modes, &normals) {
                                if translating {
                                    q.extend([0.0; 3]);
                                }
                                wc.push((q, 1e3 * scale_n));
                            }
                            let gr = red(&gp);
                            let reduced = if !confined {
                                model_step(&mut *nchol, hn, shift * scale_n, &gr, &wc, &[])
                                    .map(|r| r.0)
                            } else {
                                let cands: Vec<usize> = (0..nv)
                                    .filter(|&k| {
                                        forced[k] || norm3(points[k]) >= 1.0 - CANDIDATE_BAND
                                    })
                                    .collect();
                                let r = match polish.as_ref() {
                                    Some(active) => polish_step(
                                        &mut *nchol,
                                        hn,
                                        shift * scale_n,
                                        &gr,
                                        &wc,
                                        active,
                                        &maps,
                                        &points,
                                        true,
                                    ),
                                    None => {
                                        if cone_ws.is_none() && !cands.is_empty() {
                                            n_cone += 1;
                                            cone_ws = Some(identify_contacts(
                                                &mut *nchol,
                                                hn,
                                                &mut cone_shift,
                                                scale_n,
                                                &gr,
                                                &wc,
                                                &cands,
                                                &maps,
                                                &points,
                                            ));
                                        }
                                        let mut working = cone_ws.clone().unwrap_or_default();
                                        working.extend(extra.iter().copied());
                                        working.sort_unstable();
                                        working.dedup();
                                        polish_step(
                                            &mut *nchol,
                                            hn,
                                            shift * scale_n,
                                            &gr,
                                            &wc,
                                            &working,
                                            &maps,
                                            &points,
                                            false,
                                        )
                                    }
                                };
                                r.map(|s| {
                                    let u = s.u.clone();
                                    contact_step = Some(s);
                                    u
                                })
                            };
                            reduced.map(|u| {
                                let t = if translating {
                                    [u[nv], u[nv + 1], u[nv + 2]]
                                } else {
                                    [0.0; 3]
                                };
                                let mut d = vec![0.0; 3 * nv];
                                for (i, ui) in u.iter().take(nv).enumerate() {
                                    for c in 0..3 {
                                        d[3 * i + c] = ui * normals[i][c] + t[c];
                                    }
                                }
                                d
                            })
                        }
                    };
                    let mut d = match step {
                        Ok(d) => d,
                        Err(StepFailure::NotConvex) => {
                            // Not positive definite: raise the shift gently, so that it stays
                            // close to the smallest one that works (long steps along the
                            // weakly concave soft modes).
                            shift = (shift * 3.0).max(1e-8);
                            continue;
                        }
                    };
                    if !confined {
                        project_out(&modes, &mut d);
                    }
                    let mut gd = dotv(&gp, &d);
                    // Contact steps descend on the merit Φ + Σ λ_k c_k (λ of the step).
                    let merit_lambda: Vec<(usize, f64)> = match &contact_step {
                        Some(s) => s
                            .active
                            .iter()
                            .copied()
                            .zip(s.lambda.iter().copied())
                            .collect(),
                        None => Vec::new(),
                    };
                    if let Some(s) = &contact_step {
                        for &(k, l) in &merit_lambda {
                            let bu = normal_gradient(&maps[k], points[k]);
                            gd += l * bu.iter().map(|&(j, b)| b * s.u[j]).sum::<f64>();
                        }
                    }
                    let merit = |xt: &[[f64; 3]], p: f64| -> f64 {
                        if merit_lambda.is_empty() {
                            return p;
                        }
                        let pts = self.wall.points(xt);
                        p + merit_lambda
                            .iter()
                            .map(|&(k, l)| {
                                let q = pts[k];
                                l * 0.5 * (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] - 1.0)
                            })
                            .sum::<f64>()
                    };
                    let m0 = merit(&x, phi0);
                    if gd.is_nan() || gd >= 0.0 {
                        if polish.is_some() {
                            polish = None;
                        } else {
                            shift = (shift * 10.0).max(1e-8);
                        }
                        continue;
                    }
                    let dmax = (0..x.len())
                        .map(|i| {
                            (d[3 * i].powi(2) + d[3 * i + 1].powi(2) + d[3 * i + 2].powi(2)).sqrt()
                        })
                        .fold(0.0f64, f64::max);
                    let mut alpha = (opts.max_step * length / dmax).min(1.0);
                    let alpha_cap = alpha;
                    // Free points that would leave the container block the step.
                    let mut blockers: Vec<usize> = Vec::new();
                    if let Some(s) = contact_step.as_ref() {
                        let mut act = vec![false; nv];
                        s.active.iter().for_each(|&k| act[k] = true);
                        for k in (0..nv).filter(|&k| !act[k]) {
                            let q = maps[k].iter().fold([0.0; 3], |mut q, &(j, v)| {
                                for c in 0..3 {
                                    q[c] += v[c] * s.u[j];
                                }
                                q
                            });
                            let ab = blocking_step(points[k], q, alpha);
                            if ab < alpha * (1.0 - 1e-12) {
                                alpha = ab;
                                blockers = vec![k];
                            } else if ab < alpha {
                                blockers.push(k);
                            }
                        }
                        if !blockers.is_empty() && s.polish && alpha < 0.5 * alpha_cap {
                            // Free points reach the wall early: the contact set changes
                            // much, Clarabel's job.
                            polish = None;
                            continue;
                        }
                        if !blockers.is_empty() && alpha < 0.5 * alpha_cap && passes < 5 {
                            // Blocked early: every point the full step would push out
                            // joins the working set (the fixed set's, if the step was on
                            // it and only released contacts).
                            passes += 1;
                            let before = extra.len();
                            for k in (0..nv).filter(|&k| !act[k]) {
                                let q = maps[k].iter().fold(points[k], |mut q, &(j, v)| {
                                    for c in 0..3 {
                                        q[c] += alpha_cap * v[c] * s.u[j];
                                    }
                                    q
                                });
                                if norm3(q) > 1.0 {
                                    extra.push(k);
                                }
                            }
                            if let Some(fixed) = polish.as_mut() {
                                fixed.extend(extra.drain(before..));
                                fixed.sort_unstable();
                                fixed.dedup();
                            }
                            continue;
                        }
                    }
                    let alpha_full = alpha;
                    // Near convergence Φ's change is at rounding level: accept full steps
                    // whose predicted decrease is below what Φ can resolve.
                    let tiny = gd.abs() <= 1e-12 * phi0.abs().max(1.0);
                    for _ in 0..30 {
                        let (xt, xt_lo) = shifted_split(&x, &x_lo, &d, alpha);
                        let phit = al.value_split(&xt, Some(&xt_lo));
                        let ok = match phit {
                            Ok(p) if p.is_finite() => {
                                let mt = merit(&xt, p);
                                alpha == 0.0
                                    || mt <= m0 + 1e-4 * alpha * gd
                                    || (tiny && mt <= m0 + 1e-13 * m0.abs().max(1.0))
                            }
                            _ => false,
                        };
                        if ok {
                            accepted = Some((xt, xt_lo, alpha));
                            break;
                        }
                        alpha *= 0.5;
                        blockers.clear();
                    }
                    crate::axisym::trace(|| {
                        format!(
                            "relax: line search gd = {gd:.3e}, Φ = {phi0:.15e}, tiny = {tiny}, \
                             α_full = {alpha_full:.3e}, accepted α = {:?}; step multipliers: \
                             {} active, {} negative (min {:.3e}), polish {}, shift {shift:.2e}, max |d| {dmax:.2e}, penalty {:.1e}, scale_n {scale_n:.3e}, translating {translating}",
                            accepted.as_ref().map(|a| a.2),
                            contact_step.as_ref().map_or(0, |s| s.lambda.len()),
                            contact_step
                                .as_ref()
                                .map_or(0, |s| s.lambda.iter().filter(|&&l| l < 0.0).count()),
                            contact_step
                                .as_ref()
                                .map_or(0.0, |s| s.lambda.iter().cloned().fold(0.0, f64::min)),
                            contact_step.as_ref().is_some_and(|s| s.polish),
                            al.penalty,
                        )
                    });
                    if accepted.is_none() {
                        if polish.is_some() {
                            // The active-set model failed: back to Clarabel.
                            polish = None;
                        } else {
                            shift = (shift * 10.0).max(1e-8);
                        }
                        continue;
                    }
                    if let Some(s) = contact_step {
                        lambda.iter_mut().for_each(|l| *l = 0.0);
                        for (&k, &l) in s.active.iter().zip(&s.lambda) {
                            lambda[k] = l.max(0.0);
                        }
                        let full = blockers.is_empty() && alpha >= alpha_full && alpha_full >= 1.0;
                        if s.polish {
                            n_polish += 1;
                        }
                        if polish.is_some() {
                            // A step on the fixed set (after any releases): the points that
                            // stopped it at the wall join the set (one already at the wall
                            // blocks with α = 0: only joining lets the iteration move on).
                            let mut act = s.active.clone();
                            act.extend(blockers.iter().copied());
                            act.sort_unstable();
                            act.dedup();
                            polish = Some(act);
                        } else if full {
                            // A full step on Clarabel's contact set: fix it (the active-set
                            // Newton returns here when the set has to change).
                            polish = Some(s.active.clone());
                        }
                        if !s.polish {
                            for &k in &blockers {
                                forced[k] = true;
                            }
                        }
                    }
                }
                let (xt, xt_lo, alpha) = accepted.expect("loop exits with a step");
                x = xt;
                x_lo = xt_lo;
                ev = al.evaluate_split(&x, Some(&x_lo))?;
                newton += 1;
                last_step = alpha;
                if alpha >= 1.0 {
                    shift = (shift / 5.0).max(opts.shift_min);
                }
            }
            // ---- multiplier update ----
            let viol = al.violations(&ev);
            let vmax = viol.iter().fold(0.0f64, |m, c| m.max(c.abs()));
            for (nu, c) in al.multipliers.iter_mut().zip(&viol) {
                *nu += al.penalty * c;
            }
            if vmax > 0.25 * prev_viol && vmax > opts.constraint_tolerance {
                al.penalty = (al.penalty * 10.0).min(opts.penalty_max);
            }
            prev_viol = vmax;
            omega = (omega * 1e-2).max(opts.tolerance);
            outer += 1;
            if outer > opts.max_outer_iterations {
                status = Status::MaxIterations;
                reason = format!("{outer} multiplier updates: constraint error {vmax:.3e}");
                break;
            }
        }

        let mu = al.first_order_multipliers(&ev);
        let viol = al.violations(&ev);
        let mut g = al.gradient(&ev);
        let mass = lumped_areas(&self.disc, &x);
        let normals = step_normals(&self.mesh, &x, fixed_normals.as_deref());
        let modes = rigid_modes(&x, axis, confined);
        let contact = if confined {
            let points = self.wall.points(&x);
            axpy(
                1.0,
                &self.wall.constraint_gradient(&points, &lambda),
                &mut g,
            );
            // P Σ_i ∇V_h (the volume constraint's column is ∇V_h / V̄)
            let volume_force = match (al.constraint_columns(&ev).get(1), mu.get(1)) {
                (Some(col), Some(&p)) => {
                    let t = translation_part(col);
                    let v_bar = params.volume_abs().unwrap_or(0.0);
                    t.map(|c| p * c * v_bar)
                }
                _ => [0.0; 3],
            };
            Some(self.contact_report(
                &x,
                &points,
                &lambda,
                &mass,
                params,
                volume_force,
                n_cone,
                n_polish,
            ))
        } else {
            None
        };
        let (res_n, res_t) = split_norms(&g, &normals, &modes, &mass, ev.values[0], e_ref);
        let residual = match opts.motion {
            Motion::Full => scaled_norm(&g, &mass, ev.values[0], e_ref),
            Motion::Normal if confined && lambda.iter().any(|&l| l > 0.0) => {
                res_n.hypot(translation_norm(&g, ev.values[0], e_ref))
            }
            Motion::Normal => res_n,
        };
        let (bending, flexo) = al.energy_parts(&x)?;
        let area_abs = ev.values[0];
        let volume_abs = match ev.values.get(1) {
            Some(&v) => v,
            None => crate::terms::energy(&self.disc, &x, &[&crate::terms::Volume])?,
        };
        // The model forbids self-intersection (DESIGN.md §1); no constraint keeps the
        // surface from passing through itself yet, so a converged state is checked.
        let self_intersections = crate::surface::self_intersections(&self.mesh, &x)?.len();
        let (status, reason) = if status == Status::Converged && self_intersections > 0 {
            (
                Status::SelfIntersecting,
                format!(
                    "converged, but the limit surface crosses itself: {self_intersections} face \
                     pairs of its proxy (the once-subdivided mesh through its limit points) \
                     intersect"
                ),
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
            iterations: newton,
            outer_iterations: outer,
            factorizations: nfact,
            contact,
            warmup,
            self_intersections,
            status,
            reason,
        })
    }

    /// The wall forces of a relaxed confined state.
    #[allow(clippy::too_many_arguments)]
    fn contact_report(
        &self,
        x: &[[f64; 3]],
        points: &[[f64; 3]],
        lambda: &[f64],
        mass: &[f64],
        params: &Params,
        volume_force: [f64; 3],
        cone_steps: usize,
        polish_steps: usize,
    ) -> ContactReport {
        let nv = points.len();
        let mut total = [0.0; 3];
        let mut sum = 0.0;
        for k in 0..nv {
            for c in 0..3 {
                total[c] -= lambda[k] * points[k][c];
            }
            sum += lambda[k];
        }
        let radii: Vec<f64> = points.iter().map(|p| norm3(*p)).collect();
        let contact: Vec<usize> = (0..nv).filter(|&k| lambda[k] > 0.0).collect();
        let axis = params.field_dir;
        let angles: Vec<f64> = contact
            .iter()
            .map(|&k| polar_angle(points[k], axis))
            .collect();
        // Vertices closer than about two mesh spacings belong to one segment.
        let spacing = (4.0 * PI / nv as f64).sqrt();
        let segments = angle_segments(angles, 2.5 * spacing);
        let mut bulge = 0.0f64;
        self.disc
            .for_each_geometry(x, |_, _, g| bulge = bulge.max(norm3(g.x) - 1.0));
        let contact_area: f64 = contact.iter().map(|&k| mass[k]).sum();
        let total_area: f64 = mass.iter().sum();
        ContactReport {
            forces: lambda.to_vec(),
            pressures: (0..nv).map(|k| lambda[k] / mass[k]).collect(),
            radii,
            total_force: total,
            force_sum: sum,
            volume_force,
            contact_vertices: contact.len(),
            contact_fraction: contact_area / total_area,
            segments,
            bulge,
            cone_steps,
            polish_steps,
        }
    }
}

/// Vertices up to which [`Relaxer::lowest_eigenvalues`] uses the dense eigensolver (above:
/// the sparse one, faster from about a thousand vertices on).
pub const DENSE_EIGEN_VERTICES: usize = 1000;

impl Relaxer {
    /// The lowest `count` eigenvalues of the constrained second variation at a relaxed
    /// state (DESIGN.md §3): the Hessian of the Lagrangian `∇²E + σ∇²A + P∇²V` on normal
    /// displacements `v` (one per vertex, along the limit normals), generalised with the
    /// lumped area mass matrix (`K v = λ M v`, λ in κ/R⁴), restricted to the tangent space
    /// of the constraints (`∇Aᵀ N v = 0`, `∇Vᵀ N v = 0`) and M-orthogonal to the normal
    /// traces of the rigid motions (deflated). In the container, the active contacts add
    /// their curvature `Σ λ_k V_kᵀV_k` to K and their gradients to the constraints (the
    /// tangent space of the contact set). A negative value marks a saddle.
    ///
    /// Dense (O(#V³)) up to [`DENSE_EIGEN_VERTICES`] vertices, above by shift-invert block
    /// Krylov iteration ([`Relaxer::lowest_eigenvalues_sparse`]).
    pub fn lowest_eigenvalues(
        &self,
        r: &Relaxed,
        params: &Params,
        count: usize,
    ) -> Result<Vec<f64>> {
        if self.mesh.n_vertices() > DENSE_EIGEN_VERTICES {
            self.lowest_eigenvalues_sparse(r, params, count)
        } else {
            self.lowest_eigenvalues_dense(r, params, count)
        }
    }

    /// [`Relaxer::lowest_eigenvalues`] by the dense symmetric eigensolver (O(#V³), any
    /// size: the reference for the sparse path).
    pub fn lowest_eigenvalues_dense(
        &self,
        r: &Relaxed,
        params: &Params,
        count: usize,
    ) -> Result<Vec<f64>> {
        let (k, basis) = self.stability_operator(r, params)?;
        let nv = self.mesh.n_vertices();
        let mut kt = nalgebra::DMatrix::<f64>::zeros(nv, nv);
        {
            let kr = k.as_ref();
            for j in 0..nv {
                for (i, v) in kr.row_idx_of_col(j).zip(kr.val_of_col(j)) {
                    kt[(i, j)] = *v;
                }
            }
        }
        let kt = (&kt + kt.transpose()) * 0.5;
        let nb = basis.len();
        let b = nalgebra::DMatrix::from_columns(&basis);
        let kb = &kt * &b;
        let btkb = b.transpose() * &kb;
        let alpha = 1e3 * (0..nv).map(|i| kt[(i, i)].abs()).fold(0.0, f64::max) + 1.0;
        let proj = &kt - &kb * b.transpose() - &b * kb.transpose()
            + &b * &btkb * b.transpose()
            + &b * b.transpose() * alpha;
        let mut eig: Vec<f64> = proj.symmetric_eigenvalues().iter().copied().collect();
        eig.sort_by(|a, b| a.total_cmp(b));
        eig.truncate(nv - nb);
        eig.truncate(count);
        Ok(eig)
    }

    /// [`Relaxer::lowest_eigenvalues`] by shift-invert Lanczos, for any mesh size: with
    /// `K̃ = M^{-1/2} K M^{-1/2}` (sparse) and `B` the orthonormal basis of the constraint
    /// and rigid-mode directions, the eigenvalues of `K̃` on `range(B)^⊥` are
    /// `λ = s + 1/θ` for the eigenvalues θ of `G = F⁻¹ − W S⁻¹ Wᵀ` (`F = K̃ − sI`,
    /// `W = F⁻¹B`, `S = BᵀW`: the inverse of `F` on the constrained space, a symmetric
    /// operator). The shift s is lowered until the sparse `LDLᵀ` of F has no negative
    /// pivot (F positive definite, so s lies below every constrained eigenvalue by Cauchy
    /// interlacing and the lowest λ are the largest θ). Lanczos with full
    /// reorthogonalisation, grown until the `count` Ritz values have residuals
    /// `|β_m y_m| ≤ 1e-10 θ`.
    pub fn lowest_eigenvalues_sparse(
        &self,
        r: &Relaxed,
        params: &Params,
        count: usize,
    ) -> Result<Vec<f64>> {
        let (mut k, basis) = self.stability_operator(r, params)?;
        let nv = self.mesh.n_vertices();
        let nb = basis.len();
        let count = count.min(nv.saturating_sub(nb));
        if count == 0 {
            return Ok(Vec::new());
        }
        let mut chol = ShiftedCholesky::new(&self.normal.symbolic)?;
        // the shift: below the spectrum of K̃ (no negative pivot)
        let scale = chol.mean_diagonal(&k).abs().max(f64::MIN_POSITIVE);
        let mut s = -1e-6 * scale;
        let mut ok = false;
        for _ in 0..40 {
            if let Some((neg, zero)) = chol.factor(&mut k, -s) {
                if neg == 0 && zero == 0 {
                    ok = true;
                    break;
                }
            }
            s *= 4.0;
        }
        if !ok {
            return Err(Error::Mesh(
                "stability analysis: no shift below the spectrum was found".into(),
            ));
        }
        // W = F⁻¹ B and the Schur complement S = BᵀW (positive definite)
        let bvec: Vec<Vec<f64>> = basis.iter().map(|b| b.as_slice().to_vec()).collect();
        let mut w = bvec.clone();
        chol.solve(&mut w);
        let smat = nalgebra::DMatrix::from_fn(nb, nb, |i, j| dotv(&bvec[i], &w[j]));
        let schur = nalgebra::Cholesky::new(smat).ok_or_else(|| {
            Error::Mesh("stability analysis: singular constraint Schur complement".into())
        })?;
        let project = |v: &mut Vec<f64>| {
            for b in &bvec {
                let a = dotv(b, v);
                for (x, y) in v.iter_mut().zip(b) {
                    *x -= a * y;
                }
            }
        };
        let mut apply = |v: &[f64]| -> Vec<f64> {
            let mut y = vec![v.to_vec()];
            chol.solve(&mut y);
            let mut y = y.pop().expect("one column");
            if nb > 0 {
                let c = nalgebra::DVector::from_iterator(nb, bvec.iter().map(|b| dotv(b, &y)));
                let z = schur.solve(&c);
                for (j, wj) in w.iter().enumerate() {
                    for (yi, wi) in y.iter_mut().zip(wj) {
                        *yi -= z[j] * wi;
                    }
                }
            }
            y
        };
        // block Krylov space of G from p deterministic start vectors in the constrained
        // space (a block finds multiple eigenvalues: axisymmetric shapes have pairs ±m),
        // with Rayleigh–Ritz on Qᵀ G Q
        let p = count + 2;
        let room = nv - nb;
        let orthonormalise = |v: &mut Vec<f64>, q: &[Vec<f64>]| -> bool {
            let n0 = dotv(v, v).sqrt();
            for _ in 0..2 {
                for qi in q {
                    let c = dotv(v, qi);
                    for (x, y) in v.iter_mut().zip(qi) {
                        *x -= c * y;
                    }
                }
                project(v);
            }
            let nn = dotv(v, v).sqrt();
            if nn > 1e-10 * n0 && nn > 0.0 {
                v.iter_mut().for_each(|x| *x /= nn);
                true
            } else {
                false
            }
        };
        let mut q: Vec<Vec<f64>> = Vec::new();
        let mut z: Vec<Vec<f64>> = Vec::new(); // G q
        let mut block: Vec<Vec<f64>> = Vec::new();
        for c in 0..p {
            let mut v: Vec<f64> = (0..nv)
                .map(|i| ((i as f64 + 1.0) * (0.618_033_988_75 + 0.1 * c as f64)).fract() - 0.5)
                .collect();
            if orthonormalise(&mut v, &q) {
                q.push(v.clone());
                block.push(v);
            }
        }
        let max_cols = room.min(40 * p).max(p);
        loop {
            let gs: Vec<Vec<f64>> = block.iter().map(|v| apply(v)).collect();
            z.extend(gs.iter().cloned());
            let m = q.len();
            // Rayleigh–Ritz on span(Q)
            let t = nalgebra::DMatrix::from_fn(m, m, |i, k| {
                0.5 * (dotv(&q[i], &z[k]) + dotv(&q[k], &z[i]))
            });
            let eig = nalgebra::SymmetricEigen::new(t);
            let mut idx: Vec<usize> = (0..m).collect();
            idx.sort_by(|&x, &y| eig.eigenvalues[y].total_cmp(&eig.eigenvalues[x]));
            let top = &idx[..count.min(m)];
            let converged = top.iter().all(|&i| {
                let th = eig.eigenvalues[i];
                let y = eig.eigenvectors.column(i);
                // residual G x − θ x of the Ritz vector x = Q y
                let mut r2 = 0.0;
                for row in 0..nv {
                    let mut acc = 0.0;
                    for col in 0..m {
                        acc += y[col] * (z[col][row] - th * q[col][row]);
                    }
                    r2 += acc * acc;
                }
                th > 0.0 && r2.sqrt() <= 1e-9 * th
            });
            if converged || m + p > max_cols {
                if !converged {
                    return Err(Error::Mesh(format!(
                        "stability analysis: the block Krylov iteration did not converge in {m} vectors"
                    )));
                }
                let mut lam: Vec<f64> = top.iter().map(|&i| s + 1.0 / eig.eigenvalues[i]).collect();
                lam.sort_by(|a, b| a.total_cmp(b));
                return Ok(lam);
            }
            // the next block: G times the last block, orthonormalised against Q
            block.clear();
            for mut v in gs {
                if orthonormalise(&mut v, &q) {
                    q.push(v.clone());
                    block.push(v);
                }
            }
            if block.is_empty() {
                return Err(Error::Mesh(
                    "stability analysis: the Krylov space stopped growing".into(),
                ));
            }
        }
    }

    /// The stability operator of a relaxed state: `K̃ = M^{-1/2} K M^{-1/2}` (sparse, on the
    /// normal-displacement pattern) and an orthonormal basis of the directions it is
    /// restricted against (constraint gradients, active contacts, rigid-mode traces).
    #[allow(clippy::type_complexity)]
    fn stability_operator(
        &self,
        r: &Relaxed,
        params: &Params,
    ) -> Result<(SparseColMat<usize, f64>, Vec<nalgebra::DVector<f64>>)> {
        let nv = self.mesh.n_vertices();
        self.mesh.check_positions(&r.positions)?;
        let x = &r.positions;
        let mut constraints = vec![(Quantity::Area, params.area_abs())];
        let mut mu = vec![r.sigma];
        if let Some(v) = params.volume_abs() {
            constraints.push((Quantity::Volume, v));
            mu.push(r.pressure);
        }
        let al =
            AugmentedLagrangian::new(&self.disc, params.field, params.field_dir, constraints, 1.0);
        let h = al.sparse_hessian(x, &mu, &self.pattern)?;
        let normals = limit_normals(&self.mesh, x);
        let mut k = self.normal.reduce(&h, &normals);
        // In contact: the active contacts' curvature Σ λ_k V_kᵀV_k joins the Hessian and
        // their gradients the constraints whose tangent space is kept.
        let mut contact_grads: Vec<Vec<f64>> = Vec::new();
        if let Some(c) = &r.contact {
            let points = self.wall.points(x);
            for (kk, &l) in c.forces.iter().enumerate() {
                if l > 0.0 {
                    let map = self.wall.normal_map(kk, &normals);
                    add_gram(&mut k, &map, l);
                    contact_grads.push(dense_normal_gradient(&map, points[kk], nv));
                }
            }
        }
        let ev = al.evaluate(x)?;
        let mass = lumped_areas(&self.disc, x);
        let axis = if params.field == 0.0 {
            None
        } else {
            Some(params.field_dir)
        };
        // in the container without an active contact the wall does not act: translations
        // are exact zero modes then, deflated like the rotations
        let touching = r
            .contact
            .as_ref()
            .is_some_and(|c| c.forces.iter().any(|&l| l > 0.0));
        let modes = rigid_modes(
            x,
            axis,
            params.confinement == Confinement::Confined && touching,
        );
        // w = M^{1/2} v: K̃ = M^{-1/2} K M^{-1/2}; constraints (M^{-1/2} Nᵀ∇Q)ᵀ w = 0,
        // deflation (M^{1/2} Nᵀ r)ᵀ w = 0.
        let sq: Vec<f64> = mass.iter().map(|m| m.sqrt()).collect();
        {
            let (cp, ri) = {
                let sy = k.symbolic();
                (sy.col_ptr().to_vec(), sy.row_idx().to_vec())
            };
            let vals = k.val_mut();
            for j in 0..nv {
                for t in cp[j]..cp[j + 1] {
                    vals[t] /= sq[ri[t]] * sq[j];
                }
            }
        }
        let mut basis: Vec<nalgebra::DVector<f64>> = Vec::new();
        let mut cands: Vec<Vec<f64>> = Vec::new();
        for g in &ev.gradients {
            cands.push(
                normal_part(g, &normals)
                    .iter()
                    .zip(&sq)
                    .map(|(c, s)| c / s)
                    .collect(),
            );
        }
        for b in &contact_grads {
            cands.push(b.iter().zip(&sq).map(|(c, s)| c / s).collect());
        }
        for t in normal_traces(&modes, &normals) {
            cands.push(t.iter().zip(&sq).map(|(c, s)| c * s).collect());
        }
        for c in cands {
            let mut v = nalgebra::DVector::from_vec(c);
            let n0 = v.norm();
            for _ in 0..2 {
                for q in &basis {
                    let a = q.dot(&v);
                    v -= q * a;
                }
            }
            let nn = v.norm();
            if nn > 1e-8 * n0 && nn > 0.0 {
                basis.push(v / nn);
            }
        }
        Ok((k, basis))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The bordered step solve with a K that is singular but for a 1e-10 shift along a
    /// "translation" (the constant vector, a zero mode of the 1-D Laplacian-squared chain
    /// below), fixed only by an equality row, plus one penalised rank-one column: the
    /// refined solution satisfies the KKT equations to 5e-9 of ‖g‖, checked against the
    /// exact operator (the condition number of K is ~3e8; without refinement the error is
    /// 4.6e-4 of ‖g‖, after two refinement steps 8e-10, after six 6e-10: the rounding of
    /// the check itself).
    #[test]
    fn model_step_is_accurate_on_a_nearly_singular_hessian() {
        let n = 400;
        // H = Dᵀ D for the second difference D on a periodic chain: H 1 = 0 exactly
        let stencil = [(0isize, 6.0), (1, -4.0), (2, 1.0)];
        let mut t = Vec::new();
        for i in 0..n {
            for &(o, v) in &stencil {
                let j = (i as isize + o).rem_euclid(n as isize) as usize;
                let (r, c) = if i >= j { (i, j) } else { (j, i) };
                t.push(faer::sparse::Triplet::new(r, c, v * 1e4));
            }
        }
        let mut h = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &t).unwrap();
        let mut chol = ShiftedCholesky::new(&h.symbolic().to_owned().unwrap()).unwrap();
        let shift = 1e-10 * 6e4;
        let g: Vec<f64> = (0..n)
            .map(|i| 1.0 + (i as f64 * 0.37).sin() + 0.3 * (i as f64 * 1.3).cos())
            .collect();
        let ramp: Vec<f64> = (0..n).map(|i| (i as f64 / n as f64) - 0.5).collect();
        let cols = vec![(ramp, 1e4)];
        let eq = vec![(vec![1.0 / (n as f64).sqrt(); n], 0.25)];
        let Ok((u, lam)) = model_step(&mut chol, &mut h, shift, &g, &cols, &eq) else {
            panic!("the step failed");
        };
        // K u + w (yᵀu) y + λ a = −g, aᵀ u = b
        let mut r = sym_lower_matvec(&h, &u);
        axpy(shift, &u, &mut r);
        axpy(cols[0].1 * dotv(&cols[0].0, &u), &cols[0].0, &mut r);
        axpy(lam[0], &eq[0].0, &mut r);
        axpy(1.0, &g, &mut r);
        let rel = dotv(&r, &r).sqrt() / dotv(&g, &g).sqrt();
        assert!(rel < 5e-9, "KKT residual {rel:e}");
        assert!((dotv(&eq[0].0, &u) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn frozen_detector_stops_a_run_that_makes_no_progress() {
        // energy unchanged to round-off, residual not halved: frozen after FROZEN_STEPS
        let mut d = FrozenDetector::new();
        assert!(!d.observe(10.0, 1e-3));
        for k in 1..FROZEN_STEPS {
            assert!(!d.observe(10.0 + 1e-15 * k as f64, 0.9e-3), "step {k}");
        }
        assert!(d.observe(10.0, 1.1e-3));
        // a residual that keeps halving is progress, however flat the energy
        let mut d = FrozenDetector::new();
        let mut r = 1.0;
        for _ in 0..5 * FROZEN_STEPS {
            r *= 0.4;
            assert!(!d.observe(10.0, r));
        }
        // a moving energy (a descent) is progress, however slow the residual
        let mut d = FrozenDetector::new();
        for k in 0..5 * FROZEN_STEPS {
            assert!(!d.observe(10.0 - 1e-9 * k as f64, 1e-3));
        }
        // a streak is broken by one step of progress and starts again
        let mut d = FrozenDetector::new();
        d.observe(10.0, 1e-3);
        for _ in 1..FROZEN_STEPS {
            assert!(!d.observe(10.0, 1e-3));
        }
        assert!(!d.observe(9.0, 1e-3));
        for _ in 1..FROZEN_STEPS {
            assert!(!d.observe(9.0, 1e-3));
        }
        assert!(d.observe(9.0, 1e-3));
    }
}
