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

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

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
