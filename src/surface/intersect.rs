//! Self-intersection of a limit surface, checked on a piecewise-linear proxy: the triangles
//! through the limit points of the once-subdivided control mesh (the same limit surface;
//! the proxy is within O(h²/4) of it, h the control edge length). Two faces that share no
//! vertex and cross each other mark a self-intersection (the model forbids them, docs/conventions.md
//! §1); faces that share a vertex or an edge only touch there.
//!
//! Broad phase: a uniform grid of cell size about twice the mean proxy edge, every face in
//! the cells its bounding box covers; a pair is tested once, in the cell holding the lower
//! corner of the intersection of the two boxes. Narrow phase: the two triangles cross iff an
//! edge of one passes through the other (segment–triangle tests, Möller & Trumbore 1997);
//! coplanar overlaps (measure zero for a relaxed shape) are not counted.
//!
//! Cost: linear in the number of faces for a surface of bounded curvature (a bounded
//! number of faces per cell), plus the hash map of the cells; measured ∝ n^1.25 from 10k to
//! 164k vertices (REPORT.md, mesh scaling: 8.6 s at level 7); the excess over linear is
//! not explained yet (candidates: the cell map's memory traffic, which grows with the
//! mesh, or more faces per cell where the shape is strongly curved).

use super::loop_basis::{limit_positions, loop_subdivide};
use super::mesh::Mesh;
use crate::error::Result;
use std::collections::HashMap;

/// Pairs of faces of the proxy surface through the limit points of the once-subdivided
/// mesh (module documentation) that cross each other, as indices into that subdivided
/// mesh's faces (face `f` of `mesh` is subdivided faces `4f..4f+4`).
///
/// Where that proxy's faces cross, the test is made again one subdivision finer (the
/// proxy through the limit points of the twice-subdivided mesh, four times closer to the
/// limit surface) and its crossings are the answer, each as the pair of once-subdivided
/// faces holding the two crossing faces: at a sharp neck the once-subdivided chords meet
/// where the limit surface keeps its distance (a state held at 1.025 d on the limit surface
/// with chords closer than 1e-9, docs/conventions.md §7), and a step that closes such a
/// neck by a little makes them cross while the surface does not.
pub fn self_intersections(mesh: &Mesh, positions: &[[f64; 3]]) -> Result<Vec<[usize; 2]>> {
    let (fine, fine_x) = loop_subdivide(mesh, positions)?;
    let p = limit_positions(&fine, &fine_x);
    let coarse = crossing_faces(fine.faces(), &p);
    if coarse.is_empty() {
        return Ok(coarse);
    }
    let (finer, finer_x) = loop_subdivide(&fine, &fine_x)?;
    let q = limit_positions(&finer, &finer_x);
    let mut out: Vec<[usize; 2]> = crossing_faces(finer.faces(), &q)
        .into_iter()
        .map(|[f, g]| [f / 4, g / 4])
        .collect();
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

/// Pairs `[f, g]` (`f < g`) of the triangles `faces` (corners indexing `p`) that share no
/// vertex and cross each other.
pub fn crossing_faces(faces: &[[usize; 3]], p: &[[f64; 3]]) -> Vec<[usize; 2]> {
    if faces.is_empty() {
        return Vec::new();
    }
    let boxes: Vec<([f64; 3], [f64; 3])> = faces
        .iter()
        .map(|f| {
            let mut lo = p[f[0]];
            let mut hi = p[f[0]];
            for &v in &f[1..] {
                for c in 0..3 {
                    lo[c] = lo[c].min(p[v][c]);
                    hi[c] = hi[c].max(p[v][c]);
                }
            }
            (lo, hi)
        })
        .collect();
    let mut edge_sum = 0.0;
    for f in faces {
        for k in 0..3 {
            edge_sum += dist(p[f[k]], p[f[(k + 1) % 3]]);
        }
    }
    let cell = (2.0 * edge_sum / (3 * faces.len()) as f64).max(f64::MIN_POSITIVE);
    let key = |x: [f64; 3]| -> [i64; 3] {
        [
            (x[0] / cell).floor() as i64,
            (x[1] / cell).floor() as i64,
            (x[2] / cell).floor() as i64,
        ]
    };
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (f, (lo, hi)) in boxes.iter().enumerate() {
        let (a, b) = (key(*lo), key(*hi));
        for i in a[0]..=b[0] {
            for j in a[1]..=b[1] {
                for k in a[2]..=b[2] {
                    grid.entry([i, j, k]).or_default().push(f);
                }
            }
        }
    }
    let mut cells: Vec<(&[i64; 3], &Vec<usize>)> = grid.iter().collect();
    cells.sort_unstable_by_key(|(k, _)| **k);
    let mut out = Vec::new();
    for (cell_key, members) in cells {
        for (s, &f) in members.iter().enumerate() {
            for &g in &members[s + 1..] {
                let (bf, bg) = (&boxes[f], &boxes[g]);
                let mut lower = [0.0; 3];
                let mut overlap = true;
                for c in 0..3 {
                    lower[c] = bf.0[c].max(bg.0[c]);
                    overlap &= lower[c] <= bf.1[c].min(bg.1[c]);
                }
                // tested once: in the cell of the boxes' common lower corner
                if !overlap || key(lower) != *cell_key {
                    continue;
                }
                let (tf, tg) = (faces[f], faces[g]);
                if tf.iter().any(|v| tg.contains(v)) {
                    continue;
                }
                let a = [p[tf[0]], p[tf[1]], p[tf[2]]];
                let b = [p[tg[0]], p[tg[1]], p[tg[2]]];
                if triangles_cross(&a, &b) {
                    out.push([f.min(g), f.max(g)]);
                }
            }
        }
    }
    out.sort_unstable();
    out
}

/// True if an edge of `a` passes through `b` or an edge of `b` through `a`.
fn triangles_cross(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> bool {
    (0..3).any(|k| segment_hits_triangle(a[k], a[(k + 1) % 3], b))
        || (0..3).any(|k| segment_hits_triangle(b[k], b[(k + 1) % 3], a))
}

/// Möller–Trumbore: the segment `p q` meets the triangle `t` (closed parameter ranges; a
/// segment in the triangle's plane does not count).
fn segment_hits_triangle(p: [f64; 3], q: [f64; 3], t: &[[f64; 3]; 3]) -> bool {
    let d = sub(q, p);
    let e1 = sub(t[1], t[0]);
    let e2 = sub(t[2], t[0]);
    let h = cross(d, e2);
    let det = dot(e1, h);
    let scale = norm(d) * norm(e1) * norm(e2);
    if det.abs() <= 1e-14 * scale {
        return false;
    }
    let inv = 1.0 / det;
    let s = sub(p, t[0]);
    let u = inv * dot(s, h);
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let qv = cross(s, e1);
    let v = inv * dot(d, qv);
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    let w = inv * dot(e2, qv);
    (0.0..=1.0).contains(&w)
}

use crate::vec3::{cross, dist, dot, norm, sub};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::icosphere;

    #[test]
    fn a_sphere_does_not_cross_itself() {
        let (mesh, x) = icosphere(2).unwrap();
        assert!(self_intersections(&mesh, &x).unwrap().is_empty());
    }

    /// A sphere whose north cap is pushed down through the south side (z → −1.6 z for
    /// z > 0.3): the cap's sheet crosses the lower hemisphere.
    #[test]
    fn a_cap_pushed_through_the_opposite_side_is_found() {
        let (mesh, mut x) = icosphere(3).unwrap();
        for p in x.iter_mut() {
            if p[2] > 0.3 {
                p[2] *= -1.6;
            }
        }
        let hits = self_intersections(&mesh, &x).unwrap();
        assert!(hits.len() > 10, "{}", hits.len());
    }

    #[test]
    fn two_crossing_triangles_and_two_apart() {
        let faces = [[0, 1, 2], [3, 4, 5]];
        let crossing = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.2, 0.2, -1.0],
            [0.3, 0.2, 1.0],
            [0.2, 0.3, 1.0],
        ];
        assert_eq!(crossing_faces(&faces, &crossing), vec![[0, 1]]);
        let mut apart = crossing;
        for p in &mut apart[3..] {
            p[0] += 2.0;
        }
        assert!(crossing_faces(&faces, &apart).is_empty());
    }
}
