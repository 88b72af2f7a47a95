//! From saddles to minima (issue 16, docs/conventions.md §8): a relaxed method-(ii) state is
//! classified by the constrained Hessian's lowest eigenvalues (the stability index: the
//! number below [`NEGATIVE_EIGENVALUE`], rigid modes deflated); from a saddle the solve
//! steps along each unstable mode, both signs, and relaxes again, until a state of index 0
//! is reached or no step lowers the energy; `explore` does the same from a minimum along
//! its softest modes. Every distinct equilibrium met is kept ([`Equilibrium`]); the answer is
//! the lowest valid one.
//!
//! The step off a saddle x along a mode v (normal displacements, max norm 1, along the
//! limit normals n_i) is `x + α s v_i n_i` (s = ±1), with α the first minimum of the
//! Lagrangian `L(α) = E + σ(A − Ā) + P(V − V̄)` (whose second derivative along a tangent
//! direction is the mode's curvature λ) over α = h · 2^k, k = −10, −9, … up to [`MAX_STEP`],
//! h the mean control edge (a soft mode, |λ| ≪ 1, has its minimum at a small fraction of h); in the container α is halved until every vertex limit point is inside the
//! wall (to the relaxation's wall tolerance). From a minimum (`explore`) α is the given amplitude.

use super::problem::FemMethod;
use super::solution::Reason;
use super::Observer;
use crate::error::Result;
use crate::model::{Confinement, Params};
use crate::solve::self_contact::SelfContactSet;
use crate::solve::self_term::SelfTerm;
use crate::solve::{
    self, EigenPair, Progress, RelaxOptions, RelaxReason, RelaxState, Relaxed, Relaxer,
};
use crate::surface::{limit_normals, limit_positions, Mesh, Symmetry, SymmetryOptions};
use crate::vec3::{norm, sub};

/// Eigenvalues (κ/R⁴) below this count as negative (the stability index).
pub const NEGATIVE_EIGENVALUE: f64 = -1e-6;

/// The largest step off a saddle (container radii).
pub const MAX_STEP: f64 = 0.3;

/// At most this many rounds of stepping off saddles.
pub const MAX_ROUNDS: usize = 4;

/// At most this many unstable modes are tried per saddle.
pub const MAX_MODES: usize = 3;

/// Relative energy difference below which two equilibria of the same point group are the
/// same state: the spread of one state relaxed from different starts by normal steps (the
/// control mesh's tangential distribution differs), measured 3e-6 for the free prolate at
/// level 3 (`--explore 3`). A state is lower only by more than this.
pub const SAME_ENERGY: f64 = 1e-5;

/// One equilibrium met by a solve.
#[derive(Debug, Clone)]
pub struct Equilibrium {
    /// Total energy (κ).
    pub energy: f64,
    /// Valid: converged, one-sided wall, no crossing, distinct parts at least d apart.
    pub valid: bool,
    /// Its status word (as in the JSON `status`).
    pub status: String,
    /// The number of negative constrained eigenvalues (None: not computed).
    pub stability_index: Option<usize>,
    /// The lowest non-rigid eigenvalues.
    pub lowest_eigenvalues: Option<Vec<f64>>,
    /// The point group and slit orientation.
    pub symmetry: Option<Symmetry>,
    /// Vertices in wall contact.
    pub contact_vertices: usize,
    /// Pressed self-contact rows (0 without self-contact as a constraint).
    pub self_contact_pairs: usize,
    /// How it was reached: "start", or "saddle k mode j ±" / "explore mode j ±".
    pub origin: String,
}

impl Equilibrium {
    /// The JSON object of an entry of `equilibria`.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "energy": self.energy,
            "valid": self.valid,
            "status": self.status,
            "stability_index": self.stability_index,
            "lowest_eigenvalues": self.lowest_eigenvalues,
            "symmetry": self.symmetry.as_ref().map(|s| s.group.clone()),
            "slit_angle_to_field": self.symmetry.as_ref().and_then(|s| s.slit_angle_to_field),
            "contact_vertices": self.contact_vertices,
            "self_contact_pairs": self.self_contact_pairs,
            "origin": self.origin,
        })
    }
}

/// A relaxed state with what was found out about it.
#[derive(Debug, Clone)]
pub struct Assessed {
    /// The relaxed state.
    pub r: Relaxed,
    /// Why it ended (converged, self-contact, stability failure, the relaxation's reason).
    pub reason: Reason,
    /// Smallest distance of facing distinct parts below 2d.
    pub gap_min: Option<f64>,
    /// The lowest eigenvalues.
    pub eigenvalues: Option<Vec<f64>>,
    /// Their modes, where the eigen-solve gave them at no extra cost (the sparse
    /// shift-invert solve, above [`solve::DENSE_EIGEN_VERTICES`] vertices: its Ritz
    /// vectors), for the steps off a saddle.
    modes: Option<Vec<EigenPair>>,
    /// Its symmetry (valid states).
    pub symmetry: Option<Symmetry>,
}

impl Assessed {
    /// Valid: the relaxation converged, and neither the self-contact check nor the
    /// stability analysis failed.
    pub fn valid(&self) -> bool {
        matches!(self.reason, Reason::Converged)
    }

    /// The stability index.
    pub fn index(&self) -> Option<usize> {
        self.eigenvalues
            .as_ref()
            .map(|ev| ev.iter().filter(|&&l| l < NEGATIVE_EIGENVALUE).count())
    }

    /// Its entry of `equilibria` as the start of a solve.
    pub fn summary_of_start(&self) -> Equilibrium {
        self.summary("start")
    }

    fn summary(&self, origin: &str) -> Equilibrium {
        Equilibrium {
            energy: self.r.energy,
            valid: self.valid(),
            status: self.status_word(),
            stability_index: self.index(),
            lowest_eigenvalues: self.eigenvalues.clone(),
            symmetry: self.symmetry.clone(),
            contact_vertices: self.r.contact.as_ref().map_or(0, |c| c.contact_vertices),
            self_contact_pairs: self.r.self_contact.as_ref().map_or(0, |c| c.pairs),
            origin: origin.to_string(),
        }
    }

    fn status_word(&self) -> String {
        match self.reason {
            Reason::SelfContact { .. } => "self_contact".into(),
            Reason::Stability(_) => "numerical_error".into(),
            _ => serde_json::to_value(self.r.status)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default(),
        }
    }
}

/// Checks a relaxed state: the self-contact gap by `gaps` (docs/conventions.md §7, one
/// subdivision finer than the constraint points, and on the limit surface by the fine-point
/// and pair rows, up to 2d; the set is built once per solve), the lowest eigenvalues, the
/// symmetry.
pub(super) fn assess(
    relaxer: &Relaxer,
    gaps: &SelfContactSet,
    r: Relaxed,
    params: &Params,
    m: &FemMethod,
    observer: &mut dyn Observer,
) -> Result<Assessed> {
    use crate::timing::timed;
    let mut reason = if r.status.is_valid() {
        Reason::Converged
    } else {
        Reason::Fem(r.reason.clone())
    };
    let mut gap_min = None;
    if r.status.is_valid() {
        gap_min = timed("self-contact check", || -> Result<Option<f64>> {
            let proxy = gaps.gap_min(&r.positions, 2.0 * m.gap)?;
            let smooth = SelfTerm::smooth_gap_min(gaps, &r.positions, m.gap, 2.0 * m.gap);
            Ok(match (proxy, smooth) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            })
        })?;
        if let Some(g) = gap_min.filter(|&g| g < m.gap * (1.0 - 1e-6)) {
            reason = Reason::SelfContact {
                gap: m.gap,
                gap_min: g,
            };
        }
    }
    let mut eigenvalues = None;
    let mut modes = None;
    // With self-contact rows pressed the constrained second variation holds them as
    // equalities and adds their curvature, densely (`Relaxer::lowest_eigenvalues`): on a
    // larger mesh such a state's stability is not analysed (null), rather than that of the
    // problem without them.
    let too_large = !r.self_rows.is_empty()
        && relaxer.mesh().n_vertices() > solve::relax::DENSE_FALLBACK_VERTICES;
    if matches!(reason, Reason::Converged) && m.eigenvalues > 0 && !too_large {
        if r.positions.len() > 10_000 {
            observer.stage(&format!(
                "the {} lowest eigenvalues of the constrained Hessian",
                m.eigenvalues
            ));
        }
        // the sparse solve with its Ritz vectors (the same eigenvalues, bit for bit); the
        // dense one without (its eigenvalues-only routine is cheaper and is what the
        // values have always come from); with pressed self-contact rows above
        // DENSE_EIGEN_VERTICES the dense decomposition with its vectors (about 10 s per
        // state at level 4)
        let sparse = relaxer.mesh().n_vertices() > solve::DENSE_EIGEN_VERTICES;
        let outcome = timed("eigenvalues", || -> Result<_> {
            Ok(if sparse {
                relaxer
                    .lowest_eigenpairs(&r, params, m.eigenvalues)?
                    .map(|p| (p.iter().map(|q| q.value).collect(), Some(p)))
            } else {
                relaxer
                    .lowest_eigenvalues(&r, params, m.eigenvalues)?
                    .map(|v| (v, None))
            })
        })?;
        match outcome {
            Ok((ev, p)) => {
                eigenvalues = Some(ev);
                modes = p;
            }
            Err(f) => reason = Reason::Stability(f),
        }
    }
    let symmetry = if matches!(reason, Reason::Converged) {
        Some(timed("symmetry", || {
            crate::surface::symmetry(
                relaxer.mesh(),
                &r.positions,
                params.field_dir,
                &SymmetryOptions::default(),
            )
        })?)
    } else {
        None
    };
    Ok(Assessed {
        r,
        reason,
        gap_min,
        eigenvalues,
        modes,
        symmetry,
    })
}

/// The mean edge length of the control mesh at `x`.
fn mean_edge(mesh: &Mesh, x: &[[f64; 3]]) -> f64 {
    let edges = mesh.edges();
    edges
        .iter()
        .map(|&[a, b]| norm(sub(x[a], x[b])))
        .sum::<f64>()
        / edges.len().max(1) as f64
}

/// `x + α s v_i n_i`.
fn displaced(x: &[[f64; 3]], normals: &[[f64; 3]], mode: &[f64], t: f64) -> Vec<[f64; 3]> {
    x.iter()
        .zip(normals)
        .zip(mode)
        .map(|((p, n), &v)| {
            [
                p[0] + t * v * n[0],
                p[1] + t * v * n[1],
                p[2] + t * v * n[2],
            ]
        })
        .collect()
}

/// Every vertex limit point of `x` inside the unit wall up to `tol` (`|p| ≤ 1 + tol`): the
/// relaxation's wall tolerance ([`RelaxOptions::wall_tolerance`]), to which a converged
/// state may lie outside and a start is accepted. With `tol` = 0, a state with one limit
/// point at |p| = 1 + 1e-12 let no step off it fit, along any mode, of either sign.
fn inside(mesh: &Mesh, x: &[[f64; 3]], tol: f64) -> bool {
    limit_positions(mesh, x)
        .iter()
        .all(|&p| norm(p) <= 1.0 + tol)
}

/// The start of a relaxation off `a` along `mode` with sign `s`: the step of the module
/// documentation (line search when `amplitude` is None), or None when no step fits in the
/// container or the Lagrangian does not decrease.
fn step_off(
    relaxer: &Relaxer,
    a: &Relaxed,
    params: &Params,
    mode: &EigenPair,
    s: f64,
    amplitude: Option<f64>,
    wall_tolerance: f64,
) -> Result<Option<Vec<[f64; 3]>>> {
    let mesh = relaxer.mesh();
    let x = &a.positions;
    let normals = limit_normals(mesh, x);
    let confined = params.confinement == Confinement::Confined;
    let fits = |y: &[[f64; 3]]| !confined || inside(mesh, y, wall_tolerance);
    let mut alpha = match amplitude {
        Some(t) => t,
        None => {
            let mut constraints = vec![(solve::Quantity::Area, params.area_abs())];
            let mut nu = vec![a.sigma * params.area_abs()];
            if let Some(v) = params.volume_abs() {
                constraints.push((solve::Quantity::Volume, v));
                nu.push(a.pressure * v);
            }
            let mut al = solve::AugmentedLagrangian::new(
                relaxer.discretization(),
                params.field,
                params.field_dir,
                constraints,
                0.0,
            );
            al.multipliers = nu;
            let l0 = al.value(x)?;
            let h = mean_edge(mesh, x);
            let mut t = h / 1024.0;
            let mut best: Option<(f64, f64)> = None;
            while t <= MAX_STEP {
                let y = displaced(x, &normals, &mode.normal, s * t);
                if !fits(&y) {
                    break;
                }
                let l = al.value(&y)?;
                match best {
                    Some((_, lb)) if l >= lb => break,
                    _ => best = Some((t, l)),
                }
                t *= 2.0;
            }
            match best {
                Some((t, l)) if l < l0 => t,
                // the first trial already fails to fit: try smaller ones below
                None => h / 1024.0,
                Some(_) => return Ok(None),
            }
        }
    };
    for _ in 0..10 {
        let y = displaced(x, &normals, &mode.normal, s * alpha);
        if fits(&y) {
            return Ok(Some(y));
        }
        alpha *= 0.5;
    }
    Ok(None)
}

/// Steps off saddles (and, with `m.explore > 0`, off the start's softest modes) from the
/// assessed state `start`; returns the lowest valid state met (or `start`) and every
/// distinct equilibrium, lowest first.
pub(super) fn descend(
    relaxer: &mut Relaxer,
    gaps: &SelfContactSet,
    start: Assessed,
    params: &Params,
    m: &FemMethod,
    opts: &RelaxOptions,
    observer: &mut dyn Observer,
) -> Result<(Assessed, Vec<Equilibrium>)> {
    let mut found = vec![start.summary("start")];
    let mut current = start;
    let mut explored = m.explore == 0;
    for round in 0..MAX_ROUNDS {
        if !current.valid() {
            break;
        }
        let index = current.index().unwrap_or(0);
        let (modes, amplitude, label) = if index > 0 {
            (
                index.min(MAX_MODES),
                None,
                format!("saddle {round} (index {index})"),
            )
        } else if !explored {
            explored = true;
            (m.explore, Some(m.explore_amplitude), "explore".to_string())
        } else {
            break;
        };
        observer.stage(&format!(
            "{label}: stepping along {modes} mode{} of the constrained Hessian, both signs",
            if modes == 1 { "" } else { "s" }
        ));
        let pairs = match current.modes.as_ref().filter(|p| p.len() >= modes) {
            Some(p) => Ok(p[..modes].to_vec()),
            None => crate::timing::timed("eigenvalues", || {
                // as many as the assessment computed (its Krylov block and space, which
                // converged): a block of `modes` + 2 may not (at level 6, (1.2, 0.8,
                // e = 1): not in 160 vectors for 2 modes, where 6 converged)
                relaxer.lowest_eigenpairs(&current.r, params, modes.max(m.eigenvalues))
            })?
            .map(|mut p| {
                p.truncate(modes);
                p
            }),
        };
        let pairs = match pairs {
            Ok(p) => p,
            Err(failure) => {
                observer.stage(&format!(
                    "{label}: the modes to step along could not be computed ({failure}); the \
                     descent stops here"
                ));
                break;
            }
        };
        let mut best: Option<Assessed> = None;
        for (j, pair) in pairs.iter().enumerate() {
            for s in [1.0, -1.0] {
                let Some(y) = step_off(
                    relaxer,
                    &current.r,
                    params,
                    pair,
                    s,
                    amplitude,
                    opts.wall_tolerance,
                )?
                else {
                    observer.stage(&format!(
                        "{label} mode {j} (λ = {:.4e}) {}: no step along it lowers the \
                         Lagrangian{}",
                        pair.value,
                        if s > 0.0 { "+" } else { "−" },
                        if params.confinement == Confinement::Confined {
                            " inside the container"
                        } else {
                            ""
                        }
                    ));
                    continue;
                };
                // from the state's multipliers: started at 0 the first steps of a strongly
                // tensed state lose its area (at (1.3, 0.7, 100), level 3, σ = 21: 4.5 % of
                // A after the first step, and every explore step stalled there)
                relaxer.warm_start(current.r.sigma, current.r.pressure);
                let origin = format!(
                    "{label} mode {j} (λ = {:.4e}) {}",
                    pair.value,
                    if s > 0.0 { "+" } else { "−" }
                );
                let mut obs = |p: &Progress| observer.relax_step(p);
                let r = match crate::timing::timed("relax", || {
                    relaxer.relax_with(&y, params, opts, Some(&mut obs), None, None)
                }) {
                    Ok(r) => r,
                    // a step the relaxation refuses to start from (with self-contact: the
                    // step crosses the surface or closes the gap; the Lagrangian of the
                    // step's line search knows neither): no step along this mode
                    Err(e) => {
                        observer.stage(&format!("{origin}: not relaxed ({e})"));
                        continue;
                    }
                };
                let a = assess(relaxer, gaps, r, params, m, observer)?;
                observer.stage(&format!(
                    "{origin}: E = {:.10}, {}, index {}",
                    a.r.energy,
                    a.status_word(),
                    a.index().map_or("—".to_string(), |i| i.to_string())
                ));
                let group = a.symmetry.as_ref().map(|s| s.group.clone());
                let same = |e: &Equilibrium| {
                    (e.energy - a.r.energy).abs() <= SAME_ENERGY * a.r.energy.abs().max(1.0)
                        && e.symmetry.as_ref().map(|s| s.group.clone()) == group
                };
                // one entry per distinct equilibrium, the lowest of those that count as
                // the same (the answer below is the lowest valid state met; the start keeps
                // its entry)
                match found.iter().position(same) {
                    None => found.push(a.summary(&origin)),
                    Some(i) if a.r.energy < found[i].energy && found[i].origin != "start" => {
                        found[i] = a.summary(&origin)
                    }
                    Some(_) => {}
                }
                if a.valid() && best.as_ref().is_none_or(|b| a.r.energy < b.r.energy) {
                    best = Some(a);
                }
            }
        }
        match best {
            Some(b)
                if b.r.energy
                    < current.r.energy - SAME_ENERGY * current.r.energy.abs().max(1.0) =>
            {
                current = b
            }
            _ => break,
        }
    }
    found.sort_by(|a, b| a.energy.total_cmp(&b.energy));
    Ok((current, found))
}

/// The growth path of `--init grow` (issue 16 item 0): from a nearly spherical oblate
/// vesicle well inside the container (volume `v₁ = min(v̄, 0.6)`, area `a₁ = 1.01 v₁^{2/3}`:
/// own reduced volume 0.985, radius at most 0.85) along the straight line in (a, v) to the
/// target's area and volume in steps of at most [`GROW_DA`] in each (the vesicle grows and
/// deflates until it presses against the wall, the way an invagination forms as the area
/// outgrows the container), then the field from 0 to the target in steps of at most
/// [`GROW_DE`]. The parameters of each state, the target last.
pub fn grow_path(target: &Params) -> Vec<Params> {
    let Some(vt) = target.volume else {
        return vec![*target];
    };
    let v1 = vt.min(GROW_START_VOLUME);
    let a1 = (1.01 * v1.powf(2.0 / 3.0)).min(target.area);
    let na = ((target.area - a1).abs().max((vt - v1).abs()) / GROW_DA).ceil() as usize;
    let ne = (target.field.abs() / GROW_DE).ceil() as usize;
    let mut path = Vec::with_capacity(na + ne + 1);
    for k in 0..=na {
        let t = if na == 0 { 1.0 } else { k as f64 / na as f64 };
        path.push(Params {
            area: a1 + t * (target.area - a1),
            volume: Some(v1 + t * (vt - v1)),
            field: 0.0,
            ..*target
        });
    }
    for k in 1..=ne {
        path.push(Params {
            field: target.field * k as f64 / ne as f64,
            ..*target
        });
    }
    if let Some(last) = path.last_mut() {
        *last = *target;
    }
    path
}

/// The residual tolerance of the states on the growth path before the target.
pub const PATH_TOLERANCE: f64 = 1e-6;

/// The largest volume the growth path starts from.
pub const GROW_START_VOLUME: f64 = 0.6;

/// Largest area step of the growth path (reduced area).
pub const GROW_DA: f64 = 0.025;

/// Largest field step of the growth path (halved up to [`PATH_HALVINGS`] times, to 1.25,
/// where a state does not converge). At (1.3, 0.7), level 3, the steps of 2.5 it was from
/// e = 0 to 12.5 converged without a halving, 1 min each with the stability analysis: 40
/// of them to e = 100.
pub const GROW_DE: f64 = 10.0;

/// One state of the growth path.
#[derive(Debug, Clone)]
pub struct PathStep {
    /// Its parameters.
    pub params: Params,
    /// What was found there.
    pub state: Equilibrium,
    /// The smallest distance of facing distinct parts (below 2d).
    pub gap_min: Option<f64>,
}

impl PathStep {
    /// The JSON object of an entry of `path`.
    pub fn json(&self) -> serde_json::Value {
        let mut v = self.state.json();
        v["area"] = serde_json::json!(self.params.area);
        v["volume"] = serde_json::json!(self.params.volume);
        v["field"] = serde_json::json!(self.params.field);
        v["gap_min"] = serde_json::json!(self.gap_min);
        v
    }
}

/// The events of a growth path: the first state with wall contact, the first with
/// self-contact (pressed self-contact rows, or distinct parts found closer than the gap
/// where it is not a constraint), the first that is not a minimum (index > 0), as
/// `(event, step)`.
pub fn path_events(path: &[PathStep]) -> Vec<(&'static str, usize)> {
    let mut ev = Vec::new();
    if let Some(i) = path.iter().position(|s| s.state.contact_vertices > 0) {
        ev.push(("first_contact", i));
    }
    if let Some(i) = path
        .iter()
        .position(|s| s.state.status == "self_contact" || s.state.self_contact_pairs > 0)
    {
        ev.push(("first_self_contact", i));
    }
    if let Some(i) = path
        .iter()
        .position(|s| s.state.stability_index.is_some_and(|k| k > 0))
    {
        ev.push(("loss_of_stability", i));
    }
    ev
}

/// Follows the growth path `path` (its last entry the target, not relaxed here) from `x`:
/// each state relaxed from the previous one, its multipliers warm-started at the previous
/// σ and P ([`Relaxer::warm_start`]; to the residual [`PATH_TOLERANCE`] or the
/// run's tolerance if larger; out of Newton steps where its step cannot be halved any
/// more, resumed up to [`PATH_CONTINUATIONS`] times with as many more, then relaxed once
/// afresh from where it ended) and assessed; a
/// step whose state is not valid is halved (the midpoint in (a, v, e) relaxed first), up to
/// [`PATH_HALVINGS`] times; a saddle on the way is left downhill ([`descend`], with
/// `m.descend`). Returns the control points, σ and P of the last state before the target
/// and the steps, or at a state that stays invalid the steps so far (that state last).
#[allow(clippy::too_many_arguments)]
pub(super) fn follow_path(
    relaxer: &mut Relaxer,
    gaps: &SelfContactSet,
    x0: &[[f64; 3]],
    path: &[Params],
    m: &FemMethod,
    opts: &RelaxOptions,
    observer: &mut dyn Observer,
) -> Result<PathOutcome> {
    let mut x = x0.to_vec();
    let mut steps: Vec<PathStep> = Vec::new();
    let n = path.len().saturating_sub(1);
    // the states on the way need not be tight: the target is relaxed to `opts.tolerance`
    let opts = &RelaxOptions {
        tolerance: opts.tolerance.max(PATH_TOLERANCE),
        ..opts.clone()
    };
    let mut prev: Option<Params> = None;
    let mut warm: Option<(f64, f64)> = None;
    for (k, &target) in path.iter().take(n).enumerate() {
        // the pending states between the last valid one and `target` (a stack, nearest last)
        let mut pending = vec![(target, 0usize)];
        while let Some((p, depth)) = pending.pop() {
            observer.stage(&format!(
                "growth path {}/{n}{}: a = {:.4}, v = {}, e = {}",
                k + 1,
                if depth > 0 {
                    format!(" (step halved {depth}x)")
                } else {
                    String::new()
                },
                p.area,
                p.volume.map_or("free".into(), |v| format!("{v:.4}")),
                p.field
            ));
            if let Some((sigma, pressure)) = warm {
                relaxer.warm_start(sigma, pressure);
            }
            // only where the step can no longer be halved: smaller steps first (each state
            // near the last one's branch), more Newton steps last
            let last_resort = prev.is_none() || depth >= PATH_HALVINGS;
            let label = format!("growth path {}/{n}: a = {:.4}", k + 1, p.area);
            let r = relax_path_state(relaxer, &x, &p, opts, last_resort, &label, observer, None)?;
            let mut a = assess(relaxer, gaps, r, &p, m, observer)?;
            if a.valid() && m.descend && a.index().is_some_and(|i| i > 0) {
                a = descend(relaxer, gaps, a, &p, m, opts, observer)?.0;
            }
            if !a.valid() {
                if let (Some(q), true) = (prev, depth < PATH_HALVINGS) {
                    // retry through the midpoint between the last valid state and p
                    let mid = midpoint(&q, &p);
                    pending.push((p, depth + 1));
                    pending.push((mid, depth + 1));
                    continue;
                }
                steps.push(PathStep {
                    params: p,
                    state: a.summary(&format!("path {k}")),
                    gap_min: a.gap_min,
                });
                return Ok(Err((a, steps)));
            }
            steps.push(PathStep {
                params: p,
                state: a.summary(&format!("path {k}")),
                gap_min: a.gap_min,
            });
            warm = Some((a.r.sigma, a.r.pressure));
            x = a.r.positions;
            prev = Some(p);
        }
    }
    Ok(Ok((x, steps, warm.unwrap_or((0.0, 0.0)))))
}

/// The target `p` of a growth path relaxed from `x`, the path's last state (its σ, P
/// `warm`; `steps` the path so far): as a path state ([`relax_path_state`], the run's
/// checkpoint `save` written), and if that is not valid reached through the midpoint
/// between the last state reached and `p` (up to [`PATH_HALVINGS`] times; the midpoint's
/// own step halved in turn by [`follow_path`], from the last state again, at once
/// converged). The states on the way join `steps` (a failed midpoint's too, the last not
/// valid); the target's assessed state is returned as it ended.
#[allow(clippy::too_many_arguments)]
pub(super) fn reach_target(
    relaxer: &mut Relaxer,
    gaps: &SelfContactSet,
    mut x: Vec<[f64; 3]>,
    p: &Params,
    m: &FemMethod,
    opts: &RelaxOptions,
    observer: &mut dyn Observer,
    save: &mut dyn FnMut(&RelaxState),
    steps: &mut Vec<PathStep>,
    mut warm: (f64, f64),
) -> Result<Assessed> {
    let mut from = steps.last().map_or(*p, |s| s.params);
    let mut halved = 0;
    loop {
        let r = relax_path_state(
            relaxer,
            &x,
            p,
            opts,
            true,
            "target",
            observer,
            Some(&mut *save),
        )?;
        let a = assess(relaxer, gaps, r, p, m, observer)?;
        if a.valid() || halved == PATH_HALVINGS || steps.is_empty() {
            return Ok(a);
        }
        halved += 1;
        let mid = midpoint(&from, p);
        observer.stage(&format!(
            "the target is not valid from the path's last state ({}): through a = {:.4}, \
             e = {} first (step halved {halved}x)",
            a.reason, mid.area, mid.field
        ));
        relaxer.warm_start(warm.0, warm.1);
        match follow_path(relaxer, gaps, &x, &[from, mid, *p], m, opts, observer)? {
            Ok((xm, more, w)) => {
                steps.extend(more.into_iter().skip(1));
                (x, warm, from) = (xm, w, mid);
                relaxer.warm_start(w.0, w.1);
            }
            Err((_, more)) => {
                steps.extend(more.into_iter().skip(1));
                observer.stage(&format!(
                    "the midpoint a = {:.4}, e = {} is not valid either: the target as it \
                     ended",
                    mid.area, mid.field
                ));
                return Ok(a);
            }
        }
    }
}

/// Hands `st` to the checkpoint `save` every `every` Newton steps (0: never).
fn checkpoint_to(save: &mut Option<&mut dyn FnMut(&RelaxState)>, every: usize, st: &RelaxState) {
    if let Some(f) = save
        .as_deref_mut()
        .filter(|_| every > 0 && st.newton % every == 0)
    {
        f(st);
    }
}

/// The midpoint of `q` and `p` in (a, v, e), the rest of `p`.
pub(super) fn midpoint(q: &Params, p: &Params) -> Params {
    Params {
        area: 0.5 * (q.area + p.area),
        volume: match (q.volume, p.volume) {
            (Some(u), Some(w)) => Some(0.5 * (u + w)),
            (_, w) => w,
        },
        field: 0.5 * (q.field + p.field),
        ..*p
    }
}

/// A state of a growth path relaxed at `p` from `x` (the previous state). The solver state
/// is kept after every Newton step (the last one is the state the run ended in): with
/// `last_resort` (its step cannot be halved any more), a run that ends out of Newton steps
/// (not stalled, not out of multiplier updates) is resumed from it with `max_iterations`
/// more, up to [`PATH_CONTINUATIONS`] times — the same iteration as one run with the
/// larger limit (`Relaxer::relax_with`'s resume) — and if still out of steps relaxed once
/// afresh from where it ended. `label` heads its progress messages; `save` (the run's
/// checkpoint) gets the solver state every `opts.checkpoint_every` Newton steps of each
/// of these runs (the file holds the latest).
#[allow(clippy::too_many_arguments)]
pub(super) fn relax_path_state(
    relaxer: &mut Relaxer,
    x: &[[f64; 3]],
    p: &Params,
    opts: &RelaxOptions,
    last_resort: bool,
    label: &str,
    observer: &mut dyn Observer,
    mut save: Option<&mut dyn FnMut(&RelaxState)>,
) -> Result<Relaxed> {
    let every = opts.checkpoint_every;
    // A state that has lost stability on the way leaves its saddle slowly (the proximal
    // steps follow its negative curvature a little at a time): at (0.7704, 0.6066, e = 0),
    // level 3, 300 steps were not enough.
    let path_opts = RelaxOptions {
        checkpoint_every: 1,
        ..opts.clone()
    };
    let mut last: Option<RelaxState> = None;
    let mut r = {
        let mut obs = |q: &Progress| observer.relax_step(q);
        let mut keep = |st: &RelaxState| {
            checkpoint_to(&mut save, every, st);
            last = Some(st.clone());
        };
        crate::timing::timed("relax", || {
            relaxer.relax_with(x, p, &path_opts, Some(&mut obs), None, Some(&mut keep))
        })?
    };
    let mut limit = opts.max_iterations;
    for more in 1..=PATH_CONTINUATIONS {
        if !last_resort || !matches!(r.reason, RelaxReason::NewtonLimit { .. }) {
            break;
        }
        let Some(from) = last.take() else { break };
        observer.stage(&format!(
            "{label}: out of Newton steps, continued ({more}/{PATH_CONTINUATIONS})"
        ));
        limit += opts.max_iterations;
        let more_opts = RelaxOptions {
            max_iterations: limit,
            ..path_opts.clone()
        };
        let mut obs = |q: &Progress| observer.relax_step(q);
        let mut keep = |st: &RelaxState| {
            checkpoint_to(&mut save, every, st);
            last = Some(st.clone());
        };
        match crate::timing::timed("relax", || {
            relaxer.relax_with(
                x,
                p,
                &more_opts,
                Some(&mut obs),
                Some(&from),
                Some(&mut keep),
            )
        }) {
            Ok(next) => r = next,
            // a state the resume refuses: the run as it ended
            Err(_) => break,
        }
    }
    // Still out of Newton steps: one fresh run from where it ended (its multipliers
    // warm-started at that state's σ and P; penalty, proximal shift, contact set and
    // the multiplier schedule start anew). At (0.7751, 0.6148, e = 0), level 3 (the
    // path to (1.1, 0.7, −50)), 900 resumed steps ended at residual 2.2e-6 while a
    // fresh run from that state converged in 166.
    if last_resort
        && matches!(r.reason, RelaxReason::NewtonLimit { .. })
        && r.positions.iter().flatten().all(|v| v.is_finite())
        && r.sigma.is_finite()
        && r.pressure.is_finite()
    {
        observer.stage(&format!(
            "{label}: out of Newton steps, restarted from its last state"
        ));
        relaxer.warm_start(r.sigma, r.pressure);
        // an iterate may sit outside the wall by a linearisation error (a start may
        // not): scaled about the container's centre until its limit surface is in
        let mut from_x = r.positions.clone();
        if p.confinement == Confinement::Confined {
            let rmax = limit_positions(relaxer.mesh(), &from_x)
                .iter()
                .map(|&q| norm(q))
                .fold(0.0f64, f64::max);
            if rmax > 1.0 {
                from_x.iter_mut().flatten().for_each(|c| *c /= rmax);
            }
        }
        let mut obs = |q: &Progress| observer.relax_step(q);
        // the driver itself keeps to checkpoint_every here
        let mut fwd = |st: &RelaxState| checkpoint_to(&mut save, 1, st);
        match crate::timing::timed("relax", || {
            relaxer.relax_with(&from_x, p, opts, Some(&mut obs), None, Some(&mut fwd))
        }) {
            Ok(next) => r = next,
            Err(e) => observer.stage(&format!(
                "{label}: the restart was refused ({e}); the run as it ended"
            )),
        }
    }
    Ok(r)
}

/// What [`follow_path`] gives: the control points, the steps and σ, P of the last state
/// before the target, or the state that stayed invalid and the steps so far.
pub(super) type PathOutcome =
    std::result::Result<(Vec<[f64; 3]>, Vec<PathStep>, (f64, f64)), (Assessed, Vec<PathStep>)>;

/// How often a step of the growth path may be halved.
pub const PATH_HALVINGS: usize = 3;

/// How often a state of the growth path that ran out of Newton steps where its step cannot
/// be halved any more is resumed from its last solver state (each time with the run's
/// `max_iterations` more).
pub const PATH_CONTINUATIONS: usize = 2;

#[cfg(test)]
mod tests {
    use super::*;

    /// The path's events: the first state on the wall, the first with pressed self-contact
    /// rows (the gap a constraint) or found too close (the gap only checked).
    #[test]
    fn a_path_reports_its_first_contact_and_first_self_contact() {
        let step = |k: usize, contacts: usize, pairs: usize, status: &str| PathStep {
            params: Params::new(1.0 + 0.1 * k as f64, Some(0.7), 0.0, Confinement::Confined)
                .unwrap(),
            state: Equilibrium {
                energy: 1.0,
                valid: status == "converged",
                status: status.into(),
                stability_index: Some(0),
                lowest_eigenvalues: None,
                symmetry: None,
                contact_vertices: contacts,
                self_contact_pairs: pairs,
                origin: format!("path {k}"),
            },
            gap_min: None,
        };
        let path = [
            step(0, 0, 0, "converged"),
            step(1, 5, 0, "converged"),
            step(2, 9, 3, "converged"),
        ];
        assert_eq!(
            path_events(&path),
            vec![("first_contact", 1), ("first_self_contact", 2)]
        );
        let checked = [step(0, 0, 0, "converged"), step(1, 0, 0, "self_contact")];
        assert_eq!(path_events(&checked), vec![("first_self_contact", 1)]);
        assert!(path_events(&path[..1]).is_empty());
    }

    /// A state a little outside the wall, within the relaxation's tolerance, still lets a
    /// step fit (the tolerance the relaxation accepts a start with); beyond it, none.
    #[test]
    fn the_wall_test_of_a_step_has_the_relaxations_tolerance() {
        let (mesh, x) = crate::surface::icosphere(2).unwrap();
        let r0 = limit_positions(&mesh, &x)
            .iter()
            .map(|&p| norm(p))
            .fold(0.0f64, f64::max);
        let scaled = |r: f64| -> Vec<[f64; 3]> {
            let k = r / r0;
            x.iter().map(|p| [k * p[0], k * p[1], k * p[2]]).collect()
        };
        let tol = RelaxOptions::default().wall_tolerance;
        assert!(inside(&mesh, &scaled(1.0 + 0.5 * tol), tol));
        assert!(!inside(&mesh, &scaled(1.0 + 0.5 * tol), 0.0));
        assert!(!inside(&mesh, &scaled(1.0 + 2.0 * tol), tol));
        assert!(inside(&mesh, &scaled(0.99), 0.0));
    }
}
