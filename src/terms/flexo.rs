//! Flexoelectric term `E_f = ∫ (e/2)((f·n)² − 1) dA` (DESIGN.md §1; paper Eq. 4), f a unit
//! field direction, e the field parameter. With `t = f·(a₁ × a₂)` and `s = |a₁ × a₂|²`:
//! `W = (e/2)(t² s^{-1/2} − s^{1/2})`. Even in f (f and −f give the same energy).

use super::{impl_term, metric_det, Dual};
use crate::surface::Jet;

/// The flexoelectric term with field parameter `e` and unit direction `f`.
#[derive(Debug, Clone, Copy)]
pub struct Flexo {
    /// Field parameter e.
    pub e: f64,
    /// Unit field direction f.
    pub f: [f64; 3],
}

impl Flexo {
    /// Builds the term; `f` is normalised (must be non-zero).
    pub fn new(e: f64, f: [f64; 3]) -> Flexo {
        let r = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        Flexo {
            e,
            f: [f[0] / r, f[1] / r, f[2] / r],
        }
    }

    /// `W = (e/2)(t² s^{-1/2} − s^{1/2})`.
    pub fn integrand<T: Dual>(&self, jet: &Jet) -> T {
        let (s, ..) = metric_det::<T>(jet);
        let t = T::triple_const(self.f, jet, 1, 2);
        let sv = s.value();
        let r = sv.sqrt();
        let tv = t.value();
        let t2 = t.compose(tv * tv, 2.0 * tv, 2.0);
        let is = s.compose(1.0 / r, -0.5 / (r * sv), 0.75 / (r * sv * sv));
        let rs = s.compose(r, 0.5 / r, -0.25 / (r * sv));
        t2.mul(&is).lin(0.5 * self.e, &rs, -0.5 * self.e)
    }
}

impl_term!(Flexo, "flexo");
