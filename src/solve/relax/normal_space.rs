//! The normal step space of [`super::Motion::Normal`]: steps `d = N u` (one unknown per
//! vertex along its limit normal, or along the start's normals of a `fixed_normals` run),
//! in the container `d = N u + 1 ⊗ t` with a rigid translation t. The reduced Hessian
//! `Nᵀ H N` on its own sparse pattern ([`NormalPattern`]), the reductions `Nᵀ v` and
//! `Σ_i v_i`, and the rigid motions (translations and rotations that leave Φ invariant)
//! with their normal traces `Nᵀ r`, which a normal step pins or projects out.

use super::vecops::{axpy, dotv};
use crate::error::{Error, Result};
use crate::solve::linalg::ShiftedCholesky;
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

/// The step space's matrix with couplings outside its pattern: the self-contact rows of
/// [`crate::solve::self_term`] couple the stencils of two sheets, far apart on the mesh.
/// The pattern is the base pattern (that of [`NormalPattern`]) and every coupling (lower
/// triangle) met so far in the run, so that the symbolic analysis is redone only when a new
/// pair of vertices couples; extra entries not in use hold zeros.
#[derive(Debug)]
pub(super) struct ExtendedPattern {
    /// The base pattern's size and number of entries (the pattern it extends).
    base: (usize, usize),
    /// Rows (sorted) of each column.
    cols: Vec<Vec<usize>>,
    symbolic: faer::sparse::SymbolicSparseColMat<usize>,
    /// Position of every base entry in the extended values.
    target: Vec<usize>,
    /// The symbolic analysis of the extended pattern.
    pub(super) chol: ShiftedCholesky,
}

impl ExtendedPattern {
    /// True when this pattern extends `base` and holds every coupling of `pairs`
    /// (`(row ≥ col)`).
    pub(super) fn covers(
        &self,
        base: faer::sparse::SymbolicSparseColMatRef<'_, usize>,
        pairs: &[(usize, usize)],
    ) -> bool {
        self.base == (base.ncols(), base.row_idx().len())
            && pairs
                .iter()
                .all(|&(i, j)| self.cols[j].binary_search(&i).is_ok())
    }

    /// The pattern of `base` with the couplings `pairs` (`(row ≥ col)`) and those of
    /// `old` (when it extends the same base).
    pub(super) fn build(
        base: faer::sparse::SymbolicSparseColMatRef<'_, usize>,
        pairs: &[(usize, usize)],
        old: Option<&ExtendedPattern>,
    ) -> Result<ExtendedPattern> {
        let n = base.ncols();
        let key = (n, base.row_idx().len());
        let cp = base.col_ptr();
        let ri = base.row_idx();
        let mut cols: Vec<Vec<usize>> = (0..n).map(|j| ri[cp[j]..cp[j + 1]].to_vec()).collect();
        if let Some(o) = old.filter(|o| o.base == key) {
            for (c, oc) in cols.iter_mut().zip(&o.cols) {
                c.extend_from_slice(oc);
            }
        }
        for &(i, j) in pairs {
            cols[j].push(i);
        }
        let mut col_ptr = vec![0usize];
        let mut rows = Vec::new();
        for c in &mut cols {
            c.sort_unstable();
            c.dedup();
            rows.extend_from_slice(c);
            col_ptr.push(rows.len());
        }
        let mut target = Vec::with_capacity(ri.len());
        for j in 0..n {
            for &r in &ri[cp[j]..cp[j + 1]] {
                let t = cols[j].binary_search(&r).expect("base entries are kept");
                target.push(col_ptr[j] + t);
            }
        }
        let symbolic = faer::sparse::SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows);
        let chol = ShiftedCholesky::new(&symbolic)?;
        Ok(ExtendedPattern {
            base: key,
            cols,
            symbolic,
            target,
            chol,
        })
    }

    /// `h` (on the base pattern) plus the entries `(i, j, v)` (summed; each entry's lower
    /// triangle position), on the extended pattern.
    pub(super) fn assemble(
        &self,
        h: &SparseColMat<usize, f64>,
        entries: &[(usize, usize, f64)],
    ) -> SparseColMat<usize, f64> {
        let mut vals = vec![0.0; self.symbolic.row_idx().len()];
        for (k, &v) in h.val().iter().enumerate() {
            vals[self.target[k]] += v;
        }
        let cp = self.symbolic.col_ptr();
        for &(i, j, v) in entries {
            let t = self.cols[j]
                .binary_search(&i)
                .expect("the pattern covers the entries");
            vals[cp[j] + t] += v;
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

/// The wall holds the shape in place: confined, with at least one contact force λ_k > 0.
/// Then only the rotations about the container's centre are rigid modes ([`rigid_modes`]
/// with `confined`) and the residual has a translation part; without a contact force a
/// confined shape is a free one (docs/conventions.md §3). The rule of the step, the
/// residual, the final report and the stability analysis alike.
pub(super) fn wall_holds(confined: bool, lambda: &[f64]) -> bool {
    confined && lambda.iter().any(|&l| l > 0.0)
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

/// The turning of the limit normals under a normal step, contracted with a force field:
/// `(T u)_i = g_iᵀ ∂n_i/∂u · u` for the step `d_j = u_j n_j` (the translation part of a
/// confined step does not turn normals), with `n_i = N_i/|N_i|`, `N_i = t₁ × t₂`,
/// `t₁ = Σ_j cos(2πj/k) x_j`, `t₂ = Σ_j sin(2πj/k) x_j` over the one-ring
/// ([`crate::surface::limit_normals`]), so `∂n_i = (I − n_i n_iᵀ)(∂t₁ × t₂ + t₁ × ∂t₂)/|N_i|`.
///
/// Why: the normal residual `r_i = n_iᵀ g_i` (g the gradient of the Lagrangian) changes
/// under a step by `Σ_j (n_iᵀ H_ij n_j) u_j + (T u)_i`; the symmetric model `NᵀHN` leaves
/// the second term out. Where the tangential part of g is large (wide contact zones: tens
/// of units at e = −10), that term makes the normal-space Newton iteration converge only
/// linearly; [`super::kkt::model_step`] adds it back by a fixed-point iteration on the
/// symmetric factorisation.
pub(super) struct NormalTurning {
    /// Per vertex: its ring, and its frame.
    rings: Vec<Vec<usize>>,
    frames: Vec<Frame>,
    normals: Vec<[f64; 3]>,
}

/// `t₁`, `t₂`, `n`, `|N|` and the force `g_i` of one vertex ([`NormalTurning`]).
type Frame = ([f64; 3], [f64; 3], [f64; 3], f64, [f64; 3]);

impl NormalTurning {
    /// The operator at control points `x` with step directions `normals` (the limit
    /// normals at `x`) for the force field `g` (`3#V`).
    pub(super) fn new(
        mesh: &Mesh,
        x: &[[f64; 3]],
        normals: &[[f64; 3]],
        g: &[f64],
    ) -> NormalTurning {
        let nv = mesh.n_vertices();
        let mut rings = Vec::with_capacity(nv);
        let mut frames = Vec::with_capacity(nv);
        for v in 0..nv {
            let ring = mesh.ring(v).to_vec();
            let k = ring.len() as f64;
            let (mut t1, mut t2) = ([0.0; 3], [0.0; 3]);
            for (j, &w) in ring.iter().enumerate() {
                let a = 2.0 * std::f64::consts::PI * j as f64 / k;
                for c in 0..3 {
                    t1[c] += a.cos() * x[w][c];
                    t2[c] += a.sin() * x[w][c];
                }
            }
            let nn = crate::vec3::cross(t1, t2);
            let r = crate::vec3::norm(nn);
            let n = [nn[0] / r, nn[1] / r, nn[2] / r];
            frames.push((t1, t2, n, r, [g[3 * v], g[3 * v + 1], g[3 * v + 2]]));
            rings.push(ring);
        }
        NormalTurning {
            rings,
            frames,
            normals: normals.to_vec(),
        }
    }

    /// `T u` (length of `u`; zero in the translation entries past `#V`).
    pub(super) fn apply(&self, u: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; u.len()];
        for (v, (ring, &(t1, t2, n, r, g))) in self.rings.iter().zip(&self.frames).enumerate() {
            let k = ring.len() as f64;
            let (mut d1, mut d2) = ([0.0; 3], [0.0; 3]);
            for (j, &w) in ring.iter().enumerate() {
                let a = 2.0 * std::f64::consts::PI * j as f64 / k;
                let m = self.normals[w];
                for c in 0..3 {
                    d1[c] += a.cos() * u[w] * m[c];
                    d2[c] += a.sin() * u[w] * m[c];
                }
            }
            let a = crate::vec3::cross(d1, t2);
            let b = crate::vec3::cross(t1, d2);
            let dn = [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
            let ndn = dotv(&n, &dn);
            out[v] = (0..3).map(|c| (dn[c] - n[c] * ndn) * g[c]).sum::<f64>() / r;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::icosphere;

    /// Taylor test of [`NormalTurning`]: for the step `d_j = u_j n_j` on a bumpy level-2
    /// icosphere, `Σ_i g_iᵀ (n_i(x + h d) − n_i(x)) − h (T u)` has a first-order
    /// remainder ∝ h² (observed order 2 ± 0.1 over h = 1e-2 … 1.25e-3), where the
    /// remainder without `T u` is ∝ h.
    #[test]
    fn normal_turning_is_the_derivative_of_the_limit_normals() {
        let (mesh, mut x) = icosphere(2).unwrap();
        for (i, p) in x.iter_mut().enumerate() {
            let s = 1.0 + 0.1 * (1.7 * i as f64).sin() + 0.05 * p[2] * p[0];
            p.iter_mut().for_each(|c| *c *= s);
        }
        let nv = x.len();
        let normals = limit_normals(&mesh, &x);
        let g: Vec<f64> = (0..3 * nv).map(|k| (0.37 * k as f64).cos()).collect();
        let u: Vec<f64> = (0..nv).map(|i| 0.3 + (0.91 * i as f64).sin()).collect();
        let op = NormalTurning::new(&mesh, &x, &normals, &g);
        let tu = op.apply(&u);
        let lin: f64 = tu.iter().sum();
        let contracted = |h: f64| -> f64 {
            let xh: Vec<[f64; 3]> = (0..nv)
                .map(|i| std::array::from_fn(|c| x[i][c] + h * u[i] * normals[i][c]))
                .collect();
            let nh = limit_normals(&mesh, &xh);
            (0..nv)
                .map(|i| {
                    (0..3)
                        .map(|c| g[3 * i + c] * (nh[i][c] - normals[i][c]))
                        .sum::<f64>()
                })
                .sum()
        };
        let hs = [1e-2, 5e-3, 2.5e-3, 1.25e-3];
        let r: Vec<f64> = hs
            .iter()
            .map(|&h| (contracted(h) - h * lin).abs())
            .collect();
        let r0: Vec<f64> = hs.iter().map(|&h| contracted(h).abs()).collect();
        for k in 1..hs.len() {
            let order = (r[k - 1] / r[k]).log2();
            assert!(
                (order - 2.0).abs() < 0.1,
                "order {order} at h = {}: {r:?}",
                hs[k]
            );
            let order0 = (r0[k - 1] / r0[k]).log2();
            assert!((order0 - 1.0).abs() < 0.1, "order without T u {order0}");
        }
    }
}
