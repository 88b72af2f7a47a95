//! Flexoelectric term `E_f = ∫ (e/2)((f·n)² − 1) dA` (docs/conventions.md §1; paper Eq. 4), f a unit
//! field direction, e the field parameter. With `t = f·(a₁ × a₂)` and `s = |a₁ × a₂|²`:
//! `W = (e/2)(t² s^{-1/2} − s^{1/2})`. Even in f (f and −f give the same energy).
//!
//! Hand-derived: `∂t/∂a₁ = a₂ × f`, `∂t/∂a₂ = f × a₁`, `∂²t/∂a₁∂a₂ = −[f]×`, and
//! `∇²W = W_tt ∇t∇tᵀ + W_ts(∇t∇sᵀ + ∇s∇tᵀ) + W_ss ∇s∇sᵀ + W_t ∇²t + W_s ∇²s`.

use super::dual::{cr, dt, put, skew3, MetricDet, PointGeom, D1, D2, NV};
use super::{metric_det, Dual, Term};
use crate::surface::loop_basis::SLOTS;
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

    /// `W = (e/2)(t² s^{-1/2} − s^{1/2})` with any [`Dual`] (reference implementation).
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

    /// (metric, t, ∇t, W, W_t, W_s).
    fn parts(&self, jet: &Jet, geom: &PointGeom) -> (MetricDet, f64, [f64; NV], [f64; 5]) {
        let md = geom.md;
        let (u, v) = (jet[1], jet[2]);
        let t = dt(self.f, geom.a);
        let mut gt = [0.0; NV];
        put(&mut gt, 1, cr(v, self.f));
        put(&mut gt, 2, cr(self.f, u));
        let s = md.s;
        let r = geom.r;
        let e = self.e;
        let w = 0.5 * e * (t * t / r - r);
        let wt = e * t / r;
        let ws = 0.5 * e * (-0.5 * t * t / (r * s) - 0.5 / r);
        let _ = w;
        (md, t, gt, [w, wt, ws, r, s])
    }
}

impl Term for Flexo {
    fn name(&self) -> &'static str {
        "flexo"
    }
    fn slots(&self) -> [bool; SLOTS] {
        [false, true, true, false, false, false]
    }
    fn value(&self, jet: &Jet) -> f64 {
        self.integrand::<f64>(jet)
    }
    /// `∇W = W_t ∇t + W_s ∇s`, `W_t = e t/√s`, `W_s = −(e/4)(t²/s + 1)/√s`.
    fn add_d1_at(&self, jet: &Jet, geom: &PointGeom, q: f64, d: &mut D1) {
        let (u, v) = (jet[1], jet[2]);
        let md = &geom.md;
        let t = dt(self.f, geom.a);
        let (ir, e) = (geom.inv_r, self.e);
        let wt = q * e * t * ir;
        let ws = -0.25 * q * e * ir * (t * t * geom.inv_s + 1.0);
        d.v += q * 0.5 * e * (t * t * ir - geom.r);
        let (vf, fu) = (cr(v, self.f), cr(self.f, u));
        for k in 0..3 {
            d.g[3 + k] += wt * vf[k] + ws * md.grad[3 + k];
            d.g[6 + k] += wt * fu[k] + ws * md.grad[6 + k];
        }
    }
    fn d2(&self, jet: &Jet) -> D2 {
        let mut d = D2::zeros();
        self.add_d2(jet, 1.0, &mut d);
        d
    }
    fn add_d2(&self, jet: &Jet, q: f64, d: &mut D2) {
        let (md, t, gt, [w, wt, ws, r, s]) = self.parts(jet, &PointGeom::new(jet));
        let e = q * self.e;
        let (wt, ws) = (q * wt, q * ws);
        let wtt = e / r;
        let wts = -0.5 * e * t / (r * s);
        let wss = 0.5 * e * (0.75 * t * t / (r * s * s) + 0.25 / (r * s));
        d.v += q * w;
        for i in 3..9 {
            d.g[i] += wt * gt[i] + ws * md.grad[i];
        }
        d.rank2(&[1, 2], &gt, &md.grad, wtt, wts, wss);
        md.add_hessian(jet, d, ws);
        d.add_block(1, 2, skew3(self.f), -wt);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_derivatives_match_the_generic_oracle() {
        let j = crate::terms::test_jet();
        let fl = Flexo::new(-2.5, [0.3, 0.4, -0.5]);
        let (r1, r2) = (fl.integrand::<D1>(&j), fl.integrand::<D2>(&j));
        let (h1, h2) = (fl.d1(&j), fl.d2(&j));
        assert!((h1.v - r1.v).abs() < 1e-14);
        for i in 0..NV {
            assert!((h1.g[i] - r1.g[i]).abs() < 1e-13, "g {i}");
            for k in 0..NV {
                assert!((h2.h[i][k] - r2.h[i][k]).abs() < 1e-13, "h {i} {k}");
            }
        }
    }
}
