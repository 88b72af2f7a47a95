//! The sphere and the near-sphere: the analytic limits of method (i)
//! (docs/near-sphere.md derives every formula here).
//!
//! **The sphere.** At v = a^{3/2} (reduced volume 1; confined: also a = v = 1) the sphere
//! of radius r = √a is the only shape with the given area and volume (isoperimetric
//! equality), so it is the answer, with E = 8π − (4π/3) e r². There the constraint
//! gradients are parallel (∇A = (2/r) ∇V for normal displacements of a sphere), and σ, P
//! are not unique ([`sphere_state`] says so, with the documented choice of
//! [`sphere_multipliers`]).
//!
//! **The near-sphere.** r(θ) = R(1 + ε P₂(cos θ)) at second order in the l = 2 mode, with
//! δ = 1 − v_red: [`amplitude`], [`energy`], [`flexo_derivative`] and [`multipliers`]
//! are the leading orders of the free prolate (ε > 0) and oblate (ε < 0) branches, also
//! used as seeds for the shooting solve near the sphere.
//!
//! **The confined near-sphere.** At a = 1, v = 1 − δ in the unit-sphere container the
//! membrane lies on the wall except for one dimple about the axis; [`confined_dimple`] is
//! its leading order as δ → 0 (a clamped-plate problem in the tangent plane,
//! docs/near-sphere.md §6).

use super::shoot::{Evaluation, Layout, ProfileSample, Topology};
use super::solution::{AxisymSolution, Branch};
use crate::model::{Confinement, Params, Status};
use std::f64::consts::PI;

/// Reduced volumes within this of 1 (relative) are the sphere: v ≥ a^{3/2}(1 − SPHERE_TOL).
pub const SPHERE_TOL: f64 = 1e-12;

/// Samples of the sphere's profile from the south to the north axis point.
const SPHERE_SAMPLES: usize = 401;

/// True when the parameters admit the sphere only: reduced volume v / a^{3/2} ≥ 1 − 1e-12.
pub fn is_sphere(p: &Params) -> bool {
    p.volume
        .is_some_and(|v| v >= p.area.powf(1.5) * (1.0 - SPHERE_TOL))
}

/// The documented choice of (σ, P) for the sphere of radius r = √a (docs/near-sphere.md §4),
/// and whether the wall touches it (confined with r = 1).
///
/// Free (or confined with r < 1: no contact): the limit δ → 0 of the near-sphere branches
/// at e = 0, σ = −6/a, P = 12/a^{3/2} (both branches share it; 2σ + P r = 0, the sphere's
/// radial balance). At e ≠ 0 no (σ, P) balance the field's normal stress on a free sphere
/// (it varies as cos²θ and uniform σ, P cannot cancel it): the multipliers of the
/// near-sphere branches diverge as δ^{−1/2} ([`multipliers`]); the e = 0 values are reported,
/// marked as not unique and not balancing.
///
/// Confined with a = v = 1 (the wall is touched everywhere): only c = 2σ + P enters the
/// wall reaction f(t) = −(2σ + P − 2e cos²t) (t the polar angle). The choice is the
/// smallest non-negative reaction, c = min(0, 2e) (f ≡ 0 at e = 0; f = 2e cos²t for e > 0;
/// −2e sin²t for e < 0), with P = 12 (its free near-sphere value) and σ = (c − P)/2.
pub fn sphere_multipliers(p: &Params) -> (f64, f64, bool) {
    let a = p.area;
    let touched = p.confinement == Confinement::Confined && a >= 1.0 - SPHERE_TOL;
    if touched {
        let c = (2.0 * p.field).min(0.0);
        let pr = 12.0;
        ((c - pr) / 2.0, pr, true)
    } else {
        (-6.0 / a, 12.0 / a.powf(1.5), false)
    }
}

/// The sphere at `p` (see the module doc) as a method-(i) solution: the analytic profile
/// (radius √a, south axis point at z = −√a), E = 8π − (4π/3) e a, the multipliers of
/// [`sphere_multipliers`] with `multipliers_unique = false` and a note saying why; for the
/// sphere touching the wall everywhere, one contact [0, π] (`south-cap+north-cap`), no
/// line force and the reaction f(t) ≥ 0 with minimum 0. Status converged: it is the only
/// feasible shape, hence the minimiser.
pub fn sphere_state(p: &Params) -> AxisymSolution {
    let r = p.area.sqrt();
    let e = p.field;
    let (sigma, pressure, touched) = sphere_multipliers(p);
    let samples: Vec<ProfileSample> = (0..SPHERE_SAMPLES)
        .map(|i| {
            let t = PI * i as f64 / (SPHERE_SAMPLES - 1) as f64;
            // outward normal (sin t, −cos t): (f·n)² = cos²t
            ProfileSample {
                s: r * t,
                rho: r * t.sin(),
                z: -r * t.cos(),
                psi: t,
                u: 2.0 / (r * r) + 0.5 * e * (t.cos().powi(2) - 1.0),
                contact: touched,
                momenta: None,
            }
        })
        .collect();
    let flexo_integral = -4.0 * PI / 3.0 * r * r;
    let (topology, contacts, pressure_min) = if touched {
        (
            Topology {
                contacts: vec![
                    super::shoot::ContactKind::SouthCap,
                    super::shoot::ContactKind::NorthCap,
                ],
            },
            vec![[0.0, PI]],
            // f(t) = 2e cos²t − min(0, 2e): its minimum over t is 0
            Some(0.0),
        )
    } else {
        (Topology::none(), vec![], None)
    };
    let eval = Evaluation {
        energy: 8.0 * PI + e * flexo_integral,
        bending: 8.0 * PI,
        flexo: e * flexo_integral,
        area: p.area,
        volume: r.powi(3),
        contacts,
        line_forces: vec![],
        contact_pressure_min: pressure_min,
        line_force_min: None,
        wall_force_total: 0.0,
        // the shape equations hold exactly on the sphere at e = 0 (no free segment when
        // touched); at e ≠ 0 a free sphere is no solution of them (module doc)
        hamiltonian_max: if touched || e == 0.0 { 0.0 } else { f64::NAN },
        max_radius: r,
        min_rho_interior: 0.0,
        self_intersecting: false,
        ring_curvature_margin: None,
        self_ring_margin: None,
        self_rings: Vec::new(),
        samples,
        flexo_integral,
    };
    let gap = super::solution::samples_gap(&eval, super::gap::DEFAULT_GAP);
    let layout = Layout::new(&Topology::none(), -r);
    let pts: Vec<[f64; 2]> = eval.samples.iter().map(|q| [q.rho, q.z]).collect();
    let theta = super::discover::seed_with_angles(&pts, &Topology::none(), &[], sigma, pressure, e);
    AxisymSolution {
        params: *p,
        topology,
        branch: None,
        theta,
        unknowns: layout.unknowns.clone(),
        sigma,
        pressure,
        eval,
        status: Status::Converged,
        reason: String::new(),
        residual: 0.0,
        iterations: 0,
        jacobians: 0,
        candidates: vec![],
        field_requested: None,
        discrete_self_contact: None,
        multipliers_note: Some(multipliers_note(p).to_string()),
        gap_d: super::gap::DEFAULT_GAP,
        gap,
        layout,
        jacobian: None,
    }
}

/// Why σ and P of the sphere at `p` are not unique and which are reported (the
/// `multipliers_note` of both methods' JSON; [`sphere_multipliers`]).
pub fn multipliers_note(p: &Params) -> &'static str {
    let (_, _, touched) = sphere_multipliers(p);
    if touched {
        "the sphere a = v = 1, the only feasible shape; the wall touches it everywhere and only \
         2σ + P enters its reaction: σ and P are not unique (the choice: the smallest \
         non-negative wall reaction, P = 12)"
    } else if p.field == 0.0 {
        "the sphere v = a^(3/2), the only feasible shape; ∇A ∥ ∇V there, so σ and P are not \
         unique (the choice: the limit of the near-sphere branches, σ = −6/a, P = 12/a^(3/2))"
    } else {
        "the sphere v = a^(3/2), the only feasible shape; at e ≠ 0 no σ, P balance the field's \
         stress on a free sphere (they diverge as δ^(-1/2) near it): the e = 0 values are shown"
    }
}

/// Sign of the l = 2 amplitude ε of a free branch near the sphere: +1 prolate (elongated
/// along the axis, the field direction), −1 oblate; None for the stomatocyte (no
/// near-sphere limit).
pub fn branch_sign(b: Branch) -> Option<f64> {
    match b {
        Branch::Prolate => Some(1.0),
        Branch::Oblate => Some(-1.0),
        Branch::Stomatocyte => None,
    }
}

/// The l = 2 amplitude ε of r(θ) = R(1 + ε P₂(cos θ)) at δ = 1 − v_red on the branch of
/// sign `s` (docs/near-sphere.md eq. (4)): ε = s√(5δ/3) + 5δ/63 + O(δ^{3/2}), the inverse
/// of δ = (3/5)ε² − (2/35)ε³.
pub fn amplitude(delta: f64, s: f64) -> f64 {
    s * (5.0 * delta / 3.0).sqrt() + 5.0 * delta / 63.0
}

/// E* of the free near-sphere branch of sign `s` (+1 prolate, −1 oblate) at reduced area
/// `a`, δ = 1 − v_red and field `e` (docs/near-sphere.md eq. (7)):
///
/// ```text
/// E* = 8π − (4π/3) e a + 16π δ − s (64π/35) (5δ/3)^{3/2} − s (16π/15) e a (5δ/3)^{1/2}
///      + (80π/189) e a δ + O(δ², e a δ^{3/2}, (e a)² δ)
/// ```
pub fn energy(a: f64, delta: f64, e: f64, s: f64) -> f64 {
    let x = (5.0 * delta / 3.0).sqrt();
    let ea = e * a;
    8.0 * PI - 4.0 * PI / 3.0 * ea + 16.0 * PI * delta
        - s * 64.0 * PI / 35.0 * x.powi(3)
        - s * 16.0 * PI / 15.0 * ea * x
        + 80.0 * PI / 189.0 * ea * delta
}

/// ∂E*/∂e of the free near-sphere branch of sign `s` (Hellmann–Feynman: ½∫((f·n)² − 1) dA),
/// docs/near-sphere.md eq. (8): a[−4π/3 − s(16π/15)(5δ/3)^{1/2} + (80π/189) δ] + O(a δ^{3/2}, e a² δ).
pub fn flexo_derivative(a: f64, delta: f64, s: f64) -> f64 {
    let x = (5.0 * delta / 3.0).sqrt();
    a * (-4.0 * PI / 3.0 - s * 16.0 * PI / 15.0 * x + 80.0 * PI / 189.0 * delta)
}

/// First positive zero of the Bessel function J₂ (j₂,₁; Abramowitz & Stegun table 9.5).
pub const J2_FIRST_ZERO: f64 = 5.135_622_301_840_683;

/// Leading order of the confined near-sphere at a = 1, v = 1 − δ, e = 0 ([`confined_dimple`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dimple {
    /// E* = 8π + (4√2 π/9) j² √δ (j = [`J2_FIRST_ZERO`]); the next order is O(δ).
    pub energy: f64,
    /// σ = −j²/(2√(2δ)) (from ∂E*/∂a = −4πσ); the next order is O(1).
    pub sigma: f64,
    /// P = j²/(3√(2δ)) (from ∂E*/∂v = −(4π/3)P); the next order is O(1).
    pub pressure: f64,
    /// The dimple's radius in the tangent plane, (8δ)^{1/4}: the free part is the polar cap
    /// of this angular radius about the axis (the contact edge at π − radius from the other
    /// pole).
    pub radius: f64,
}

/// The confined near-sphere at a = 1, v = 1 − δ, e = 0 to leading order in δ
/// (docs/near-sphere.md §6, eqs. (12)–(14)): a dimple u(r) = A f(r/L) pressed into the
/// wall sphere, f(ρ) = J₀(jρ) − J₀(j) + (j J₁(j)/2)(ρ² − 1) on ρ ≤ 1 — the clamped plate
/// minimising ½∫(∇²u)² subject to ∫u = V and ½∫|∇u|² = 2∫u (the area of the sphere kept),
/// with j = j₂,₁ where the wall constraint u ≥ 0 becomes active at the edge
/// (f''(1) = 0: the contact curvature condition).
pub fn confined_dimple(delta: f64) -> Dimple {
    let j2 = J2_FIRST_ZERO * J2_FIRST_ZERO;
    let sq = delta.sqrt();
    Dimple {
        energy: 8.0 * PI + 4.0 * 2f64.sqrt() * PI / 9.0 * j2 * sq,
        sigma: -j2 / (2.0 * 2f64.sqrt() * sq),
        pressure: j2 / (3.0 * 2f64.sqrt() * sq),
        radius: (8.0 * delta).powf(0.25),
    }
}

/// (σ, P) of the free near-sphere branch of sign `s` from the envelope identities
/// ∂E*/∂a = −4πσ, ∂E*/∂v = −(4π/3)P applied to [`energy`] with δ = 1 − v/a^{3/2}
/// (leading orders; docs/near-sphere.md eq. (9)).
pub fn multipliers(a: f64, v: f64, e: f64, s: f64) -> (f64, f64) {
    let delta = (1.0 - v / a.powf(1.5)).max(0.0);
    let x = (5.0 * delta / 3.0).sqrt();
    // ∂E/∂δ at fixed e a, and ∂E/∂(e a) · e (the explicit a-dependence through e a)
    let de_ddelta = 16.0 * PI
        - s * 32.0 * PI / 7.0 * x
        - if x > 0.0 {
            s * 8.0 * PI / 9.0 * e * a / x
        } else {
            0.0
        }
        + 80.0 * PI / 189.0 * e * a;
    let de_dea = -4.0 * PI / 3.0 - s * 16.0 * PI / 15.0 * x + 80.0 * PI / 189.0 * delta;
    // δ = 1 − v a^{−3/2}: ∂δ/∂v = −a^{−3/2}, ∂δ/∂a = (3/2) v a^{−5/2}
    let de_dv = -de_ddelta / a.powf(1.5);
    let de_da = de_ddelta * 1.5 * v / a.powf(2.5) + de_dea * e;
    (-de_da / (4.0 * PI), -de_dv * 3.0 / (4.0 * PI))
}

/// A seed profile of the free near-sphere branch of sign `s` at `p` (δ = 1 − v_red small):
/// r(θ) = R(1 + ε P₂(cos θ)) with ε = [`amplitude`] and R from the area, sampled from the
/// south to the north axis point, and its (σ, P) from [`multipliers`].
pub fn seed_profile(p: &Params, s: f64) -> Option<(Vec<[f64; 2]>, f64, f64)> {
    let v = p.volume?;
    let delta = 1.0 - v / p.area.powf(1.5);
    let eps = amplitude(delta.max(0.0), s);
    // A = 4πR²(1 + (4/5)ε²) at second order
    let r0 = (p.area / (1.0 + 0.8 * eps * eps)).sqrt();
    let pts = (0..=400)
        .map(|i| {
            let t = PI * i as f64 / 400.0;
            let c = -t.cos();
            let r = r0 * (1.0 + eps * 0.5 * (3.0 * c * c - 1.0));
            [r * t.sin(), r * c]
        })
        .collect();
    let (sigma, pressure) = multipliers(p.area, v, p.field, s);
    Some((pts, sigma, pressure))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn amplitude_inverts_the_reduced_volume() {
        // δ(ε) = (3/5)ε² − (2/35)ε³ at third order: the inverse is exact to O(δ^{3/2})
        for &d in &[1e-3, 1e-4, 1e-5] {
            for s in [1.0, -1.0] {
                let eps = amplitude(d, s);
                let back = 0.6 * eps * eps - 2.0 / 35.0 * eps.powi(3);
                assert!((back - d).abs() < 3.0 * d.powf(1.5), "{d} {s} {back}");
            }
        }
    }

    #[test]
    fn multipliers_at_zero_field_tend_to_the_sphere_family() {
        let (s, p) = multipliers(1.0, 1.0 - 1e-10, 0.0, 1.0);
        assert!((s + 6.0).abs() < 1e-3 && (p - 12.0).abs() < 1e-3, "{s} {p}");
        // the sphere's radial balance 2σ + P r = 0 at radius √a
        let p = Params::new(2.0, Some(2f64.powf(1.5)), 0.0, Confinement::Free).unwrap();
        let (sg, pr, _) = sphere_multipliers(&p);
        assert!((2.0 * sg + pr * 2f64.sqrt()).abs() < 1e-12);
    }
}
