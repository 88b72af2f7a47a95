//! Proximity of triangle-mesh primitives (pure geometry; docs/conventions.md §7): squared
//! distances point–triangle and segment–segment with their distance types, exact gradients
//! (12-vectors) and Hessians (12 × 12) in the four points, a uniform-grid broad phase, and
//! conservative advancement along linear motions (continuous collision checking).
//!
//! **Layout.** The four points of a pair are `x = [x₀, x₁, x₂, x₃]`: point–triangle
//! `[p, t₀, t₁, t₂]`, segment–segment `[a₀, a₁, b₀, b₁]`; a gradient or Hessian index is
//! `3·point + coordinate`.
//!
//! **Distance types.** The closest points of a pair are `r = Σᵢ cᵢ(β) xᵢ` (first side
//! minus second side) with the parameters β of the closest feature: β = (u, v) on a face
//! (`c = (1, −(1−u−v), −u, −v)`), β = t on an edge, none at a vertex; for two segments
//! β = (s, t) in both interiors (`c = (1−s, s, −(1−t), −t)`), one parameter when an endpoint
//! is closest to the other segment, none for two endpoints. Parallel segments (sin² of the
//! angle ≤ [`PARALLEL_SIN2`]) have no unique interior pair; their distance is that of an
//! endpoint to the other segment, which is exact there (the minimum of a convex quadratic
//! over the square `[0, 1]²` is attained on its boundary when it is not unique).
//!
//! **Derivatives** (one formula for every type). With the squared distance
//! `D(x) = min_β f(x, β)`, `f = |r|²`, at the minimiser (interior of its type):
//! `∇ₓᵢ D = 2 cᵢ r` (envelope theorem) and
//! `∇²D = f_xx − f_xβ f_ββ⁻¹ f_βx` (implicit function theorem), where
//! `f_xᵢxⱼ = 2 cᵢ cⱼ I₃`, `f_ββ = 2 JᵀJ` with `J_a = ∂r/∂β_a = Σᵢ (∂cᵢ/∂β_a) xᵢ`, and
//! `f_xᵢβ_a = 2 (cᵢ J_a + (∂cᵢ/∂β_a) r)`. D is C¹ across type changes (the distance of two
//! convex sets) and C² inside each type, so Newton on it is well posed on each piece.

use crate::vec3::{cross, dot, sub};

/// Parallel threshold for two segments: `|e_a × e_b|² ≤ PARALLEL_SIN2 · |e_a|²|e_b|²`.
pub const PARALLEL_SIN2: f64 = 1e-10;

/// Which feature of the triangle `[t₀, t₁, t₂]` is closest to the point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PointTriangleRegion {
    /// The interior of the face (the projection lies inside).
    Face,
    /// The interior of edge k (`t_k t_{k+1 mod 3}`).
    Edge(u8),
    /// Corner k.
    Vertex(u8),
}

/// Which features of the segments `a = [x₀, x₁]`, `b = [x₂, x₃]` are closest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EdgeEdgeRegion {
    /// Interior points of both segments.
    Interior,
    /// Endpoint `endpoint` (0..4, an index into the four points) and the interior of the
    /// other segment.
    EndpointEdge {
        /// The endpoint (0, 1 of `a`; 2, 3 of `b`).
        endpoint: u8,
    },
    /// Endpoint `a` (0 or 1) and endpoint `b` (2 or 3).
    Endpoints {
        /// Endpoint of the first segment (0 or 1).
        a: u8,
        /// Endpoint of the second segment (2 or 3).
        b: u8,
    },
}

/// The closest points of a pair: `r = Σᵢ cᵢ xᵢ`, and `∂c/∂β_a` for its `m` parameters.
#[derive(Debug, Clone, Copy)]
pub struct Closest {
    /// Coefficients of the four points in `r` (first side positive, second negative; each
    /// side's magnitudes sum to 1: they are the barycentric weights of the closest points).
    pub c: [f64; 4],
    /// `∂cᵢ/∂β_a` for `a < m`.
    dc: [[f64; 4]; 2],
    /// Number of parameters (0, 1 or 2).
    m: usize,
}

/// A squared distance with its gradient and Hessian in the four points (module docs).
#[derive(Debug, Clone)]
pub struct DistanceJet {
    /// The squared distance D.
    pub value: f64,
    /// ∇D, index `3·point + coordinate`.
    pub gradient: [f64; 12],
    /// ∇²D (symmetric).
    pub hessian: [[f64; 12]; 12],
    /// The closest points' coefficients (`r = Σ cᵢ xᵢ`).
    pub closest: Closest,
}

fn lin(x: &[[f64; 3]; 4], c: &[f64; 4]) -> [f64; 3] {
    let mut r = [0.0; 3];
    for i in 0..4 {
        if c[i] != 0.0 {
            for k in 0..3 {
                r[k] += c[i] * x[i][k];
            }
        }
    }
    r
}

/// Closest points of point `x[p]` and segment `x[a] x[b]` (`p` on the first side when
/// `p_first`): clamped projection `t = (p − a)·(b − a)/|b − a|²`.
fn point_segment(x: &[[f64; 3]; 4], p: usize, a: usize, b: usize, p_first: bool) -> Closest {
    let e = sub(x[b], x[a]);
    let ee = dot(e, e);
    let t = if ee > 0.0 {
        dot(sub(x[p], x[a]), e) / ee
    } else {
        0.0
    };
    let s = if p_first { 1.0 } else { -1.0 };
    let mut c = [0.0; 4];
    let mut dc = [[0.0; 4]; 2];
    c[p] = s;
    let m = if t <= 0.0 {
        c[a] = -s;
        0
    } else if t >= 1.0 {
        c[b] = -s;
        0
    } else {
        c[a] = -s * (1.0 - t);
        c[b] = -s * t;
        dc[0][a] = s;
        dc[0][b] = -s;
        1
    };
    Closest { c, dc, m }
}

fn sq(r: [f64; 3]) -> f64 {
    dot(r, r)
}

/// Closest points of `p = x[0]` and the triangle `x[1..4]`, and the region.
pub fn point_triangle_closest(x: &[[f64; 3]; 4]) -> (Closest, PointTriangleRegion) {
    let e0 = sub(x[2], x[1]);
    let e1 = sub(x[3], x[1]);
    let w = sub(x[0], x[1]);
    let (a, b, c) = (dot(e0, e0), dot(e0, e1), dot(e1, e1));
    let det = a * c - b * b;
    if det > 1e-14 * a * c {
        let (r0, r1) = (dot(w, e0), dot(w, e1));
        let u = (c * r0 - b * r1) / det;
        let v = (a * r1 - b * r0) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 {
            let closest = Closest {
                c: [1.0, -(1.0 - u - v), -u, -v],
                dc: [[0.0, 1.0, -1.0, 0.0], [0.0, 1.0, 0.0, -1.0]],
                m: 2,
            };
            return (closest, PointTriangleRegion::Face);
        }
    }
    let mut best: Option<(f64, Closest, PointTriangleRegion)> = None;
    for k in 0..3u8 {
        let (ia, ib) = (1 + k as usize, 1 + (k as usize + 1) % 3);
        let cl = point_segment(x, 0, ia, ib, true);
        let d = sq(lin(x, &cl.c));
        let region = if cl.m == 1 {
            PointTriangleRegion::Edge(k)
        } else if cl.c[ia] != 0.0 {
            PointTriangleRegion::Vertex(k)
        } else {
            PointTriangleRegion::Vertex((k + 1) % 3)
        };
        if best.as_ref().is_none_or(|b| d < b.0) {
            best = Some((d, cl, region));
        }
    }
    let (_, cl, region) = best.expect("three edges");
    (cl, region)
}

/// Closest points of the segments `x[0] x[1]` and `x[2] x[3]`, and the region.
pub fn edge_edge_closest(x: &[[f64; 3]; 4]) -> (Closest, EdgeEdgeRegion) {
    let ea = sub(x[1], x[0]);
    let eb = sub(x[3], x[2]);
    let w = sub(x[0], x[2]);
    let (a, b, c) = (dot(ea, ea), dot(ea, eb), dot(eb, eb));
    let det = a * c - b * b;
    if det > PARALLEL_SIN2 * a * c {
        // r = w + s ea − t eb; normal equations [a −b; −b c][s t]ᵀ = [−w·ea, w·eb]ᵀ
        let (d, e) = (-dot(w, ea), dot(w, eb));
        let s = (c * d + b * e) / det;
        let t = (b * d + a * e) / det;
        if (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t) {
            let closest = Closest {
                c: [1.0 - s, s, -(1.0 - t), -t],
                dc: [[-1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0]],
                m: 2,
            };
            return (closest, EdgeEdgeRegion::Interior);
        }
    }
    let cands = [
        point_segment(x, 0, 2, 3, true),
        point_segment(x, 1, 2, 3, true),
        point_segment(x, 2, 0, 1, false),
        point_segment(x, 3, 0, 1, false),
    ];
    let mut best = 0;
    let mut best_d = f64::INFINITY;
    for (k, cl) in cands.iter().enumerate() {
        let d = sq(lin(x, &cl.c));
        if d < best_d {
            best_d = d;
            best = k;
        }
    }
    let cl = cands[best];
    let region = if cl.m == 1 {
        EdgeEdgeRegion::EndpointEdge {
            endpoint: best as u8,
        }
    } else {
        let a = if cl.c[0] != 0.0 { 0 } else { 1 };
        let b = if cl.c[2] != 0.0 { 2 } else { 3 };
        EdgeEdgeRegion::Endpoints { a, b }
    };
    (cl, region)
}

/// Squared distance of the pair with closest points `cl`.
pub fn closest_distance_sq(x: &[[f64; 3]; 4], cl: &Closest) -> f64 {
    sq(lin(x, &cl.c))
}

/// Squared distance from the point `x[0]` to the triangle `x[1..4]`, and its region.
pub fn point_triangle_distance_sq(x: &[[f64; 3]; 4]) -> (f64, PointTriangleRegion) {
    let (cl, region) = point_triangle_closest(x);
    (closest_distance_sq(x, &cl), region)
}

/// Squared distance between the segments `x[0] x[1]` and `x[2] x[3]`, and its region.
pub fn edge_edge_distance_sq(x: &[[f64; 3]; 4]) -> (f64, EdgeEdgeRegion) {
    let (cl, region) = edge_edge_closest(x);
    (closest_distance_sq(x, &cl), region)
}

/// Value, gradient and Hessian of the squared distance with closest points `cl` (module
/// docs: envelope and implicit-function formulas).
pub fn distance_jet(x: &[[f64; 3]; 4], cl: &Closest) -> DistanceJet {
    let r = lin(x, &cl.c);
    let mut gradient = [0.0; 12];
    for i in 0..4 {
        for k in 0..3 {
            gradient[3 * i + k] = 2.0 * cl.c[i] * r[k];
        }
    }
    let mut hessian = [[0.0; 12]; 12];
    for i in 0..4 {
        for j in 0..4 {
            let v = 2.0 * cl.c[i] * cl.c[j];
            for k in 0..3 {
                hessian[3 * i + k][3 * j + k] = v;
            }
        }
    }
    if cl.m > 0 {
        let jac: Vec<[f64; 3]> = (0..cl.m).map(|a| lin(x, &cl.dc[a])).collect();
        // G = 2 JᵀJ and its inverse (1×1 or 2×2)
        let mut g = [[0.0; 2]; 2];
        for a in 0..cl.m {
            for b in 0..cl.m {
                g[a][b] = 2.0 * dot(jac[a], jac[b]);
            }
        }
        let ginv = if cl.m == 1 {
            [[1.0 / g[0][0], 0.0], [0.0, 0.0]]
        } else {
            let det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
            [
                [g[1][1] / det, -g[0][1] / det],
                [-g[1][0] / det, g[0][0] / det],
            ]
        };
        // B[a][3i + k] = f_{x_i β_a}[k]
        let mut bm = [[0.0; 12]; 2];
        for a in 0..cl.m {
            for i in 0..4 {
                for k in 0..3 {
                    bm[a][3 * i + k] = 2.0 * (cl.c[i] * jac[a][k] + cl.dc[a][i] * r[k]);
                }
            }
        }
        for p in 0..12 {
            for q in 0..12 {
                let mut s = 0.0;
                for a in 0..cl.m {
                    for b in 0..cl.m {
                        s += bm[a][p] * ginv[a][b] * bm[b][q];
                    }
                }
                hessian[p][q] -= s;
            }
        }
    }
    DistanceJet {
        value: dot(r, r),
        gradient,
        hessian,
        closest: *cl,
    }
}

/// [`distance_jet`] of the point `x[0]` and the triangle `x[1..4]`.
pub fn point_triangle_jet(x: &[[f64; 3]; 4]) -> (DistanceJet, PointTriangleRegion) {
    let (cl, region) = point_triangle_closest(x);
    (distance_jet(x, &cl), region)
}

/// [`distance_jet`] of the segments `x[0] x[1]` and `x[2] x[3]`.
pub fn edge_edge_jet(x: &[[f64; 3]; 4]) -> (DistanceJet, EdgeEdgeRegion) {
    let (cl, region) = edge_edge_closest(x);
    (distance_jet(x, &cl), region)
}

/// The two kinds of primitive pairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PairKind {
    /// `[p, t₀, t₁, t₂]`.
    PointTriangle,
    /// `[a₀, a₁, b₀, b₁]`.
    EdgeEdge,
}

/// Squared distance of a pair of the given kind.
pub fn pair_distance_sq(kind: PairKind, x: &[[f64; 3]; 4]) -> f64 {
    match kind {
        PairKind::PointTriangle => point_triangle_distance_sq(x).0,
        PairKind::EdgeEdge => edge_edge_distance_sq(x).0,
    }
}

// ---------------------------------------------------------------------------------------
// Continuous collision checking.

/// Iteration cap of [`advance`] per pair (the returned step is safe whenever it stops).
pub const ADVANCE_ITERATIONS: usize = 200;

/// Conservative advancement (after Li, Kaufman & Jiang 2021, "Codimensional incremental
/// potential contact", additive CCD) of a pair moving as `xᵢ + α qᵢ`, α ∈ [0, α_max]: a
/// step α such that the distance stays ≥ `target` on all of [0, α], for a pair whose
/// distance at 0 exceeds `target`.
///
/// Bound: with q̄ the mean of the four displacements, the distance changes at most at the
/// rate `L = max_side₁ |qᵢ − q̄| + max_side₂ |qⱼ − q̄|` (the closest points are convex
/// combinations of each side's points, and the distance is 1-Lipschitz in their
/// difference). Each iteration moves `(dist − target)/L`, which cannot reach `target`.
/// Stops at α_max, when `dist − target ≤ tol · target` (then α is within a relative
/// `tol` of the first time the distance reaches `target` along a head-on approach), or
/// after [`ADVANCE_ITERATIONS`] iterations (then α is safe but may be short: a pair that
/// slides at a distance within a small fraction of `target` advances `(dist − target)/L`
/// per iteration).
pub fn advance(
    kind: PairKind,
    x: &[[f64; 3]; 4],
    q: &[[f64; 3]; 4],
    target: f64,
    alpha_max: f64,
    tol: f64,
) -> f64 {
    let mut mean = [0.0; 3];
    for qi in q {
        for k in 0..3 {
            mean[k] += 0.25 * qi[k];
        }
    }
    let (first, second) = match kind {
        PairKind::PointTriangle => (0..1, 1..4),
        PairKind::EdgeEdge => (0..2, 2..4),
    };
    let speed = |range: std::ops::Range<usize>| {
        range
            .map(|i| sq(sub(q[i], mean)).sqrt())
            .fold(0.0f64, f64::max)
    };
    let lip = speed(first) + speed(second);
    if lip == 0.0 {
        return alpha_max;
    }
    let at = |alpha: f64| -> f64 {
        let mut y = *x;
        for i in 0..4 {
            for k in 0..3 {
                y[i][k] += alpha * q[i][k];
            }
        }
        pair_distance_sq(kind, &y).sqrt()
    };
    let mut alpha = 0.0;
    let mut dist = at(0.0);
    if dist <= target {
        return 0.0;
    }
    for _ in 0..ADVANCE_ITERATIONS {
        let step = (dist - target) / lip;
        if alpha + step >= alpha_max {
            return alpha_max;
        }
        alpha += step;
        dist = at(alpha);
        if dist - target <= tol * target {
            break;
        }
    }
    alpha
}

// ---------------------------------------------------------------------------------------
// Broad phase.

/// An axis-aligned box `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub lo: [f64; 3],
    /// Upper corner.
    pub hi: [f64; 3],
}

impl Aabb {
    /// The box of `points`, grown by `margin` on every side.
    pub fn of(points: &[[f64; 3]], margin: f64) -> Aabb {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        for k in 0..3 {
            lo[k] -= margin;
            hi[k] += margin;
        }
        Aabb { lo, hi }
    }

    /// The boxes overlap (closed).
    pub fn overlaps(&self, o: &Aabb) -> bool {
        (0..3).all(|k| self.lo[k] <= o.hi[k] && o.lo[k] <= self.hi[k])
    }
}

/// Largest number of cells one box is entered in; larger boxes go to a list that every
/// query scans (a step that moves a few points far stays near linear).
const MAX_CELLS_PER_BOX: i64 = 512;

/// A uniform grid over boxes: each box is entered in the cells it covers (entries sorted
/// by cell key, one hash lookup per query cell). Queries return every box that overlaps
/// the query box (exactly: the cell test is followed by the box test).
#[derive(Debug, Clone)]
pub struct Grid {
    cell: f64,
    /// `(cell key, box)` sorted by key.
    entries: Vec<(u64, u32)>,
    /// Cell key → its range in `entries`.
    ranges: std::collections::HashMap<u64, (u32, u32)>,
    /// Boxes covering more than [`MAX_CELLS_PER_BOX`] cells.
    big: Vec<u32>,
    boxes: Vec<Aabb>,
}

fn cell_range(b: &Aabb, cell: f64) -> ([i64; 3], [i64; 3]) {
    let f = |x: f64| (x / cell).floor().clamp(-1e15, 1e15) as i64;
    (
        [f(b.lo[0]), f(b.lo[1]), f(b.lo[2])],
        [f(b.hi[0]), f(b.hi[1]), f(b.hi[2])],
    )
}

fn cell_count(lo: &[i64; 3], hi: &[i64; 3]) -> i64 {
    (0..3).fold(1i64, |n, k| n.saturating_mul(hi[k] - lo[k] + 1))
}

/// A 64-bit key of cell (i, j, k) (21 bits each; aliases only add candidates, which the
/// box test removes).
fn cell_key(i: i64, j: i64, k: i64) -> u64 {
    let m = (1u64 << 21) - 1;
    ((i as u64 & m) << 42) | ((j as u64 & m) << 21) | (k as u64 & m)
}

impl Grid {
    /// A grid of cell size `cell` (> 0) over `boxes`.
    pub fn new(boxes: Vec<Aabb>, cell: f64) -> Grid {
        let cell = if cell.is_finite() && cell > 0.0 {
            cell
        } else {
            1.0
        };
        let mut entries = Vec::with_capacity(2 * boxes.len());
        let mut big = Vec::new();
        for (id, b) in boxes.iter().enumerate() {
            let (lo, hi) = cell_range(b, cell);
            if cell_count(&lo, &hi) > MAX_CELLS_PER_BOX {
                big.push(id as u32);
                continue;
            }
            for i in lo[0]..=hi[0] {
                for j in lo[1]..=hi[1] {
                    for k in lo[2]..=hi[2] {
                        entries.push((cell_key(i, j, k), id as u32));
                    }
                }
            }
        }
        entries.sort_unstable();
        let mut ranges = std::collections::HashMap::new();
        let mut start = 0;
        while start < entries.len() {
            let key = entries[start].0;
            let mut end = start + 1;
            while end < entries.len() && entries[end].0 == key {
                end += 1;
            }
            ranges.insert(key, (start as u32, end as u32));
            start = end;
        }
        Grid {
            cell,
            entries,
            ranges,
            big,
            boxes,
        }
    }

    /// The boxes of the grid.
    pub fn boxes(&self) -> &[Aabb] {
        &self.boxes
    }

    /// Appends to `out` (cleared first) the ids of the boxes that overlap `b`, sorted and
    /// without repeats.
    pub fn query(&self, b: &Aabb, out: &mut Vec<u32>) {
        out.clear();
        let (lo, hi) = cell_range(b, self.cell);
        if cell_count(&lo, &hi) > MAX_CELLS_PER_BOX {
            out.extend(
                (0..self.boxes.len() as u32).filter(|&id| self.boxes[id as usize].overlaps(b)),
            );
            return;
        }
        for i in lo[0]..=hi[0] {
            for j in lo[1]..=hi[1] {
                for k in lo[2]..=hi[2] {
                    let Some(&(start, end)) = self.ranges.get(&cell_key(i, j, k)) else {
                        continue;
                    };
                    for e in &self.entries[start as usize..end as usize] {
                        if self.boxes[e.1 as usize].overlaps(b) {
                            out.push(e.1);
                        }
                    }
                }
            }
        }
        out.extend(
            self.big
                .iter()
                .copied()
                .filter(|&id| self.boxes[id as usize].overlaps(b)),
        );
        out.sort_unstable();
        out.dedup();
    }
}

/// The unit normal direction of the triangle `t` (`(t₁ − t₀) × (t₂ − t₀)`, unnormalised).
pub fn triangle_normal(t: &[[f64; 3]; 3]) -> [f64; 3] {
    cross(sub(t[1], t[0]), sub(t[2], t[0]))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Deterministic pseudo-random numbers in [−1, 1) (splitmix64); also the generator of
    /// the self-contact tests (`solve::self_contact`).
    pub(crate) struct Rng(pub(crate) u64);
    impl Rng {
        pub(crate) fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
        fn dir(&mut self) -> [[f64; 3]; 4] {
            let mut d = [[0.0; 3]; 4];
            for p in &mut d {
                for c in p.iter_mut() {
                    *c = self.next();
                }
            }
            d
        }
    }

    fn moved(x: &[[f64; 3]; 4], d: &[[f64; 3]; 4], h: f64) -> [[f64; 3]; 4] {
        let mut y = *x;
        for i in 0..4 {
            for k in 0..3 {
                y[i][k] += h * d[i][k];
            }
        }
        y
    }

    /// Observed orders of the first- and second-order Taylor remainders of `value` about
    /// `x` along `d`, with the jet `jet`; `None` for the second when the remainder is at
    /// rounding level (a quadratic D).
    fn taylor_orders(
        value: impl Fn(&[[f64; 3]; 4]) -> f64,
        jet: &DistanceJet,
        x: &[[f64; 3]; 4],
        d: &[[f64; 3]; 4],
    ) -> (f64, Option<f64>, [f64; 2], [f64; 2]) {
        let flat: Vec<f64> = d.iter().flat_map(|p| p.iter().copied()).collect();
        let g: f64 = (0..12).map(|i| jet.gradient[i] * flat[i]).sum();
        let mut hdd = 0.0;
        for i in 0..12 {
            for j in 0..12 {
                hdd += flat[i] * jet.hessian[i][j] * flat[j];
            }
        }
        let f0 = value(x);
        let rem = |h: f64| {
            let f = value(&moved(x, d, h));
            (
                (f - f0 - h * g).abs(),
                (f - f0 - h * g - 0.5 * h * h * hdd).abs(),
            )
        };
        let (h1, h2) = (2e-4, 1e-4);
        let (a1, a2) = rem(h1);
        let (b1, b2) = rem(h2);
        let o1 = (a1 / b1).ln() / (h1 / h2).ln();
        let o2 = if a2 < 1e-14 && b2 < 1e-14 {
            None
        } else {
            Some((a2 / b2).ln() / (h1 / h2).ln())
        };
        (o1, o2, [a1, b1], [a2, b2])
    }

    fn check_orders(name: &str, o: (f64, Option<f64>, [f64; 2], [f64; 2])) {
        assert!(
            (o.0 - 2.0).abs() < 0.15,
            "{name}: first-order remainder order {:.3} (remainders {:?}), expected 2",
            o.0,
            o.2
        );
        if let Some(o2) = o.1 {
            assert!(
                (o2 - 3.0).abs() < 0.25,
                "{name}: second-order remainder order {o2:.3} (remainders {:?}), expected 3",
                o.3
            );
        }
    }

    const TRI: [[f64; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.1, 0.0], [0.2, 0.9, 0.1]];

    fn pt(p: [f64; 3]) -> [[f64; 3]; 4] {
        [p, TRI[0], TRI[1], TRI[2]]
    }

    #[test]
    fn point_triangle_taylor_in_every_region() {
        let cases = [
            ([0.3, 0.3, 0.4], PointTriangleRegion::Face),
            ([0.6, -0.4, 0.3], PointTriangleRegion::Edge(0)),
            ([0.9, 0.8, 0.2], PointTriangleRegion::Edge(1)),
            ([-0.4, 0.4, -0.2], PointTriangleRegion::Edge(2)),
            ([-0.5, -0.5, 0.3], PointTriangleRegion::Vertex(0)),
            ([1.6, 0.0, -0.2], PointTriangleRegion::Vertex(1)),
            ([0.2, 1.7, 0.5], PointTriangleRegion::Vertex(2)),
        ];
        let mut rng = Rng(7);
        for (p, want) in cases {
            let x = pt(p);
            let (jet, region) = point_triangle_jet(&x);
            assert_eq!(region, want, "{p:?}");
            for _ in 0..3 {
                let d = rng.dir();
                let o = taylor_orders(|y| point_triangle_distance_sq(y).0, &jet, &x, &d);
                check_orders(&format!("point–triangle {want:?}"), o);
            }
        }
    }

    #[test]
    fn edge_edge_taylor_in_every_region() {
        let a = [[0.0, 0.0, 0.0], [1.0, 0.2, 0.0]];
        let cases = [
            ([[0.5, -0.5, 0.4], [0.4, 0.6, 0.5]], "interior"),
            ([[1.5, -0.5, 0.4], [1.4, 0.6, 0.5]], "endpoint a1–edge b"),
            ([[0.5, 0.5, 0.4], [0.4, 1.6, 0.5]], "endpoint b0–edge a"),
            ([[1.5, 0.5, 0.4], [1.7, 1.6, 0.5]], "endpoints"),
            ([[0.3, 0.3, 0.2], [1.3, 0.5, 0.2]], "parallel, overlapping"),
        ];
        let mut rng = Rng(11);
        for (b, name) in cases {
            let x = [a[0], a[1], b[0], b[1]];
            let (jet, region) = edge_edge_jet(&x);
            match name {
                "interior" => assert_eq!(region, EdgeEdgeRegion::Interior),
                "endpoint a1–edge b" => {
                    assert_eq!(region, EdgeEdgeRegion::EndpointEdge { endpoint: 1 })
                }
                "endpoint b0–edge a" => {
                    assert_eq!(region, EdgeEdgeRegion::EndpointEdge { endpoint: 2 })
                }
                "endpoints" => assert_eq!(region, EdgeEdgeRegion::Endpoints { a: 1, b: 2 }),
                _ => assert!(!matches!(region, EdgeEdgeRegion::Interior)),
            }
            // parallel segments: the derivative of the endpoint distance is exact along
            // motions that keep them parallel; a generic direction leaves the parallel set
            let dirs: Vec<[[f64; 3]; 4]> = if name.starts_with("parallel") {
                let (z, t) = ([0.0; 3], [0.2, -0.1, 0.0]);
                vec![[z, z, [0.0, 0.0, 0.3], [0.0, 0.0, 0.3]], [z, z, t, t]]
            } else {
                (0..3).map(|_| rng.dir()).collect()
            };
            for d in dirs {
                let o = taylor_orders(|y| edge_edge_distance_sq(y).0, &jet, &x, &d);
                check_orders(&format!("edge–edge {name}"), o);
            }
            // the parallel distance is the distance of the two lines,
            // |w|² − (w·e)²/|e|² with w = b₀ − a₀, e = a₁ − a₀
            if name.starts_with("parallel") {
                let (w, e) = (sub(b[0], a[0]), sub(a[1], a[0]));
                let line = sq(w) - dot(w, e).powi(2) / sq(e);
                assert!((jet.value - line).abs() < 1e-14, "{} vs {line}", jet.value);
            }
        }
    }

    #[test]
    fn distances_match_brute_force_sampling() {
        let mut rng = Rng(3);
        let n = 120;
        for trial in 0..40 {
            let x = rng.dir();
            let (d2, _) = point_triangle_distance_sq(&x);
            let mut brute = f64::INFINITY;
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    let mut q = [0.0; 3];
                    for k in 0..3 {
                        q[k] = (1.0 - u - v) * x[1][k] + u * x[2][k] + v * x[3][k];
                    }
                    brute = brute.min(sq(sub(x[0], q)));
                }
            }
            let (d, b) = (d2.sqrt(), brute.sqrt());
            assert!(
                d <= b + 1e-12 && b - d < 2e-2 * (1.0 + d),
                "trial {trial}: point–triangle {d} vs sampled {b}"
            );
            let (e2, _) = edge_edge_distance_sq(&x);
            let mut brute = f64::INFINITY;
            let m = 400;
            for i in 0..=m {
                let s = i as f64 / m as f64;
                let pa = [
                    x[0][0] + s * (x[1][0] - x[0][0]),
                    x[0][1] + s * (x[1][1] - x[0][1]),
                    x[0][2] + s * (x[1][2] - x[0][2]),
                ];
                for j in 0..=m {
                    let t = j as f64 / m as f64;
                    let pb = [
                        x[2][0] + t * (x[3][0] - x[2][0]),
                        x[2][1] + t * (x[3][1] - x[2][1]),
                        x[2][2] + t * (x[3][2] - x[2][2]),
                    ];
                    brute = brute.min(sq(sub(pa, pb)));
                }
            }
            let (d, b) = (e2.sqrt(), brute.sqrt());
            assert!(
                d <= b + 1e-12 && b - d < 1e-2 * (1.0 + d),
                "trial {trial}: edge–edge {d} vs sampled {b}"
            );
        }
    }

    #[test]
    fn gradient_is_continuous_across_region_changes() {
        // a point moving across the boundary between the face and edge 0 (the plane
        // through the edge normal to the face): the gradient of D changes continuously
        let n = triangle_normal(&TRI);
        let e = sub(TRI[1], TRI[0]);
        let inward = cross(n, e); // in the face's plane, normal to edge 0, into the face
        let (nn, ni) = (sq(n).sqrt(), sq(inward).sqrt());
        let at = |eps: f64| {
            let mut p = [0.0; 3];
            for k in 0..3 {
                p[k] = 0.5 * (TRI[0][k] + TRI[1][k]) + 0.3 * n[k] / nn + eps * inward[k] / ni;
            }
            pt(p)
        };
        let (ja, ra) = point_triangle_jet(&at(1e-7));
        let (jb, rb) = point_triangle_jet(&at(-1e-7));
        assert_eq!(
            (ra, rb),
            (PointTriangleRegion::Face, PointTriangleRegion::Edge(0))
        );
        assert_ne!(ra, rb);
        for i in 0..12 {
            assert!((ja.gradient[i] - jb.gradient[i]).abs() < 1e-5, "{i}");
        }
    }

    #[test]
    fn advancement_stops_a_head_on_approach_at_the_target() {
        // a point falling onto a triangle from height 1 with speed 2: reaches 0.1 at 0.45
        let x = pt([0.3, 0.3, 1.0]);
        let n = triangle_normal(&TRI);
        let nn = sq(n).sqrt();
        let h = dot(sub(x[0], TRI[0]), n) / nn;
        let q = [
            [-2.0 * n[0] / nn, -2.0 * n[1] / nn, -2.0 * n[2] / nn],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
        ];
        let a = advance(PairKind::PointTriangle, &x, &q, 0.1, 1.0, 1e-9);
        let want = (h - 0.1) / 2.0;
        assert!(a <= want && want - a < 1e-9, "{a} vs {want}");
        // moving away, or parallel to the face, never blocks
        let away = [[0.0, 0.0, 1.0], [0.0; 3], [0.0; 3], [0.0; 3]];
        assert_eq!(
            advance(PairKind::PointTriangle, &x, &away, 0.1, 1.0, 1e-9),
            1.0
        );
    }

    #[test]
    fn grid_finds_exactly_the_overlapping_boxes() {
        let mut rng = Rng(5);
        let boxes: Vec<Aabb> = (0..300)
            .map(|_| {
                let c = [rng.next(), rng.next(), rng.next()];
                Aabb::of(&[c], 0.05 * (1.0 + rng.next()))
            })
            .collect();
        let grid = Grid::new(boxes.clone(), 0.1);
        let mut out = Vec::new();
        for q in boxes.iter().take(50) {
            grid.query(q, &mut out);
            let brute: Vec<u32> = (0..boxes.len() as u32)
                .filter(|&i| boxes[i as usize].overlaps(q))
                .collect();
            assert_eq!(out, brute);
        }
        // a query box larger than the cell cap falls back to the scan
        let all = Aabb::of(&[[-2.0, -2.0, -2.0], [2.0, 2.0, 2.0]], 0.0);
        grid.query(&all, &mut out);
        assert_eq!(out.len(), boxes.len());
    }
}
