//! The driver of the 3D solver: the two-level augmented-Lagrangian loop (Bertsekas,
//! *Constrained optimization and Lagrange multiplier methods*, 1982, §2) as one flat loop
//! over the iterate [`RelaxState`]. At the top of every iteration it writes a checkpoint
//! (every `checkpoint_every` Newton steps; not the state it resumed from), measures the
//! iterate ([`Problem::assess`]: the scaled optimality residual, the constraint and wall
//! errors), passes a [`Progress`] to the observer, and decides ([`Problem::decide`]):
//! stop (converged, non-finite, frozen, Newton step limit), update the multipliers (the
//! inner minimisation of `Φ(·; ν, ρ)` reached its tolerance ω:
//! `ν ← ν + ρ c(x)`; `ρ ← 10ρ` when `max|c|` fell by less than a factor 4; `ω ← ω/100`),
//! or take one Newton step ([`Problem::newton_step`], module [`super::step`]).
//!
//! Why not argmin's `Executor`: it was the model (the design card asks for it), and the
//! shape is kept — one state, one step function, a driver that owns termination, the
//! observer and the checkpoints — but argmin 0.11 does not fit in four concrete ways:
//! 1. `Executor::add_observer` and `Executor::checkpointing` take `'static` objects, and
//!    `Checkpoint::save` gets `&self`; our public API takes borrowed `&mut dyn FnMut`
//!    callbacks (the CLI's and the tests' closures capture locals), which would have to
//!    change to owned, interior-mutable objects.
//! 2. Its checkpoint is taken after `increment_iter`, keyed on its own count of `next_iter`
//!    calls, and loaded by the executor from the `Checkpoint` object itself; ours is taken
//!    at the top of an iteration on the Newton count (a multiplier update is an iteration
//!    that takes no Newton step), skips the state it resumed from, and is loaded and
//!    checked against the parameters (a typed `Error` for a foreign checkpoint) before the
//!    run starts.
//! 3. Its observers run after `next_iter` with argmin's `KV`; ours receive the measured
//!    state (residual, errors, multipliers) *before* the termination test, including the
//!    start and the state after each multiplier update.
//! 4. `State` requires cost / best-cost / target-cost tracking, parameter vectors, function
//!    counts and timers, and ends with `TerminationReason`, whose only open variant is
//!    `SolverExit(String)`: our statuses and typed reasons would travel as strings, and
//!    errors as `anyhow` values.

use super::active_set::ACTIVE_BAND;
use super::normal_space::{rigid_modes, step_normals, wall_holds, NormalPattern};
use super::residual::{lumped_areas, scaled_norm, split_norms, translation_norm};
use super::result::{FrozenCause, Progress, RelaxReason};
use super::state::{
    FrozenDetector, RelaxState, TRANSLATION_FROZEN_STEPS, TRANSLATION_RETURNS,
    TRANSLATION_RETURN_RATIO,
};
use super::vecops::axpy;
use super::{Factors, Motion, RelaxOptions};
use crate::model::Status;
use crate::solve::augmented::{AugmentedLagrangian, Evaluation};
use crate::solve::constraint::ConstraintSet;
use crate::surface::{Discretization, Mesh};
use crate::terms::HessianPattern;

/// Everything a step reads that is not the iterate: the discretisation, the patterns and
/// factorisations of the step spaces, the constraint set (None: free), Φ, the options and
/// the scales.
pub(super) struct Problem<'a> {
    pub(super) mesh: &'a Mesh,
    pub(super) disc: &'a Discretization,
    pub(super) pattern: &'a HessianPattern,
    pub(super) normal: &'a NormalPattern,
    pub(super) factors: &'a mut Factors,
    /// The inequality constraints (the container wall); None for a free vesicle.
    pub(super) contact: Option<&'a dyn ConstraintSet>,
    /// Φ; its multipliers and penalty are the state's ([`Problem::sync`]).
    pub(super) al: AugmentedLagrangian<'a>,
    pub(super) opts: &'a RelaxOptions,
    /// `E_ref = 8π + |e| A`: the residual's energy scale.
    pub(super) e_ref: f64,
    /// `√(A/4π)`: the length scale of `max_step`.
    pub(super) length: f64,
    /// The field axis (None at e = 0: every rotation is a rigid mode).
    pub(super) axis: Option<[f64; 3]>,
}

/// The measures of the iterate at the top of an iteration.
pub(super) struct Assessment {
    /// First-order multipliers σ, P.
    pub(super) mu: Vec<f64>,
    /// Relative constraint violations.
    pub(super) viol: Vec<f64>,
    /// `∇Φ`.
    pub(super) g: Vec<f64>,
    /// The constraint set's points (empty when free).
    pub(super) points: Vec<[f64; 3]>,
    /// Largest excess of a constraint point (≥ 0).
    pub(super) outside: f64,
    /// Lumped areas.
    pub(super) mass: Vec<f64>,
    /// Current area.
    pub(super) area_now: f64,
    /// The step directions.
    pub(super) normals: Vec<[f64; 3]>,
    /// The rigid modes.
    pub(super) modes: Vec<Vec<f64>>,
    /// Scaled optimality residual.
    pub(super) res: f64,
    /// Largest |violation|.
    pub(super) vmax: f64,
    /// The relative self-contact gap violation (0 without self-contact).
    pub(super) gap_violation: f64,
    /// The translation part of `res` (the net force on the shape; 0 where the wall does
    /// not hold it) and the normal part.
    pub(super) res_parts: [f64; 2],
}

/// The largest relative self-contact gap violation `(d − dist)/d` of a converged state
/// (docs/conventions.md §7: every distinct pair ≥ d(1 − 1e-6) on the constraint points).
pub const SELF_GAP_TOLERANCE: f64 = 1e-7;
/// The largest self-contact penalty ρ times the gap.
pub const SELF_PENALTY_MAX: f64 = 1e12;

/// What the driver does next.
pub(super) enum Action {
    /// One Newton step.
    Newton,
    /// The inner minimisation is done: update ν, ρ, ω.
    UpdateMultipliers,
    /// The run ends.
    Stop(Status, RelaxReason),
}

/// How the run ended, with the last evaluation.
pub(super) type Ending = (Status, RelaxReason, Evaluation);

impl Problem<'_> {
    /// True in the container.
    pub(super) fn confined(&self) -> bool {
        self.contact.is_some()
    }

    /// Φ's multipliers and penalty from the state.
    fn sync(&mut self, st: &RelaxState) {
        self.al.multipliers.clone_from(&st.multipliers);
        self.al.penalty = st.penalty;
        if let Some(t) = self.al.self_contact.as_mut() {
            t.multipliers.clone_from(&st.self_multipliers);
            t.penalty = st.self_penalty;
        }
    }

    /// The initial contact set: the points now at the wall (start on the active-set Newton;
    /// Clarabel is called only when that set has to change). None when free.
    pub(super) fn initial_contacts(&self, x: &[[f64; 3]]) -> Option<Vec<usize>> {
        self.contact.map(|set| {
            set.points(x)
                .iter()
                .enumerate()
                .filter(|(_, p)| set.near(**p, ACTIVE_BAND))
                .map(|(k, _)| k)
                .collect()
        })
    }

    /// Runs from `st` (with its evaluation `ev`) to the end; `resumed`: `st` is a
    /// checkpoint, not written again.
    pub(super) fn run(
        &mut self,
        st: &mut RelaxState,
        mut ev: Evaluation,
        resumed: bool,
        mut observer: Option<&mut dyn FnMut(&Progress)>,
        mut checkpoint: Option<&mut dyn FnMut(&RelaxState)>,
    ) -> Ending {
        let mut skip_checkpoint = resumed;
        loop {
            self.sync(st);
            if let Some(cb) = checkpoint.as_deref_mut() {
                let every = self.opts.checkpoint_every;
                if every > 0 && st.newton % every == 0 && !skip_checkpoint {
                    cb(st);
                }
            }
            skip_checkpoint = false;
            let a = self.assess(st, &ev);
            if let Some(obs) = observer.as_deref_mut() {
                obs(&Progress {
                    iteration: st.newton,
                    outer: st.outer,
                    energy: ev.energy,
                    residual: a.res,
                    area_error: a.viol[0].abs(),
                    volume_error: a.viol.get(1).map_or(0.0, |c| c.abs()),
                    sigma: a.mu[0],
                    pressure: a.mu.get(1).copied().unwrap_or(0.0),
                    shift: st.shift,
                    step: st.last_step,
                    contacts: st.lambda.iter().filter(|&&l| l > 0.0).count(),
                    polishing: st.polish.is_some(),
                });
            }
            match self.decide(st, &ev, &a) {
                Action::Stop(status, reason) => return (status, reason, ev),
                Action::UpdateMultipliers => {
                    if let Some((status, reason)) = self.update_multipliers(st, &ev) {
                        return (status, reason, ev);
                    }
                    // The self-contact term's value and row forces depend on its
                    // multipliers (those of A and V are applied to stored values): evaluated
                    // again at the new ones.
                    if self.al.self_contact.is_some() {
                        self.sync(st);
                        let t = self.al.self_contact.as_ref().expect("checked");
                        ev.self_contact = Some(t.evaluate(&st.positions));
                    }
                }
                Action::Newton => match self.newton_step(st, &ev, &a) {
                    Ok(next) => ev = next,
                    Err((status, reason)) => return (status, reason, ev),
                },
            }
        }
    }

    /// The measures of the iterate: the optimality residual of the Lagrangian (contact
    /// forces included; in the normal step space its normal part, and in contact the
    /// translation part too), the constraint errors and the wall excess.
    pub(super) fn assess(&self, st: &RelaxState, ev: &Evaluation) -> Assessment {
        let al = &self.al;
        let mu = al.first_order_multipliers(ev);
        let viol = al.violations(ev);
        let g = al.gradient(ev);
        let x = &st.positions;
        let points = match self.contact {
            Some(set) => set.points(x),
            None => Vec::new(),
        };
        // Optimality residual of the Lagrangian, contact forces included.
        let mut gres = g.clone();
        if let Some(set) = self.contact {
            axpy(1.0, &set.force_gradient(&points, &st.lambda), &mut gres);
        }
        let outside = match self.contact {
            Some(set) => points.iter().map(|p| set.excess(*p)).fold(0.0f64, f64::max),
            None => 0.0,
        };
        let mass = lumped_areas(self.disc, x);
        let area_now = ev.values[0];
        let normals = step_normals(self.mesh, x, st.fixed_normals.as_deref()).into_owned();
        let confined = self.confined();
        // Without contact forces a confined shape is a free one: its translations are
        // near-zero modes of the normal step space too (Φ depends on a translation only
        // through the volume quadrature, and their normal traces only through the
        // tangential residual), pinned in the step and left out of the residual as for a
        // free vesicle. Unpinned, the weakly shifted Newton steps drifted along them until
        // the shape was pressed into the wall (level 6, (1.2, 0.8, e = 1): 1112 contacts
        // after 17 steps, and an active set that did not settle).
        let held = wall_holds(confined, &st.lambda);
        let modes = rigid_modes(x, self.axis, held);
        let e_ref = self.e_ref;
        let mut res_parts = [0.0, 0.0];
        let res = match self.opts.motion {
            Motion::Full => scaled_norm(&gres, &mass, area_now, e_ref),
            Motion::Normal => {
                let rn = split_norms(&gres, &normals, &modes, &mass, area_now, e_ref).0;
                if held {
                    let rt = translation_norm(&gres, area_now, e_ref);
                    res_parts = [rt, rn];
                    rn.hypot(rt)
                } else {
                    res_parts = [0.0, rn];
                    rn
                }
            }
        };
        let vmax = viol.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        let gap_violation = ev.self_contact.as_ref().map_or(0.0, |s| s.violation);
        Assessment {
            mu,
            viol,
            g,
            points,
            outside,
            mass,
            area_now,
            normals,
            modes,
            res,
            vmax,
            gap_violation,
            res_parts,
        }
    }

    /// The termination tests, in order: non-finite values, convergence, the inner
    /// tolerance ω (→ multiplier update), a frozen run (with the translation in the step
    /// space: it leaves the step space instead, [`TRANSLATION_FROZEN_STEPS`]; frozen without
    /// it while the net force dominates the residual: it comes back, [`TRANSLATION_RETURNS`]),
    /// the Newton step limit.
    pub(super) fn decide(&self, st: &mut RelaxState, ev: &Evaluation, a: &Assessment) -> Action {
        let opts = self.opts;
        let (res, vmax, outside) = (a.res, a.vmax, a.outside);
        if !res.is_finite() || !ev.energy.is_finite() {
            return Action::Stop(Status::NumericalError, RelaxReason::NonFinite);
        }
        if res <= opts.tolerance
            && vmax <= opts.constraint_tolerance
            && outside <= opts.wall_tolerance
            && a.gap_violation <= SELF_GAP_TOLERANCE
        {
            return Action::Stop(Status::Converged, RelaxReason::Converged);
        }
        if res <= st.omega && outside <= opts.wall_tolerance {
            return Action::UpdateMultipliers;
        }
        let frozen_now = st.frozen.observe(ev.energy, res);
        if st.last_translating && st.frozen.streak >= TRANSLATION_FROZEN_STEPS {
            // Frozen with t in the step space: the last steps go on without it.
            st.translation_off = true;
            st.frozen = FrozenDetector::new();
        } else if frozen_now
            && st.translation_off
            && a.res_parts[0] > TRANSLATION_RETURN_RATIO * a.res_parts[1]
            && st.translation_returns < TRANSLATION_RETURNS
        {
            // Frozen without t while the net force is what is left of the residual: the
            // normal steps cannot lower it, t comes back into the step space.
            st.translation_off = false;
            st.translation_returns += 1;
            st.frozen = FrozenDetector::new();
        } else if frozen_now {
            let contacts = st.lambda.iter().filter(|&&l| l > 0.0).count();
            let cause = match (st.polish.is_some(), st.last_floor) {
                (true, Some(fl)) if res <= 10.0 * fl => FrozenCause::RoundingFloor { floor: fl },
                (true, Some(fl)) => FrozenCause::Blocked { floor: fl },
                (true, None) => FrozenCause::FixedSet,
                (false, _) if !self.confined() => FrozenCause::NoWall,
                (false, _) if contacts == 0 => FrozenCause::NoContact,
                (false, _) => FrozenCause::Unsettled,
            };
            return Action::Stop(
                Status::Stalled,
                RelaxReason::Frozen {
                    residual: res,
                    constraint_error: vmax,
                    contacts,
                    cause,
                },
            );
        }
        if st.newton >= opts.max_iterations {
            return Action::Stop(
                Status::MaxIterations,
                RelaxReason::NewtonLimit {
                    iterations: st.newton,
                    residual: res,
                    constraint_error: vmax,
                    outside,
                },
            );
        }
        Action::Newton
    }

    /// `ν ← ν + ρ c`; `ρ ← min(10ρ, ρ_max)` when `max|c|` fell by less than a factor 4
    /// (and is above tolerance); `ω ← max(ω/100, tolerance)`. Stops after
    /// `max_outer_iterations` updates.
    pub(super) fn update_multipliers(
        &self,
        st: &mut RelaxState,
        ev: &Evaluation,
    ) -> Option<(Status, RelaxReason)> {
        let opts = self.opts;
        let viol = self.al.violations(ev);
        let vmax = viol.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        for (nu, c) in st.multipliers.iter_mut().zip(&viol) {
            *nu += st.penalty * c;
        }
        let prev_viol = st.prev_violation.unwrap_or(f64::INFINITY);
        if vmax > 0.25 * prev_viol && vmax > opts.constraint_tolerance {
            st.penalty = (st.penalty * 10.0).min(opts.penalty_max);
        }
        st.prev_violation = vmax.is_finite().then_some(vmax);
        // self-contact: π_p ← max(0, π_p + ρ c_p), ρ ← 10ρ when the gap violation fell by
        // less than a factor 4 (and is above its tolerance)
        if let (Some(t), Some(s)) = (&self.al.self_contact, &ev.self_contact) {
            st.self_multipliers = t.updated_multipliers(s);
            let prev = st.self_prev_violation.unwrap_or(f64::INFINITY);
            if s.violation > 0.25 * prev && s.violation > SELF_GAP_TOLERANCE {
                st.self_penalty = (st.self_penalty * 10.0).min(SELF_PENALTY_MAX / t.gap);
            }
            st.self_prev_violation = s.violation.is_finite().then_some(s.violation);
        }
        st.omega = (st.omega * 1e-2).max(opts.tolerance);
        st.outer += 1;
        if st.outer > opts.max_outer_iterations {
            return Some((
                Status::MaxIterations,
                RelaxReason::MultiplierLimit {
                    updates: st.outer,
                    constraint_error: vmax,
                },
            ));
        }
        None
    }
}
