//! Area `A = ∫ dA = ∫∫ |a₁ × a₂| ds¹ds²`, integrand `W = s^{1/2}`, `s = g₁₁g₂₂ − g₁₂²`.

use super::{impl_term, metric_det, Dual};
use crate::surface::Jet;

/// The area term `∫ dA`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Area;

impl Area {
    /// `W = √s`.
    pub fn integrand<T: Dual>(&self, jet: &Jet) -> T {
        let (s, ..) = metric_det::<T>(jet);
        let sv = s.value();
        let r = sv.sqrt();
        s.compose(r, 0.5 / r, -0.25 / (r * sv))
    }
}

impl_term!(Area, "area");
