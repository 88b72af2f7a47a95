//! Self-contact rows against the smooth limit surface (issue 15; docs/conventions.md §7):
//! the distance of a fine limit point p of one sheet to the Loop limit surface of the
//! other, at its closest point `S_f(s*)` on control face f; and the pair rows of
//! [`pair_row`], where p slides on its own sheet as well (the closest pair of two convex
//! sheets, which lies between the fine points; not yet rows of the solve, docs §7).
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

/// One row: fine point p against the limit surface of control face `face` at `s`; or, for
/// a pair row ([`pair_row`]), the closest pair of two facing sheets, the point of side 1
/// sliding on its own sheet too (`own`).
#[derive(Debug, Clone)]
pub struct SmoothRow {
    /// The fine point (side 1; for a pair row the fine vertex of side 1's face nearest to
    /// its point, which keys the row's multiplier).
    pub point: usize,
    /// The control face of the closest point (side 2).
    pub face: usize,
    /// Its parameters.
    pub s: [f64; 2],
    /// A pair row: side 1's control face and parameters (None: side 1 is the fine point).
    pub own: Option<(usize, [f64; 2])>,
    /// `|p − S(s)|`.
    pub distance: f64,
    /// `c = d − distance`.
    pub value: f64,
    /// `r = p − S(s)`.
    pub r: [f64; 3],
    /// Number of parameters z: 2 (s) or 4 (a pair row: side 1's t, then s).
    pub dims: usize,
    /// `r_a = ∂r/∂z_a` (the first `dims`).
    pub rs: [[f64; 3]; 4],
    /// `φ_zz⁻¹` (the leading `dims × dims` block).
    pub phi_ss_inv: [[f64; 4]; 4],
    /// `(control vertex, c_j, ∂c_j/∂z)`, merged by vertex.
    pub coef: Vec<(usize, f64, [f64; 4])>,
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

/// The point `q` of face `f` on its edge opposite corner `k`, in the face across that edge:
/// the neighbour face and the parameters there (None at a boundary).
fn across(mesh: &Mesh, f: usize, q: [f64; 2], k: usize) -> Option<(usize, [f64; 2])> {
    // the edge opposite corner k: from corner k+1 to corner k+2
    let verts = mesh.faces()[f];
    let (ia, ib) = ((k + 1) % 3, (k + 2) % 3);
    let (va, vb) = (verts[ia], verts[ib]);
    let bq = bary(q);
    let lam = (bq[ib] / (bq[ia] + bq[ib]).max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
    let g2 = mesh.face_of_edge(vb, va)?;
    let at = |v: usize| {
        let c = mesh.faces()[g2];
        CORNERS[c.iter().position(|&w| w == v).expect("shared edge")]
    };
    let (pa, pb) = (at(va), at(vb));
    Some((
        g2,
        [
            (1.0 - lam) * pa[0] + lam * pb[0],
            (1.0 - lam) * pa[1] + lam * pb[1],
        ],
    ))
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
    let (f, s) = walk_project(set, x, p, face, s0, &|g2| !set.near_control_face(point, g2));
    row_at(set, x, point, p, f, s, gap)
}

/// The closest point of the limit surface to `p` by Newton's method from face `face` at
/// `s0`, walking into neighbour faces that `allowed` admits (at most 8 times; else kept on
/// the edge): the face and parameters.
fn walk_project(
    set: &SelfContactSet,
    x: &[[f64; 3]],
    p: [f64; 3],
    face: usize,
    s0: [f64; 2],
    allowed: &dyn Fn(usize) -> bool,
) -> (usize, [f64; 2]) {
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
        match across(mesh, f, q, k).filter(|n| allowed(n.0)) {
            Some((g2, s2)) if walks < 8 => {
                walks += 1;
                f = g2;
                s = s2;
            }
            _ => {
                s = q;
                if t <= 0.0 {
                    break;
                }
            }
        }
    }
    (f, s)
}

/// The distance from `p` (a point of the limit surface standing for fine vertex `near`)
/// to the closest point of the limit surface found by Newton's method from control face
/// `face` at `s0`, walking only into faces distinct from `near`
/// ([`SelfContactSet::near_control_face`]): a distance between two points of the limit
/// surface, at least the smallest one between the two parts. None where the pair does
/// not face (the line between them more than 60° off the normal `np` at `p` or off the
/// surface normal at the point found — e.g. a walk stopped at the edge of `near`'s
/// neighbourhood, on `p`'s own sheet), or where the start face is not distinct from `near`.
pub fn distance_to_surface(
    set: &SelfContactSet,
    x: &[[f64; 3]],
    p: [f64; 3],
    np: [f64; 3],
    near: usize,
    face: usize,
    s0: [f64; 2],
) -> Option<f64> {
    if set.near_control_face(near, face) {
        return None;
    }
    let (f, s) = walk_project(set, x, p, face, s0, &|g2| !set.near_control_face(near, g2));
    let (st, b) = basis(set.control_mesh(), f, s);
    let sv = surface(&st, &b, x);
    let r = sub(p, sv[0]);
    let dist = dot(r, r).sqrt();
    let n = crate::vec3::cross(sv[1], sv[2]);
    let nn = dot(n, n).sqrt();
    let c = super::self_contact::FACING_COS * dist;
    (nn > 0.0 && dot(r, n).abs() >= c * nn && dot(r, np).abs() >= c * dot(np, np).sqrt())
        .then_some(dist)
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
        [0.0; 3],
        [0.0; 3],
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
        [pss[1][1] / det, -pss[0][1] / det, 0.0, 0.0],
        [-pss[1][0] / det, pss[0][0] / det, 0.0, 0.0],
        [0.0; 4],
        [0.0; 4],
    ];
    let mut coef: Vec<(usize, f64, [f64; 4])> = set
        .stencil(point)
        .iter()
        .map(|&(j, w)| (j, w, [0.0; 4]))
        .collect();
    subtract_basis(&mut coef, &st, &b, 0);
    SmoothRow {
        point,
        face: f,
        s,
        own: None,
        distance,
        value: gap - distance,
        r,
        dims: 2,
        rs,
        phi_ss_inv,
        coef,
    }
}

/// `c_j −= B_j`, `∂c_j/∂z_{at..at+2} −= ∂B_j/∂s` for the basis `(st, b)` of the other
/// sheet's face (merged by vertex, then sorted by vertex): the coefficients of `r = p −
/// S_f(s)` whose parameters s are z's slots `at`, `at + 1`.
fn subtract_basis(coef: &mut Vec<(usize, f64, [f64; 4])>, st: &[usize], b: &[[f64; 6]], at: usize) {
    for (&j, bj) in st.iter().zip(b) {
        match coef.iter_mut().find(|e| e.0 == j) {
            Some(e) => {
                e.1 -= bj[0];
                e.2[at] -= bj[1];
                e.2[at + 1] -= bj[2];
            }
            None => {
                let mut d = [0.0; 4];
                d[at] = -bj[1];
                d[at + 1] = -bj[2];
                coef.push((j, -bj[0], d));
            }
        }
    }
    coef.sort_unstable_by_key(|e| e.0);
}

/// Largest number of alternating projections of [`pair_row`].
const PAIR_ALTERNATIONS: usize = 8;

/// Largest number of Newton steps of [`pair_row`], and of faces they may walk into.
const PAIR_NEWTON: usize = 40;
const PAIR_WALKS: usize = 12;

/// Smallest `λ_min/λ_max` of `φ_zz` for which a pair row is a strict closest pair (a flat
/// contact, where every point of one sheet is as close as the next, is left to the rows of
/// the fine points).
const PAIR_CONDITION: f64 = 1e-6;

/// A pair row is made (beside its fine point's row) only where it is closer by this
/// fraction of the gap (two sheets sliding along each other gain nothing).
const PAIR_GAIN: f64 = 1e-6;

/// The closest pair of two facing sheets near `row` (fine point `row.point` against face
/// `row.face`): side 1 slides on its own sheet (faces near the fine point) and side 2 on
/// the other, by alternating projections and then Newton's method on `φ(t, s) = ½|S_g(t) −
/// S_f(s)|²` in all four parameters. None unless it converges to a strict minimum (`φ_zz`
/// positive definite, conditioned better than [`PAIR_CONDITION`]) closer than the row.
///
/// Why: the rows of the fine points see two convex sheets approaching (a closing neck)
/// O(h²κ) late — the closest pair lies between sample points — and a state they hold at
/// the gap is closer than d one subdivision finer. With `r = S_g(t) − S_f(s)`,
/// `c_j = B^g_j(t) − B^f_j(s)` the row's derivatives are those of the module docs with the
/// four parameters z = (t, s) in place of s.
pub fn pair_row(
    set: &SelfContactSet,
    x: &[[f64; 3]],
    row: &SmoothRow,
    gap: f64,
) -> Option<SmoothRow> {
    let point = row.point;
    let g0 = set.fine_mesh().ring_faces(point)[0] / 4;
    let t0 = set.fine_vertex_parameters(g0, point)?;
    pair_from(
        set,
        x,
        point,
        (g0, t0),
        (row.face, row.s),
        gap,
        row.distance - PAIR_GAIN * gap,
    )
}

/// Alternating projections between the two sheets from `(g, t)`, `(f, s)` (walking across
/// faces: side 1 among the faces near `point`, side 2 among the others), at most `n`, until
/// the distance stops decreasing.
#[allow(clippy::type_complexity)]
fn alternate(
    set: &SelfContactSet,
    x: &[[f64; 3]],
    point: usize,
    (mut g, mut t): (usize, [f64; 2]),
    (mut f, mut s): (usize, [f64; 2]),
    n: usize,
) -> ((usize, [f64; 2]), (usize, [f64; 2])) {
    let mesh = set.control_mesh();
    let own_ok = |g: usize| set.near_control_face(point, g);
    let other_ok = |g: usize| !set.near_control_face(point, g);
    let at = |g: usize, t: [f64; 2]| {
        let (st, b) = basis(mesh, g, t);
        surface(&st, &b, x)
    };
    let mut last = f64::INFINITY;
    for _ in 0..n {
        let q = at(f, s)[0];
        (g, t) = walk_project(set, x, q, g, t, &own_ok);
        let p = at(g, t)[0];
        (f, s) = walk_project(set, x, p, f, s, &other_ok);
        let q = at(f, s)[0];
        let d = dot(sub(p, q), sub(p, q)).sqrt();
        if last - d <= 1e-15 * d {
            break;
        }
        last = d;
    }
    ((g, t), (f, s))
}

/// The pair row of `row` at `x` re-found from `row`'s own closest pair by Newton's method
/// (a fine-point row: its projection, [`project`]); None if that pair is no longer a
/// strict closest pair. For the derivatives of a fixed set of rows (Taylor tests).
pub fn reproject(
    set: &SelfContactSet,
    x: &[[f64; 3]],
    row: &SmoothRow,
    p: [f64; 3],
    gap: f64,
) -> Option<SmoothRow> {
    match row.own {
        None => Some(project(set, x, row.point, p, row.face, row.s, gap)),
        Some(own) => pair_from(
            set,
            x,
            row.point,
            own,
            (row.face, row.s),
            gap,
            f64::INFINITY,
        ),
    }
}

/// Newton's method in z = (t, s) on `φ` from the pair `(g, t)`, `(f, s)` on those faces,
/// and the pair row there if it is a strict minimum closer than `below`.
fn pair_from(
    set: &SelfContactSet,
    x: &[[f64; 3]],
    point: usize,
    (g, t): (usize, [f64; 2]),
    (f, s): (usize, [f64; 2]),
    gap: f64,
    below: f64,
) -> Option<SmoothRow> {
    let mesh = set.control_mesh();
    let at = |g: usize, t: [f64; 2]| {
        let (st, b) = basis(mesh, g, t);
        surface(&st, &b, x)
    };
    // alternating projections (they walk across faces), then Newton in all four
    // parameters; a Newton step that leaves a face on either side is taken up to the edge
    // it crosses first and goes on in the face across (side 1 among the faces near the
    // point, side 2 among the others), as in the projections
    let ((mut g, mut t), (mut f, mut s)) =
        alternate(set, x, point, (g, t), (f, s), PAIR_ALTERNATIONS);
    let mut walks = 0;
    for _ in 0..PAIR_NEWTON {
        let (sg, sf) = (at(g, t), at(f, s));
        let (grad, hess, _) = pair_jet(&sg, &sf);
        let dz = solve4(&hess, &grad)?;
        let (dt, ds) = ([-dz[0], -dz[1]], [-dz[2], -dz[3]]);
        let out = |u: [f64; 2], du: [f64; 2]| {
            let bn = bary([u[0] + du[0], u[1] + du[1]]);
            (!bn.iter().all(|&c| c >= -1e-12)).then(|| first_crossing(bary(u), bn))
        };
        let (og, of) = (out(t, dt), out(s, ds));
        if og.is_none() && of.is_none() {
            t = [t[0] + dt[0], t[1] + dt[1]];
            s = [s[0] + ds[0], s[1] + ds[1]];
            if dz.iter().map(|v| v.abs()).sum::<f64>() < 1e-14 {
                break;
            }
            continue;
        }
        walks += 1;
        if walks > PAIR_WALKS {
            return None;
        }
        let tau = og.map_or(1.0, |o| o.0).min(of.map_or(1.0, |o| o.0));
        t = [t[0] + tau * dt[0], t[1] + tau * dt[1]];
        s = [s[0] + tau * ds[0], s[1] + tau * ds[1]];
        if let Some((_, k)) = og.filter(|o| o.0 <= tau) {
            (g, t) = across(mesh, g, t, k).filter(|n| set.near_control_face(point, n.0))?;
        }
        if let Some((_, k)) = of.filter(|o| o.0 <= tau) {
            (f, s) = across(mesh, f, s, k).filter(|n| !set.near_control_face(point, n.0))?;
        }
    }
    let (stg, bg) = basis(mesh, g, t);
    let (stf, bf) = basis(mesh, f, s);
    let (sg, sf) = (surface(&stg, &bg, x), surface(&stf, &bf, x));
    let (grad, hess, rs) = pair_jet(&sg, &sf);
    let r = sub(sg[0], sf[0]);
    let distance = dot(r, r).sqrt().max(f64::MIN_POSITIVE);
    let gn = grad.iter().map(|v| v * v).sum::<f64>().sqrt();
    let scale = dot(sg[1], sg[1]).max(dot(sf[1], sf[1])).sqrt();
    if gn > 1e-10 * scale * distance || distance >= below {
        return None;
    }
    // the pair must be distinct by the rows' own rule, seen from where side 1 ended (the
    // fine vertex of face g nearest to t): not only from the fine point it started at
    let own_vertex = (4 * g..4 * g + 4)
        .flat_map(|ff| set.fine_mesh().faces()[ff])
        .filter_map(|v| set.fine_vertex_parameters(g, v).map(|q| (v, q)))
        .min_by(|a, b| {
            let d = |q: [f64; 2]| (q[0] - t[0]).powi(2) + (q[1] - t[1]).powi(2);
            d(a.1).total_cmp(&d(b.1))
        })
        .map(|(v, _)| v)?;
    if set.near_control_face(own_vertex, f) {
        return None;
    }
    let hm = nalgebra::Matrix4::from_fn(|i, j| hess[i][j]);
    let eig = hm.symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    if lo.is_nan() || lo <= PAIR_CONDITION * hi {
        return None;
    }
    let inv = hm.try_inverse()?;
    let mut phi_ss_inv = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            phi_ss_inv[i][j] = inv[(i, j)];
        }
    }
    let mut coef: Vec<(usize, f64, [f64; 4])> = stg
        .iter()
        .zip(&bg)
        .map(|(&j, b)| (j, b[0], [b[1], b[2], 0.0, 0.0]))
        .collect();
    subtract_basis(&mut coef, &stf, &bf, 2);
    Some(SmoothRow {
        point: own_vertex,
        face: f,
        s,
        own: Some((g, t)),
        distance,
        value: gap - distance,
        r,
        dims: 4,
        rs,
        phi_ss_inv,
        coef,
    })
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `∇_z φ` and `φ_zz` of `φ = ½|S_g(t) − S_f(s)|²` from the two surface jets (z = (t, s)).
fn pair_jet(sg: &[[f64; 3]; 6], sf: &[[f64; 3]; 6]) -> ([f64; 4], [[f64; 4]; 4], [[f64; 3]; 4]) {
    let r = sub(sg[0], sf[0]);
    let rz = [
        sg[1],
        sg[2],
        [-sf[1][0], -sf[1][1], -sf[1][2]],
        [-sf[2][0], -sf[2][1], -sf[2][2]],
    ];
    // r_ab: within t the second derivatives of S_g, within s minus those of S_f, 0 across
    let second = |a: usize, b: usize| -> [f64; 3] {
        match (a < 2, b < 2) {
            (true, true) => sg[3 + a + b],
            (false, false) => {
                let v = sf[3 + (a - 2) + (b - 2)];
                [-v[0], -v[1], -v[2]]
            }
            _ => [0.0; 3],
        }
    };
    let mut grad = [0.0; 4];
    let mut hess = [[0.0; 4]; 4];
    for a in 0..4 {
        grad[a] = dot(rz[a], r);
        for b in 0..4 {
            hess[a][b] = dot(rz[a], rz[b]) + dot(r, second(a, b));
        }
    }
    (grad, hess, rz)
}

/// `H⁻¹ g` for a 4 × 4 matrix (None if singular).
fn solve4(h: &[[f64; 4]; 4], g: &[f64; 4]) -> Option<[f64; 4]> {
    let m = nalgebra::Matrix4::from_fn(|i, j| h[i][j]);
    let v = m.lu().solve(&nalgebra::Vector4::from_column_slice(g))?;
    Some([v[0], v[1], v[2], v[3]])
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
        let n = self.dims;
        let v: Vec<[[f64; 3]; 4]> = self
            .coef
            .iter()
            .map(|&(_, c, dc)| {
                let mut m = [[0.0; 3]; 4];
                for a in 0..n {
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
                        for a in 0..n {
                            for b in 0..n {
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
