//! Method (i): axisymmetric shapes from the Hamiltonian shape equations (docs/conventions.md §2).
//!
//! [`solve`] is the one-off entry point: for a confined vesicle it discovers the contact set
//! (a coarse discretised minimisation with the wall as an inequality, [`discrete`]), polishes
//! candidate topologies by multiple shooting ([`shoot`]) and returns the lowest-energy
//! *valid* non-adhesive equilibrium — reactions ≥ 0, inside the container, not crossing
//! itself — with every other stationary state it found and why it is invalid. With
//! [`ContactMode::Cap`] it solves the paper's single-cap family instead, whatever the sign
//! of the wall reaction, and reports the reactions.
//!
//! A cold solve runs an ordered list of strategies (`Strategy`): contact-set discovery
//! first, then (confined, while nothing valid is found) continuation from anchor fields and
//! growing the free shape into the container; the solver's own solves inside a strategy run
//! discovery only. Layers, each using only those below it: this module (the cold solve) →
//! [`continuation`] (paths in e, a, v, size, with topology switches) → [`solution`] (one
//! shooting solve on a topology, judged by [`validity`]) → [`shoot`], [`discover`],
//! [`discrete`] → [`ode`], [`dual`].
// Numerical kernels below index several arrays in lock-step; index loops read closer to the
// formulas than iterator chains.
#![allow(clippy::needless_range_loop)]

pub mod branch;
pub mod continuation;
pub mod discover;
pub mod discrete;
pub mod dual;
pub mod gap;
pub mod ode;
pub mod shoot;
pub mod solution;
pub mod sphere;
pub(crate) mod trace;
pub mod validity;

pub use solution::{
    AxisymOptions, AxisymSolution, Branch, Candidate, ContactMode, DiscreteSelfContact,
};

use crate::error::{Error, Result};
use crate::model::{Confinement, Params, Status};
use discrete::{shapes, DiscreteProfile, N_COARSE};
use shoot::{Layout, NewtonStatus, Targets, Topology};
use solution::{clipped_attempts, discrete_min, polish, rediscover, short_options};
use std::collections::VecDeque;
pub(crate) use trace::trace;

/// A candidate of a cold solve: topology, seed θ_ext, clipping depth, and whether it is a
/// generic fallback rather than read off the discrete profile.
type Attempt = (Topology, Vec<f64>, usize, bool);
/// Rounds of "converged outside the container → clip onto the wall → read off again".
const MAX_CLIP_DEPTH: usize = 3;

/// Starting polyline for a branch, sized for reduced area `a` and volume `v`.
fn initial_shape(branch: Branch, a: f64, v: f64, confined: bool) -> Vec<[f64; 2]> {
    let r_a = a.sqrt();
    let vr = (v / a.powf(1.5)).clamp(0.05, 1.0);
    match branch {
        Branch::Stomatocyte => {
            // outer sphere ≈ 0.97 of a reference size, inner sphere with the rest of the area;
            // for a free vesicle the construction is made at reference area 1.2 and scaled
            let scale = if confined { 1.0 } else { (a / 1.2).sqrt() };
            let a_ref = a / (scale * scale);
            let v_ref = v / scale.powi(3);
            // outer radius such that the two spheres hold the volume: r_o³ − r_i³ = v with
            // r_o² + r_i² = a (bisection on [0.5, 0.97]; the top end when v is too large)
            let vol = |ro: f64| ro.powi(3) - (a_ref - ro * ro).max(0.0).powf(1.5);
            let (mut lo, mut hi) = (0.5f64.min(a_ref.sqrt() * 0.7), 0.97f64.min(a_ref.sqrt()));
            let ro = if vol(hi) <= v_ref {
                hi
            } else {
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if vol(mid) < v_ref {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                0.5 * (lo + hi)
            };
            let ri = (a_ref - ro * ro).max(0.02 * a_ref).sqrt();
            shapes::stomatocyte(ro, ri)
                .into_iter()
                .map(|q| [q[0] * scale, q[1] * scale])
                .collect()
        }
        Branch::Prolate => {
            // aspect from the reduced volume (crude): c/b = vr^{-1.5}
            let k = vr.powf(-1.5);
            let b = r_a / k.powf(1.0 / 3.0) * 0.9;
            let mut pts = shapes::ellipsoid(b, b * k);
            if confined {
                let m = pts
                    .iter()
                    .map(|p| (p[0] * p[0] + p[1] * p[1]).sqrt())
                    .fold(0.0, f64::max);
                for q in pts.iter_mut() {
                    q[0] *= 0.97 / m;
                    q[1] *= 0.97 / m;
                }
            }
            pts
        }
        Branch::Oblate => {
            let k = vr.powf(1.5).max(0.25);
            let b = r_a / k.powf(1.0 / 3.0) * 0.9;
            shapes::ellipsoid(b, b * k)
        }
    }
}

/// A stage of a solve, tried in order (see [`COLD_SOLVE`]); every stage after the first
/// but [`Strategy::FromLowerVolume`] runs only while no valid state has been found, and
/// only where it applies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Strategy {
    /// Contact-set discovery: the discrete minimiser's read-off topology, its neighbours,
    /// what clipping their outside-the-container states suggests, and the generic
    /// fallbacks (single cap, no contact), each polished by shooting ([`discover_states`]);
    /// for a free vesicle, every branch from its starting shape.
    Discover,
    /// Confined, [`ContactMode::Auto`], v > [`NEAR_FULL_VOLUME`], also when a valid state
    /// is known: continuation in v from the state solved at v = [`NEAR_FULL_VOLUME`]
    /// ([`from_lower_volume`]). Near v = 1 the free part shrinks (at a = 1 a dimple of
    /// polar radius ≈ 0.8 δ^{1/4}, δ = 1 − v: docs/near-sphere.md) below what the coarse
    /// discrete profile resolves, and discovery reads off a higher state (at (1, 0.999): two
    /// polar dimples, E = 27.452, against one, E = 26.770).
    FromLowerVolume,
    /// Confined, [`ContactMode::Auto`], e ≠ 0: continuation in e from a solved anchor
    /// (e = 0, then e = ±10 on the same side) with topology switches, and rediscovery where
    /// it stops ([`from_anchors`]).
    FromAnchors,
    /// Confined, [`ContactMode::Auto`]: the free shapes grown into the container by
    /// continuation in their size ([`grow_into_container`]).
    GrowIntoContainer,
    /// Confined, [`ContactMode::Auto`], nothing valid found: the discrete minimiser with
    /// the self-contact gap d as an inequality ([`discovery_profile`] with the gap); when
    /// its state is in self-contact, that is the reason reported ([`Status::SelfContact`]:
    /// method (i) has no self-contact topology to shoot on); otherwise it is refined
    /// ([`refined_states`]: a coarse neck is limited to about h/2) and seeds shooting once
    /// more.
    SelfContact,
}

/// The stages of a cold solve ([`solve`]).
const COLD_SOLVE: &[Strategy] = &[
    Strategy::Discover,
    Strategy::FromLowerVolume,
    Strategy::FromAnchors,
    Strategy::GrowIntoContainer,
    Strategy::SelfContact,
];

/// The stages of the solver's own solves inside a stage (anchors, the free shapes to grow,
/// the container shape that seeds a free stomatocyte): discovery only, so that a cold solve
/// stays bounded.
const INNER_SOLVE: &[Strategy] = &[Strategy::Discover];

/// A cold solve that found no stationary state to report. An outcome of the search, not a
/// problem of the input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NotFound {
    /// No candidate contact set (or branch) could be started.
    NoCandidate,
    /// [`ContactMode::Cap`]: Newton found no single-cap state at e = 0 from any start
    /// angle, so the family cannot be continued to the target.
    CapFamilyNotStarted,
    /// [`ContactMode::Cap`]: the state reached on the family could not be evaluated (the
    /// profile's integration failed).
    EvaluationFailed,
}

impl std::fmt::Display for NotFound {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NotFound::NoCandidate => {
                "no stationary state could be started from any candidate contact set"
            }
            NotFound::CapFamilyNotStarted => "the single-cap family could not be started at e = 0",
            NotFound::EvaluationFailed => "evaluation failed",
        })
    }
}

/// What a cold solve found: the state picked (valid or not, see its `status`), or
/// [`NotFound`].
pub type Found = std::result::Result<AxisymSolution, NotFound>;

/// Solves for an axisymmetric equilibrium at `p` (docs/conventions.md §2). Free vesicles
/// need a volume here (the free-volume problem is the sphere).
///
/// `Err` for bad input only; `Ok(Err(NotFound))` when the search found no stationary state.
pub fn solve(p: &Params, opts: &AxisymOptions) -> Result<Found> {
    solve_with(p, opts, COLD_SOLVE, &mut |_| {})
}

/// [`solve`], telling `stage` which stage of the cold solve begins (the strategy, and for
/// a free vesicle the branch), e.g. for progress lines on a solve that takes seconds.
pub fn solve_observed(
    p: &Params,
    opts: &AxisymOptions,
    stage: &mut dyn FnMut(&str),
) -> Result<Found> {
    solve_with(p, opts, COLD_SOLVE, stage)
}

/// [`solve`] by the stages `strategies`, in order: every stationary state found is a
/// candidate; the lowest-energy valid one is returned.
fn solve_with(
    p: &Params,
    opts: &AxisymOptions,
    strategies: &[Strategy],
    stage: &mut dyn FnMut(&str),
) -> Result<Found> {
    let v = p.volume.ok_or_else(|| {
        Error::Infeasible("the axisymmetric solver needs a volume (--volume)".into())
    })?;
    // reduced volume 1: the sphere is the only feasible shape (any contact model, any branch
    // label is moot: the near-sphere branches meet there)
    if sphere::is_sphere(p) {
        let mut s = sphere::sphere_state(p);
        s.gap_d = opts.gap;
        s.gap = solution::samples_gap(&s.eval, opts.gap);
        return Ok(Ok(s));
    }
    let confined = p.confinement == Confinement::Confined;
    if confined && opts.contact == ContactMode::Cap {
        stage("method (i): the single-cap family (continuation in e)");
        return solve_cap(p, opts, strategies);
    }
    let auto = confined && opts.contact == ContactMode::Auto;
    let mut cands: Vec<AxisymSolution> = Vec::new();
    // the discrete minimiser's self-contact state and what shooting on it found
    let mut self_contact: Option<(DiscreteSelfContact, String)> = None;
    for &strategy in strategies {
        let found_valid = cands.iter().any(|s| s.status.is_valid());
        match strategy {
            Strategy::Discover => discover_states(p, v, opts, &mut cands, stage),
            Strategy::FromLowerVolume if auto && v > NEAR_FULL_VOLUME => {
                stage(&format!(
                    "method (i): continuation in v from v = {NEAR_FULL_VOLUME}"
                ));
                cands.extend(from_lower_volume(p, opts));
            }
            Strategy::FromAnchors if auto && p.field != 0.0 && !found_valid => {
                stage("method (i): continuation in e from the anchors e = 0, ±10");
                cands.extend(from_anchors(p, opts));
            }
            Strategy::GrowIntoContainer if auto && !found_valid => {
                stage("method (i): growing the free shapes into the container");
                cands.extend(grow_into_container(p, opts));
            }
            Strategy::SelfContact if auto && !found_valid => {
                stage("method (i): the discrete minimiser with the self-contact gap");
                let dp = discovery_profile(p, v, Some(opts.gap));
                let sc = DiscreteSelfContact::of(&dp);
                trace(|| {
                    format!(
                        "e = {}: discrete minimiser with the gap d = {}: E = {:.6}, {} \
                         self-contact zone(s) {}",
                        p.field,
                        opts.gap,
                        sc.energy,
                        sc.zones.len(),
                        sc.describe()
                    )
                });
                if !sc.zones.is_empty() {
                    stage("method (i): shooting on the self-contact pairs");
                    let (found, tried) = self_contact_states(p, &dp, opts);
                    cands.extend(found);
                    self_contact = Some((sc, tried));
                } else {
                    // no self-contact at 64 segments: the coarse profile's necks are limited
                    // to about h/2, and a neck on the wall there may open once resolved;
                    // refined, its read-off topologies seed shooting once more
                    stage("method (i): the discrete minimiser refined (128 segments)");
                    cands.extend(refined_states(p, &dp, opts));
                }
            }
            Strategy::FromLowerVolume
            | Strategy::FromAnchors
            | Strategy::GrowIntoContainer
            | Strategy::SelfContact => {}
        }
    }
    let candidates: Vec<Candidate> = cands
        .iter()
        .map(|s| Candidate {
            topology: s.topology.clone(),
            branch: s.branch,
            energy: s.eval.energy,
            status: s.status,
            reason: s.reason.clone(),
            residual: s.residual,
        })
        .collect();
    // the lowest-energy valid state; else the lowest-energy one with max |R| < 1e-6; else
    // the first
    let pick = cands
        .iter()
        .enumerate()
        .filter(|(_, s)| s.status.is_valid())
        .min_by(|a, b| a.1.eval.energy.total_cmp(&b.1.eval.energy))
        .map(|(i, _)| i)
        .or_else(|| {
            cands
                .iter()
                .enumerate()
                .filter(|(_, s)| s.residual < 1e-6)
                .min_by(|a, b| a.1.eval.energy.total_cmp(&b.1.eval.energy))
                .map(|(i, _)| i)
        })
        .or(if cands.is_empty() { None } else { Some(0) });
    match pick {
        Some(i) => {
            let mut s = cands.swap_remove(i);
            s.candidates = candidates;
            if let Some((sc, tried)) = self_contact.filter(|_| !s.status.is_valid()) {
                s.reason = format!(
                    "self_contact: no valid equilibrium found (the state shown: {}); the \
                     discrete minimiser with the gap d = {} ends in self-contact ({}); \
                     shooting on its ring contacts: {tried}",
                    if s.reason.is_empty() {
                        format!("{:?}", s.status)
                    } else {
                        s.reason.clone()
                    },
                    sc.gap,
                    sc.describe()
                );
                s.status = Status::SelfContact;
                s.discrete_self_contact = Some(sc);
            }
            Ok(Ok(s))
        }
        None => Ok(Err(NotFound::NoCandidate)),
    }
}

/// [`Strategy::Discover`]: the stationary states polished from the discrete minimiser's
/// shapes at `p` (volume `v`), appended to `cands`. Free: every branch (or the one asked
/// for) from its starting shape, a stomatocyte from a container shape first. Confined: the
/// attempts below, in order.
fn discover_states(
    p: &Params,
    v: f64,
    opts: &AxisymOptions,
    cands: &mut Vec<AxisymSolution>,
    stage: &mut dyn FnMut(&str),
) {
    if p.confinement != Confinement::Confined {
        let branches = match opts.branch {
            Some(b) => vec![b],
            None => vec![Branch::Prolate, Branch::Oblate, Branch::Stomatocyte],
        };
        for b in branches {
            stage(&format!(
                "method (i): the free {} branch",
                format!("{b:?}").to_lowercase()
            ));
            let t0 = std::time::Instant::now();
            let s = free_branch(p, v, b, opts, stage);
            trace(|| {
                format!(
                    "free {b:?} branch: {} in {:.3} s",
                    s.as_ref().map_or("nothing found".into(), |s| format!(
                        "{:?}, E = {:.8}{}",
                        s.status,
                        s.eval.energy,
                        if s.reason.is_empty() {
                            String::new()
                        } else {
                            format!(" ({})", s.reason)
                        }
                    )),
                    t0.elapsed().as_secs_f64()
                )
            });
            cands.extend(s);
        }
        return;
    }
    stage("method (i): contact-set discovery (discrete minimisation, shooting per topology)");
    let dp = discovery_profile(p, v, None);
    let mut tried: Vec<Topology> = Vec::new();
    // (topology, seed, clipping depth, generic): the read-off topology and its neighbours
    // first, then what clipping their converged outside-the-container states suggests,
    // and the generic fallbacks (the paper's single cap, no contact) last
    let mut attempts: VecDeque<Attempt> = VecDeque::new();
    let mut fallbacks: Vec<Attempt> = Vec::new();
    let (topo, th) = discover::seed(&dp, p.field);
    attempts.push_back((topo.clone(), th, 0, false));
    for alt in discover::neighbours(&topo) {
        let (t, th) = discover::seed_topology(&dp, &alt, p.field);
        attempts.push_back((t, th, 0, false));
    }
    // a polar cap too thin for the coarse profile to show: with the fallbacks
    for alt in discover::with_polar_caps(&dp, &topo) {
        let (t, th) = discover::seed_topology(&dp, &alt, p.field);
        fallbacks.push((t, th, 0, true));
    }
    for t in [Topology::south_cap(), Topology::none()] {
        let (t, th) = discover::seed_topology(&dp, &t, p.field);
        fallbacks.push((t, th, 0, true));
    }
    // once a valid state is known, the remaining candidates get a short Newton budget
    // without the Levenberg–Marquardt fallback, and so do the generic fallbacks always:
    // a candidate that needs more is far from its seed (when nothing valid is found, the
    // later strategies take over)
    let short = short_options(opts);
    while let Some((topo, th, depth, generic)) = attempts.pop_front().or_else(|| {
        let f = std::mem::take(&mut fallbacks);
        attempts.extend(f);
        attempts.pop_front()
    }) {
        if tried.contains(&topo) || !topo.is_well_formed() {
            continue;
        }
        tried.push(topo.clone());
        stage(&format!(
            "method (i): shooting on the contact topology {topo}{}",
            if depth > 0 {
                " (from a clipped state)"
            } else {
                ""
            }
        ));
        let lay = Layout::new(&topo, th_z0(&dp));
        let o = if generic || cands.iter().any(|s| s.status.is_valid()) {
            &short
        } else {
            opts
        };
        let t0 = std::time::Instant::now();
        let res = polish(p, &lay, &th, None, o);
        trace(|| {
            format!(
                "e = {}: attempt {} (clip depth {depth}{}): {} in {:.3} s",
                p.field,
                topo.name(),
                if generic { ", generic" } else { "" },
                res.as_ref().map_or("evaluation failed".into(), |s| format!(
                    "{:?}, max |R| = {:.1e}, E = {:.8}",
                    s.status, s.residual, s.eval.energy
                )),
                t0.elapsed().as_secs_f64()
            )
        });
        if let Some(s) = res {
            // a converged state that leaves the container: clip it onto the wall,
            // re-minimise the discrete energy from there and read the contact set
            // off again (the event "a free segment touches the wall")
            if depth + 1 < MAX_CLIP_DEPTH
                && s.residual < 1e-8
                && s.status == Status::OutsideContainer
            {
                stage(&format!(
                    "method (i): {} leaves the container; re-minimising the discrete profile \
                     clipped onto the wall",
                    s.topology
                ));
                attempts.extend(
                    clipped_attempts(&s, p)
                        .1
                        .into_iter()
                        .map(|(t, th)| (t, th, depth + 1, false)),
                );
            }
            cands.push(s);
        }
    }
}

/// The discrete minimiser's profile from which contact-set discovery reads its topologies
/// at the confined `p` (volume `v`; with the self-contact gap `gap`, or without it as
/// discovery runs it): minimised from the stomatocyte start shape at e = 0,
/// then continued in e in warm-started stages of |Δe| ≤ 2.5, so that a strong field deforms
/// the shape gradually instead of from the start shape.
pub fn discovery_profile(p: &Params, v: f64, gap: Option<f64>) -> DiscreteProfile {
    let init = discrete::from_polyline(
        &initial_shape(Branch::Stomatocyte, p.area, v, true),
        N_COARSE,
    );
    let stages = (p.field.abs() / 2.5).ceil().max(1.0) as usize;
    let mut dp = discrete_min(&init, &Params { field: 0.0, ..*p }, true, gap);
    if p.field != 0.0 {
        for k in 1..=stages {
            let pk = Params {
                field: p.field * k as f64 / stages as f64,
                ..*p
            };
            dp = discrete_min(
                &discrete::from_polyline(&dp.nodes(), N_COARSE),
                &pk,
                true,
                gap,
            );
        }
    }
    dp
}

/// Segment counts of the refinement in [`refined_states`].
const REFINED_SEGMENTS: [usize; 1] = [128];

/// The confined discrete profile `dp` (with the gap) refined to [`REFINED_SEGMENTS`] in
/// turn, each from the previous, and the states polished on the topology read off the
/// finest and its neighbours (only the valid ones, and the converged invalid ones, are
/// kept as candidates).
fn refined_states(p: &Params, dp: &DiscreteProfile, opts: &AxisymOptions) -> Vec<AxisymSolution> {
    let mut fine = dp.clone();
    for n in REFINED_SEGMENTS {
        fine = discrete_min(
            &discrete::from_polyline(&fine.nodes(), n),
            p,
            true,
            Some(opts.gap),
        );
    }
    let (topo, th) = discover::seed(&fine, p.field);
    let mut attempts = vec![(topo.clone(), th)];
    for alt in discover::neighbours(&topo) {
        attempts.push(discover::seed_topology(&fine, &alt, p.field));
    }
    let mut out = Vec::new();
    for (topo, th) in attempts {
        if !topo.is_well_formed() {
            continue;
        }
        let lay = Layout::new(&topo, fine.z0);
        let t0 = std::time::Instant::now();
        let res = polish(p, &lay, &th, None, opts);
        trace(|| {
            format!(
                "e = {}: refined attempt {}: {} in {:.3} s",
                p.field,
                topo.name(),
                res.as_ref().map_or("evaluation failed".into(), |s| format!(
                    "{:?}, max |R| = {:.1e}, E = {:.8}",
                    s.status, s.residual, s.eval.energy
                )),
                t0.elapsed().as_secs_f64()
            )
        });
        out.extend(res.filter(|s| s.residual < 1e-8));
    }
    out
}

/// Segment counts at which [`self_contact_states`] seeds shooting (each refined from the
/// previous, with the gap).
const SELF_CONTACT_SEGMENTS: [usize; 5] = [64, 80, 96, 112, 128];

/// [`Strategy::SelfContact`]: the states polished on the self-contact topology read off
/// the discrete profile `dp` minimised with the gap ([`discover::seed_self`]), seeded at
/// [`SELF_CONTACT_SEGMENTS`] in turn until one is valid (only converged states, valid or
/// not, are kept); with the attempts in words (each seed's topology and how it ended).
fn self_contact_states(
    p: &Params,
    dp: &DiscreteProfile,
    opts: &AxisymOptions,
) -> (Vec<AxisymSolution>, String) {
    let mut fine = dp.clone();
    let mut out = Vec::new();
    let mut tried: Vec<String> = Vec::new();
    for n in SELF_CONTACT_SEGMENTS {
        if n != fine.psi.len() {
            fine = discrete_min(
                &discrete::from_polyline(&fine.nodes(), n),
                p,
                true,
                Some(opts.gap),
            );
        }
        let Some((topo, th)) = discover::seed_self(&fine, opts.gap, p.field) else {
            tried.push(format!("{n} segments: no ring contact to shoot on"));
            continue;
        };
        let lay = Layout::new(&topo, fine.z0);
        if lay.n >= shoot::NG {
            tried.push(format!(
                "{n} segments: {} has too many unknowns",
                topo.name()
            ));
            continue;
        }
        let t0 = std::time::Instant::now();
        let res = polish(p, &lay, &th, None, opts);
        trace(|| {
            format!(
                "e = {}: self-contact attempt {} from {n} segments: {} in {:.3} s",
                p.field,
                topo.name(),
                res.as_ref().map_or("evaluation failed".into(), |s| format!(
                    "{:?} {}, max |R| = {:.1e}, E = {:.8}",
                    s.status, s.reason, s.residual, s.eval.energy
                )),
                t0.elapsed().as_secs_f64()
            )
        });
        tried.push(format!(
            "{n} segments: {} {}",
            topo.name(),
            res.as_ref()
                .map_or("(evaluation failed)".into(), |s| if s.status.is_valid() {
                    "valid".to_string()
                } else {
                    format!("{:?} at max |R| = {:.1e}", s.status, s.residual)
                })
        ));
        if let Some(s) = res.filter(|s| s.residual < 1e-8) {
            let valid = s.status.is_valid();
            out.push(s);
            if valid {
                break;
            }
        }
    }
    (out, tried.join(", "))
}

/// The free branch `b` at `p` (volume `v`): near the sphere (δ = 1 − v_red <
/// [`NEAR_SPHERE_DELTA`]) the prolate and oblate branches from their second-order shapes
/// and multipliers ([`sphere::seed_profile`]; the discrete minimiser cannot tell them apart
/// there); otherwise from the discrete minimiser's shape started at the branch's polyline.
/// The stomatocyte is sought first as a container shape that does not touch its container
/// ([`free_stomatocyte`]). A state that is not a shape of its branch ([`branch::check`])
/// is `NotFound`, or, when no branch was asked for, relabelled by its shape.
fn free_branch(
    p: &Params,
    v: f64,
    b: Branch,
    opts: &AxisymOptions,
    stage: &mut dyn FnMut(&str),
) -> Option<AxisymSolution> {
    if let Some(s) = near_sphere_state(p, b, opts) {
        return Some(s);
    }
    if b == Branch::Stomatocyte {
        if let Some(st) = free_stomatocyte(p, opts, stage) {
            return Some(st);
        }
    }
    let init = discrete::from_polyline(&initial_shape(b, p.area, v, false), N_COARSE);
    let dp = discrete_min(&init, p, false, None);
    let (_, th) = discover::seed_free(&dp, p.field);
    let lay = Layout::new(&Topology::none(), dp.z0);
    let mut s = polish(p, &lay, &th, Some(b), opts)?;
    // without a branch asked for, a state that is not of the branch it was seeded for
    // counts under the branch it is (its shape classified by [`branch::classify`])
    if opts.branch.is_none() && s.status == Status::NotFound {
        if let Some(c) = branch::classify(&s.eval.samples) {
            s.branch = Some(c);
            s.status = Status::Converged;
            s.reason.clear();
        }
    }
    Some(s)
}

/// Below this δ = 1 − v_red a free prolate or oblate branch is seeded from its
/// second-order near-sphere shape ([`sphere::seed_profile`]).
const NEAR_SPHERE_DELTA: f64 = 0.02;

/// The free branch `b` (prolate or oblate) near the sphere, polished by shooting from its
/// second-order shape and multipliers; None away from the sphere (δ ≥
/// [`NEAR_SPHERE_DELTA`]), for the stomatocyte, or when the polish fails to evaluate.
fn near_sphere_state(p: &Params, b: Branch, opts: &AxisymOptions) -> Option<AxisymSolution> {
    let v = p.volume?;
    let sign = sphere::branch_sign(b)?;
    if 1.0 - v / p.area.powf(1.5) >= NEAR_SPHERE_DELTA {
        return None;
    }
    let (pts, sigma, pressure) = sphere::seed_profile(p, sign)?;
    let topo = Topology::none();
    let th = discover::seed_with_angles(&pts, &topo, &[], sigma, pressure, p.field);
    let lay = Layout::new(&topo, pts[0][1]);
    polish(p, &lay, &th, Some(b), opts)
}

/// The reduced volume above which a confined cold solve also follows the state solved at
/// this volume up to the target ([`Strategy::FromLowerVolume`]).
pub const NEAR_FULL_VOLUME: f64 = 0.9;

/// [`Strategy::FromLowerVolume`]: the valid state at v = [`NEAR_FULL_VOLUME`] (discovery
/// only) continued in v to the target, with topology switches; `None` if there is none or
/// the path stops before the target.
fn from_lower_volume(p: &Params, opts: &AxisymOptions) -> Option<AxisymSolution> {
    let p0 = Params {
        volume: Some(NEAR_FULL_VOLUME),
        ..*p
    };
    let Ok(Ok(s0)) = solve_with(&p0, opts, INNER_SOLVE, &mut |_| {}) else {
        return None;
    };
    if !s0.status.is_valid() {
        return None;
    }
    let v = p.volume?;
    let t0 = std::time::Instant::now();
    let c = continuation::continue_to(&s0, continuation::Param::Volume, v, opts);
    trace(|| {
        format!(
            "v = {v}: continuation from v = {NEAR_FULL_VOLUME} ({}, E = {:.8}): {} in {:.3} s; {}",
            s0.topology.name(),
            s0.eval.energy,
            if c.reached { "reached" } else { "stopped" },
            t0.elapsed().as_secs_f64(),
            continuation::join_events(&c.events)
        )
    });
    c.reached.then_some(c.solution)
}

/// [`Strategy::FromAnchors`]: from a valid state at an anchor field (e = 0, and e = ±10 on
/// the same side as the target when |e| < 10), continuation in e with topology switches to
/// the target; where it stops short, the contact set rediscovered from its last state. The
/// first anchor that gives a state wins.
fn from_anchors(p: &Params, opts: &AxisymOptions) -> Option<AxisymSolution> {
    let far = 10.0 * p.field.signum();
    let anchors: Vec<f64> = [0.0, far]
        .into_iter()
        .filter(|&a| a != p.field && (a == 0.0 || p.field.abs() < 10.0))
        .collect();
    for anchor in anchors {
        let pa = Params {
            field: anchor,
            ..*p
        };
        let Ok(Ok(sa)) = solve_with(&pa, opts, INNER_SOLVE, &mut |_| {}) else {
            continue;
        };
        if !sa.status.is_valid() {
            continue;
        }
        let t0 = std::time::Instant::now();
        let c = continuation::continue_to(&sa, continuation::Param::Field, p.field, opts);
        trace(|| {
            format!(
                "e = {}: continuation from the anchor e = {anchor}: {} in {:.3} s; {}",
                p.field,
                if c.reached { "reached" } else { "stopped" },
                t0.elapsed().as_secs_f64(),
                continuation::join_events(&c.events)
            )
        });
        if c.reached {
            return Some(c.solution);
        }
        let mut last = c.solution;
        last.params.field = p.field;
        let nl = last.theta.len() - 1;
        last.theta[nl] = p.field;
        if let Some(s) = rediscover(&last, opts) {
            return Some(s);
        }
    }
    None
}

/// Grows a free vesicle into the container: the free equilibria (all branches) at the
/// target (v_red, e), rescaled to fit inside with a margin, are continued in the size λ up
/// to λ = 1; returns the lowest-energy valid state reached.
fn grow_into_container(p: &Params, opts: &AxisymOptions) -> Option<AxisymSolution> {
    let v = p.volume?;
    let mut best: Option<AxisymSolution> = None;
    for b in [Branch::Stomatocyte, Branch::Oblate, Branch::Prolate] {
        // free shape at the target parameters, its size, and the scale at which it fits
        let pf = Params {
            confinement: Confinement::Free,
            ..*p
        };
        let Ok(Ok(sf)) = solve_with(
            &pf,
            &AxisymOptions {
                branch: Some(b),
                ..*opts
            },
            INNER_SOLVE,
            &mut |_| {},
        ) else {
            continue;
        };
        if !sf.status.is_valid() {
            continue;
        }
        let zmin = sf
            .eval
            .samples
            .iter()
            .map(|q| q.z)
            .fold(f64::INFINITY, f64::min);
        let zmax = sf
            .eval
            .samples
            .iter()
            .map(|q| q.z)
            .fold(f64::NEG_INFINITY, f64::max);
        let zc = 0.5 * (zmin + zmax);
        let rmax = sf
            .eval
            .samples
            .iter()
            .map(|q| q.rho.hypot(q.z - zc))
            .fold(0.0, f64::max);
        let lam = (0.97 / rmax).min(1.0);
        // the confined problem at (λ²a, λ³v, e): seed it with the rescaled free profile
        let pc = Params {
            area: p.area * lam * lam,
            volume: Some(v * lam.powi(3)),
            ..*p
        };
        let pts: Vec<[f64; 2]> = sf
            .eval
            .samples
            .iter()
            .map(|q| [q.rho * lam, (q.z - zc) * lam])
            .collect();
        let topo = Topology::none();
        let th = discover::seed_with_angles(
            &pts,
            &topo,
            &[],
            sf.sigma / (lam * lam),
            sf.pressure / lam.powi(3),
            p.field,
        );
        let lay = Layout::new(&topo, pts[0][1]);
        let Some(s0) = polish(&pc, &lay, &th, None, opts) else {
            continue;
        };
        if !s0.status.is_valid() {
            continue;
        }
        let c = continuation::continue_to(
            &s0,
            continuation::Param::Size { a0: p.area, v0: v },
            1.0,
            opts,
        );
        trace(|| {
            format!(
                "growing the free {b:?} shape into the container from λ = {lam:.4}: {}; {}",
                if c.reached { "reached" } else { "stopped" },
                continuation::join_events(&c.events)
            )
        });
        if c.reached
            && best
                .as_ref()
                .is_none_or(|bb| c.solution.eval.energy < bb.eval.energy)
        {
            best = Some(c.solution);
        }
    }
    best
}

/// Largest reduced volume of the containers in which [`free_stomatocyte`] looks for a
/// contact-free stomatocyte.
const MAX_FREE_STOMATOCYTE_VC: f64 = 0.85;

/// A free stomatocyte, found as a confined shape that does not touch its container: the
/// free problem depends only on v_red = v/a^{3/2} and e·a, so a container a little larger
/// than the vesicle (reduced area a_c slightly above 1) holds the stomatocyte without
/// contact; that shape, rescaled, seeds the free problem.
fn free_stomatocyte(
    p: &Params,
    opts: &AxisymOptions,
    stage: &mut dyn FnMut(&str),
) -> Option<AxisymSolution> {
    let v = p.volume?;
    let vr = v / p.area.powf(1.5);
    for ac in [1.05, 1.1, 1.15, 1.2, 1.3] {
        let vc = vr * f64::powf(ac, 1.5);
        // a shape of volume vc inside the unit ball reaches |x| ≥ vc^{1/3}: above
        // MAX_FREE_STOMATOCYTE_VC the container leaves an invaginated shape a gap under
        // 5.3 % of the radius, and the confined solve (about a second) ends touching the
        // wall (measured at v_red = 0.8: a south cap at a_c = 1.05 and 1.1)
        if vc >= MAX_FREE_STOMATOCYTE_VC {
            continue;
        }
        let pc = Params::new(ac, Some(vc), p.field * p.area / ac, Confinement::Confined).ok()?;
        stage(&format!(
            "method (i): free stomatocyte, as a container shape (container area {ac})"
        ));
        let t0 = std::time::Instant::now();
        let found = solve_with(
            &pc,
            &AxisymOptions {
                contact: ContactMode::Auto,
                ..*opts
            },
            INNER_SOLVE,
            stage,
        );
        trace(|| {
            format!(
                "free stomatocyte: container of reduced area {ac}: {} in {:.3} s",
                match &found {
                    Ok(Ok(sc)) => format!("{:?}, topology {}", sc.status, sc.topology),
                    _ => "nothing found".into(),
                },
                t0.elapsed().as_secs_f64()
            )
        });
        let Ok(Ok(sc)) = found else {
            continue;
        };
        if !sc.status.is_valid() || !sc.topology.contacts.is_empty() {
            continue;
        }
        let lam = (p.area / ac).sqrt();
        let pts: Vec<[f64; 2]> = sc
            .eval
            .samples
            .iter()
            .map(|q| [q.rho * lam, q.z * lam])
            .collect();
        let topo = Topology::none();
        let th = discover::seed_with_angles(
            &pts,
            &topo,
            &[],
            sc.sigma / (lam * lam),
            sc.pressure / lam.powi(3),
            p.field,
        );
        let lay = Layout::new(&topo, pts[0][1]);
        if let Some(s) = polish(p, &lay, &th, Some(Branch::Stomatocyte), opts) {
            if s.status.is_valid() {
                return Some(s);
            }
        }
    }
    None
}

/// The paper's model: one cap at the south pole and one free part to the axis, whatever the
/// sign of the wall reaction. Seeded at e = 0 from the non-adhesive equilibrium's shape, then
/// continued in e by pseudo-arclength; a target beyond the family's fold gets
/// [`Status::NoSolutionOnBranch`].
fn solve_cap(p: &Params, opts: &AxisymOptions, strategies: &[Strategy]) -> Result<Found> {
    let v = p.volume.unwrap_or(f64::NAN);
    let mut p0 = *p;
    p0.field = 0.0;
    let auto = AxisymOptions {
        contact: ContactMode::Auto,
        ..*opts
    };
    let base = match solve_with(&p0, &auto, strategies, &mut |_| {})? {
        Ok(base) => base,
        Err(nf) => return Ok(Err(nf)),
    };
    let pts: Vec<[f64; 2]> = base.eval.samples.iter().map(|q| [q.rho, q.z]).collect();
    let topo = Topology::south_cap();
    let lay = Layout::new(&topo, pts[0][1]);
    let tg = Targets {
        area: p.area,
        volume: v,
    };
    let mut start: Option<Vec<f64>> = None;
    for al in [1.2, 1.6, 0.8, 2.0, 2.4] {
        let th =
            discover::seed_with_angles(&pts, &topo, &[(0.0, al)], base.sigma, base.pressure, 0.0);
        let r = shoot::newton(&lay, &th, &tg, &opts.newton);
        if r.status == NewtonStatus::Converged {
            start = Some(r.theta);
            break;
        }
    }
    let Some(th0) = start else {
        return Ok(Err(NotFound::CapFamilyNotStarted));
    };
    let mut note = String::new();
    let path = if p.field == 0.0 {
        None
    } else {
        let path = continuation::arclength_in_field(&lay, &th0, &tg, p.field, &opts.newton, 2000);
        if !path.folds.is_empty() {
            note = format!(
                "the family continued from e = 0 folds at e = {:.6}",
                path.folds[0]
            );
        }
        Some(path)
    };
    let th = match &path {
        None => Some(th0.clone()),
        Some(pa) => pa.at_target.clone(),
    };
    let mut s = match th {
        Some(th) => match polish(p, &lay, &th, None, opts) {
            Some(s) => s,
            None => return Ok(Err(NotFound::EvaluationFailed)),
        },
        None => {
            // report the last state reached on the branch, marked as not a solution at p
            let last = path.and_then(|pa| pa.points.last().cloned()).unwrap_or(th0);
            let mut pl = *p;
            pl.field = last[lay.n];
            let Some(mut s) = polish(&pl, &lay, &last, None, opts) else {
                return Ok(Err(NotFound::EvaluationFailed));
            };
            // the state is reported at the field it was solved at (`field`), with the
            // field asked for beside it (`field_requested`)
            s.field_requested = Some(p.field);
            s.status = Status::NoSolutionOnBranch;
            s.reason = if note.is_empty() {
                format!(
                    "the single-cap family does not reach e = {} (stopped at e = {:.6})",
                    p.field, pl.field
                )
            } else {
                format!(
                    "{note}: no single-cap solution at e = {} (state shown at e = {:.6})",
                    p.field, pl.field
                )
            };
            s.candidates = vec![];
            return Ok(Ok(s));
        }
    };
    if !note.is_empty() {
        s.reason = if s.reason.is_empty() {
            note
        } else {
            format!("{}; {note}", s.reason)
        };
    }
    s.candidates = vec![Candidate {
        topology: s.topology.clone(),
        branch: None,
        energy: s.eval.energy,
        status: s.status,
        reason: s.reason.clone(),
        residual: s.residual,
    }];
    Ok(Ok(s))
}

fn th_z0(dp: &DiscreteProfile) -> f64 {
    dp.z0
}

/// Polar angle helper re-exported for reports.
pub fn polar_angle(rho: f64, z: f64) -> f64 {
    rho.atan2(-z)
}

/// Re-discovery from a given state at its (possibly changed) parameters: see
/// [`rediscover`]. Exposed for studies and tests.
pub fn rediscover_pub(s: &AxisymSolution, opts: &AxisymOptions) -> Option<AxisymSolution> {
    rediscover(s, opts)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (1.2, 0.9, 0), a coverage cell that stalled: the 64-segment discrete profile has its
    /// neck on the wall at the north pole (ρ_n ≈ 0.4 h, what the coarse spacing allows) and
    /// every topology read off it fails to shoot; refined to 128 segments the neck opens
    /// (ρ_n ≈ 0.098) and the band read off it converges to a valid equilibrium
    /// (E = 49.5707, band t ∈ [1.6e-4, 2.3534], uniform reaction 4.50 > 0).
    #[test]
    fn a_refined_discrete_profile_seeds_the_coverage_cell_1_2_0_9() {
        let p = Params::new(1.2, Some(0.9), 0.0, Confinement::Confined).unwrap();
        let opts = AxisymOptions::default();
        let dp = discovery_profile(&p, 0.9, Some(opts.gap));
        let (topo, th) = discover::seed(&dp, 0.0);
        let coarse = polish(&p, &Layout::new(&topo, dp.z0), &th, None, &opts);
        assert!(coarse.is_none_or(|s| !s.status.is_valid()));
        let found = refined_states(&p, &dp, &opts);
        let s = found
            .iter()
            .find(|s| s.status.is_valid())
            .expect("a valid refined state");
        assert_eq!(s.topology.name(), "band");
        assert!((s.eval.energy - 49.5707).abs() < 1e-3, "{}", s.eval.energy);
        assert!(s.eval.contact_pressure_min.unwrap() > 4.0);
        assert!(s.residual < 1e-10);
    }
}
