//! A coarse discretised profile energy, minimised with the wall as an inequality: the
//! contact-set discovery of method (i) (DESIGN.md §2; issue: "find the contact set
//! yourself"). Its minimiser gives the contact topology and a starting point that shooting
//! then polishes on that topology.
//!
//! Discretisation: `N` segments of equal length h = L/N with tangent angles ψ_j; nodes
//! ρ_i = h Σ_{j≤i} cos ψ_j, z_i = z₀ + h Σ_{j≤i} sin ψ_j (ρ_0 = 0: the south axis point).
//! Bending π Σ_i h ρ_i (κ_m + κ_p)² at interior nodes, κ_m = (ψ_{i+1} − ψ_i)/h,
//! κ_p = sin(½(ψ_i + ψ_{i+1}))/ρ_i; flexo −πe Σ_j h ρ̄_j sin²ψ_j; frustum area and volume.
//! Constraints: closure ρ_N = 0, area, volume (equalities), and ρ_i² + z_i² ≤ 1 (confined).
//! Solved by an augmented Lagrangian (Rockafellar's form for the inequalities) with dense
//! BFGS inner iterations on exact gradients (forward-mode duals).

use super::dual::{Dual, Scalar};
use std::f64::consts::PI;

/// Default number of segments.
pub const N_COARSE: usize = 64;

/// A discrete profile.
#[derive(Clone, Debug)]
pub struct DiscreteProfile {
    /// Segment angles ψ_j (j = 0..N−1).
    pub psi: Vec<f64>,
    /// Total arc length.
    pub length: f64,
    /// Height of the south axis point.
    pub z0: f64,
    /// Tension estimate from the area multiplier.
    pub sigma: f64,
    /// Pressure estimate from the volume multiplier.
    pub pressure: f64,
    /// Wall multipliers per node (≥ 0; > 0 means in contact).
    pub wall: Vec<f64>,
    /// Energy E/κ of the discrete profile.
    pub energy: f64,
    /// Largest constraint violation at the end.
    pub violation: f64,
    /// Whether the augmented Lagrangian converged.
    pub converged: bool,
}

impl DiscreteProfile {
    /// Node positions (ρ_i, z_i), i = 0..N.
    pub fn nodes(&self) -> Vec<[f64; 2]> {
        let n = self.psi.len();
        let h = self.length / n as f64;
        let mut out = Vec::with_capacity(n + 1);
        let (mut r, mut z) = (0.0, self.z0);
        out.push([r, z]);
        for p in &self.psi {
            r += h * p.cos();
            z += h * p.sin();
            out.push([r, z]);
        }
        out
    }
}

struct Terms<T> {
    energy: T,
    area: T,
    volume: T,
    rho_end: T,
    wall: Vec<T>,
}

fn terms<T: Scalar>(psi: &[T], l: T, z0: T, e: f64, confined: bool) -> Terms<T> {
    let n = psi.len();
    let h = l / n as f64;
    let mut rho = Vec::with_capacity(n + 1);
    let mut z = Vec::with_capacity(n + 1);
    rho.push(T::cst(0.0));
    z.push(z0);
    let mut sn = Vec::with_capacity(n);
    for j in 0..n {
        let (s, c) = (psi[j].sin(), psi[j].cos());
        sn.push(s);
        rho.push(rho[j] + h * c);
        z.push(z[j] + h * s);
    }
    let mut area = T::cst(0.0);
    let mut vol = T::cst(0.0);
    let mut ef = T::cst(0.0);
    for j in 0..n {
        let (r0, r1) = (rho[j], rho[j + 1]);
        area += (r0 + r1) * h * PI;
        vol += h * sn[j] * (r0 * r0 + r0 * r1 + r1 * r1) * (PI / 3.0);
        ef += -((r0 + r1) * h * sn[j] * sn[j] * (0.5 * PI * e));
    }
    let mut eb = T::cst(0.0);
    if rho[1..n].iter().any(|r| r.re() <= 0.0) || l.re() <= 0.0 {
        // the profile crossed the axis: outside the admissible set (line searches reject it)
        eb = T::cst(f64::NAN);
    }
    for i in 1..n {
        let km = (psi[i] - psi[i - 1]) / h;
        let kp = ((psi[i] + psi[i - 1]) * 0.5).sin() / rho[i];
        eb += h * rho[i] * (km + kp).sq() * PI;
    }
    let wall = if confined {
        (0..=n)
            .map(|i| rho[i] * rho[i] + z[i] * z[i] - 1.0)
            .collect()
    } else {
        Vec::new()
    };
    Terms {
        energy: eb + ef,
        area,
        volume: vol,
        rho_end: rho[n],
        wall,
    }
}

/// Augmented-Lagrangian state.
struct Alm {
    lam: [f64; 3], // closure, area, volume
    lam_w: Vec<f64>,
    mu: f64,
}

fn objective<T: Scalar>(t: &Terms<T>, a: f64, v: f64, alm: &Alm) -> T {
    let c = [
        t.rho_end,
        t.area / (4.0 * PI) - a,
        t.volume / (4.0 * PI / 3.0) - v,
    ];
    let mut phi = t.energy;
    for k in 0..3 {
        phi += c[k] * alm.lam[k] + c[k] * c[k] * (0.5 * alm.mu);
    }
    for (i, g) in t.wall.iter().enumerate() {
        let s = *g * alm.mu + alm.lam_w[i];
        if s.re() > 0.0 {
            phi += (s * s - alm.lam_w[i] * alm.lam_w[i]) / (2.0 * alm.mu);
        } else {
            phi += T::cst(-alm.lam_w[i] * alm.lam_w[i] / (2.0 * alm.mu));
        }
    }
    phi
}

/// Unpacks x = (ψ_0..ψ_{N−1}, L, z₀).
fn value_grad<const M: usize>(
    x: &[f64],
    a: f64,
    v: f64,
    e: f64,
    confined: bool,
    alm: &Alm,
) -> (f64, Vec<f64>) {
    let n = M - 2;
    let xd: Vec<Dual<M>> = x
        .iter()
        .enumerate()
        .map(|(i, &xi)| Dual::variable(xi, i))
        .collect();
    let t = terms(&xd[..n], xd[n], xd[n + 1], e, confined);
    let phi = objective(&t, a, v, alm);
    (phi.re, phi.eps.to_vec())
}

fn value(x: &[f64], n: usize, a: f64, v: f64, e: f64, confined: bool, alm: &Alm) -> f64 {
    let t = terms(&x[..n], x[n], x[n + 1], e, confined);
    objective(&t, a, v, alm)
}

/// Minimises the discrete energy from the starting profile `init` (its ψ must have
/// `M − 2` entries) at reduced area `a`, volume `v`, field `e`.
pub fn minimize<const M: usize>(
    init: &DiscreteProfile,
    a: f64,
    v: f64,
    e: f64,
    confined: bool,
) -> DiscreteProfile {
    let n = M - 2;
    assert_eq!(init.psi.len(), n);
    let mut x: Vec<f64> = init.psi.clone();
    x.push(init.length);
    x.push(init.z0);
    let mut alm = Alm {
        lam: [0.0; 3],
        lam_w: vec![0.0; if confined { n + 1 } else { 0 }],
        mu: 1e4,
    };
    let mut hinv = vec![0.0; M * M];
    let reset = |h: &mut Vec<f64>, scale: f64| {
        h.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..M {
            h[i * M + i] = scale;
        }
    };
    reset(&mut hinv, 1e-3);
    let mut prev_viol = f64::INFINITY;
    let mut converged = false;
    let mut viol = f64::INFINITY;
    for _outer in 0..40 {
        let (mut f, mut g) = value_grad::<M>(&x, a, v, e, confined, &alm);
        for _it in 0..3000 {
            let gn = g.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if gn < 1e-7 {
                break;
            }
            // d = −H g
            let mut d = vec![0.0; M];
            for i in 0..M {
                let mut s = 0.0;
                for j in 0..M {
                    s += hinv[i * M + j] * g[j];
                }
                d[i] = -s;
            }
            let mut slope: f64 = d.iter().zip(&g).map(|(a, b)| a * b).sum();
            if slope >= 0.0 {
                reset(&mut hinv, 1e-3);
                for i in 0..M {
                    d[i] = -1e-3 * g[i];
                }
                slope = d.iter().zip(&g).map(|(a, b)| a * b).sum();
            }
            // keep the length positive
            // trust-region-like cap: angles move ≤ 0.05 rad, L and z₀ ≤ 2 % of L per step
            let mut step = 1.0f64;
            let dmax = d[..n].iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if dmax > 0.05 {
                step = step.min(0.05 / dmax);
            }
            for &di in &d[n..] {
                if di.abs() * step > 0.02 * x[n] {
                    step = 0.02 * x[n] / di.abs();
                }
            }
            let mut ok = false;
            let mut xn = x.clone();
            let mut fnew = f;
            for _ in 0..40 {
                for i in 0..M {
                    xn[i] = x[i] + step * d[i];
                }
                fnew = value(&xn, n, a, v, e, confined, &alm);
                if fnew.is_finite() && fnew <= f + 1e-4 * step * slope {
                    ok = true;
                    break;
                }
                step *= 0.5;
            }
            if !ok {
                reset(&mut hinv, 1e-3);
                break;
            }
            let (_, gnew) = value_grad::<M>(&xn, a, v, e, confined, &alm);
            let s: Vec<f64> = (0..M).map(|i| xn[i] - x[i]).collect();
            let y: Vec<f64> = (0..M).map(|i| gnew[i] - g[i]).collect();
            let sy: f64 = s.iter().zip(&y).map(|(a, b)| a * b).sum();
            if sy > 1e-12 {
                // BFGS inverse update: H ← (I − ρ s yᵀ) H (I − ρ y sᵀ) + ρ s sᵀ
                let rho = 1.0 / sy;
                let mut hy = vec![0.0; M];
                for i in 0..M {
                    let mut acc = 0.0;
                    for j in 0..M {
                        acc += hinv[i * M + j] * y[j];
                    }
                    hy[i] = acc;
                }
                let yhy: f64 = y.iter().zip(&hy).map(|(a, b)| a * b).sum();
                for i in 0..M {
                    for j in 0..M {
                        hinv[i * M + j] += -rho * (hy[i] * s[j] + s[i] * hy[j])
                            + (rho * rho * yhy + rho) * s[i] * s[j];
                    }
                }
            }
            x = xn;
            f = fnew;
            g = gnew;
        }
        let t = terms(&x[..n], x[n], x[n + 1], e, confined);
        let c = [
            t.rho_end,
            t.area / (4.0 * PI) - a,
            t.volume / (4.0 * PI / 3.0) - v,
        ];
        viol = c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (i, gw) in t.wall.iter().enumerate() {
            viol = viol.max(
                gw.max(-alm.lam_w[i] / alm.mu)
                    .max(0.0)
                    .min(gw.abs().max(0.0)),
            );
        }
        for k in 0..3 {
            alm.lam[k] += alm.mu * c[k];
        }
        for (i, gw) in t.wall.iter().enumerate() {
            alm.lam_w[i] = (alm.lam_w[i] + alm.mu * gw).max(0.0);
        }
        if viol < 1e-8 {
            converged = true;
            break;
        }
        if viol > 0.25 * prev_viol && alm.mu < 1e8 {
            alm.mu *= 10.0;
            reset(&mut hinv, 1e-3 / alm.mu.sqrt());
        }
        prev_viol = viol;
    }
    let t = terms(&x[..n], x[n], x[n + 1], e, confined);
    DiscreteProfile {
        psi: x[..n].to_vec(),
        length: x[n],
        z0: x[n + 1],
        sigma: alm.lam[1] / (4.0 * PI),
        pressure: alm.lam[2] / (4.0 * PI / 3.0),
        wall: alm.lam_w.clone(),
        energy: t.energy,
        violation: viol,
        converged,
    }
}

/// Resamples a polyline of (ρ, z) points (from the south axis to the end on the axis) into
/// `n` segments of equal length.
pub fn from_polyline(pts: &[[f64; 2]], n: usize) -> DiscreteProfile {
    let mut cum = vec![0.0];
    for w in pts.windows(2) {
        let d = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
        cum.push(cum.last().unwrap() + d);
    }
    let total = *cum.last().unwrap();
    let at = |s: f64| -> [f64; 2] {
        let k = match cum.iter().position(|&c| c >= s) {
            Some(0) => 1,
            Some(k) => k,
            None => cum.len() - 1,
        };
        let (s0, s1) = (cum[k - 1], cum[k]);
        let w = if s1 > s0 { (s - s0) / (s1 - s0) } else { 0.0 };
        [
            pts[k - 1][0] + w * (pts[k][0] - pts[k - 1][0]),
            pts[k - 1][1] + w * (pts[k][1] - pts[k - 1][1]),
        ]
    };
    let mut psi = Vec::with_capacity(n);
    let mut prev = 0.0f64;
    for j in 0..n {
        let p0 = at(total * j as f64 / n as f64);
        let p1 = at(total * (j + 1) as f64 / n as f64);
        let mut a = (p1[1] - p0[1]).atan2(p1[0] - p0[0]);
        while a - prev > PI {
            a -= 2.0 * PI;
        }
        while a - prev < -PI {
            a += 2.0 * PI;
        }
        psi.push(a);
        prev = a;
    }
    DiscreteProfile {
        psi,
        length: total,
        z0: pts[0][1],
        sigma: 0.0,
        pressure: 0.0,
        wall: vec![],
        energy: f64::NAN,
        violation: f64::INFINITY,
        converged: false,
    }
}

/// Starting polylines for the shape families.
pub mod shapes {
    use std::f64::consts::PI;

    /// Ellipse profile with semi-axes `rx` (equatorial) and `rz` (polar), centred at z = 0.
    pub fn ellipsoid(rx: f64, rz: f64) -> Vec<[f64; 2]> {
        (0..=200)
            .map(|i| {
                let t = PI * i as f64 / 200.0;
                [rx * t.sin(), -rz * t.cos()]
            })
            .collect()
    }

    /// Stomatocyte: an outer sphere of radius `r_out` with an invagination at the top, an
    /// inner sphere of radius `r_in` hanging from a neck.
    pub fn stomatocyte(r_out: f64, r_in: f64) -> Vec<[f64; 2]> {
        let mut pts = Vec::new();
        let neck = 0.45 * r_in;
        let beta = ((neck + 0.06 * r_out) / r_out).min(0.99).asin();
        for i in 0..=150 {
            let t = (PI - beta) * i as f64 / 150.0;
            pts.push([r_out * t.sin(), -r_out * t.cos()]);
        }
        let phi_n = (neck / r_in).min(0.99).asin();
        let zc = r_out * beta.cos() - 0.06 * r_out - r_in * phi_n.cos();
        for i in 0..=100 {
            let phi = phi_n + (PI - phi_n) * i as f64 / 100.0;
            pts.push([r_in * phi.sin(), zc + r_in * phi.cos()]);
        }
        pts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The discrete energy of a round sphere is 8π to O(h²).
    #[test]
    fn discrete_sphere_energy() {
        let p = from_polyline(&shapes::ellipsoid(1.0, 1.0), 64);
        let t = terms(&p.psi, p.length, p.z0, 0.0, false);
        assert!(
            (t.energy - 8.0 * PI).abs() / (8.0 * PI) < 2e-3,
            "{}",
            t.energy
        );
        assert!((t.area - 4.0 * PI).abs() < 1e-2);
        assert!((t.volume - 4.0 * PI / 3.0).abs() < 1e-2);
    }

    /// Gradient of the discrete objective matches central differences.
    #[test]
    fn discrete_gradient() {
        const M: usize = 18;
        let p = from_polyline(&shapes::ellipsoid(0.8, 1.1), M - 2);
        let mut x = p.psi.clone();
        x.push(p.length);
        x.push(p.z0 + 0.3);
        let alm = Alm {
            lam: [0.3, -1.0, 2.0],
            lam_w: vec![0.5; M - 1],
            mu: 10.0,
        };
        let (_, g) = value_grad::<M>(&x, 1.0, 0.8, 2.0, true, &alm);
        for i in 0..M {
            let h = 1e-6;
            let mut xp = x.clone();
            xp[i] += h;
            let mut xm = x.clone();
            xm[i] -= h;
            let fd = (value(&xp, M - 2, 1.0, 0.8, 2.0, true, &alm)
                - value(&xm, M - 2, 1.0, 0.8, 2.0, true, &alm))
                / (2.0 * h);
            assert!(
                (fd - g[i]).abs() < 1e-5 * (1.0 + g[i].abs()),
                "{i}: {fd} vs {}",
                g[i]
            );
        }
    }
}
