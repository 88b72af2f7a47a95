//! Stability of a relaxed state (docs/conventions.md §3): the lowest eigenvalues of the constrained
//! second variation `K v = λ M v` on normal displacements — `K` the Hessian of the
//! Lagrangian `∇²E + σ∇²A + P∇²V` (plus the active contacts' curvature), `M` the lumped
//! areas — on the tangent space of the constraints and M-orthogonal to the rigid modes'
//! normal traces. Dense (nalgebra) up to [`DENSE_EIGEN_VERTICES`] vertices, above by
//! shift-invert block Krylov on the sparse `LDLᵀ`.
//!
//! A solve that ran and failed (no shift below the spectrum, a singular Schur complement,
//! a Krylov iteration that does not converge) is an outcome, [`EigenFailure`], not an
//! [`crate::error::Error`].

use super::normal_space::{normal_part, normal_traces, rigid_modes, wall_holds};
use super::residual::lumped_areas;
use super::vecops::dotv;
use super::{Relaxed, Relaxer};
use crate::error::Result;
use crate::model::{Confinement, Params};
use crate::solve::augmented::{AugmentedLagrangian, Quantity};
use crate::solve::constraint::ConstraintSet;
use crate::solve::linalg::ShiftedCholesky;
use crate::surface::limit_normals;
use faer::sparse::SparseColMat;

/// Why the eigenvalues of a relaxed state could not be computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EigenFailure {
    /// No shift below the spectrum: the sparse `LDLᵀ` kept a negative pivot.
    NoShift,
    /// The Schur complement of the constraint directions is singular.
    SingularSchur,
    /// The block Krylov iteration did not converge within its largest space.
    NotConverged {
        /// Krylov vectors used.
        vectors: usize,
    },
    /// The Krylov space stopped growing before convergence.
    Stagnated,
    /// Pressed self-contact rows couple two sheets outside the sparse pattern: their
    /// analysis is dense, up to [`DENSE_FALLBACK_VERTICES`] vertices.
    SelfContactTooLarge {
        /// The mesh's vertices.
        vertices: usize,
    },
}

impl std::fmt::Display for EigenFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EigenFailure::NoShift => {
                write!(
                    f,
                    "stability analysis: no shift below the spectrum was found"
                )
            }
            EigenFailure::SingularSchur => {
                write!(
                    f,
                    "stability analysis: singular constraint Schur complement"
                )
            }
            EigenFailure::NotConverged { vectors: m } => write!(
                f,
                "stability analysis: the block Krylov iteration did not converge in {m} vectors"
            ),
            EigenFailure::Stagnated => {
                write!(f, "stability analysis: the Krylov space stopped growing")
            }
            EigenFailure::SelfContactTooLarge { vertices } => write!(
                f,
                "stability analysis with pressed self-contact rows: dense only, up to \
                 {DENSE_FALLBACK_VERTICES} vertices (this mesh has {vertices})"
            ),
        }
    }
}

impl std::error::Error for EigenFailure {}

/// The lowest eigenvalues (ascending), or why they could not be computed.
pub type EigenOutcome = std::result::Result<Vec<f64>, EigenFailure>;

/// An eigenpair of the constrained second variation: `value` (κ/R⁴) and the mode as a
/// normal displacement per vertex (`normal[i]` along vertex i's limit normal), scaled to
/// `max |normal[i]| = 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct EigenPair {
    /// The eigenvalue λ of `K v = λ M v`.
    pub value: f64,
    /// The mode v (normal displacements, max norm 1).
    pub normal: Vec<f64>,
}

/// The lowest eigenpairs (ascending), or why they could not be computed.
pub type EigenPairOutcome = std::result::Result<Vec<EigenPair>, EigenFailure>;

/// The stability operator of a relaxed state ([`Relaxer::stability_operator`]).
struct StabilityOperator {
    /// `K̃ = M^{-1/2} K M^{-1/2}` on the normal-displacement pattern.
    k: SparseColMat<usize, f64>,
    /// Orthonormal basis of the directions K̃ is restricted against.
    basis: Vec<nalgebra::DVector<f64>>,
    /// `M^{1/2}` (square roots of the lumped areas).
    sqrt_mass: Vec<f64>,
    /// Entries `(i, j, v)` of K̃ outside the pattern (both triangles, repeated entries
    /// summed): the pressed self-contact rows' curvature.
    extra: Vec<(usize, usize, f64)>,
}

/// The eigenvalues of an eigenpair outcome.
fn values(o: EigenPairOutcome) -> EigenOutcome {
    o.map(|pairs| pairs.into_iter().map(|p| p.value).collect())
}

/// A mode `w` of K̃ as a normal displacement `v = M^{-1/2} w`, scaled to max norm 1.
fn mode_of(w: &[f64], sqrt_mass: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = w.iter().zip(sqrt_mass).map(|(a, s)| a / s).collect();
    let m = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if m > 0.0 {
        v.iter_mut().for_each(|x| *x /= m);
    }
    v
}

/// Vertices up to which [`Relaxer::lowest_eigenvalues`] uses the dense eigensolver (above:
/// the sparse one, faster from about a thousand vertices on).
pub const DENSE_EIGEN_VERTICES: usize = 1000;

/// Largest mesh on which a failed sparse eigen-solve is repeated densely (level 4: 2562
/// vertices, a dense solve of about 10 s).
pub const DENSE_FALLBACK_VERTICES: usize = 3000;

impl Relaxer {
    /// The lowest `count` eigenvalues of the constrained second variation at a relaxed
    /// state (docs/conventions.md §3): the Hessian of the Lagrangian `∇²E + σ∇²A + P∇²V` on normal
    /// displacements `v` (one per vertex, along the limit normals), generalised with the
    /// lumped area mass matrix (`K v = λ M v`, λ in κ/R⁴), restricted to the tangent space
    /// of the constraints (`∇Aᵀ N v = 0`, `∇Vᵀ N v = 0`) and M-orthogonal to the normal
    /// traces of the rigid motions (deflated). In the container, the active contacts add
    /// their curvature `Σ λ_k V_kᵀV_k` to K and their gradients to the constraints (the
    /// tangent space of the contact set); so do the pressed self-contact rows
    /// ([`Relaxed::self_rows`]: `Σ λ_p Nᵀ∇²c_p N` and `∇c_pᵀ N v = 0`; the PHR term's
    /// `ρ ∇c_p∇c_pᵀ` vanishes on that tangent space), densely (their entries couple two
    /// sheets, outside the sparse pattern; [`EigenFailure::SelfContactTooLarge`] above
    /// [`DENSE_FALLBACK_VERTICES`] vertices). A negative value marks a saddle.
    ///
    /// Dense (O(#V³)) up to [`DENSE_EIGEN_VERTICES`] vertices, above by shift-invert block
    /// Krylov iteration ([`Relaxer::lowest_eigenvalues_sparse`]), densely again where that
    /// fails on a mesh of at most [`DENSE_FALLBACK_VERTICES`] vertices.
    ///
    /// `Err`: bad input (positions that do not fit the mesh). `Ok(Err(failure))`: the
    /// eigen-solve ran and failed ([`EigenFailure`]).
    pub fn lowest_eigenvalues(
        &self,
        r: &Relaxed,
        params: &Params,
        count: usize,
    ) -> Result<EigenOutcome> {
        Ok(values(
            self.lowest_eigenpairs_with(r, params, count, false)?,
        ))
    }

    /// The lowest `count` eigenpairs of the constrained second variation (the operator of
    /// [`Relaxer::lowest_eigenvalues`], the same eigenvalues): each mode as normal
    /// displacements per vertex ([`EigenPair`]), for stepping off a saddle.
    pub fn lowest_eigenpairs(
        &self,
        r: &Relaxed,
        params: &Params,
        count: usize,
    ) -> Result<EigenPairOutcome> {
        self.lowest_eigenpairs_with(r, params, count, true)
    }

    /// Dense up to [`DENSE_EIGEN_VERTICES`] vertices; above, the sparse solve, and where
    /// its Krylov iteration fails on a mesh of at most [`DENSE_FALLBACK_VERTICES`] vertices,
    /// the dense one. (A nearly complete contact set leaves a constrained space smaller than
    /// the Krylov block: at (1, 0.999), level 4, 2501 of 2562 vertices are in contact, the
    /// space has about 50 dimensions, and the iteration did not converge in 56 vectors.)
    fn lowest_eigenpairs_with(
        &self,
        r: &Relaxed,
        params: &Params,
        count: usize,
        vectors: bool,
    ) -> Result<EigenPairOutcome> {
        let nv = self.mesh.n_vertices();
        if nv <= DENSE_EIGEN_VERTICES {
            return self.dense_eigen(r, params, count, vectors);
        }
        if !r.self_rows.is_empty() {
            if nv <= DENSE_FALLBACK_VERTICES {
                return self.dense_eigen(r, params, count, vectors);
            }
            return Ok(Err(EigenFailure::SelfContactTooLarge { vertices: nv }));
        }
        match self.sparse_eigen(r, params, count, vectors)? {
            Err(EigenFailure::NotConverged { .. } | EigenFailure::Stagnated)
                if nv <= DENSE_FALLBACK_VERTICES =>
            {
                self.dense_eigen(r, params, count, vectors)
            }
            o => Ok(o),
        }
    }

    /// [`Relaxer::lowest_eigenvalues`] by the dense symmetric eigensolver (O(#V³), any
    /// size: the reference for the sparse path).
    pub fn lowest_eigenvalues_dense(
        &self,
        r: &Relaxed,
        params: &Params,
        count: usize,
    ) -> Result<EigenOutcome> {
        Ok(values(self.dense_eigen(r, params, count, false)?))
    }

    /// The dense eigen-solve; with `vectors`, by the symmetric eigen-decomposition (the
    /// modes too), else by the eigenvalues alone (empty modes).
    fn dense_eigen(
        &self,
        r: &Relaxed,
        params: &Params,
        count: usize,
        vectors: bool,
    ) -> Result<EigenPairOutcome> {
        let StabilityOperator {
            k,
            basis,
            sqrt_mass,
            extra,
        } = self.stability_operator(r, params)?;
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
        for &(i, j, v) in &extra {
            kt[(i, j)] += v;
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
        if vectors {
            let dec = nalgebra::SymmetricEigen::new(proj);
            let mut idx: Vec<usize> = (0..nv).collect();
            idx.sort_by(|&a, &b| dec.eigenvalues[a].total_cmp(&dec.eigenvalues[b]));
            idx.truncate(nv - nb);
            idx.truncate(count);
            let pairs = idx
                .iter()
                .map(|&i| EigenPair {
                    value: dec.eigenvalues[i],
                    normal: mode_of(dec.eigenvectors.column(i).as_slice(), &sqrt_mass),
                })
                .collect();
            return Ok(Ok(pairs));
        }
        let mut eig: Vec<f64> = proj.symmetric_eigenvalues().iter().copied().collect();
        eig.sort_by(|a, b| a.total_cmp(b));
        eig.truncate(nv - nb);
        eig.truncate(count);
        Ok(Ok(eig
            .into_iter()
            .map(|value| EigenPair {
                value,
                normal: Vec::new(),
            })
            .collect()))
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
    ) -> Result<EigenOutcome> {
        Ok(values(self.sparse_eigen(r, params, count, false)?))
    }

    /// The shift-invert block Krylov eigen-solve; with `vectors` the Ritz vectors too.
    fn sparse_eigen(
        &self,
        r: &Relaxed,
        params: &Params,
        count: usize,
        vectors: bool,
    ) -> Result<EigenPairOutcome> {
        let StabilityOperator {
            mut k,
            basis,
            sqrt_mass,
            extra,
        } = self.stability_operator(r, params)?;
        let nv = self.mesh.n_vertices();
        if !extra.is_empty() {
            return Ok(Err(EigenFailure::SelfContactTooLarge { vertices: nv }));
        }
        let nb = basis.len();
        let count = count.min(nv.saturating_sub(nb));
        if count == 0 {
            return Ok(Ok(Vec::new()));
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
            return Ok(Err(EigenFailure::NoShift));
        }
        // W = F⁻¹ B and the Schur complement S = BᵀW (positive definite)
        let bvec: Vec<Vec<f64>> = basis.iter().map(|b| b.as_slice().to_vec()).collect();
        let mut w = bvec.clone();
        chol.solve(&mut w);
        let smat = nalgebra::DMatrix::from_fn(nb, nb, |i, j| dotv(&bvec[i], &w[j]));
        let Some(schur) = nalgebra::Cholesky::new(smat) else {
            return Ok(Err(EigenFailure::SingularSchur));
        };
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
                    return Ok(Err(EigenFailure::NotConverged { vectors: m }));
                }
                let mut pairs: Vec<EigenPair> = top
                    .iter()
                    .map(|&i| EigenPair {
                        value: s + 1.0 / eig.eigenvalues[i],
                        normal: if vectors {
                            // the Ritz vector Q y
                            let y = eig.eigenvectors.column(i);
                            let mut w = vec![0.0; nv];
                            for (col, qc) in q.iter().enumerate().take(m) {
                                for (wi, qi) in w.iter_mut().zip(qc) {
                                    *wi += y[col] * qi;
                                }
                            }
                            mode_of(&w, &sqrt_mass)
                        } else {
                            Vec::new()
                        },
                    })
                    .collect();
                pairs.sort_by(|a, b| a.value.total_cmp(&b.value));
                return Ok(Ok(pairs));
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
                return Ok(Err(EigenFailure::Stagnated));
            }
        }
    }

    /// The stability operator of a relaxed state: `K̃ = M^{-1/2} K M^{-1/2}` (sparse, on the
    /// normal-displacement pattern) and an orthonormal basis of the directions it is
    /// restricted against (constraint gradients, active contacts, rigid-mode traces).
    fn stability_operator(&self, r: &Relaxed, params: &Params) -> Result<StabilityOperator> {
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
            let set: &dyn ConstraintSet = &self.wall;
            let points = set.points(x);
            for (kk, &l) in c.forces.iter().enumerate() {
                if l > 0.0 {
                    let map = set.normal_map(kk, &normals);
                    set.add_curvature(&mut k, &map, l);
                    contact_grads.push(set.dense_step_gradient(&map, points[kk], nv));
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
        let forces = r.contact.as_ref().map_or(&[][..], |c| &c.forces[..]);
        let modes = rigid_modes(
            x,
            axis,
            wall_holds(params.confinement == Confinement::Confined, forces),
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
        // The pressed self-contact rows: their curvature λ_p Nᵀ∇²c_p N (scaled like K̃)
        // and their gradients as constraints.
        let mut extra: Vec<(usize, usize, f64)> = Vec::new();
        for (force, row) in &r.self_rows {
            row.for_each_normal_hessian(&normals, |i, j, v| {
                extra.push((i, j, force * v / (sq[i] * sq[j])));
            });
            let mut b = vec![0.0; nv];
            for (j, g) in row.normal_gradient(&normals) {
                b[j] += g;
            }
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
        Ok(StabilityOperator {
            k,
            basis,
            sqrt_mass: sq,
            extra,
        })
    }
}
