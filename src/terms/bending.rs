//! Bending energy `E_b = ∫ 2H² dA` (κ = 1, zero spontaneous curvature; docs/conventions.md §1) with
//! `H = −½ g^{αβ}(a_αβ·n)` (H = +1/r on a sphere).
//!
//! With `u = a₁, v = a₂, A = a₁₁, B = a₁₂, C = a₂₂`, `a = u × v`, `s = |a|² = det g`,
//! `c₁ = A·a, c₂ = B·a, c₃ = C·a` and `P = g₂₂c₁ − 2g₁₂c₂ + g₁₁c₃ = m·a`
//! (`m = g₂₂A − 2g₁₂B + g₁₁C`) one has `H = −P / (2 s^{3/2})`, so the integrand (area
//! element included) is `W = 2H²√s = ½ P² s^{-5/2}` (kinematics after Cirak, Ortiz &
//! Schröder 2000).
//!
//! Hand-derived derivatives:
//! `∂P/∂u = v × m − 2c₂v + 2c₃u`, `∂P/∂v = m × u + 2c₁v − 2c₂u`,
//! `∂P/∂A = g₂₂a`, `∂P/∂B = −2g₁₂a`, `∂P/∂C = g₁₁a`; the Hessian blocks of P are given in
//! [`Bending::d2`]. The generic [`Bending::integrand`] (product/chain rules on the
//! invariants) is the oracle they are tested against.

use super::dual::{comb, cr, dt, outer3, put, skew3, MetricDet, PointGeom, D1, D2, I3, NV};
use super::{metric_det, Dual, Term};
use crate::surface::loop_basis::SLOTS;
use crate::surface::Jet;

/// The bending term `∫ 2H² dA`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Bending;

const SLOTS_B: [usize; 5] = [1, 2, 3, 4, 5];

impl Bending {
    /// `W = ½ P² s^{-5/2}` with any [`Dual`] (reference implementation).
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

    /// `P = m·a`, `m = g₂₂A − 2g₁₂B + g₁₁C` and `(c₁, c₂, c₃) = (A·a, B·a, C·a)`.
    fn invariants(jet: &Jet, geom: &PointGeom) -> (f64, [f64; 3], [f64; 3]) {
        let md = &geom.md;
        let [_, _, _, a11, a12, a22] = *jet;
        let a = geom.a;
        let mut m = [0.0; 3];
        for k in 0..3 {
            m[k] = md.g22 * a11[k] - 2.0 * md.g12 * a12[k] + md.g11 * a22[k];
        }
        (dt(m, a), m, [dt(a11, a), dt(a12, a), dt(a22, a)])
    }

    /// `∂P/∂u = v × m − 2c₂v + 2c₃u` and `∂P/∂v = m × u + 2c₁v − 2c₂u`.
    fn dp_tangents(jet: &Jet, m: [f64; 3], [c1, c2, c3]: [f64; 3]) -> ([f64; 3], [f64; 3]) {
        let (u, v) = (jet[1], jet[2]);
        let (vm, mu) = (cr(v, m), cr(m, u));
        let mut pu = [0.0; 3];
        let mut pv = [0.0; 3];
        for k in 0..3 {
            pu[k] = vm[k] - 2.0 * c2 * v[k] + 2.0 * c3 * u[k];
            pv[k] = mu[k] + 2.0 * c1 * v[k] - 2.0 * c2 * u[k];
        }
        (pu, pv)
    }

    /// Common quantities: (metric, P, ∇P, a, m, c₁, c₂, c₃).
    #[allow(clippy::type_complexity)]
    fn parts(
        jet: &Jet,
        geom: &PointGeom,
    ) -> (MetricDet, f64, [f64; NV], [f64; 3], [f64; 3], [f64; 3]) {
        let md = geom.md;
        let a = geom.a;
        let (p, m, c) = Bending::invariants(jet, geom);
        let (pu, pv) = Bending::dp_tangents(jet, m, c);
        let mut gp = [0.0; NV];
        put(&mut gp, 1, pu);
        put(&mut gp, 2, pv);
        put(&mut gp, 3, [md.g22 * a[0], md.g22 * a[1], md.g22 * a[2]]);
        let b = -2.0 * md.g12;
        put(&mut gp, 4, [b * a[0], b * a[1], b * a[2]]);
        put(&mut gp, 5, [md.g11 * a[0], md.g11 * a[1], md.g11 * a[2]]);
        (md, p, gp, a, m, c)
    }
}

impl Term for Bending {
    fn name(&self) -> &'static str {
        "bending"
    }
    fn slots(&self) -> [bool; SLOTS] {
        [false, true, true, true, true, true]
    }
    fn value(&self, jet: &Jet) -> f64 {
        self.integrand::<f64>(jet)
    }
    /// `∇W = W_P ∇P + W_s ∇s` with `W_P = P s^{-5/2}`, `W_s = −(5/4) P² s^{-7/2}` (the
    /// blocks of ∇P of the module header, written out: no temporaries).
    fn add_d1_at(&self, jet: &Jet, geom: &PointGeom, w: f64, d: &mut D1) {
        let (md, a) = (&geom.md, geom.a);
        let (p, m, c) = Bending::invariants(jet, geom);
        let (pu, pv) = Bending::dp_tangents(jet, m, c);
        let s52 = geom.inv_s * geom.inv_s * geom.inv_r;
        let wp = w * p * s52;
        let ws = -1.25 * w * p * p * s52 * geom.inv_s;
        d.v += w * 0.5 * p * p * s52;
        let (b22, b12, b11) = (wp * md.g22, -2.0 * wp * md.g12, wp * md.g11);
        for k in 0..3 {
            d.g[3 + k] += wp * pu[k] + ws * md.grad[3 + k];
            d.g[6 + k] += wp * pv[k] + ws * md.grad[6 + k];
            d.g[9 + k] += b22 * a[k];
            d.g[12 + k] += b12 * a[k];
            d.g[15 + k] += b11 * a[k];
        }
    }
    fn d2(&self, jet: &Jet) -> D2 {
        let mut d = D2::zeros();
        self.add_d2(jet, 1.0, &mut d);
        d
    }
    fn add_d2(&self, jet: &Jet, w: f64, d: &mut D2) {
        let geom = PointGeom::new(jet);
        let (md, p, gp, a, m, [c1, c2, c3]) = Bending::parts(jet, &geom);
        let [_, u, v, aa, bb, cc] = *jet;
        let s = md.s;
        let s52 = 1.0 / (s * s * s.sqrt());
        let (wp, ws) = (w * p * s52, -1.25 * w * p * p * s52 / s);
        let (wpp, wps, wss) = (
            w * s52,
            -2.5 * w * p * s52 / s,
            4.375 * w * p * p * s52 / (s * s),
        );
        d.v += w * 0.5 * p * p * s52;
        for i in 3..NV {
            d.g[i] += wp * gp[i] + ws * md.grad[i];
        }
        d.rank2(&SLOTS_B, &gp, &md.grad, wpp, wps, wss);
        md.add_hessian(jet, d, ws);
        let (vb, vc, va) = (cr(v, bb), cr(v, cc), cr(v, aa));
        let (au, bu, cu) = (cr(aa, u), cr(bb, u), cr(cc, u));
        let uu = comb(&[
            (-2.0, outer3(vb, v)),
            (-2.0, outer3(v, vb)),
            (2.0, outer3(vc, u)),
            (2.0, outer3(u, vc)),
            (2.0 * c3, I3),
        ]);
        let vv = comb(&[
            (2.0, outer3(au, v)),
            (2.0, outer3(v, au)),
            (-2.0, outer3(bu, u)),
            (-2.0, outer3(u, bu)),
            (2.0 * c1, I3),
        ]);
        let uv = comb(&[
            (-1.0, skew3(m)),
            (2.0, outer3(va, v)),
            (-2.0, outer3(vb, u)),
            (-2.0 * c2, I3),
            (-2.0, outer3(v, bu)),
            (2.0, outer3(u, cu)),
        ]);
        let (sv, su) = (skew3(v), skew3(u));
        d.add_block(1, 1, uu, wp);
        d.add_block(2, 2, vv, wp);
        d.add_block(1, 2, uv, wp);
        d.add_block(1, 3, comb(&[(md.g22, sv)]), wp);
        d.add_block(1, 4, comb(&[(-2.0 * md.g12, sv), (-2.0, outer3(v, a))]), wp);
        d.add_block(1, 5, comb(&[(md.g11, sv), (2.0, outer3(u, a))]), wp);
        d.add_block(2, 3, comb(&[(-md.g22, su), (2.0, outer3(v, a))]), wp);
        d.add_block(2, 4, comb(&[(2.0 * md.g12, su), (-2.0, outer3(u, a))]), wp);
        d.add_block(2, 5, comb(&[(-md.g11, su)]), wp);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_derivatives_match_the_generic_oracle() {
        let j = crate::terms::test_jet();
        let b = Bending;
        let (r1, r2) = (b.integrand::<D1>(&j), b.integrand::<D2>(&j));
        let (h1, h2) = (b.d1(&j), b.d2(&j));
        let sc = r2.h.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!((h1.v - r1.v).abs() < 1e-13 * r1.v.abs());
        for i in 0..NV {
            assert!((h1.g[i] - r1.g[i]).abs() < 1e-12 * sc, "g {i}");
            assert!((h2.g[i] - r2.g[i]).abs() < 1e-12 * sc, "g {i}");
            for k in 0..NV {
                assert!(
                    (h2.h[i][k] - r2.h[i][k]).abs() < 1e-12 * sc,
                    "h {i} {k}: {} vs {}",
                    h2.h[i][k],
                    r2.h[i][k]
                );
            }
        }
    }
}
