//! Bending energy `E_b = ∫ 2H² dA` (κ = 1, zero spontaneous curvature; DESIGN.md §1) with
//! `H = −½ g^{αβ}(a_αβ·n)` (H = +1/r on a sphere).
//!
//! With `s = |a₁ × a₂|² = det g`, `c_αβ = a_αβ·(a₁ × a₂)` and
//! `P = g₂₂c₁₁ − 2g₁₂c₁₂ + g₁₁c₂₂` one has `H = −P / (2 s^{3/2})`, so the integrand
//! (area element included) is `W = 2H²√s = ½ P² s^{-5/2}` (Cirak, Ortiz & Schröder 2000
//! for the kinematics).

use super::{impl_term, metric_det, Dual};
use crate::surface::Jet;

/// The bending term `∫ 2H² dA`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Bending;

impl Bending {
    /// `W = ½ P² s^{-5/2}`.
    pub fn integrand<T: Dual>(&self, jet: &Jet) -> T {
        let (s, g11, g12, g22) = metric_det::<T>(jet);
        let c11 = T::triple(jet, 3, 1, 2);
        let c12 = T::triple(jet, 4, 1, 2);
        let c22 = T::triple(jet, 5, 1, 2);
        let p = g22
            .mul(&c11)
            .lin(1.0, &g12.mul(&c12), -2.0)
            .lin(1.0, &g11.mul(&c22), 1.0);
        let pv = p.value();
        let sv = s.value();
        let s52 = sv.powf(-2.5);
        let q = p.compose(0.5 * pv * pv, pv, 1.0);
        let r = s.compose(s52, -2.5 * s52 / sv, 8.75 * s52 / (sv * sv));
        q.mul(&r)
    }
}

impl_term!(Bending, "bending");
