//! Area `A = ∫ dA = ∫∫ |a₁ × a₂| ds¹ds²`, integrand `W = s^{1/2}`, `s = g₁₁g₂₂ − g₁₂²`:
//! `∇W = ∇s / (2√s)`, `∇²W = ∇²s / (2√s) − ∇s∇sᵀ / (4 s^{3/2})`.

use super::dual::{MetricDet, PointGeom, D1, D2};
use super::{metric_det, Dual, Term};
use crate::surface::loop_basis::SLOTS;
use crate::surface::Jet;

/// The area term `∫ dA`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Area;

impl Area {
    /// `W = √s` with any [`Dual`] (reference implementation).
    pub fn integrand<T: Dual>(&self, jet: &Jet) -> T {
        let (s, ..) = metric_det::<T>(jet);
        let sv = s.value();
        let r = sv.sqrt();
        s.compose(r, 0.5 / r, -0.25 / (r * sv))
    }
}

impl Term for Area {
    fn name(&self) -> &'static str {
        "area"
    }
    fn value(&self, jet: &Jet) -> f64 {
        self.integrand::<f64>(jet)
    }
    /// `W = √s`, `∇W = ∇s / (2√s)`.
    fn add_d1_at(&self, _jet: &Jet, geom: &PointGeom, w: f64, d: &mut D1) {
        let c = 0.5 * w * geom.inv_r;
        d.v += w * geom.r;
        for i in 3..9 {
            d.g[i] += c * geom.md.grad[i];
        }
    }
    fn slots(&self) -> [bool; SLOTS] {
        [false, true, true, false, false, false]
    }
    fn d2(&self, jet: &Jet) -> D2 {
        let mut d = D2::zeros();
        self.add_d2(jet, 1.0, &mut d);
        d
    }
    fn add_d2(&self, jet: &Jet, w: f64, d: &mut D2) {
        let md = MetricDet::new(jet);
        let r = md.s.sqrt();
        d.v += w * r;
        for i in 3..9 {
            d.g[i] += w * 0.5 / r * md.grad[i];
        }
        d.rank2(
            &[1, 2],
            &md.grad,
            &md.grad,
            -0.25 * w / (r * md.s),
            0.0,
            0.0,
        );
        md.add_hessian(jet, d, 0.5 * w / r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terms::dual::NV;

    #[test]
    fn hand_derivatives_match_the_generic_oracle() {
        let j: Jet = [
            [0.0; 3],
            [0.8, 0.1, -0.3],
            [-0.2, 0.7, 0.25],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
        ];
        let (r2, h2) = (Area.integrand::<D2>(&j), Area.d2(&j));
        let h1 = Area.d1(&j);
        for i in 0..NV {
            assert!((h1.g[i] - r2.g[i]).abs() < 1e-14);
            for k in 0..NV {
                assert!((h2.h[i][k] - r2.h[i][k]).abs() < 1e-14, "h {i} {k}");
            }
        }
    }
}
