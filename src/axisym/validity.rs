//! When a converged state of method (i) is a valid non-adhesive equilibrium (docs/conventions.md §2):
//! inside the container, not crossing itself, and the wall only pushes. One set of
//! tolerances serves the judgement of a state ([`judge`]) and the topology-switch rules of
//! continuation, which read the same violations as events.

use super::gap::Gap;
use super::shoot::Evaluation;
use crate::model::Status;

/// The tolerances of the validity tests. A violation by more than these is real; below
/// them it is the round-off of a converged state (Newton stops at max |R| ≤ 1e-11).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Wall reactions (per unit area f = −(2σ + P − 2e cos²t), and line forces F at edges
    /// and rings) count as pulling below −`reaction`.
    pub reaction: f64,
    /// A free segment leaves the unit container when its largest |x| exceeds 1 + `radius`.
    pub radius: f64,
    /// At a ring the membrane is flatter than the wall (it would cross it beside the ring)
    /// when its meridional curvature ψ' − 1 < −`ring_curvature`.
    pub ring_curvature: f64,
    /// A contact interval [t_a, t_b] has negative width when t_b < t_a − `band_width`.
    pub band_width: f64,
    /// Distinct parts of the profile are in self-contact when their gap is below
    /// d − `gap` (absolute, container radii).
    pub gap: f64,
}

/// The tolerances used by [`judge`] and by continuation's switch rules.
pub const TOLERANCES: Tolerances = Tolerances {
    reaction: 1e-8,
    radius: 1e-9,
    ring_curvature: 1e-7,
    band_width: 1e-12,
    gap: 1e-9,
};

/// Judges a converged state: no self-crossing, distinct parts at least the gap d apart
/// (`gap`, measured on the samples; docs/conventions.md §7), inside the container,
/// reactions ≥ 0 (the first violation found, in that order, with its reason in words).
pub(crate) fn judge(ev: &Evaluation, confined: bool, gap: Option<&Gap>) -> (Status, String) {
    let tol = &TOLERANCES;
    if ev.self_intersecting {
        return (
            Status::SelfIntersecting,
            "the profile crosses itself".into(),
        );
    }
    if let Some(g) = gap.filter(|g| g.violated(tol.gap)) {
        return (
            Status::SelfContact,
            format!("self_contact: {}", g.describe()),
        );
    }
    if confined {
        if ev.max_radius > 1.0 + tol.radius {
            return (
                Status::OutsideContainer,
                format!(
                    "a free segment leaves the container (max |x| = {:.6})",
                    ev.max_radius
                ),
            );
        }
        if let Some(m) = ev.ring_curvature_margin {
            if m < -tol.ring_curvature {
                return (
                    Status::OutsideContainer,
                    format!("the membrane is flatter than the wall at a ring (ψ' − 1 = {m:.3e})"),
                );
            }
        }
        if let Some(f) = ev.contact_pressure_min {
            if f < -tol.reaction {
                return (
                    Status::NegativeReaction,
                    format!("the wall would have to pull: reaction per area {f:.6} < 0"),
                );
            }
        }
        if let Some(f) = ev.line_force_min {
            if f < -tol.reaction {
                return (
                    Status::NegativeReaction,
                    format!("the wall would have to pull: line force {f:.6} < 0"),
                );
            }
        }
    }
    // a self-contact ring's sheets must part on both sides of it
    if let Some(m) = ev.self_ring_margin.filter(|&m| m < -tol.ring_curvature) {
        return (
            Status::SelfContact,
            format!(
                "self_contact: the sheets cross beside a self-contact ring (curvature margin \
                 {m:.3e} < 0)"
            ),
        );
    }
    // a shell ring presses on an outer sheet that the wall holds: inside a band or cap
    if let Some(t) = ev
        .self_rings
        .iter()
        .filter_map(|r| r.shell_angle)
        .find(|&t| {
            !ev.contacts
                .iter()
                .any(|c| c[1] > c[0] && c[0] - tol.band_width <= t && t <= c[1] + tol.band_width)
        })
    {
        return (
            Status::SelfContact,
            format!(
                "self_contact: the shell ring at the polar angle {t:.6} rests on a part of the \
                 membrane that is not on the wall"
            ),
        );
    }
    if let Some(r) = ev.self_rings.iter().find(|r| r.force < -tol.reaction) {
        return (
            Status::NegativeReaction,
            format!(
                "the sheets would have to pull each other: self-contact line force {:.6} < 0 \
                 at s = {:.4}",
                r.force, r.s
            ),
        );
    }
    (Status::Converged, String::new())
}

/// Whether some contact interval of `ev` has negative width (t_b < t_a beyond round-off):
/// not a solution of the topology (its band would overlap itself).
pub(crate) fn has_negative_width(ev: &Evaluation) -> bool {
    ev.contacts
        .iter()
        .any(|c| c[1] < c[0] - TOLERANCES.band_width)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::axisym::gap::{profile_gap, DEFAULT_GAP};
    use crate::axisym::shoot::ProfileSample;
    use std::f64::consts::PI;

    /// An evaluation of a converged free profile with the samples `pts` (arc lengths from
    /// the chords), everything else valid.
    fn evaluation(pts: &[[f64; 2]]) -> Evaluation {
        let mut s = 0.0;
        let samples: Vec<ProfileSample> = pts
            .iter()
            .enumerate()
            .map(|(i, q)| {
                if i > 0 {
                    s += (q[0] - pts[i - 1][0]).hypot(q[1] - pts[i - 1][1]);
                }
                ProfileSample {
                    s,
                    rho: q[0],
                    z: q[1],
                    psi: 0.0,
                    u: 0.0,
                    contact: false,
                    momenta: None,
                }
            })
            .collect();
        Evaluation {
            energy: 0.0,
            bending: 0.0,
            flexo: 0.0,
            area: 1.0,
            volume: 0.5,
            contacts: vec![],
            line_forces: vec![],
            contact_pressure_min: None,
            line_force_min: None,
            wall_force_total: 0.0,
            hamiltonian_max: 0.0,
            max_radius: 0.9,
            min_rho_interior: 0.0,
            self_intersecting: false,
            ring_curvature_margin: None,
            self_ring_margin: None,
            self_rings: Vec::new(),
            samples,
            flexo_integral: 0.0,
        }
    }

    fn gap_of(ev: &Evaluation, d: f64) -> Option<Gap> {
        let pts: Vec<[f64; 2]> = ev.samples.iter().map(|q| [q.rho, q.z]).collect();
        let s: Vec<f64> = ev.samples.iter().map(|q| q.s).collect();
        profile_gap(&pts, &s, d)
    }

    /// A cup (a hemisphere of radius 0.9 with a hemisphere of radius 0.9 − w inside it,
    /// joined at the rim): valid at w = 0.05 > d, `self_contact` at w = 0.004 < d with
    /// gap_min and the place in the reason.
    #[test]
    fn a_profile_closer_than_the_gap_is_self_contact() {
        let cup = |w: f64| -> Vec<[f64; 2]> {
            (0..=800)
                .map(|i| {
                    let u = i as f64 / 800.0;
                    let (r, t) = if u <= 0.5 {
                        (0.9, PI * u)
                    } else {
                        (0.9 - w, PI * (1.0 - u))
                    };
                    [r * t.sin(), -r * t.cos()]
                })
                .collect()
        };
        let ok = evaluation(&cup(0.05));
        let g = gap_of(&ok, DEFAULT_GAP);
        assert_eq!(judge(&ok, true, g.as_ref()).0, Status::Converged);
        let bad = evaluation(&cup(0.004));
        let g = gap_of(&bad, DEFAULT_GAP);
        let (status, reason) = judge(&bad, true, g.as_ref());
        assert_eq!(status, Status::SelfContact);
        assert!(reason.starts_with("self_contact: "), "{reason}");
        assert!(reason.contains("gap_min = 0.0040"), "{reason}");
        assert!(reason.contains("between (ρ, z)"), "{reason}");
        // a crossing is reported as such first
        let mut crossing = bad.clone();
        crossing.self_intersecting = true;
        assert_eq!(
            judge(&crossing, true, g.as_ref()).0,
            Status::SelfIntersecting
        );
    }
}
