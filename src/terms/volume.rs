//! Enclosed volume `V = (1/3) ∫ x·n dA = (1/3) ∫∫ x·(a₁ × a₂) ds¹ds²` (divergence theorem;
//! outward normal). Integrand `W = (1/3) x·(a₁ × a₂)`, a trilinear form.

use super::{impl_term, Dual};
use crate::surface::Jet;

/// The volume term `(1/3)∫ x·n dA`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Volume;

impl Volume {
    /// `W = (1/3) x·(a₁ × a₂)`.
    pub fn integrand<T: Dual>(&self, jet: &Jet) -> T {
        let t = T::triple(jet, 0, 1, 2);
        t.compose(t.value() / 3.0, 1.0 / 3.0, 0.0)
    }
}

impl_term!(Volume, "volume");
