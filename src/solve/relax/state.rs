//! The iterate of the 3D solver: [`RelaxState`] holds every quantity a step reads or
//! writes (positions `x + x_lo`, the augmented-Lagrangian multipliers ν and penalty ρ, the
//! proximal shift τ, the inner tolerance ω, the contact multipliers λ and contact set, the
//! translation flags, the counters and the frozen-run detector), so a checkpoint is
//! `serde_json(state)` and a resumed run repeats the uninterrupted one bit for bit.
//!
//! Fields added after the first checkpoint format default when absent (`#[serde(default)]`):
//! an old checkpoint resumes as it did before them.

use crate::error::{Error, Result};
use crate::model::{Confinement, Params};

/// Newton steps without progress after which [`super::Relaxer::relax_with`] stops as
/// stalled.
pub(super) const FROZEN_STEPS: usize = 10;
/// Frozen steps after which the rigid translation leaves the confined step space for
/// good. With t in it, so are the tangential parts of the translations (`d = N u + 1⊗t`,
/// `u = −Nᵀ(1⊗t)`), whose curvature is that of tangential motions: of the size of the
/// discretisation error and of either sign. At 10242 vertices, e = −1, one is slightly
/// concave (the model needs a proximal shift ≥ 1e-8 of the diagonal with t, 2e-9 without);
/// the proximal steps then drift along it, the residual growing from 4e-8 by 5 % a step
/// with the energy unchanged. By then t has balanced the wall forces (translation part of
/// the residual 3e-14); the normal steps without it converge in one step, the total wall
/// force still P ∂V_h/∂t to 2e-10 of Σ λ.
pub const TRANSLATION_FROZEN_STEPS: usize = 3;
/// Relative energy change below which a Newton step counts as making no progress (with a
/// residual not halved since the streak began).
const FROZEN_ENERGY_TOLERANCE: f64 = 1e-13;

/// Detects a frozen iteration: [`FROZEN_STEPS`] Newton steps in a row that leave the
/// energy unchanged (relative change ≤ [`FROZEN_ENERGY_TOLERANCE`] against the energy where
/// the streak began) without halving the residual reached there (e.g. a contact set that
/// does not settle, each step undoing the last).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrozenDetector {
    /// Steps in the current streak.
    pub streak: usize,
    /// Energy and residual where the streak began (None before the first step).
    pub reference: Option<(f64, f64)>,
}

impl Default for FrozenDetector {
    fn default() -> FrozenDetector {
        FrozenDetector::new()
    }
}

impl FrozenDetector {
    /// No streak yet.
    pub fn new() -> FrozenDetector {
        FrozenDetector {
            streak: 0,
            reference: None,
        }
    }

    /// Records a step that reached `energy` with optimality residual `res`; true when the
    /// run is frozen.
    pub fn observe(&mut self, energy: f64, res: f64) -> bool {
        let progress = match self.reference {
            Some((e0, r0)) => {
                let unchanged =
                    (energy - e0).abs() <= FROZEN_ENERGY_TOLERANCE * energy.abs().max(1.0);
                !(unchanged && res > 0.5 * r0)
            }
            None => true,
        };
        if progress {
            self.streak = 0;
            self.reference = Some((energy, res));
        } else {
            self.streak += 1;
        }
        self.streak >= FROZEN_STEPS
    }
}

/// The complete state of [`super::Relaxer::relax_with`] at the top of a Newton step: enough to
/// resume the run exactly (JSON via serde; floats round-trip exactly).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RelaxState {
    /// The problem it belongs to: a, v, e, f, container.
    pub area: f64,
    /// Reduced volume (None: free).
    pub volume: Option<f64>,
    /// Field e.
    pub field: f64,
    /// Field direction.
    pub field_dir: [f64; 3],
    /// In the container.
    pub confined: bool,
    /// Control points.
    pub positions: Vec<[f64; 3]>,
    /// Their low parts (the iterate is `positions + positions_lo`, see [`super::Relaxer::relax_with`];
    /// empty in checkpoints written before they existed: zero).
    #[serde(default)]
    pub positions_lo: Vec<[f64; 3]>,
    /// Augmented-Lagrangian multipliers ν and penalty ρ.
    pub multipliers: Vec<f64>,
    /// Penalty ρ.
    pub penalty: f64,
    /// Proximal shift τ.
    pub shift: f64,
    /// Inner tolerance ω.
    pub omega: f64,
    /// Constraint violation at the last multiplier update (None before the first).
    pub prev_violation: Option<f64>,
    /// Newton steps, multiplier updates, factorisations so far.
    pub newton: usize,
    /// Multiplier updates so far.
    pub outer: usize,
    /// Factorisations so far.
    pub factorizations: usize,
    /// Last line-search step.
    pub last_step: f64,
    /// Contact multipliers per vertex.
    pub lambda: Vec<f64>,
    /// The fixed contact set, if any.
    pub polish: Option<Vec<usize>>,
    /// Candidates forced into Clarabel's subproblem.
    pub forced: Vec<bool>,
    /// Clarabel's convexifying shift.
    pub cone_shift: f64,
    /// Clarabel and active-set step counts.
    pub cone_steps: usize,
    /// Active-set steps.
    pub polish_steps: usize,
    /// The start's limit normals of a run with `fixed_normals` (None otherwise).
    #[serde(default)]
    pub fixed_normals: Option<Vec<[f64; 3]>>,
    /// The rigid translation has left the confined step space
    /// ([`TRANSLATION_FROZEN_STEPS`]).
    #[serde(default)]
    pub translation_off: bool,
    /// The frozen-run detector (absent in older checkpoints: a fresh one).
    #[serde(default)]
    pub frozen: FrozenDetector,
    /// The last Newton step had the rigid translation in its step space.
    #[serde(default)]
    pub last_translating: bool,
    /// The gradient's rounding bound `ε‖|H|ℓ‖` at the last Hessian (for the stall report).
    #[serde(default)]
    pub last_floor: Option<f64>,
}

impl RelaxState {
    /// Refuses a state made for other parameters or another mesh.
    pub(super) fn check(&self, p: &Params, n_vertices: usize) -> Result<()> {
        let same = self.area == p.area
            && self.volume == p.volume
            && self.field == p.field
            && self.field_dir == p.field_dir
            && self.confined == (p.confinement == Confinement::Confined);
        if !same {
            return Err(Error::Infeasible(format!(
                "the checkpoint is for a = {}, v = {}, e = {}, f = ({}, {}, {}), {}; not for this run",
                self.area,
                self.volume.map_or("free".to_string(), |v| v.to_string()),
                self.field,
                self.field_dir[0],
                self.field_dir[1],
                self.field_dir[2],
                if self.confined { "confined" } else { "free" }
            )));
        }
        let n = n_vertices;
        let lo_ok = self.positions_lo.is_empty() || self.positions_lo.len() == n;
        if self.positions.len() != n || !lo_ok || self.lambda.len() != n || self.forced.len() != n {
            return Err(Error::Infeasible(format!(
                "the checkpoint has {} control points; the mesh has {n}",
                self.positions.len()
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frozen_detector_stops_a_run_that_makes_no_progress() {
        // energy unchanged to round-off, residual not halved: frozen after FROZEN_STEPS
        let mut d = FrozenDetector::new();
        assert!(!d.observe(10.0, 1e-3));
        for k in 1..FROZEN_STEPS {
            assert!(!d.observe(10.0 + 1e-15 * k as f64, 0.9e-3), "step {k}");
        }
        assert!(d.observe(10.0, 1.1e-3));
        // a residual that keeps halving is progress, however flat the energy
        let mut d = FrozenDetector::new();
        let mut r = 1.0;
        for _ in 0..5 * FROZEN_STEPS {
            r *= 0.4;
            assert!(!d.observe(10.0, r));
        }
        // a moving energy (a descent) is progress, however slow the residual
        let mut d = FrozenDetector::new();
        for k in 0..5 * FROZEN_STEPS {
            assert!(!d.observe(10.0 - 1e-9 * k as f64, 1e-3));
        }
        // a streak is broken by one step of progress and starts again
        let mut d = FrozenDetector::new();
        d.observe(10.0, 1e-3);
        for _ in 1..FROZEN_STEPS {
            assert!(!d.observe(10.0, 1e-3));
        }
        assert!(!d.observe(9.0, 1e-3));
        for _ in 1..FROZEN_STEPS {
            assert!(!d.observe(9.0, 1e-3));
        }
        assert!(d.observe(9.0, 1e-3));
    }
}

#[cfg(test)]
mod serde_tests {
    use super::*;

    /// The detector survives a JSON round trip exactly, before and during a streak.
    #[test]
    fn frozen_detector_round_trips_through_json() {
        let mut d = FrozenDetector::new();
        let back: FrozenDetector =
            serde_json::from_str(&serde_json::to_string(&d).unwrap()).unwrap();
        assert_eq!(back, d);
        d.observe(55.141323430976924, 4.637333771676448e-5);
        d.observe(55.141323430976924, 4.6e-5);
        let back: FrozenDetector =
            serde_json::from_str(&serde_json::to_string(&d).unwrap()).unwrap();
        assert_eq!(back, d);
        assert_eq!(back.streak, 1);
    }
}
