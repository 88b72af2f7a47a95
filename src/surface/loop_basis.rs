//! Loop subdivision (Loop 1987) and exact evaluation of its limit surface.
//!
//! * Regular faces (three vertices of valence 6): the limit surface over the face is the
//!   quartic three-direction box spline on the 12 control points of the face's one-ring
//!   (Stam 1998, appendix; Cirak, Ortiz & Schröder 2000, Eq. (12)),
//!   `x(s¹, s²) = Σ_{j<12} N_j(s¹, s²) x_j`, parameters on the unit triangle
//!   `s¹, s² ≥ 0, s¹ + s² ≤ 1` with vertex 0 at (0, 0), vertex 1 at (1, 0), vertex 2 at (0, 1).
//!   The control points are ordered by their lattice coordinates in [`REGULAR_LATTICE`]
//!   (`(i, j)` is the point `p0 + i (p1 − p0) + j (p2 − p0)` of the regular triangular grid).
//!   The 12 quartic polynomials are obtained once, exactly, from Loop's own masks: the limit
//!   values (limit mask ½ x + (1/12) Σ neighbours) at the 15 vertices of the twice-subdivided
//!   triangle determine a quartic (see [`box_spline`]).
//! * Faces with extraordinary vertices (any valence 3..=12, any number of them): exact
//!   evaluation by subdividing the face's neighbourhood with Loop's masks until the
//!   sub-triangle containing the point is regular, then evaluating the box spline there
//!   with the parameter map `s ↦ 2s − c` (or `1 − 2s` for the central child) and the chain
//!   rule (first derivatives × (±2)ˡ, second × 4ˡ after ℓ steps). This is the
//!   subdivide-until-regular form of Stam's evaluation; no approximation is made. The stencil
//!   of a face is its one-ring of faces (N + 6 points for one vertex of valence N).
//!
//! Loop's masks: a vertex of valence k moves to `(1 − kβ_k) x + β_k Σ x_j`,
//! `β_k = (1/k)(5/8 − (3/8 + ¼ cos(2π/k))²)`; an edge point is `⅜(a + b) + ⅛(c + d)`.
//! Limit position: `x^∞ = (1 − kχ_k) x + χ_k Σ x_j`, `χ_k = 1 / (3/(8β_k) + k)`.

use super::mesh::{cross, dot, Mesh};
use crate::error::{Error, Result};
use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::OnceLock;

/// Lattice coordinates of the 12 control points of a regular patch, in the order used by
/// every regular stencil (vertex 0, 1, 2 of the face first).
pub const REGULAR_LATTICE: [(i32, i32); 12] = [
    (0, 0),
    (1, 0),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (0, -1),
    (1, -1),
    (2, -1),
    (2, 0),
    (1, 1),
    (0, 2),
    (-1, 2),
];

/// Exponents `(a, b)` of the 15 monomials `(s¹)^a (s²)^b`, `a + b ≤ 4`.
pub const MONOMIALS: [(usize, usize); 15] = [
    (0, 0),
    (1, 0),
    (0, 1),
    (2, 0),
    (1, 1),
    (0, 2),
    (3, 0),
    (2, 1),
    (1, 2),
    (0, 3),
    (4, 0),
    (3, 1),
    (2, 2),
    (1, 3),
    (0, 4),
];

/// Number of derivative slots: value, ∂₁, ∂₂, ∂₁₁, ∂₁₂, ∂₂₂.
pub const SLOTS: usize = 6;

/// Loop's vertex weight `β_k = (1/k)(5/8 − (3/8 + ¼ cos(2π/k))²)` (Loop 1987).
pub fn loop_beta(k: usize) -> f64 {
    let kf = k as f64;
    let c = 3.0 / 8.0 + 0.25 * (2.0 * PI / kf).cos();
    (5.0 / 8.0 - c * c) / kf
}

/// Limit-position weights `(1 − kχ_k, χ_k)`, `χ_k = 1/(3/(8β_k) + k)`: the limit point of a
/// vertex of valence k is `(1 − kχ_k) x + χ_k Σ_{j<k} x_j`.
pub fn limit_position_weights(k: usize) -> (f64, f64) {
    let chi = 1.0 / (3.0 / (8.0 * loop_beta(k)) + k as f64);
    (1.0 - k as f64 * chi, chi)
}

/// The limit-position stencil of vertex `v`: `(vertex, weight)` pairs, `v` first, then its
/// one-ring in counter-clockwise order. Weights sum to 1.
pub fn limit_position_stencil(mesh: &Mesh, v: usize) -> Vec<(usize, f64)> {
    let ring = mesh.ring(v);
    let (c, chi) = limit_position_weights(ring.len());
    let mut s = Vec::with_capacity(ring.len() + 1);
    s.push((v, c));
    s.extend(ring.iter().map(|&w| (w, chi)));
    s
}

/// Limit positions `#V × 3` of all vertices.
pub fn limit_positions(mesh: &Mesh, positions: &[[f64; 3]]) -> Vec<[f64; 3]> {
    (0..mesh.n_vertices())
        .map(|v| {
            let mut p = [0.0; 3];
            for (w, c) in limit_position_stencil(mesh, v) {
                for d in 0..3 {
                    p[d] += c * positions[w][d];
                }
            }
            p
        })
        .collect()
}

/// Unit outward limit normals `#V × 3` of all vertices: `t₁ × t₂ / |t₁ × t₂|` with the limit
/// tangents `t₁ = Σ_j cos(2πj/k) x_j`, `t₂ = Σ_j sin(2πj/k) x_j` over the counter-clockwise
/// one-ring (Loop 1987; Hoppe et al. 1994).
pub fn limit_normals(mesh: &Mesh, positions: &[[f64; 3]]) -> Vec<[f64; 3]> {
    (0..mesh.n_vertices())
        .map(|v| {
            let ring = mesh.ring(v);
            let k = ring.len() as f64;
            let mut t1 = [0.0; 3];
            let mut t2 = [0.0; 3];
            for (j, &w) in ring.iter().enumerate() {
                let a = 2.0 * PI * j as f64 / k;
                for d in 0..3 {
                    t1[d] += a.cos() * positions[w][d];
                    t2[d] += a.sin() * positions[w][d];
                }
            }
            let n = cross(t1, t2);
            let r = dot(n, n).sqrt();
            [n[0] / r, n[1] / r, n[2] / r]
        })
        .collect()
}

/// The limit-position operator as a sparse `#V × #V` matrix `L` (`x^∞ = L x` per coordinate).
pub fn limit_position_matrix(mesh: &Mesh) -> faer::sparse::SparseColMat<usize, f64> {
    let mut t = Vec::new();
    for v in 0..mesh.n_vertices() {
        for (w, c) in limit_position_stencil(mesh, v) {
            t.push(faer::sparse::Triplet::new(v, w, c));
        }
    }
    faer::sparse::SparseColMat::try_new_from_triplets(mesh.n_vertices(), mesh.n_vertices(), &t)
        .expect("limit stencil indices are in range")
}

/// Control points `#V × 3` whose limit positions are `targets` (`#V × 3`): solves
/// `L x = targets` by Richardson iteration `x ← x + (targets − L x)` (the eigenvalues of `L`
/// lie in (0, 1], ≥ ¼ on regular regions), to a residual below `1e-15 · max|target|`.
pub fn fit_limit_positions(mesh: &Mesh, targets: &[[f64; 3]]) -> Result<Vec<[f64; 3]>> {
    if targets.len() != mesh.n_vertices() {
        return Err(Error::Mesh(format!(
            "{} targets for a mesh of {} vertices",
            targets.len(),
            mesh.n_vertices()
        )));
    }
    let scale = targets
        .iter()
        .flat_map(|p| p.iter())
        .fold(0.0f64, |m, x| m.max(x.abs()))
        .max(1e-300);
    let mut x = targets.to_vec();
    for _ in 0..2000 {
        let lx = limit_positions(mesh, &x);
        let mut res = 0.0f64;
        for v in 0..x.len() {
            for d in 0..3 {
                let r = targets[v][d] - lx[v][d];
                res = res.max(r.abs());
                x[v][d] += r;
            }
        }
        if res <= 1e-15 * scale {
            return Ok(x);
        }
    }
    Err(Error::Mesh(
        "the limit-position system did not converge (valences out of range?)".into(),
    ))
}

/// One step of Loop subdivision of a whole control mesh (Loop 1987): the result has the
/// same limit surface, `#V + #E` vertices and `4#F` faces. Old vertices keep their indices;
/// face `f` becomes faces `4f..4f+4` (corners 0, 1, 2, centre).
pub fn loop_subdivide(mesh: &Mesh, positions: &[[f64; 3]]) -> Result<(Mesh, Vec<[f64; 3]>)> {
    let mut pos: Vec<[f64; 3]> = (0..mesh.n_vertices())
        .map(|v| {
            let ring = mesh.ring(v);
            let beta = loop_beta(ring.len());
            let c = 1.0 - ring.len() as f64 * beta;
            let mut p = [0.0; 3];
            for d in 0..3 {
                p[d] =
                    c * positions[v][d] + beta * ring.iter().map(|&w| positions[w][d]).sum::<f64>();
            }
            p
        })
        .collect();
    let mut mid: HashMap<(usize, usize), usize> = HashMap::new();
    let mut faces = Vec::with_capacity(4 * mesh.n_faces());
    for f in mesh.faces() {
        let mut m = [0usize; 3];
        for e in 0..3 {
            let (a, b) = (f[e], f[(e + 1) % 3]);
            let k = if a < b { (a, b) } else { (b, a) };
            m[e] = *mid.entry(k).or_insert_with(|| {
                let c = mesh
                    .face_of_edge(a, b)
                    .map(|fi| third(mesh.faces()[fi], a, b));
                let d = mesh
                    .face_of_edge(b, a)
                    .map(|fi| third(mesh.faces()[fi], a, b));
                let (c, d) = (c.unwrap_or(a), d.unwrap_or(b));
                let mut p = [0.0; 3];
                for k in 0..3 {
                    p[k] = 0.375 * (positions[a][k] + positions[b][k])
                        + 0.125 * (positions[c][k] + positions[d][k]);
                }
                pos.push(p);
                pos.len() - 1
            });
        }
        faces.push([f[0], m[0], m[2]]);
        faces.push([m[0], f[1], m[1]]);
        faces.push([m[2], m[1], f[2]]);
        faces.push([m[1], m[2], m[0]]);
    }
    let fine = Mesh::new(pos.len(), faces)?;
    Ok((fine, pos))
}

fn third(f: [usize; 3], a: usize, b: usize) -> usize {
    f.iter().copied().find(|&x| x != a && x != b).unwrap_or(a)
}

// ---------------------------------------------------------------------------------------
// Box spline.

/// Monomial values and derivatives at `(s1, s2)`: `out[slot][m]`.
fn monomials(s1: f64, s2: f64) -> [[f64; 15]; SLOTS] {
    let mut p1 = [1.0; 5];
    let mut p2 = [1.0; 5];
    for i in 1..5 {
        p1[i] = p1[i - 1] * s1;
        p2[i] = p2[i - 1] * s2;
    }
    let pw = |p: &[f64; 5], e: isize| if e < 0 { 0.0 } else { p[e as usize] };
    let mut out = [[0.0; 15]; SLOTS];
    for (m, &(a, b)) in MONOMIALS.iter().enumerate() {
        let (ai, bi) = (a as isize, b as isize);
        let (af, bf) = (a as f64, b as f64);
        out[0][m] = pw(&p1, ai) * pw(&p2, bi);
        out[1][m] = af * pw(&p1, ai - 1) * pw(&p2, bi);
        out[2][m] = bf * pw(&p1, ai) * pw(&p2, bi - 1);
        out[3][m] = af * (af - 1.0) * pw(&p1, ai - 2) * pw(&p2, bi);
        out[4][m] = af * bf * pw(&p1, ai - 1) * pw(&p2, bi - 1);
        out[5][m] = bf * (bf - 1.0) * pw(&p1, ai) * pw(&p2, bi - 2);
    }
    out
}

/// Coefficients `c[j][m]` of the 12 box-spline basis functions in the monomials
/// [`MONOMIALS`]: `N_j(s) = Σ_m c[j][m] (s¹)^a (s²)^b`.
///
/// Derived once from the subdivision masks themselves: a hexagonal patch of the regular
/// lattice carrying the indicator of control point j is subdivided twice; the limit values
/// at the 15 level-2 vertices of the face determine the quartic exactly. (For instance
/// `N` of lattice point (−1, 0) is `(u⁴ + 2u³s²)/12` with `u = 1 − s¹ − s²`, as in
/// Stam 1998.)
pub fn box_spline() -> &'static [[f64; 15]; 12] {
    static COEF: OnceLock<[[f64; 15]; 12]> = OnceLock::new();
    COEF.get_or_init(fit_box_spline)
}

fn fit_box_spline() -> [[f64; 15]; 12] {
    const R: i32 = 4;
    let inside = |i: i32, j: i32| i.abs() <= R && j.abs() <= R && (i + j).abs() <= R;
    let mut index = HashMap::new();
    let mut lm = LocalMesh::default();
    for i in -R..=R {
        for j in -R..=R {
            if inside(i, j) {
                index.insert((i, j), lm.w.len());
                let mut w = vec![0.0; 12];
                if let Some(p) = REGULAR_LATTICE.iter().position(|&q| q == (i, j)) {
                    w[p] = 1.0;
                }
                lm.w.push(w);
                lm.exact.push(true);
                lm.pos.push([i as f64, j as f64]);
            }
        }
    }
    for i in -R..=R {
        for j in -R..=R {
            let tri = [
                [(i, j), (i + 1, j), (i, j + 1)],
                [(i + 1, j), (i + 1, j + 1), (i, j + 1)],
            ];
            for t in tri {
                if t.iter().all(|&(a, b)| inside(a, b)) {
                    lm.faces.push([index[&t[0]], index[&t[1]], index[&t[2]]]);
                }
            }
        }
    }
    lm.build();
    let fine = lm.subdivide().0.subdivide().0;
    let (c6, chi6) = limit_position_weights(6);
    let mut rows = Vec::new();
    let mut vals = Vec::new();
    for v in 0..fine.w.len() {
        let [x, y] = fine.pos[v];
        if x >= -1e-12 && y >= -1e-12 && x + y <= 1.0 + 1e-12 {
            let ring = fine.ring_from(v, None).expect("interior lattice vertex");
            assert!(ring.len() == 6 && fine.exact[v] && ring.iter().all(|&r| fine.exact[r]));
            let mut val = [0.0; 12];
            for j in 0..12 {
                val[j] = c6 * fine.w[v][j] + chi6 * ring.iter().map(|&r| fine.w[r][j]).sum::<f64>();
            }
            rows.push(monomials(x, y)[0]);
            vals.push(val);
        }
    }
    assert_eq!(rows.len(), 15);
    let m = nalgebra::DMatrix::from_fn(15, 15, |r, c| rows[r][c]);
    let b = nalgebra::DMatrix::from_fn(15, 12, |r, c| vals[r][c]);
    let sol = m
        .lu()
        .solve(&b)
        .expect("monomial collocation on 15 points is regular");
    let mut coef = [[0.0; 15]; 12];
    for j in 0..12 {
        for k in 0..15 {
            coef[j][k] = sol[(k, j)];
        }
    }
    coef
}

/// The 12 box-spline functions and their derivatives at `(s1, s2)`: `out[slot][j]`, slots
/// value, ∂₁, ∂₂, ∂₁₁, ∂₁₂, ∂₂₂ (control points in [`REGULAR_LATTICE`] order).
pub fn box_spline_eval(s1: f64, s2: f64) -> [[f64; 12]; SLOTS] {
    let c = box_spline();
    let mono = monomials(s1, s2);
    let mut out = [[0.0; 12]; SLOTS];
    for q in 0..SLOTS {
        for j in 0..12 {
            let mut acc = 0.0;
            for m in 0..15 {
                acc += c[j][m] * mono[q][m];
            }
            out[q][j] = acc;
        }
    }
    out
}

/// The 12 control points of face `(p0, p1, p2)` in [`REGULAR_LATTICE`] order, if the three
/// vertices have valence 6; `ring_from(v, start)` gives the counter-clockwise ring of `v`
/// starting at `start` (`None` if not closed).
fn regular_stencil_with(
    face: [usize; 3],
    ring_from: impl Fn(usize, usize) -> Option<Vec<usize>>,
) -> Option<[usize; 12]> {
    let [p0, p1, p2] = face;
    let r = ring_from(p0, p1)?;
    let q = ring_from(p1, p2)?;
    let t = ring_from(p2, p0)?;
    if r.len() != 6 || q.len() != 6 || t.len() != 6 {
        return None;
    }
    Some([
        p0, p1, p2, r[2], r[3], r[4], r[5], q[3], q[4], q[5], t[3], t[4],
    ])
}

/// Regular stencil of a face of the global mesh (`None` unless all three valences are 6).
pub fn regular_stencil(mesh: &Mesh, f: usize) -> Option<[usize; 12]> {
    regular_stencil_with(mesh.faces()[f], |v, s| mesh.ring_from(v, s))
}

// ---------------------------------------------------------------------------------------
// Local patch with exactness tracking.

/// A small patch of a (subdivided) control mesh: every vertex carries its weights over the
/// original stencil and whether it equals the true subdivided vertex (`exact`: its whole
/// neighbourhood was available when it was computed).
#[derive(Debug, Clone, Default)]
struct LocalMesh {
    w: Vec<Vec<f64>>,
    exact: Vec<bool>,
    pos: Vec<[f64; 2]>,
    faces: Vec<[usize; 3]>,
    /// Directed edge (a, b) → third vertex c of the face (a, b, c).
    next: HashMap<(usize, usize), usize>,
}

impl LocalMesh {
    fn build(&mut self) {
        self.next.clear();
        for f in &self.faces {
            for e in 0..3 {
                self.next.insert((f[e], f[(e + 1) % 3]), f[(e + 2) % 3]);
            }
        }
    }

    /// Closed counter-clockwise ring of `v` starting at `start` (any neighbour if `None`).
    fn ring_from(&self, v: usize, start: Option<usize>) -> Option<Vec<usize>> {
        let start = match start {
            Some(s) => s,
            None => {
                let f = self.faces.iter().find(|f| f.contains(&v))?;
                let p = f.iter().position(|&x| x == v)?;
                f[(p + 1) % 3]
            }
        };
        let mut ring = vec![start];
        let mut cur = start;
        loop {
            let nx = *self.next.get(&(v, cur))?;
            if nx == start {
                return Some(ring);
            }
            ring.push(nx);
            cur = nx;
            if ring.len() > 64 {
                return None;
            }
        }
    }

    /// One Loop step. Returns the fine patch and, per coarse face, its children
    /// `[corner 0, corner 1, corner 2, centre]` (vertex orders as in the module docs).
    fn subdivide(&self) -> (LocalMesh, Vec<[usize; 4]>) {
        let nv = self.w.len();
        let m = self.w.first().map_or(0, |w| w.len());
        let mut fine = LocalMesh::default();
        let has_pos = !self.pos.is_empty();
        for v in 0..nv {
            let ring = self.ring_from(v, None);
            match ring {
                Some(r) if self.exact[v] && r.iter().all(|&x| self.exact[x]) => {
                    let beta = loop_beta(r.len());
                    let c = 1.0 - r.len() as f64 * beta;
                    let mut w: Vec<f64> = self.w[v].iter().map(|x| c * x).collect();
                    for &x in &r {
                        for (wi, xi) in w.iter_mut().zip(&self.w[x]) {
                            *wi += beta * xi;
                        }
                    }
                    fine.w.push(w);
                    fine.exact.push(true);
                }
                _ => {
                    fine.w.push(self.w[v].clone());
                    fine.exact.push(false);
                }
            }
            if has_pos {
                fine.pos.push(self.pos[v]);
            }
        }
        let mut mid: HashMap<(usize, usize), usize> = HashMap::new();
        let mut children = Vec::with_capacity(self.faces.len());
        let mut faces = Vec::with_capacity(self.faces.len() * 4);
        for f in &self.faces {
            let mut mm = [0usize; 3];
            for e in 0..3 {
                let (a, b) = (f[e], f[(e + 1) % 3]);
                let k = if a < b { (a, b) } else { (b, a) };
                mm[e] = *mid.entry(k).or_insert_with(|| {
                    let c = self.next.get(&(a, b)).copied();
                    let d = self.next.get(&(b, a)).copied();
                    let mut w = vec![0.0; m];
                    let exact;
                    match (c, d) {
                        (Some(c), Some(d)) => {
                            for i in 0..m {
                                w[i] = 0.375 * (self.w[a][i] + self.w[b][i])
                                    + 0.125 * (self.w[c][i] + self.w[d][i]);
                            }
                            exact =
                                self.exact[a] && self.exact[b] && self.exact[c] && self.exact[d];
                        }
                        _ => {
                            for i in 0..m {
                                w[i] = 0.5 * (self.w[a][i] + self.w[b][i]);
                            }
                            exact = false;
                        }
                    }
                    fine.w.push(w);
                    fine.exact.push(exact);
                    if has_pos {
                        let (pa, pb) = (self.pos[a], self.pos[b]);
                        fine.pos
                            .push([0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])]);
                    }
                    fine.w.len() - 1
                });
            }
            let [m01, m12, m20] = mm;
            let base = faces.len();
            faces.push([f[0], m01, m20]);
            faces.push([m01, f[1], m12]);
            faces.push([m20, m12, f[2]]);
            faces.push([m12, m20, m01]);
            children.push([base, base + 1, base + 2, base + 3]);
        }
        fine.faces = faces;
        fine.build();
        (fine, children)
    }

    /// Keeps the faces incident to the vertices within two face-rings of face `t`
    /// (three layers of faces around it). Returns the patch and the new index of `t`.
    fn crop(&self, t: usize) -> (LocalMesh, usize) {
        let nv = self.w.len();
        let mut vf: Vec<Vec<usize>> = vec![Vec::new(); nv];
        for (fi, f) in self.faces.iter().enumerate() {
            for &v in f {
                vf[v].push(fi);
            }
        }
        let mut inset = vec![false; nv];
        for &v in &self.faces[t] {
            inset[v] = true;
        }
        for _ in 0..2 {
            let cur: Vec<usize> = (0..nv).filter(|&v| inset[v]).collect();
            for v in cur {
                for &fi in &vf[v] {
                    for &x in &self.faces[fi] {
                        inset[x] = true;
                    }
                }
            }
        }
        let mut keep = vec![false; self.faces.len()];
        for v in 0..nv {
            if inset[v] {
                for &fi in &vf[v] {
                    keep[fi] = true;
                }
            }
        }
        let mut map = vec![usize::MAX; nv];
        let mut out = LocalMesh::default();
        let mut new_t = 0;
        for (fi, f) in self.faces.iter().enumerate() {
            if !keep[fi] {
                continue;
            }
            let mut g = [0usize; 3];
            for (k, &v) in f.iter().enumerate() {
                if map[v] == usize::MAX {
                    map[v] = out.w.len();
                    out.w.push(self.w[v].clone());
                    out.exact.push(self.exact[v]);
                    if !self.pos.is_empty() {
                        out.pos.push(self.pos[v]);
                    }
                }
                g[k] = map[v];
            }
            if fi == t {
                new_t = out.faces.len();
            }
            out.faces.push(g);
        }
        out.build();
        (out, new_t)
    }
}

/// Evaluates the points `(index, s¹, s², derivative factor)` lying in face `t` of the local
/// patch `lm`: box spline if the face is regular and exact, else one subdivision step and
/// recursion into the children (points sharing a child share its subdivision).
fn descend(
    lm: &LocalMesh,
    t: usize,
    pts: Vec<(usize, f64, f64, f64)>,
    level: usize,
    n: usize,
    f: usize,
    values: &mut [f64],
) -> Result<()> {
    let st = regular_stencil_with(lm.faces[t], |v, s| lm.ring_from(v, Some(s)));
    if let Some(st) = st.filter(|st| st.iter().all(|&x| lm.exact[x])) {
        for &(pi, s1, s2, f1) in &pts {
            let b = box_spline_eval(s1, s2);
            let fac = [1.0, f1, f1, f1 * f1, f1 * f1, f1 * f1];
            for q in 0..SLOTS {
                let out = &mut values[(pi * SLOTS + q) * n..(pi * SLOTS + q + 1) * n];
                for (j, &x) in st.iter().enumerate() {
                    let c = b[q][j] * fac[q];
                    for (k, wk) in lm.w[x].iter().enumerate() {
                        if k < n {
                            out[k] += c * wk;
                        } else if wk.abs() > 1e-12 {
                            return Err(Error::Mesh(format!(
                                "internal: face {f} depends on a control point outside its one-ring"
                            )));
                        }
                    }
                }
            }
        }
        return Ok(());
    }
    if level >= MAX_SUBDIVISION_DEPTH {
        let (_, s1, s2, _) = pts[0];
        return Err(Error::Mesh(format!(
            "face {f}: point near ({s1}, {s2}) of a sub-patch lies at an extraordinary vertex; the limit surface is evaluated at interior points only"
        )));
    }
    let (fine, ch) = lm.subdivide();
    let mut groups: [Vec<(usize, f64, f64, f64)>; 4] = Default::default();
    for (pi, s1, s2, f1) in pts {
        if s1 + s2 <= 0.5 {
            groups[0].push((pi, 2.0 * s1, 2.0 * s2, 2.0 * f1));
        } else if s1 >= 0.5 {
            groups[1].push((pi, 2.0 * s1 - 1.0, 2.0 * s2, 2.0 * f1));
        } else if s2 >= 0.5 {
            groups[2].push((pi, 2.0 * s1, 2.0 * s2 - 1.0, 2.0 * f1));
        } else {
            groups[3].push((pi, 1.0 - 2.0 * s1, 1.0 - 2.0 * s2, -2.0 * f1));
        }
    }
    for (c, g) in groups.into_iter().enumerate() {
        if !g.is_empty() {
            let (cropped, nt) = fine.crop(ch[t][c]);
            descend(&cropped, nt, g, level + 1, n, f, values)?;
        }
    }
    Ok(())
}

/// Basis functions of one face of a control mesh at given parameter points.
#[derive(Debug, Clone)]
pub struct FaceBasis {
    /// Global vertex indices of the stencil (`n` of them: 12 for a regular face, N + 6 at
    /// one extraordinary vertex of valence N).
    pub stencil: Vec<usize>,
    /// `values[(p · SLOTS + slot) · n + j]`: slot (value, ∂₁, ∂₂, ∂₁₁, ∂₁₂, ∂₂₂) of basis
    /// function j at point p.
    pub values: Vec<f64>,
}

/// Largest number of subdivision steps taken to reach a regular sub-patch.
pub const MAX_SUBDIVISION_DEPTH: usize = 48;

/// Exact basis functions (and derivatives) of face `f` at `points` (`#P × 2` parameters
/// `(s¹, s²)` in the unit triangle; interior points, or any point of a regular face).
pub fn face_basis(mesh: &Mesh, f: usize, points: &[[f64; 2]]) -> Result<FaceBasis> {
    face_basis_impl(mesh, f, points, false)
}

/// [`face_basis`] always by the subdivide-until-regular path, even on regular faces (a
/// reference for tests: it must reproduce the box spline there).
pub fn face_basis_by_subdivision(mesh: &Mesh, f: usize, points: &[[f64; 2]]) -> Result<FaceBasis> {
    face_basis_impl(mesh, f, points, true)
}

fn face_basis_impl(mesh: &Mesh, f: usize, points: &[[f64; 2]], force: bool) -> Result<FaceBasis> {
    if let Some(st) = regular_stencil(mesh, f).filter(|_| !force) {
        let mut values = Vec::with_capacity(points.len() * SLOTS * 12);
        for p in points {
            let b = box_spline_eval(p[0], p[1]);
            for row in &b {
                values.extend_from_slice(row);
            }
        }
        return Ok(FaceBasis {
            stencil: st.to_vec(),
            values,
        });
    }
    let face = mesh.faces()[f];
    // Stencil: the face's vertices and their one-rings (V1); local patch: faces around V2.
    let mut stencil: Vec<usize> = face.to_vec();
    for &v in &face {
        for &w in mesh.ring(v) {
            if !stencil.contains(&w) {
                stencil.push(w);
            }
        }
    }
    let mut v2 = stencil.clone();
    for &v in &stencil {
        for &w in mesh.ring(v) {
            if !v2.contains(&w) {
                v2.push(w);
            }
        }
    }
    let mut lfaces: Vec<usize> = Vec::new();
    for &v in &v2 {
        for &fi in mesh.ring_faces(v) {
            lfaces.push(fi);
        }
    }
    lfaces.sort_unstable();
    lfaces.dedup();
    let mut map: HashMap<usize, usize> = HashMap::new();
    let mut verts: Vec<usize> = stencil.clone();
    for (i, &v) in stencil.iter().enumerate() {
        map.insert(v, i);
    }
    for &fi in &lfaces {
        for &v in &mesh.faces()[fi] {
            map.entry(v).or_insert_with(|| {
                verts.push(v);
                verts.len() - 1
            });
        }
    }
    let m = verts.len();
    let mut lm = LocalMesh::default();
    for i in 0..m {
        let mut w = vec![0.0; m];
        w[i] = 1.0;
        lm.w.push(w);
        lm.exact.push(true);
    }
    let mut t0 = 0;
    for &fi in &lfaces {
        let g = mesh.faces()[fi];
        if fi == f {
            t0 = lm.faces.len();
        }
        lm.faces.push([map[&g[0]], map[&g[1]], map[&g[2]]]);
    }
    lm.build();
    let n = stencil.len();
    let mut values = vec![0.0; points.len() * SLOTS * n];
    let pts: Vec<(usize, f64, f64, f64)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| (i, p[0], p[1], 1.0))
        .collect();
    descend(&lm, t0, pts, 0, n, f, &mut values)?;
    Ok(FaceBasis { stencil, values })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_spline_partition_of_unity_and_vertex_mask() {
        for &(s1, s2) in &[(0.0, 0.0), (0.2, 0.3), (0.7, 0.1), (0.0, 1.0)] {
            let b = box_spline_eval(s1, s2);
            let sum: f64 = b[0].iter().sum();
            assert!((sum - 1.0).abs() < 1e-14);
            for q in 1..SLOTS {
                assert!(b[q].iter().sum::<f64>().abs() < 1e-12);
            }
            // Linear precision: Σ N_j (i_j, j_j) = (s1, s2).
            let x: f64 = (0..12).map(|j| b[0][j] * REGULAR_LATTICE[j].0 as f64).sum();
            let y: f64 = (0..12).map(|j| b[0][j] * REGULAR_LATTICE[j].1 as f64).sum();
            assert!((x - s1).abs() < 1e-14 && (y - s2).abs() < 1e-14);
        }
        let b = box_spline_eval(0.0, 0.0);
        assert!((b[0][0] - 0.5).abs() < 1e-14);
        for j in 1..7 {
            assert!((b[0][j] - 1.0 / 12.0).abs() < 1e-14, "{j}: {}", b[0][j]);
        }
        for j in 7..12 {
            assert!(b[0][j].abs() < 1e-14);
        }
        // Stam's N for lattice point (−1, 0): (u⁴ + 2u³ s²)/12.
        let (s1, s2) = (0.3, 0.25);
        let u: f64 = 1.0 - s1 - s2;
        let b = box_spline_eval(s1, s2);
        assert!((b[0][4] - (u.powi(4) + 2.0 * u.powi(3) * s2) / 12.0).abs() < 1e-14);
    }
}
