//! Limit-surface geometry at quadrature points (Cirak, Ortiz & Schröder 2000, §2).
//!
//! With `x(s¹, s²) = Σ_j N_j(s) x_j` over a face's stencil:
//! tangents `a_α = ∂_α x`, second derivatives `a_αβ = ∂_α∂_β x`, normal
//! `n = a₁ × a₂ / |a₁ × a₂|` (outward for counter-clockwise faces), metric `g_αβ = a_α·a_β`,
//! area element `dA = |a₁ × a₂| ds¹ds²`, second fundamental form `b_αβ = a_αβ·n`,
//! mean curvature `H = −½ g^{αβ} b_αβ` (H = +1/r on a sphere of radius r, docs/conventions.md §1) and
//! Gaussian curvature `K = det b / det g`.

use super::loop_basis::{face_basis, SLOTS};
use super::mesh::{cross, dot, Mesh};
use super::quadrature::{adaptive_points, Rule};
use crate::error::Result;
use rayon::prelude::*;
use std::fmt;

/// The local jet of the limit surface at a point: `[x, a₁, a₂, a₁₁, a₁₂, a₂₂]`, each a
/// 3-vector (the 18 variables every energy integrand depends on).
pub type Jet = [[f64; 3]; SLOTS];

/// Geometry of the limit surface at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointGeometry {
    /// Position x.
    pub x: [f64; 3],
    /// Tangents a₁, a₂.
    pub a: [[f64; 3]; 2],
    /// Second derivatives a₁₁, a₁₂, a₂₂.
    pub aa: [[f64; 3]; 3],
    /// Unit outward normal.
    pub n: [f64; 3],
    /// Metric g_αβ.
    pub metric: [[f64; 2]; 2],
    /// Area element |a₁ × a₂| (per unit parameter area).
    pub jacobian: f64,
    /// Mean curvature H = −½ g^{αβ}(a_αβ·n).
    pub h: f64,
    /// Gaussian curvature K = det(b)/det(g).
    pub k: f64,
}

/// Geometry from a jet.
pub fn point_geometry(jet: &Jet) -> PointGeometry {
    let [x, a1, a2, a11, a12, a22] = *jet;
    let c = cross(a1, a2);
    let j = dot(c, c).sqrt();
    let n = [c[0] / j, c[1] / j, c[2] / j];
    let g11 = dot(a1, a1);
    let g12 = dot(a1, a2);
    let g22 = dot(a2, a2);
    let det = g11 * g22 - g12 * g12;
    let (b11, b12, b22) = (dot(a11, n), dot(a12, n), dot(a22, n));
    let h = -0.5 * (g22 * b11 - 2.0 * g12 * b12 + g11 * b22) / det;
    let k = (b11 * b22 - b12 * b12) / det;
    PointGeometry {
        x,
        a: [a1, a2],
        aa: [a11, a12, a22],
        n,
        metric: [[g11, g12], [g12, g22]],
        jacobian: j,
        h,
        k,
    }
}

/// Something worth knowing about an input mesh that does not stop the computation.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub enum Warning {
    /// A vertex of valence 3 or ≥ 7: the curvature of the Loop limit surface is unbounded
    /// there (adaptive quadrature is used around it).
    SingularCurvature {
        /// The vertex.
        vertex: usize,
        /// Its valence.
        valence: usize,
    },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::SingularCurvature { vertex, valence } => write!(
                f,
                "vertex {vertex} has valence {valence}: the limit surface's curvature is unbounded there (adaptive quadrature used)"
            ),
        }
    }
}

/// Quadrature settings.
#[derive(Debug, Clone, PartialEq)]
pub struct QuadratureSpec {
    /// Rule applied on every face (or sub-triangle). Default: [`Rule::strang_fix6`].
    pub rule: Rule,
    /// Levels of geometric refinement towards vertices of valence 4 and 5, where the limit
    /// surface is smooth but its parameterisation is not polynomial (the area element behaves
    /// like a power `r^α`, α ≠ 0, of the distance to the vertex). Default 4.
    pub extraordinary_depth: usize,
    /// Levels of geometric refinement towards vertices of valence 3 or ≥ 7 (unbounded
    /// curvature). Default 8. Keep it ≤ 12: a point ℓ levels deep is evaluated on a
    /// sub-patch whose derivatives are scaled by 2^ℓ (second by 4^ℓ), and cancellation
    /// then costs about 0.6·ℓ digits of the second derivatives.
    pub singular_depth: usize,
}

impl Default for QuadratureSpec {
    fn default() -> Self {
        QuadratureSpec {
            rule: Rule::strang_fix6(),
            extraordinary_depth: 4,
            singular_depth: 8,
        }
    }
}

/// Basis values of a face (or of all regular faces) at its quadrature points.
#[derive(Debug, Clone)]
pub struct BasisTable {
    /// Stencil size n.
    pub n: usize,
    /// Quadrature weights (parameter measure; multiply by |a₁ × a₂|), `#Q`.
    pub weights: Vec<f64>,
    /// `values[(q · SLOTS + slot) · n + j]`.
    pub values: Vec<f64>,
    /// The same values in blocks of [`BLOCK`] points, transposed so that one stencil point's
    /// values for all slots and points of a block are contiguous:
    /// `blocked[((b · n + j) · SLOTS + slot) · BLOCK + k]` for point `q = b·BLOCK + k`
    /// (zero past the last point). The jets of a block are then axpy's over contiguous
    /// rows (vectorised, no horizontal sums).
    pub blocked: Vec<f64>,
}

/// Points per block of [`BasisTable::blocked`].
pub const BLOCK: usize = 6;

impl BasisTable {
    /// `p` with column `j` of `self` equal to column `p[j]` of `other` to rounding (1e-12 of
    /// the largest value), and bitwise equal weights: the same table for a stencil in
    /// another order (faces at vertices of the same valence, the vertex at the same corner;
    /// their tables are computed along different paths and differ at the 1e-13 level).
    fn permutation_to(&self, other: &BasisTable) -> Option<Vec<usize>> {
        let n = self.n;
        if n != other.n
            || self.weights.len() != other.weights.len()
            || self
                .weights
                .iter()
                .zip(&other.weights)
                .any(|(a, b)| a.to_bits() != b.to_bits())
        {
            return None;
        }
        let rows = self.values.len() / n;
        let big = self.values.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let tol = 1e-12 * big;
        let col_eq = |j: usize, k: usize| {
            (0..rows).all(|r| (self.values[r * n + j] - other.values[r * n + k]).abs() <= tol)
        };
        let mut perm = Vec::with_capacity(n);
        let mut taken = vec![false; n];
        for j in 0..n {
            let k = (0..n).find(|&k| !taken[k] && col_eq(j, k))?;
            taken[k] = true;
            perm.push(k);
        }
        Some(perm)
    }

    /// A table from its point-major values (builds the blocked layout).
    pub fn new(n: usize, weights: Vec<f64>, values: Vec<f64>) -> BasisTable {
        let nq = weights.len();
        assert_eq!(values.len(), nq * SLOTS * n, "basis table size");
        let nb = nq.div_ceil(BLOCK);
        let mut blocked = vec![0.0; nb * n * SLOTS * BLOCK];
        for q in 0..nq {
            let (b, k) = (q / BLOCK, q % BLOCK);
            for s in 0..SLOTS {
                for j in 0..n {
                    blocked[((b * n + j) * SLOTS + s) * BLOCK + k] =
                        values[(q * SLOTS + s) * n + j];
                }
            }
        }
        BasisTable {
            n,
            weights,
            values,
            blocked,
        }
    }
}

/// The discretised limit surface of a control mesh: per face its stencil and the basis
/// functions at its quadrature points. Depends on connectivity only; build once per mesh.
#[derive(Debug, Clone)]
pub struct Discretization {
    n_vertices: usize,
    offsets: Vec<usize>,
    stencils: Vec<usize>,
    face_table: Vec<usize>,
    tables: Vec<BasisTable>,
    warnings: Vec<Warning>,
}

impl Discretization {
    /// Precomputes the stencils and basis tables of `mesh` for the quadrature `spec`.
    pub fn new(mesh: &Mesh, spec: &QuadratureSpec) -> Result<Discretization> {
        Discretization::build(mesh, spec, true)
    }

    /// [`Discretization::new`]; `share`: faces with the same table up to their stencil order
    /// share one.
    fn build(mesh: &Mesh, spec: &QuadratureSpec, share: bool) -> Result<Discretization> {
        let singular_v: Vec<bool> = (0..mesh.n_vertices())
            .map(|v| {
                let k = mesh.valence(v);
                k == 3 || k >= 7
            })
            .collect();
        let warnings = (0..mesh.n_vertices())
            .filter(|&v| singular_v[v])
            .map(|v| Warning::SingularCurvature {
                vertex: v,
                valence: mesh.valence(v),
            })
            .collect();
        let regular = {
            let mut values = Vec::new();
            for p in &spec.rule.points {
                let b = super::loop_basis::box_spline_eval(p[0], p[1]);
                for row in &b {
                    values.extend_from_slice(row);
                }
            }
            BasisTable::new(12, spec.rule.weights.clone(), values)
        };
        let per_face: Vec<Result<(Vec<usize>, Option<BasisTable>)>> = (0..mesh.n_faces())
            .into_par_iter()
            .map(|f| {
                if let Some(st) = super::loop_basis::regular_stencil(mesh, f) {
                    return Ok((st.to_vec(), None));
                }
                let fv = mesh.faces()[f];
                let depth = |v: usize| match mesh.valence(v) {
                    6 => 0,
                    _ if singular_v[v] => spec.singular_depth,
                    _ => spec.extraordinary_depth,
                };
                let (pts, ws) =
                    adaptive_points(&spec.rule, [depth(fv[0]), depth(fv[1]), depth(fv[2])]);
                let fb = face_basis(mesh, f, &pts)?;
                let n = fb.stencil.len();
                Ok((fb.stencil, Some(BasisTable::new(n, ws, fb.values))))
            })
            .collect();
        let mut offsets = vec![0];
        let mut stencils = Vec::new();
        let mut face_table = Vec::with_capacity(mesh.n_faces());
        let mut tables = vec![regular];
        for r in per_face {
            let (st, table) = r?;
            stencils.extend_from_slice(&st);
            offsets.push(stencils.len());
            match table {
                None => face_table.push(0),
                Some(t) => {
                    // faces with the same local structure (valence, corner) have the same
                    // table up to the order of their stencil: share it, the stencil
                    // reordered (fewer bytes streamed per evaluation)
                    let shared = tables
                        .iter()
                        .enumerate()
                        .skip(1)
                        .filter(|_| share)
                        .find_map(|(i, u)| t.permutation_to(u).map(|p| (i, p)));
                    match shared {
                        Some((i, perm)) => {
                            let k = stencils.len() - st.len();
                            for (slot, &p) in perm.iter().enumerate() {
                                stencils[k + p] = st[slot];
                            }
                            face_table.push(i);
                        }
                        None => {
                            face_table.push(tables.len());
                            tables.push(t);
                        }
                    }
                }
            }
        }
        Ok(Discretization {
            n_vertices: mesh.n_vertices(),
            offsets,
            stencils,
            face_table,
            tables,
            warnings,
        })
    }

    /// Number of control vertices.
    pub fn n_vertices(&self) -> usize {
        self.n_vertices
    }

    /// Number of faces.
    pub fn n_faces(&self) -> usize {
        self.face_table.len()
    }

    /// Stencil (global control-vertex indices) of face `f`.
    pub fn stencil(&self, f: usize) -> &[usize] {
        &self.stencils[self.offsets[f]..self.offsets[f + 1]]
    }

    /// Number of distinct basis tables (the regular one first; faces at extraordinary
    /// vertices with the same local structure share theirs).
    pub fn n_tables(&self) -> usize {
        self.tables.len()
    }

    /// Basis table of face `f`.
    pub fn table(&self, f: usize) -> &BasisTable {
        &self.tables[self.face_table[f]]
    }

    /// Warnings about the mesh (vertices of valence 3 or ≥ 7).
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }

    /// Gathers the stencil positions of face `f` (`n × 3`) relative to the face's origin,
    /// its first stencil point, which it returns (see [`jet_from`]).
    pub fn gather(&self, f: usize, positions: &[[f64; 3]], out: &mut Vec<[f64; 3]>) -> [f64; 3] {
        let st = self.stencil(f);
        let o = positions[st[0]];
        out.clear();
        out.extend(st.iter().map(|&v| {
            let p = positions[v];
            [p[0] - o[0], p[1] - o[1], p[2] - o[2]]
        }));
        o
    }

    /// Jets at the quadrature points of face `f`, with their weights, from the stencil
    /// positions `local` relative to `origin` ([`Self::gather`]):
    /// calls `visit(q, weight, basis rows [slot][n], &jet)` for every point.
    pub fn for_each_point(
        &self,
        f: usize,
        local: &[[f64; 3]],
        origin: [f64; 3],
        mut visit: impl FnMut(usize, f64, &[f64], &Jet),
    ) {
        let t = self.table(f);
        let n = t.n;
        for (q, &w) in t.weights.iter().enumerate() {
            let rows = &t.values[q * SLOTS * n..(q + 1) * SLOTS * n];
            let jet = jet_from(rows, n, local, origin);
            visit(q, w, rows, &jet);
        }
    }

    /// Geometry at every quadrature point: `(face, weight, geometry)` in face order.
    pub fn point_geometries(&self, positions: &[[f64; 3]]) -> Vec<(usize, f64, PointGeometry)> {
        let mut out = Vec::new();
        self.for_each_geometry(positions, |f, w, g| out.push((f, w, *g)));
        out
    }

    /// Calls `visit(face, weight, geometry)` at every quadrature point, in face order.
    pub fn for_each_geometry(
        &self,
        positions: &[[f64; 3]],
        mut visit: impl FnMut(usize, f64, &PointGeometry),
    ) {
        let mut local = Vec::new();
        for f in 0..self.n_faces() {
            let o = self.gather(f, positions, &mut local);
            self.for_each_point(f, &local, o, |_, w, _, jet| {
                visit(f, w, &point_geometry(jet))
            });
        }
    }
}

/// Jet from basis rows (`SLOTS × n`) and stencil positions (`n × 3`) relative to `origin`:
/// `jet_s = Σ_j N_sj (x_j − o)`, plus `o` in the position slot (the value rows sum to 1, the
/// derivative rows to 0). The rounding error of a derivative is then on the scale of the
/// stencil, not of `|x|` (as in the assembly's kernels, `crate::terms::assembly`). Absolute
/// positions with a zero origin give the same jet up to that rounding.
#[inline]
pub fn jet_from(rows: &[f64], n: usize, local: &[[f64; 3]], origin: [f64; 3]) -> Jet {
    let mut jet = [[0.0; 3]; SLOTS];
    for (q, jq) in jet.iter_mut().enumerate() {
        let r = &rows[q * n..(q + 1) * n];
        let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
        for (j, &nj) in r.iter().enumerate() {
            let p = local[j];
            a += nj * p[0];
            b += nj * p[1];
            c += nj * p[2];
        }
        *jq = [a, b, c];
    }
    for c in 0..3 {
        jet[0][c] += origin[c];
    }
    jet
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::icosphere;

    /// Shared tables (stencils reordered) give the same limit surface as one table per face.
    #[test]
    fn shared_basis_tables_give_the_same_jets() {
        let (mesh, mut x) = icosphere(2).unwrap();
        for (i, p) in x.iter_mut().enumerate() {
            let t = i as f64;
            p[0] *= 1.0 + 0.1 * (1.7 * t).sin();
            p[2] *= 1.0 + 0.1 * (0.3 * t).cos();
        }
        let spec = QuadratureSpec::default();
        let shared = Discretization::build(&mesh, &spec, true).unwrap();
        let own = Discretization::build(&mesh, &spec, false).unwrap();
        assert_eq!(shared.n_tables(), 4, "the regular table and one per corner");
        assert_eq!(own.n_tables(), 1 + 12 * 5);
        let (a, b) = (shared.point_geometries(&x), own.point_geometries(&x));
        assert_eq!(a.len(), b.len());
        for ((fa, wa, ga), (fb, wb, gb)) in a.iter().zip(&b) {
            assert_eq!((fa, wa.to_bits()), (fb, wb.to_bits()));
            for (p, q) in [(ga.x, gb.x), (ga.n, gb.n)] {
                for c in 0..3 {
                    assert!((p[c] - q[c]).abs() < 1e-12, "face {fa}");
                }
            }
            assert!(
                (ga.h - gb.h).abs() < 1e-10 * gb.h.abs().max(1.0),
                "face {fa}"
            );
            assert!(
                (ga.k - gb.k).abs() < 1e-10 * gb.k.abs().max(1.0),
                "face {fa}"
            );
        }
    }
}
