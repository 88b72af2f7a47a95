//! Self-contact of method (ii) as a constraint set on the control points (issue 15;
//! docs/conventions.md §7): distinct parts of the limit surface keep a mid-surface distance
//! ≥ d.
//!
//! **Constraint points and triangles.** The limit surface is sampled by the limit points of
//! the once-subdivided control mesh (the "fine" mesh; its first #V points are the vertex
//! limit points of the control mesh, the rest lie at the control edges' midpoints). Each is
//! linear in the control points, `P_i = Σ_j w_ij x_j`: the fine limit stencil composed with
//! one step of Loop subdivision ([`SelfContactSet::stencil`]). The triangles of the fine mesh
//! through these points are the proxy of the limit surface (within O(h²/4) of it, h the
//! control spacing; the proxy of [`crate::surface::self_intersections`]); its edges are the
//! segments of the edge–edge pairs.
//!
//! **Distinct.** A point and a triangle (or two segments) are a pair only when every vertex
//! of one lies more than `ring` edges (graph distance on the fine mesh) from every vertex of
//! the other, and when they face each other ([`FACING_COS`]: the line between their closest
//! points within 60° of the limit normal on both sides). Default [`DEFAULT_RING`] = 3 fine
//! rings (1.5 control spacings): closer primitives lie on one or two overlapping Loop
//! patches (their stencils share control points), so their distance is set by the local
//! curvature and the mesh spacing, not by contact. The facing test is what makes the
//! criterion a property of the surface rather than of the mesh: on a graded start (a
//! revolved method-(i) shape, dense where the profile bends) three fine rings can span far
//! less than d, and the ring criterion alone counted neighbours along one sheet as
//! distinct (`gap_min` 0.026 at (a, v, e) = (1.2, 0.8, 0), level 3, and 0.021 at e = −10);
//! between neighbours on a sheet the line is tangent to it. It differs from method (i)'s
//! arclength criterion at a U-shaped fold, whose arms face each other (docs/conventions.md
//! §7).
//!
//! **Constraints.** For gap d, every distinct pair closer than `d + band` gives one
//! constraint `c = d − dist ≤ 0` (`dist` the proxy distance of the pair's closest features,
//! [`crate::surface::proximity`]). This form (not `(d² − dist²)/2d`) makes the multiplier
//! λ ≥ 0 the force magnitude itself: the first side is pushed by `λ u` and the second by
//! `−λ u` (u the unit vector from the second side's closest point to the first's), so the
//! forces of each pair are equal and opposite, and so are their sums over the control
//! points (stencil weights sum to 1). `dist` is C¹ across distance-type changes and C² inside
//! each type; at an accepted iterate dist ≥ (1 − η) d > 0, so the square root is smooth.
//! Pairs are identified by their closest features (vertex–face, vertex–edge, vertex–vertex,
//! edge–edge of the fine mesh): a vertex–edge distance that is the closest feature of
//! several point–triangle and edge–edge pairs is one constraint, not several.
//!
//! **How to wire it** (the active-set KKT step, like the wall):
//! 1. once per mesh: [`SelfContactSet::new`]; once per start: [`check_start`] (gap value,
//!    crossing start);
//! 2. per Newton step: [`SelfContactSet::constraints`]`(x, d, band)` gives the rows: each
//!    [`SelfContact`] has its value `c`, its Jacobian row on the control points
//!    ([`SelfContactSet::gradient`], `Vec<(control vertex, [f64; 3])>`) and its curvature
//!    chained through the stencils ([`SelfContactSet::for_each_hessian_block`]: add
//!    `λ ∇²c` to the KKT matrix; blocks of the same (i, j) are to be summed); in the normal
//!    step space `x_j = x_j⁰ + u_j n_j` the same as [`SelfContactSet::normal_gradient`] and
//!    [`SelfContactSet::for_each_normal_hessian`];
//! 3. per line search: [`SelfContactSet::max_step`]`(x, Δx, (1 − η) d)` is the largest
//!    safe α along `x + α Δx` (continuous collision check on the swept boxes);
//! 4. at the end: [`SelfContactSet::report`]`(x, constraints, λ)` for
//!    `self_contact_pairs`, `self_contact_pressure_min`, `self_contact_force_total`, and
//!    [`SelfContactSet::gap_min`] for `gap_min` (one subdivision finer).
//!
//! **Wired into the solver** through [`crate::solve::self_term`] (a PHR term of Φ on
//! fine-point rows, `relax --self-contact`), not through the wall's one-point-per-row
//! [`crate::solve::constraint::ConstraintSet`]: a pair's row has four points.
//!
//! The rows are redundant where two sheets lie flat against each other (vertex–face pairs
//! both ways and crossing edge–edge pairs all sit at distance d): the multipliers are then
//! not unique, as for more wall samples than unknowns. [`SelfContactOptions::points`] and
//! [`SelfContactOptions::edge_edge`] choose the rows (the collision check and the gap
//! measure always use every pair of the proxy).

#![allow(clippy::needless_range_loop)] // index loops mirror the formulas (points, coordinates)

use crate::error::{Error, Result};
use crate::surface::proximity::{
    advance, distance_jet, edge_edge_closest, point_triangle_closest, Aabb, Closest,
    EdgeEdgeRegion, Grid, PairKind, PointTriangleRegion,
};
use crate::surface::{limit_position_stencil, loop_subdivide, Mesh};
use crate::vec3::{cross, dist, norm, sub};

/// The gap d of the model when none is given (container radii; docs/conventions.md §7).
pub const DEFAULT_GAP: f64 = 0.01;

/// Default neighbourhood: pairs within this many fine-mesh edges are not distinct.
pub const DEFAULT_RING: usize = 3;

/// Which points are the point side of the point–triangle rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactPoints {
    /// The vertex limit points of the control mesh only (one per control vertex).
    Vertices,
    /// Every limit point of the once-subdivided mesh (vertex and edge-midpoint points).
    Fine,
}

/// Options of the constraint rows (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfContactOptions {
    /// Neighbourhood in fine-mesh edges ([`DEFAULT_RING`]).
    pub ring: usize,
    /// Point side of the point–triangle rows (default [`ContactPoints::Fine`]).
    pub points: ContactPoints,
    /// Whether edge–edge rows are made (default true).
    pub edge_edge: bool,
}

impl Default for SelfContactOptions {
    fn default() -> Self {
        SelfContactOptions {
            ring: DEFAULT_RING,
            points: ContactPoints::Fine,
            edge_edge: true,
        }
    }
}

/// The closest features of a pair (fine-mesh vertex indices; edges and vertex pairs with
/// the smaller index first): the identity of a constraint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Feature {
    /// A vertex and the interior of a fine face.
    VertexFace {
        /// The vertex.
        vertex: usize,
        /// The fine face (control face = `face / 4`).
        face: usize,
    },
    /// A vertex and the interior of an edge.
    VertexEdge {
        /// The vertex.
        vertex: usize,
        /// The edge.
        edge: [usize; 2],
    },
    /// Two vertices.
    VertexVertex([usize; 2]),
    /// The interiors of two edges.
    EdgeEdge([usize; 2], [usize; 2]),
}

/// One self-contact constraint `c = d − dist ≤ 0` of a distinct pair (module docs).
#[derive(Debug, Clone)]
pub struct SelfContact {
    /// Point–triangle or edge–edge.
    pub kind: PairKind,
    /// Its four fine limit points (`[p, t₀, t₁, t₂]` or `[a₀, a₁, b₀, b₁]`).
    pub points: [usize; 4],
    /// Its closest features.
    pub feature: Feature,
    /// The fine face of a point–triangle pair (`None` for edge–edge).
    pub face: Option<usize>,
    /// The proxy distance of the pair.
    pub distance: f64,
    /// `c = d − distance`.
    pub value: f64,
    /// The closest points' coefficients `r = Σ cᵢ Pᵢ` (each side's magnitudes sum to 1).
    pub weights: [f64; 4],
    /// `∇c` in the four points (index `3·point + coordinate`).
    pub gradient: [f64; 12],
    /// `∇²c` in the four points.
    pub hessian: [[f64; 12]; 12],
}

/// Largest safe step of a continuous collision check ([`SelfContactSet::max_step`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepLimit {
    /// α ∈ [0, 1].
    pub alpha: f64,
    /// The pair that limits it (kind and its four fine points; a pair of the finer proxy as
    /// the fine vertices its points stand for, which may repeat), if α < 1.
    pub pair: Option<(PairKind, [usize; 4])>,
    /// Number of pairs whose swept boxes overlap (narrow-phase checks).
    pub tested: usize,
}

/// The self-contact numbers of a state with multipliers (docs/conventions.md §7 keys).
#[derive(Debug, Clone, PartialEq)]
pub struct SelfContactReport {
    /// `self_contact_pairs`: constraints with λ > 0.
    pub pairs: usize,
    /// `self_contact_pressure_min`: the smallest pressure over the fine points that carry a
    /// constraint with λ ≠ 0 (`Σ_k λ_k |c_ik|` over their lumped proxy area; < 0 only for
    /// a negative, adhesive, multiplier); `None` without self-contact.
    pub pressure_min: Option<f64>,
    /// `self_contact_force_total`: the norm of the summed forces on the control points
    /// (≈ 0: they are internal).
    pub force_total: f64,
    /// The largest norm of the sum of the two sides' forces of one pair (≈ 0: equal and
    /// opposite).
    pub pair_imbalance_max: f64,
    /// `Σ_k λ_k`: the summed force magnitudes of the constraints (the gap derivative
    /// ∂E*/∂d of the Lagrangian).
    pub force_sum: f64,
    /// The forces on the control points, `−Σ_k λ_k ∇ₓ c_k` (#V).
    pub forces: Vec<[f64; 3]>,
    /// The pressure at every fine point (0 where no constraint acts).
    pub pressures: Vec<f64>,
}

/// Counts of a broad phase ([`SelfContactSet::broad_phase_counts`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BroadPhaseCounts {
    /// Point–triangle and edge–edge pairs whose boxes overlap (narrow-phase tests).
    pub tests: usize,
    /// The pairs a brute-force search tests: points × triangles + edges × (edges − 1)/2.
    pub brute_force: usize,
    /// Distinct pairs closer than the cutoff.
    pub close: usize,
}

/// The self-contact constraint set of one control mesh (module docs): the fine mesh, the
/// stencils of its limit points on the control points, its edges and neighbourhoods.
#[derive(Debug, Clone)]
pub struct SelfContactSet {
    n_control: usize,
    /// The control mesh.
    control: Mesh,
    /// For every fine vertex: `None` for an old vertex, its coarse edge for an edge point.
    edge_parent: Vec<Option<[usize; 2]>>,
    options: SelfContactOptions,
    fine: Mesh,
    /// Loop's subdivision stencils: fine vertex (not limit) positions from the control
    /// points.
    subdivision: Vec<Vec<(usize, f64)>>,
    /// Fine limit point stencils on the control points.
    stencils: Vec<Vec<(usize, f64)>>,
    edges: Vec<[usize; 2]>,
    /// `near[v]`: the fine vertices within `ring` edges of v (v included), sorted.
    near: Vec<Vec<u32>>,
}

/// For every vertex of `fine` = `loop_subdivide(coarse)`: `None` for an old vertex, the
/// coarse edge `(a, b)` for an edge point (read from the face layout of
/// [`loop_subdivide`]: coarse face f = (f₀, f₁, f₂) gives fine faces
/// `4f = (f₀, m₀₁, m₂₀)`, `4f + 1 = (m₀₁, f₁, m₁₂)`).
fn edge_points(coarse: &Mesh, fine: &Mesh) -> Vec<Option<[usize; 2]>> {
    let mut out = vec![None; fine.n_vertices()];
    for (f, c) in coarse.faces().iter().enumerate() {
        let a = fine.faces()[4 * f];
        let b = fine.faces()[4 * f + 1];
        out[a[1]] = Some([c[0], c[1]]);
        out[a[2]] = Some([c[2], c[0]]);
        out[b[2]] = Some([c[1], c[2]]);
    }
    out
}

/// Loop's subdivision stencils of every fine vertex (old vertex `(1 − kβ) x + β Σ ring`,
/// edge point `⅜(a + b) + ⅛(c + d)`; Loop 1987).
fn subdivision_stencils(coarse: &Mesh, fine: &Mesh) -> Vec<Vec<(usize, f64)>> {
    edge_points(coarse, fine)
        .iter()
        .enumerate()
        .map(|(v, e)| match e {
            None => {
                let ring = coarse.ring(v);
                let beta = crate::surface::loop_basis::loop_beta(ring.len());
                let mut s = vec![(v, 1.0 - ring.len() as f64 * beta)];
                s.extend(ring.iter().map(|&w| (w, beta)));
                s
            }
            Some([a, b]) => {
                let third = |fi: Option<usize>| {
                    let f = coarse.faces()[fi.expect("closed mesh")];
                    f.iter()
                        .copied()
                        .find(|&x| x != *a && x != *b)
                        .expect("a face has three vertices")
                };
                let c = third(coarse.face_of_edge(*a, *b));
                let d = third(coarse.face_of_edge(*b, *a));
                vec![(*a, 0.375), (*b, 0.375), (c, 0.125), (d, 0.125)]
            }
        })
        .collect()
}

/// Adds `w · stencil` to the sparse row `acc` (merged by index).
fn add_scaled(acc: &mut Vec<(usize, f64)>, stencil: &[(usize, f64)], w: f64) {
    for &(j, c) in stencil {
        match acc.iter_mut().find(|e| e.0 == j) {
            Some(e) => e.1 += w * c,
            None => acc.push((j, w * c)),
        }
    }
}

/// The vertices within `ring` edges of every vertex (itself included), sorted.
fn neighbourhoods(mesh: &Mesh, ring: usize) -> Vec<Vec<u32>> {
    let n = mesh.n_vertices();
    let mut mark = vec![usize::MAX; n];
    (0..n)
        .map(|v| {
            let mut set = vec![v as u32];
            mark[v] = v;
            let mut start = 0;
            for _ in 0..ring {
                let end = set.len();
                for s in start..end {
                    for &w in mesh.ring(set[s] as usize) {
                        if mark[w] != v {
                            mark[w] = v;
                            set.push(w as u32);
                        }
                    }
                }
                start = end;
            }
            set.sort_unstable();
            set
        })
        .collect()
}

fn apply(stencils: &[Vec<(usize, f64)>], x: &[[f64; 3]]) -> Vec<[f64; 3]> {
    stencils
        .iter()
        .map(|st| {
            let mut p = [0.0; 3];
            for &(j, w) in st {
                for k in 0..3 {
                    p[k] += w * x[j][k];
                }
            }
            p
        })
        .collect()
}

/// A proxy surface on which pairs are searched: points, faces, edges, and the map of its
/// vertices to those of the mesh whose neighbourhoods decide distinctness.
struct Proxy<'a> {
    faces: &'a [[usize; 3]],
    edges: &'a [[usize; 2]],
    /// Vertex → vertex of `near`'s mesh (`None`: the identity).
    parent: Option<&'a [u32]>,
    near: &'a [Vec<u32>],
    /// Points `0..point_limit` are the point side of point–triangle pairs, or those of
    /// `point_ids` when given.
    point_limit: usize,
    point_ids: Option<&'a [usize]>,
    edge_edge: bool,
}

impl Proxy<'_> {
    fn up(&self, v: usize) -> u32 {
        match self.parent {
            Some(p) => p[v],
            None => v as u32,
        }
    }

    fn distinct(&self, a: &[usize], b: &[usize]) -> bool {
        a.iter().all(|&u| {
            let set = &self.near[self.up(u) as usize];
            b.iter().all(|&v| set.binary_search(&self.up(v)).is_err())
        })
    }

    /// Every distinct pair whose boxes (from `point_box`, the corners' boxes) overlap,
    /// passed to `visit(kind, points)`; returns the number of overlapping pairs.
    fn for_each_pair(
        &self,
        point_box: impl Fn(usize) -> Aabb,
        cell: f64,
        mut visit: impl FnMut(PairKind, [usize; 4]),
    ) -> usize {
        let mut tests = 0;
        let mut out = Vec::new();
        let tri_boxes: Vec<Aabb> = self
            .faces
            .iter()
            .map(|f| union(&[point_box(f[0]), point_box(f[1]), point_box(f[2])]))
            .collect();
        let grid = Grid::new(tri_boxes, cell);
        let all = 0..self.point_limit;
        let ids: Box<dyn Iterator<Item = usize>> = match self.point_ids {
            Some(ids) => Box::new(ids.iter().copied()),
            None => Box::new(all),
        };
        for p in ids {
            grid.query(&point_box(p), &mut out);
            for &t in &out {
                let f = self.faces[t as usize];
                tests += 1;
                if self.distinct(&[p], &f) {
                    visit(PairKind::PointTriangle, [p, f[0], f[1], f[2]]);
                }
            }
        }
        if self.edge_edge {
            let edge_boxes: Vec<Aabb> = self
                .edges
                .iter()
                .map(|e| union(&[point_box(e[0]), point_box(e[1])]))
                .collect();
            let grid = Grid::new(edge_boxes, cell);
            for (i, e) in self.edges.iter().enumerate() {
                grid.query(&grid.boxes()[i], &mut out);
                for &j in &out {
                    let j = j as usize;
                    if j <= i {
                        continue;
                    }
                    tests += 1;
                    let g = self.edges[j];
                    if self.distinct(e, &g) {
                        visit(PairKind::EdgeEdge, [e[0], e[1], g[0], g[1]]);
                    }
                }
            }
        }
        tests
    }
}

/// |u·n| of both sides at least this for a pair to face (60°; module docs, "Distinct").
pub const FACING_COS: f64 = 0.5;

/// Whether a pair faces: the unit vector u between its closest points lies within
/// arccos(`cos_min`) of the surface normal on both sides (each side's normal the
/// closest-point-weighted mean of its vertices' limit normals, `normal_of`). At the closest
/// pair of two distinct sheets u is normal to both; between neighbours on one sheet it is
/// tangent to it (|u·n| ≈ δ/2R for distance δ and curvature radius R). Touching points
/// face.
fn facing(
    kind: PairKind,
    idx: &[usize; 4],
    xs: &[[f64; 3]; 4],
    cl: &Closest,
    normal_of: impl Fn(usize) -> [f64; 3],
    cos_min: f64,
) -> bool {
    let first = match kind {
        PairKind::PointTriangle => 1,
        PairKind::EdgeEdge => 2,
    };
    let mut r = [0.0; 3];
    let mut n = [[0.0; 3]; 2];
    for a in 0..4 {
        let na = normal_of(idx[a]);
        for k in 0..3 {
            r[k] += cl.c[a] * xs[a][k];
            n[usize::from(a >= first)][k] += cl.c[a].abs() * na[k];
        }
    }
    let lr = norm(r);
    if lr == 0.0 {
        return true;
    }
    n.iter().all(|ns| {
        let ln = norm(*ns);
        ln > 0.0 && (r[0] * ns[0] + r[1] * ns[1] + r[2] * ns[2]).abs() >= cos_min * lr * ln
    })
}

fn union(boxes: &[Aabb]) -> Aabb {
    let mut b = boxes[0];
    for o in &boxes[1..] {
        for k in 0..3 {
            b.lo[k] = b.lo[k].min(o.lo[k]);
            b.hi[k] = b.hi[k].max(o.hi[k]);
        }
    }
    b
}

fn mean_edge(edges: &[[usize; 2]], p: &[[f64; 3]]) -> f64 {
    let s: f64 = edges.iter().map(|e| dist(p[e[0]], p[e[1]])).sum();
    s / edges.len().max(1) as f64
}

/// The edges (sorted pairs, sorted, once each) and the points (sorted, once each) of the
/// triangles `faces`.
fn region_edges_and_points(faces: &[[usize; 3]]) -> (Vec<[usize; 2]>, Vec<usize>) {
    let mut edges: Vec<[usize; 2]> = faces
        .iter()
        .flat_map(|f| (0..3).map(move |k| sorted2(f[k], f[(k + 1) % 3])))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let mut ids: Vec<usize> = faces.iter().flatten().copied().collect();
    ids.sort_unstable();
    ids.dedup();
    (edges, ids)
}

fn gather(p: &[[f64; 3]], idx: &[usize; 4]) -> [[f64; 3]; 4] {
    [p[idx[0]], p[idx[1]], p[idx[2]], p[idx[3]]]
}

/// A lower bound of the distance of a pair from bounding spheres (the triangle's centroid
/// and farthest corner; the segments' midpoints and half lengths): cheap rejection before
/// the exact distance.
fn distance_lower_bound(kind: PairKind, x: &[[f64; 3]; 4]) -> f64 {
    let mid = |a: [f64; 3], b: [f64; 3]| {
        [
            0.5 * (a[0] + b[0]),
            0.5 * (a[1] + b[1]),
            0.5 * (a[2] + b[2]),
        ]
    };
    match kind {
        PairKind::PointTriangle => {
            let c = [
                (x[1][0] + x[2][0] + x[3][0]) / 3.0,
                (x[1][1] + x[2][1] + x[3][1]) / 3.0,
                (x[1][2] + x[2][2] + x[3][2]) / 3.0,
            ];
            let r = dist(x[1], c).max(dist(x[2], c)).max(dist(x[3], c));
            dist(x[0], c) - r
        }
        PairKind::EdgeEdge => {
            let (ma, mb) = (mid(x[0], x[1]), mid(x[2], x[3]));
            dist(ma, mb) - 0.5 * (dist(x[0], x[1]) + dist(x[2], x[3]))
        }
    }
}

fn sorted2(a: usize, b: usize) -> [usize; 2] {
    [a.min(b), a.max(b)]
}

/// The closest points of a pair and its feature.
fn closest(kind: PairKind, idx: &[usize; 4], x: &[[f64; 3]; 4]) -> (Closest, Feature) {
    match kind {
        PairKind::PointTriangle => {
            let (cl, region) = point_triangle_closest(x);
            let f = match region {
                PointTriangleRegion::Face => Feature::VertexFace {
                    vertex: idx[0],
                    face: usize::MAX,
                },
                PointTriangleRegion::Edge(k) => {
                    let k = k as usize;
                    Feature::VertexEdge {
                        vertex: idx[0],
                        edge: sorted2(idx[1 + k], idx[1 + (k + 1) % 3]),
                    }
                }
                PointTriangleRegion::Vertex(k) => {
                    Feature::VertexVertex(sorted2(idx[0], idx[1 + k as usize]))
                }
            };
            (cl, f)
        }
        PairKind::EdgeEdge => {
            let (cl, region) = edge_edge_closest(x);
            let f = match region {
                EdgeEdgeRegion::Interior => {
                    let (a, b) = (sorted2(idx[0], idx[1]), sorted2(idx[2], idx[3]));
                    Feature::EdgeEdge(a.min(b), a.max(b))
                }
                EdgeEdgeRegion::EndpointEdge { endpoint } => {
                    let e = endpoint as usize;
                    let edge = if e < 2 {
                        sorted2(idx[2], idx[3])
                    } else {
                        sorted2(idx[0], idx[1])
                    };
                    Feature::VertexEdge {
                        vertex: idx[e],
                        edge,
                    }
                }
                EdgeEdgeRegion::Endpoints { a, b } => {
                    Feature::VertexVertex(sorted2(idx[a as usize], idx[b as usize]))
                }
            };
            (cl, f)
        }
    }
}

impl SelfContactSet {
    /// The set of a control mesh (topology only; positions come with each call).
    pub fn new(mesh: &Mesh, options: SelfContactOptions) -> Result<SelfContactSet> {
        let zeros = vec![[0.0; 3]; mesh.n_vertices()];
        let (fine, _) = loop_subdivide(mesh, &zeros)?;
        let subdivision = subdivision_stencils(mesh, &fine);
        let stencils = (0..fine.n_vertices())
            .map(|i| {
                let mut acc = Vec::with_capacity(16);
                for (j, w) in limit_position_stencil(&fine, i) {
                    add_scaled(&mut acc, &subdivision[j], w);
                }
                acc.sort_unstable_by_key(|e| e.0);
                acc
            })
            .collect();
        let near = neighbourhoods(&fine, options.ring);
        Ok(SelfContactSet {
            n_control: mesh.n_vertices(),
            control: mesh.clone(),
            edge_parent: edge_points(mesh, &fine),
            options,
            edges: fine.edges(),
            fine,
            subdivision,
            stencils,
            near,
        })
    }

    /// The set whose fine-point rows the solve's self-contact term uses
    /// ([`crate::solve::self_term`]): every fine limit point, no edge–edge rows, the default
    /// neighbourhood.
    pub fn for_solve(mesh: &Mesh) -> Result<SelfContactSet> {
        SelfContactSet::new(
            mesh,
            SelfContactOptions {
                points: ContactPoints::Fine,
                edge_edge: false,
                ..SelfContactOptions::default()
            },
        )
    }

    /// A point–triangle pair's control face and the parameters there of the proxy's closest
    /// point on the triangle (its weights on the fine corners' parameters); None for an
    /// edge–edge pair.
    pub fn triangle_parameters(&self, c: &SelfContact) -> Option<(usize, [f64; 2])> {
        let f = c.face? / 4;
        let mut s0 = [0.0; 2];
        for k in 1..4 {
            let q = self.fine_vertex_parameters(f, c.points[k])?;
            let w = c.weights[k].abs();
            s0[0] += w * q[0];
            s0[1] += w * q[1];
        }
        Some((f, s0))
    }

    /// The control mesh.
    pub fn control_mesh(&self) -> &Mesh {
        &self.control
    }

    /// The parameters `(s¹, s²)` of fine vertex `v` in control face `f` (corners
    /// `(0, 0), (1, 0), (0, 1)` in the face's vertex order, an edge point at its coarse
    /// edge's midpoint); None if `v` is not in the closure of `f`.
    pub fn fine_vertex_parameters(&self, f: usize, v: usize) -> Option<[f64; 2]> {
        let corners = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let face = self.control.faces()[f];
        let at = |c: usize| face.iter().position(|&x| x == c).map(|k| corners[k]);
        match self.edge_parent[v] {
            None => at(v),
            Some([a, b]) => {
                let (pa, pb) = (at(a)?, at(b)?);
                Some([0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])])
            }
        }
    }

    /// True when fine point `v` is not distinct from control face f: a corner of one of
    /// the fine faces `4f..4f+4` lies within `ring` fine edges of v.
    pub fn near_control_face(&self, v: usize, f: usize) -> bool {
        (4 * f..4 * f + 4).any(|ff| {
            self.fine.faces()[ff]
                .iter()
                .any(|&w| self.near[v].binary_search(&(w as u32)).is_ok())
        })
    }

    /// The options.
    pub fn options(&self) -> &SelfContactOptions {
        &self.options
    }

    /// The once-subdivided mesh (its faces are the proxy triangles; fine face `4f..4f+4`
    /// lie in control face f).
    pub fn fine_mesh(&self) -> &Mesh {
        &self.fine
    }

    /// The stencil `(control vertex, weight)` of fine limit point `i` (weights sum to 1;
    /// for `i < #V` it equals the control vertex's limit stencil).
    pub fn stencil(&self, i: usize) -> &[(usize, f64)] {
        &self.stencils[i]
    }

    /// The fine limit points `P_i = Σ_j w_ij x_j` of control points `x` (#V × 3).
    pub fn limit_points(&self, x: &[[f64; 3]]) -> Vec<[f64; 3]> {
        apply(&self.stencils, x)
    }

    /// The limit normals at the fine vertices for control points `x`.
    pub fn fine_normals(&self, x: &[[f64; 3]]) -> Vec<[f64; 3]> {
        crate::surface::limit_normals(&self.fine, &apply(&self.subdivision, x))
    }

    fn proxy(&self, rows: bool) -> Proxy<'_> {
        let (point_limit, edge_edge) = if rows {
            (
                match self.options.points {
                    ContactPoints::Vertices => self.n_control,
                    ContactPoints::Fine => self.fine.n_vertices(),
                },
                self.options.edge_edge,
            )
        } else {
            (self.fine.n_vertices(), true)
        };
        Proxy {
            faces: self.fine.faces(),
            edges: &self.edges,
            parent: None,
            near: &self.near,
            point_limit,
            point_ids: None,
            edge_edge,
        }
    }

    /// The twice-subdivided proxy of a region ([`Self::finer_region`]: its faces, their
    /// edges and points from [`region_edges_and_points`], the fine vertex of each point):
    /// every point a point side, edge–edge pairs included, distinctness decided on the fine
    /// mesh.
    fn finer_proxy<'a>(
        &'a self,
        faces: &'a [[usize; 3]],
        edges: &'a [[usize; 2]],
        parent: &'a [u32],
        ids: &'a [usize],
    ) -> Proxy<'a> {
        Proxy {
            faces,
            edges,
            parent: Some(parent),
            near: &self.near,
            point_limit: 0,
            point_ids: Some(ids),
            edge_edge: true,
        }
    }

    /// The constraints of every distinct pair closer than `gap + band` at control points
    /// `x` (module docs), sorted by feature, one per feature (a vertex–vertex feature: one
    /// per point of the pair, each point's row its own).
    pub fn constraints(&self, x: &[[f64; 3]], gap: f64, band: f64) -> Vec<SelfContact> {
        let p = self.limit_points(x);
        let cutoff = gap + band;
        let mut found: Vec<(Feature, PairKind, [usize; 4], Closest)> = Vec::new();
        let proxy = self.proxy(true);
        let normals = self.fine_normals(x);
        let cell = (2.0 * mean_edge(&self.edges, &p)).max(cutoff);
        proxy.for_each_pair(
            |i| Aabb::of(&[p[i]], 0.5 * cutoff),
            cell,
            |kind, idx| {
                let xs = gather(&p, &idx);
                if distance_lower_bound(kind, &xs) >= cutoff {
                    return;
                }
                let (cl, mut feature) = closest(kind, &idx, &xs);
                if crate::surface::proximity::closest_distance_sq(&xs, &cl) < cutoff * cutoff
                    && facing(kind, &idx, &xs, &cl, |i| normals[i], FACING_COS)
                {
                    if let Feature::VertexFace { face, .. } = &mut feature {
                        *face = self.face_of(&idx[1..4]);
                    }
                    found.push((feature, kind, idx, cl));
                }
            },
        );
        // One constraint per closest feature pair (a vertex or an edge is closest from every
        // triangle around it), but one per point for a vertex–vertex pair: it is closest
        // from both sides, and the row of each point is its own (deduplicated by feature
        // alone, the pair of one side hid the other's row, so that a fine point's row
        // came and went between neighbouring iterates: a jump of S that stalled the
        // line search at (1.3, 0.7, 100), level 3).
        found.sort_unstable_by_key(|a| (a.0, a.1, a.2));
        found.dedup_by(|a, kept| {
            let other_point = matches!(a.0, Feature::VertexVertex(_))
                && a.1 == PairKind::PointTriangle
                && kept.1 == PairKind::PointTriangle
                && a.2[0] != kept.2[0];
            a.0 == kept.0 && !other_point
        });
        found
            .into_iter()
            .map(|(feature, kind, idx, cl)| {
                self.constraint(kind, idx, feature, &cl, &gather(&p, &idx), gap)
            })
            .collect()
    }

    /// The fine face with corners `t` (in its order).
    fn face_of(&self, t: &[usize]) -> usize {
        self.fine
            .face_of_edge(t[0], t[1])
            .expect("a proxy triangle is a fine face")
    }

    fn constraint(
        &self,
        kind: PairKind,
        idx: [usize; 4],
        feature: Feature,
        cl: &Closest,
        xs: &[[f64; 3]; 4],
        gap: f64,
    ) -> SelfContact {
        let jet = distance_jet(xs, cl);
        let s = jet.value.sqrt().max(f64::MIN_POSITIVE);
        let mut gradient = [0.0; 12];
        let mut hessian = [[0.0; 12]; 12];
        for a in 0..12 {
            gradient[a] = -jet.gradient[a] / (2.0 * s);
            for b in 0..12 {
                hessian[a][b] = -jet.hessian[a][b] / (2.0 * s)
                    + jet.gradient[a] * jet.gradient[b] / (4.0 * s * s * s);
            }
        }
        SelfContact {
            kind,
            points: idx,
            feature,
            face: match kind {
                PairKind::PointTriangle => Some(self.face_of(&idx[1..4])),
                PairKind::EdgeEdge => None,
            },
            distance: s,
            value: gap - s,
            weights: cl.c,
            gradient,
            hessian,
        }
    }

    /// The constraint of the pair `(kind, points)` re-evaluated at control points `x` (its
    /// closest features found anew).
    pub fn evaluate(
        &self,
        kind: PairKind,
        points: [usize; 4],
        x: &[[f64; 3]],
        gap: f64,
    ) -> SelfContact {
        let p: Vec<[f64; 3]> = points
            .iter()
            .map(|&i| apply(std::slice::from_ref(&self.stencils[i]), x)[0])
            .collect();
        let local = [p[0], p[1], p[2], p[3]];
        let (cl, mut feature) = closest(kind, &points, &local);
        if let Feature::VertexFace { face, .. } = &mut feature {
            *face = self.face_of(&points[1..4]);
        }
        self.constraint(kind, points, feature, &cl, &local, gap)
    }

    /// `∇ₓ c` on the control points: `(control vertex, 3-vector)`, sorted by vertex.
    pub fn gradient(&self, c: &SelfContact) -> Vec<(usize, [f64; 3])> {
        let mut acc: Vec<(usize, [f64; 3])> = Vec::with_capacity(32);
        for a in 0..4 {
            let g = [
                c.gradient[3 * a],
                c.gradient[3 * a + 1],
                c.gradient[3 * a + 2],
            ];
            if g == [0.0; 3] {
                continue;
            }
            for &(j, w) in &self.stencils[c.points[a]] {
                let v = [w * g[0], w * g[1], w * g[2]];
                match acc.iter_mut().find(|e| e.0 == j) {
                    Some(e) => (0..3).for_each(|k| e.1[k] += v[k]),
                    None => acc.push((j, v)),
                }
            }
        }
        acc.sort_unstable_by_key(|e| e.0);
        acc
    }

    /// Visits `∇²ₓ c` on the control points as 3 × 3 blocks `(i, j, B)` with
    /// `B = w_ai w_bj ∇²_{P_a P_b} c` for the pair's points a, b: the 12 × 12 block chained
    /// through the stencils. Blocks of one (i, j) come several times and are to be summed
    /// (faer's triplets do); both (i, j) and (j, i) are visited.
    pub fn for_each_hessian_block(
        &self,
        c: &SelfContact,
        mut visit: impl FnMut(usize, usize, [[f64; 3]; 3]),
    ) {
        for a in 0..4 {
            for b in 0..4 {
                let mut h = [[0.0; 3]; 3];
                let mut zero = true;
                for r in 0..3 {
                    for s in 0..3 {
                        h[r][s] = c.hessian[3 * a + r][3 * b + s];
                        zero &= h[r][s] == 0.0;
                    }
                }
                if zero {
                    continue;
                }
                for &(i, wi) in &self.stencils[c.points[a]] {
                    for &(j, wj) in &self.stencils[c.points[b]] {
                        let w = wi * wj;
                        let mut blk = [[0.0; 3]; 3];
                        for r in 0..3 {
                            for s in 0..3 {
                                blk[r][s] = w * h[r][s];
                            }
                        }
                        visit(i, j, blk);
                    }
                }
            }
        }
    }

    /// `∇_u c` in the normal step space `x_j = x_j⁰ + u_j n_j` (`normals` per control
    /// vertex): `(j, ∇_{x_j} c · n_j)`, sorted by vertex.
    pub fn normal_gradient(&self, c: &SelfContact, normals: &[[f64; 3]]) -> Vec<(usize, f64)> {
        self.gradient(c)
            .into_iter()
            .map(|(j, g)| {
                (
                    j,
                    g[0] * normals[j][0] + g[1] * normals[j][1] + g[2] * normals[j][2],
                )
            })
            .collect()
    }

    /// Visits `∇²_u c` in the normal step space as entries `(i, j, n_iᵀ B n_j)` of the
    /// blocks of [`SelfContactSet::for_each_hessian_block`] (repeated (i, j) to be summed).
    pub fn for_each_normal_hessian(
        &self,
        c: &SelfContact,
        normals: &[[f64; 3]],
        mut visit: impl FnMut(usize, usize, f64),
    ) {
        self.for_each_hessian_block(c, |i, j, b| {
            visit(i, j, bilinear(normals[i], &b, normals[j]))
        });
    }

    /// The forces of multipliers `lambda` on the control points, `−Σ_k λ_k ∇ₓ c_k` (#V).
    pub fn forces(&self, constraints: &[SelfContact], lambda: &[f64]) -> Vec<[f64; 3]> {
        let mut f = vec![[0.0; 3]; self.n_control];
        for (c, &l) in constraints.iter().zip(lambda) {
            if l == 0.0 {
                continue;
            }
            for (j, g) in self.gradient(c) {
                for k in 0..3 {
                    f[j][k] -= l * g[k];
                }
            }
        }
        f
    }

    /// The lumped areas of the fine limit points on the proxy (a third of each fine
    /// triangle's area to each of its corners).
    pub fn point_areas(&self, x: &[[f64; 3]]) -> Vec<f64> {
        let p = self.limit_points(x);
        let mut area = vec![0.0; p.len()];
        for f in self.fine.faces() {
            let a = norm(cross(sub(p[f[1]], p[f[0]]), sub(p[f[2]], p[f[0]]))) / 6.0;
            for &v in f {
                area[v] += a;
            }
        }
        area
    }

    /// The report numbers of multipliers `lambda` (one per constraint) at control points
    /// `x` (docs/conventions.md §7; see [`SelfContactReport`]).
    pub fn report(
        &self,
        x: &[[f64; 3]],
        constraints: &[SelfContact],
        lambda: &[f64],
    ) -> SelfContactReport {
        let p = self.limit_points(x);
        let area = self.point_areas(x);
        let mut load = vec![0.0; p.len()];
        let mut touched = vec![false; p.len()];
        let mut imbalance = 0.0f64;
        for (c, &l) in constraints.iter().zip(lambda) {
            if l == 0.0 {
                continue;
            }
            let first = match c.kind {
                PairKind::PointTriangle => 1,
                PairKind::EdgeEdge => 2,
            };
            let mut sides = [[0.0; 3]; 2];
            for a in 0..4 {
                let side = usize::from(a >= first);
                for k in 0..3 {
                    sides[side][k] -= l * c.gradient[3 * a + k];
                }
                if c.weights[a] != 0.0 {
                    load[c.points[a]] += l * c.weights[a].abs();
                    touched[c.points[a]] = true;
                }
            }
            imbalance = imbalance.max(norm([
                sides[0][0] + sides[1][0],
                sides[0][1] + sides[1][1],
                sides[0][2] + sides[1][2],
            ]));
        }
        let pressures: Vec<f64> = (0..p.len())
            .map(|i| if touched[i] { load[i] / area[i] } else { 0.0 })
            .collect();
        let pressure_min = (0..p.len())
            .filter(|&i| touched[i])
            .map(|i| pressures[i])
            .reduce(f64::min);
        let forces = self.forces(constraints, lambda);
        let mut total = [0.0; 3];
        for f in &forces {
            for k in 0..3 {
                total[k] += f[k];
            }
        }
        SelfContactReport {
            pairs: lambda.iter().filter(|&&l| l > 0.0).count(),
            pressure_min,
            force_total: norm(total),
            pair_imbalance_max: imbalance,
            force_sum: lambda.iter().filter(|&&l| l > 0.0).sum(),
            forces,
            pressures,
        }
    }

    /// The limit points, parents and faces of the twice-subdivided mesh inside the fine
    /// faces `flagged`, without building that mesh. Vertex numbering: a fine vertex keeps
    /// its index, the point of fine edge `e` (index into the sorted fine edges) is
    /// `#fine vertices + e`; parents map both to fine vertices (an edge point to the lower
    /// end). Limit points are invariant under subdivision, so a fine vertex's is its fine
    /// limit point; an edge point (valence 6) has the limit stencil of its six neighbours,
    /// on positions from one more Loop step of the fine positions. Face layout as in
    /// [`loop_subdivide`]. Points outside the region are NaN.
    #[allow(clippy::type_complexity)]
    fn finer_region(
        &self,
        x: &[[f64; 3]],
        flagged: &[bool],
    ) -> (Vec<[f64; 3]>, Vec<u32>, Vec<[usize; 3]>) {
        let fine = &self.fine;
        let n1 = fine.n_vertices();
        let x1 = apply(&self.subdivision, x);
        let p1 = self.limit_points(x);
        let id = |a: usize, b: usize| {
            n1 + self
                .edges
                .binary_search(&sorted2(a, b))
                .expect("an edge of the fine mesh")
        };
        let third = |a: usize, b: usize| {
            let f = fine.faces()[fine.face_of_edge(a, b).expect("closed mesh")];
            f.iter()
                .copied()
                .find(|&v| v != a && v != b)
                .expect("a face has three vertices")
        };
        let old = |a: usize| {
            let ring = fine.ring(a);
            let beta = crate::surface::loop_basis::loop_beta(ring.len());
            let c = 1.0 - ring.len() as f64 * beta;
            let mut q = [0.0; 3];
            for k in 0..3 {
                q[k] = c * x1[a][k] + beta * ring.iter().map(|&w| x1[w][k]).sum::<f64>();
            }
            q
        };
        let mid = |a: usize, b: usize| {
            let (c, d) = (third(a, b), third(b, a));
            let mut q = [0.0; 3];
            for k in 0..3 {
                q[k] = 0.375 * (x1[a][k] + x1[b][k]) + 0.125 * (x1[c][k] + x1[d][k]);
            }
            q
        };
        let (c6, chi6) = crate::surface::limit_position_weights(6);
        let mut p = vec![[f64::NAN; 3]; n1 + self.edges.len()];
        let mut faces = Vec::new();
        for (f, corners) in fine.faces().iter().enumerate() {
            if !flagged[f] {
                continue;
            }
            let [f0, f1, f2] = *corners;
            let m = [id(f0, f1), id(f1, f2), id(f2, f0)];
            faces.push([f0, m[0], m[2]]);
            faces.push([m[0], f1, m[1]]);
            faces.push([m[2], m[1], f2]);
            faces.push([m[1], m[2], m[0]]);
            for &v in corners {
                p[v] = p1[v];
            }
            for (e, &(a, b)) in m.iter().zip(&[(f0, f1), (f1, f2), (f2, f0)]) {
                if !p[*e][0].is_nan() {
                    continue;
                }
                let (c, d) = (third(a, b), third(b, a));
                let ring = [old(a), old(b), mid(a, c), mid(b, c), mid(a, d), mid(b, d)];
                let centre = mid(a, b);
                let mut q = [0.0; 3];
                for k in 0..3 {
                    q[k] = c6 * centre[k] + chi6 * ring.iter().map(|r| r[k]).sum::<f64>();
                }
                p[*e] = q;
            }
        }
        let parent = (0..n1 as u32)
            .chain(self.edges.iter().map(|e| e[0].min(e[1]) as u32))
            .collect();
        (p, parent, faces)
    }

    /// The smallest distance between distinct parts that face each other (module docs), closer than `cutoff` (`None`: none),
    /// measured one subdivision finer than the constraint points: the pairs are found
    /// between the limit points, triangles and edges of the twice-subdivided mesh, and the
    /// distance is that of each such pair's twice-subdivided points (points of the limit
    /// surface) to the other side's limit surface itself (Newton's projection,
    /// [`super::self_smooth::distance_to_surface`]) — not to the proxy's chords, which on a
    /// sheet curving around the other lie O(h²κ) closer (a state held at d on the limit
    /// surface measured 0.99922 d on them). A sampling: each point's distance is at least
    /// the gap between the two parts there; between the samples, where two convex sheets
    /// are closest, the pair rows of `SelfTerm::smooth_gap_min` measure it (the check of a
    /// relaxed state takes both). Distinctness decided on the fine
    /// mesh (each twice-subdivided vertex stands for its fine vertex, an edge point for the
    /// lower-numbered end of its fine edge). Searched only inside the fine faces around the
    /// points of every distinct fine pair closer than `cutoff + h/2` (h the mean fine edge;
    /// both proxies lie within O(h²) of the limit surface, and the faces around a pair's
    /// points cover the finer primitives within about h of them), so the search follows the
    /// contact zone; the twice-subdivided points are built only there
    /// (`SelfContactSet::finer_region`).
    pub fn gap_min(&self, x: &[[f64; 3]], cutoff: f64) -> Result<Option<f64>> {
        let p1 = self.limit_points(x);
        let h = mean_edge(&self.edges, &p1);
        let wide = cutoff + 0.5 * h;
        let mut flagged = vec![false; self.fine.n_faces()];
        let cell = (2.0 * h).max(wide);
        let normals = self.fine_normals(x);
        self.proxy(false).for_each_pair(
            |i| Aabb::of(&[p1[i]], 0.5 * wide),
            cell,
            |kind, idx| {
                let xs = gather(&p1, &idx);
                if distance_lower_bound(kind, &xs) >= wide {
                    return;
                }
                let d = crate::surface::proximity::pair_distance_sq(kind, &xs);
                // looser than FACING_COS: the finer pair's normals differ by O(h/R)
                if d < wide * wide
                    && facing(
                        kind,
                        &idx,
                        &xs,
                        &closest(kind, &idx, &xs).0,
                        |i| normals[i],
                        0.25,
                    )
                {
                    for &v in &idx {
                        for &f in self.fine.ring_faces(v) {
                            flagged[f] = true;
                        }
                    }
                }
            },
        );
        if !flagged.iter().any(|&f| f) {
            return Ok(None);
        }
        let (p, parent, faces) = self.finer_region(x, &flagged);
        let (edges, ids) = region_edges_and_points(&faces);
        let proxy = self.finer_proxy(&faces, &edges, &parent, &ids);
        // Every twice-subdivided point of a facing distinct pair closer than `cutoff` on
        // the piecewise-linear proxy, with a vertex of the other side of its closest such
        // pair; then its distance to the other side's limit surface itself.
        let mut cand: std::collections::HashMap<usize, (f64, usize)> =
            std::collections::HashMap::new();
        let cell = (2.0 * mean_edge(&edges, &p)).max(cutoff);
        proxy.for_each_pair(
            |i| Aabb::of(&[p[i]], 0.5 * cutoff),
            cell,
            |kind, idx| {
                let xs = gather(&p, &idx);
                if distance_lower_bound(kind, &xs) >= cutoff {
                    return;
                }
                let d = crate::surface::proximity::pair_distance_sq(kind, &xs);
                if d >= cutoff * cutoff {
                    return;
                }
                let cl = closest(kind, &idx, &xs).0;
                if !facing(
                    kind,
                    &idx,
                    &xs,
                    &cl,
                    |i| normals[parent[i] as usize],
                    FACING_COS,
                ) {
                    return;
                }
                let pairs: &[(usize, usize)] = match kind {
                    PairKind::PointTriangle => &[(idx[0], idx[1])],
                    PairKind::EdgeEdge => &[
                        (idx[0], idx[2]),
                        (idx[1], idx[2]),
                        (idx[2], idx[0]),
                        (idx[3], idx[0]),
                    ],
                };
                for &(q, other) in pairs {
                    let e = cand.entry(q).or_insert((f64::INFINITY, other));
                    if d < e.0 {
                        *e = (d, other);
                    }
                }
            },
        );
        let n1 = self.fine.n_vertices();
        // a control face around twice-subdivided vertex i and its parameters there
        let start = |i: usize| -> Option<(usize, [f64; 2])> {
            let (a, b) = if i < n1 {
                (i, i)
            } else {
                let e = self.edges[i - n1];
                (e[0], e[1])
            };
            let ff = if a == b {
                *self.fine.ring_faces(a).first()?
            } else {
                self.fine.face_of_edge(a, b)?
            };
            let cf = ff / 4;
            let (pa, pb) = (
                self.fine_vertex_parameters(cf, a)?,
                self.fine_vertex_parameters(cf, b)?,
            );
            Some((cf, [0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])]))
        };
        // where the projection is not found (or does not face the point) the proxy's
        // distance stands
        let best = cand
            .iter()
            .map(|(&q, &(d2, other))| {
                start(other)
                    .and_then(|(cf, s0)| {
                        super::self_smooth::distance_to_surface(
                            self,
                            x,
                            p[q],
                            normals[parent[q] as usize],
                            parent[q] as usize,
                            cf,
                            s0,
                        )
                    })
                    .unwrap_or(d2.sqrt())
            })
            .fold(f64::INFINITY, f64::min);
        Ok((best < cutoff).then_some(best))
    }

    /// Broad-phase counts at control points `x` for pairs closer than `cutoff` (every pair
    /// of the proxy), against a brute-force search.
    pub fn broad_phase_counts(&self, x: &[[f64; 3]], cutoff: f64) -> BroadPhaseCounts {
        let p = self.limit_points(x);
        let proxy = self.proxy(false);
        let mut close = 0;
        let cell = (2.0 * mean_edge(&self.edges, &p)).max(cutoff);
        let tests = proxy.for_each_pair(
            |i| Aabb::of(&[p[i]], 0.5 * cutoff),
            cell,
            |kind, idx| {
                let xs = gather(&p, &idx);
                if distance_lower_bound(kind, &xs) < cutoff
                    && crate::surface::proximity::pair_distance_sq(kind, &xs) < cutoff * cutoff
                {
                    close += 1;
                }
            },
        );
        let (np, nf, ne) = (p.len(), self.fine.n_faces(), self.edges.len());
        BroadPhaseCounts {
            tests,
            brute_force: np * nf + ne * (ne - 1) / 2,
            close,
        }
    }

    /// Continuous collision check of the step `x → x + α Δx`, α ∈ [0, 1] (control points;
    /// the fine limit points move linearly, `P + α M Δx`): the largest α found by
    /// conservative advancement ([`advance`], relative tolerance 1e-9) such that every
    /// distinct pair of the proxy keeps a distance ≥ `min(target, dist₀/2)` along the
    /// whole step (`dist₀` its distance at α = 0: a pair already closer than `target` is
    /// kept from crossing). Candidates: the pairs whose swept boxes, grown by `target/2`,
    /// overlap. Pairs within the neighbourhood are not checked (their crossing is a local
    /// fold, not contact).
    ///
    /// A pair already closer than `target` on the once-subdivided proxy is checked one
    /// subdivision finer instead: every pair of the twice-subdivided proxy
    /// ([`Self::finer_region`], built in the fine faces around such pairs' points, its
    /// points moving linearly too) under the same rule. The proxy's chords lie O(h²κ)
    /// inside a sheet curving around the other, at a sharp neck by more than d: a state of
    /// the growth path to (1.3, 0.7, e = 100) held at 1.025 d on the limit surface had
    /// chords closer than 1e-9 there, and every step of the next state was cut to half of
    /// that distance (α halving from 1 to 1e-9 in 30 steps, the state stalled). The
    /// twice-subdivided chords are four times closer to the limit surface.
    ///
    /// Cost: one advancement per candidate, one iteration for a head-on approach; a pair
    /// that slides inside one triangle at a distance within a small fraction of `target`
    /// advances `(dist − target)/L` per iteration and stops safe but short after
    /// [`crate::surface::proximity::ADVANCE_ITERATIONS`] (choose `target = (1 − η) d` with η
    /// well above the relative motion of such pairs inside a solve).
    pub fn max_step(&self, x: &[[f64; 3]], dx: &[[f64; 3]], target: f64) -> StepLimit {
        let p = self.limit_points(x);
        let q = self.limit_points(dx);
        let proxy = self.proxy(false);
        let mut flagged = vec![false; self.fine.n_faces()];
        let mut any_flagged = false;
        let mut limit = self.advance_proxy(&proxy, &p, &q, target, 1.0, |idx| {
            for &v in idx {
                for &f in self.fine.ring_faces(v) {
                    flagged[f] = true;
                }
            }
            any_flagged = true;
        });
        if any_flagged {
            let (pf, parent, faces) = self.finer_region(x, &flagged);
            let (qf, _, _) = self.finer_region(dx, &flagged);
            let (edges, ids) = region_edges_and_points(&faces);
            let finer = self.finer_proxy(&faces, &edges, &parent, &ids);
            // NaN entries (outside the region) are never gathered: the region's faces
            // and edges index only its own points
            let fine_limit = self.advance_proxy(&finer, &pf, &qf, target, limit.alpha, |_| {});
            limit.tested += fine_limit.tested;
            if fine_limit.alpha < limit.alpha {
                // the pair as fine vertices (a twice-subdivided edge point as the lower end
                // of its fine edge: corners may repeat), for the trace
                limit.alpha = fine_limit.alpha;
                limit.pair = fine_limit
                    .pair
                    .map(|(k, idx)| (k, idx.map(|i| parent[i] as usize)));
            }
        }
        limit
    }

    /// [`Self::max_step`] on one proxy with points `p` moving by `q`, from `alpha_max`. On
    /// the once-subdivided proxy (no `parent` map) a pair already closer than `target` is
    /// passed to `close` (its points) instead of advanced; on the finer one every pair is
    /// advanced.
    fn advance_proxy(
        &self,
        proxy: &Proxy<'_>,
        p: &[[f64; 3]],
        q: &[[f64; 3]],
        target: f64,
        alpha_max: f64,
        mut close: impl FnMut(&[usize; 4]),
    ) -> StepLimit {
        let end: Vec<[f64; 3]> = p
            .iter()
            .zip(q)
            .map(|(a, b)| [a[0] + b[0], a[1] + b[1], a[2] + b[2]])
            .collect();
        let (mut sum, mut count) = (0.0, 0usize);
        for v in q.iter().filter(|v| v[0].is_finite()) {
            sum += norm(*v);
            count += 1;
        }
        let sweep = sum / count.max(1) as f64;
        let cell = (2.0 * mean_edge(proxy.edges, p)).max(target) + 2.0 * sweep;
        let coarse = proxy.parent.is_none();
        let mut alpha = alpha_max;
        let mut pair = None;
        let tested = proxy.for_each_pair(
            |i| Aabb::of(&[p[i], end[i]], 0.5 * target),
            cell,
            |kind, idx| {
                let xs = gather(p, &idx);
                let qs = gather(q, &idx);
                let d0 = crate::surface::proximity::pair_distance_sq(kind, &xs).sqrt();
                if coarse && d0 < target {
                    close(&idx);
                    return;
                }
                let a = advance(kind, &xs, &qs, target.min(0.5 * d0), alpha, 1e-9);
                if a < alpha {
                    alpha = a;
                    pair = Some((kind, idx));
                }
            },
        );
        StepLimit {
            alpha,
            pair,
            tested,
        }
    }

    /// The start checks of [`check_start`] with this set's neighbourhood.
    pub fn check_start(&self, mesh: &Mesh, x: &[[f64; 3]], gap: f64) -> Result<()> {
        check_gap_value(gap)?;
        self.start_shortfall(mesh, x, gap)?
            .map_or(Ok(()), |(c, dist)| Err(self.start_error(gap, &c, dist)))
    }

    /// The distinct pair of a start that is closest on the limit surface among those closer
    /// than (1 − [`START_GAP_SLACK`]) `gap`, with its distance (None: the start keeps the
    /// gap); an error if the start crosses itself.
    fn start_shortfall(
        &self,
        mesh: &Mesh,
        x: &[[f64; 3]],
        gap: f64,
    ) -> Result<Option<(SelfContact, f64)>> {
        mesh.check_positions(x)?;
        let crossing = crate::surface::self_intersections(mesh, x)?;
        if let Some([f, g]) = crossing.first() {
            return Err(Error::Mesh(format!(
                "the start crosses itself: control faces {} and {} cross ({} crossing pairs of subdivided faces)",
                f / 4,
                g / 4,
                crossing.len()
            )));
        }
        // The pairs of the proxy within half a gap of the limit, each measured on the limit
        // surface (a point–triangle pair: its fine point's distance to the other sheet's
        // limit surface; an edge–edge pair: the proxy's): the proxy's chords differ from the
        // surface by O(h²κ), at a sharp neck by a large part of d (a state of the growth
        // path to (1.3, 0.7, 100) held at d on the limit surface measured 0.61 d on them).
        let limit = (1.0 - START_GAP_SLACK) * gap;
        let cons = self.constraints(x, limit, 0.5 * gap);
        let exact = self.surface_distances(x, &cons);
        Ok(cons
            .into_iter()
            .zip(exact)
            .filter(|(_, d)| *d < limit)
            .min_by(|a, b| a.1.total_cmp(&b.1)))
    }

    /// The error of a start whose pair `c` is `dist` apart on the limit surface.
    fn start_error(&self, gap: f64, c: &SelfContact, dist: f64) -> Error {
        let near_face = |v: usize| self.fine.ring_faces(v)[0] / 4;
        Error::InvalidParameter {
                name: "gap",
                value: gap,
                allowed: format!(
                    "distinct parts of the start are {:.6e} apart (near control faces {} and {}), closer than the gap by more than {}; allowed: 0 < gap ≤ {:.6e}",
                    dist,
                    near_face(c.points[0]),
                    c.face.map_or_else(|| near_face(c.points[2]), |f| f / 4),
                    START_GAP_SLACK,
                    round_down(dist / (1.0 - START_GAP_SLACK), 7)
                ),
        }
    }

    /// The distance of each pair of `cons` on the limit surface: for a point–triangle pair
    /// its fine point's distance to the limit surface of the other side, by Newton's
    /// projection from the triangle's control face
    /// ([`super::self_smooth::distance_to_surface`]); the proxy's distance for an edge–edge
    /// pair and where no facing projection is found.
    fn surface_distances(&self, x: &[[f64; 3]], cons: &[SelfContact]) -> Vec<f64> {
        if cons.is_empty() {
            return Vec::new();
        }
        let pts = self.limit_points(x);
        let normals = self.fine_normals(x);
        cons.iter()
            .map(|c| {
                let p = c.points[0];
                self.triangle_parameters(c)
                    .and_then(|(f, s0)| {
                        super::self_smooth::distance_to_surface(
                            self, x, pts[p], normals[p], p, f, s0,
                        )
                    })
                    .unwrap_or(c.distance)
            })
            .collect()
    }
}

/// `x > 0` rounded down to `digits` significant digits (a bound that, printed with them,
/// still holds).
fn round_down(x: f64, digits: i32) -> f64 {
    let m = 10f64.powi(x.log10().floor() as i32 - (digits - 1));
    (x / m).floor() * m
}

/// Relative shortfall of the gap that a start may have ([`SelfContactSet::check_start`]):
/// the check samples the fine points (their distances to the limit surface), the check of
/// a relaxed state also the points one subdivision finer and the pairs between them, and a
/// state relaxed with the gap as a constraint holds it to 1e-7 d; a start that close to the
/// gap is pushed out to it by the solve.
pub const START_GAP_SLACK: f64 = 1e-2;

/// `aᵀ B b` of a 3 × 3 block: a constraint's curvature block contracted with two step
/// directions (the normal step space's entries).
pub fn bilinear(a: [f64; 3], m: &[[f64; 3]; 3], b: [f64; 3]) -> f64 {
    let mut v = 0.0;
    for r in 0..3 {
        for s in 0..3 {
            v += a[r] * m[r][s] * b[s];
        }
    }
    v
}

/// `Ok` if the gap d is finite and > 0.
fn check_gap_value(gap: f64) -> Result<()> {
    if gap.is_finite() && gap > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: "gap",
            value: gap,
            allowed: "the gap must be a finite number > 0 (container radii)".into(),
        })
    }
}

/// Checks a start for self-contact with gap `gap` (default neighbourhood): the gap is a
/// finite number > 0; the positions fit the mesh; the proxy does not cross itself (else an
/// error naming two crossing control faces); no distinct pair is closer than the gap by
/// more than [`START_GAP_SLACK`] on the limit surface (the fine points' distances to the
/// other side's limit surface; else an error naming the gap, the distance found and the
/// allowed range).
pub fn check_start(mesh: &Mesh, x: &[[f64; 3]], gap: f64) -> Result<()> {
    check_gap_value(gap)?;
    SelfContactSet::new(mesh, SelfContactOptions::default())?.check_start(mesh, x, gap)
}

/// The smallest distance between distinct parts of a start on the limit surface when it
/// is closer than (1 − [`START_GAP_SLACK`]) `gap` (None: [`check_start`] accepts it); an
/// error for a bad gap or a start that crosses itself.
pub fn start_gap_shortfall(mesh: &Mesh, x: &[[f64; 3]], gap: f64) -> Result<Option<f64>> {
    check_gap_value(gap)?;
    let set = SelfContactSet::new(mesh, SelfContactOptions::default())?;
    Ok(set.start_shortfall(mesh, x, gap)?.map(|(_, d)| d))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::proximity::tests::Rng;
    use crate::surface::{icosphere, limit_positions, self_intersections};

    /// An icosphere of `level` flattened to the oblate spheroid of semi-axes (1, 1, c):
    /// its top and bottom sheets are 2c apart at the centre.
    fn pancake(level: usize, c: f64) -> (Mesh, Vec<[f64; 3]>) {
        let (mesh, mut x) = icosphere(level).unwrap();
        for p in &mut x {
            p[2] *= c;
        }
        (mesh, x)
    }

    /// The step that squeezes the caps of a sphere towards the equator plane by `s`
    /// (control point z moves by −s z φ(r), φ = 1 for r ≤ 0.4, smoothly 0 from r = 0.7):
    /// at `s = 1` the two sheets over r ≤ 0.4 meet in the plane z = 0.
    fn squeeze(x: &[[f64; 3]], s: f64) -> Vec<[f64; 3]> {
        x.iter()
            .map(|p| {
                let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
                let t = ((r - 0.4) / 0.3).clamp(0.0, 1.0);
                let phi = 1.0 - t * t * (3.0 - 2.0 * t);
                [0.0, 0.0, -s * p[2] * phi]
            })
            .collect()
    }

    fn plus(x: &[[f64; 3]], dx: &[[f64; 3]], a: f64) -> Vec<[f64; 3]> {
        x.iter()
            .zip(dx)
            .map(|(p, q)| [p[0] + a * q[0], p[1] + a * q[1], p[2] + a * q[2]])
            .collect()
    }

    #[test]
    fn fine_limit_stencils_are_subdivision_then_limit() {
        let (mesh, mut x) = icosphere(2).unwrap();
        let mut rng = Rng(1);
        for p in &mut x {
            for c in p.iter_mut() {
                *c += 0.03 * rng.next();
            }
        }
        let set = SelfContactSet::new(&mesh, SelfContactOptions::default()).unwrap();
        let (fine, fx) = loop_subdivide(&mesh, &x).unwrap();
        let want = limit_positions(&fine, &fx);
        let got = set.limit_points(&x);
        assert_eq!(got.len(), fine.n_vertices());
        for (a, b) in got.iter().zip(&want) {
            assert!(dist(*a, *b) < 1e-14, "{a:?} vs {b:?}");
        }
        // the first #V fine limit points are the vertex limit points, with their stencils
        for v in 0..mesh.n_vertices() {
            let mut coarse = limit_position_stencil(&mesh, v);
            coarse.sort_unstable_by_key(|e| e.0);
            let st = set.stencil(v);
            let st: Vec<_> = st.iter().filter(|e| e.1.abs() > 1e-15).collect();
            assert_eq!(st.len(), coarse.len(), "vertex {v}");
            for (a, b) in st.iter().zip(&coarse) {
                assert!(a.0 == b.0 && (a.1 - b.1).abs() < 1e-15, "vertex {v}");
            }
        }
        for i in 0..fine.n_vertices() {
            let s: f64 = set.stencil(i).iter().map(|e| e.1).sum();
            assert!((s - 1.0).abs() < 1e-14);
        }
    }

    /// The twice-subdivided limit points built region by region are those of
    /// `loop_subdivide` twice and `limit_positions`, face by face.
    #[test]
    fn finer_region_matches_subdividing_twice() {
        let (mesh, mut x) = icosphere(2).unwrap();
        let mut rng = Rng(6);
        for p in &mut x {
            for c in p.iter_mut() {
                *c += 0.03 * rng.next();
            }
        }
        let set = SelfContactSet::new(&mesh, SelfContactOptions::default()).unwrap();
        let flagged = vec![true; set.fine.n_faces()];
        let (p, _, faces) = set.finer_region(&x, &flagged);
        let (fine, fx) = loop_subdivide(&mesh, &x).unwrap();
        let (finer, ffx) = loop_subdivide(&fine, &fx).unwrap();
        let want = limit_positions(&finer, &ffx);
        assert_eq!(faces.len(), finer.n_faces());
        for (g, f) in faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (p[f[k]], want[finer.faces()[g][k]]);
                assert!(dist(a, b) < 1e-14, "face {g} corner {k}: {a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn a_round_sphere_has_no_distinct_pair_near_the_gap() {
        // neighbours along the sphere do not face each other (u is tangent to it), and the
        // only facing pairs are antipodal, 2 apart
        for level in [2, 3] {
            let (mesh, x) = icosphere(level).unwrap();
            let set = SelfContactSet::new(&mesh, SelfContactOptions::default()).unwrap();
            let p = set.limit_points(&x);
            let h = mean_edge(&set.edges, &p);
            assert!(set.constraints(&x, 0.01, 0.01).is_empty(), "level {level}");
            assert!(
                set.constraints(&x, 3.5 * h, 0.0).is_empty(),
                "level {level}"
            );
            // a chord at angle θ makes the angle θ/2 with the normals: facing (60°) from a
            // chord of 1 (the radius) on; the coarse level-2 proxy from 0.86
            assert_eq!(set.gap_min(&x, 0.5).unwrap(), None, "level {level}");
            let g = set.gap_min(&x, 1.5).unwrap().expect("far pairs face");
            assert!(g > 0.8 && g < 1.1, "level {level}: {g}");
            check_start(&mesh, &x, 0.01).unwrap();
        }
    }

    /// On a graded mesh, the revolved method-(i) invagination at (1.2, 0.8, 0), level 3
    /// (dense where the profile bends): by the ring criterion alone, neighbours along one
    /// sheet 0.026 apart counted as distinct parts (measured before the facing test); with
    /// it no parts face within 0.1, the state is valid at d = 0.01, and the closest facing
    /// parts are the two arms of the neck's meridional fold (0.104: about twice its
    /// curvature radius), closer than the neck's width across the axis, method (i)'s
    /// `gap_min` (which counts the fold as one sheet: the arc through it is shorter than
    /// c·δ).
    #[test]
    fn a_revolved_invagination_is_valid_and_its_fold_faces_itself() {
        use crate::model::{Confinement, Params};
        let p = Params::new(1.2, Some(0.8), 0.0, Confinement::Confined).unwrap();
        let ax = crate::axisym::solve(&p, &crate::axisym::AxisymOptions::default())
            .unwrap()
            .unwrap();
        let neck = ax.gap_min().expect("facing parts").gap_min;
        let (mesh, x) = crate::solve::start::revolve(3, &ax.eval.samples).unwrap();
        let set = SelfContactSet::new(&mesh, SelfContactOptions::default()).unwrap();
        assert_eq!(set.gap_min(&x, 0.1).unwrap(), None);
        let g = set
            .gap_min(&x, 0.5)
            .unwrap()
            .expect("the neck's fold faces itself");
        assert!(g > 0.1 && g < neck, "gap_min {g}, method (i) {neck}");
        assert!(set.constraints(&x, 0.01, 0.01).is_empty());
        check_start(&mesh, &x, 0.01).unwrap();
    }

    #[test]
    fn broad_phase_is_not_quadratic() {
        let mut counts = Vec::new();
        for level in [4, 5] {
            let (mesh, x) = pancake(level, 0.3);
            let set = SelfContactSet::new(&mesh, SelfContactOptions::default()).unwrap();
            let c = set.broad_phase_counts(&x, 0.005);
            counts.push((level, c));
        }
        let (a, b) = (counts[0].1, counts[1].1);
        // 4× the points: brute force grows 16×, the broad phase ≈ 4×
        let growth = b.tests as f64 / a.tests as f64;
        assert!(
            growth < 6.0 && (b.tests as f64) < 1e-3 * b.brute_force as f64,
            "tests {} → {} (×{growth:.2}) against brute force {} → {}",
            a.tests,
            b.tests,
            a.brute_force,
            b.brute_force
        );
    }

    /// Taylor test of c, ∇ₓc and ∇²ₓc on the control points, for every constraint of a
    /// flattened level-2 sphere whose closest features stay the same under the perturbation.
    #[test]
    fn chained_gradient_and_hessian_pass_taylor_tests() {
        let (mesh, x) = pancake(2, 0.06);
        let set = SelfContactSet::new(&mesh, SelfContactOptions::default()).unwrap();
        let gap = 0.1;
        let cons = set.constraints(&x, gap, 0.1);
        assert!(cons.len() > 20, "{}", cons.len());
        let mut rng = Rng(9);
        let dx: Vec<[f64; 3]> = (0..x.len())
            .map(|_| [rng.next(), rng.next(), rng.next()])
            .collect();
        // h = 1e-2 / 2^k: the observed order of each remainder, the best over consecutive
        // steps whose remainder is above 1e-15 (rounding): at least 2 and 3 (a wrong gradient
        // gives 1 and a wrong Hessian 2 as h → 0; higher-order parts of either sign make
        // single ratios wander before the asymptotic range)
        let hs: Vec<f64> = (0..12).map(|k| 1e-2 / 2f64.powi(k)).collect();
        let mut kinds = std::collections::HashSet::new();
        let mut checked = 0;
        for c in &cons {
            let g: f64 = set
                .gradient(c)
                .iter()
                .map(|(j, v)| v[0] * dx[*j][0] + v[1] * dx[*j][1] + v[2] * dx[*j][2])
                .sum();
            let mut hdd = 0.0;
            set.for_each_hessian_block(c, |i, j, b| {
                for r in 0..3 {
                    for s in 0..3 {
                        hdd += dx[i][r] * b[r][s] * dx[j][s];
                    }
                }
            });
            let at: Vec<SelfContact> = hs
                .iter()
                .map(|&h| set.evaluate(c.kind, c.points, &plus(&x, &dx, h), gap))
                .collect();
            // the steps from which on the closest features stay those of c
            let Some(first) =
                (0..hs.len()).find(|&k| at[k..].iter().all(|e| e.feature == c.feature))
            else {
                continue;
            };
            let r1: Vec<f64> = (0..hs.len())
                .map(|k| (at[k].value - c.value - hs[k] * g).abs())
                .collect();
            let r2: Vec<f64> = (0..hs.len())
                .map(|k| (at[k].value - c.value - hs[k] * g - 0.5 * hs[k] * hs[k] * hdd).abs())
                .collect();
            let order = |r: &[f64]| -> Option<f64> {
                (first + 1..hs.len())
                    .filter(|&k| r[k] > 1e-15)
                    .map(|k| (r[k - 1] / r[k]).log2())
                    .reduce(f64::max)
            };
            let (o1, o2) = (order(&r1), order(&r2));
            if first + 2 > hs.len() || o1.is_none() {
                continue;
            }
            assert!(
                o1.unwrap() > 1.9 && o2.is_none_or(|o| o > 2.8),
                "{:?}: observed orders {o1:?} (first) and {o2:?} (second, None: at rounding); remainders {r1:?} / {r2:?}",
                c.feature,
            );
            kinds.insert(std::mem::discriminant(&c.feature));
            checked += 1;
        }
        assert!(
            checked > 20 && kinds.len() >= 2,
            "{checked} constraints, {} feature kinds",
            kinds.len()
        );
    }

    /// The normal-space row and curvature are the control-point ones contracted with the
    /// normals; the Vertices / no-edge–edge options keep a subset of the rows.
    #[test]
    fn normal_space_rows_and_row_options() {
        let (mesh, x) = pancake(2, 0.06);
        let set = SelfContactSet::new(&mesh, SelfContactOptions::default()).unwrap();
        let cons = set.constraints(&x, 0.1, 0.05);
        let normals = crate::surface::limit_normals(&mesh, &x);
        let mut rng = Rng(2);
        let u: Vec<f64> = (0..x.len()).map(|_| rng.next()).collect();
        let du: Vec<[f64; 3]> = (0..x.len())
            .map(|j| {
                [
                    u[j] * normals[j][0],
                    u[j] * normals[j][1],
                    u[j] * normals[j][2],
                ]
            })
            .collect();
        for c in cons.iter().take(40) {
            let a: f64 = set
                .normal_gradient(c, &normals)
                .iter()
                .map(|(j, v)| v * u[*j])
                .sum();
            let b: f64 = set
                .gradient(c)
                .iter()
                .map(|(j, g)| g[0] * du[*j][0] + g[1] * du[*j][1] + g[2] * du[*j][2])
                .sum();
            assert!((a - b).abs() < 1e-14, "{a} vs {b}");
            let mut ha = 0.0;
            set.for_each_normal_hessian(c, &normals, |i, j, v| ha += u[i] * v * u[j]);
            let mut hb = 0.0;
            set.for_each_hessian_block(c, |i, j, blk| {
                for r in 0..3 {
                    for s in 0..3 {
                        hb += du[i][r] * blk[r][s] * du[j][s];
                    }
                }
            });
            assert!((ha - hb).abs() < 1e-12 * (1.0 + hb.abs()), "{ha} vs {hb}");
        }
        let lean = SelfContactSet::new(
            &mesh,
            SelfContactOptions {
                points: ContactPoints::Vertices,
                edge_edge: false,
                ..SelfContactOptions::default()
            },
        )
        .unwrap();
        let few = lean.constraints(&x, 0.1, 0.05);
        assert!(!few.is_empty() && few.len() < cons.len());
        let all: std::collections::HashSet<Feature> = cons.iter().map(|c| c.feature).collect();
        for c in &few {
            assert!(c.kind == PairKind::PointTriangle && c.points[0] < mesh.n_vertices());
            assert!(all.contains(&c.feature), "{:?}", c.feature);
        }
    }

    #[test]
    fn forces_are_equal_and_opposite() {
        let (mesh, x) = pancake(2, 0.06);
        let set = SelfContactSet::new(&mesh, SelfContactOptions::default()).unwrap();
        let cons = set.constraints(&x, 0.1, 0.05);
        let mut rng = Rng(4);
        let lambda: Vec<f64> = cons.iter().map(|_| 1.0 + rng.next()).collect();
        let rep = set.report(&x, &cons, &lambda);
        let sum: f64 = lambda.iter().sum();
        assert_eq!(rep.pairs, cons.len());
        assert!(
            rep.force_total < 1e-12 * sum && rep.pair_imbalance_max < 1e-13 * 2.0,
            "total {:e}, worst pair {:e}",
            rep.force_total,
            rep.pair_imbalance_max
        );
        let pmin = rep.pressure_min.unwrap();
        assert!(pmin > 0.0, "{pmin}");
        // each pair's force on its first side has magnitude λ, pointing away from the other
        let c = &cons[0];
        let first = if c.kind == PairKind::PointTriangle {
            1
        } else {
            2
        };
        let mut f = [0.0; 3];
        for a in 0..first {
            for k in 0..3 {
                f[k] -= lambda[0] * c.gradient[3 * a + k];
            }
        }
        assert!((norm(f) - lambda[0]).abs() < 1e-12 * lambda[0]);
        // an adhesive (negative) multiplier shows as a negative pressure
        let mut neg = vec![0.0; cons.len()];
        neg[0] = -1.0;
        assert!(set.report(&x, &cons, &neg).pressure_min.unwrap() < 0.0);
        assert_eq!(
            set.report(&x, &cons, &vec![0.0; cons.len()]).pressure_min,
            None
        );
    }

    /// Two sheets of a sphere squeezed through each other (the caps pushed 1.2× of the way
    /// to the equator plane cross there): the collision check stops the step before they
    /// cross; a rigid motion or an expansion is not shortened.
    #[test]
    fn sheets_moved_through_each_other_are_stopped_before_crossing() {
        let (mesh, x) = icosphere(3).unwrap();
        let set = SelfContactSet::new(&mesh, SelfContactOptions::default()).unwrap();
        let d = 0.01;
        let dx = squeeze(&x, 1.2);
        assert!(!self_intersections(&mesh, &plus(&x, &dx, 1.0))
            .unwrap()
            .is_empty());
        let lim = set.max_step(&x, &dx, d);
        assert!(lim.alpha < 1.0 / 1.2 && lim.alpha > 0.8, "{lim:?}");
        let stop = plus(&x, &dx, lim.alpha);
        assert!(self_intersections(&mesh, &stop).unwrap().is_empty());
        let cons = set.constraints(&stop, d, 0.0);
        let worst = cons
            .iter()
            .map(|c| c.distance)
            .fold(f64::INFINITY, f64::min);
        assert!(
            cons.iter().all(|c| c.distance >= d * (1.0 - 1e-12)),
            "{worst}"
        );
        let translate = vec![[0.3, -0.2, 0.1]; x.len()];
        assert_eq!(set.max_step(&x, &translate, d).alpha, 1.0);
        let grow: Vec<[f64; 3]> = x
            .iter()
            .map(|p| [0.5 * p[0], 0.5 * p[1], 0.5 * p[2]])
            .collect();
        assert_eq!(set.max_step(&x, &grow, d).alpha, 1.0);
        // a squeeze that stops short of contact is not shortened either
        assert_eq!(set.max_step(&x, &squeeze(&x, 0.5), d).alpha, 1.0);
    }

    /// A sphere squeezed against itself: the two caps pushed together stop at the gap d,
    /// measured one subdivision finer than the constraint points (≥ d(1 − 1e-6)), and not
    /// far above it (the stop is tight).
    #[test]
    fn a_sphere_squeezed_against_itself_stops_at_the_gap() {
        let (mesh, x) = icosphere(3).unwrap();
        let set = SelfContactSet::new(&mesh, SelfContactOptions::default()).unwrap();
        let d = 0.01;
        let dx = squeeze(&x, 1.0);
        let lim = set.max_step(&x, &dx, d);
        let stop = plus(&x, &dx, lim.alpha);
        let gap = set
            .gap_min(&stop, 2.0 * d)
            .unwrap()
            .expect("the sheets are in contact");
        assert!(
            gap >= d * (1.0 - 1e-6) && gap <= 1.02 * d,
            "α = {}, gap on the finer sampling {gap:.9e} for d = {d}",
            lim.alpha
        );
        // and the set's rows there: the active pairs sit at d
        let cons = set.constraints(&stop, d, 1e-6 * d);
        assert!(!cons.is_empty());
        assert!(cons.iter().all(|c| c.value <= 1e-12));
    }

    #[test]
    fn starts_that_cross_or_violate_the_gap_are_refused() {
        // the north cap (z > 0.6) moved down by 1.8, through the south cap
        let (mesh, mut x) = icosphere(3).unwrap();
        for p in x.iter_mut() {
            if p[2] > 0.6 {
                p[2] -= 1.8;
            }
        }
        let e = check_start(&mesh, &x, 0.01).unwrap_err().to_string();
        assert!(e.contains("crosses itself: control faces"), "{e}");
        // a flattened sphere whose sheets are 0.04 apart at the centre, with d = 0.05
        let (mesh, x) = pancake(3, 0.02);
        let e = check_start(&mesh, &x, 0.05).unwrap_err().to_string();
        assert!(
            e.starts_with("invalid gap = 0.05: distinct parts of the start are")
                && e.contains("allowed: 0 < gap ≤"),
            "{e}"
        );
        assert!(!e.contains('\n'));
        // the bound the message gives is the one that is accepted
        let bound: f64 = e.rsplit("≤ ").next().unwrap().parse().unwrap();
        assert!(bound < 0.04, "{e}");
        check_start(&mesh, &x, bound).unwrap();
        assert!(check_start(&mesh, &x, 1.001 * bound).is_err());
        // a start closer than the gap by less than START_GAP_SLACK is accepted (the solve
        // pushes it out to d): the bound lies that much above the distance found
        let dist: f64 = e
            .split("start are ")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let rel = bound * (1.0 - START_GAP_SLACK) / dist - 1.0;
        assert!(rel.abs() < 1e-6, "{dist} {bound}");
        check_start(&mesh, &x, 1.005 * dist).unwrap();
        for bad in [0.0, -0.01, f64::NAN, f64::INFINITY] {
            let e = check_start(&mesh, &x, bad).unwrap_err().to_string();
            assert!(e.starts_with("invalid gap = "), "{e}");
        }
    }
}
