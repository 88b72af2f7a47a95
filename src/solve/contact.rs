//! Container contact for the 3D minimiser (docs/conventions.md §3): the constraint of every vertex
//! limit point, `c_k(x) = (|p_k|² − 1)/2 ≤ 0` with `p_k = Σ_j w_kj x_j` (the limit-position
//! stencil), its multipliers `λ_k ≥ 0` and the wall forces they are.
//!
//! In the normal step space (`x_j = x_j⁰ + u_j n_j`, n_j the limit normals at the iterate)
//! the limit points stay linear in the unknowns: `p_k(u) = p_k⁰ + V_k u` with
//! `V_k = [w_kj n_j]_j` (3 × #V), so the feasible set `‖p_k(u)‖ ≤ 1` is convex and a line
//! segment between two feasible steps is feasible.
//!
//! KKT: `∇Φ + Σ_k λ_k ∇c_k = 0` with `∇c_k = L_kᵀ p_k` (L_k = w_k ⊗ I₃), `λ_k c_k = 0`.
//! The wall force on limit point k is `F_k = −λ_k p_k` (inward, magnitude λ_k at |p_k| = 1);
//! in κ/R. Its pressure is `λ_k / m_k` (m_k the lumped limit-surface area, κ/R³).
//!
//! [`Wall`] is the container's [`ConstraintSet`]: the solver reaches this geometry (the
//! ball, `|p| ≤ 1`, its blocking step and cone rows) only through that trait.

use super::constraint::{ConstraintSet, PointMap};
use super::container::BallConstraint;
use super::relax::ContactReport;
use crate::model::Params;
use crate::surface::{limit_position_stencil, Discretization, Mesh};
use faer::sparse::SparseColMat;
use std::f64::consts::PI;

/// The limit-position stencils of all vertices, built once per mesh.
#[derive(Debug, Clone)]
pub struct Wall {
    /// `(control point, weight)` per vertex (weights sum to 1).
    pub stencils: Vec<Vec<(usize, f64)>>,
}

impl Wall {
    /// Stencils of every vertex of `mesh`.
    pub fn new(mesh: &Mesh) -> Wall {
        Wall {
            stencils: (0..mesh.n_vertices())
                .map(|v| limit_position_stencil(mesh, v))
                .collect(),
        }
    }

    /// Limit points `p_k = Σ_j w_kj x_j`.
    pub fn points(&self, x: &[[f64; 3]]) -> Vec<[f64; 3]> {
        self.stencils
            .iter()
            .map(|st| {
                let mut p = [0.0; 3];
                for &(j, w) in st {
                    for c in 0..3 {
                        p[c] += w * x[j][c];
                    }
                }
                p
            })
            .collect()
    }

    /// `V_k` of vertex k in the normal step space: `(j, w_kj n_j)`.
    pub fn normal_map(&self, k: usize, normals: &[[f64; 3]]) -> Vec<(usize, [f64; 3])> {
        self.stencils[k]
            .iter()
            .map(|&(j, w)| (j, [w * normals[j][0], w * normals[j][1], w * normals[j][2]]))
            .collect()
    }

    /// The ball constraint of vertex k at limit point `p` for the normal step space.
    pub fn ball(&self, k: usize, p: [f64; 3], normals: &[[f64; 3]]) -> BallConstraint {
        BallConstraint {
            center: p,
            map: self.normal_map(k, normals),
        }
    }

    /// `Σ_k λ_k ∇c_k = Σ_k λ_k L_kᵀ p_k` (3#V): minus the wall forces on the control points.
    pub fn constraint_gradient(&self, points: &[[f64; 3]], lambda: &[f64]) -> Vec<f64> {
        let mut g = vec![0.0; 3 * self.stencils.len()];
        for (k, st) in self.stencils.iter().enumerate() {
            if lambda[k] == 0.0 {
                continue;
            }
            for &(j, w) in st {
                for c in 0..3 {
                    g[3 * j + c] += lambda[k] * w * points[k][c];
                }
            }
        }
        g
    }
}

use crate::vec3::norm as norm3;

/// The unit ball `|p_k| ≤ 1` for every vertex limit point: `c_k = (|p_k|² − 1)/2`,
/// `∇_p c_k = p_k`, `∇²_p c_k = I`.
impl ConstraintSet for Wall {
    fn len(&self) -> usize {
        self.stencils.len()
    }

    fn points(&self, x: &[[f64; 3]]) -> Vec<[f64; 3]> {
        Wall::points(self, x)
    }

    fn value(&self, q: [f64; 3]) -> f64 {
        0.5 * (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] - 1.0)
    }

    /// `|p| − 1`.
    fn excess(&self, p: [f64; 3]) -> f64 {
        norm3(p) - 1.0
    }

    fn near(&self, p: [f64; 3], band: f64) -> bool {
        norm3(p) >= 1.0 - band
    }

    fn beyond(&self, p: [f64; 3], tol: f64) -> bool {
        norm3(p) > 1.0 + tol
    }

    fn normal_map(&self, k: usize, normals: &[[f64; 3]]) -> PointMap {
        Wall::normal_map(self, k, normals)
    }

    fn step_gradient(&self, map: &[(usize, [f64; 3])], p: [f64; 3]) -> Vec<(usize, f64)> {
        normal_gradient(map, p)
    }

    fn dense_step_gradient(&self, map: &[(usize, [f64; 3])], p: [f64; 3], n: usize) -> Vec<f64> {
        dense_normal_gradient(map, p, n)
    }

    fn add_curvature(
        &self,
        h: &mut SparseColMat<usize, f64>,
        map: &[(usize, [f64; 3])],
        lambda: f64,
    ) {
        add_gram(h, map, lambda)
    }

    fn blocking_step(&self, p: [f64; 3], q: [f64; 3], alpha_max: f64) -> f64 {
        blocking_step(p, q, alpha_max)
    }

    fn cone(&self, p: [f64; 3], map: &[(usize, [f64; 3])]) -> BallConstraint {
        BallConstraint {
            center: p,
            map: map.to_vec(),
        }
    }

    fn force_gradient(&self, points: &[[f64; 3]], lambda: &[f64]) -> Vec<f64> {
        self.constraint_gradient(points, lambda)
    }

    /// Forces, pressures, radii, the total force, the contact segments in polar angle
    /// about the field direction and the bulge of the limit surface past the wall.
    fn report(
        &self,
        disc: &Discretization,
        x: &[[f64; 3]],
        points: &[[f64; 3]],
        lambda: &[f64],
        mass: &[f64],
        params: &Params,
        volume_force: [f64; 3],
        cone_steps: usize,
        polish_steps: usize,
    ) -> ContactReport {
        let nv = points.len();
        let mut total = [0.0; 3];
        let mut sum = 0.0;
        for k in 0..nv {
            for c in 0..3 {
                total[c] -= lambda[k] * points[k][c];
            }
            sum += lambda[k];
        }
        let radii: Vec<f64> = points.iter().map(|p| norm3(*p)).collect();
        let contact: Vec<usize> = (0..nv).filter(|&k| lambda[k] > 0.0).collect();
        let axis = params.field_dir;
        let angles: Vec<f64> = contact
            .iter()
            .map(|&k| polar_angle(points[k], axis))
            .collect();
        // Vertices closer than about two mesh spacings belong to one segment.
        let spacing = (4.0 * PI / nv as f64).sqrt();
        let segments = angle_segments(angles, 2.5 * spacing);
        let mut bulge = 0.0f64;
        disc.for_each_geometry(x, |_, _, g| bulge = bulge.max(norm3(g.x) - 1.0));
        // a fold from +0 (an empty `sum` of f64 is −0: "contact_fraction": -0.0 in the JSON)
        let contact_area = contact.iter().fold(0.0, |a, &k| a + mass[k]);
        let total_area: f64 = mass.iter().sum();
        ContactReport {
            forces: lambda.to_vec(),
            pressures: (0..nv).map(|k| lambda[k] / mass[k]).collect(),
            radii,
            total_force: total,
            force_sum: sum,
            volume_force,
            contact_vertices: contact.len(),
            contact_fraction: contact_area / total_area,
            segments,
            bulge,
            cone_steps,
            polish_steps,
        }
    }
}

/// Adds `λ V_kᵀ V_k` (the Hessian of `λ c_k` in the normal step space) to `h`; its entries
/// lie in the pattern (the one-ring of k is inside the stencil of every face at k).
pub fn add_gram(h: &mut SparseColMat<usize, f64>, map: &[(usize, [f64; 3])], lambda: f64) {
    if lambda == 0.0 {
        return;
    }
    // the pattern borrowed beside the values (copying it cost O(nnz) per contact and step)
    let (sym, vals) = h.parts_mut();
    let (cp, ri) = (sym.col_ptr(), sym.row_idx());
    for &(j, vj) in map {
        let rows = &ri[cp[j]..cp[j + 1]];
        for &(i, vi) in map {
            if let Ok(t) = rows.binary_search(&i) {
                vals[cp[j] + t] += lambda * (vi[0] * vj[0] + vi[1] * vj[1] + vi[2] * vj[2]);
            }
        }
    }
}

/// `∇c_k` in the normal step space: `V_kᵀ p_k` as `(j, value)` pairs.
pub fn normal_gradient(map: &[(usize, [f64; 3])], p: [f64; 3]) -> Vec<(usize, f64)> {
    map.iter()
        .map(|&(j, v)| (j, v[0] * p[0] + v[1] * p[1] + v[2] * p[2]))
        .collect()
}

/// `∇c_k = V_kᵀ p_k` as a dense vector of length `n` (the normal step space).
pub fn dense_normal_gradient(map: &[(usize, [f64; 3])], p: [f64; 3], n: usize) -> Vec<f64> {
    let mut b = vec![0.0; n];
    for (j, v) in normal_gradient(map, p) {
        b[j] += v;
    }
    b
}

/// The largest α ∈ (0, α_max] with `‖p + α q‖ ≤ 1` for a point `p` inside the ball
/// (`‖p‖ ≤ 1`): the positive root of `|q|²α² + 2(p·q)α + |p|² − 1 = 0`, or α_max.
pub fn blocking_step(p: [f64; 3], q: [f64; 3], alpha_max: f64) -> f64 {
    let qq = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
    let pq = p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
    let c = p[0] * p[0] + p[1] * p[1] + p[2] * p[2] - 1.0;
    if qq == 0.0 {
        return alpha_max;
    }
    let at_max = alpha_max * alpha_max * qq + 2.0 * pq * alpha_max + c;
    if at_max <= 0.0 {
        return alpha_max;
    }
    // c ≤ 0: one non-negative root; the stable form of the quadratic formula.
    let disc = (pq * pq - qq * c).max(0.0).sqrt();
    let root = if pq >= 0.0 {
        -c / (pq + disc)
    } else {
        (disc - pq) / qq
    };
    root.clamp(0.0, alpha_max)
}

/// Polar angle of a point from the south pole of `axis` (radians, 0 at −axis, π at +axis).
pub fn polar_angle(p: [f64; 3], axis: [f64; 3]) -> f64 {
    let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    if r == 0.0 {
        return 0.0;
    }
    let c = -(p[0] * axis[0] + p[1] * axis[1] + p[2] * axis[2]) / r;
    c.clamp(-1.0, 1.0).acos()
}

/// Groups contact vertices into polar-angle segments `[θ_min, θ_max]` (radians): sorted
/// angles closer than `gap` belong to one segment.
pub fn angle_segments(mut angles: Vec<f64>, gap: f64) -> Vec<[f64; 2]> {
    angles.sort_by(|a, b| a.total_cmp(b));
    let mut out: Vec<[f64; 2]> = Vec::new();
    for t in angles {
        match out.last_mut() {
            Some(s) if t - s[1] <= gap => s[1] = t,
            _ => out.push([t, t]),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocking_step_hits_the_sphere() {
        let p = [0.5, 0.0, 0.0];
        let q = [1.0, 0.0, 0.0];
        assert!((blocking_step(p, q, 1.0) - 0.5).abs() < 1e-15);
        assert_eq!(blocking_step(p, q, 0.3), 0.3);
        // moving inwards never blocks
        assert_eq!(blocking_step(p, [-1.0, 0.0, 0.0], 1.0), 1.0);
        // oblique: |(0.5 + α, α, 0)| = 1
        let a = blocking_step(p, [1.0, 1.0, 0.0], 2.0);
        assert!(((0.5 + a).powi(2) + a * a - 1.0).abs() < 1e-14);
        // a point on the sphere moving outwards is blocked at once
        assert_eq!(blocking_step([1.0, 0.0, 0.0], [0.1, 0.0, 0.0], 1.0), 0.0);
    }

    #[test]
    fn segments_group_close_angles() {
        let s = angle_segments(vec![0.3, 0.1, 0.2, 1.0, 1.05, 2.0], 0.15);
        assert_eq!(s, vec![[0.1, 0.3], [1.0, 1.05], [2.0, 2.0]]);
    }

    #[test]
    fn polar_angle_from_the_south_pole() {
        let z = [0.0, 0.0, 1.0];
        assert!(polar_angle([0.0, 0.0, -2.0], z).abs() < 1e-15);
        assert!((polar_angle([1.0, 0.0, 0.0], z) - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((polar_angle([0.0, 0.0, 0.5], z) - std::f64::consts::PI).abs() < 1e-15);
    }
}
