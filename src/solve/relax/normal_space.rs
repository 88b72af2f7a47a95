//! The normal step space of [`super::Motion::Normal`]: steps `d = N u` (one unknown per
//! vertex along its limit normal, or along the start's normals of a `fixed_normals` run),
//! in the container `d = N u + 1 ⊗ t` with a rigid translation t. The reduced Hessian
//! `Nᵀ H N` on its own sparse pattern ([`NormalPattern`]), the reductions `Nᵀ v` and
//! `Σ_i v_i`, and the rigid motions (translations and rotations that leave Φ invariant)
//! with their normal traces `Nᵀ r`, which a normal step pins or projects out.

use super::vecops::{axpy, dotv};
use crate::error::{Error, Result};
use crate::surface::{limit_normals, Mesh};
use faer::sparse::SparseColMat;

/// The vertex-level pattern (`#V × #V`) of `Nᵀ H N` (N: one unit normal per vertex) and,
/// for every entry of the `3#V` pattern, the index of its vertex block in it.
#[derive(Debug)]
pub(super) struct NormalPattern {
    pub(super) symbolic: faer::sparse::SymbolicSparseColMat<usize>,
    /// For every stored entry of the full Hessian: the index of its (row vertex, column
    /// vertex) entry in the reduced values.
    target: Vec<usize>,
}

impl NormalPattern {
    pub(super) fn new(full: &faer::sparse::SymbolicSparseColMat<usize>) -> Result<NormalPattern> {
        NormalPattern::build(full, false)
    }

    /// The pattern of the step space `d = N u + 1 ⊗ t` (normal displacements u and a rigid
    /// translation t): `#V + 3` unknowns, the last 3 rows and columns dense. The Hessian of
    /// Φ has no entries there (Φ is translation invariant, `H (1 ⊗ t) = 0`); the contacts'
    /// curvature fills them.
    pub(super) fn with_translation(
        full: &faer::sparse::SymbolicSparseColMat<usize>,
    ) -> Result<NormalPattern> {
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
    pub(super) fn reduce(
        &self,
        h: &SparseColMat<usize, f64>,
        n: &[[f64; 3]],
    ) -> SparseColMat<usize, f64> {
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

/// `Nᵀ v`: the normal component of `v` (`3#V`) at every vertex.
pub(super) fn normal_part(v: &[f64], n: &[[f64; 3]]) -> Vec<f64> {
    n.iter()
        .enumerate()
        .map(|(i, n)| v[3 * i] * n[0] + v[3 * i + 1] * n[1] + v[3 * i + 2] * n[2])
        .collect()
}

/// `Σ_i v_i` (3): the component of `v` (`3#V`) along the rigid translations.
pub(super) fn translation_part(v: &[f64]) -> [f64; 3] {
    let mut t = [0.0; 3];
    for (i, vi) in v.iter().enumerate() {
        t[i % 3] += vi;
    }
    t
}

/// Smallest `|Nᵀ r|` (of a unit rigid mode `r`) for which its normal trace counts as a
/// mode: rotations of a (nearly) rotation-invariant shape about its axis are tangential,
/// their traces are noise and must not be pinned or deflated.
pub(super) const MIN_TRACE: f64 = 1e-2;

/// Orthonormal basis of the normal traces `Nᵀ r` of the (unit) rigid modes `r`, skipping
/// those with `|Nᵀ r| < MIN_TRACE`.
pub(super) fn normal_traces(modes: &[Vec<f64>], n: &[[f64; 3]]) -> Vec<Vec<f64>> {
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

/// The step directions at iterate `x`: the fixed normals of a `fixed_normals` run, else the
/// limit normals at `x`.
pub(super) fn step_normals<'a>(
    mesh: &Mesh,
    x: &[[f64; 3]],
    fixed: Option<&'a [[f64; 3]]>,
) -> std::borrow::Cow<'a, [[f64; 3]]> {
    match fixed {
        Some(n) => std::borrow::Cow::Borrowed(n),
        None => std::borrow::Cow::Owned(limit_normals(mesh, x)),
    }
}
