//! Forward-mode dual numbers `a + Σ bᵢ εᵢ` (εᵢ εⱼ = 0) with a fixed number of derivative
//! directions, and the [`Scalar`] trait that lets the shape equations, the RK45 integrator
//! and the discrete profile energy run on `f64` (values) or on [`Dual`] (values and exact
//! first derivatives: the variational equations of the integrator, and gradients).

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A dual number with `N` derivative components.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize> {
    /// Value.
    pub re: f64,
    /// Derivatives with respect to the `N` seeded inputs.
    pub eps: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// A constant (zero derivatives).
    #[inline]
    pub fn constant(re: f64) -> Self {
        Dual { re, eps: [0.0; N] }
    }
    /// The `i`-th seeded variable with value `re`.
    #[inline]
    pub fn variable(re: f64, i: usize) -> Self {
        let mut eps = [0.0; N];
        eps[i] = 1.0;
        Dual { re, eps }
    }
    #[inline]
    fn chain(self, f: f64, df: f64) -> Self {
        let mut eps = self.eps;
        for e in eps.iter_mut() {
            *e *= df;
        }
        Dual { re: f, eps }
    }
}

/// Real-like scalars: `f64` and [`Dual`].
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + std::fmt::Debug
{
    /// Lift a constant.
    fn cst(x: f64) -> Self;
    /// The value part.
    fn re(&self) -> f64;
    /// sin.
    fn sin(self) -> Self;
    /// cos.
    fn cos(self) -> Self;
    /// sqrt.
    fn sqrt(self) -> Self;
    /// (sin, cos) with one evaluation of both.
    fn sin_cos(self) -> (Self, Self);
    /// Square.
    #[inline]
    fn sq(self) -> Self {
        self * self
    }
}

impl Scalar for f64 {
    #[inline]
    fn cst(x: f64) -> Self {
        x
    }
    #[inline]
    fn re(&self) -> f64 {
        *self
    }
    #[inline]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        sincos(self)
    }
}

impl<const N: usize> Scalar for Dual<N> {
    #[inline]
    fn cst(x: f64) -> Self {
        Dual::constant(x)
    }
    #[inline]
    fn re(&self) -> f64 {
        self.re
    }
    #[inline]
    fn sin(self) -> Self {
        let (s, c) = sincos(self.re);
        self.chain(s, c)
    }
    #[inline]
    fn cos(self) -> Self {
        let (s, c) = sincos(self.re);
        self.chain(c, -s)
    }
    #[inline]
    fn sqrt(self) -> Self {
        let r = self.re.sqrt();
        self.chain(r, 0.5 / r)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = sincos(self.re);
        (self.chain(s, c), self.chain(c, -s))
    }
}

/// Beyond this |x| the reduction below loses accuracy: [`sincos`] falls back to libm.
const SINCOS_REDUCED_MAX: f64 = 1e5;

/// (sin x, cos x) to within 2 ulp for |x| ≤ 1e5 (libm's `sin_cos` beyond), about 3× cheaper
/// than libm's: the shape equations evaluate it at every Runge–Kutta stage, where libm's
/// took a third of a continuation step's time.
///
/// Reduction x = kπ/2 + r, |r| ≤ π/4, with π/2 split in three parts (Cody–Waite: k·P₁ and
/// k·P₂ are exact for |k| < 2²⁰); then the Taylor series sin r = Σ (−1)ʲ r²ʲ⁺¹/(2j+1)! to
/// r¹⁷ and cos r = Σ (−1)ʲ r²ʲ/(2j)! to r¹⁸ (truncation below 1e-19 on |r| ≤ π/4), and the
/// quadrant k mod 4 picks (±sin r, ±cos r).
#[inline]
pub fn sincos(x: f64) -> (f64, f64) {
    if x.abs().is_nan() || x.abs() > SINCOS_REDUCED_MAX {
        return x.sin_cos();
    }
    // π/2 = P1 + P2 + P3: P1 and P2 have 33 significant bits, P3 the rest
    const P1: f64 = 1.570_796_326_734_125_6;
    const P2: f64 = 6.077_100_506_303_966e-11;
    const P3: f64 = 2.022_266_248_795_950_6e-21;
    // round to nearest by the 1.5·2⁵² shift (|x·2/π| < 2⁵¹; libm's `round` is a call)
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let k = (x * std::f64::consts::FRAC_2_PI + SHIFT) - SHIFT;
    let r = ((x - k * P1) - k * P2) - k * P3;
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    // the series in r² by Estrin's scheme (depth 4 instead of Horner's 8)
    const S: [f64; 8] = [
        -1.0 / 6.0,
        1.0 / 120.0,
        -1.0 / 5040.0,
        1.0 / 362_880.0,
        -1.0 / 39_916_800.0,
        1.0 / 6_227_020_800.0,
        -1.0 / 1_307_674_368_000.0,
        1.0 / 355_687_428_096_000.0,
    ];
    const C: [f64; 9] = [
        -0.5,
        1.0 / 24.0,
        -1.0 / 720.0,
        1.0 / 40_320.0,
        -1.0 / 3_628_800.0,
        1.0 / 479_001_600.0,
        -1.0 / 87_178_291_200.0,
        1.0 / 20_922_789_888_000.0,
        -1.0 / 6_402_373_705_728_000.0,
    ];
    let ps = (S[0] + S[1] * r2)
        + r4 * (S[2] + S[3] * r2)
        + r8 * ((S[4] + S[5] * r2) + r4 * (S[6] + S[7] * r2));
    let pc = (C[0] + C[1] * r2)
        + r4 * (C[2] + C[3] * r2)
        + r8 * ((C[4] + C[5] * r2) + r4 * (C[6] + C[7] * r2) + r8 * C[8]);
    let sr = r + r * r2 * ps;
    let cr = 1.0 + r2 * pc;
    match (k as i64) & 3 {
        0 => (sr, cr),
        1 => (cr, -sr),
        2 => (-sr, -cr),
        _ => (-cr, sr),
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        self.re += o.re;
        for i in 0..N {
            self.eps[i] += o.eps[i];
        }
        self
    }
}
impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        self.re -= o.re;
        for i in 0..N {
            self.eps[i] -= o.eps[i];
        }
        self
    }
}
impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut eps = [0.0; N];
        for i in 0..N {
            eps[i] = self.eps[i] * o.re + self.re * o.eps[i];
        }
        Dual {
            re: self.re * o.re,
            eps,
        }
    }
}
impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.re;
        let q = self.re * inv;
        let mut eps = [0.0; N];
        for i in 0..N {
            eps[i] = (self.eps[i] - q * o.eps[i]) * inv;
        }
        Dual { re: q, eps }
    }
}
impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline]
    fn neg(mut self) -> Self {
        self.re = -self.re;
        for e in self.eps.iter_mut() {
            *e = -*e;
        }
        self
    }
}
impl<const N: usize> Add<f64> for Dual<N> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: f64) -> Self {
        self.re += o;
        self
    }
}
impl<const N: usize> Sub<f64> for Dual<N> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: f64) -> Self {
        self.re -= o;
        self
    }
}
impl<const N: usize> Mul<f64> for Dual<N> {
    type Output = Self;
    #[inline]
    fn mul(mut self, o: f64) -> Self {
        self.re *= o;
        for e in self.eps.iter_mut() {
            *e *= o;
        }
        self
    }
}
impl<const N: usize> Div<f64> for Dual<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: f64) -> Self {
        self * (1.0 / o)
    }
}
impl<const N: usize> AddAssign for Dual<N> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<const N: usize> SubAssign for Dual<N> {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl<const N: usize> MulAssign for Dual<N> {
    #[inline]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reduced-range sincos against libm: within 2 ulp of 1 (absolute 4.5e-16) on a
    /// dense sweep of [−50, 50], at the quadrant boundaries kπ/2 and their neighbours, and
    /// at large arguments; non-finite inputs give NaN as libm's.
    #[test]
    fn sincos_agrees_with_libm() {
        let mut worst = 0.0f64;
        let mut check = |x: f64| {
            let (s, c) = sincos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        };
        for i in -500_000..=500_000 {
            check(i as f64 * 1e-4 + 1.234_567e-6);
        }
        for k in -64..=64 {
            let x = k as f64 * std::f64::consts::FRAC_PI_2;
            for d in [-1e-9, -1e-15, 0.0, 1e-15, 1e-9] {
                check(x + d);
            }
        }
        for x in [
            1e-300,
            5e-8,
            std::f64::consts::FRAC_PI_4,
            99_999.9,
            2e5,
            1e12,
        ] {
            check(x);
            check(-x);
        }
        assert!(worst < 4.5e-16, "max |sincos − libm| = {worst:e}");
        assert!(sincos(f64::NAN).0.is_nan() && sincos(f64::INFINITY).1.is_nan());
        assert_eq!(sincos(0.0), (0.0, 1.0));
    }

    #[test]
    fn derivatives_of_elementary_functions() {
        let x = Dual::<2>::variable(0.7, 0);
        let y = Dual::<2>::variable(1.3, 1);
        let f = (x * y).sin() / (y.sqrt() + x.cos());
        let g = |x: f64, y: f64| (x * y).sin() / (y.sqrt() + x.cos());
        let h = 1e-6;
        let dx = (g(0.7 + h, 1.3) - g(0.7 - h, 1.3)) / (2.0 * h);
        let dy = (g(0.7, 1.3 + h) - g(0.7, 1.3 - h)) / (2.0 * h);
        assert!((f.re - g(0.7, 1.3)).abs() < 1e-15);
        assert!((f.eps[0] - dx).abs() < 1e-9);
        assert!((f.eps[1] - dy).abs() < 1e-9);
    }
}
