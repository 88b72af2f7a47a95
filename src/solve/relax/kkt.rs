//! The Newton step of one convex quadratic model (docs/conventions.md §3): the sparse part
//! `K = H + τ s I` by the shifted `LDLᵀ` (its inertia checked), the dense rank-m part
//! `U W Uᵀ` (the penalty's `ρ ∇c∇cᵀ`, the rigid-mode pins) by Sherman–Morrison–Woodbury,
//! optional linear equalities (the active contacts) by the bordered KKT system, with
//! iterative refinement on the exact operator. Also the symmetric lower-triangle
//! products `H v`, `|H| v` it and the residual bounds use.

use super::vecops::{axpy, dotv};
use crate::solve::linalg::ShiftedCholesky;
use faer::sparse::SparseColMat;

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
pub(super) fn model_step(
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
pub(super) const REFINEMENT_STEPS: usize = 2;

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
}
