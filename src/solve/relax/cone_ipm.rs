//! The contact subproblem of [`super::active_set::identify_contacts`] by a primal–dual
//! interior-point method of our own on the solver's sparse `LDLᵀ` (docs/conventions.md §3):
//!
//! ```text
//! min_u ½uᵀ(K + U W Uᵀ)u + gᵀu   s.t.  ‖c_k + V_k u‖ ≤ 1   (every candidate k),
//! ```
//!
//! `K = H + shift·I` positive definite (the shift of the caller), `U W Uᵀ` the rank-m part
//! (the augmented Lagrangian's `ρ∇c∇cᵀ`, the rigid-mode pins). In conic form
//! `G u + s = h`, `s_k = (1, c_k + V_k u) ∈ Q⁴` (the second-order cone), `G_k = [0; −V_k]`,
//! `h_k = (1, c_k)`; the same problem as Clarabel's ([`crate::solve::container`]).
//!
//! Each iteration is one Nesterov–Todd scaled Newton step with Mehrotra's
//! predictor–corrector (Vandenberghe, *The CVXOPT linear and quadratic cone program
//! solvers*, 2010, §§3–5): with the scaling `W_k` (`W_k z_k = W_k⁻¹ s_k = λ_k`) the
//! direction solves the quasi-definite KKT system
//!
//! ```text
//! [K + U W Uᵀ   Gᵀ ] [Δu]   [−r_x              ]
//! [G           −W² ] [Δz] = [−r_z + W(λ ⧵ r_c)],   Δs = −r_z − GΔu,
//! ```
//!
//! ([`Augmented`], faer's supernodal LDLᵀ on its own pattern, analysed once per call; the
//! rank-m part by Sherman–Morrison–Woodbury). The reduced form `K + GᵀW⁻²G` on K's pattern
//! was tried first: its blocks grow like 1/μ on the active cones and the method stalled at a
//! relative gap of ~1e-8, where it named other active sets than Clarabel.
//!
//! Why not Clarabel here: Clarabel factorises the same matrix by its own sequential LDLᵀ
//! (qdldl), measured 168 s a call at level 6 (40,962 unknowns); faer's supernodal
//! factorisation of it takes about 0.7 s there. The cost per iteration is one numeric
//! factorisation (∝ n^1.5, [`ShiftedCholesky`]) and 2–6 + m triangular solves; 7–15
//! iterations (measured at levels 3–6), one call 8 s at level 6.

use super::kkt::sym_lower_matvec;
use super::vecops::{axpy, dotv};
use crate::solve::container::BallConstraint;
use crate::solve::linalg::ShiftedCholesky;
use crate::vec3::norm as norm3;
use faer::sparse::SparseColMat;

/// The factor on the tolerances for [`IpmStatus::AlmostSolved`].
const REDUCED_TOLERANCE: f64 = 100.0;
/// The duality-gap tolerance relative to the feasibility tolerance: the gap per cone
/// `μ = sᵀz/N`, relative to `max(1, max z₀)`, stalls near 1e-10 in double precision (the
/// cone slacks of `s` and `z` are then ~1e-12 of their size); the active set is named at a
/// slack of 1e-7 (Clarabel's own default gap tolerance is 1e-8).
const GAP_TOLERANCE_FACTOR: f64 = 100.0;
/// Iterations without a better iterate after which the solve has stalled.
const STALL_ITERATIONS: usize = 4;
/// Largest number of interior-point iterations.
const MAX_ITERATIONS: usize = 100;
/// Fraction of the largest step to the cone boundary that an iteration takes.
const STEP_FRACTION: f64 = 0.99;

/// How the interior-point solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum IpmStatus {
    /// Residuals and duality gap below the tolerance.
    Solved,
    /// Stalled (the step to the cone boundary vanished, the iteration limit) at an iterate
    /// whose residuals are below [`REDUCED_TOLERANCE`] times the tolerance.
    AlmostSolved,
    /// Iteration limit, a failed factorisation or a vanishing step.
    Failed,
}

/// The solution of the conic QP and how it was reached.
#[derive(Debug, Clone)]
pub(crate) struct IpmSolution {
    /// The step `u` (the solver takes only the active set from it; the tests compare it
    /// with Clarabel's).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) u: Vec<f64>,
    /// Magnitudes z₀ of the cone duals (≥ 0: the contact forces of the subproblem).
    pub(crate) forces: Vec<f64>,
    /// Cone slacks `s₀ − ‖s⃗‖` at the solution (`1 − ‖c_k + V_k u‖` when feasible).
    pub(crate) slacks: Vec<f64>,
    pub(crate) iterations: usize,
    pub(crate) status: IpmStatus,
    /// Final relative residuals: stationarity, primal feasibility, duality gap per cone.
    pub(crate) residuals: [f64; 3],
}

impl IpmSolution {
    /// The cones active at the solution: slack ≤ `band`, or a dual force that dominates the
    /// slack (`z₀ / max z₀ ≥ s₀ − ‖s⃗‖`; the identification function of an interior-point
    /// iterate: on the central path `z₀` tends to its limit and the slack to 0 like μ/z₀ on
    /// an active cone, the reverse on an inactive one). Near the solution a strongly active
    /// cone can still hold a slack of ~1e-6 that the band alone would miss.
    pub(crate) fn active(&self, band: f64) -> Vec<bool> {
        let zmax = self.forces.iter().fold(0.0f64, |m, z| m.max(*z));
        self.slacks
            .iter()
            .zip(&self.forces)
            .map(|(&sl, &z)| sl <= band || (zmax > 0.0 && z >= zmax * sl))
            .collect()
    }
}

/// A vector of the second-order cone Q⁴: `x₀ ≥ ‖x₁‖`.
type Soc = [f64; 4];

fn jdot(x: &Soc, y: &Soc) -> f64 {
    x[0] * y[0] - x[1] * y[1] - x[2] * y[2] - x[3] * y[3]
}

/// The Jordan product `x ∘ y = (xᵀy, x₀y₁ + y₀x₁)`.
fn jordan(x: &Soc, y: &Soc) -> Soc {
    [
        x[0] * y[0] + x[1] * y[1] + x[2] * y[2] + x[3] * y[3],
        x[0] * y[1] + y[0] * x[1],
        x[0] * y[2] + y[0] * x[2],
        x[0] * y[3] + y[0] * x[3],
    ]
}

/// `λ ⧵ r`: the `x` with `λ ∘ x = r` (`λ` interior): `x₀ = (λ₀r₀ − λ₁·r₁)/(λᵀJλ)`,
/// `x₁ = (r₁ − x₀λ₁)/λ₀`.
fn jordan_div(l: &Soc, r: &Soc) -> Soc {
    let det = jdot(l, l);
    let x0 = (l[0] * r[0] - l[1] * r[1] - l[2] * r[2] - l[3] * r[3]) / det;
    [
        x0,
        (r[1] - x0 * l[1]) / l[0],
        (r[2] - x0 * l[2]) / l[0],
        (r[3] - x0 * l[3]) / l[0],
    ]
}

/// The Nesterov–Todd scaling of one cone for interior `s`, `z`: the symmetric positive
/// definite `W = β(2vvᵀ − J)` and its inverse `W⁻¹ = (2Jv vᵀJ − J)/β`, with
/// `β = (sᵀJs / zᵀJz)^{1/4}`, `s̄ = s/√(sᵀJs)`, `z̄ = z/√(zᵀJz)`,
/// `γ = √((1 + z̄ᵀs̄)/2)`, `w̄ = (s̄ + Jz̄)/(2γ)`, `v = (w̄ + e)/√(2(w̄₀ + 1))`; then
/// `W z = W⁻¹ s` (CVXOPT notes, §4.2).
#[derive(Debug, Clone, Copy)]
struct NtScaling {
    w: [[f64; 4]; 4],
    winv: [[f64; 4]; 4],
}

impl NtScaling {
    fn new(s: &Soc, z: &Soc) -> Option<NtScaling> {
        let (ss, zz) = (jdot(s, s), jdot(z, z));
        if !(ss > 0.0 && zz > 0.0 && s[0] > 0.0 && z[0] > 0.0) {
            return None;
        }
        let beta = (ss / zz).sqrt().sqrt();
        let (sn, zn) = (ss.sqrt(), zz.sqrt());
        let sb = [s[0] / sn, s[1] / sn, s[2] / sn, s[3] / sn];
        let zb = [z[0] / zn, z[1] / zn, z[2] / zn, z[3] / zn];
        let zs = sb[0] * zb[0] + sb[1] * zb[1] + sb[2] * zb[2] + sb[3] * zb[3];
        let gamma = ((1.0 + zs) / 2.0).sqrt();
        let wb = [
            (sb[0] + zb[0]) / (2.0 * gamma),
            (sb[1] - zb[1]) / (2.0 * gamma),
            (sb[2] - zb[2]) / (2.0 * gamma),
            (sb[3] - zb[3]) / (2.0 * gamma),
        ];
        let nv = (2.0 * (wb[0] + 1.0)).sqrt();
        let v = [(wb[0] + 1.0) / nv, wb[1] / nv, wb[2] / nv, wb[3] / nv];
        let jv = [v[0], -v[1], -v[2], -v[3]];
        let jdiag = [1.0, -1.0, -1.0, -1.0];
        let mut w = [[0.0; 4]; 4];
        let mut winv = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                let jij = if i == j { jdiag[i] } else { 0.0 };
                w[i][j] = beta * (2.0 * v[i] * v[j] - jij);
                winv[i][j] = (2.0 * jv[i] * jv[j] - jij) / beta;
            }
        }
        let ok = w.iter().chain(&winv).flatten().all(|x| x.is_finite());
        ok.then_some(NtScaling { w, winv })
    }

    fn apply(m: &[[f64; 4]; 4], x: &Soc) -> Soc {
        let mut y = [0.0; 4];
        for i in 0..4 {
            y[i] = m[i][0] * x[0] + m[i][1] * x[1] + m[i][2] * x[2] + m[i][3] * x[3];
        }
        y
    }

    /// `W²` (symmetric).
    fn squared(&self) -> [[f64; 4]; 4] {
        let w = &self.w;
        std::array::from_fn(|i| std::array::from_fn(|j| (0..4).map(|k| w[i][k] * w[k][j]).sum()))
    }
}

/// The largest `α ≥ 0` (capped at `cap`) with `x + α d` in the cone, for interior `x`:
/// the smallest positive root of `(x₀ + αd₀)² − ‖x₁ + αd₁‖² = 0` on the branch
/// `x₀ + αd₀ ≥ 0`.
fn max_step(x: &Soc, d: &Soc, cap: f64) -> f64 {
    let a = jdot(d, d);
    let b = 2.0 * jdot(x, d);
    let c = jdot(x, x);
    let mut alpha = cap;
    if d[0] < 0.0 {
        alpha = alpha.min(-x[0] / d[0]);
    }
    // roots of a α² + b α + c (c > 0)
    let disc = b * b - 4.0 * a * c;
    if a.abs() <= 1e-300 {
        if b < 0.0 {
            alpha = alpha.min(-c / b);
        }
    } else if disc >= 0.0 {
        let sq = disc.sqrt();
        let q = -0.5 * (b + b.signum() * sq);
        for r in [q / a, if q != 0.0 { c / q } else { f64::INFINITY }] {
            if r > 0.0 {
                alpha = alpha.min(r);
            }
        }
    }
    alpha.max(0.0)
}

/// `V u` of one cone: `Σ_j v_j u_j`.
fn map_apply(map: &[(usize, [f64; 3])], u: &[f64]) -> [f64; 3] {
    let mut q = [0.0; 3];
    for &(j, v) in map {
        for c in 0..3 {
            q[c] += v[c] * u[j];
        }
    }
    q
}

/// `out += Vᵀ y` of one cone.
fn map_transpose_add(map: &[(usize, [f64; 3])], y: [f64; 3], out: &mut [f64]) {
    for &(j, v) in map {
        out[j] += v[0] * y[0] + v[1] * y[1] + v[2] * y[2];
    }
}

/// The factorisation of one iteration: `K̃⁻¹U` and the LU of `W⁻¹ + UᵀK̃⁻¹U`.
type Factor = (
    Vec<Vec<f64>>,
    nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
);

/// Iterative-refinement sweeps of each solve.
const REFINEMENT_STEPS: usize = 2;

/// Solves the conic QP above by the NT-scaled Mehrotra predictor–corrector. `h` holds `H`
/// (symmetric, its lower triangle is read); `wc = [(u_r, w_r)]` the rank-m part; `balls` the
/// candidate cones. Stops when the stationarity and feasibility residuals are below `tol`
/// (relative to `1 + ‖g‖∞`, resp. absolute) and the duality gap per cone below
/// `GAP_TOLERANCE_FACTOR · tol · max(1, max z₀)` ([`IpmStatus::Solved`]); where the step
/// stalls, the best iterate if its residuals are within [`REDUCED_TOLERANCE`] of that
/// ([`IpmStatus::AlmostSolved`]), else [`IpmStatus::Failed`]. None if the KKT matrix cannot
/// be set up or factorised at the start, or an iterate leaves the cone interior (the caller
/// falls back to Clarabel).
pub(crate) fn solve_ball_qp(
    h: &SparseColMat<usize, f64>,
    shift: f64,
    g: &[f64],
    wc: &[(Vec<f64>, f64)],
    balls: &[BallConstraint],
    tol: f64,
) -> Option<IpmSolution> {
    crate::timing::timed("contact subproblem", || {
        solve_untimed(h, shift, g, wc, balls, tol)
    })
}

/// The quasi-definite KKT matrix of one solve,
///
/// ```text
/// [K + shift·I   Gᵀ ]      G_k = [0; −V_k]  (4 rows per cone),
/// [G            −W²]
/// ```
///
/// in full storage on its own pattern (analysed once per solve), factorised by `LDLᵀ`
/// without pivoting (a quasi-definite matrix has one for every ordering, Vanderbei 1995;
/// inertia n positive, 4·#cones negative). Unlike the reduced matrix `K + GᵀW⁻²G`, whose
/// entries on the active cones grow like 1/μ and whose solves stalled the method at a
/// relative gap of ~1e-8, its entries stay bounded as μ → 0.
struct Augmented {
    n: usize,
    mat: SparseColMat<usize, f64>,
    chol: ShiftedCholesky,
    /// `(position in h, position in mat)` of every entry of `h`.
    kpos: Vec<(usize, usize)>,
    /// Positions of the diagonal of the K block.
    kdiag: Vec<usize>,
    /// Per cone: `(position, value)` of the G entries (both triangles).
    gval: Vec<(usize, f64)>,
    /// Per cone: the positions of its 4 × 4 block.
    wpos: Vec<[[usize; 4]; 4]>,
}

impl Augmented {
    fn new(h: &SparseColMat<usize, f64>, balls: &[BallConstraint]) -> Option<Augmented> {
        let n = h.ncols();
        let big = n + 4 * balls.len();
        let hs = h.symbolic();
        let (cp, ri) = (hs.col_ptr(), hs.row_idx());
        // (col, row, tag): tag 0 = h entry t, 1 = G entry (index into gvals), 2 = W block
        let mut trip: Vec<(usize, usize, u8, usize)> = Vec::new();
        for j in 0..n {
            trip.extend((cp[j]..cp[j + 1]).map(|t| (j, ri[t], 0, t)));
        }
        let mut gvals: Vec<f64> = Vec::new();
        for (k, b) in balls.iter().enumerate() {
            for &(j, v) in &b.map {
                if j >= n {
                    return None;
                }
                for (c, vc) in v.iter().enumerate() {
                    let r = n + 4 * k + 1 + c;
                    trip.push((j, r, 1, gvals.len()));
                    trip.push((r, j, 1, gvals.len()));
                    gvals.push(-vc);
                }
            }
            for a in 0..4 {
                for bb in 0..4 {
                    trip.push((n + 4 * k + a, n + 4 * k + bb, 2, 16 * k + 4 * a + bb));
                }
            }
        }
        trip.sort_unstable_by_key(|&(c, r, _, _)| (c, r));
        if trip
            .windows(2)
            .any(|w| (w[0].0, w[0].1) == (w[1].0, w[1].1))
        {
            return None;
        }
        let mut col_ptr = vec![0usize; big + 1];
        for &(c, _, _, _) in &trip {
            col_ptr[c + 1] += 1;
        }
        for j in 0..big {
            col_ptr[j + 1] += col_ptr[j];
        }
        let row_idx: Vec<usize> = trip.iter().map(|t| t.1).collect();
        let mut kpos = Vec::new();
        let mut kdiag = vec![usize::MAX; n];
        let mut gval = Vec::new();
        let mut wpos = vec![[[0usize; 4]; 4]; balls.len()];
        for (pos, &(c, r, tag, idx)) in trip.iter().enumerate() {
            match tag {
                0 => {
                    kpos.push((idx, pos));
                    if r == c {
                        kdiag[c] = pos;
                    }
                }
                1 => gval.push((pos, gvals[idx])),
                _ => wpos[idx / 16][(idx % 16) / 4][idx % 4] = pos,
            }
        }
        if kdiag.contains(&usize::MAX) {
            return None;
        }
        let symbolic =
            faer::sparse::SymbolicSparseColMat::new_checked(big, big, col_ptr, None, row_idx);
        let chol = ShiftedCholesky::new(&symbolic).ok()?;
        let nnz = trip.len();
        let mut mat = SparseColMat::new(symbolic, vec![0.0; nnz]);
        {
            let v = mat.val_mut();
            for &(p, x) in &gval {
                v[p] = x;
            }
        }
        Some(Augmented {
            n,
            mat,
            chol,
            kpos,
            kdiag,
            gval,
            wpos,
        })
    }

    /// Sets the values for `h + shift·I` and the blocks `−W_k²` and factorises; false
    /// unless the inertia is (n positive, 4·#cones negative or below the zero threshold).
    fn factor(&mut self, h: &SparseColMat<usize, f64>, shift: f64, w2: &[[[f64; 4]; 4]]) -> bool {
        let hv = h.val();
        let v = self.mat.val_mut();
        for &(src, dst) in &self.kpos {
            v[dst] = hv[src];
        }
        for &d in &self.kdiag {
            v[d] += shift;
        }
        for &(p, x) in &self.gval {
            v[p] = x;
        }
        for (pos, m) in self.wpos.iter().zip(w2) {
            for a in 0..4 {
                for b in 0..4 {
                    v[pos[a][b]] = -m[a][b];
                }
            }
        }
        // The −W² blocks of active cones vanish like μ: their pivots fall below the
        // factorisation's relative zero threshold while staying negative.
        // The pivots of K's near-null directions (the rigid translations, fixed only by the
        // cones; shift down to 1e-10 of the diagonal) fall below the same threshold once
        // the blocks of active cones have entered the Schur complements.
        let m = 4 * self.wpos.len();
        matches!(self.chol.factor(&mut self.mat, 0.0), Some((neg, zero)) if neg <= m && neg + zero >= m)
    }

    fn solve(&mut self, rhs: Vec<f64>) -> Option<Vec<f64>> {
        let mut x = vec![rhs];
        self.chol.solve(&mut x);
        x.pop()
    }
}

fn solve_untimed(
    h: &SparseColMat<usize, f64>,
    shift: f64,
    g: &[f64],
    wc: &[(Vec<f64>, f64)],
    balls: &[BallConstraint],
    tol: f64,
) -> Option<IpmSolution> {
    let nc = balls.len();
    let n = g.len();
    let mut aug = crate::timing::timed("augmented pattern", || Augmented::new(h, balls))?;
    debug_assert_eq!(aug.n, n);
    // K̃ v = (H + shift I + U W Uᵀ) v
    let apply_k = |h: &SparseColMat<usize, f64>, v: &[f64]| -> Vec<f64> {
        let mut r = sym_lower_matvec(h, v);
        axpy(shift, v, &mut r);
        for (a, w) in wc {
            axpy(w * dotv(a, v), a, &mut r);
        }
        r
    };
    let gnorm = g.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    // The full operator [K̃ Gᵀ; G −W²] (x, y) for iterative refinement.
    let apply_full = |h: &SparseColMat<usize, f64>, w2: &[[[f64; 4]; 4]], x: &[f64]| {
        let (xu, xz) = x.split_at(n);
        let mut r = apply_k(h, xu);
        let mut rz = vec![0.0; 4 * nc];
        for (k, b) in balls.iter().enumerate() {
            let y = &xz[4 * k..4 * k + 4];
            map_transpose_add(&b.map, [-y[1], -y[2], -y[3]], &mut r);
            let q = map_apply(&b.map, xu);
            for a in 0..4 {
                let gq = if a == 0 { 0.0 } else { -q[a - 1] };
                rz[4 * k + a] = gq - (0..4).map(|c| w2[k][a][c] * y[c]).sum::<f64>();
            }
        }
        r.extend(rz);
        r
    };
    // Factorises for the scalings `w2` (the blocks W_k²) and returns `K̃⁻¹`-parts of the
    // rank-m columns with the LU of `W⁻¹ + UᵀK̃⁻¹U` (Sherman–Morrison–Woodbury, on the
    // augmented system: the columns are (u_r, 0)).
    let factor = |aug: &mut Augmented,
                  h: &SparseColMat<usize, f64>,
                  w2: &[[[f64; 4]; 4]]|
     -> Option<Factor> {
        if !aug.factor(h, shift, w2) {
            return None;
        }
        let m = wc.len();
        // one blocked solve for all the columns
        let mut ku: Vec<Vec<f64>> = wc
            .iter()
            .map(|c| {
                let mut r = c.0.clone();
                r.extend(std::iter::repeat_n(0.0, 4 * nc));
                r
            })
            .collect();
        aug.chol.solve(&mut ku);
        let mut s = nalgebra::DMatrix::<f64>::zeros(m, m);
        for i in 0..m {
            for j in 0..m {
                s[(i, j)] = 0.5 * (dotv(&wc[i].0, &ku[j][..n]) + dotv(&wc[j].0, &ku[i][..n]));
            }
            s[(i, i)] += 1.0 / wc[i].1;
        }
        Some((ku, s.lu()))
    };
    let solve_once = |aug: &mut Augmented, fac: &Factor, r: Vec<f64>| -> Option<Vec<f64>> {
        let mut x = aug.solve(r)?;
        if !wc.is_empty() {
            let b =
                nalgebra::DVector::from_iterator(wc.len(), wc.iter().map(|c| dotv(&c.0, &x[..n])));
            let z = fac.1.solve(&b)?;
            for (k, col) in fac.0.iter().enumerate() {
                axpy(-z[k], col, &mut x);
            }
        }
        x.iter().all(|v| v.is_finite()).then_some(x)
    };
    let solve = |aug: &mut Augmented,
                 h: &SparseColMat<usize, f64>,
                 fac: &Factor,
                 w2: &[[[f64; 4]; 4]],
                 r: Vec<f64>|
     -> Option<Vec<f64>> {
        let mut x = solve_once(aug, fac, r.clone())?;
        let rnorm = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for _ in 0..REFINEMENT_STEPS {
            let ax = apply_full(h, w2, &x);
            let res: Vec<f64> = r.iter().zip(&ax).map(|(a, b)| a - b).collect();
            if res.iter().all(|v| v.abs() <= 1e-15 * rnorm) {
                break;
            }
            let dx = solve_once(aug, fac, res)?;
            axpy(1.0, &dx, &mut x);
        }
        Some(x)
    };
    let unit = {
        let mut m = [[0.0; 4]; 4];
        for (i, row) in m.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        m
    };

    // Start (CVXOPT §5.3): the W = I solution of the KKT system, (K̃ + GᵀG)u = −g + Gᵀh,
    // s = h − Gu, z = −s, both shifted into the cone interior.
    // [K̃ Gᵀ; G −I](u, z) = (−g, h)
    let ones = vec![unit; nc];
    let Some(fac) = factor(&mut aug, h, &ones) else {
        crate::axisym::trace::trace(|| "cone ipm: the start's factorisation fails".into());
        return None;
    };
    let mut rhs: Vec<f64> = g.iter().map(|v| -v).collect();
    for b in balls {
        rhs.extend([1.0, b.center[0], b.center[1], b.center[2]]);
    }
    let x = solve(&mut aug, h, &fac, &ones, rhs)?;
    let mut u = x[..n].to_vec();
    let (mut s, mut z) = start_cones(balls, &u);

    // (excess over the tolerances, solution) of the best iterate
    let mut best: (f64, IpmSolution) = (
        f64::INFINITY,
        IpmSolution {
            u: u.clone(),
            forces: vec![0.0; nc],
            slacks: vec![1.0; nc],
            iterations: 0,
            status: IpmStatus::Failed,
            residuals: [f64::INFINITY; 3],
        },
    );
    for it in 0..MAX_ITERATIONS {
        // residuals r_x = K̃u + g + Gᵀz, r_z = s + Gu − h
        let mut rx = apply_k(h, &u);
        axpy(1.0, g, &mut rx);
        for (b, zk) in balls.iter().zip(&z) {
            map_transpose_add(&b.map, [-zk[1], -zk[2], -zk[3]], &mut rx);
        }
        let rz = cone_residuals(balls, &s, &u);
        let gap: f64 = s
            .iter()
            .zip(&z)
            .map(|(a, b)| a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])
            .sum();
        let zmax = z.iter().fold(1.0f64, |m, x| m.max(x[0]));
        let mu = gap / nc.max(1) as f64;
        let residuals = [
            rx.iter().fold(0.0f64, |m, x| m.max(x.abs())) / (1.0 + gnorm),
            rz.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs())),
            mu / zmax,
        ];
        let limits = [tol, tol, GAP_TOLERANCE_FACTOR * tol];
        let excess = residuals
            .iter()
            .zip(&limits)
            .fold(0.0f64, |m, (r, l)| m.max(r / l));
        let here = || IpmSolution {
            u: u.clone(),
            forces: z.iter().map(|x| x[0]).collect(),
            slacks: s.iter().map(|x| x[0] - norm3([x[1], x[2], x[3]])).collect(),
            iterations: it,
            status: IpmStatus::Solved,
            residuals,
        };
        if excess <= 1.0 {
            return Some(here());
        }
        if excess < best.0 {
            best = (excess, here());
        } else if it > best.1.iterations + STALL_ITERATIONS {
            break;
        }
        let scalings: Vec<NtScaling> = s
            .iter()
            .zip(&z)
            .map(|(a, b)| NtScaling::new(a, b))
            .collect::<Option<_>>()
            .or_else(|| {
                crate::axisym::trace::trace(|| {
                    "cone ipm: an iterate left the cone interior".into()
                });
                None
            })?;
        let lambda: Vec<Soc> = scalings
            .iter()
            .zip(&z)
            .map(|(w, zk)| NtScaling::apply(&w.w, zk))
            .collect();
        let w2: Vec<[[f64; 4]; 4]> = scalings.iter().map(|w| w.squared()).collect();
        let Some(fac) = factor(&mut aug, h, &w2) else {
            crate::axisym::trace::trace(|| "cone ipm: stops at the factor".into());
            break;
        };
        // One Newton direction for the complementarity right-hand side rc:
        // [K̃ Gᵀ; G −W²](Δu, Δz) = (−r_x, −r_z + W(λ⧵r_c)), Δs = −r_z − GΔu.
        let direction =
            |aug: &mut Augmented, rc: &[Soc]| -> Option<(Vec<f64>, Vec<Soc>, Vec<Soc>)> {
                let mut r: Vec<f64> = rx.iter().map(|v| -v).collect();
                for k in 0..nc {
                    let wl = NtScaling::apply(&scalings[k].w, &jordan_div(&lambda[k], &rc[k]));
                    r.extend((0..4).map(|i| wl[i] - rz[k][i]));
                }
                let x = solve(aug, h, &fac, &w2, r)?;
                let du = x[..n].to_vec();
                let mut dz = Vec::with_capacity(nc);
                let mut ds = Vec::with_capacity(nc);
                for k in 0..nc {
                    let q = map_apply(&balls[k].map, &du);
                    let gdu = [0.0, -q[0], -q[1], -q[2]];
                    dz.push(std::array::from_fn(|i| x[n + 4 * k + i]));
                    ds.push(std::array::from_fn(|i| -rz[k][i] - gdu[i]));
                }
                Some((du, ds, dz))
            };
        let step_to_boundary = |ds: &[Soc], dz: &[Soc]| -> f64 {
            let mut a = 1.0f64;
            for k in 0..nc {
                a = max_step(&s[k], &ds[k], a);
                a = max_step(&z[k], &dz[k], a);
            }
            a
        };
        // predictor (affine scaling): r_c = λ∘λ
        let rc_aff: Vec<Soc> = lambda.iter().map(|l| jordan(l, l)).collect();
        let Some((_, ds_a, dz_a)) = direction(&mut aug, &rc_aff) else {
            crate::axisym::trace::trace(|| "cone ipm: stops at the predictor".into());
            break;
        };
        let alpha_a = step_to_boundary(&ds_a, &dz_a);
        let gap_a: f64 = (0..nc)
            .map(|k| {
                let sa: Soc = std::array::from_fn(|i| s[k][i] + alpha_a * ds_a[k][i]);
                let za: Soc = std::array::from_fn(|i| z[k][i] + alpha_a * dz_a[k][i]);
                sa.iter().zip(&za).map(|(a, b)| a * b).sum::<f64>()
            })
            .sum();
        let sigma = (gap_a / gap).clamp(0.0, 1.0).powi(3);
        // corrector: r_c = λ∘λ + (W⁻¹Δs_a)∘(WΔz_a) − σμe
        let rc: Vec<Soc> = (0..nc)
            .map(|k| {
                let a = NtScaling::apply(&scalings[k].winv, &ds_a[k]);
                let b = NtScaling::apply(&scalings[k].w, &dz_a[k]);
                let c = jordan(&a, &b);
                let mut r = rc_aff[k];
                for i in 0..4 {
                    r[i] += c[i];
                }
                r[0] -= sigma * mu;
                r
            })
            .collect();
        let Some((du, ds, dz)) = direction(&mut aug, &rc) else {
            crate::axisym::trace::trace(|| "cone ipm: stops at the corrector".into());
            break;
        };
        let alpha = (STEP_FRACTION * step_to_boundary(&ds, &dz)).min(1.0);
        let Some((alpha, s1, z1)) = interior_step(&s, &z, &ds, &dz, alpha) else {
            crate::axisym::trace::trace(|| "cone ipm: stops at the step".into());
            break;
        };
        axpy(alpha, &du, &mut u);
        s = s1;
        z = z1;
        crate::axisym::trace::trace(|| {
            format!(
                "cone ipm {it}: r = {:.2e} {:.2e} {:.2e}, σ = {sigma:.2e}, α = {alpha:.3}",
                residuals[0], residuals[1], residuals[2]
            )
        });
    }
    let (excess, sol) = best;
    Some(IpmSolution {
        status: if excess <= REDUCED_TOLERANCE {
            IpmStatus::AlmostSolved
        } else {
            IpmStatus::Failed
        },
        ..sol
    })
}

/// The start's cones (CVXOPT §5.3): `s = h − Gu = (1, c_k + V_k u)` and `z = −s`, each set
/// shifted along `e = (1, 0, 0, 0)` into the cone interior (by `1 + α`, α its deepest
/// excursion, if any cone is not at least 1e-8 inside).
fn start_cones(balls: &[BallConstraint], u: &[f64]) -> (Vec<Soc>, Vec<Soc>) {
    let mut s: Vec<Soc> = balls
        .iter()
        .map(|b| {
            let q = map_apply(&b.map, u);
            [
                1.0,
                b.center[0] + q[0],
                b.center[1] + q[1],
                b.center[2] + q[2],
            ]
        })
        .collect();
    let mut z: Vec<Soc> = s.iter().map(|x| [-x[0], -x[1], -x[2], -x[3]]).collect();
    let depth = |x: &Soc| norm3([x[1], x[2], x[3]]) - x[0];
    for set in [&mut s, &mut z] {
        let a = set.iter().map(depth).fold(f64::NEG_INFINITY, f64::max);
        if a >= -1e-8 {
            set.iter_mut().for_each(|x| x[0] += 1.0 + a);
        }
    }
    (s, z)
}

/// `r_z = s + Gu − h` per cone: `(s₀ − 1, s⃗ − c_k − V_k u)`.
fn cone_residuals(balls: &[BallConstraint], s: &[Soc], u: &[f64]) -> Vec<Soc> {
    balls
        .iter()
        .zip(s)
        .map(|(b, sk)| {
            let q = map_apply(&b.map, u);
            [
                sk[0] - 1.0,
                sk[1] - b.center[0] - q[0],
                sk[2] - b.center[1] - q[1],
                sk[3] - b.center[2] - q[2],
            ]
        })
        .collect()
}

/// The step `(α, s + αΔs, z + αΔz)` from the fraction `alpha` of the step to the cone
/// boundary, halved (≤ 30 times) while a cone is not strictly interior: in floating point
/// that step can land a cone with a slack of ~1e-16 of its size just outside. None if no
/// step above 1e-12 is left.
fn interior_step(
    s: &[Soc],
    z: &[Soc],
    ds: &[Soc],
    dz: &[Soc],
    mut alpha: f64,
) -> Option<(f64, Vec<Soc>, Vec<Soc>)> {
    let interior = |x: &Soc| x[0] > 0.0 && jdot(x, x) > 0.0;
    let moved = |x: &[Soc], d: &[Soc], a: f64| -> Vec<Soc> {
        x.iter()
            .zip(d)
            .map(|(x, d)| std::array::from_fn(|i| x[i] + a * d[i]))
            .collect()
    };
    for _ in 0..=30 {
        if alpha <= 1e-12 {
            return None;
        }
        let (s1, z1) = (moved(s, ds, alpha), moved(z, dz, alpha));
        if s1.iter().all(interior) && z1.iter().all(interior) {
            return Some((alpha, s1, z1));
        }
        alpha /= 2.0;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rand(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    }

    #[test]
    fn nt_scaling_maps_z_and_s_to_the_same_point() {
        let mut seed = 7;
        for _ in 0..100 {
            let mut s: Soc = std::array::from_fn(|_| rand(&mut seed));
            let mut z: Soc = std::array::from_fn(|_| rand(&mut seed));
            s[0] = 0.1 + (s[1] * s[1] + s[2] * s[2] + s[3] * s[3]).sqrt() + rand(&mut seed).abs();
            z[0] = 1e-3 + (z[1] * z[1] + z[2] * z[2] + z[3] * z[3]).sqrt();
            let w = NtScaling::new(&s, &z).expect("interior");
            let a = NtScaling::apply(&w.w, &z);
            let b = NtScaling::apply(&w.winv, &s);
            for i in 0..4 {
                assert!(
                    (a[i] - b[i]).abs() < 1e-12 * (1.0 + a[i].abs()),
                    "{a:?} {b:?}"
                );
                for j in 0..4 {
                    let p: f64 = (0..4).map(|k| w.w[i][k] * w.winv[k][j]).sum();
                    let id = if i == j { 1.0 } else { 0.0 };
                    assert!((p - id).abs() < 1e-11, "W W⁻¹ = {p} at ({i}, {j})");
                    assert!((w.w[i][j] - w.w[j][i]).abs() < 1e-14);
                }
            }
            let r: Soc = std::array::from_fn(|_| rand(&mut seed));
            let x = jordan_div(&a, &r);
            let back = jordan(&a, &x);
            for i in 0..4 {
                assert!((back[i] - r[i]).abs() < 1e-10, "{back:?} {r:?}");
            }
        }
    }

    /// The interior-point solution of a random ball-constrained QP (a banded SPD `K`, a
    /// rank-one term, 80 cones of which many end active) is Clarabel's: the same active
    /// set, the same objective to 1e-8, the same step to 1e-4 of its size.
    #[test]
    fn interior_point_solution_is_clarabels() {
        for seed in [11, 12, 13, 14] {
            random_cone_qp_agrees(seed);
        }
    }

    fn random_cone_qp_agrees(mut seed: u64) {
        let n = 400;
        let mut t = Vec::new();
        for i in 0..n {
            t.push(faer::sparse::Triplet::new(i, i, 6.0 + rand(&mut seed)));
            for d in 1..4 {
                if i + d < n {
                    let v = -0.5 + 0.2 * rand(&mut seed);
                    t.push(faer::sparse::Triplet::new(i, i + d, v));
                    t.push(faer::sparse::Triplet::new(i + d, i, v));
                }
            }
        }
        let h = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &t).unwrap();
        let balls: Vec<BallConstraint> = (0..80)
            .map(|k| {
                let d: [f64; 3] = std::array::from_fn(|_| rand(&mut seed));
                let r = 0.97 + 0.03 * rand(&mut seed).abs() / crate::vec3::norm(d);
                let j0 = 5 * k;
                BallConstraint {
                    center: [r * d[0], r * d[1], r * d[2]],
                    map: (j0..j0 + 4)
                        .map(|j| (j, std::array::from_fn(|_| 0.5 * rand(&mut seed))))
                        .collect(),
                }
            })
            .collect();
        // a gradient that pushes every centre outwards
        let mut g = vec![0.0; n];
        for b in &balls {
            map_transpose_add(
                &b.map,
                [
                    -60.0 * b.center[0],
                    -60.0 * b.center[1],
                    -60.0 * b.center[2],
                ],
                &mut g,
            );
        }
        let wc = vec![((0..n).map(|_| rand(&mut seed)).collect::<Vec<f64>>(), 2.0)];
        let shift = 1e-3;
        let sol = solve_ball_qp(&h, shift, &g, &wc, &balls, 1e-11).expect("a solution");
        assert_eq!(sol.status, IpmStatus::Solved, "{sol:?}");
        let y =
            super::super::active_set::clarabel_step(&h, shift, &g, &wc, &balls).expect("clarabel");
        let obj = |u: &[f64]| {
            let mut r = sym_lower_matvec(&h, u);
            axpy(shift, u, &mut r);
            for (a, w) in &wc {
                axpy(w * dotv(a, u), a, &mut r);
            }
            0.5 * dotv(u, &r) + dotv(&g, u)
        };
        let size = y.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = y
            .iter()
            .zip(&sol.u)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        // both stop at a relative duality gap of ~1e-9: the step agrees to that order
        // (degenerate cones leave it weakly determined), the objective closer
        assert!(diff <= 1e-4 * size, "|Δu| = {diff:e} of {size:e}");
        let (fa, fb) = (obj(&y), obj(&sol.u));
        assert!((fa - fb).abs() <= 1e-8 * fa.abs(), "objectives {fa} {fb}");
        let active = |u: &[f64]| -> Vec<usize> {
            (0..balls.len())
                .filter(|&k| crate::vec3::norm(balls[k].point(u)) >= 1.0 - 1e-7)
                .collect()
        };
        let a = active(&y);
        let b: Vec<usize> = (0..balls.len()).filter(|&k| sol.active(1e-7)[k]).collect();
        assert!(a.len() >= 10, "only {} active cones", a.len());
        assert_eq!(a, b);
        for (k, ball) in balls.iter().enumerate() {
            assert!(crate::vec3::norm(ball.point(&sol.u)) <= 1.0 + 1e-10);
            assert!(sol.forces[k] >= 0.0 && (sol.slacks[k] >= -1e-10));
        }
    }

    #[test]
    fn max_step_stops_on_the_cone_boundary() {
        let x: Soc = [1.0, 0.2, -0.1, 0.3];
        let d: Soc = [-0.5, 0.4, 0.2, -0.1];
        let a = max_step(&x, &d, 10.0);
        let y: Soc = std::array::from_fn(|i| x[i] + a * d[i]);
        assert!(a > 0.0 && a < 10.0);
        assert!((y[0] - (y[1] * y[1] + y[2] * y[2] + y[3] * y[3]).sqrt()).abs() < 1e-12);
        // a direction into the cone: capped
        assert_eq!(max_step(&x, &[1.0, 0.0, 0.0, 0.0], 3.0), 3.0);
    }
}
