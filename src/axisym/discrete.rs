//! A coarse discretised profile energy, minimised with the wall as an inequality: the
//! contact-set discovery of method (i) (docs/conventions.md §2; issue: "find the contact set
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

#[cfg(test)]
use super::dual::Dual;
use super::dual::Scalar;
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

#[cfg(test)]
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

/// Value and gradient of the augmented-Lagrangian objective by a hand-written adjoint
/// (reverse sweep through the cumulative sums ρ_i = h Σ cos ψ_j, z_i = z₀ + h Σ sin ψ_j):
/// O(N) per call. Checked against the forward-mode version in the tests.
fn value_grad_adjoint(
    x: &[f64],
    a: f64,
    v: f64,
    e: f64,
    confined: bool,
    alm: &Alm,
) -> (f64, Vec<f64>) {
    let trig = Trig::new(&x[..x.len() - 2]);
    value_grad_trig(x, a, v, e, confined, alm, &trig)
}

/// sin and cos of the segment angles ψ_j and of the node midpoint angles
/// m_i = ½(ψ_{i−1} + ψ_i) (i = 1..N−1; index 0 unused): the transcendental part of
/// [`value_grad_adjoint`], shared by the perturbed points of a finite-difference Hessian,
/// which change one ψ_k and so only the entries j = k and i = k, k + 1.
#[derive(Clone)]
struct Trig {
    sn: Vec<f64>,
    cs: Vec<f64>,
    sm: Vec<f64>,
    cm: Vec<f64>,
}

impl Trig {
    fn new(psi: &[f64]) -> Trig {
        let n = psi.len();
        let mut t = Trig {
            sn: vec![0.0; n],
            cs: vec![0.0; n],
            sm: vec![0.0; n],
            cm: vec![0.0; n],
        };
        for j in 0..n {
            t.set(psi, j);
        }
        t
    }
    /// Recomputes the entries that depend on ψ_k.
    fn set(&mut self, psi: &[f64], k: usize) {
        let n = psi.len();
        let (s, c) = psi[k].sin_cos();
        self.sn[k] = s;
        self.cs[k] = c;
        for i in [k, k + 1] {
            if i >= 1 && i < n {
                let (s, c) = (0.5 * (psi[i] + psi[i - 1])).sin_cos();
                self.sm[i] = s;
                self.cm[i] = c;
            }
        }
    }
    /// Copies the entries that depend on ψ_k from `base`.
    fn restore(&mut self, base: &Trig, k: usize) {
        let n = self.sn.len();
        self.sn[k] = base.sn[k];
        self.cs[k] = base.cs[k];
        for i in [k, k + 1] {
            if i >= 1 && i < n {
                self.sm[i] = base.sm[i];
                self.cm[i] = base.cm[i];
            }
        }
    }
}

/// [`value_grad_adjoint`] with the trigonometric values of x's angles given.
fn value_grad_trig(
    x: &[f64],
    a: f64,
    v: f64,
    e: f64,
    confined: bool,
    alm: &Alm,
    trig: &Trig,
) -> (f64, Vec<f64>) {
    let n = x.len() - 2;
    let (psi, l, z0) = (&x[..n], x[n], x[n + 1]);
    let h = l / n as f64;
    let mut rho = vec![0.0; n + 1];
    let mut z = vec![z0; n + 1];
    let (sn, cs) = (&trig.sn, &trig.cs);
    for j in 0..n {
        rho[j + 1] = rho[j] + h * cs[j];
        z[j + 1] = z[j] + h * sn[j];
    }
    if rho[1..n].iter().any(|&r| r <= 0.0) || l <= 0.0 {
        return (f64::NAN, vec![0.0; n + 2]);
    }
    let (mut area, mut vol, mut ef, mut eb) = (0.0, 0.0, 0.0, 0.0);
    for j in 0..n {
        let (r0, r1) = (rho[j], rho[j + 1]);
        area += PI * h * (r0 + r1);
        vol += PI / 3.0 * h * sn[j] * (r0 * r0 + r0 * r1 + r1 * r1);
        ef += -0.5 * PI * e * h * (r0 + r1) * sn[j] * sn[j];
    }
    for i in 1..n {
        let km = (psi[i] - psi[i - 1]) / h;
        let kp = trig.sm[i] / rho[i];
        eb += PI * h * rho[i] * (km + kp).powi(2);
    }
    let c = [rho[n], area / (4.0 * PI) - a, vol / (4.0 * PI / 3.0) - v];
    let mut phi = eb + ef;
    for k in 0..3 {
        phi += alm.lam[k] * c[k] + 0.5 * alm.mu * c[k] * c[k];
    }
    // explicit partials
    let w_a = (alm.lam[1] + alm.mu * c[1]) / (4.0 * PI);
    let w_v = (alm.lam[2] + alm.mu * c[2]) / (4.0 * PI / 3.0);
    let mut d_rho = vec![0.0; n + 1];
    let mut d_z = vec![0.0; n + 1];
    let mut d_psi = vec![0.0; n];
    let mut d_h = 0.0;
    for j in 0..n {
        let (r0, r1) = (rho[j], rho[j + 1]);
        // area
        d_rho[j] += w_a * PI * h;
        d_rho[j + 1] += w_a * PI * h;
        // volume
        let q = PI / 3.0 * h;
        d_rho[j] += w_v * q * sn[j] * (2.0 * r0 + r1);
        d_rho[j + 1] += w_v * q * sn[j] * (r0 + 2.0 * r1);
        d_psi[j] += w_v * q * cs[j] * (r0 * r0 + r0 * r1 + r1 * r1);
        // flexo
        let f = -0.5 * PI * e * h;
        d_rho[j] += f * sn[j] * sn[j];
        d_rho[j + 1] += f * sn[j] * sn[j];
        d_psi[j] += f * (r0 + r1) * 2.0 * sn[j] * cs[j];
    }
    d_h += (w_a * area + w_v * vol + ef) / h;
    for i in 1..n {
        let km = (psi[i] - psi[i - 1]) / h;
        let (sm, cm) = (trig.sm[i], trig.cm[i]);
        let kp = sm / rho[i];
        let w = km + kp;
        let g = 2.0 * PI * h * rho[i] * w;
        d_psi[i] += g * (1.0 / h + 0.5 * cm / rho[i]);
        d_psi[i - 1] += g * (-1.0 / h + 0.5 * cm / rho[i]);
        d_rho[i] += PI * h * w * w - 2.0 * PI * h * w * kp;
        d_h += PI * rho[i] * w * w - 2.0 * PI * rho[i] * w * km;
    }
    d_rho[n] += alm.lam[0] + alm.mu * c[0];
    if confined {
        for i in 0..=n {
            let g = rho[i] * rho[i] + z[i] * z[i] - 1.0;
            let s = alm.mu * g + alm.lam_w[i];
            if s > 0.0 {
                phi += (s * s - alm.lam_w[i] * alm.lam_w[i]) / (2.0 * alm.mu);
                d_rho[i] += s * 2.0 * rho[i];
                d_z[i] += s * 2.0 * z[i];
            } else {
                phi += -alm.lam_w[i] * alm.lam_w[i] / (2.0 * alm.mu);
            }
        }
    }
    // reverse sweep: suffix sums of the node partials
    let mut grad = vec![0.0; n + 2];
    let (mut rs, mut zs) = (0.0, 0.0);
    for j in (0..n).rev() {
        rs += d_rho[j + 1];
        zs += d_z[j + 1];
        grad[j] = d_psi[j] - h * sn[j] * rs + h * cs[j] * zs;
        d_h += cs[j] * rs + sn[j] * zs;
    }
    grad[n] = d_h / n as f64;
    grad[n + 1] = d_z.iter().sum();
    (phi, grad)
}

/// Unpacks x = (ψ_0..ψ_{N−1}, L, z₀).
#[cfg(test)]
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

#[cfg(test)]
fn value(x: &[f64], n: usize, a: f64, v: f64, e: f64, confined: bool, alm: &Alm) -> f64 {
    let t = terms(&x[..n], x[n], x[n + 1], e, confined);
    objective(&t, a, v, alm)
}

/// Minimises the discrete energy from the starting profile `init` at reduced area `a`,
/// volume `v`, field `e`.
pub fn minimize(init: &DiscreteProfile, a: f64, v: f64, e: f64, confined: bool) -> DiscreteProfile {
    let n = init.psi.len();
    let mut x: Vec<f64> = init.psi.clone();
    x.push(init.length);
    x.push(init.z0);
    let mut alm = Alm {
        lam: [0.0; 3],
        lam_w: vec![0.0; if confined { n + 1 } else { 0 }],
        mu: 1e4,
    };
    let mut prev_viol = f64::INFINITY;
    let mut converged = false;
    let mut viol = f64::INFINITY;
    for _outer in 0..40 {
        newton_inner(&mut x, a, v, e, confined, &alm);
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

/// Inner minimisation of the augmented Lagrangian by Newton's method with the Hessian from
/// central differences of the adjoint gradient, made positive definite by a shift
/// (H + τI), and a backtracking line search with the step capped as a trust region.
fn newton_inner(x: &mut Vec<f64>, a: f64, v: f64, e: f64, confined: bool, alm: &Alm) {
    use nalgebra::{DMatrix, DVector};
    let m = x.len();
    let n = m - 2;
    let (mut f, mut g) = value_grad_adjoint(x, a, v, e, confined, alm);
    let mut stall = 0;
    for _ in 0..200 {
        let gn = g.iter().fold(0.0f64, |acc, y| acc.max(y.abs()));
        if !f.is_finite() || gn < 1e-9 {
            break;
        }
        let mut hm = DMatrix::<f64>::zeros(m, m);
        let base = Trig::new(&x[..n]);
        let mut tp = base.clone();
        for k in 0..m {
            let hk = 1e-6 * x[k].abs().max(1.0);
            let mut xp = x.clone();
            xp[k] += hk;
            let mut xm = x.clone();
            xm[k] -= hk;
            // the angle perturbed (k < n) changes three trigonometric entries at most
            if k < n {
                tp.set(&xp[..n], k);
            }
            let (_, gp) = value_grad_trig(&xp, a, v, e, confined, alm, &tp);
            if k < n {
                tp.set(&xm[..n], k);
            }
            let (_, gm) = value_grad_trig(&xm, a, v, e, confined, alm, &tp);
            if k < n {
                tp.restore(&base, k);
            }
            for i in 0..m {
                hm[(i, k)] = (gp[i] - gm[i]) / (2.0 * hk);
            }
        }
        let hs = (&hm + hm.transpose()) * 0.5;
        let gv = DVector::from_vec(g.clone());
        let mut tau = 0.0;
        let dx = loop {
            let mut a2 = hs.clone();
            for i in 0..m {
                a2[(i, i)] += tau;
            }
            if let Some(ch) = a2.cholesky() {
                break ch.solve(&(-&gv));
            }
            tau = if tau == 0.0 {
                1e-6 * hs.diagonal().amax().max(1.0)
            } else {
                tau * 10.0
            };
            if tau > 1e20 {
                return;
            }
        };
        let mut step = 1.0f64;
        let dmax = dx.rows(0, n).amax();
        if dmax > 0.2 {
            step = 0.2 / dmax;
        }
        for k in n..m {
            if dx[k].abs() * step > 0.05 * x[n] {
                step = 0.05 * x[n] / dx[k].abs();
            }
        }
        let slope = gv.dot(&dx);
        let mut accepted = false;
        for _ in 0..40 {
            let xn: Vec<f64> = (0..m).map(|i| x[i] + step * dx[i]).collect();
            let (fnew, gnew) = value_grad_adjoint(&xn, a, v, e, confined, alm);
            if fnew.is_finite() && fnew <= f + 1e-4 * step * slope {
                // a decrease at the round-off level of f: the gradient cannot be reduced
                // further (it stalls at ~1e-7..1e-9 near a contact set); stop after a few
                stall = if f - fnew <= 1e-13 * f.abs().max(1.0) {
                    stall + 1
                } else {
                    0
                };
                *x = xn;
                f = fnew;
                g = gnew;
                accepted = true;
                break;
            }
            step *= 0.5;
        }
        if !accepted || stall >= 3 {
            break;
        }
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

    /// A point x = (ψ, L, z₀ + dz) from a polyline with `n` segments, and multipliers with
    /// the wall active at every node (so that every term of the objective is exercised).
    fn test_point(pts: &[[f64; 2]], n: usize, dz: f64) -> (Vec<f64>, Alm) {
        let p = from_polyline(pts, n);
        let mut x = p.psi.clone();
        x.push(p.length);
        x.push(p.z0 + dz);
        let alm = Alm {
            lam: [0.3, -1.0, 2.0],
            lam_w: vec![0.5; n + 1],
            mu: 10.0,
        };
        (x, alm)
    }

    /// The adjoint gradient equals the forward-mode one.
    #[test]
    fn adjoint_gradient_matches_forward_mode() {
        const M: usize = 26;
        let (x, alm) = test_point(&shapes::stomatocyte(0.95, 0.4), M - 2, 0.01);
        let (f1, g1) = value_grad::<M>(&x, 1.2, 0.8, 3.0, true, &alm);
        let (f2, g2) = value_grad_adjoint(&x, 1.2, 0.8, 3.0, true, &alm);
        assert!((f1 - f2).abs() < 1e-12 * f1.abs().max(1.0));
        for i in 0..M {
            assert!(
                (g1[i] - g2[i]).abs() < 1e-10 * (1.0 + g1[i].abs()),
                "{i}: {} vs {}",
                g1[i],
                g2[i]
            );
        }
    }

    /// Gradient of the discrete objective matches central differences.
    #[test]
    fn discrete_gradient() {
        const M: usize = 18;
        let (x, alm) = test_point(&shapes::ellipsoid(0.8, 1.1), M - 2, 0.3);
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
