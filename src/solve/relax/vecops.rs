//! Dense vector kernels of the 3D solver: `aᵀb`, `y ← y + a x`, `|p|` of a 3-vector and
//! the projection `v ← v − Σ_q (qᵀv) q` onto the complement of orthonormal vectors `q`.

pub(super) fn dotv(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub(super) fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

pub(super) use crate::vec3::norm as norm3;

/// `v − Σ_q (qᵀv) q` for orthonormal `modes`, in place.
pub(super) fn project_out(modes: &[Vec<f64>], v: &mut [f64]) {
    for q in modes {
        let a = dotv(q, v);
        axpy(-a, q, v);
    }
}
