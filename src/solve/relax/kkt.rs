//! The Newton step of one convex quadratic model (docs/conventions.md §3): the sparse part
//! `K = H + τ s I` by the shifted `LDLᵀ` (its inertia checked), the dense rank-m part
//! `U W Uᵀ` (the penalty's `ρ ∇c∇cᵀ`, the rigid-mode pins) by Sherman–Morrison–Woodbury,
//! optional linear equalities (the active contacts) by the bordered KKT system, with
//! iterative refinement on the exact operator. Also the symmetric lower-triangle
//! products `H v`, `|H| v` it and the residual bounds use.

use super::vecops::{axpy, dotv};
use crate::solve::linalg::ShiftedCholesky;
use faer::sparse::SparseColMat;

/// A linear operator `u ↦ T u` added to the model's Hessian ([`model_step`]'s `turn`).
pub(super) type TurnOperator<'a> = &'a dyn Fn(&[f64]) -> Vec<f64>;

/// Why a trial shift gave no step.
pub(super) enum StepFailure {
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
///
/// `turn`: a non-symmetric part `T` of the Newton operator that the factorised model leaves
/// out (the turning of the normals, [`super::normal_space::NormalTurning`]). With it the
/// step solves `(K̃ + T) d + Gλ = −g`, `Gᵀd = h` by the fixed-point iteration
/// `(K̃, G) d_{k+1} = −g − T d_k` on the same factorisation; if that iteration does not
/// contract (by 0.7 per sweep) the step of the symmetric model is returned.
pub(super) fn model_step(
    chol: &mut ShiftedCholesky,
    h: &mut SparseColMat<usize, f64>,
    shift: f64,
    g: &[f64],
    cols: &[(Vec<f64>, f64)],
    eq: &[(Vec<f64>, f64)],
    turn: Option<TurnOperator<'_>>,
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
    // The contact rows are sparse (a vertex's limit stencil, ~12 entries of 10⁴): their
    // products run over the nonzeros only, in increasing index order — the same sums as
    // the dense products (the skipped terms are exact zeros), at O(t²·12) instead of
    // O(t²·n) for t rows (that product was three quarters of a confined solve's time at
    // 400 contacts).
    let nz: Vec<Vec<usize>> = eq
        .iter()
        .map(|c| (0..c.0.len()).filter(|&j| c.0[j] != 0.0).collect())
        .collect();
    let ydot = |i: usize, v: &[f64]| -> f64 {
        if i < m {
            dotv(&cols[i].0, v)
        } else {
            sparse_dot(&eq[i - m].0, &nz[i - m], v)
        }
    };
    let mut s = vec![vec![0.0; m]; m];
    for i in 0..m {
        for j in 0..m {
            s[i][j] = 0.5 * (dotv(y(i), &rhs[1 + j]) + dotv(y(j), &rhs[1 + i]));
        }
        s[i][i] += 1.0 / cols[i].1;
    }
    if na == 0 && small_negative_count(&s) != Some(neg) {
        return Err(StepFailure::NotConvex);
    }
    let t = m + na;
    let mut big = nalgebra::DMatrix::<f64>::zeros(t, t);
    let mut b = nalgebra::DVector::<f64>::zeros(t);
    // The lower triangle, mirrored: the symmetrised entry is the same sum either way
    // round (floating-point addition commutes), at half the products.
    for i in 0..t {
        for j in 0..=i {
            let v = if i < m {
                s[i][j]
            } else {
                0.5 * (ydot(i, &rhs[1 + j]) + ydot(j, &rhs[1 + i]))
            };
            big[(i, j)] = v;
            big[(j, i)] = v;
        }
        b[i] = ydot(i, &rhs[0]);
        if i >= m {
            b[i] -= eq[i - m].1;
        }
    }
    // With contact rows the model need only be convex on their null space (the reduced
    // Hessian `Zᵀ(K + UWUᵀ)Z` positive definite), not on the whole step space: requiring
    // the latter made the proximal shift stay at the size of the most negative direction
    // that the contacts remove, and the active-set Newton iteration converge linearly
    // (rate ~½ per step at e = −10, 424 contacts). With `M = [K Y; Yᵀ −D]`, `D =
    // diag(W⁻¹, 0)`, eliminating K gives `neg(M) = neg(K) + pos(big)` (big = D + YᵀK⁻¹Y),
    // eliminating the −W⁻¹ block gives `neg(M) = neg(KKT) + m`; the reduced Hessian is
    // positive definite iff `neg(KKT) = #eq` (Gould 1985), i.e. iff `neg(big) = neg(K)`
    // with big nonsingular. Without contact rows that is the check above.
    if na > 0 {
        let inertia = symmetric_inertia(&big);
        if inertia != Some((neg, 0)) {
            crate::axisym::trace::trace(|| {
                format!(
                    "model_step: not convex on the null space of {na} contact rows: \
                     inertia (negative, zero) {inertia:?} of the bordered block, neg(K) = {neg}, \
                     shift {shift:.2e}"
                )
            });
            return Err(StepFailure::NotConvex);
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
    let mut symmetric: Option<(Vec<f64>, nalgebra::DVector<f64>)> = None;
    let mut last_du = f64::INFINITY;
    let sweeps = REFINEMENT_STEPS + turn.map_or(0, |_| TURN_SWEEPS);
    for sweep in 0..sweeps {
        let turning = sweep >= REFINEMENT_STEPS;
        if turning && symmetric.is_none() {
            symmetric = Some((d.clone(), z.clone()));
        }
        let mut ru: Vec<f64> = sym_lower_matvec(h, &d);
        if let (true, Some(t)) = (turning, turn) {
            axpy(1.0, &t(&d), &mut ru);
        }
        axpy(shift, &d, &mut ru);
        for c in cols {
            axpy(c.1 * dotv(&c.0, &d), &c.0, &mut ru);
        }
        for (k, c) in eq.iter().enumerate() {
            for &j in &nz[k] {
                ru[j] += z[m + k] * c.0[j];
            }
        }
        for (r, gi) in ru.iter_mut().zip(g) {
            *r = -gi - *r;
        }
        let rc: Vec<f64> = eq
            .iter()
            .zip(&nz)
            .map(|(c, nz)| c.1 - sparse_dot(&c.0, nz, &d))
            .collect();
        let mut corr = vec![ru];
        chol.solve(&mut corr);
        let mut bc = nalgebra::DVector::<f64>::zeros(t);
        for i in 0..t {
            bc[i] = ydot(i, &corr[0]);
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
        if turning {
            let size = dotv(&du, &du).sqrt();
            let dn = dotv(&d, &d).sqrt();
            crate::axisym::trace::trace(|| {
                format!("model_step: turning sweep {sweep}: |du| = {size:.3e}, |d| = {dn:.3e}")
            });
            if (size.is_nan() || size > 0.7 * last_du) && sweep > REFINEMENT_STEPS {
                // not contracting: the symmetric model's step
                if let Some((d0, z0)) = symmetric.take() {
                    d = d0;
                    z = z0;
                }
                break;
            }
            last_du = size;
            if size <= 1e-6 * dn {
                break;
            }
        }
    }
    if d.iter().all(|v| v.is_finite()) && z.iter().all(|v| v.is_finite()) {
        Ok((d, z.iter().skip(m).copied().collect()))
    } else {
        Err(StepFailure::NotConvex)
    }
}

/// The inertia `(negative, zero)` eigenvalue counts of a dense symmetric matrix from its
/// Bunch–Kaufman factorisation `P A Pᵀ = L B Lᵀ` (Sylvester: the inertia of the 1×1 and
/// 2×2 blocks of `B`); sequential, so independent of the thread count. Zero: a pivot
/// block whose eigenvalue is within `1e-14` of the largest. None if not finite.
fn symmetric_inertia(a: &nalgebra::DMatrix<f64>) -> Option<(usize, usize)> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::lblt::factor::{cholesky_in_place, cholesky_in_place_scratch};
    let n = a.nrows();
    if !a.iter().all(|v| v.is_finite()) {
        return None;
    }
    let mut l = faer::Mat::<f64>::from_fn(n, n, |i, j| if i >= j { a[(i, j)] } else { 0.0 });
    let mut sub = faer::diag::Diag::<f64>::zeros(n);
    let mut fwd = vec![0usize; n];
    let mut bwd = vec![0usize; n];
    let par = faer::Par::Seq;
    let mut mem = MemBuffer::new(cholesky_in_place_scratch::<usize, f64>(
        n,
        par,
        Default::default(),
    ));
    cholesky_in_place(
        l.as_mut(),
        sub.as_mut(),
        &mut fwd,
        &mut bwd,
        par,
        MemStack::new(&mut mem),
        Default::default(),
    );
    let d: Vec<f64> = (0..n).map(|i| l[(i, i)]).collect();
    let e: Vec<f64> = (0..n).map(|i| sub[i]).collect();
    if !d.iter().chain(&e).all(|v| v.is_finite()) {
        return None;
    }
    let scale = d
        .iter()
        .chain(&e)
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let (mut neg, mut zero) = (0, 0);
    let mut count = |x: f64| {
        if x.abs() <= 1e-14 * scale {
            zero += 1;
        } else if x < 0.0 {
            neg += 1;
        }
    };
    let mut i = 0;
    while i < n {
        if i + 1 < n && e[i] != 0.0 {
            // eigenvalues of [d_i e_i; e_i d_{i+1}]
            let (p, q, r) = (d[i], e[i], d[i + 1]);
            let mean = 0.5 * (p + r);
            let rad = (0.25 * (p - r).powi(2) + q * q).sqrt();
            count(mean - rad);
            count(mean + rad);
            i += 2;
        } else {
            count(d[i]);
            i += 1;
        }
    }
    Some((neg, zero))
}

/// `Σ_{j ∈ nz} a_j b_j` over the nonzero positions `nz` of `a` (increasing): `aᵀb`
/// summed in the order of [`dotv`] with its exact-zero terms left out.
fn sparse_dot(a: &[f64], nz: &[usize], b: &[f64]) -> f64 {
    nz.iter().map(|&j| a[j] * b[j]).sum()
}

/// Iterative-refinement steps of [`model_step`]'s solve.
pub(super) const REFINEMENT_STEPS: usize = 2;

/// Largest number of fixed-point sweeps for the non-symmetric part of [`model_step`].
pub(super) const TURN_SWEEPS: usize = 12;

/// `H v` for a symmetric `H` given by its lower triangle (entries above the diagonal, if
/// stored, are ignored).
pub(super) fn sym_lower_matvec(h: &SparseColMat<usize, f64>, v: &[f64]) -> Vec<f64> {
    sym_lower_apply(h, v, |a| a)
}

/// `F(H) v` with `F` applied to every entry of the symmetric `H` (lower triangle).
pub(super) fn sym_lower_apply(
    h: &SparseColMat<usize, f64>,
    v: &[f64],
    f: impl Fn(f64) -> f64,
) -> Vec<f64> {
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

/// Number of negative eigenvalues of a small symmetric matrix (m ≤ 2 here; general m by
/// symmetric Gaussian elimination without pivoting, None if a pivot vanishes).
#[allow(clippy::needless_range_loop)]
pub(super) fn small_negative_count(s: &[Vec<f64>]) -> Option<usize> {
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
        let Ok((u, lam)) = model_step(&mut chol, &mut h, shift, &g, &cols, &eq, None) else {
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
    /// The Bunch–Kaufman inertia agrees with the signs of the eigenvalues (nalgebra's
    /// symmetric eigensolver) on indefinite matrices with 2×2 pivots, and counts an exact
    /// zero eigenvalue.
    #[test]
    fn symmetric_inertia_matches_the_eigenvalues() {
        for (n, seed) in [(1usize, 1u64), (2, 2), (5, 3), (12, 4), (40, 5)] {
            let mut state = seed;
            let mut rnd = || {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
            };
            let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
            for i in 0..n {
                for j in 0..=i {
                    let v = rnd();
                    a[(i, j)] = v;
                    a[(j, i)] = v;
                }
                // zero diagonal entries force 2×2 pivots
                if i % 3 == 1 {
                    a[(i, i)] = 0.0;
                }
            }
            let eig = a.clone().symmetric_eigenvalues();
            let neg = eig.iter().filter(|&&x| x < 0.0).count();
            assert_eq!(symmetric_inertia(&a), Some((neg, 0)), "n = {n}");
        }
        // [[1, 1], [1, 1]] has eigenvalues 0 and 2
        let a = nalgebra::DMatrix::<f64>::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        assert_eq!(symmetric_inertia(&a), Some((0, 1)));
    }

    /// With contact rows the model has to be convex only on their null space: K =
    /// diag(−1, 2, 3) with the row e₀ (fixing the concave direction) gives a step that
    /// satisfies the KKT equations; with the row e₁ instead (leaving the concave
    /// direction free) the model is refused as not convex.
    #[test]
    fn model_step_needs_convexity_on_the_null_space_of_the_contacts_only() {
        let n = 3;
        let t: Vec<faer::sparse::Triplet<usize, usize, f64>> = [(-1.0, 0), (2.0, 1), (3.0, 2)]
            .iter()
            .map(|&(v, i)| faer::sparse::Triplet::new(i, i, v))
            .collect();
        let mut h = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &t).unwrap();
        let mut chol = ShiftedCholesky::new(&h.symbolic().to_owned().unwrap()).unwrap();
        let g = vec![0.5, -1.0, 0.25];
        let row = |k: usize| {
            let mut b = vec![0.0; n];
            b[k] = 1.0;
            b
        };
        let Ok((u, lam)) = model_step(&mut chol, &mut h, 0.0, &g, &[], &[(row(0), 0.1)], None)
        else {
            panic!("the model is convex on the null space of e₀");
        };
        // K u + λ e₀ = −g, u₀ = 0.1
        assert!((u[0] - 0.1).abs() < 1e-14);
        assert!((-u[0] + lam[0] + g[0]).abs() < 1e-14);
        assert!((2.0 * u[1] + g[1]).abs() < 1e-14 && (3.0 * u[2] + g[2]).abs() < 1e-14);
        assert!(matches!(
            model_step(&mut chol, &mut h, 0.0, &g, &[], &[(row(1), 0.1)], None),
            Err(StepFailure::NotConvex)
        ));
        // and without rows K itself must be positive definite
        assert!(matches!(
            model_step(&mut chol, &mut h, 0.0, &g, &[], &[], None),
            Err(StepFailure::NotConvex)
        ));
    }
}
