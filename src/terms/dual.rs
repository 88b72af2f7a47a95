//! Exact first- and second-order derivatives of integrands with respect to the 18 jet
//! variables `q = (x, a₁, a₂, a₁₁, a₁₂, a₂₂)` (index `3·slot + component`).
//!
//! The elementary polynomial invariants (dot products `x_i·x_j`, triple products
//! `x_i·(x_j × x_k)`) come with their hand-derived gradients and Hessians; integrands are
//! built from them by the product rule ([`Dual::mul`]) and the chain rule for scalar
//! functions ([`Dual::compose`]). Nothing is approximated (no finite differences).

use crate::surface::Jet;

/// Number of jet variables.
pub const NV: usize = 18;

/// A scalar carrying (some of) its derivatives in the jet variables.
pub trait Dual: Sized {
    /// The value.
    fn value(&self) -> f64;
    /// `x_i · x_j` of jet slots i, j.
    fn dot(jet: &Jet, i: usize, j: usize) -> Self;
    /// `x_i · (x_j × x_k)` of distinct jet slots.
    fn triple(jet: &Jet, i: usize, j: usize, k: usize) -> Self;
    /// `f · (x_j × x_k)` with a constant vector f, distinct slots j, k.
    fn triple_const(f: [f64; 3], jet: &Jet, j: usize, k: usize) -> Self;
    /// Product.
    fn mul(&self, o: &Self) -> Self;
    /// `α·self + β·o`.
    fn lin(&self, alpha: f64, o: &Self, beta: f64) -> Self;
    /// `φ(self)` given `φ, φ′, φ″` at the value.
    fn compose(&self, f0: f64, f1: f64, f2: f64) -> Self;
}

use crate::vec3::{cross, dot as dot3};

impl Dual for f64 {
    fn value(&self) -> f64 {
        *self
    }
    fn dot(jet: &Jet, i: usize, j: usize) -> Self {
        dot3(jet[i], jet[j])
    }
    fn triple(jet: &Jet, i: usize, j: usize, k: usize) -> Self {
        dot3(jet[i], cross(jet[j], jet[k]))
    }
    fn triple_const(f: [f64; 3], jet: &Jet, j: usize, k: usize) -> Self {
        dot3(f, cross(jet[j], jet[k]))
    }
    fn mul(&self, o: &Self) -> Self {
        self * o
    }
    fn lin(&self, a: f64, o: &Self, b: f64) -> Self {
        a * self + b * o
    }
    fn compose(&self, f0: f64, _: f64, _: f64) -> Self {
        f0
    }
}

/// Value and gradient.
#[derive(Debug, Clone, Copy)]
pub struct D1 {
    /// Value.
    pub v: f64,
    /// Gradient, `NV`.
    pub g: [f64; NV],
}

impl D1 {
    fn set(g: &mut [f64; NV], slot: usize, x: [f64; 3], a: f64) {
        for c in 0..3 {
            g[3 * slot + c] += a * x[c];
        }
    }
}

impl Dual for D1 {
    fn value(&self) -> f64 {
        self.v
    }
    fn dot(jet: &Jet, i: usize, j: usize) -> Self {
        let mut g = [0.0; NV];
        D1::set(&mut g, i, jet[j], 1.0);
        D1::set(&mut g, j, jet[i], 1.0);
        D1 {
            v: dot3(jet[i], jet[j]),
            g,
        }
    }
    fn triple(jet: &Jet, i: usize, j: usize, k: usize) -> Self {
        let mut g = [0.0; NV];
        D1::set(&mut g, i, cross(jet[j], jet[k]), 1.0);
        D1::set(&mut g, j, cross(jet[k], jet[i]), 1.0);
        D1::set(&mut g, k, cross(jet[i], jet[j]), 1.0);
        D1 {
            v: dot3(jet[i], cross(jet[j], jet[k])),
            g,
        }
    }
    fn triple_const(f: [f64; 3], jet: &Jet, j: usize, k: usize) -> Self {
        let mut g = [0.0; NV];
        D1::set(&mut g, j, cross(jet[k], f), 1.0);
        D1::set(&mut g, k, cross(f, jet[j]), 1.0);
        D1 {
            v: dot3(f, cross(jet[j], jet[k])),
            g,
        }
    }
    fn mul(&self, o: &Self) -> Self {
        let mut g = [0.0; NV];
        for i in 0..NV {
            g[i] = self.v * o.g[i] + o.v * self.g[i];
        }
        D1 { v: self.v * o.v, g }
    }
    fn lin(&self, a: f64, o: &Self, b: f64) -> Self {
        let mut g = [0.0; NV];
        for i in 0..NV {
            g[i] = a * self.g[i] + b * o.g[i];
        }
        D1 {
            v: a * self.v + b * o.v,
            g,
        }
    }
    fn compose(&self, f0: f64, f1: f64, _: f64) -> Self {
        let mut g = [0.0; NV];
        for i in 0..NV {
            g[i] = f1 * self.g[i];
        }
        D1 { v: f0, g }
    }
}

/// Value, gradient and (full, symmetric) Hessian.
#[derive(Debug, Clone)]
pub struct D2 {
    /// Value.
    pub v: f64,
    /// Gradient, `NV`.
    pub g: [f64; NV],
    /// Hessian, `NV × NV`.
    pub h: [[f64; NV]; NV],
}

/// `[w]×`, the matrix of `y ↦ w × y`.
fn skew(w: [f64; 3]) -> [[f64; 3]; 3] {
    [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]]
}

impl D2 {
    fn zero() -> D2 {
        D2 {
            v: 0.0,
            g: [0.0; NV],
            h: [[0.0; NV]; NV],
        }
    }
    /// Adds `a·M` to block (si, sj) and `a·Mᵀ` to block (sj, si).
    fn block(&mut self, si: usize, sj: usize, m: [[f64; 3]; 3], a: f64) {
        for r in 0..3 {
            for c in 0..3 {
                self.h[3 * si + r][3 * sj + c] += a * m[r][c];
                self.h[3 * sj + c][3 * si + r] += a * m[r][c];
            }
        }
    }
}

const EYE: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

impl Dual for D2 {
    fn value(&self) -> f64 {
        self.v
    }
    fn dot(jet: &Jet, i: usize, j: usize) -> Self {
        let mut d = D2::zero();
        d.v = dot3(jet[i], jet[j]);
        D1::set(&mut d.g, i, jet[j], 1.0);
        D1::set(&mut d.g, j, jet[i], 1.0);
        // i == j: block adds I twice → 2I, as ∂²(x·x) = 2I.
        d.block(i, j, EYE, 1.0);
        d
    }
    fn triple(jet: &Jet, i: usize, j: usize, k: usize) -> Self {
        let mut d = D2::zero();
        d.v = dot3(jet[i], cross(jet[j], jet[k]));
        D1::set(&mut d.g, i, cross(jet[j], jet[k]), 1.0);
        D1::set(&mut d.g, j, cross(jet[k], jet[i]), 1.0);
        D1::set(&mut d.g, k, cross(jet[i], jet[j]), 1.0);
        d.block(i, j, skew(jet[k]), -1.0);
        d.block(i, k, skew(jet[j]), 1.0);
        d.block(j, k, skew(jet[i]), -1.0);
        d
    }
    fn triple_const(f: [f64; 3], jet: &Jet, j: usize, k: usize) -> Self {
        let mut d = D2::zero();
        d.v = dot3(f, cross(jet[j], jet[k]));
        D1::set(&mut d.g, j, cross(jet[k], f), 1.0);
        D1::set(&mut d.g, k, cross(f, jet[j]), 1.0);
        d.block(j, k, skew(f), -1.0);
        d
    }
    fn mul(&self, o: &Self) -> Self {
        let mut d = D2::zero();
        d.v = self.v * o.v;
        for i in 0..NV {
            d.g[i] = self.v * o.g[i] + o.v * self.g[i];
        }
        for i in 0..NV {
            let (ai, bi) = (self.g[i], o.g[i]);
            for j in 0..NV {
                d.h[i][j] = self.v * o.h[i][j] + o.v * self.h[i][j] + ai * o.g[j] + bi * self.g[j];
            }
        }
        d
    }
    fn lin(&self, a: f64, o: &Self, b: f64) -> Self {
        let mut d = D2::zero();
        d.v = a * self.v + b * o.v;
        for i in 0..NV {
            d.g[i] = a * self.g[i] + b * o.g[i];
            for j in 0..NV {
                d.h[i][j] = a * self.h[i][j] + b * o.h[i][j];
            }
        }
        d
    }
    fn compose(&self, f0: f64, f1: f64, f2: f64) -> Self {
        let mut d = D2::zero();
        d.v = f0;
        for i in 0..NV {
            d.g[i] = f1 * self.g[i];
            let gi = f2 * self.g[i];
            for j in 0..NV {
                d.h[i][j] = f1 * self.h[i][j] + gi * self.g[j];
            }
        }
        d
    }
}

// ---------------------------------------------------------------------------------------
// Helpers for hand-derived kernels (vector calculus on the jet blocks).

/// `a × b`.
#[inline]
pub(crate) fn cr(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    cross(a, b)
}

/// `a · b`.
#[inline]
pub(crate) fn dt(a: [f64; 3], b: [f64; 3]) -> f64 {
    dot3(a, b)
}

/// Writes 3-vector `x` into slot `s` of a gradient.
#[inline]
pub(crate) fn put(g: &mut [f64; NV], s: usize, x: [f64; 3]) {
    g[3 * s] = x[0];
    g[3 * s + 1] = x[1];
    g[3 * s + 2] = x[2];
}

impl Default for D2 {
    fn default() -> Self {
        D2::zero()
    }
}

impl D2 {
    /// All zero.
    pub(crate) fn zeros() -> D2 {
        D2::zero()
    }
    /// `h += α p pᵀ + β (p qᵀ + q pᵀ) + γ q qᵀ` over the slots in `slots`.
    pub(crate) fn rank2(
        &mut self,
        slots: &[usize],
        p: &[f64; NV],
        q: &[f64; NV],
        al: f64,
        be: f64,
        ga: f64,
    ) {
        for &si in slots {
            for i in 3 * si..3 * si + 3 {
                let (pi, qi) = (p[i], q[i]);
                let a = al * pi + be * qi;
                let b = be * pi + ga * qi;
                for &sj in slots {
                    for j in 3 * sj..3 * sj + 3 {
                        self.h[i][j] += a * p[j] + b * q[j];
                    }
                }
            }
        }
    }
    /// Adds `α M` to block (si, sj) and `α Mᵀ` to (sj, si) (si ≠ sj), or `α M` to (si, si).
    pub(crate) fn add_block(&mut self, si: usize, sj: usize, m: [[f64; 3]; 3], a: f64) {
        for r in 0..3 {
            for c in 0..3 {
                self.h[3 * si + r][3 * sj + c] += a * m[r][c];
                if si != sj {
                    self.h[3 * sj + c][3 * si + r] += a * m[r][c];
                }
            }
        }
    }
}

/// `[w]×`.
pub(crate) fn skew3(w: [f64; 3]) -> [[f64; 3]; 3] {
    skew(w)
}

/// `x yᵀ`.
pub(crate) fn outer3(x: [f64; 3], y: [f64; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            m[r][c] = x[r] * y[c];
        }
    }
    m
}

/// `Σ_k c_k M_k`.
pub(crate) fn comb(terms: &[(f64, [[f64; 3]; 3])]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (c, t) in terms {
        for r in 0..3 {
            for k in 0..3 {
                m[r][k] += c * t[r][k];
            }
        }
    }
    m
}

/// The identity.
pub(crate) const I3: [[f64; 3]; 3] = EYE;

/// `s = |a₁ × a₂|² = g₁₁g₂₂ − g₁₂²` with its gradient (slots 1, 2) and Hessian blocks
/// `(uu, vv, uv)`: `2g₂₂I − 2vvᵀ`, `2g₁₁I − 2uuᵀ`, `4uvᵀ − 2vuᵀ − 2g₁₂I`.
#[derive(Debug, Clone, Copy)]
pub struct MetricDet {
    /// `s = det g`.
    pub s: f64,
    /// `g₁₁ = a₁·a₁`.
    pub g11: f64,
    /// `g₁₂ = a₁·a₂`.
    pub g12: f64,
    /// `g₂₂ = a₂·a₂`.
    pub g22: f64,
    /// `∇s` (non-zero in slots 1 and 2 only).
    pub grad: [f64; NV],
}

/// The geometry of one quadrature point that several terms share (computed once per point
/// by the assembly): the metric determinant with its gradient, `a = a₁ × a₂` (`|a| = √s`,
/// `n = a/√s`) and `√s`.
#[derive(Debug, Clone, Copy)]
pub struct PointGeom {
    /// `s = det g`, `g_αβ` and `∇s`.
    pub md: MetricDet,
    /// `a = a₁ × a₂`.
    pub a: [f64; 3],
    /// `√s = |a|`, the area element.
    pub r: f64,
    /// `1/√s`.
    pub inv_r: f64,
    /// `1/s`.
    pub inv_s: f64,
}

impl PointGeom {
    /// The geometry of `jet`.
    #[inline]
    pub fn new(jet: &Jet) -> PointGeom {
        let md = MetricDet::new(jet);
        let r = md.s.sqrt();
        PointGeom::with_area_element(jet, md, r, 1.0 / r)
    }

    /// The geometry of `jet` with its metric, `√s` and `1/√s` already computed (the
    /// assembly takes the square roots and reciprocals of a block of points together).
    #[inline]
    pub fn with_area_element(jet: &Jet, md: MetricDet, r: f64, inv_r: f64) -> PointGeom {
        PointGeom {
            md,
            a: cr(jet[1], jet[2]),
            r,
            inv_r,
            inv_s: inv_r * inv_r,
        }
    }
}

impl MetricDet {
    /// `s`, `g` and `∇s` of `jet`.
    #[inline]
    pub fn new(jet: &Jet) -> MetricDet {
        let (u, v) = (jet[1], jet[2]);
        let (g11, g12, g22) = (dot3(u, u), dot3(u, v), dot3(v, v));
        let mut grad = [0.0; NV];
        for c in 0..3 {
            grad[3 + c] = 2.0 * (g22 * u[c] - g12 * v[c]);
            grad[6 + c] = 2.0 * (g11 * v[c] - g12 * u[c]);
        }
        MetricDet {
            s: g11 * g22 - g12 * g12,
            g11,
            g12,
            g22,
            grad,
        }
    }
    /// Adds `α ∇²s`.
    pub(crate) fn add_hessian(&self, jet: &Jet, d: &mut D2, a: f64) {
        let (u, v) = (jet[1], jet[2]);
        d.add_block(
            1,
            1,
            comb(&[(2.0 * self.g22, EYE), (-2.0, outer3(v, v))]),
            a,
        );
        d.add_block(
            2,
            2,
            comb(&[(2.0 * self.g11, EYE), (-2.0, outer3(u, u))]),
            a,
        );
        d.add_block(
            1,
            2,
            comb(&[
                (4.0, outer3(u, v)),
                (-2.0, outer3(v, u)),
                (-2.0 * self.g12, EYE),
            ]),
            a,
        );
    }
}
