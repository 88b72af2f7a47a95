//! The stopping measures of the 3D solver: the scaled optimality residual
//! `‖r‖_{M⁻¹} · A / E_ref` (`M` = lumped limit-surface areas `m_i = ∫ N_i dA`,
//! `E_ref = 8π + |e| A`), its split into the normal part (without the rigid modes' traces)
//! and the tangential part, the translation part `|Σ_i r_i|` on the same scale, and the
//! rounding bound `ε ‖ |H| ℓ ‖_{M⁻¹}` of the gradient.

use super::kkt::sym_lower_apply;
use super::normal_space::{normal_part, normal_traces, translation_part};
use super::vecops::{norm3, project_out};
use crate::surface::{Discretization, Mesh};
use faer::sparse::SparseColMat;

/// The translation part of a residual on the residual's scale: `|Σ_i r_i| / √A · A / E_ref`
/// (a net force over the whole area, as `‖·‖_{M⁻¹}` weighs a vertex's by its own). In the
/// container, `Σ_i r_i` is minus the total wall force plus `Σ_i ∇Φ_i` (zero by translation
/// invariance up to the volume quadrature's).
pub(super) fn translation_norm(r: &[f64], area: f64, e_ref: f64) -> f64 {
    let t = translation_part(r);
    norm3(t) / area.sqrt() * area / e_ref
}

/// Scaled norms of the normal part of `r` (`3#V`) — without its components along the
/// normal traces of the rigid motions, which a normal step cannot change — and of the
/// tangential part.
pub(super) fn split_norms(
    r: &[f64],
    n: &[[f64; 3]],
    modes: &[Vec<f64>],
    mass: &[f64],
    area: f64,
    e_ref: f64,
) -> (f64, f64) {
    let mut rn = normal_part(r, n);
    let full: Vec<f64> = (0..mass.len())
        .map(|i| r[3 * i].powi(2) + r[3 * i + 1].powi(2) + r[3 * i + 2].powi(2))
        .collect();
    let st: f64 = (0..mass.len())
        .map(|i| (full[i] - rn[i] * rn[i]).max(0.0) / mass[i])
        .sum();
    project_out(&normal_traces(modes, n), &mut rn);
    let sn: f64 = (0..mass.len()).map(|i| rn[i] * rn[i] / mass[i]).sum();
    (sn.sqrt() * area / e_ref, st.sqrt() * area / e_ref)
}

/// A bound on the rounding error of the gradient on the scale of the residual:
/// `ε ‖ |H| ℓ ‖_{M⁻¹} · A / E_ref` (`|H|` entrywise, `H` given by its lower triangle; `ℓ_i`
/// = twice the longest control edge at vertex i, in each component: the size of the
/// stencils the jets are differenced over, [`crate::terms::energy_split`]). The gradient is
/// a sum of terms of the size of `H (x − o)` that cancel, so its rounding error grows with
/// the stiffness. At (1.2, 0.8, e = −1), 10242 vertices, this is 5.3e-8 against an observed
/// residual floor of 4e-10 (with f64 positions and absolute jets the floor was 1.3e-8).
pub(super) fn rounding_bound(
    h: &SparseColMat<usize, f64>,
    mesh: &Mesh,
    x: &[[f64; 3]],
    mass: &[f64],
    area: f64,
    e_ref: f64,
) -> f64 {
    let ell: Vec<f64> = (0..x.len())
        .flat_map(|i| {
            let l = mesh
                .ring(i)
                .iter()
                .map(|&j| norm3([x[j][0] - x[i][0], x[j][1] - x[i][1], x[j][2] - x[i][2]]))
                .fold(0.0f64, f64::max);
            [2.0 * l; 3]
        })
        .collect();
    let y = sym_lower_apply(h, &ell, f64::abs);
    f64::EPSILON * scaled_norm(&y, mass, area, e_ref)
}

/// Scaled residual `‖r‖_{M⁻¹} · A / E_ref`.
pub(super) fn scaled_norm(r: &[f64], mass: &[f64], area: f64, e_ref: f64) -> f64 {
    let s: f64 = mass
        .iter()
        .enumerate()
        .map(|(i, &m)| (r[3 * i].powi(2) + r[3 * i + 1].powi(2) + r[3 * i + 2].powi(2)) / m)
        .sum();
    s.sqrt() * area / e_ref
}

/// Lumped limit-surface areas `m_i = ∫ N_i dA` (`Σ m_i = A`).
pub fn lumped_areas(disc: &Discretization, x: &[[f64; 3]]) -> Vec<f64> {
    let mut m = vec![0.0; disc.n_vertices()];
    let mut local = Vec::new();
    for f in 0..disc.n_faces() {
        let o = disc.gather(f, x, &mut local);
        let st = disc.stencil(f);
        let n = st.len();
        disc.for_each_point(f, &local, o, |_, w, rows, jet| {
            let c = crate::surface::mesh::cross(jet[1], jet[2]);
            let j = crate::surface::mesh::dot(c, c).sqrt();
            for k in 0..n {
                m[st[k]] += w * j * rows[k];
            }
        });
    }
    m
}
