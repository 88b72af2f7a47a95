//! Mesh connectivity, kept apart from vertex positions (geometry-central's `SurfaceMesh` /
//! `VertexPositionGeometry` split).
//!
//! A [`Mesh`] is a closed, consistently oriented, manifold triangle mesh of genus 0: the
//! control mesh of a Loop subdivision surface (Loop 1987). It stores the faces
//! (`#F × 3` vertex indices, counter-clockwise seen from outside), the one-ring of every
//! vertex in counter-clockwise order, and the faces around every vertex in the same order.
//! Positions are a separate `&[[f64; 3]]` (`#V × 3`), checked by [`Mesh::check_positions`].

use crate::error::{Error, Result};
use std::collections::HashMap;

/// Smallest and largest valence accepted (Loop's scheme and the evaluator handle 3..=12).
pub const VALENCE_RANGE: (usize, usize) = (3, 12);

/// Largest coordinate size accepted in positions (lengths in container radii): products of
/// up to six coordinates (volumes, squared areas) stay far from f64 overflow, and a vertex
/// at 1e300 is refused naming it instead of overflowing the face checks.
pub const MAX_COORDINATE: f64 = 1e6;

/// A closed oriented manifold triangle mesh of genus 0 (connectivity only).
#[derive(Debug, Clone)]
pub struct Mesh {
    n_vertices: usize,
    faces: Vec<[usize; 3]>,
    /// `rings[v]`: neighbours of `v` in counter-clockwise order (seen from outside).
    rings: Vec<Vec<usize>>,
    /// `ring_faces[v][j]`: the face `(v, rings[v][j], rings[v][j+1 mod k])`.
    ring_faces: Vec<Vec<usize>>,
    /// Directed edge `(a, b)` → the face that contains it.
    directed: HashMap<(usize, usize), usize>,
}

fn key(a: usize, b: usize) -> (usize, usize) {
    if a < b {
        (a, b)
    } else {
        (b, a)
    }
}

impl Mesh {
    /// Builds and validates the connectivity of `faces` (`#F × 3`) on `n_vertices` vertices.
    ///
    /// Refused, with an error naming the element: an index out of range, a degenerate face
    /// (a repeated vertex), a duplicate face (same vertex set), a boundary edge (open mesh),
    /// an edge shared by more than two faces (non-manifold edge), an edge traversed twice in
    /// the same direction (inconsistent orientation), a vertex in no face, a vertex whose
    /// faces form more than one fan (non-manifold vertex), more than one connected
    /// component, Euler characteristic ≠ 2 (genus ≠ 0), a valence outside 3..=12.
    pub fn new(n_vertices: usize, faces: Vec<[usize; 3]>) -> Result<Mesh> {
        if faces.is_empty() {
            return Err(Error::Mesh("the mesh has no faces".into()));
        }
        for (fi, f) in faces.iter().enumerate() {
            for &v in f {
                if v >= n_vertices {
                    return Err(Error::Mesh(format!(
                        "face {fi} refers to vertex {v}, but the mesh has {n_vertices} vertices"
                    )));
                }
            }
            if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
                return Err(Error::Mesh(format!(
                    "face {fi} is degenerate: vertices ({}, {}, {}) repeat an index",
                    f[0], f[1], f[2]
                )));
            }
        }
        let mut seen: HashMap<[usize; 3], usize> = HashMap::with_capacity(faces.len());
        for (fi, f) in faces.iter().enumerate() {
            let mut s = *f;
            s.sort_unstable();
            if let Some(&other) = seen.get(&s) {
                return Err(Error::Mesh(format!(
                    "face {fi} ({}, {}, {}) duplicates face {other}",
                    f[0], f[1], f[2]
                )));
            }
            seen.insert(s, fi);
        }
        // Undirected edges → faces.
        let mut edge_faces: HashMap<(usize, usize), Vec<usize>> =
            HashMap::with_capacity(faces.len() * 3 / 2);
        for (fi, f) in faces.iter().enumerate() {
            for e in 0..3 {
                edge_faces
                    .entry(key(f[e], f[(e + 1) % 3]))
                    .or_default()
                    .push(fi);
            }
        }
        let mut edges: Vec<(&(usize, usize), &Vec<usize>)> = edge_faces.iter().collect();
        edges.sort_unstable_by_key(|(k, _)| **k);
        for (&(a, b), fs) in &edges {
            match fs.len() {
                1 => {
                    return Err(Error::Mesh(format!(
                    "edge ({a}, {b}) belongs only to face {}: the mesh is open (has a boundary)",
                    fs[0]
                )))
                }
                2 => {}
                _ => {
                    return Err(Error::Mesh(format!(
                        "edge ({a}, {b}) is shared by {} faces {:?}: the mesh is not manifold",
                        fs.len(),
                        fs
                    )))
                }
            }
        }
        let mut directed: HashMap<(usize, usize), usize> = HashMap::with_capacity(faces.len() * 3);
        for (fi, f) in faces.iter().enumerate() {
            for e in 0..3 {
                let d = (f[e], f[(e + 1) % 3]);
                if let Some(&other) = directed.get(&d) {
                    return Err(Error::Mesh(format!(
                        "edge ({}, {}) is traversed in the same direction by faces {other} and {fi}: inconsistent orientation",
                        d.0, d.1
                    )));
                }
                directed.insert(d, fi);
            }
        }
        // Vertex fans.
        let mut incident = vec![0usize; n_vertices];
        let mut first_face = vec![usize::MAX; n_vertices];
        for (fi, f) in faces.iter().enumerate() {
            for &v in f {
                incident[v] += 1;
                if first_face[v] == usize::MAX {
                    first_face[v] = fi;
                }
            }
        }
        let mut rings = Vec::with_capacity(n_vertices);
        let mut ring_faces = Vec::with_capacity(n_vertices);
        for v in 0..n_vertices {
            if incident[v] == 0 {
                return Err(Error::Mesh(format!("vertex {v} belongs to no face")));
            }
            let f = faces[first_face[v]];
            let pos = f.iter().position(|&x| x == v).unwrap_or(0);
            let start = f[(pos + 1) % 3];
            let mut ring = Vec::with_capacity(incident[v]);
            let mut rf = Vec::with_capacity(incident[v]);
            let mut cur = start;
            loop {
                let fi = match directed.get(&(v, cur)) {
                    Some(&fi) => fi,
                    None => {
                        return Err(Error::Mesh(format!(
                            "vertex {v}: no face contains the directed edge ({v}, {cur})"
                        )))
                    }
                };
                let g = faces[fi];
                let p = g.iter().position(|&x| x == v).unwrap_or(0);
                let next = g[(p + 2) % 3];
                ring.push(cur);
                rf.push(fi);
                cur = next;
                if cur == start || ring.len() > incident[v] {
                    break;
                }
            }
            if ring.len() != incident[v] {
                return Err(Error::Mesh(format!(
                    "vertex {v} is not manifold: its {} faces form more than one fan",
                    incident[v]
                )));
            }
            let (lo, hi) = VALENCE_RANGE;
            if ring.len() < lo || ring.len() > hi {
                return Err(Error::Mesh(format!(
                    "vertex {v} has valence {}; Loop subdivision here supports valences {lo}..={hi} (subdivide or remesh)",
                    ring.len()
                )));
            }
            rings.push(ring);
            ring_faces.push(rf);
        }
        // Connectivity (breadth-first search over vertices).
        let mut comp = vec![false; n_vertices];
        let mut stack = vec![0usize];
        comp[0] = true;
        let mut reached = 1;
        while let Some(v) = stack.pop() {
            for &w in &rings[v] {
                if !comp[w] {
                    comp[w] = true;
                    reached += 1;
                    stack.push(w);
                }
            }
        }
        if reached != n_vertices {
            let first = comp.iter().position(|&c| !c).unwrap_or(0);
            return Err(Error::Mesh(format!(
                "the mesh is not connected: vertex {first} is not reachable from vertex 0"
            )));
        }
        let chi = n_vertices as i64 - edge_faces.len() as i64 + faces.len() as i64;
        if chi != 2 {
            return Err(Error::Mesh(format!(
                "Euler characteristic V − E + F = {chi} (genus {}): only genus-0 (sphere-like) meshes are supported",
                (2 - chi) / 2
            )));
        }
        Ok(Mesh {
            n_vertices,
            faces,
            rings,
            ring_faces,
            directed,
        })
    }

    /// Number of vertices `#V`.
    pub fn n_vertices(&self) -> usize {
        self.n_vertices
    }

    /// Number of faces `#F`.
    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }

    /// Faces, `#F × 3`, counter-clockwise seen from outside.
    pub fn faces(&self) -> &[[usize; 3]] {
        &self.faces
    }

    /// The worst triangle of the control mesh at positions `x`: the face and its quality
    /// `q = 4√3 A / (l₁² + l₂² + l₃²)` (1 for an equilateral triangle, → 0 as it
    /// degenerates; A its area, l its edge lengths). The shape of the control triangles
    /// sets how well the Loop patches and their quadrature resolve the surface.
    pub fn worst_triangle(&self, x: &[[f64; 3]]) -> (usize, f64) {
        let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let mut worst = (0, f64::INFINITY);
        for (f, t) in self.faces.iter().enumerate() {
            let (p, q, r) = (x[t[0]], x[t[1]], x[t[2]]);
            let (u, v, w) = (sub(q, p), sub(r, p), sub(r, q));
            let c = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let area = 0.5 * dot(c, c).sqrt();
            let l2 = dot(u, u) + dot(v, v) + dot(w, w);
            let quality = if l2 > 0.0 {
                4.0 * 3f64.sqrt() * area / l2
            } else {
                0.0
            };
            if quality < worst.1 {
                worst = (f, quality);
            }
        }
        worst
    }

    /// One-ring of `v`, counter-clockwise seen from outside.
    pub fn ring(&self, v: usize) -> &[usize] {
        &self.rings[v]
    }

    /// Faces around `v`: `ring_faces(v)[j] = (v, ring(v)[j], ring(v)[j+1])`.
    pub fn ring_faces(&self, v: usize) -> &[usize] {
        &self.ring_faces[v]
    }

    /// Valence (number of neighbours) of `v`.
    pub fn valence(&self, v: usize) -> usize {
        self.rings[v].len()
    }

    /// The face containing the directed edge `(a, b)`, if any.
    pub fn face_of_edge(&self, a: usize, b: usize) -> Option<usize> {
        self.directed.get(&(a, b)).copied()
    }

    /// The two faces `[left, right]` of the undirected edge `{a, b}`: the face containing
    /// `a → b` and the one containing `b → a`.
    pub fn edge_faces(&self, a: usize, b: usize) -> Option<[usize; 2]> {
        Some([self.face_of_edge(a, b)?, self.face_of_edge(b, a)?])
    }

    /// Undirected edges `(a, b)` with `a < b`, sorted.
    pub fn edges(&self) -> Vec<[usize; 2]> {
        let mut e: Vec<[usize; 2]> = self
            .directed
            .keys()
            .filter(|(a, b)| a < b)
            .map(|&(a, b)| [a, b])
            .collect();
        e.sort_unstable();
        e
    }

    /// The one-ring of `v` rotated to start at neighbour `start` (`None` if not adjacent).
    pub fn ring_from(&self, v: usize, start: usize) -> Option<Vec<usize>> {
        let r = &self.rings[v];
        let p = r.iter().position(|&x| x == start)?;
        Some((0..r.len()).map(|j| r[(p + j) % r.len()]).collect())
    }

    /// Checks positions (`#V × 3`) against this mesh: count, finite coordinates of size at
    /// most [`MAX_COORDINATE`], no zero-area control face (twice its area ≤ 1e-12 × its
    /// longest edge², or that edge ≤ 1e-12 × the largest coordinate), outward orientation
    /// (positive signed volume).
    pub fn check_positions(&self, positions: &[[f64; 3]]) -> Result<()> {
        if positions.len() != self.n_vertices {
            return Err(Error::Mesh(format!(
                "{} positions given for a mesh of {} vertices",
                positions.len(),
                self.n_vertices
            )));
        }
        let mut scale: f64 = 0.0;
        for (v, p) in positions.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite() && p[2].is_finite()) {
                return Err(Error::Mesh(format!(
                    "vertex {v} has a non-finite coordinate ({}, {}, {})",
                    p[0], p[1], p[2]
                )));
            }
            let m = p[0].abs().max(p[1].abs()).max(p[2].abs());
            if m > MAX_COORDINATE {
                return Err(Error::Mesh(format!(
                    "vertex {v} at ({:?}, {:?}, {:?}) has a coordinate of size {m:e}: coordinates are lengths in container radii, at most {MAX_COORDINATE:e} in size",
                    p[0], p[1], p[2]
                )));
            }
            scale = scale.max(m);
        }
        let mut vol = 0.0;
        for (fi, f) in self.faces.iter().enumerate() {
            let (a, b, c) = (positions[f[0]], positions[f[1]], positions[f[2]]);
            let u = sub(b, a);
            let w = sub(c, a);
            let n = cross(u, w);
            let area2 = dot(n, n).sqrt();
            let l2 = dot(u, u).max(dot(w, w)).max(dot(sub(c, b), sub(c, b)));
            if area2 <= 1e-12 * l2 || l2 <= 1e-24 * scale * scale {
                return Err(Error::Mesh(format!(
                    "face {fi} ({}, {}, {}) is degenerate: its vertices coincide or are collinear",
                    f[0], f[1], f[2]
                )));
            }
            vol += dot(a, cross(b, c)) / 6.0;
        }
        if vol <= 0.0 {
            return Err(Error::Mesh(format!(
                "the faces are oriented inwards (signed volume {vol:.6e} ≤ 0): reverse the vertex order of every face"
            )));
        }
        Ok(())
    }
}

pub(crate) use crate::vec3::{cross, dot, sub};

#[cfg(test)]
mod tests {
    /// The quality of an equilateral triangle is 1 and does not depend on its size or
    /// placement; stretching a mesh along one axis lowers the worst quality.
    #[test]
    fn triangle_quality_is_one_for_equilateral_and_falls_under_stretching() {
        let (mesh, x) = crate::surface::icosphere(3).unwrap();
        let (_, q0) = mesh.worst_triangle(&x);
        assert!(q0 > 0.7 && q0 < 1.0, "{q0}");
        // scaled and translated: the same
        let y: Vec<[f64; 3]> = x
            .iter()
            .map(|p| [3.0 * p[0] + 1.0, 3.0 * p[1] - 2.0, 3.0 * p[2]])
            .collect();
        let (_, q1) = mesh.worst_triangle(&y);
        assert!((q1 - q0).abs() < 1e-12, "{q0} {q1}");
        // stretched along z by 4: worse
        let z: Vec<[f64; 3]> = x.iter().map(|p| [p[0], p[1], 4.0 * p[2]]).collect();
        let (_, q2) = mesh.worst_triangle(&z);
        assert!(q2 < 0.6 * q0, "{q0} {q2}");
        // an equilateral triangle on its own: q = 1
        let t =
            crate::surface::Mesh::new(4, vec![[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]]).unwrap();
        let tet = [
            [1.0, 1.0, 1.0],
            [1.0, -1.0, -1.0],
            [-1.0, 1.0, -1.0],
            [-1.0, -1.0, 1.0],
        ];
        let (_, qt) = t.worst_triangle(&tet);
        assert!((qt - 1.0).abs() < 1e-14, "{qt}");
    }
}
