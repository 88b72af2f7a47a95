//! Enclosed volume `V = (1/3) ∫ x·n dA = (1/3) ∫∫ x·(a₁ × a₂) ds¹ds²` (divergence theorem;
//! outward normal). Integrand `W = (1/3) x·(a₁ × a₂)`, a trilinear form.

use super::dual::{cr, dt, PointGeom, D1, D2, NV};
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
    fn d1(&self, jet: &Jet) -> D1 {
        let mut d = D1 {
            v: 0.0,
            g: [0.0; NV],
        };
        self.add_d1(jet, 1.0, &mut d);
        d
    }
    /// `∂W/∂x = a/3`, `∂W/∂a₁ = (a₂ × x)/3`, `∂W/∂a₂ = (x × a₁)/3` (`a = a₁ × a₂`).
    fn add_d1(&self, jet: &Jet, w: f64, d: &mut D1) {
        self.add_d1_at(jet, &PointGeom::new(jet), w, d);
    }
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
