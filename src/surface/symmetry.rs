//! The symmetry of a shape, computed from the shape (docs/conventions.md §8): its point
//! group (Schoenflies symbol), rotation axis, mirror planes, and the orientation of a
//! slit-like invagination relative to the field.
//!
//! The limit surface is sampled by the limit points of the once-subdivided control mesh
//! (spacing h, the mean edge of that fine limit mesh), each weighted by a third of the area
//! of its fine triangles. A candidate orthogonal map `g` about the area centroid `c` is a
//! symmetry when its *defect*
//!
//! `D(g) = ( Σ_p w_p dist(c + g(p − c), S_h)² / Σ_p w_p )^{1/2}`,
//!
//! the weighted RMS distance of the mapped samples from the piecewise-linear fine limit
//! surface `S_h`, is at most `tolerance · h` (default 0.1 h). Measured on the relaxed
//! confined (1.2, 0.8, 0) state at level 4: its symmetries have defects up to 0.010 h (the
//! chord error of `S_h` and the mesh's own asymmetry), the nearest non-symmetry 0.70 h; on
//! shapes fitted at level 3 (validation section `symmetry`) a bump of amplitude 0.2 breaks
//! a mirror plane by 0.21 h, while r = 1 + 0.25 cos θ (a sphere shifted by 0.25 to first
//! order) misses its σh only by 0.053 h.
//! Distances are capped at 2h (a grid query of that radius); above [`MAX_SAMPLES`] samples
//! every k-th one is used (k the smallest that keeps at most that many).
//!
//! Candidates: the principal axes of the area second moment `Σ w (p − c)(p − c)ᵀ` and the
//! field direction f. An axis is C∞ when three rotations by unrelated angles (47°, 104°,
//! 148°) pass, else of the largest order n ≤ 6 whose rotation by 2π/n passes. Mirror planes:
//! normals along the candidates, for an axis of order n ≥ 3 also the planes containing it
//! (scanned every 2° and refined). The group follows from the principal axis (highest order;
//! among equals the one along f, else the most distinct principal moment), the mirror
//! normal along it (σh), mirror planes containing it (σv), perpendicular 2-fold axes among
//! the candidates (D groups) and the inversion (Ci). Dihedral groups with n ≥ 3 are found
//! only when a perpendicular 2-fold axis is a principal axis (an approximation stated here;
//! the vesicle shapes of the paper have n ≤ 2 or C∞).
//!
//! The slit (§8): the *invaginated part* is the set of samples deeper than
//! [`INVAGINATION_DEPTH`] inside the convex hull of the shape (the membrane lining an
//! invagination or a dimple; empty for a convex shape). The hull is the intersection of the
//! half-spaces `x·u ≤ max_q q·u` over 1000 directions u (a Fibonacci set; the polyhedral hull
//! is within R(1 − cos 0.06) ≈ 2e-3 R of the true one), and a sample's depth is its
//! smallest slack `max_q q·u − p·u` over them. For a shape without a C∞ axis whose invaginated part has at least 1 % of
//! the area, the slit normal is the eigenvector of the smallest second moment of that part
//! about its own centroid, `slit_angle_to_field = asin|f·s|` in degrees (0: the slit's plane
//! contains f, "parallel"; 90: f normal to it, "perpendicular"), and `slit_aspect` the ratio
//! √(m₂/m₁) of its middle to smallest moment (1 for a round neck, large for a slit).

use super::loop_basis::{limit_positions, loop_subdivide};
use super::mesh::Mesh;
use super::proximity::{point_triangle_distance_sq, Aabb, Grid};
use crate::error::{Error, Result};
use crate::vec3::{cross, dot, norm, normalize, sub};
use std::f64::consts::PI;

/// Options of [`symmetry`].
#[derive(Debug, Clone, Copy)]
pub struct SymmetryOptions {
    /// The defect a symmetry may have, in units of the fine sample spacing h.
    pub tolerance: f64,
}

impl Default for SymmetryOptions {
    fn default() -> Self {
        SymmetryOptions { tolerance: 0.1 }
    }
}

/// How many mirror planes a shape has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MirrorCount {
    /// A finite number (their normals in [`Symmetry::mirror_normals`]).
    Finite(usize),
    /// Infinitely many: every plane containing a C∞ axis (and, for D∞h, the one normal to
    /// it, listed in [`Symmetry::mirror_normals`]).
    Infinite,
}

/// The symmetry of a shape ([`symmetry`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Symmetry {
    /// Schoenflies symbol: "Kh" (sphere), "D∞h", "C∞v", "C∞", "Dnh", "Dnd", "Dn", "Cnh",
    /// "Cnv", "Cn", "Cs", "Ci", "C1".
    pub group: String,
    /// The principal rotation axis (unit, sign: towards f where not normal to it), if any.
    pub axis: Option<[f64; 3]>,
    /// Its order: `Some(n)`, or `None` for C∞ (no axis: 1).
    pub axis_order: Option<usize>,
    /// The number of mirror planes.
    pub mirror_planes: MirrorCount,
    /// The unit normals of the finitely many mirror planes found (for C∞v none, for D∞h the
    /// equatorial one).
    pub mirror_normals: Vec<[f64; 3]>,
    /// The slit's plane normal, when the shape has a slit-like invagination.
    pub slit_normal: Option<[f64; 3]>,
    /// Angle between f and the slit's plane (degrees, 0–90).
    pub slit_angle_to_field: Option<f64>,
    /// √(m₂/m₁) of the invaginated part.
    pub slit_aspect: Option<f64>,
    /// The area fraction of the invaginated part.
    pub invaginated_fraction: f64,
    /// The fine sample spacing h and the absolute tolerance used.
    pub spacing: f64,
    /// See `spacing`.
    pub tolerance: f64,
    /// The largest defect among the maps accepted as symmetries and the smallest among those
    /// rejected, in units of h (the margins of the decision; None where there were none; a
    /// rejected defect is summed only up to [`REJECT_CAP`] tolerances, so a value there is a
    /// lower bound).
    pub accepted_max: Option<f64>,
    /// See `accepted_max`.
    pub rejected_min: Option<f64>,
}

impl Symmetry {
    /// The JSON keys of docs/conventions.md §8: `symmetry`, `mirror_planes` (a count, or
    /// "infinite"), `mirror_normals`, `axis`, `axis_order` (null for ∞), `slit_normal`,
    /// `slit_angle_to_field`, `slit_aspect`, `invaginated_fraction`, `symmetry_tolerance`.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "symmetry": self.group,
            "mirror_planes": match self.mirror_planes {
                MirrorCount::Finite(n) => serde_json::json!(n),
                MirrorCount::Infinite => serde_json::json!("infinite"),
            },
            "mirror_normals": self.mirror_normals,
            "axis": self.axis,
            "axis_order": self.axis_order,
            "slit_normal": self.slit_normal,
            "slit_angle_to_field": self.slit_angle_to_field,
            "slit_aspect": self.slit_aspect,
            "invaginated_fraction": self.invaginated_fraction,
            "symmetry_tolerance": self.tolerance,
            "symmetry_margins": [self.accepted_max, self.rejected_min],
        })
    }
}

/// The slit of a shape ([`Sampled::slit`]).
#[derive(Debug, Default)]
struct Slit {
    fraction: f64,
    normal: Option<[f64; 3]>,
    angle: Option<f64>,
    aspect: Option<f64>,
}

/// The sampled limit surface: points, weights, normals, and a grid over its fine triangles.
struct Sampled {
    p: Vec<[f64; 3]>,
    w: Vec<f64>,
    tris: Vec<[usize; 3]>,
    grid: Grid,
    h: f64,
    c: [f64; 3],
}

impl Sampled {
    fn new(mesh: &Mesh, x: &[[f64; 3]]) -> Result<Sampled> {
        mesh.check_positions(x)?;
        let (fine, fx) = loop_subdivide(mesh, x)?;
        let p = limit_positions(&fine, &fx);
        let tris: Vec<[usize; 3]> = fine.faces().to_vec();
        let mut w = vec![0.0; p.len()];
        let mut edge_sum = 0.0;
        for t in &tris {
            let a = 0.5 * norm(cross(sub(p[t[1]], p[t[0]]), sub(p[t[2]], p[t[0]])));
            for &i in t {
                w[i] += a / 3.0;
            }
            for k in 0..3 {
                edge_sum += norm(sub(p[t[(k + 1) % 3]], p[t[k]]));
            }
        }
        let h = edge_sum / (3 * tris.len()).max(1) as f64;
        let total: f64 = w.iter().sum();
        if !(total > 0.0 && h > 0.0) {
            return Err(Error::Infeasible(
                "symmetry: the limit surface has no area".into(),
            ));
        }
        let mut c = [0.0; 3];
        for (pi, wi) in p.iter().zip(&w) {
            for k in 0..3 {
                c[k] += wi * pi[k] / total;
            }
        }
        let boxes = tris
            .iter()
            .map(|t| Aabb::of(&[p[t[0]], p[t[1]], p[t[2]]], 0.0))
            .collect();
        let grid = Grid::new(boxes, 2.0 * h);
        Ok(Sampled {
            p,
            w,
            tris,
            grid,
            h,
            c,
        })
    }

    /// Distance from `q` to the fine limit triangles, capped at 2h.
    fn distance(&self, q: [f64; 3], buf: &mut Vec<u32>) -> f64 {
        let cap = 2.0 * self.h;
        let b = Aabb::of(&[q], cap);
        buf.clear();
        self.grid.query(&b, buf);
        let mut best = cap * cap;
        for &t in buf.iter() {
            let t = self.tris[t as usize];
            let (d2, _) =
                point_triangle_distance_sq(&[q, self.p[t[0]], self.p[t[1]], self.p[t[2]]]);
            best = best.min(d2);
        }
        best.sqrt()
    }

    /// The defect D(g) of the orthogonal map `g` (a 3×3 matrix, rows) about the centroid, in
    /// units of h; over every `stride`-th sample. With `cap`, the sum stops as soon as it
    /// proves D > cap (the partial sum over the total weight already exceeds cap²h²: the
    /// terms are ≥ 0), and that lower bound is returned.
    fn defect_capped(&self, g: &[[f64; 3]; 3], stride: usize, cap: Option<f64>) -> f64 {
        let mut buf = Vec::new();
        let stride = stride.max(1);
        let wt: f64 = self.w.iter().step_by(stride).sum();
        let limit = cap.map_or(f64::INFINITY, |c| (c * self.h).powi(2) * wt);
        let mut s = 0.0;
        for (k, i) in (0..self.p.len()).step_by(stride).enumerate() {
            let r = sub(self.p[i], self.c);
            let gr = [dot(g[0], r), dot(g[1], r), dot(g[2], r)];
            let q = [self.c[0] + gr[0], self.c[1] + gr[1], self.c[2] + gr[2]];
            let d = self.distance(q, &mut buf);
            s += self.w[i] * d * d;
            if k % 64 == 63 && s > limit {
                break;
            }
        }
        (s / wt).sqrt() / self.h
    }

    /// [`Sampled::defect_capped`] without a cap.
    fn defect(&self, g: &[[f64; 3]; 3], stride: usize) -> f64 {
        self.defect_capped(g, stride, None)
    }

    /// The slit of the module documentation: the invaginated part's area fraction and, for a
    /// shape that is not `round` (C∞ or spherical) with at least 1 % of its area there, the
    /// direction of its smallest second moment (sign towards `f`), its angle to `f` and
    /// `√(m₂/m₁)`.
    fn slit(&self, f: [f64; 3], round: bool) -> Slit {
        let inv = self.invaginated();
        let total: f64 = self.w.iter().sum();
        let fraction = inv.iter().map(|&i| self.w[i]).sum::<f64>() / total;
        if round || fraction < 0.01 || inv.len() < 3 {
            return Slit {
                fraction,
                ..Slit::default()
            };
        }
        let (m, v, _, _) = self.moments(&inv);
        let normal = orient(v[0], f);
        Slit {
            fraction,
            normal: Some(normal),
            angle: Some(dot(normal, f).abs().min(1.0).asin().to_degrees()),
            aspect: Some(if m[0] > 0.0 {
                (m[1] / m[0]).sqrt()
            } else {
                f64::INFINITY
            }),
        }
    }

    /// The samples deeper than [`INVAGINATION_DEPTH`] inside the (polyhedral) convex hull.
    fn invaginated(&self) -> Vec<usize> {
        let m = HULL_DIRECTIONS;
        let golden = PI * (3.0 - 5f64.sqrt());
        let dirs: Vec<[f64; 3]> = (0..m)
            .map(|k| {
                let z = 1.0 - (2 * k + 1) as f64 / m as f64;
                let r = (1.0 - z * z).max(0.0).sqrt();
                let t = golden * k as f64;
                [r * t.cos(), r * t.sin(), z]
            })
            .collect();
        let support: Vec<f64> = dirs
            .iter()
            .map(|&u| {
                self.p
                    .iter()
                    .map(|&q| dot(q, u))
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .collect();
        (0..self.p.len())
            .filter(|&i| {
                dirs.iter()
                    .zip(&support)
                    .all(|(&u, &h)| h - dot(self.p[i], u) > INVAGINATION_DEPTH)
            })
            .collect()
    }

    /// The area second moment about `c` of the samples `sel`, and its eigenpairs (ascending).
    fn moments(&self, sel: &[usize]) -> ([f64; 3], [[f64; 3]; 3], [f64; 3], f64) {
        let wsum: f64 = sel.iter().map(|&i| self.w[i]).sum();
        let mut c = [0.0; 3];
        for &i in sel {
            for k in 0..3 {
                c[k] += self.w[i] * self.p[i][k] / wsum;
            }
        }
        let mut m = nalgebra::Matrix3::<f64>::zeros();
        for &i in sel {
            let r = sub(self.p[i], c);
            for a in 0..3 {
                for b in 0..3 {
                    m[(a, b)] += self.w[i] * r[a] * r[b] / wsum;
                }
            }
        }
        let eig = nalgebra::SymmetricEigen::new(m);
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let vals = [
            eig.eigenvalues[idx[0]],
            eig.eigenvalues[idx[1]],
            eig.eigenvalues[idx[2]],
        ];
        let vecs = idx.map(|j| {
            let v = eig.eigenvectors.column(j);
            normalize([v[0], v[1], v[2]])
        });
        (vals, vecs, c, wsum)
    }
}

/// The rotation by `angle` about the unit `axis` (Rodrigues), as rows.
fn rotation(axis: [f64; 3], angle: f64) -> [[f64; 3]; 3] {
    let (s, c) = angle.sin_cos();
    let [x, y, z] = axis;
    let t = 1.0 - c;
    [
        [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
        [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
        [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
    ]
}

/// The reflection in the plane through the centroid with unit normal `n`: `I − 2nnᵀ`.
fn reflection(n: [f64; 3]) -> [[f64; 3]; 3] {
    let mut g = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            g[a][b] = f64::from(u8::from(a == b)) - 2.0 * n[a] * n[b];
        }
    }
    g
}

/// Directions parallel to within 1°.
fn parallel(a: [f64; 3], b: [f64; 3]) -> bool {
    dot(a, b).abs() > (1.0f64).to_radians().cos()
}

/// Adds `d` to `set` unless a parallel direction is there.
fn push_distinct(set: &mut Vec<[f64; 3]>, d: [f64; 3]) {
    if !set.iter().any(|&s| parallel(s, d)) {
        set.push(d);
    }
}

/// A unit vector normal to `a`.
fn normal_to(a: [f64; 3]) -> [f64; 3] {
    let t = if a[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    normalize(cross(a, t))
}

/// A candidate's defect is summed only until it exceeds this many tolerances (then it is
/// rejected and its recorded defect is that lower bound: `rejected_min` ≥ 10 tolerances
/// means "at least").
pub const REJECT_CAP: f64 = 10.0;

/// The most samples a defect is computed on.
pub const MAX_SAMPLES: usize = 20_000;

/// Directions of the polyhedral convex hull of [`Sampled::invaginated`].
const HULL_DIRECTIONS: usize = 1000;

/// How deep inside the convex hull a sample lies to belong to the invaginated part
/// (container radii).
pub const INVAGINATION_DEPTH: f64 = 0.02;

/// Unrelated angles for the C∞ test (47°, 104°, 148°).
const GENERIC_ANGLES: [f64; 3] = [47.0, 104.0, 148.0];

/// The highest rotation order of the shape about `axis` that is tested.
pub const MAX_ORDER: usize = 6;

/// The symmetry of the limit surface of control points `x` on `mesh`, with the field
/// along the unit `field_dir` (see the module documentation for the method).
pub fn symmetry(
    mesh: &Mesh,
    x: &[[f64; 3]],
    field_dir: [f64; 3],
    opts: &SymmetryOptions,
) -> Result<Symmetry> {
    if !(opts.tolerance > 0.0 && opts.tolerance.is_finite()) {
        return Err(Error::Infeasible(format!(
            "symmetry tolerance {}: must be positive and finite",
            opts.tolerance
        )));
    }
    let s = Sampled::new(mesh, x)?;
    let f = normalize(field_dir);
    let tol = opts.tolerance;
    let all: Vec<usize> = (0..s.p.len()).collect();
    let (mom, axes, _, _) = s.moments(&all);
    let mut accepted_max: Option<f64> = None;
    let mut rejected_min: Option<f64> = None;
    let stride = s.p.len().div_ceil(MAX_SAMPLES);
    let mut passes = |g: &[[f64; 3]; 3]| {
        let d = s.defect_capped(g, stride, Some(REJECT_CAP * tol));
        if d > tol {
            rejected_min = Some(rejected_min.map_or(d, |r: f64| r.min(d)));
        } else {
            accepted_max = Some(accepted_max.map_or(d, |r: f64| r.max(d)));
        }
        d <= tol
    };
    // candidate axes: the principal axes, then f
    let mut cands: Vec<[f64; 3]> = Vec::new();
    for a in axes {
        push_distinct(&mut cands, a);
    }
    push_distinct(&mut cands, f);
    // the order of each candidate (usize::MAX for ∞)
    let orders: Vec<usize> = cands
        .iter()
        .map(|&a| {
            if GENERIC_ANGLES
                .iter()
                .all(|&t| passes(&rotation(a, t.to_radians())))
            {
                return usize::MAX;
            }
            (2..=MAX_ORDER)
                .rev()
                .find(|&n| passes(&rotation(a, 2.0 * PI / n as f64)))
                .unwrap_or(1)
        })
        .collect();
    // how distinct a principal moment is (for ties among equal orders)
    let distinctness = |a: [f64; 3]| -> f64 {
        (0..3)
            .filter(|&k| parallel(axes[k], a))
            .map(|k| {
                (0..3)
                    .filter(|&j| j != k)
                    .map(|j| (mom[k] - mom[j]).abs())
                    .fold(f64::INFINITY, f64::min)
            })
            .next()
            .unwrap_or(0.0)
    };
    let top = orders.iter().copied().max().unwrap_or(1);
    let infinite_axes = orders.iter().filter(|&&o| o == usize::MAX).count();
    let principal = if top >= 2 {
        let mut best: Option<usize> = None;
        for (i, &o) in orders.iter().enumerate() {
            if o != top {
                continue;
            }
            best = Some(match best {
                None => i,
                Some(b) => {
                    let (fi, fb) = (parallel(cands[i], f), parallel(cands[b], f));
                    if fi != fb {
                        if fi {
                            i
                        } else {
                            b
                        }
                    } else if distinctness(cands[i]) > distinctness(cands[b]) {
                        i
                    } else {
                        b
                    }
                }
            });
        }
        best
    } else {
        None
    };
    // mirror planes
    let mut mirrors: Vec<[f64; 3]> = Vec::new();
    let mut sigma_v_infinite = false;
    for &c in &cands {
        if passes(&reflection(c)) {
            push_distinct(&mut mirrors, c);
        }
    }
    if let Some(pi) = principal {
        let a = cands[pi];
        let o = orders[pi];
        if o == usize::MAX {
            // one plane containing the axis stands for all (C∞)
            let m = normal_to(a);
            sigma_v_infinite = passes(&reflection(m));
            mirrors.retain(|&m| parallel(m, a));
        } else if o >= 3 {
            // planes containing the axis: scan the normals ⊥ a every 2° on a subsample
            let u = normal_to(a);
            let v = cross(a, u);
            let dir = |phi: f64| {
                normalize([
                    u[0] * phi.cos() + v[0] * phi.sin(),
                    u[1] * phi.cos() + v[1] * phi.sin(),
                    u[2] * phi.cos() + v[2] * phi.sin(),
                ])
            };
            let step = 2f64.to_radians();
            let scan: Vec<f64> = (0..90)
                .map(|k| s.defect(&reflection(dir(k as f64 * step)), 4 * stride))
                .collect();
            for k in 0..90 {
                let (l, r) = (scan[(k + 89) % 90], scan[(k + 1) % 90]);
                if scan[k] <= l && scan[k] <= r && scan[k] < 10.0 * tol {
                    // golden-section refinement on [φ − step, φ + step]
                    let (mut lo, mut hi) = ((k as f64 - 1.0) * step, (k as f64 + 1.0) * step);
                    let g = 0.5 * (5f64.sqrt() - 1.0);
                    for _ in 0..20 {
                        let m1 = hi - g * (hi - lo);
                        let m2 = lo + g * (hi - lo);
                        if s.defect(&reflection(dir(m1)), 4 * stride)
                            < s.defect(&reflection(dir(m2)), 4 * stride)
                        {
                            hi = m2;
                        } else {
                            lo = m1;
                        }
                    }
                    let m = dir(0.5 * (lo + hi));
                    if passes(&reflection(m)) {
                        push_distinct(&mut mirrors, m);
                    }
                }
            }
        }
    }
    let sphere = infinite_axes >= 2;
    let (group, axis, axis_order, mirror_planes) = if sphere {
        ("Kh".to_string(), None, None, MirrorCount::Infinite)
    } else if let Some(pi) = principal {
        let a = orient(cands[pi], f);
        let o = orders[pi];
        let sigma_h = mirrors.iter().any(|&m| parallel(m, a));
        if o == usize::MAX {
            let g = match (sigma_h, sigma_v_infinite) {
                (true, _) => "D∞h",
                (false, true) => "C∞v",
                (false, false) => "C∞",
            };
            let count = if sigma_v_infinite {
                MirrorCount::Infinite
            } else {
                MirrorCount::Finite(mirrors.len())
            };
            (g.to_string(), Some(a), None, count)
        } else {
            let sigma_v = mirrors
                .iter()
                .filter(|&&m| dot(m, a).abs() < (89f64).to_radians().cos())
                .count();
            let perp_c2 = cands
                .iter()
                .zip(&orders)
                .any(|(&c, &oc)| oc >= 2 && dot(c, a).abs() < (89f64).to_radians().cos());
            let g = if perp_c2 {
                if sigma_h {
                    format!("D{o}h")
                } else if sigma_v > 0 {
                    format!("D{o}d")
                } else {
                    format!("D{o}")
                }
            } else if sigma_h {
                format!("C{o}h")
            } else if sigma_v > 0 {
                format!("C{o}v")
            } else {
                format!("C{o}")
            };
            (g, Some(a), Some(o), MirrorCount::Finite(mirrors.len()))
        }
    } else if !mirrors.is_empty() {
        let n = mirrors.len();
        ("Cs".to_string(), None, Some(1), MirrorCount::Finite(n))
    } else {
        let inv = [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
        let g = if passes(&inv) { "Ci" } else { "C1" };
        (g.to_string(), None, Some(1), MirrorCount::Finite(0))
    };
    let mirror_normals: Vec<[f64; 3]> = mirrors.iter().map(|&m| orient(m, f)).collect();
    let round = axis_order.is_none() && axis.is_some() || sphere;
    let slit = s.slit(f, round);
    Ok(Symmetry {
        group,
        axis,
        axis_order,
        mirror_planes,
        mirror_normals,
        slit_normal: slit.normal,
        slit_angle_to_field: slit.angle,
        slit_aspect: slit.aspect,
        invaginated_fraction: slit.fraction,
        spacing: s.h,
        tolerance: tol * s.h,
        accepted_max,
        rejected_min,
    })
}

/// `d` with its sign chosen towards f (or, normal to f, with its largest component positive).
fn orient(d: [f64; 3], f: [f64; 3]) -> [f64; 3] {
    let s = dot(d, f);
    let flip = if s.abs() > 1e-9 {
        s < 0.0
    } else {
        let k = (0..3)
            .max_by(|&i, &j| d[i].abs().total_cmp(&d[j].abs()))
            .unwrap_or(0);
        d[k] < 0.0
    };
    if flip {
        [-d[0], -d[1], -d[2]]
    } else {
        d
    }
}

/// The point group of a surface of revolution given by its profile `(ρ, z)` from one axis
/// point to the other (method (i), docs/conventions.md §8): "D∞h" when the profile is its
/// own mirror image in the plane z = z_c normal to the axis (z_c the area-weighted mean
/// height), else "C∞v"; with the defect, the area-weighted (ρ ds) RMS distance of the
/// mirrored samples from the profile polyline, relative to the profile's length. The
/// tolerance is [`PROFILE_TOLERANCE`] (method (i) profiles are exact to the integrator's
/// tolerance; the polyline's chord error is below 1e-5 of the length for the usual sampling).
pub fn profile_symmetry(profile: &[(f64, f64)]) -> (&'static str, f64) {
    let n = profile.len();
    if n < 3 {
        return ("C∞v", f64::INFINITY);
    }
    let seg = |i: usize| {
        let (a, b) = (profile[i], profile[i + 1]);
        ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt()
    };
    let length: f64 = (0..n - 1).map(seg).sum();
    // area weights ρ ds at the samples
    let w: Vec<f64> = (0..n)
        .map(|i| {
            let ds =
                0.5 * (if i > 0 { seg(i - 1) } else { 0.0 } + if i + 1 < n { seg(i) } else { 0.0 });
            profile[i].0.abs() * ds
        })
        .collect();
    let wsum: f64 = w.iter().sum();
    if !(wsum > 0.0 && length > 0.0) {
        return ("C∞v", f64::INFINITY);
    }
    let zc = profile.iter().zip(&w).map(|(p, wi)| p.1 * wi).sum::<f64>() / wsum;
    let dist_to_polyline = |q: (f64, f64)| {
        (0..n - 1)
            .map(|i| {
                let (a, b) = (profile[i], profile[i + 1]);
                let (dx, dy) = (b.0 - a.0, b.1 - a.1);
                let l2 = dx * dx + dy * dy;
                let t = if l2 > 0.0 {
                    (((q.0 - a.0) * dx + (q.1 - a.1) * dy) / l2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (px, py) = (a.0 + t * dx, a.1 + t * dy);
                ((q.0 - px).powi(2) + (q.1 - py).powi(2)).sqrt()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let s: f64 = profile
        .iter()
        .zip(&w)
        .map(|(p, wi)| wi * dist_to_polyline((p.0, 2.0 * zc - p.1)).powi(2))
        .sum();
    let defect = (s / wsum).sqrt() / length;
    (
        if defect <= PROFILE_TOLERANCE {
            "D∞h"
        } else {
            "C∞v"
        },
        defect,
    )
}

/// The relative defect below which a profile is mirror-symmetric ([`profile_symmetry`]).
pub const PROFILE_TOLERANCE: f64 = 1e-3;
