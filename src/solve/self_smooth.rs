//! Self-contact rows against the smooth limit surface (issue 15; docs/conventions.md §7):
//! the distance of a fine limit point p of one sheet to the Loop limit surface of the
//! other, at its closest point `S_f(s*)` on control face f.
//!
//! Why not the proxy triangles of [`super::self_contact`]: the distance to a triangulated
//! surface has a gradient that jumps where the closest point passes a concave edge or
//! vertex (the medial axis reaches the surface there), and a flat contact has such edges
//! everywhere, so the optimality residual of a pressed state jumps by the row force over
//! the lumped area from one iterate to the next and Newton's method cannot converge. The
//! limit surface is C¹ (C² off the extraordinary vertices), and so is the distance to it
//! while the closest point is unique.
//!
//! **The distance and its derivatives.** With the stencils `p = Σ_j w_j x_j`,
//! `S_f(s) = Σ_j B_j(s) x_j` (Loop's basis on face f, [`crate::surface::face_basis`]) the
//! residual `r(s, x) = p − S_f(s) = Σ_j c_j(s) x_j` (`c_j = w_j − B_j`) and
//! `φ(s, x) = ½|r|²`. The closest point s* solves `φ_s = 0` (Newton in s, walking across
//! faces); `f(x) = φ(s*(x), x)` has (envelope theorem and implicit differentiation)
//!
//! ```text
//! ∇_{x_j} f = c_j r,        ∇²_{x_j x_k} f = c_j c_k I − Σ_ab V_ja (φ_ss⁻¹)_ab V_kbᵀ,
//! V_ja = ∂_a c_j r + c_j r_a,     φ_ss = r_aᵀ r_b + rᵀ r_ab,
//! ```
//!
//! and the row `c = d − dist`, `dist = √(2f)`:
//! `∇c = −∇f/dist`, `∇²c = −∇²f/dist + ∇f∇fᵀ/dist³`.

#![allow(clippy::needless_range_loop)] // index loops mirror the formulas (coordinates)

use super::self_contact::{bilinear, SelfContactSet};
use crate::surface::{face_basis, Mesh};

/// One row: fine point p against the limit surface of control face `face` at `s`.
#[derive(Debug, Clone)]
pub struct SmoothRow {
    /// The fine point (side 1).
    pub point: usize,
    /// The control face of the closest point (side 2).
    pub face: usize,
    /// Its parameters.
    pub s: [f64; 2],
    /// `|p − S(s)|`.
    pub distance: f64,
    /// `c = d − distance`.
    pub value: f64,
    /// `r = p − S(s)`.
    pub r: [f64; 3],
    /// `r_a = ∂r/∂s_a`.
    pub rs: [[f64; 3]; 2],
    /// `φ_ss⁻¹`.
    pub phi_ss_inv: [[f64; 2]; 2],
    /// `(control vertex, c_j, ∂c_j/∂s)`, merged by vertex.
    pub coef: Vec<(usize, f64, [f64; 2])>,
}

/// Loop's basis of face f at s: the stencil and, per stencil vertex, the value and the
/// five derivatives (∂₁, ∂₂, ∂₁₁, ∂₁₂, ∂₂₂). A point at an extraordinary corner is moved
/// inside by 1e-9 (the basis is evaluated at interior points there).
fn basis(mesh: &Mesh, f: usize, s: [f64; 2]) -> (Vec<usize>, Vec<[f64; 6]>) {
    let mut q = s;
    for attempt in 0..3 {
        if let Ok(b) = face_basis(mesh, f, &[q]) {
            let n = b.stencil.len();
            let vals = (0..n)
                .map(|j| {
                    let mut v = [0.0; 6];
                    for slot in 0..6 {
                        v[slot] = b.values[slot * n + j];
                    }
                    v
                })
                .collect();
            return (b.stencil, vals);
        }
        let t = 1e-9 * 10f64.powi(attempt);
        q = [(1.0 - 3.0 * t) * q[0] + t, (1.0 - 3.0 * t) * q[1] + t];
    }
    panic!(
        "face {f}: the limit surface cannot be evaluated near ({}, {})",
        s[0], s[1]
    );
}

/// `S, S₁, S₂, S₁₁, S₁₂, S₂₂` at control points `x`.
fn surface(stencil: &[usize], b: &[[f64; 6]], x: &[[f64; 3]]) -> [[f64; 3]; 6] {
    let mut out = [[0.0; 3]; 6];
    for (&j, bj) in stencil.iter().zip(b) {
        for slot in 0..6 {
            for k in 0..3 {
                out[slot][k] += bj[slot] * x[j][k];
            }
        }
    }
    out
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The barycentric coordinates of s in the parameter triangle (v₀, v₁, v₂).
fn bary(s: [f64; 2]) -> [f64; 3] {
    [1.0 - s[0] - s[1], s[0], s[1]]
}

/// Parameters of corner k of a face.
const CORNERS: [[f64; 2]; 3] = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];

/// The Newton step in s on `φ(s) = ½|p − S(s)|²` from the surface jet `sv` (S and its
/// derivatives at s); Gauss–Newton where φ's Hessian is not positive definite.
fn projection_step(sv: &[[f64; 3]; 6], p: [f64; 3]) -> [f64; 2] {
    let r = [p[0] - sv[0][0], p[1] - sv[0][1], p[2] - sv[0][2]];
    let g = [-dot(sv[1], r), -dot(sv[2], r)];
    let mut h = [
        [
            dot(sv[1], sv[1]) - dot(r, sv[3]),
            dot(sv[1], sv[2]) - dot(r, sv[4]),
        ],
        [0.0, dot(sv[2], sv[2]) - dot(r, sv[5])],
    ];
    h[1][0] = h[0][1];
    let mut det = h[0][0] * h[1][1] - h[0][1] * h[0][1];
    if !(h[0][0] > 0.0 && det > 0.0) {
        // not convex here: Gauss–Newton
        h = [
            [dot(sv[1], sv[1]), dot(sv[1], sv[2])],
            [dot(sv[1], sv[2]), dot(sv[2], sv[2])],
        ];
        det = h[0][0] * h[1][1] - h[0][1] * h[0][1];
    }
    [
        -(h[1][1] * g[0] - h[0][1] * g[1]) / det,
        -(-h[1][0] * g[0] + h[0][0] * g[1]) / det,
    ]
}

/// Where the segment from barycentric `b0` (inside) to `bn` (outside) first leaves the
/// triangle: the fraction t along it and the corner k whose coordinate reaches 0 (the exit
/// is through the edge opposite corner k).
fn first_crossing(b0: [f64; 3], bn: [f64; 3]) -> (f64, usize) {
    let db = [bn[0] - b0[0], bn[1] - b0[1], bn[2] - b0[2]];
    let (mut t, mut k) = (1.0f64, 0usize);
    for i in 0..3 {
        if db[i] < 0.0 {
            let ti = (-b0[i] / db[i]).max(0.0);
            if ti < t {
                t = ti;
                k = i;
            }
        }
    }
    (t, k)
}

/// The closest point of the limit surface to fine point `point` (at `p`), by Newton's
/// method on `φ(s) = ½|p − S_f(s)|²` from face `face` at `s0`, walking into the neighbour
/// face where an iterate leaves the triangle (at most 8 times, and never into a face that
/// is not distinct from the point: then kept on the edge).
pub fn project(
    set: &SelfContactSet,
    x: &[[f64; 3]],
    point: usize,
    p: [f64; 3],
    face: usize,
    s0: [f64; 2],
    gap: f64,
) -> SmoothRow {
    let mesh = set.control_mesh();
    let (mut f, mut s) = (face, s0);
    let mut walks = 0;
    for _ in 0..40 {
        let (st, b) = basis(mesh, f, s);
        let ds = projection_step(&surface(&st, &b, x), p);
        let next = [s[0] + ds[0], s[1] + ds[1]];
        let bn = bary(next);
        if bn.iter().all(|&c| c >= -1e-12) {
            s = next;
            if ds[0].abs() + ds[1].abs() < 1e-14 {
                break;
            }
            continue;
        }
        // the step leaves the triangle: where it crosses the boundary first
        let (t, k) = first_crossing(bary(s), bn);
        let q = [s[0] + t * ds[0], s[1] + t * ds[1]];
        // the edge opposite corner k: from corner k+1 to corner k+2
        let verts = mesh.faces()[f];
        let (ia, ib) = ((k + 1) % 3, (k + 2) % 3);
        let (va, vb) = (verts[ia], verts[ib]);
        let bq = bary(q);
        let lam = (bq[ib] / (bq[ia] + bq[ib]).max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
        let neighbour = mesh
            .face_of_edge(vb, va)
            .filter(|&g2| !set.near_control_face(point, g2));
        match neighbour {
            Some(g2) if walks < 8 => {
                walks += 1;
                let at = |v: usize| {
                    let c = mesh.faces()[g2];
                    CORNERS[c.iter().position(|&w| w == v).expect("shared edge")]
                };
                let (pa, pb) = (at(va), at(vb));
                f = g2;
                s = [
                    (1.0 - lam) * pa[0] + lam * pb[0],
                    (1.0 - lam) * pa[1] + lam * pb[1],
                ];
            }
            _ => {
                s = q;
                if t <= 0.0 {
                    break;
                }
            }
        }
    }
    row_at(set, x, point, p, f, s, gap)
}

/// The row of fine point `point` at face f, parameters s (the closest point).
pub fn row_at(
    set: &SelfContactSet,
    x: &[[f64; 3]],
    point: usize,
    p: [f64; 3],
    f: usize,
    s: [f64; 2],
    gap: f64,
) -> SmoothRow {
    let (st, b) = basis(set.control_mesh(), f, s);
    let sv = surface(&st, &b, x);
    let r = [p[0] - sv[0][0], p[1] - sv[0][1], p[2] - sv[0][2]];
    let distance = dot(r, r).sqrt().max(f64::MIN_POSITIVE);
    let rs = [
        [-sv[1][0], -sv[1][1], -sv[1][2]],
        [-sv[2][0], -sv[2][1], -sv[2][2]],
    ];
    let rss = [
        [-sv[3][0], -sv[3][1], -sv[3][2]],
        [-sv[4][0], -sv[4][1], -sv[4][2]],
        [-sv[5][0], -sv[5][1], -sv[5][2]],
    ];
    let pss = [
        [
            dot(rs[0], rs[0]) + dot(r, rss[0]),
            dot(rs[0], rs[1]) + dot(r, rss[1]),
        ],
        [
            dot(rs[0], rs[1]) + dot(r, rss[1]),
            dot(rs[1], rs[1]) + dot(r, rss[2]),
        ],
    ];
    let det = pss[0][0] * pss[1][1] - pss[0][1] * pss[1][0];
    let phi_ss_inv = [
        [pss[1][1] / det, -pss[0][1] / det],
        [-pss[1][0] / det, pss[0][0] / det],
    ];
    let mut coef: Vec<(usize, f64, [f64; 2])> = set
        .stencil(point)
        .iter()
        .map(|&(j, w)| (j, w, [0.0, 0.0]))
        .collect();
    for (&j, bj) in st.iter().zip(&b) {
        match coef.iter_mut().find(|e| e.0 == j) {
            Some(e) => {
                e.1 -= bj[0];
                e.2[0] -= bj[1];
                e.2[1] -= bj[2];
            }
            None => coef.push((j, -bj[0], [-bj[1], -bj[2]])),
        }
    }
    coef.sort_unstable_by_key(|e| e.0);
    SmoothRow {
        point,
        face: f,
        s,
        distance,
        value: gap - distance,
        r,
        rs,
        phi_ss_inv,
        coef,
    }
}

impl SmoothRow {
    /// `∇ₓ c = −c_j r / dist` per control vertex (sorted).
    pub fn gradient(&self) -> Vec<(usize, [f64; 3])> {
        let k = -1.0 / self.distance;
        self.coef
            .iter()
            .map(|&(j, c, _)| (j, [k * c * self.r[0], k * c * self.r[1], k * c * self.r[2]]))
            .collect()
    }

    /// Visits `∇²ₓ c` as 3 × 3 blocks `(i, j, B)` over every ordered pair of the row's
    /// control vertices (module docs).
    pub fn for_each_hessian_block(&self, mut visit: impl FnMut(usize, usize, [[f64; 3]; 3])) {
        let d = self.distance;
        let v: Vec<[[f64; 3]; 2]> = self
            .coef
            .iter()
            .map(|&(_, c, dc)| {
                let mut m = [[0.0; 3]; 2];
                for a in 0..2 {
                    for k in 0..3 {
                        m[a][k] = dc[a] * self.r[k] + c * self.rs[a][k];
                    }
                }
                m
            })
            .collect();
        for (i, &(vi, ci, _)) in self.coef.iter().enumerate() {
            for (j, &(vj, cj, _)) in self.coef.iter().enumerate() {
                let mut blk = [[0.0; 3]; 3];
                for p in 0..3 {
                    for q in 0..3 {
                        let mut f2 = if p == q { ci * cj } else { 0.0 };
                        for a in 0..2 {
                            for b in 0..2 {
                                f2 -= v[i][a][p] * self.phi_ss_inv[a][b] * v[j][b][q];
                            }
                        }
                        let gf = ci * self.r[p] * cj * self.r[q];
                        blk[p][q] = -f2 / d + gf / (d * d * d);
                    }
                }
                visit(vi, vj, blk);
            }
        }
    }

    /// `∇_u c` in the normal step space (`normals` per control vertex).
    pub fn normal_gradient(&self, normals: &[[f64; 3]]) -> Vec<(usize, f64)> {
        self.gradient()
            .into_iter()
            .map(|(j, g)| (j, dot(g, normals[j])))
            .collect()
    }

    /// Visits `∇²_u c` in the normal step space as entries `(i, j, n_iᵀ B n_j)`.
    pub fn for_each_normal_hessian(
        &self,
        normals: &[[f64; 3]],
        mut visit: impl FnMut(usize, usize, f64),
    ) {
        self.for_each_hessian_block(|i, j, b| visit(i, j, bilinear(normals[i], &b, normals[j])));
    }
}
