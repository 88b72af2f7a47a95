//! The shape equations of an axisymmetric membrane and their integration.
//!
//! Profile in angle–arc-length form, state `y = (ρ, z, ψ, p_ψ, p_ρ, A, V, E_b, E_f)` along
//! the arc length s, with the paper's scaled Hamiltonian (supplement, Eq. S15; energy scaled
//! by πκ):
//!
//! ```text
//! ℋ = p_ψ²/(4ρ) − p_ψ sinψ/ρ − 2σρ + p_ρ cosψ + p_z sinψ − Pρ² sinψ + eρ sin²ψ
//! ψ'   = p_ψ/(2ρ) − sinψ/ρ                  ρ' = cosψ        z' = sinψ
//! p_ψ' = (p_ψ/ρ + Pρ² − p_z) cosψ + p_ρ sinψ − 2eρ sinψ cosψ
//! p_ρ' = (p_ψ/ρ)(p_ψ/(4ρ) − sinψ/ρ) + 2σ + 2Pρ sinψ − e sin²ψ          p_z' = 0
//! ```
//!
//! (supplement, Eq. S16) and the integrals `A' = 2πρ`, `V' = πρ² sinψ`, the bending energy
//! `E_b' = π p_ψ²/(4ρ)` (= 2H² dA/ds, since p_ψ = 2ρ(ψ' + sinψ/ρ)) and the field integral
//! `J' = −π ρ sin²ψ` (= ½((z·n)² − 1) dA/ds; the flexoelectric energy is E_f = e J), in
//! units of κ.
//!
//! Integration is by the Dormand–Prince 5(4) pair with error control on the value part; on
//! [`Dual`](super::dual::Dual) numbers the same steps carry the exact derivatives of the
//! discrete map (the variational equations), which Newton's method uses.

use super::dual::Scalar;
use std::f64::consts::PI;

/// Number of state components.
pub const NY: usize = 9;
/// Index of ρ.
pub const RHO: usize = 0;
/// Index of z.
pub const Z: usize = 1;
/// Index of ψ.
pub const PSI: usize = 2;
/// Index of p_ψ.
pub const PPSI: usize = 3;
/// Index of p_ρ.
pub const PRHO: usize = 4;
/// Index of the area integral.
pub const AREA: usize = 5;
/// Index of the volume integral.
pub const VOL: usize = 6;
/// Index of the bending-energy integral.
pub const EB: usize = 7;
/// Index of the field integral J = ½∫((z·n)² − 1) dA = −π∫ρ sin²ψ ds (E_f = e J).
pub const EF: usize = 8;

/// The multipliers and constants of the shape equations.
#[derive(Clone, Copy, Debug)]
pub struct Coeffs<T> {
    /// Tension σ (units κ/R²).
    pub sigma: T,
    /// Pressure multiplier P (units κ/R³; P = −Δp).
    pub p: T,
    /// Field parameter e.
    pub e: T,
    /// The conserved axial momentum p_z of the segment.
    pub pz: T,
}

/// Right-hand side dy/ds of the shape equations (module doc).
#[inline(always)]
pub fn rhs<T: Scalar>(y: &[T; NY], k: &Coeffs<T>) -> [T; NY] {
    let rho = y[RHO];
    let (s, c) = y[PSI].sin_cos();
    let ppsi = y[PPSI];
    let inv = T::cst(1.0) / rho;
    let a = ppsi * inv; // p_ψ/ρ
    let sr = s * inv; // sinψ/ρ
    let dpsi = a * 0.5 - sr;
    let dppsi = (a + k.p * rho * rho - k.pz) * c + y[PRHO] * s - k.e * rho * s * c * 2.0;
    let dprho = a * (a * 0.25 - sr) + k.sigma * 2.0 + k.p * rho * s * 2.0 - k.e * s * s;
    [
        c,
        s,
        dpsi,
        dppsi,
        dprho,
        rho * (2.0 * PI),
        rho * rho * s * PI,
        ppsi * ppsi * inv * (0.25 * PI),
        -(rho * s * s * PI),
    ]
}

/// The Hamiltonian ℋ at a state (must vanish on every free segment).
pub fn hamiltonian<T: Scalar>(y: &[T; NY], k: &Coeffs<T>) -> T {
    let rho = y[RHO];
    let (s, c) = y[PSI].sin_cos();
    let ppsi = y[PPSI];
    ppsi * ppsi / (rho * 4.0) - ppsi * s / rho - k.sigma * rho * 2.0 + y[PRHO] * c + k.pz * s
        - k.p * rho * rho * s
        + k.e * rho * s * s
}

/// Series expansion at a regular axis point where the profile *leaves* the axis (ψ = 0 at
/// s = 0, moving outward), to the orders that make the omitted terms O(s⁵) in the state and
/// O(s⁶) in the integrals:
///
/// ψ = c s + d s³, 16 d = P + 2σc − 2ec; ρ = s − c²s³/6; z = z₀ + c s²/2 + (d/4 − c³/24) s⁴;
/// p_ψ = 4cs + (8d − 2c³/3) s³; p_ρ = 2σ s + (4cd + 2Pc − ec²) s³/3 (p_z = 0: regularity);
/// A = π s² − πc² s⁴/12, V = πc s⁴/4, E_b = π(2c² s² + (4cd − c⁴/6) s⁴), J = −πc² s⁴/4.
///
/// `c` is the meridional curvature ψ' at the axis.
pub fn axis_series<T: Scalar>(c: T, z0: T, k: &Coeffs<T>, s: f64) -> [T; NY] {
    let s2 = s * s;
    let s3 = s2 * s;
    let s4 = s2 * s2;
    let c2 = c * c;
    let c3 = c2 * c;
    let d = (k.p + k.sigma * c * 2.0 - k.e * c * 2.0) / 16.0;
    [
        T::cst(s) - c2 * (s3 / 6.0),
        z0 + c * (s2 / 2.0) + (d / 4.0 - c3 / 24.0) * s4,
        c * s + d * s3,
        c * (4.0 * s) + (d * 8.0 - c3 * (2.0 / 3.0)) * s3,
        k.sigma * (2.0 * s) + (c * d * 4.0 + k.p * c * 2.0 - k.e * c2) * (s3 / 3.0),
        T::cst(PI * s2) - c2 * (PI * s4 / 12.0),
        c * (PI * s4 / 4.0),
        (c2 * (2.0 * s2) + (c * d * 4.0 - c2 * c2 / 6.0) * s4) * PI,
        -(c2 * (PI * s4 / 4.0)),
    ]
}

/// Series at a regular axis point where the profile *arrives* at the axis at s = s̄ (ψ = π),
/// evaluated at s̄ − u. By the reflection (ρ, z, ψ, p_ψ, p_ρ)(s̄ − u) =
/// (ρ̃, z_e − (z̃ − z̃₀), π − ψ̃, p̃_ψ, −p̃_ρ)(u) of [`axis_series`]; the integrals are those
/// over [s̄ − u, s̄] (same signs as at a start: the reflection preserves them).
/// `c` is ψ' at the end.
pub fn axis_series_end<T: Scalar>(c: T, z_end: T, k: &Coeffs<T>, u: f64) -> [T; NY] {
    let t = axis_series(c, T::cst(0.0), k, u);
    [
        t[RHO],
        z_end - t[Z],
        T::cst(PI) - t[PSI],
        t[PPSI],
        -t[PRHO],
        t[AREA],
        t[VOL],
        t[EB],
        t[EF],
    ]
}

/// Options of the adaptive integrator.
#[derive(Clone, Copy, Debug)]
pub struct OdeOptions {
    /// Relative tolerance per step.
    pub rtol: f64,
    /// Absolute tolerance per step.
    pub atol: f64,
    /// Maximum number of steps per segment.
    pub max_steps: usize,
}

impl Default for OdeOptions {
    fn default() -> Self {
        OdeOptions {
            rtol: 1e-12,
            atol: 1e-12,
            max_steps: 20_000,
        }
    }
}

/// Why an integration stopped early.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OdeFailure {
    /// ρ reached zero or below inside the segment (the profile hit the axis).
    HitAxis,
    /// The step size underflowed or the step limit was reached.
    StepFailure,
    /// A non-finite value appeared.
    NonFinite,
}

/// One recorded sample (value parts only): arc-length fraction τ ∈ [0, 1] and the state.
pub type Sample = (f64, [f64; NY]);

// Dormand–Prince 5(4) tableau.
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// x^(−1/5) for the step-size controller h ← 0.9 h err^(−1/5), to a relative 1e-9 (libm's
/// `pow` took 8 % of a continuation step). With x = m 2^(5q + j), m ∈ [1, 2), j ∈ 0..5:
/// x^(−1/5) = 2^(−q) 2^(−j/5) m^(−1/5), the last from a linear start refined by three Newton
/// steps on y⁻⁵ = m, y ← y (6 − m y⁵)/5 (start error ≤ 0.013, quadratic convergence).
/// Non-normal or non-finite x go to libm.
#[inline]
fn inv_fifth_root(x: f64) -> f64 {
    if !x.is_normal() || x < 0.0 {
        return x.powf(-0.2);
    }
    // 2^(−j/5), j = 0..4
    const TWO_POW: [f64; 5] = [
        1.0,
        0.870_550_563_296_124_1,
        0.757_858_283_255_198_9,
        0.659_753_955_386_447_1,
        0.574_349_177_498_517_3,
    ];
    let bits = x.to_bits();
    let ex = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let m = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52));
    let (q, j) = (ex.div_euclid(5), ex.rem_euclid(5) as usize);
    let mut y = 1.129_449_436_703_876 - 0.129_449_436_703_876 * m;
    for _ in 0..3 {
        let y2 = y * y;
        y *= (6.0 - m * y2 * y2 * y) * 0.2;
    }
    // 2^(−q) is exact (|q| ≤ 205)
    y * TWO_POW[j] * f64::from_bits(((1023 - q) as u64) << 52)
}

/// Integrates the shape equations from `y0` over an arc length `len` (negative: backward),
/// in the scaled variable τ ∈ [0, 1] (dy/dτ = len · f(y)), so that `len` may itself carry
/// derivatives. Returns the state at τ = 1. Samples at every accepted step (and τ = 0) are
/// pushed to `record` if given.
///
/// On x86-64 CPUs with AVX2 the same code runs compiled for it (4-wide vectors for the
/// stage sums and the dual parts; the same operations in the same order, no FMA
/// contraction, so the same bits as the baseline SSE2 build).
pub fn integrate<T: Scalar>(
    y0: [T; NY],
    len: T,
    k: &Coeffs<T>,
    opt: &OdeOptions,
    record: Option<&mut Vec<Sample>>,
) -> Result<[T; NY], OdeFailure> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { integrate_avx2(y0, len, k, opt, record) };
    }
    integrate_body(y0, len, k, opt, record)
}

/// [`integrate_body`] compiled with AVX2 enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn integrate_avx2<T: Scalar>(
    y0: [T; NY],
    len: T,
    k: &Coeffs<T>,
    opt: &OdeOptions,
    record: Option<&mut Vec<Sample>>,
) -> Result<[T; NY], OdeFailure> {
    integrate_body(y0, len, k, opt, record)
}

/// The body of [`integrate`].
#[inline(always)]
fn integrate_body<T: Scalar>(
    y0: [T; NY],
    len: T,
    k: &Coeffs<T>,
    opt: &OdeOptions,
    mut record: Option<&mut Vec<Sample>>,
) -> Result<[T; NY], OdeFailure> {
    #[inline(always)]
    fn scaled<T: Scalar>(y: &[T; NY], k: &Coeffs<T>, len: T) -> [T; NY] {
        let mut d = rhs(y, k);
        for v in d.iter_mut() {
            *v *= len;
        }
        d
    }
    let f = |y: &[T; NY]| scaled(y, k, len);
    let lre = len.re().abs();
    let mut y = y0;
    if let Some(r) = record.as_deref_mut() {
        r.push((0.0, y.map(|v| v.re())));
    }
    if lre == 0.0 {
        return Ok(y);
    }
    let mut tau = 0.0f64;
    // initial step: a fraction of the distance to the axis (the 1/ρ terms set the scale)
    let mut h = (0.1 * y0[RHO].re().abs().max(1e-6) / lre).clamp(1e-10, 0.05);
    let mut k1 = f(&y);
    let mut steps = 0usize;
    while tau < 1.0 {
        if steps >= opt.max_steps {
            return Err(OdeFailure::StepFailure);
        }
        steps += 1;
        let last = tau + h >= 1.0;
        if last {
            h = 1.0 - tau;
        }
        let mut ks: [[T; NY]; 7] = [k1; 7];
        // the last stage is evaluated at the new point (first same as last): its argument
        // is the fifth-order solution
        let mut ynew = y;
        for st in 1..7 {
            let mut yt = y;
            for (j, kj) in ks.iter().enumerate().take(st) {
                let a = A[st][j];
                if a != 0.0 {
                    for i in 0..NY {
                        yt[i] += kj[i] * (a * h);
                    }
                }
            }
            if yt[RHO].re() <= 0.0 {
                // stage left the half-plane: shrink and retry
                ks[st] = [T::cst(f64::NAN); NY];
                break;
            }
            ks[st] = f(&yt);
            if st == 6 {
                ynew = yt;
            }
        }
        let bad = ks.iter().any(|kk| !kk[0].re().is_finite());
        let mut err = 0.0f64;
        if !bad {
            // the embedded error estimate h Σ E_j k_j, on the values
            let mut ev = [0.0f64; NY];
            for (kj, &ej) in ks.iter().zip(&E) {
                if ej != 0.0 {
                    for i in 0..NY {
                        ev[i] += ej * kj[i].re();
                    }
                }
            }
            for i in 0..NY {
                let sc = opt.atol + opt.rtol * y[i].re().abs().max(ynew[i].re().abs());
                err = err.max((ev[i] * h).abs() / sc);
            }
        }
        if bad || !err.is_finite() || ynew[RHO].re() <= 0.0 {
            h *= 0.25;
            if h < 1e-14 {
                return Err(if ynew[RHO].re() <= 0.0 || bad {
                    OdeFailure::HitAxis
                } else {
                    OdeFailure::NonFinite
                });
            }
            continue;
        }
        if err <= 1.0 {
            tau = if last { 1.0 } else { tau + h };
            y = ynew;
            k1 = ks[6];
            if let Some(r) = record.as_deref_mut() {
                r.push((tau, y.map(|v| v.re())));
            }
            let fac = if err == 0.0 {
                5.0
            } else {
                (0.9 * inv_fifth_root(err)).clamp(0.2, 5.0)
            };
            h *= fac;
        } else {
            h *= (0.9 * inv_fifth_root(err)).clamp(0.1, 0.9);
            if h < 1e-14 {
                return Err(OdeFailure::StepFailure);
            }
        }
    }
    Ok(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 build of the integrator (chosen at run time) gives the same bits as the
    /// baseline build, on values and on dual numbers (the variational equations), over a
    /// nontrivial segment (e ≠ 0, p_z ≠ 0, samples recorded).
    #[test]
    fn dispatched_integrator_is_bit_identical_to_the_baseline() {
        use crate::axisym::dual::Dual;
        let k = Coeffs {
            sigma: 0.4,
            p: 1.1,
            e: 2.5,
            pz: 0.3,
        };
        let opt = OdeOptions::default();
        let y0 = axis_series(1.3, -0.2, &k, 2e-3);
        let (mut ra, mut rb) = (Vec::new(), Vec::new());
        let a = integrate(y0, 1.7, &k, &opt, Some(&mut ra)).unwrap();
        let b = integrate_body(y0, 1.7, &k, &opt, Some(&mut rb)).unwrap();
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        assert_eq!(ra, rb);
        let kd = Coeffs {
            sigma: Dual::<3>::variable(0.4, 0),
            p: Dual::variable(1.1, 1),
            e: Dual::constant(2.5),
            pz: Dual::constant(0.3),
        };
        let c = Dual::<3>::variable(1.3, 2);
        let y0 = axis_series(c, Dual::constant(-0.2), &kd, 2e-3);
        let len = Dual::constant(1.7);
        let a = integrate(y0, len, &kd, &opt, None).unwrap();
        let b = integrate_body(y0, len, &kd, &opt, None).unwrap();
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.re.to_bits(), y.re.to_bits());
            assert_eq!(x.eps.map(f64::to_bits), y.eps.map(f64::to_bits));
        }
    }

    /// The controller's fifth root against libm over the range it is used in and beyond.
    #[test]
    fn inv_fifth_root_agrees_with_pow() {
        let mut x = 1e-300;
        while x < 1e300 {
            let (a, b) = (inv_fifth_root(x), x.powf(-0.2));
            assert!((a / b - 1.0).abs() < 1e-9, "x = {x:e}: {a} vs {b}");
            x *= 1.037;
        }
        assert_eq!(inv_fifth_root(32.0), 0.5);
        assert!(inv_fifth_root(0.0).is_infinite());
    }

    /// A sphere of radius r with 2σ + P r = 0 (e = 0) solves the equations exactly.
    /// Integrating away from both axis points (as the solver does) to the equator gives the
    /// same state from both sides and the exact equator values; A = 4πr², V = 4πr³/3,
    /// E_b = 8π, J = −4πr²/3; ℋ = 0.
    #[test]
    fn sphere_is_an_exact_solution() {
        let r = 0.7;
        let sigma = 1.3;
        let k = Coeffs {
            sigma,
            p: -2.0 * sigma / r,
            e: 0.0,
            pz: 0.0,
        };
        let s0 = 1e-3;
        let half = 0.5 * PI * r;
        let opt = OdeOptions::default();
        let y0 = axis_series(1.0 / r, 0.0, &k, s0);
        let ya = integrate(y0, half - s0, &k, &opt, None).unwrap();
        let y1 = axis_series_end(1.0 / r, 2.0 * r, &k, s0);
        let yb = integrate(y1, -(half - s0), &k, &opt, None).unwrap();
        let exact = [r, r, PI / 2.0, 4.0];
        for i in 0..5 {
            assert!(
                (ya[i] - yb[i]).abs() < 1e-11,
                "component {i}: {} vs {}",
                ya[i],
                yb[i]
            );
            if i < 4 {
                assert!(
                    (ya[i] - exact[i]).abs() < 1e-11,
                    "component {i}: {} vs {}",
                    ya[i],
                    exact[i]
                );
            }
        }
        // integrals: forward half plus the backward half (accumulated with negative sign)
        let total = |c: usize| ya[c] + (2.0 * y1[c] - yb[c]);
        assert!((total(AREA) - 4.0 * PI * r * r).abs() < 1e-11);
        assert!((total(VOL) - 4.0 * PI * r.powi(3) / 3.0).abs() < 1e-11);
        // the energy integral is controlled relative to its size (rtol 1e-12 per step)
        assert!(
            (total(EB) - 8.0 * PI).abs() < 1e-10,
            "Eb {}",
            total(EB) - 8.0 * PI
        );
        assert!((total(EF) + 4.0 * PI * r * r / 3.0).abs() < 1e-11);
        assert!(hamiltonian(&ya, &k).abs() < 1e-11);
    }
}
