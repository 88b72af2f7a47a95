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
use crate::surface::Mesh;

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
///
/// Six, not three: with t in the space the translation part of the residual (the net wall
/// force) falls only linearly, by ×0.8–0.9 a step, and three such steps do not halve it. At
/// 40962 vertices, (1.2, 0.8, e = 0), three took t out at residual 2.3e-8 (net wall force
/// 7.8e-8 of Σ λ), which the normal steps cannot lower: the run stalled at 1.12e-8, above
/// the 1e-8 tolerance. With six it converges at Newton step 56 (9.5e-9).
pub const TRANSLATION_FROZEN_STEPS: usize = 6;
/// How often the rigid translation comes back into the step space after it left it
/// ([`TRANSLATION_FROZEN_STEPS`]): when the steps without it freeze while the translation
/// part of the residual (the net force, which normal steps cannot lower) exceeds
/// [`TRANSLATION_RETURN_RATIO`] times the normal part. At (1.3, 0.7, 100), level 3, t left
/// after six steps far from convergence (123 contacts settling); the normal part then
/// fell to 6e-13, the net force stayed at 5.2e-4 and the run stalled there.
pub const TRANSLATION_RETURNS: usize = 2;
/// See [`TRANSLATION_RETURNS`].
pub const TRANSLATION_RETURN_RATIO: f64 = 10.0;
/// The checkpoint format this build writes and reads. Files without a `format_version`
/// (written before it was recorded) have the layout of version 1 and are read as such.
pub const CHECKPOINT_VERSION: u32 = 1;
/// How far beyond the unit sphere a checkpoint's vertex limit points may lie when confined:
/// the contacts of an iterate are enforced to first order per step, so a mid-run state sits
/// outside by a linearisation error (measured: up to 2.2e-4 in the first Newton steps at levels
/// 2 and 3, (1.2, 0.8), e = 0, ±1), a diverged or edited one by far more.
pub const CHECKPOINT_WALL_TOLERANCE: f64 = 1e-2;
/// Largest low part of the split iterate relative to 1 + |x| (its invariant is
/// |x_lo| ≤ ulp(x)/2 ≈ 1.1e-16 |x|).
const LOW_PART_BOUND: f64 = 1e-12;

fn version_one() -> u32 {
    1
}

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
    /// Checkpoint format version ([`CHECKPOINT_VERSION`]; absent in older files: 1).
    #[serde(default = "version_one")]
    pub format_version: u32,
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
    /// How often t came back into the step space ([`TRANSLATION_RETURNS`]).
    #[serde(default)]
    pub translation_returns: usize,
    /// The frozen-run detector (absent in older checkpoints: a fresh one).
    #[serde(default)]
    pub frozen: FrozenDetector,
    /// The last Newton step had the rigid translation in its step space.
    #[serde(default)]
    pub last_translating: bool,
    /// The gradient's rounding bound `ε‖|H|ℓ‖` at the last Hessian (for the stall report).
    #[serde(default)]
    pub last_floor: Option<f64>,
    /// Self-contact pressure multipliers π_p per fine limit point
    /// ([`crate::solve::self_term`]; empty without self-contact or before the first row).
    #[serde(default)]
    pub self_multipliers: Vec<f64>,
    /// Self-contact penalty ρ (0 without self-contact).
    #[serde(default)]
    pub self_penalty: f64,
    /// Relative gap violation at the last multiplier update.
    #[serde(default)]
    pub self_prev_violation: Option<f64>,
    /// The point weights `a_p` of the self-contact term (the start's lumped proxy areas).
    #[serde(default)]
    pub self_weights: Vec<f64>,
}

impl RelaxState {
    /// Refuses a state that this run cannot continue from, naming what is wrong: another
    /// format version; another problem (a, v, e, f, container: compared exactly); arrays
    /// whose lengths do not match the mesh of `n_vertices` control points (or the number of
    /// constraints); a non-finite number anywhere; a penalty, proximal shift or inner
    /// tolerance out of its range; contact indices out of range or repeated. (The positions
    /// themselves, and the container, are checked by the caller against the mesh.)
    pub fn validate(&self, p: &Params, n_vertices: usize) -> Result<()> {
        let bad = |msg: String| Err(Error::Infeasible(format!("invalid checkpoint: {msg}")));
        if self.format_version != CHECKPOINT_VERSION {
            return bad(format!(
                "format version {} is not one this build reads (version {CHECKPOINT_VERSION})",
                self.format_version
            ));
        }
        let same = self.area == p.area
            && self.volume == p.volume
            && self.field == p.field
            && self.field_dir == p.field_dir
            && self.confined == (p.confinement == Confinement::Confined);
        if !same {
            let show = |a: f64, v: Option<f64>, e: f64, f: [f64; 3], confined: bool| {
                format!(
                    "a = {a}, v = {}, e = {e}, f = ({}, {}, {}), {}",
                    v.map_or("free".to_string(), |v| v.to_string()),
                    f[0],
                    f[1],
                    f[2],
                    if confined { "confined" } else { "free" }
                )
            };
            return Err(Error::Infeasible(format!(
                "the checkpoint is for {}; this run is for {}",
                show(
                    self.area,
                    self.volume,
                    self.field,
                    self.field_dir,
                    self.confined
                ),
                show(
                    p.area,
                    p.volume,
                    p.field,
                    p.field_dir,
                    p.confinement == Confinement::Confined
                )
            )));
        }
        let n = n_vertices;
        if self.positions.len() != n {
            return Err(Error::Infeasible(format!(
                "the checkpoint has {} control points; the mesh has {n}",
                self.positions.len()
            )));
        }
        let lengths = [
            ("positions_lo", self.positions_lo.len(), true),
            ("lambda", self.lambda.len(), false),
            ("forced", self.forced.len(), false),
            (
                "fixed_normals",
                self.fixed_normals.as_ref().map_or(n, Vec::len),
                false,
            ),
        ];
        for (name, len, may_be_empty) in lengths {
            if len != n && !(may_be_empty && len == 0) {
                return bad(format!(
                    "`{name}` has {len} entries for its {n} control points"
                ));
            }
        }
        let constraints = 1 + usize::from(self.volume.is_some());
        if self.multipliers.len() != constraints {
            return bad(format!(
                "`multipliers` has {} entries; the run has {constraints} constraints",
                self.multipliers.len()
            ));
        }
        let finite3 = |name: &str, xs: &[[f64; 3]]| match xs
            .iter()
            .position(|x| !x.iter().all(|c| c.is_finite()))
        {
            Some(k) => bad(format!(
                "`{name}` of vertex {k} is not finite ({:?})",
                xs[k]
            )),
            None => Ok(()),
        };
        finite3("positions", &self.positions)?;
        finite3("positions_lo", &self.positions_lo)?;
        if let Some(nf) = &self.fixed_normals {
            finite3("fixed_normals", nf)?;
        }
        if let Some(k) = self
            .positions_lo
            .iter()
            .zip(&self.positions)
            .position(|(lo, x)| (0..3).any(|c| lo[c].abs() > LOW_PART_BOUND * (1.0 + x[c].abs())))
        {
            return bad(format!(
                "`positions_lo` of vertex {k} ({:?}) is not a rounding remainder of its position",
                self.positions_lo[k]
            ));
        }
        let mut scalars: Vec<(&str, f64)> = vec![
            ("penalty", self.penalty),
            ("shift", self.shift),
            ("omega", self.omega),
            ("last_step", self.last_step),
            ("cone_shift", self.cone_shift),
        ];
        scalars.extend(self.multipliers.iter().map(|&m| ("multipliers", m)));
        scalars.extend(self.lambda.iter().map(|&l| ("lambda", l)));
        scalars.extend(self.prev_violation.map(|x| ("prev_violation", x)));
        scalars.extend(self.last_floor.map(|x| ("last_floor", x)));
        if let Some((e, r)) = self.frozen.reference {
            scalars.extend([("frozen", e), ("frozen", r)]);
        }
        if let Some((name, x)) = scalars.iter().find(|(_, x)| !x.is_finite()) {
            return bad(format!("`{name}` is not finite ({x})"));
        }
        let ranges = [
            ("penalty", self.penalty, self.penalty > 0.0, "> 0"),
            ("omega", self.omega, self.omega > 0.0, "> 0"),
            ("shift", self.shift, self.shift >= 0.0, "≥ 0"),
            ("cone_shift", self.cone_shift, self.cone_shift >= 0.0, "≥ 0"),
        ];
        if let Some((name, x, _, range)) = ranges.iter().find(|r| !r.2) {
            return bad(format!("`{name}` = {x} must be {range}"));
        }
        if let Some(set) = &self.polish {
            let mut seen = vec![false; n];
            for &k in set {
                if k >= n {
                    return bad(format!(
                        "the contact set `polish` holds vertex {k}; the mesh has {n} vertices"
                    ));
                }
                if std::mem::replace(&mut seen[k], true) {
                    return bad(format!("the contact set `polish` holds vertex {k} twice"));
                }
            }
        }
        Ok(())
    }

    /// Refuses positions whose vertex limit points (the container's constraint points) lie
    /// farther than 1 + [`CHECKPOINT_WALL_TOLERANCE`] from the centre, naming the first.
    /// `mesh` must be the mesh of the positions ([`RelaxState::validate`]).
    pub fn check_container(&self, mesh: &Mesh) -> Result<()> {
        let lim = crate::surface::limit_positions(mesh, &self.positions);
        match lim
            .iter()
            .map(|q| crate::vec3::norm(*q))
            .enumerate()
            .find(|&(_, r)| r.is_nan() || r > 1.0 + CHECKPOINT_WALL_TOLERANCE)
        {
            Some((k, r)) => Err(Error::Infeasible(format!(
                "the checkpoint leaves the container: vertex {k} has its limit point at |x| = {r:.12} > 1 + {CHECKPOINT_WALL_TOLERANCE:e}"
            ))),
            None => Ok(()),
        }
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
