//! Icosphere control meshes: the icosahedron refined `level` times by midpoint
//! subdivision, every vertex projected onto the unit sphere. Level L has
//! `10·4^L + 2` vertices (12, 42, 162, 642, 2562, 10242, 40962 for L = 0..6): 12 of
//! valence 5, the rest of valence 6. Faces counter-clockwise seen from outside.

use super::mesh::{cross, dot, sub, Mesh};
use crate::error::{Error, Result};
use std::collections::HashMap;

/// Largest level accepted by [`icosphere`].
pub const MAX_LEVEL: usize = 7;

use crate::vec3::normalize;

/// Icosphere of the given level (0..=7): `(mesh, positions #V × 3 on the unit sphere)`.
pub fn icosphere(level: usize) -> Result<(Mesh, Vec<[f64; 3]>)> {
    if level > MAX_LEVEL {
        return Err(Error::InvalidParameter {
            name: "level",
            value: level as f64,
            allowed: format!("the icosphere level must be in 0..={MAX_LEVEL}"),
        });
    }
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut pos: Vec<[f64; 3]> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|&p| normalize(p))
    .collect();
    let mut faces: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for f in faces.iter_mut() {
        let n = cross(sub(pos[f[1]], pos[f[0]]), sub(pos[f[2]], pos[f[0]]));
        if dot(n, pos[f[0]]) < 0.0 {
            f.swap(1, 2);
        }
    }
    for _ in 0..level {
        let mut mid: HashMap<(usize, usize), usize> = HashMap::new();
        let mut new_faces = Vec::with_capacity(faces.len() * 4);
        for f in &faces {
            let mut m = [0usize; 3];
            for e in 0..3 {
                let (a, b) = (f[e], f[(e + 1) % 3]);
                let k = if a < b { (a, b) } else { (b, a) };
                m[e] = *mid.entry(k).or_insert_with(|| {
                    let p = normalize([
                        pos[a][0] + pos[b][0],
                        pos[a][1] + pos[b][1],
                        pos[a][2] + pos[b][2],
                    ]);
                    pos.push(p);
                    pos.len() - 1
                });
            }
            new_faces.push([f[0], m[0], m[2]]);
            new_faces.push([m[0], f[1], m[1]]);
            new_faces.push([m[2], m[1], f[2]]);
            new_faces.push([m[0], m[1], m[2]]);
        }
        faces = new_faces;
    }
    let mesh = Mesh::new(pos.len(), faces)?;
    Ok((mesh, pos))
}

/// A control mesh with icosphere connectivity at `level` (≥ 1) whose Loop limit surface
/// passes through the unit sphere at every vertex, with a *smooth* vertex distribution:
/// start from the fitted level-1 icosphere, then repeatedly Loop-subdivide, project the new
/// limit points radially onto the sphere and refit the control points
/// ([`super::fit_limit_positions`]). Icospheres built by midpoint projection have a kinked
/// parameterisation along the 30 icosahedron edges, which limits the bending energy's
/// convergence to O(h); these meshes converge at O(h²) or better (tests/convergence.rs).
pub fn refined_sphere(level: usize) -> Result<(Mesh, Vec<[f64; 3]>)> {
    let (mut mesh, p) = icosphere(level.clamp(1, 1))?;
    if level > MAX_LEVEL {
        return icosphere(level);
    }
    let mut x = super::fit_limit_positions(&mesh, &p)?;
    for _ in 1..level.max(1) {
        let (m2, x2) = super::loop_subdivide(&mesh, &x)?;
        let targets: Vec<[f64; 3]> = super::limit_positions(&m2, &x2)
            .into_iter()
            .map(normalize)
            .collect();
        x = super::fit_limit_positions(&m2, &targets)?;
        mesh = m2;
    }
    Ok((mesh, x))
}

/// The icosphere of `level` with its caps over r ≤ 0.4 squeezed flat towards z = 0 until
/// they are `sep` apart there: control point z scaled by `1 − s φ(r)`, `s = 1 − sep/2`,
/// `φ = 1` for r ≤ 0.4 and smoothly 0 from r = 0.7 (r the distance from the z axis). A
/// disc with a flat centre whose sheets approach each other as `sep` → 0: the self-contact
/// test and bench shape (tests/fem_self_contact.rs, benches/confined.rs).
pub fn pinched_sphere(level: usize, sep: f64) -> Result<(Mesh, Vec<[f64; 3]>)> {
    let (mesh, mut x) = icosphere(level)?;
    let s = 1.0 - sep / 2.0;
    for p in &mut x {
        let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
        let t = ((r - 0.4) / 0.3).clamp(0.0, 1.0);
        let phi = 1.0 - t * t * (3.0 - 2.0 * t);
        p[2] *= 1.0 - s * phi;
    }
    Ok((mesh, x))
}
