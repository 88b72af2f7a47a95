//! A coarse discretised profile energy, minimised with the wall as an inequality: the
//! contact-set discovery of method (i) (docs/conventions.md §2; issue: "find the contact set
//! yourself"). Its minimiser gives the contact topology and a starting point that shooting
//! then polishes on that topology.
//!
//! Discretisation: `N` segments of equal length h = L/N with tangent angles ψ_j; nodes
//! ρ_i = h Σ_{j≤i} cos ψ_j, z_i = z₀ + h Σ_{j≤i} sin ψ_j (ρ_0 = 0: the south axis point).
//! Bending π Σ_i h ρ_i (κ_m + κ_p)² at interior nodes, κ_m = (ψ_{i+1} − ψ_i)/h,
//! κ_p = sin(½(ψ_i + ψ_{i+1}))/ρ_i; flexo −πe Σ_j h ρ̄_j sin²ψ_j; frustum area and volume.
//! Constraints: closure ρ_N = 0, area, volume (equalities), ρ_i² + z_i² ≤ 1 (confined), and
//! the self-contact gap d (docs/conventions.md §7, [`super::gap`]): every node keeps the
//! distance d from every segment farther than c·d of arc along the profile,
//! dist(P_i, [P_j, P_{j+1}]) ≥ d, and every interior node keeps ρ_i ≥ d/2 (the gap 2ρ_i to
//! its mirror image across the axis: a neck closes to width d at most).
//! Solved by an augmented Lagrangian (Rockafellar's form for the inequalities) with Newton
//! inner iterations on exact gradients (a hand-written adjoint; the Hessian from central
//! differences of it).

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
    /// The gap d the profile was minimised with (None: without the self-contact
    /// inequalities).
    pub gap: Option<f64>,
    /// The active self-contact constraints at the end: node–segment pairs and axis (neck)
    /// bounds with their multipliers (> 0).
    pub self_pairs: Vec<SelfPair>,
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

/// One active self-contact constraint of the discrete profile: node `node` against segment
/// `segment` ([P_j, P_{j+1}], at the weight `t` of P_{j+1} of its closest point), or with
/// `segment` None against its own mirror image across the axis (ρ_i ≥ d/2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelfPair {
    /// The node pressed.
    pub node: usize,
    /// The segment it is pressed against (None: the axis bound).
    pub segment: Option<usize>,
    /// Weight of the segment's second node in the closest point.
    pub t: f64,
    /// Distance (to the segment, or 2ρ_i across the axis).
    pub distance: f64,
    /// Multiplier λ ≥ 0: the ring force pushing the node away (κ/R, the whole circle; the
    /// segment's nodes get −(1 − t)λ and −tλ along the same normal).
    pub force: f64,
    /// Unit normal n from the segment's closest point to the node (ρ, z); (1, 0) for the
    /// axis bound.
    pub normal: [f64; 2],
}

/// A self-contact zone of a discrete profile: the active pairs grouped by where they are.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SelfZone {
    /// Arc-length range [s0, s1] of the first sheet (the one nearer the south axis point).
    pub s: [f64; 2],
    /// Arc-length range of the second sheet (for a neck, the same range).
    pub partner_s: [f64; 2],
    /// Whether the zone is a neck (the sheet against its mirror image across the axis).
    pub across_axis: bool,
    /// Number of active constraints in the zone.
    pub pairs: usize,
    /// Smallest and largest distance of its active pairs.
    pub gap: [f64; 2],
    /// Smallest and largest contact pressure λ/(2πρ_i h) of its pairs (κ/R³, ≥ 0).
    pub pressure: [f64; 2],
    /// Total ring force Σλ (κ/R).
    pub force: f64,
    /// z-component of the sum of the contact forces on all nodes of the zone's pairs
    /// (each pair's forces are equal and opposite: ≈ 0).
    pub force_total_z: f64,
}

impl DiscreteProfile {
    /// The self-contact zones: the active pairs ([`SelfPair`]) grouped by arc length (pairs
    /// within 2.5 segments of each other on both sheets form one zone).
    pub fn self_zones(&self) -> Vec<SelfZone> {
        let n = self.psi.len();
        let h = self.length / n as f64;
        let nodes = self.nodes();
        // (u, w): the pair's arc lengths, u ≤ w
        let mut items: Vec<(f64, f64, &SelfPair)> = self
            .self_pairs
            .iter()
            .map(|q| {
                let si = q.node as f64 * h;
                let sj = q.segment.map_or(si, |j| (j as f64 + q.t) * h);
                (si.min(sj), si.max(sj), q)
            })
            .collect();
        items.sort_by(|a, b| {
            (a.2.segment.is_none(), a.0)
                .partial_cmp(&(b.2.segment.is_none(), b.0))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        let mut zones: Vec<SelfZone> = Vec::new();
        let mut last: Option<(f64, f64, bool)> = None;
        for (u, w, q) in items {
            let axis = q.segment.is_none();
            let rho = nodes[q.node][0].max(1e-12);
            let pressure = q.force / (2.0 * PI * rho * h);
            // node +λn, segment nodes −(1 − t)λn and −tλn: z-components summed
            let fz = match q.segment {
                Some(_) => {
                    q.force * q.normal[1]
                        - q.force * (1.0 - q.t) * q.normal[1]
                        - q.force * q.t * q.normal[1]
                }
                None => 0.0,
            };
            let join = last.is_some_and(|(lu, lw, la)| {
                la == axis && u - lu <= 2.5 * h && (w - lw).abs() <= 2.5 * h
            });
            if join {
                let z = zones.last_mut().unwrap();
                z.s = [z.s[0].min(u), z.s[1].max(u)];
                z.partner_s = [z.partner_s[0].min(w), z.partner_s[1].max(w)];
                z.pairs += 1;
                z.gap = [z.gap[0].min(q.distance), z.gap[1].max(q.distance)];
                z.pressure = [z.pressure[0].min(pressure), z.pressure[1].max(pressure)];
                z.force += q.force;
                z.force_total_z += fz;
            } else {
                zones.push(SelfZone {
                    s: [u, u],
                    partner_s: [w, w],
                    across_axis: axis,
                    pairs: 1,
                    gap: [q.distance, q.distance],
                    pressure: [pressure, pressure],
                    force: q.force,
                    force_total_z: fz,
                });
            }
            last = Some((u, w, axis));
        }
        zones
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
    /// The self-contact inequalities (None: without them).
    gap: Option<GapAlm>,
}

/// Multipliers of the self-contact inequalities g = d − dist ≤ 0: per node–segment pair
/// (node i, segment j at `lam_s[i·N + j]`) and per node for the axis bound g = d/2 − ρ_i.
struct GapAlm {
    d: f64,
    lam_s: Vec<f64>,
    lam_a: Vec<f64>,
}

impl GapAlm {
    fn new(d: f64, n: usize) -> GapAlm {
        GapAlm {
            d,
            lam_s: vec![0.0; (n + 1) * n],
            lam_a: vec![0.0; n + 1],
        }
    }
}

/// The node–segment pairs (node i, segment j) whose self-contact term can be active at the
/// nodes (ρ, z): j not within c·d of arc of node i (nor one of its own segments), and
/// node i within d + λ_max/μ + h/2 of an end of segment j (a closest point lies within h/2
/// of an end, and a pair is active while dist < d + λ/μ). Sorted, without repeats.
fn gap_candidates(rho: &[f64], z: &[f64], h: f64, alm: &Alm) -> Vec<(usize, usize)> {
    let Some(g) = &alm.gap else {
        return Vec::new();
    };
    let n = rho.len() - 1;
    let lmax = g.lam_s.iter().fold(0.0f64, |m, &x| m.max(x));
    let r = g.d + lmax / alm.mu + 0.5 * h + 1e-9;
    let r2 = r * r;
    let exclude = super::gap::DISTINCT_ARCLENGTHS * g.d;
    let mut out = Vec::new();
    for i in 0..=n {
        for k in 0..=n {
            if k == i {
                continue;
            }
            let (dr, dz) = (rho[i] - rho[k], z[i] - z[k]);
            if dr * dr + dz * dz >= r2 {
                continue;
            }
            for j in [k.wrapping_sub(1), k] {
                if j >= n || j + 1 == i || j == i {
                    continue;
                }
                // arc from node i to the nearer end of segment j
                let arc = h * (if j > i { j - i } else { i - j - 1 }) as f64;
                if arc > exclude {
                    out.push((i, j));
                }
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// The self-contact terms of the objective at the nodes (ρ, z) for the candidate pairs
/// `pairs` ([`gap_candidates`]): Rockafellar's max(0, μg + λ)²/(2μ) for g = d − dist(P_i,
/// segment j), with ∂dist/∂P_i = n, ∂dist/∂P_j = −(1 − t)n, ∂dist/∂P_{j+1} = −tn (n the unit
/// vector from the closest point to P_i: the distance to a segment is C¹ off it), and for
/// g = d/2 − ρ_i at the interior nodes; added to φ and to the node partials.
fn gap_terms(
    rho: &[f64],
    z: &[f64],
    alm: &Alm,
    pairs: &[(usize, usize)],
    phi: &mut f64,
    d_rho: &mut [f64],
    d_z: &mut [f64],
) {
    let Some(g) = &alm.gap else {
        return;
    };
    let n = rho.len() - 1;
    let mu = alm.mu;
    for &(i, j) in pairs {
        let p = [rho[i], z[i]];
        let (q, t) = super::gap::closest_on_segment(p, [rho[j], z[j]], [rho[j + 1], z[j + 1]]);
        let (dx, dz) = (p[0] - q[0], p[1] - q[1]);
        let dist = dx.hypot(dz);
        let s = mu * (g.d - dist) + g.lam_s[i * n + j];
        if s > 0.0 && dist > 0.0 {
            *phi += s * s / (2.0 * mu);
            let (nx, nz) = (dx / dist, dz / dist);
            d_rho[i] -= s * nx;
            d_z[i] -= s * nz;
            d_rho[j] += s * (1.0 - t) * nx;
            d_z[j] += s * (1.0 - t) * nz;
            d_rho[j + 1] += s * t * nx;
            d_z[j + 1] += s * t * nz;
        }
    }
    for i in 1..n {
        let s = mu * (0.5 * g.d - rho[i]) + g.lam_a[i];
        if s > 0.0 {
            *phi += s * s / (2.0 * mu);
            d_rho[i] -= s;
        }
    }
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
    value_grad_trig(x, a, v, e, confined, alm, &trig, None)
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

/// [`value_grad_adjoint`] with the trigonometric values of x's angles given, and the
/// self-contact candidate pairs (None: found at x by [`gap_candidates`]).
#[allow(clippy::too_many_arguments)]
fn value_grad_trig(
    x: &[f64],
    a: f64,
    v: f64,
    e: f64,
    confined: bool,
    alm: &Alm,
    trig: &Trig,
    pairs: Option<&[(usize, usize)]>,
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
    if alm.gap.is_some() {
        let found;
        let pairs = match pairs {
            Some(p) => p,
            None => {
                found = gap_candidates(&rho, &z, h, alm);
                &found
            }
        };
        gap_terms(&rho, &z, alm, pairs, &mut phi, &mut d_rho, &mut d_z);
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

/// The nodes (ρ_i, z_i) of x = (ψ_0..ψ_{N−1}, L, z₀) and the segment length h.
fn nodes_of(x: &[f64]) -> (Vec<f64>, Vec<f64>, f64) {
    let n = x.len() - 2;
    let h = x[n] / n as f64;
    let mut rho = vec![0.0; n + 1];
    let mut z = vec![x[n + 1]; n + 1];
    for j in 0..n {
        let (s, c) = x[j].sin_cos();
        rho[j + 1] = rho[j] + h * c;
        z[j + 1] = z[j] + h * s;
    }
    (rho, z, h)
}

/// Whether the polyline of x = (ψ, L, z₀) crosses itself (two non-adjacent segments
/// properly intersect).
fn crosses(x: &[f64]) -> bool {
    let (rho, z, _) = nodes_of(x);
    let n = rho.len() - 1;
    let o = |a: usize, b: usize, c: usize| {
        (rho[b] - rho[a]) * (z[c] - z[a]) - (z[b] - z[a]) * (rho[c] - rho[a])
    };
    for i in 0..n {
        let (lo, hi) = (rho[i].min(rho[i + 1]), rho[i].max(rho[i + 1]));
        let (zl, zh) = (z[i].min(z[i + 1]), z[i].max(z[i + 1]));
        for j in i + 2..n {
            if rho[j].max(rho[j + 1]) < lo
                || rho[j].min(rho[j + 1]) > hi
                || z[j].max(z[j + 1]) < zl
                || z[j].min(z[j + 1]) > zh
            {
                continue;
            }
            if o(i, i + 1, j) * o(i, i + 1, j + 1) < 0.0
                && o(j, j + 1, i) * o(j, j + 1, i + 1) < 0.0
            {
                return true;
            }
        }
    }
    false
}

/// Minimises the discrete energy from the starting profile `init` at reduced area `a`,
/// volume `v`, field `e`; in the container when `confined`; with the self-contact gap `gap`
/// between distinct parts (module doc; None: without it).
pub fn minimize(
    init: &DiscreteProfile,
    a: f64,
    v: f64,
    e: f64,
    confined: bool,
    gap: Option<f64>,
) -> DiscreteProfile {
    let n = init.psi.len();
    let mut x: Vec<f64> = init.psi.clone();
    x.push(init.length);
    x.push(init.z0);
    let mut alm = Alm {
        lam: [0.0; 3],
        lam_w: vec![0.0; if confined { n + 1 } else { 0 }],
        mu: 1e4,
        gap: gap.map(|d| GapAlm::new(d, n)),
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
        viol = viol.max(update_gap_multipliers(&x, &mut alm));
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
        gap,
        self_pairs: active_pairs(&x, &alm),
        energy: t.energy,
        violation: viol,
        converged,
    }
}

/// The multiplier update λ ← max(0, λ + μg) of the self-contact inequalities at x (every
/// pair that can be active is a candidate, the others' multipliers become 0), and their
/// violation measure (as the wall's: g where violated, the complementarity gap where λ > 0).
fn update_gap_multipliers(x: &[f64], alm: &mut Alm) -> f64 {
    if alm.gap.is_none() {
        return 0.0;
    }
    let (rho, z, h) = nodes_of(x);
    let n = rho.len() - 1;
    let cand = gap_candidates(&rho, &z, h, alm);
    let mu = alm.mu;
    let g = alm.gap.as_mut().unwrap();
    let measure = |gv: f64, lam: f64| gv.max(-lam / mu).max(0.0).min(gv.abs());
    let mut viol = 0.0f64;
    let mut lam_s = vec![0.0; g.lam_s.len()];
    for (i, j) in cand {
        let (q, _) =
            super::gap::closest_on_segment([rho[i], z[i]], [rho[j], z[j]], [rho[j + 1], z[j + 1]]);
        let gv = g.d - (rho[i] - q[0]).hypot(z[i] - q[1]);
        let lam = g.lam_s[i * n + j];
        viol = viol.max(measure(gv, lam));
        lam_s[i * n + j] = (lam + mu * gv).max(0.0);
    }
    g.lam_s = lam_s;
    for i in 1..n {
        let gv = 0.5 * g.d - rho[i];
        viol = viol.max(measure(gv, g.lam_a[i]));
        g.lam_a[i] = (g.lam_a[i] + mu * gv).max(0.0);
    }
    viol
}

/// The self-contact constraints with a positive multiplier at x ([`SelfPair`]).
fn active_pairs(x: &[f64], alm: &Alm) -> Vec<SelfPair> {
    let Some(g) = &alm.gap else {
        return Vec::new();
    };
    let (rho, z, _) = nodes_of(x);
    let n = rho.len() - 1;
    let mut out = Vec::new();
    for i in 0..=n {
        for j in 0..n {
            let lam = g.lam_s[i * n + j];
            if lam > 0.0 {
                let p = [rho[i], z[i]];
                let (q, t) =
                    super::gap::closest_on_segment(p, [rho[j], z[j]], [rho[j + 1], z[j + 1]]);
                let dist = (p[0] - q[0]).hypot(p[1] - q[1]);
                out.push(SelfPair {
                    node: i,
                    segment: Some(j),
                    t,
                    distance: dist,
                    force: lam,
                    normal: [(p[0] - q[0]) / dist, (p[1] - q[1]) / dist],
                });
            }
        }
        if g.lam_a[i] > 0.0 {
            out.push(SelfPair {
                node: i,
                segment: None,
                t: 0.0,
                distance: 2.0 * rho[i],
                force: g.lam_a[i],
                normal: [1.0, 0.0],
            });
        }
    }
    out
}

/// Inner minimisation of the augmented Lagrangian by Newton's method with the Hessian from
/// central differences of the adjoint gradient, made positive definite by a shift
/// (H + τI), and a backtracking line search with the step capped as a trust region.
fn newton_inner(x: &mut Vec<f64>, a: f64, v: f64, e: f64, confined: bool, alm: &Alm) {
    use nalgebra::{DMatrix, DVector};
    let m = x.len();
    let n = m - 2;
    // with the self-contact gap, a step whose polyline crosses itself is rejected (two
    // segments can pass through each other between the nodes the gap constrains), unless
    // the start already crosses
    let guard = alm.gap.is_some() && !crosses(x);
    let (mut f, mut g) = value_grad_adjoint(x, a, v, e, confined, alm);
    let mut stall = 0;
    for _ in 0..200 {
        let gn = g.iter().fold(0.0f64, |acc, y| acc.max(y.abs()));
        if !f.is_finite() || gn < 1e-9 {
            break;
        }
        let mut hm = DMatrix::<f64>::zeros(m, m);
        // the self-contact pairs that can be active near x: the same for every perturbed
        // point (they move by ~1e-6)
        let cand = {
            let (rho, z, h) = nodes_of(x);
            gap_candidates(&rho, &z, h, alm)
        };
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
            let (_, gp) = value_grad_trig(&xp, a, v, e, confined, alm, &tp, Some(&cand));
            if k < n {
                tp.set(&xm[..n], k);
            }
            let (_, gm) = value_grad_trig(&xm, a, v, e, confined, alm, &tp, Some(&cand));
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
            if fnew.is_finite() && fnew <= f + 1e-4 * step * slope && !(guard && crosses(&xn)) {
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
        gap: None,
        self_pairs: vec![],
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
            gap: None,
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

    /// With the self-contact gap active (a stomatocyte whose inner sheet lies within a
    /// large d = 0.3 of the outer one, some multipliers set), the adjoint gradient matches
    /// central differences of its value, and the terms are there (the objective is larger
    /// than without the gap).
    #[test]
    fn gap_terms_gradient_matches_central_differences() {
        let n = 40;
        let (x, mut alm) = test_point(&shapes::stomatocyte(0.95, 0.4), n, 0.01);
        let (f0, _) = value_grad_adjoint(&x, 1.2, 0.8, 3.0, true, &alm);
        let mut g = GapAlm::new(0.3, n);
        g.lam_s[10 * n + 30] = 0.7;
        g.lam_a[25] = 0.2;
        alm.gap = Some(g);
        let (rho, z, h) = nodes_of(&x);
        assert!(gap_candidates(&rho, &z, h, &alm).len() > 10);
        let (f, grad) = value_grad_adjoint(&x, 1.2, 0.8, 3.0, true, &alm);
        assert!(f > f0 + 1e-3, "{f} vs {f0}");
        for i in 0..n + 2 {
            let hh = 1e-6;
            let mut xp = x.clone();
            xp[i] += hh;
            let mut xm = x.clone();
            xm[i] -= hh;
            let fd = (value_grad_adjoint(&xp, 1.2, 0.8, 3.0, true, &alm).0
                - value_grad_adjoint(&xm, 1.2, 0.8, 3.0, true, &alm).0)
                / (2.0 * hh);
            assert!(
                (fd - grad[i]).abs() < 1e-5 * (1.0 + grad[i].abs()),
                "{i}: {fd} vs {}",
                grad[i]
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
