//! When a converged state of method (i) is a valid non-adhesive equilibrium (docs/conventions.md §2):
//! inside the container, not crossing itself, and the wall only pushes. One set of
//! tolerances serves the judgement of a state ([`judge`]) and the topology-switch rules of
//! continuation, which read the same violations as events.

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
}

/// The tolerances used by [`judge`] and by continuation's switch rules.
pub const TOLERANCES: Tolerances = Tolerances {
    reaction: 1e-8,
    radius: 1e-9,
    ring_curvature: 1e-7,
    band_width: 1e-12,
};

/// Judges a converged state: inside the container, no self-crossing, reactions ≥ 0 (the
/// first violation found, in that order, with its reason in words).
pub(crate) fn judge(ev: &Evaluation, confined: bool) -> (Status, String) {
    let tol = &TOLERANCES;
    if ev.self_intersecting {
        return (
            Status::SelfIntersecting,
            "the profile crosses itself".into(),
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
    (Status::Converged, String::new())
}

/// Whether some contact interval of `ev` has negative width (t_b < t_a beyond round-off):
/// not a solution of the topology (its band would overlap itself).
pub(crate) fn has_negative_width(ev: &Evaluation) -> bool {
    ev.contacts
        .iter()
        .any(|c| c[1] < c[0] - TOLERANCES.band_width)
}
