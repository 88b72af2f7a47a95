//! One Newton step of the 3D solver on `Φ(x; ν, ρ)` (docs/conventions.md §3), advancing the
//! iterate [`RelaxState`].
//!
//! The model: `K = ∇²E + Σ μ_k ∇²Q_k + τ s I` (`s` = mean |diagonal|) on the step space —
//! all `3#V` coordinates ([`Motion::Full`]) or `Nᵀ K N` on normal displacements
//! ([`Motion::Normal`]; in contact with the rigid translation t as three more unknowns:
//! Φ does not depend on t, the contacts do, so at a stationary point the wall forces add
//! up to zero) — plus the rank-m part `ρ C Cᵀ` and stiff pins `10³ s q qᵀ` on the normal
//! traces q of the rigid modes. The shift is the Hessian of a proximal term
//! `(τ s/2)|x − x_k|²` re-centred at every iterate: it changes the step, never the
//! stationary point. `τ` is raised ×3 while the model is not convex, ×10 after a failed
//! line search (or an ascent direction), and lowered ÷5 after each full step, down to
//! `shift_min`; beyond `shift_max` the run has stalled.
//!
//! In the container ([`ConstraintSet`]) the step is the active-set Newton step of
//! [`super::active_set`] on the fixed contact set (`polish`), else on Clarabel's working
//! set; points that block the step join the set; the line search ([`super::line_search`])
//! descends on `Φ + Σ λ_k c_k`.

use super::active_set::{
    accept_contacts, blocking, identify_contacts, polish_step, pushed_out, ContactStep,
    CANDIDATE_BAND,
};
use super::driver::{Assessment, Problem};
use super::kkt::{model_step, StepFailure};
use super::line_search::backtrack;
use super::normal_space::{
    normal_part, normal_traces, translation_part, ExtendedPattern, NormalPattern, NormalTurning,
};
use super::residual::rounding_bound;
use super::result::{RelaxReason, Stage};
use super::state::RelaxState;
use super::vecops::{axpy, dotv, project_out};
use super::Motion;
use crate::model::Status;
use crate::solve::augmented::Evaluation;
use crate::solve::constraint::ConstraintSet;
use crate::solve::linalg::ShiftedCholesky;
use crate::timing::timed;

/// The scaled optimality residual below which a step on a fixed contact set includes the
/// turning of the normals (see [`Problem::newton_step`]).
const TURN_RESIDUAL: f64 = 1e-3;

/// The fraction of the gap d below which the collision check of a step stops it: a
/// PHR iterate may violate d a little, never by this much, and never crosses.
const SELF_CCD_FRACTION: f64 = 0.25;

impl Problem<'_> {
    /// One Newton step from `st` (measured by `a`, evaluated in `ev`): the new evaluation,
    /// or how the run ends (no descent step up to the largest shift; a breakdown).
    pub(super) fn newton_step(
        &mut self,
        st: &mut RelaxState,
        ev: &Evaluation,
        a: &Assessment,
    ) -> Result<Evaluation, (Status, RelaxReason)> {
        let breakdown = |stage: Stage, e: crate::error::Error| {
            (
                Status::NumericalError,
                RelaxReason::Breakdown {
                    stage,
                    message: e.to_string(),
                },
            )
        };
        let opts = self.opts;
        let confined = self.confined();
        let set: Option<&dyn ConstraintSet> = self.contact;
        let nv = st.positions.len();
        let (mu, g, points, mass, normals, modes) =
            (&a.mu, &a.g, &a.points, &a.mass, &a.normals, &a.modes);
        let (res, vmax, area_now) = (a.res, a.vmax, a.area_now);
        let al = &self.al;
        let mut h = al
            .sparse_hessian(&st.positions, mu, self.pattern)
            .map_err(|e| breakdown(Stage::Hessian, e))?;
        st.last_floor = Some(rounding_bound(
            &h,
            self.mesh,
            &st.positions,
            mass,
            area_now,
            self.e_ref,
        ));
        let factors = &mut *self.factors;
        let scale = factors.chol.mean_diagonal(&h).max(f64::MIN_POSITIVE);
        // The normal step space; in the container with the rigid translation t as three
        // more unknowns (u_{#V..#V+3}). Only with contact forces (λ > 0 from the last
        // step): without them t is a zero mode of Φ but for the volume quadrature's
        // ∂V_h/∂t (~1e-9 at 2562 vertices), which would push the shape along t into the
        // wall; a contact-free shape keeps its place (t pinned).
        let translating = confined && !st.translation_off && st.lambda.iter().any(|&l| l > 0.0);
        st.last_translating = translating;
        if translating && factors.translated.is_none() {
            // built once per mesh, at the first step in contact
            let pat = NormalPattern::with_translation(self.pattern.symbolic())
                .map_err(|e| breakdown(Stage::Analysis, e))?;
            let chol =
                ShiftedCholesky::new(&pat.symbolic).map_err(|e| breakdown(Stage::Analysis, e))?;
            factors.translated = Some((pat, chol));
        }
        let (npat, mut nchol) = match factors.translated.as_mut() {
            Some((p, c)) if translating => (&*p, c),
            _ => (self.normal, &mut factors.chol_normal),
        };
        let mut hn = match opts.motion {
            Motion::Normal => Some(npat.reduce(&h, normals)),
            Motion::Full => None,
        };
        let scale_n = hn
            .as_ref()
            .map_or(scale, |m| nchol.mean_diagonal(m).max(f64::MIN_POSITIVE));
        let maps: Vec<Vec<(usize, [f64; 3])>> = match set {
            Some(set) => (0..nv)
                .map(|k| {
                    let mut m = set.normal_map(k, normals);
                    if translating {
                        m.extend([
                            (nv, [1.0, 0.0, 0.0]),
                            (nv + 1, [0.0, 1.0, 0.0]),
                            (nv + 2, [0.0, 0.0, 1.0]),
                        ]);
                    }
                    m
                })
                .collect(),
            None => Vec::new(),
        };
        if let (Some(hn), Some(active), Some(set)) = (hn.as_mut(), st.polish.as_ref(), set) {
            // The curvature of the active contacts: Σ λ_k V_kᵀ ∇²c_k V_k.
            for &k in active {
                set.add_curvature(hn, &maps[k], st.lambda[k]);
            }
        }
        // Self-contact (solve::self_term): ∇²S in the normal space couples the stencils of
        // two sheets, outside the base pattern; the step then works on the pattern extended
        // by those couplings (its analysis redone only when a new coupling appears).
        let self_entries: Vec<(usize, usize, f64)> = match (
            hn.as_ref(),
            al.self_contact.as_ref(),
            ev.self_contact.as_ref(),
        ) {
            (Some(_), Some(t), Some(s)) => {
                let mut e = Vec::new();
                t.for_each_normal_hessian(s, normals, |i, j, v| {
                    if i >= j {
                        e.push((i, j, v));
                    }
                });
                e
            }
            _ => Vec::new(),
        };
        if !self_entries.is_empty() {
            let base = hn.take().expect("normal steps");
            let mut pairs: Vec<(usize, usize)> = self_entries.iter().map(|e| (e.0, e.1)).collect();
            pairs.sort_unstable();
            pairs.dedup();
            if !factors
                .extended
                .as_ref()
                .is_some_and(|e| e.covers(base.symbolic(), &pairs))
            {
                let built = timed("self-contact analysis", || {
                    ExtendedPattern::build(base.symbolic(), &pairs, factors.extended.as_ref())
                })
                .map_err(|e| breakdown(Stage::Analysis, e))?;
                factors.extended = Some(built);
            }
            let ext = factors.extended.as_mut().expect("built above");
            hn = Some(ext.assemble(&base, &self_entries));
            nchol = &mut ext.chol;
        }
        // On a fixed contact set and close to the solution (scaled residual ≤
        // TURN_RESIDUAL): the turning of the normals under the step, contracted with the
        // Lagrangian's gradient ∇Φ + Σ λ_k ∇c_k (normal_space::NormalTurning). It turns the
        // linear end phase of a wide contact into Newton's quadratic one; far from the
        // solution, where the contact set is still being found, the symmetric model's path
        // is kept.
        let near = res <= TURN_RESIDUAL;
        let turning = match (
            set,
            st.polish.is_some() && near,
            opts.motion,
            &st.fixed_normals,
        ) {
            (Some(set), true, Motion::Normal, None) => {
                let mut gl = set.force_gradient(points, &st.lambda);
                axpy(1.0, g, &mut gl);
                let op = NormalTurning::new(self.mesh, &st.positions, normals, &gl);
                Some(move |u: &[f64]| op.apply(u))
            }
            _ => None,
        };
        let cols = al.constraint_columns(ev);
        let mut gp = g.clone();
        if !confined {
            project_out(modes, &mut gp);
        }
        let phi0 = al.phi(ev);
        let mut accepted = None;
        // This iteration's Clarabel working set, and points added to it because they
        // blocked the step.
        let mut cone_ws: Option<Vec<usize>> = None;
        let mut extra: Vec<usize> = Vec::new();
        let mut passes = 0usize;
        // The step's gradient without the components along the rigid motions' normal
        // traces (below) until that step is not a descent direction of Φ; then with them
        // (on a contact set the traces are equalities of the active-set step, so there it
        // changes only Clarabel's working set, not the step on a given set).
        let mut raw_gradient = false;
        // Self-contact rows that are not pressed at x but that the model step pressed
        // (`entering`, indices into the evaluation's rows): the step is recomputed with
        // each such row's quadratic in the model (below). Found anew whenever the shift or
        // the contact model changes: a row that the shorter step does not reach must not
        // pull it to its kink.
        let mut entering: Vec<usize> = Vec::new();
        let mut entering_for = (st.shift, st.polish.is_some());
        while accepted.is_none() {
            if (st.shift, st.polish.is_some()) != entering_for {
                entering.clear();
                entering_for = (st.shift, st.polish.is_some());
            }
            if st.shift > opts.shift_max {
                return Err((
                    Status::Stalled,
                    RelaxReason::NoDescent {
                        shift_max: opts.shift_max,
                        residual: res,
                        constraint_error: vmax,
                    },
                ));
            }
            let shift = st.shift;
            st.factorizations += 1;
            let mut contact_step: Option<ContactStep> = None;
            let step = match opts.motion {
                Motion::Full => {
                    let wc: Vec<(Vec<f64>, f64)> =
                        cols.iter().map(|c| (c.clone(), al.penalty)).collect();
                    model_step(
                        &mut factors.chol,
                        &mut h,
                        shift * scale,
                        &gp,
                        &wc,
                        &[],
                        None,
                    )
                    .map(|r| r.0)
                }
                Motion::Normal => {
                    let hn = hn.as_mut().expect("reduced Hessian");
                    // (N, 1⊗I)ᵀ v in the container (the translation's part Σ_i v_i)
                    let red = |v: &[f64]| {
                        let mut r = normal_part(v, normals);
                        if translating {
                            r.extend(translation_part(v));
                        }
                        r
                    };
                    let mut wc: Vec<(Vec<f64>, f64)> =
                        cols.iter().map(|c| (red(c), al.penalty)).collect();
                    // Pin the normal parts of the rigid motions (near-zero modes of
                    // Nᵀ H N) with a stiff rank-one term each, and take their components
                    // out of the step's gradient, as out of the residual
                    // (`residual::split_norms`). A normal trace is a rigid motion only up
                    // to a tangential reparametrisation, which the discrete energy feels:
                    // an up–down asymmetric shape has a gradient along the axial
                    // translation's trace (4.4e-2 for the free (1.2, 0.8, e = 1)
                    // stomatocyte at level 3), and with it in the gradient every step
                    // drifted by γ/(10³ s) along the pinned trace and regenerated a residual
                    // of 5e-8 in the other directions (300 steps, not converged).
                    // On a contact set the traces are also equalities `qᵀu = 0` of the
                    // active-set step (`pins`): the pin alone balances what the contact
                    // forces contribute along q, `qᵀGλ` (the gradient's part is projected
                    // out, theirs is not), by a step `qᵀGλ/(10³ s)` along q at every
                    // iteration — a constant drift that never converged (the growth path
                    // to (1.5, 0.7) at (0.7673, 0.6062, e = 0), level 3: 3000 steps at
                    // residual 4.5e-8, Φ falling by 2.4e-8 per step; with the equalities
                    // converged in 453).
                    let mut gr = red(&gp);
                    let mut pins: Vec<Vec<f64>> = Vec::new();
                    for mut q in normal_traces(modes, normals) {
                        if translating {
                            q.extend([0.0; 3]);
                        }
                        if !raw_gradient {
                            let a = dotv(&q, &gr);
                            axpy(-a, &q, &mut gr);
                        }
                        wc.push((q.clone(), 1e3 * scale_n));
                        pins.push(q);
                    }
                    // An entering self-contact row k: the PHR term's quadratic piece
                    // (a_k ρ/2)(c̃_k + ∇c_k·d)², c̃_k = c_k + π_k/ρ < 0, in the model (its
                    // gradient a_k ρ c̃_k ∇c_k and curvature a_k ρ ∇c_k ∇c_kᵀ), as the
                    // row is once the step presses it: without it the model does not see
                    // a row until it is pressed, and every step ran into the other sheet
                    // and was cut back to the row's kink (a pair of convex sheets held at
                    // 1.00001 d, the inner minimisation stalled).
                    if let (Some(t), Some(s)) = (al.self_contact.as_ref(), ev.self_contact.as_ref())
                    {
                        for (full, w, ct) in t.entering_pieces(s, &entering, nv) {
                            let q = red(&full);
                            axpy(w * ct, &q, &mut gr);
                            wc.push((q, w));
                        }
                    }
                    let reduced = match set {
                        None => model_step(&mut *nchol, hn, shift * scale_n, &gr, &wc, &[], None)
                            .map(|r| r.0),
                        Some(set) => {
                            let cands: Vec<usize> = (0..nv)
                                .filter(|&k| st.forced[k] || set.near(points[k], CANDIDATE_BAND))
                                .collect();
                            let r = match st.polish.as_ref() {
                                Some(active) => polish_step(
                                    set,
                                    &mut *nchol,
                                    hn,
                                    shift * scale_n,
                                    &gr,
                                    &wc,
                                    &pins,
                                    active,
                                    &maps,
                                    points,
                                    true,
                                    turning.as_ref().map(|t| t as &dyn Fn(&[f64]) -> Vec<f64>),
                                ),
                                None => {
                                    if cone_ws.is_none() && !cands.is_empty() {
                                        st.cone_steps += 1;
                                        cone_ws = Some(identify_contacts(
                                            set,
                                            &mut *nchol,
                                            hn,
                                            &mut st.cone_shift,
                                            scale_n,
                                            &gr,
                                            &wc,
                                            &cands,
                                            &maps,
                                            points,
                                            opts.contact_solver,
                                        ));
                                    }
                                    let mut working = cone_ws.clone().unwrap_or_default();
                                    working.extend(extra.iter().copied());
                                    working.sort_unstable();
                                    working.dedup();
                                    polish_step(
                                        set,
                                        &mut *nchol,
                                        hn,
                                        shift * scale_n,
                                        &gr,
                                        &wc,
                                        &pins,
                                        &working,
                                        &maps,
                                        points,
                                        false,
                                        None,
                                    )
                                }
                            };
                            r.map(|s| {
                                let u = s.u.clone();
                                contact_step = Some(s);
                                u
                            })
                        }
                    };
                    reduced.map(|u| {
                        let t = if translating {
                            [u[nv], u[nv + 1], u[nv + 2]]
                        } else {
                            [0.0; 3]
                        };
                        let mut d = vec![0.0; 3 * nv];
                        for (i, ui) in u.iter().take(nv).enumerate() {
                            for c in 0..3 {
                                d[3 * i + c] = ui * normals[i][c] + t[c];
                            }
                        }
                        d
                    })
                }
            };
            let mut d = match step {
                Ok(d) => d,
                Err(StepFailure::NotConvex) => {
                    // Not positive definite: raise the shift gently, so that it stays
                    // close to the smallest one that works (long steps along the weakly
                    // concave soft modes).
                    st.shift = (shift * 3.0).max(1e-8);
                    continue;
                }
            };
            if !confined {
                project_out(modes, &mut d);
            }
            if let (Some(t), Some(s), Motion::Normal) = (
                al.self_contact.as_ref(),
                ev.self_contact.as_ref(),
                opts.motion,
            ) {
                let new = t.entering(s, &d, &entering);
                if !new.is_empty() {
                    crate::axisym::trace(|| {
                        format!(
                            "relax: {} self-contact rows enter under the step; recomputed with them",
                            new.len()
                        )
                    });
                    entering.extend(new);
                    continue;
                }
            }
            let mut gd = dotv(&gp, &d);
            // Contact steps descend on the merit Φ + Σ λ_k c_k (λ of the step).
            let merit_lambda: Vec<(usize, f64)> = match &contact_step {
                Some(s) => s
                    .active
                    .iter()
                    .copied()
                    .zip(s.lambda.iter().copied())
                    .collect(),
                None => Vec::new(),
            };
            if let (Some(s), Some(set)) = (&contact_step, set) {
                for &(k, l) in &merit_lambda {
                    let bu = set.step_gradient(&maps[k], points[k]);
                    gd += l * bu.iter().map(|&(j, b)| b * s.u[j]).sum::<f64>();
                }
            }
            let merit = |xt: &[[f64; 3]], p: f64| -> f64 {
                let Some(set) = set.filter(|_| !merit_lambda.is_empty()) else {
                    return p;
                };
                let pts = set.points(xt);
                p + merit_lambda
                    .iter()
                    .map(|&(k, l)| l * set.value(pts[k]))
                    .sum::<f64>()
            };
            let m0 = merit(&st.positions, phi0);
            if gd.is_nan() || gd >= 0.0 {
                crate::axisym::trace(|| {
                    format!(
                        "relax: the model step is not a descent direction (gd = {gd:.3e}, \
                         polish {}, shift {shift:.2e})",
                        st.polish.is_some()
                    )
                });
                if !raw_gradient && opts.motion == Motion::Normal {
                    raw_gradient = true;
                    continue;
                }
                if st.polish.is_some() {
                    st.polish = None;
                } else {
                    st.shift = (shift * 10.0).max(1e-8);
                }
                continue;
            }
            let dmax = (0..nv)
                .map(|i| (d[3 * i].powi(2) + d[3 * i + 1].powi(2) + d[3 * i + 2].powi(2)).sqrt())
                .fold(0.0f64, f64::max);
            let mut alpha = (opts.max_step * self.length / dmax).min(1.0);
            // No crossing: the continuous collision check of the whole proxy along the step
            // (every distinct pair keeps at least SELF_CCD_FRACTION of the gap, or half
            // its present distance).
            if let Some(t) = al.self_contact.as_ref() {
                let dx: Vec<[f64; 3]> = d.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
                let lim = timed("self-contact step limit", || {
                    t.set
                        .max_step(&st.positions, &dx, SELF_CCD_FRACTION * t.gap)
                });
                alpha = alpha.min(lim.alpha);
                if lim.alpha < 1e-4 {
                    crate::axisym::trace(|| {
                        format!(
                            "relax: the collision check limits the step to α = {:.3e} (pair {:?})",
                            lim.alpha, lim.pair
                        )
                    });
                }
            }
            let alpha_cap = alpha;
            // Free points that would leave the container block the step.
            let mut blockers: Vec<usize> = Vec::new();
            if let (Some(s), Some(set)) = (contact_step.as_ref(), set) {
                let mut act = vec![false; nv];
                s.active.iter().for_each(|&k| act[k] = true);
                (alpha, blockers) = blocking(set, s, &act, &maps, points, alpha);
                if !blockers.is_empty() && s.polish && alpha < 0.5 * alpha_cap {
                    // Free points reach the wall early: the contact set changes much,
                    // Clarabel's job.
                    st.polish = None;
                    continue;
                }
                if !blockers.is_empty() && alpha < 0.5 * alpha_cap && passes < 5 {
                    // Blocked early: every point the full step would push out joins the
                    // working set (the fixed set's, if the step was on it and only
                    // released contacts).
                    passes += 1;
                    let before = extra.len();
                    extra.extend(pushed_out(set, s, &act, &maps, points, alpha_cap));
                    if let Some(fixed) = st.polish.as_mut() {
                        fixed.extend(extra.drain(before..));
                        fixed.sort_unstable();
                        fixed.dedup();
                    }
                    continue;
                }
            }
            let alpha_full = alpha;
            let (found, halved) = backtrack(
                al,
                &st.positions,
                &st.positions_lo,
                &d,
                alpha,
                phi0,
                m0,
                gd,
                merit,
            );
            accepted = found;
            if halved {
                blockers.clear();
            }
            if let Some(acc) = accepted.as_ref() {
                alpha = acc.2;
            }
            crate::axisym::trace(|| {
                let tiny = gd.abs() <= 1e-12 * phi0.abs().max(1.0);
                format!(
                    "relax: line search gd = {gd:.3e}, Φ = {phi0:.15e}, tiny = {tiny}, \
                     α_full = {alpha_full:.3e}, accepted α = {:?}; step multipliers: \
                     {} active, {} negative (min {:.3e}), polish {}, shift {shift:.2e}, max |d| {dmax:.2e}, penalty {:.1e}, scale_n {scale_n:.3e}, translating {translating}",
                    accepted.as_ref().map(|a| a.2),
                    contact_step.as_ref().map_or(0, |s| s.lambda.len()),
                    contact_step
                        .as_ref()
                        .map_or(0, |s| s.lambda.iter().filter(|&&l| l < 0.0).count()),
                    contact_step
                        .as_ref()
                        .map_or(0.0, |s| s.lambda.iter().cloned().fold(0.0, f64::min)),
                    contact_step.as_ref().is_some_and(|s| s.polish),
                    al.penalty,
                )
            });
            if accepted.is_none() {
                if st.polish.is_some() {
                    // The active-set model failed: back to Clarabel.
                    st.polish = None;
                } else {
                    st.shift = (shift * 10.0).max(1e-8);
                }
                continue;
            }
            if let Some(s) = contact_step {
                accept_contacts(
                    s,
                    alpha,
                    alpha_full,
                    &blockers,
                    &mut st.lambda,
                    &mut st.polish,
                    &mut st.forced,
                    &mut st.polish_steps,
                );
            }
        }
        let (xt, xt_lo, alpha) = accepted.expect("loop exits with a step");
        st.positions = xt;
        st.positions_lo = xt_lo;
        let ev = al
            .evaluate_split(&st.positions, Some(&st.positions_lo))
            .map_err(|e| breakdown(Stage::Evaluation, e))?;
        st.newton += 1;
        st.last_step = alpha;
        if alpha >= 1.0 {
            st.shift = (st.shift / 5.0).max(opts.shift_min);
        }
        Ok(ev)
    }
}
