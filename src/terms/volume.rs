//! Enclosed volume `V = (1/3) ∫ x·n dA = (1/3) ∫∫ x·(a₁ × a₂) ds¹ds²` (divergence theorem;
//! outward normal). Integrand `W = (1/3) x·(a₁ × a₂)`, a trilinear form.

use super::dual::{cr, dt, PointGeom, D1, D2};
use super::{Dual, Term};
use crate::surface::loop_basis::SLOTS;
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

impl Term for Volume {
    fn name(&self) -> &'static str {
        "volume"
    }
    fn value(&self, jet: &Jet) -> f64 {
        self.integrand::<f64>(jet)
    }
    /// `∂W/∂x = a/3`, `∂W/∂a₁ = (a₂ × x)/3`, `∂W/∂a₂ = (x × a₁)/3` (`a = a₁ × a₂`).
    fn add_d1_at(&self, jet: &Jet, geom: &PointGeom, w: f64, d: &mut D1) {
        let [x, u, v, ..] = *jet;
        let c = w / 3.0;
        let (vx, xu) = (cr(v, x), cr(x, u));
        d.v += c * dt(x, geom.a);
        for k in 0..3 {
            d.g[k] += c * geom.a[k];
            d.g[3 + k] += c * vx[k];
            d.g[6 + k] += c * xu[k];
        }
    }
    fn d2(&self, jet: &Jet) -> D2 {
        self.integrand::<D2>(jet)
    }
    fn slots(&self) -> [bool; SLOTS] {
        [true, true, true, false, false, false]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hand-derived first derivatives of the volume against the generic oracle.
    #[test]
    fn hand_gradients_match_the_generic_oracle() {
        let j = crate::terms::test_jet();
        let (h, r) = (Volume.d1(&j), Volume.integrand::<D1>(&j));
        assert!((h.v - r.v).abs() < 1e-14);
        for i in 0..crate::terms::dual::NV {
            assert!(
                (h.g[i] - r.g[i]).abs() < 1e-13,
                "g {i}: {} vs {}",
                h.g[i],
                r.g[i]
            );
        }
    }
}
