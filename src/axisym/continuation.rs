//! Continuation in e, a or v from a solved state, with contact-topology switching on events
//! (docs/conventions.md §2): a free segment touching the wall opens a ring; a ring whose line force
//! reaches zero is released; a ring where the membrane becomes as flat as the wall opens
//! into a band; a band of zero width closes into a ring. Each event is located by
//! bisection on the parameter, where the old and the new topology describe the same shape,
//! and the new problem is seeded from that shape.

use super::discover::seed_with_angles;
use super::shoot::{
    residual, residual_jacobian, solve_step, ContactKind, Layout, Targets, Topology, Unknown,
};
use super::solution::{polish, rediscover, short_options, AxisymOptions, AxisymSolution};
use super::trace::trace;
use super::validity::TOLERANCES;
use crate::model::Status;
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// The continuation parameter.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Param {
    /// The vesicle's size λ at fixed shape parameters: (a, v) = (λ² a₀, λ³ v₀) at fixed
    /// e — the vesicle grown inside the container (λ = 1: the target).
    Size {
        /// Target reduced area.
        a0: f64,
        /// Target reduced volume.
        v0: f64,
    },
    /// The field e.
    Field,
    /// The reduced area a.
    Area,
    /// The reduced volume v.
    Volume,
}

impl std::fmt::Display for Param {
    /// The parameter's symbol: e, a, v, or λ for the size (the events and reasons print it).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Param::Size { .. } => "the size λ",
            Param::Field => "e",
            Param::Area => "a",
            Param::Volume => "v",
        })
    }
}

/// One accepted point of a continuation path.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PathPoint {
    /// Parameter value.
    pub value: f64,
    /// Energy.
    pub energy: f64,
    /// σ.
    pub sigma: f64,
    /// P.
    pub pressure: f64,
    /// Contact topology (serialised as its name).
    pub topology: Topology,
    /// Contact intervals.
    pub contacts: Vec<[f64; 2]>,
    /// Smallest reaction per area.
    pub contact_pressure_min: Option<f64>,
    /// Smallest line force.
    pub line_force_min: Option<f64>,
    /// ½∫((z·n)² − 1) dA.
    pub flexo_integral: f64,
}

/// Result of a continuation run.
#[derive(Clone, Debug)]
pub struct Continuation {
    /// The last accepted state (at the target if `reached`).
    pub solution: AxisymSolution,
    /// Whether the target was reached with a valid state.
    pub reached: bool,
    /// Accepted points.
    pub path: Vec<PathPoint>,
    /// Topology switches and failures, in order (their `Display` is the text the CLI
    /// prints).
    pub events: Vec<Event>,
    /// When the target lies in a stretch the path had to leave out (a polar cap opening,
    /// exponentially thin near its touch), the value past it where `solution` sits.
    pub resume: Option<f64>,
    /// The states of the last polar cap opened, from its touch outward (thin caps: later
    /// targets between two of them are interpolated from that pair).
    pub thin_states: Vec<AxisymSolution>,
    /// The states before `solution` on its layout (at most two, oldest first), for the
    /// predictor of a next step.
    pub(crate) history: Vec<Past>,
}

/// A change of the contact topology suggested by an invalid converged state (the rules of
/// [`switch_for`], in the order they are tried). `t` is a polar angle from the south pole.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TopologyChange {
    /// A ring whose line force F is negative (the wall would pull) is released.
    RingReleased {
        /// The ring's angle.
        t: f64,
    },
    /// The membrane is flatter than the wall at a ring (ψ' < 1): the ring opens into a
    /// band.
    RingOpened {
        /// The ring's angle.
        t: f64,
    },
    /// A band of negative width closes into a ring at its mid angle.
    BandClosed {
        /// The mid angle of the band.
        t: f64,
    },
    /// A pole reached the wall: a polar cap opens (a point contact at the axis would need
    /// a point force, which no regular profile carries).
    CapOpened {
        /// The south pole (else the north one).
        south: bool,
    },
    /// A free segment left the container: a ring opens where it touches the wall.
    Touched {
        /// The angle of the segment's point farthest out.
        t: f64,
    },
    /// A free sheet came closer than the gap to a sheet on the wall: a shell ring forms
    /// there (docs/self-contact.md §4).
    ShellTouched {
        /// The polar angle of the free sheet's closest point.
        t: f64,
    },
    /// A neck came closer than the gap to its mirror image: it closes to the gap, a neck
    /// ring at its narrowest place.
    NeckClosed {
        /// The height of the neck.
        z: f64,
    },
    /// A self-contact ring whose line force is negative (the sheets would pull) is
    /// released.
    SelfReleased {
        /// Its position (ρ, z).
        at: [f64; 2],
    },
}

impl std::fmt::Display for TopologyChange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            TopologyChange::RingReleased { t } => {
                write!(f, "ring at t = {t:.4} released (line force < 0)")
            }
            TopologyChange::RingOpened { t } => write!(f, "ring at t = {t:.4} opened into a band"),
            TopologyChange::BandClosed { t } => write!(f, "band closed into a ring at t = {t:.4}"),
            TopologyChange::CapOpened { south } => write!(
                f,
                "the {} pole reached the wall: a cap opened",
                if south { "south" } else { "north" }
            ),
            TopologyChange::Touched { t } => {
                write!(
                    f,
                    "a free segment touched the wall at t = {t:.4}: ring opened"
                )
            }
            TopologyChange::ShellTouched { t } => write!(
                f,
                "a free sheet reached the gap to the sheet on the wall at t = {t:.4}: shell \
                 ring formed"
            ),
            TopologyChange::NeckClosed { z } => {
                write!(
                    f,
                    "the neck at z = {z:.4} closed to the gap: neck ring formed"
                )
            }
            TopologyChange::SelfReleased { at } => write!(
                f,
                "self-contact ring at (ρ, z) = ({:.4}, {:.4}) released (line force < 0)",
                at[0], at[1]
            ),
        }
    }
}

/// An event of a continuation run: a topology switch at the parameter value `at` (where
/// bisection located it), or why the run stopped. `Display` gives the line the CLI prints
/// (`event: ...` of `flexovesicle sweep`).
#[derive(Clone, Debug)]
pub enum Event {
    /// The topology switched by a local rule and the new problem converged.
    Switched {
        /// The continuation parameter.
        param: Param,
        /// Where the event was located.
        at: f64,
        /// The switch.
        change: TopologyChange,
    },
    /// A polar cap opened past a pole's touch; it is exponentially thin there
    /// (α ∝ exp(−c/(x − x*))), so it was solved at held widths: the thinnest and the widest
    /// cap resolved, (α, x) each.
    ThinCapOpened {
        /// The continuation parameter.
        param: Param,
        /// Where the touch was located.
        at: f64,
        /// The switch (a [`TopologyChange::CapOpened`]).
        change: TopologyChange,
        /// (α, x) of the thinnest cap resolved.
        thinnest: (f64, f64),
        /// (α, x) of the widest cap resolved.
        widest: (f64, f64),
    },
    /// The switched problem did not converge, but the contact set rediscovered from the
    /// shape did.
    SwitchRediscovered {
        /// The continuation parameter.
        param: Param,
        /// Where the event was located.
        at: f64,
        /// The switch tried.
        change: TopologyChange,
        /// Why the switched problem failed.
        why: String,
        /// The rediscovered topology.
        found: Topology,
    },
    /// The switched problem did not converge and rediscovery found nothing: the run stops.
    SwitchFailed {
        /// The continuation parameter.
        param: Param,
        /// Where the event was located.
        at: f64,
        /// The switch tried.
        change: TopologyChange,
        /// Why the switched problem failed.
        why: String,
    },
    /// No local rule applied to the invalid state; the contact set rediscovered from its
    /// shape converged.
    Rediscovered {
        /// The continuation parameter.
        param: Param,
        /// Where the event was located.
        at: f64,
        /// Why the state at `at` is invalid.
        reason: String,
        /// Its topology.
        from: Topology,
        /// The rediscovered topology.
        found: Topology,
    },
    /// No local rule applied and rediscovery found nothing: the run stops.
    NoValidSwitch {
        /// The continuation parameter.
        param: Param,
        /// Where the event was located.
        at: f64,
        /// Why the state at `at` is invalid.
        reason: String,
        /// Its topology.
        topology: Topology,
    },
    /// More than [`MAX_SWITCHES`] switches in one run: it stops.
    TooManySwitches,
    /// The step fell below its minimum at `x` (a fold of the family, or a failing
    /// topology): the run stops.
    Stalled {
        /// The continuation parameter.
        param: Param,
        /// The last value reached.
        x: f64,
    },
    /// [`MAX_TRIALS`] trial steps were taken without reaching the target: the run stops.
    GaveUp {
        /// The continuation parameter.
        param: Param,
        /// The last value reached.
        x: f64,
    },
}

impl std::fmt::Display for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Event::Switched { param, at, change } => write!(f, "at {param} = {at:.6}: {change}"),
            Event::ThinCapOpened {
                param,
                at,
                change,
                thinnest,
                widest,
            } => write!(
                f,
                "at {param} = {at:.6}: {change}; it is exponentially thin near \
                 the touch (α ∝ exp(−c/(x − x*))): α = {:.1e} rad at {:.6}, \
                 {:.1e} rad at {:.6}",
                thinnest.0, thinnest.1, widest.0, widest.1,
            ),
            Event::SwitchRediscovered {
                param,
                at,
                change,
                why,
                found,
            } => write!(
                f,
                "at {param} = {at:.6}: {change}, but it did not converge ({why}); \
                 rediscovered: {found}"
            ),
            Event::SwitchFailed {
                param,
                at,
                change,
                why,
            } => write!(
                f,
                "at {param} = {at:.6}: {change}, but the new topology did not converge ({why})"
            ),
            Event::Rediscovered {
                param,
                at,
                reason,
                from,
                found,
            } => write!(
                f,
                "at {param} = {at:.6}: {reason} ({from}); rediscovered: {found}"
            ),
            Event::NoValidSwitch {
                param,
                at,
                reason,
                topology,
            } => write!(
                f,
                "at {param} = {at:.6}: {reason} ({topology}); no valid switch found"
            ),
            Event::TooManySwitches => write!(f, "too many topology switches"),
            Event::Stalled { param, x } => write!(
                f,
                "continuation stalled at {param} = {x:.6} (a fold of the family, or a failing \
                 topology)"
            ),
            Event::GaveUp { param, x } => write!(
                f,
                "continuation gave up after {MAX_TRIALS} trial steps at {param} = {x:.6}"
            ),
        }
    }
}

/// The events of a run joined by `; ` (the trace and the reports).
pub fn join_events(events: &[Event]) -> String {
    events
        .iter()
        .map(|e| e.to_string())
        .collect::<Vec<_>>()
        .join("; ")
}

/// Trial steps of one continuation run before it gives up.
const MAX_TRIALS: usize = 400;

/// Topology switches of one continuation run before it stops.
const MAX_SWITCHES: usize = 12;

/// An accepted state of a path: its unknowns θ and the parameter value x, on the layout
/// with unknowns `unknowns`.
#[derive(Clone, Debug)]
pub(crate) struct Past {
    unknowns: Vec<Unknown>,
    theta: Vec<f64>,
    x: f64,
}

/// The Lagrange weights `ℓ_i(x) = Π_{j≠i} (x − x_j)/(x_i − x_j)` of distinct nodes `x_i`:
/// the polynomial through `(x_i, y_i)` is `Σ ℓ_i(x) y_i` at `x`.
fn lagrange_weights(nodes: &[f64], x: f64) -> Vec<f64> {
    (0..nodes.len())
        .map(|i| {
            (0..nodes.len())
                .filter(|&j| j != i)
                .map(|j| (x - nodes[j]) / (nodes[i] - nodes[j]))
                .product()
        })
        .collect()
}

/// `Σ_i w_i v_i` over the first `len` entries of the vectors `v_i`.
fn combine<'a>(vs: impl Iterator<Item = &'a [f64]> + Clone, w: &[f64], len: usize) -> Vec<f64> {
    (0..len)
        .map(|k| vs.clone().zip(w).map(|(v, wi)| wi * v[k]).sum())
        .collect()
}

/// [`at`] from a predictor through the past states of the path and `s`: the polynomial in
/// x through them (up to quadratic, O(Δx³) off the path where it is smooth), corrected by
/// chord/Broyden steps on the stored Jacobian; [`at`] (tangent predictor) if that fails or
/// there is no past on this layout.
fn at_predicted(
    s: &AxisymSolution,
    hist: &[Past],
    p: Param,
    x: f64,
    opts: &AxisymOptions,
) -> Option<AxisymSolution> {
    let pts: Vec<(&[f64], f64)> = hist
        .iter()
        .filter(|h| h.unknowns == s.layout.unknowns && h.theta.len() == s.theta.len())
        .map(|h| (h.theta.as_slice(), h.x))
        .chain(std::iter::once((s.theta.as_slice(), value_of(s, p))))
        .collect();
    let distinct = pts
        .windows(2)
        .all(|w| (w[1].1 - w[0].1).abs() > 1e-12 * w[1].1.abs().max(1.0));
    if pts.len() >= 2 && distinct {
        let nodes: Vec<f64> = pts.iter().map(|p| p.1).collect();
        let w = lagrange_weights(&nodes, x);
        let th = combine(pts.iter().map(|p| p.0), &w, s.theta.len());
        let mut o = *opts;
        o.newton.lm_fallback = false;
        o.newton.max_iter = o.newton.max_iter.min(STEP_NEWTON_ITERS);
        o.newton.max_backtracks = o.newton.max_backtracks.min(STEP_BACKTRACKS);
        let q = params_at(&s.params, p, x);
        if let Some(r) = s
            .resolve_predicted(&q, &th, &o)
            .filter(|r| r.residual <= o.newton.tol)
        {
            return Some(r);
        }
    }
    at(s, p, x, opts)
}

fn point(s: &AxisymSolution, value: f64) -> PathPoint {
    PathPoint {
        value,
        energy: s.eval.energy,
        sigma: s.sigma,
        pressure: s.pressure,
        topology: s.topology.clone(),
        contacts: s.eval.contacts.clone(),
        contact_pressure_min: s.eval.contact_pressure_min,
        line_force_min: s.eval.line_force_min,
        flexo_integral: s.eval.flexo_integral,
    }
}

fn value_of(s: &AxisymSolution, p: Param) -> f64 {
    match p {
        Param::Size { a0, .. } => (s.params.area / a0).sqrt(),
        Param::Field => s.params.field,
        Param::Area => s.params.area,
        Param::Volume => s.params.volume.unwrap_or(f64::NAN),
    }
}

/// Newton iterations allowed from a predicted point of a thin-cap path (a predictor that
/// needs more was too far: the step is shortened).
const PREDICTED_NEWTON_ITERS: usize = 8;

/// Newton iterations allowed per seed when a polar cap is looked for past its touch.
const PROBE_NEWTON_ITERS: usize = 25;

/// Newton iterations allowed per continuation step: a step that needs more is too long.
const STEP_NEWTON_ITERS: usize = 25;

/// Line-search halvings allowed per Newton iteration of a continuation step.
const STEP_BACKTRACKS: usize = 6;

fn at(s: &AxisymSolution, p: Param, x: f64, opts: &AxisymOptions) -> Option<AxisymSolution> {
    // continuation steps are short: no Levenberg–Marquardt, a failed step is shortened
    let mut opts = *opts;
    opts.newton.lm_fallback = false;
    opts.newton.max_iter = opts.newton.max_iter.min(STEP_NEWTON_ITERS);
    opts.newton.max_backtracks = opts.newton.max_backtracks.min(STEP_BACKTRACKS);
    let q = params_at(&s.params, p, x);
    s.resolve(q.area, q.volume.unwrap_or(f64::NAN), q.field, &opts)
}

/// A converged state that is not a valid equilibrium (it leaves the container, the wall
/// pulls, it crosses itself, a band has negative width): an event of the path. A Newton
/// run that stalled or ran out of iterations is not one, whatever its residual.
fn is_event(s: &AxisymSolution) -> bool {
    s.residual < 1e-9
        && matches!(
            s.status,
            Status::NegativeReaction
                | Status::OutsideContainer
                | Status::SelfIntersecting
                | Status::SelfContact
                | Status::NoSolutionOnBranch
        )
}

/// `params` with the continuation parameter `p` set to `x`.
fn params_at(params: &crate::model::Params, p: Param, x: f64) -> crate::model::Params {
    let mut q = *params;
    match p {
        Param::Size { a0, v0 } => {
            q.area = a0 * x * x;
            q.volume = Some(v0 * x * x * x);
        }
        Param::Field => q.field = x,
        Param::Area => q.area = x,
        Param::Volume => q.volume = Some(x),
    }
    q
}

/// The shooting problem of a layout with the continuation parameter as an unknown: θ_ext
/// (its field entry set from x) and the targets at x, and ∂R/∂x.
struct FreeParam<'a> {
    lay: &'a Layout,
    params: crate::model::Params,
    param: Param,
}

impl FreeParam<'_> {
    fn at(&self, th: &[f64], x: f64) -> (Vec<f64>, Targets) {
        let q = params_at(&self.params, self.param, x);
        let mut t = th.to_vec();
        t[self.lay.n] = q.field;
        (
            t,
            Targets {
                area: q.area,
                volume: q.volume.unwrap_or(f64::NAN),
            },
        )
    }

    /// ∂R/∂x from the Jacobian J (last column ∂R/∂e): the field column, or the area and
    /// volume rows' −∂a/∂x, −∂v/∂x.
    fn column(&self, j: &DMatrix<f64>, x: f64) -> Vec<f64> {
        let mut c = vec![0.0; j.nrows()];
        match self.param {
            Param::Field => c
                .iter_mut()
                .enumerate()
                .for_each(|(i, ci)| *ci = j[(i, self.lay.n)]),
            Param::Area => c[0] = -1.0,
            Param::Volume => c[1] = -1.0,
            Param::Size { a0, v0 } => {
                c[0] = -2.0 * a0 * x;
                c[1] = -3.0 * v0 * x * x;
            }
        }
        c
    }
}

/// Solves R = 0 on the layout of `fp` with the unknown θ[fix] (a cap angle) held and the
/// continuation parameter x free instead, from (θ, x): Newton steps on the Jacobian with
/// column `fix` replaced by ∂R/∂x (backtracking on max |R|), and chord steps with the last
/// Jacobian while they halve max |R|. Near a pole's touch the cap angle α is exponentially
/// sensitive to x (α ∝ exp(−c/(x − x*))), so x(α) is the well-posed direction. Returns the
/// solution (θ_ext, x); at most `max_jac` Jacobians.
fn solve_cap_fixed(
    fp: &FreeParam,
    th0: &[f64],
    x0: f64,
    fix: usize,
    opts: &AxisymOptions,
    max_jac: usize,
) -> Option<(Vec<f64>, f64)> {
    let (lay, n) = (fp.lay, fp.lay.n);
    let ode = &opts.newton.ode;
    let norm = |r: &[f64]| r.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    // the unknowns: θ[i] for i < n, i ≠ fix, and x in the slot of `fix`
    let step = |th: &[f64], x: f64, dx: &nalgebra::DVector<f64>, lam: f64| -> (Vec<f64>, f64) {
        let mut t = th.to_vec();
        for i in (0..n).filter(|&i| i != fix) {
            t[i] += lam * dx[i];
        }
        (t, x + lam * dx[fix])
    };
    let eval = |th: &[f64], x: f64| {
        let (t, tg) = fp.at(th, x);
        residual(lay, &t, &tg, ode, None).ok().map(|r| (t, r))
    };
    let (mut th, mut r) = eval(th0, x0)?;
    let mut x = x0;
    let mut jac: Option<DMatrix<f64>> = None;
    let mut jacobians = 0;
    loop {
        let res = norm(&r);
        if res <= opts.newton.tol {
            return Some((th, x));
        }
        let Some(a) = jac.as_ref() else {
            if jacobians == max_jac {
                return None;
            }
            let (t, tg) = fp.at(&th, x);
            let (_, j) = residual_jacobian(lay, &t, &tg, ode).ok()?;
            jacobians += 1;
            let cx = fp.column(&j, x);
            let a = DMatrix::from_fn(r.len(), n, |i, k| if k == fix { cx[i] } else { j[(i, k)] });
            // a fresh Newton step with backtracking on max |R|
            let dx = solve_step(&a, &r)?;
            jac = Some(a);
            let mut lam = 1.0;
            let mut accepted = false;
            for _ in 0..12 {
                let (t, xt) = step(&th, x, &dx, lam);
                if let Some((t, rt)) = eval(&t, xt).filter(|(_, rt)| norm(rt) < res) {
                    (th, x, r) = (t, xt, rt);
                    accepted = true;
                    break;
                }
                lam *= 0.5;
            }
            if !accepted {
                return None;
            }
            if lam < 1.0 {
                jac = None; // far from the solution: keep Newton
            }
            continue;
        };
        // a chord step: kept while it cuts max |R| at least in half
        let dx = solve_step(a, &r)?;
        let (t, xt) = step(&th, x, &dx, 1.0);
        match eval(&t, xt) {
            Some((t, rt)) if norm(&rt) < 0.5 * res => (th, x, r) = (t, xt, rt),
            _ => jac = None,
        }
    }
}

/// Width (rad) below which a polar cap counts as thin: continuation then runs through
/// [`thin_cap_at`] rather than by steps at a fixed parameter, in which Newton's method
/// crawls.
const THIN: f64 = 0.03;

/// The θ index of the angle of the south (`south`) or north cap of a layout.
fn cap_index(lay: &Layout, south: bool) -> Option<usize> {
    let u = if south {
        Unknown::ContactEnd(0)
    } else {
        Unknown::ContactStart(lay.topo.contacts.len().checked_sub(1)?)
    };
    lay.index(u)
}

/// The width of the south or north cap of contact intervals `c` (0 without one).
fn cap_width(c: &[[f64; 2]], south: bool) -> f64 {
    if south {
        c.first().map_or(0.0, |c| c[1])
    } else {
        PI - c.last().map_or(PI, |c| c[0])
    }
}

/// ln of a cap's width from its edge angle t, and back.
fn ln_width(t: f64, south: bool) -> f64 {
    if south {
        t.ln()
    } else {
        (PI - t).ln()
    }
}

fn edge_of(b: f64, south: bool) -> f64 {
    if south {
        b.exp()
    } else {
        PI - b.exp()
    }
}

/// The θ index of the thinnest polar cap of `s` and whether it is the south one, if it is
/// thinner than [`THIN`].
fn thin_cap(s: &AxisymSolution) -> Option<(usize, bool)> {
    let topo = &s.topology.contacts;
    [
        (true, ContactKind::SouthCap),
        (false, ContactKind::NorthCap),
    ]
    .into_iter()
    .find(|&(south, kind)| {
        let end = if south { topo.first() } else { topo.last() };
        end == Some(&kind) && cap_width(&s.eval.contacts, south) < THIN
    })
    .and_then(|(south, _)| cap_index(&s.layout, south).map(|i| (i, south)))
}

/// The state at `target` of the continuation parameter on the topology of `s`, which has
/// a thin polar cap (θ index `fix`): the secant method on ln α for x(α) = target, each x(α)
/// from [`solve_cap_fixed`], then a polish at fixed x. None if it does not converge or the
/// state is not a valid equilibrium.
fn thin_cap_at(
    s: &AxisymSolution,
    param: Param,
    fix: usize,
    south: bool,
    target: f64,
    opts: &AxisymOptions,
) -> Option<AxisymSolution> {
    thin_cap_from(s, None, param, fix, south, target, opts)
}

/// [`thin_cap_at`] with the secant started from `s` and `other` (a second state on the same
/// layout, e.g. the two states of a cap opening that bracket the target) rather than from
/// `s` and a point half a unit of ln α away.
fn thin_cap_from(
    s: &AxisymSolution,
    other: Option<&AxisymSolution>,
    param: Param,
    fix: usize,
    south: bool,
    target: f64,
    opts: &AxisymOptions,
) -> Option<AxisymSolution> {
    let fp = FreeParam {
        lay: &s.layout,
        params: s.params,
        param,
    };
    let n = fp.lay.n;
    let (mut t0, mut x0, mut b0) = (
        s.theta.clone(),
        value_of(s, param),
        ln_width(s.theta[fix], south),
    );
    let (mut t1, mut x1, mut b1);
    if let Some(o) = other.filter(|o| o.layout.unknowns == s.layout.unknowns) {
        (t1, x1, b1) = (
            o.theta.clone(),
            value_of(o, param),
            ln_width(o.theta[fix], south),
        );
    } else {
        // a second point half a unit of ln α away (toward the wider cap unless it is wide)
        b1 = if b0 < (0.25f64).ln() {
            b0 + 0.5
        } else {
            b0 - 0.5
        };
        let mut th = t0.clone();
        th[fix] = edge_of(b1, south);
        (t1, x1) = solve_cap_fixed(&fp, &th, x0, fix, opts, PREDICTED_NEWTON_ITERS)?;
    }
    for _ in 0..40 {
        if (x1 - target).abs() <= 1e-12 * target.abs().max(1.0) {
            break;
        }
        if (x1 - x0).abs() < 1e-300 {
            return None;
        }
        // a secant step, at most one unit of ln α, shortened while its solve fails
        let mut db = ((target - x1) * (b1 - b0) / (x1 - x0)).clamp(-1.0, 1.0);
        let mut next = None;
        for _ in 0..5 {
            let b2 = b1 + db;
            if b2 > (0.5f64).ln() {
                return None; // not a thin cap any more
            }
            let w = db / (b1 - b0);
            let mut th: Vec<f64> = (0..=n).map(|i| t1[i] + w * (t1[i] - t0[i])).collect();
            th[fix] = edge_of(b2, south);
            let xp = x1 + w * (x1 - x0);
            if let Some((t2, x2)) = solve_cap_fixed(&fp, &th, xp, fix, opts, PREDICTED_NEWTON_ITERS)
            {
                next = Some((t2, x2, b2));
                break;
            }
            db *= 0.5;
        }
        let (t2, x2, b2) = next?;
        trace(|| format!("  secant: ln α = {b2:.4}, x = {x2:.8}"));
        (t0, x0, b0) = (t1, x1, b1);
        (t1, x1, b1) = (t2, x2, b2);
    }
    let (t, _) = fp.at(&t1, target);
    let r = polish(
        &params_at(&s.params, param, target),
        fp.lay,
        &t,
        s.branch,
        opts,
    )?;
    r.status.is_valid().then_some(r)
}

/// Opens a polar cap past the value `x` of the continuation parameter where the pole
/// touched the wall.
///
/// The opening is singular: a pole cannot carry a point force (the membrane beside it would
/// leave the container, docs/conventions.md §2), so the wall's push at the pole is carried by a cap
/// edge whose line force F balances the other contacts; matching ψ' = 1 at an edge of
/// radius α against the point-force profile (curvature ∝ F ln r) gives α ∝ exp(−c/F),
/// exponentially small while F grows from 0, i.e. α ∝ exp(−c/(x − x*)). So the cap is
/// solved with its angle held and x free ([`solve_cap_fixed`]): a cap of a few hundredths
/// of a radian first, seeded from the touching shape, then ever thinner caps back toward
/// the touch (ln α falling by 0.5 per point at first, up to ln 10, down to α = 1e-10; a
/// failed point halves the step), each predicted from the previous two. Returns the valid
/// states in order of increasing α, i.e. from the touch outward.
#[allow(clippy::too_many_arguments)]
fn open_cap(
    touch: &AxisymSolution,
    topo: &Topology,
    base_angles: &[(f64, f64)],
    south: bool,
    param: Param,
    x: f64,
    dir: f64,
    opts: &AxisymOptions,
) -> Option<Vec<AxisymSolution>> {
    let pts: Vec<[f64; 2]> = touch.eval.samples.iter().map(|q| [q.rho, q.z]).collect();
    let lay = Layout::new(topo, pts[0][1]);
    let fp = FreeParam {
        lay: &lay,
        params: touch.params,
        param,
    };
    let n = lay.n;
    let fix = cap_index(&lay, south)?;
    let to_state = |th: &[f64], x: f64| -> Option<AxisymSolution> {
        let (t, _) = fp.at(th, x);
        let s = polish(
            &params_at(&touch.params, param, x),
            &lay,
            &t,
            touch.branch,
            opts,
        )?;
        s.status.is_valid().then_some(s)
    };
    for al in [0.03, 0.01, 0.1] {
        let mut a = base_angles.to_vec();
        if south {
            a.insert(0, (0.0, al));
        } else {
            a.push((PI - al, PI));
        }
        let th = seed_with_angles(
            &pts,
            topo,
            &a,
            touch.sigma,
            touch.pressure,
            touch.params.field,
        );
        let tp = std::time::Instant::now();
        let probe = solve_cap_fixed(&fp, &th, x, fix, opts, PROBE_NEWTON_ITERS);
        trace(|| {
            format!(
                "open_cap: probe α = {al}: {:?} in {:.4} s",
                probe.as_ref().map(|p| p.1),
                tp.elapsed().as_secs_f64()
            )
        });
        let Some((t0, x0)) = probe else {
            continue;
        };
        if (x0 - x) * dir <= 0.0 {
            continue; // a cap on the wrong side of the touch
        }
        let Some(s0) = to_state(&t0, x0) else {
            continue;
        };
        // thinner caps toward the touch
        let mut out = vec![s0];
        let mut b = ln_width(t0[fix], south);
        // the last (up to three) points (ln α, θ, x): the predictor is the polynomial in
        // ln α through them
        let mut past: Vec<(f64, Vec<f64>, f64)> = vec![(b, t0, x0)];
        let mut db = 0.5;
        while b > (1e-10f64).ln() && db > 0.05 {
            let bn = b - db;
            let nodes: Vec<f64> = past.iter().map(|p| p.0).collect();
            let w = lagrange_weights(&nodes, bn);
            let mut th = combine(past.iter().map(|p| p.1.as_slice()), &w, n + 1);
            th[fix] = edge_of(bn, south);
            let xp: f64 = past.iter().zip(&w).map(|(p, wi)| wi * p.2).sum();
            let t0 = std::time::Instant::now();
            let solved = solve_cap_fixed(&fp, &th, xp, fix, opts, PREDICTED_NEWTON_ITERS)
                .filter(|(_, xn)| (xn - x) * dir > 0.0);
            let t1 = t0.elapsed().as_secs_f64();
            let next = solved.and_then(|(tn, xn)| to_state(&tn, xn).map(|sn| (tn, xn, sn)));
            trace(|| {
                format!(
                    "open_cap: ln α = {bn:.3}: {} in {t1:.4} s + state {:.4} s",
                    next.as_ref()
                        .map_or("failed".to_string(), |n| format!("x = {:.6}", n.1)),
                    t0.elapsed().as_secs_f64() - t1
                )
            });
            let Some((tn, xn, sn)) = next else {
                db *= 0.5;
                continue;
            };
            out.push(sn);
            past.push((bn, tn, xn));
            if past.len() > 3 {
                past.remove(0);
            }
            b = bn;
            db = (db * 1.5).min(std::f64::consts::LN_10);
        }
        out.reverse();
        return Some(out);
    }
    None
}

/// A topology switch: the new topology, candidate contact angles to seed it with, and the
/// change that leads to it.
struct Switch {
    /// The new topology.
    topology: Topology,
    /// Candidate contact angles (t_a, t_b) per contact of `topology`, tried in order.
    seeds: Vec<Vec<(f64, f64)>>,
    /// What changed.
    change: TopologyChange,
}

/// The axial shift of a no-contact state that minimises the largest |x| of its profile
/// (golden section on the samples' ρ² + (z + dz)²), and that largest |x|.
fn centring_shift(s: &AxisymSolution) -> (f64, f64) {
    let pts: Vec<[f64; 2]> = s.eval.samples.iter().map(|q| [q.rho, q.z]).collect();
    let r2max = |dz: f64| {
        pts.iter()
            .map(|p| p[0] * p[0] + (p[1] + dz) * (p[1] + dz))
            .fold(0.0, f64::max)
    };
    let (mut lo, mut hi) = (-0.5f64, 0.5f64);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..45 {
        let (a, b) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if r2max(a) < r2max(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    let dz = 0.5 * (lo + hi);
    (dz, r2max(dz).sqrt())
}

/// `s` (no contact) translated along the axis by `dz`: the problem re-pinned there and
/// polished (the shape and energy are those of `s`). None unless valid.
fn shifted(s: &AxisymSolution, dz: f64, opts: &AxisymOptions) -> Option<AxisymSolution> {
    let z0 = s.eval.samples.first()?.z;
    let lay = Layout::new(&s.topology, z0 + dz);
    let mut th = s.theta.clone();
    let iz = lay.index(Unknown::EndHeight)?;
    th[iz] += dz;
    let r = polish(&s.params, &lay, &th, s.branch, opts)?;
    r.status.is_valid().then_some(r)
}

/// A step's result, fitted inside when it is a no-contact state that left the container:
/// translated along the axis by [`centring_shift`] (a free shape's position is a zero mode
/// that only the wall fixes), so the wall is touched only where the shape no longer fits,
/// not wherever its position drifted to (each such touch would be an event to locate). The
/// state and the shift applied (0 if none: no shift fits it, or the polish failed).
fn fitted(s: AxisymSolution, opts: &AxisymOptions) -> (AxisymSolution, f64) {
    if !s.topology.contacts.is_empty() || s.status != Status::OutsideContainer {
        return (s, 0.0);
    }
    let (dz, rmax) = centring_shift(&s);
    if rmax >= 1.0 {
        return (s, 0.0);
    }
    match shifted(&s, dz, opts) {
        Some(r) => (r, dz),
        None => (s, 0.0),
    }
}

/// The sample of `samples` nearest to the point (ρ, z) = (q₀, q₁).
fn nearest_sample<'a>(
    samples: impl Iterator<Item = &'a super::shoot::ProfileSample>,
    q: [f64; 3],
) -> Option<&'a super::shoot::ProfileSample> {
    samples.min_by(|a, b| {
        (a.rho - q[0])
            .hypot(a.z - q[1])
            .total_cmp(&(b.rho - q[0]).hypot(b.z - q[1]))
    })
}

/// The seeds of a self-contact ring inserted into `bad`'s topology where it touched
/// (`topo`, θ_ext `th` from [`seed_with_angles`]): the ring's launch momenta are `bad`'s at
/// that point (continuous there, the line force being zero at the touch), and the line
/// force at each wall edge launching a segment is `bad`'s there (the polyline seed has
/// none).
fn seed_inserted_ring(bad: &AxisymSolution, topo: &Topology, th: &mut [f64]) {
    let lay = Layout::new(topo, 0.0);
    let old = &bad.topology.contacts;
    let Some(k) = (0..topo.contacts.len()).find(|&k| old.get(k) != Some(&topo.contacts[k])) else {
        return;
    };
    if let Some(it) = lay.index(Unknown::RingAngle(k)) {
        let q = topo.contacts[k].ring_point(th[it]);
        let near = nearest_sample(bad.eval.samples.iter().filter(|p| p.momenta.is_some()), q);
        if let Some(m) = near.and_then(|p| p.momenta) {
            for (u, v) in [
                (Unknown::RingPPsi(k), m[0]),
                (Unknown::RingPRho(k), m[1]),
                (Unknown::RingPz(k), m[2]),
            ] {
                if let Some(i) = lay.index(u) {
                    th[i] = v;
                }
            }
        }
    }
    for j in 0..topo.contacts.len() {
        let (Some(i), Some(ie)) = (
            lay.index(Unknown::LineForce(j)),
            lay.index(Unknown::ContactEnd(j)),
        ) else {
            continue;
        };
        let t = th[ie];
        if let Some(f) = bad
            .eval
            .line_forces
            .iter()
            .min_by(|a, b| (a[0] - t).abs().total_cmp(&(b[0] - t).abs()))
        {
            th[i] = f[1];
        }
    }
}

/// θ_ext of `bad` carried over to `topo`, its topology with one ring removed (released at
/// zero line force, so the rest of the state is a solution still): every unknown keeps its
/// value, the contact indices after the ring shift down, and the two free segments the
/// ring separated become one of their summed length. None if `topo` is not that.
fn theta_without_ring(bad: &AxisymSolution, topo: &Topology) -> Option<Vec<f64>> {
    let old = &bad.topology.contacts;
    if old.len() != topo.contacts.len() + 1 {
        return None;
    }
    let r = (0..old.len()).find(|&k| topo.contacts.get(k) != Some(&old[k]))?;
    if !old[r].is_ring() || old[..r] != topo.contacts[..r] || old[r + 1..] != topo.contacts[r..] {
        return None;
    }
    let lay_old = Layout::new(&bad.topology, 0.0);
    let lay = Layout::new(topo, 0.0);
    let get = |u: Unknown| lay_old.index(u).map(|i| bad.theta[i]);
    let up = |k: usize| if k >= r { k + 1 } else { k };
    let mut th = vec![0.0; lay.n + 1];
    th[lay.n] = bad.theta[lay_old.n];
    for (i, &u) in lay.unknowns.iter().enumerate() {
        th[i] = match u {
            Unknown::ContactStart(k) => get(Unknown::ContactStart(up(k)))?,
            Unknown::ContactEnd(k) => get(Unknown::ContactEnd(up(k)))?,
            Unknown::RingAngle(k) => get(Unknown::RingAngle(up(k)))?,
            Unknown::LineForce(k) => get(Unknown::LineForce(up(k)))?,
            Unknown::RingPPsi(k) => get(Unknown::RingPPsi(up(k)))?,
            Unknown::RingPRho(k) => get(Unknown::RingPRho(up(k)))?,
            Unknown::RingPz(k) => get(Unknown::RingPz(up(k)))?,
            Unknown::SelfRho(k) => get(Unknown::SelfRho(up(k)))?,
            Unknown::SelfZ(k) => get(Unknown::SelfZ(up(k)))?,
            Unknown::SelfPsi(k) => get(Unknown::SelfPsi(up(k)))?,
            Unknown::Length(j) if j == r => get(Unknown::Length(r))? + get(Unknown::Length(r + 1))?,
            Unknown::Length(j) => get(Unknown::Length(if j > r { j + 1 } else { j }))?,
            other => get(other)?,
        };
    }
    Some(th)
}

/// The switches of self-contact (docs/self-contact.md §4): a ring of self-contact whose
/// line force is negative is released; a state in self-contact (its gap below d, status
/// `self_contact`) gains a neck ring where a neck came closer than d to its mirror image, or
/// a shell ring where a free sheet came closer than d to a sheet on the wall. The seeds
/// carry every contact's place ([`seed_with_angles`]: polar angles, a neck's height).
fn self_contact_switch(s: &AxisymSolution) -> Option<Switch> {
    use super::shoot::{Neck, Shell};
    let ev = &s.eval;
    let topo = &s.topology;
    let lay = Layout::new(topo, 0.0);
    // every contact's place, as in θ: (t_a, t_b) of the wall's, the ring unknown of a ring
    let place = |k: usize| -> (f64, f64) {
        let get = |u: Unknown| lay.index(u).map(|i| s.theta[i]);
        match topo.contacts[k] {
            c if c.is_ring() => {
                let t = get(Unknown::RingAngle(k)).unwrap_or(0.0);
                (t, t)
            }
            _ => (
                get(Unknown::ContactStart(k)).unwrap_or(0.0),
                get(Unknown::ContactEnd(k)).unwrap_or(PI),
            ),
        }
    };
    if topo
        .contacts
        .iter()
        .any(|c| matches!(c, ContactKind::SelfRing | ContactKind::SelfPartner(_)))
    {
        return None; // free ring pairs: no switches
    }
    let angles: Vec<(f64, f64)> = (0..topo.contacts.len()).map(place).collect();
    // (r) a self-contact ring pulling: release it
    let selfs: Vec<usize> = (0..topo.contacts.len())
        .filter(|&k| !topo.contacts[k].is_wall())
        .collect();
    for (j, &k) in selfs.iter().enumerate() {
        let r = ev.self_rings.get(j)?;
        if r.force < -TOLERANCES.reaction {
            let mut t = topo.clone();
            t.contacts.remove(k);
            if !t.is_well_formed() {
                return None;
            }
            let mut a = angles.clone();
            a.remove(k);
            return Some(Switch {
                topology: t,
                seeds: vec![a],
                change: TopologyChange::SelfReleased { at: [r.rho, r.z] },
            });
        }
    }
    if s.status != Status::SelfContact {
        return None;
    }
    let g = s.gap.as_ref()?;
    // the arc length of each contact along the profile
    let s_of = |k: usize| -> f64 {
        let q = match topo.contacts[k] {
            c if c.is_ring() => c.ring_point(angles[k].0),
            _ => {
                let t = angles[k].0;
                [t.sin(), -t.cos(), 0.0]
            }
        };
        nearest_sample(ev.samples.iter(), q).map_or(0.0, |p| p.s)
    };
    let psi_at = |sv: f64| {
        ev.samples
            .iter()
            .min_by(|a, b| (a.s - sv).abs().total_cmp(&(b.s - sv).abs()))
            .map(|p| p.psi)
    };
    let (kind, at, change, s_new) = if g.across_axis {
        let z = g.points[0][1];
        let k = ((psi_at(g.s[0])? - PI / 2.0) / PI).round() as i8;
        (
            ContactKind::NeckRing(Neck::new(k, g.d)),
            (z, z),
            TopologyChange::NeckClosed { z },
            g.s[0],
        )
    } else {
        // on the wall: within a wall band or cap, up to the chords of its samples
        // (1.25e-5 inside the circle at their spacing of 0.01)
        let on_wall = |p: [f64; 2]| {
            let t = super::discover::polar(p);
            p[0].hypot(p[1]) > 1.0 - 2e-5
                && ev
                    .contacts
                    .iter()
                    .any(|c| c[1] > c[0] && c[0] <= t && t <= c[1])
        };
        let i = match (on_wall(g.points[0]), on_wall(g.points[1])) {
            (true, false) => 1,
            (false, true) => 0,
            _ => return None,
        };
        let t = super::discover::polar(g.points[i]);
        let turns = ((psi_at(g.s[i])? - t - PI) / (2.0 * PI)).round() as i8;
        (
            ContactKind::ShellRing(Shell::new(turns, g.d)),
            (t, t),
            TopologyChange::ShellTouched { t },
            g.s[i],
        )
    };
    let pos = (0..topo.contacts.len())
        .filter(|&k| s_of(k) < s_new)
        .count();
    let mut t2 = topo.clone();
    t2.contacts.insert(pos, kind);
    if !t2.is_well_formed() || Layout::new(&t2, 0.0).n >= super::shoot::NG {
        return None;
    }
    let mut a = angles;
    a.insert(pos, at);
    Some(Switch {
        topology: t2,
        seeds: vec![a],
        change,
    })
}

/// A topology switch suggested by an invalid (but converged) state: the violations that
/// [`judge`](super::validity::judge) finds, read with the same [`TOLERANCES`], each mapped
/// to a local change, tried in order: a ring pulling (F < 0) is released, a ring where the
/// membrane is flatter than the wall (ψ' < 1) opens into a band, a band of negative width
/// closes into a ring, a free segment outside the container (|x| > 1) touches the wall
/// there (a cap at a pole, else a ring).
fn switch_for(s: &AxisymSolution) -> Option<Switch> {
    let tol = &TOLERANCES;
    let ev = &s.eval;
    let topo = &s.topology;
    if let Some(sw) = self_contact_switch(s) {
        return Some(sw);
    }
    if topo.has_self_contact() {
        // the wall's switches index the contacts of a wall topology; the other events of a
        // topology with self-contact are not followed
        return None;
    }
    let angles: Vec<(f64, f64)> = ev.contacts.iter().map(|c| (c[0], c[1])).collect();
    // (b) a ring whose line force is negative: release it
    let mut lf_iter = ev.line_forces.iter();
    let mut per_contact_lf: Vec<Vec<f64>> = Vec::new();
    for c in &topo.contacts {
        let mut v = Vec::new();
        let edges = match c {
            ContactKind::Ring => 1,
            ContactKind::Band => 2,
            ContactKind::SouthCap | ContactKind::NorthCap => 1,
            ContactKind::SelfRing
            | ContactKind::SelfPartner(_)
            | ContactKind::ShellRing(_)
            | ContactKind::NeckRing(_) => 0,
        };
        for _ in 0..edges {
            if let Some(f) = lf_iter.next() {
                v.push(f[1]);
            }
        }
        per_contact_lf.push(v);
    }
    for (k, c) in topo.contacts.iter().enumerate() {
        if *c == ContactKind::Ring && per_contact_lf[k].iter().any(|&f| f < -tol.reaction) {
            let mut t = topo.clone();
            t.contacts.remove(k);
            let mut a = angles.clone();
            a.remove(k);
            return Some(Switch {
                topology: t,
                seeds: vec![a],
                change: TopologyChange::RingReleased { t: angles[k].0 },
            });
        }
    }
    // (c) membrane flatter than the wall at a ring: it opens into a band
    if ev
        .ring_curvature_margin
        .is_some_and(|m| m < -tol.ring_curvature)
    {
        for (k, c) in topo.contacts.iter().enumerate() {
            if *c == ContactKind::Ring {
                let mut t = topo.clone();
                t.contacts[k] = ContactKind::Band;
                let mut a = angles.clone();
                a[k] = (angles[k].0 - 0.01, angles[k].0 + 0.01);
                return Some(Switch {
                    topology: t,
                    seeds: vec![a],
                    change: TopologyChange::RingOpened { t: angles[k].0 },
                });
            }
        }
    }
    // (d) a band of negative width closes into a ring
    for (k, c) in topo.contacts.iter().enumerate() {
        if *c == ContactKind::Band && angles[k].1 < angles[k].0 {
            let mut t = topo.clone();
            t.contacts[k] = ContactKind::Ring;
            let mid = 0.5 * (angles[k].0 + angles[k].1);
            let mut a = angles.clone();
            a[k] = (mid, mid);
            return Some(Switch {
                topology: t,
                seeds: vec![a],
                change: TopologyChange::BandClosed { t: mid },
            });
        }
    }
    // (a) a free segment leaves the container: a ring opens where it touches
    if ev.max_radius > 1.0 + tol.radius {
        let (imax, q) = ev
            .samples
            .iter()
            .enumerate()
            .filter(|(_, q)| !q.contact)
            .max_by(|a, b| (a.1.rho.hypot(a.1.z)).total_cmp(&b.1.rho.hypot(b.1.z)))?;
        let t = q.rho.atan2(-q.z);
        if t < 0.05 && topo.contacts.first() != Some(&ContactKind::SouthCap) {
            // the south pole reaches the wall: a cap opens (a point contact at the axis would
            // need a point force, which no regular profile carries)
            let mut t2 = topo.clone();
            t2.contacts.insert(0, ContactKind::SouthCap);
            let opts: Vec<Vec<(f64, f64)>> = [0.05, 0.1, 0.2, 0.3, 0.45, 0.6]
                .iter()
                .map(|&al| {
                    let mut a = angles.clone();
                    a.insert(0, (0.0, al));
                    a
                })
                .collect();
            return Some(Switch {
                topology: t2,
                seeds: opts,
                change: TopologyChange::CapOpened { south: true },
            });
        }
        if t > PI - 0.05 && topo.contacts.last() != Some(&ContactKind::NorthCap) {
            let mut t2 = topo.clone();
            t2.contacts.push(ContactKind::NorthCap);
            let opts: Vec<Vec<(f64, f64)>> = [0.05, 0.1, 0.2, 0.3, 0.45, 0.6]
                .iter()
                .map(|&al| {
                    let mut a = angles.clone();
                    a.push((PI - al, PI));
                    a
                })
                .collect();
            return Some(Switch {
                topology: t2,
                seeds: opts,
                change: TopologyChange::CapOpened { south: false },
            });
        }
        if !(0.05..=PI - 0.05).contains(&t) {
            return None;
        }
        // position in the contact order: count the contacts that lie before sample imax
        let s_at = ev.samples[imax].s;
        let mut pos = 0;
        let mut seen = 0;
        // contacts are ordered along s; compare their arc-length positions
        let mut contact_s: Vec<f64> = Vec::new();
        let mut last_contact = false;
        for smp in &ev.samples {
            if smp.contact && !last_contact {
                contact_s.push(smp.s);
            }
            last_contact = smp.contact;
        }
        // rings do not appear as contact samples: place them by angle along the profile
        for (k, c) in topo.contacts.iter().enumerate() {
            let sk = if *c == ContactKind::Ring {
                ev.samples
                    .iter()
                    .filter(|q| !q.contact)
                    .min_by(|a, b| {
                        let da = (a.rho - angles[k].0.sin()).hypot(a.z + angles[k].0.cos());
                        let db = (b.rho - angles[k].0.sin()).hypot(b.z + angles[k].0.cos());
                        da.total_cmp(&db)
                    })
                    .map(|q| q.s)
                    .unwrap_or(0.0)
            } else {
                let v = contact_s.get(seen).copied().unwrap_or(0.0);
                seen += 1;
                v
            };
            if sk < s_at {
                pos = k + 1;
            }
        }
        let mut t2 = topo.clone();
        t2.contacts.insert(pos, ContactKind::Ring);
        let mut a = angles.clone();
        a.insert(pos, (t, t));
        if !t2.is_well_formed() {
            return None;
        }
        return Some(Switch {
            topology: t2,
            seeds: vec![a],
            change: TopologyChange::Touched { t },
        });
    }
    None
}

/// Continues `start` in `param` to `target`. Step control: the step grows after easy
/// corrections and halves after failures; an invalid state triggers event location by
/// bisection and a topology switch.
pub fn continue_to(
    start: &AxisymSolution,
    param: Param,
    target: f64,
    opts: &AxisymOptions,
) -> Continuation {
    continue_from(start, param, target, None, &[], opts)
}

/// [`continue_to`] with a first step `step0` (default: an eighth of the span).
fn continue_from(
    start: &AxisymSolution,
    param: Param,
    target: f64,
    step0: Option<f64>,
    history: &[Past],
    opts: &AxisymOptions,
) -> Continuation {
    let mut cur = start.clone();
    let mut hist: Vec<Past> = history
        .iter()
        .filter(|h| h.unknowns == cur.layout.unknowns)
        .cloned()
        .collect();
    let mut x = value_of(&cur, param);
    let mut path = vec![point(&cur, x)];
    let mut events = Vec::new();
    let span = (target - x).abs();
    let dir = (target - x).signum();
    let mut step = step0.unwrap_or((span / 8.0).clamp(1e-3, 0.5));
    let min_step = 1e-7 * span.max(1.0);
    let mut switches = 0;
    let mut trials = 0usize;
    let mut resume = None;
    let mut thin_states = Vec::new();
    let mut thin_ok = true;
    while (target - x).abs() > 1e-14 {
        trials += 1;
        if trials > MAX_TRIALS {
            events.push(Event::GaveUp { param, x });
            break;
        }
        // a thin polar cap: straight to the target by the secant method on its ln α
        if thin_ok {
            if let Some((fix, south)) = thin_cap(&cur) {
                let tt = std::time::Instant::now();
                let r = thin_cap_at(&cur, param, fix, south, target, opts);
                trace(|| {
                    format!(
                        "thin cap to {target}: {} in {:.4} s",
                        r.is_some(),
                        tt.elapsed().as_secs_f64()
                    )
                });
                if let Some(s) = r {
                    cur = s;
                    x = target;
                    path.push(point(&cur, x));
                    break;
                }
                // an event between here and the target, or no convergence: fixed-x steps
                thin_ok = false;
            }
        }
        let dx = step.min((target - x).abs()) * dir;
        let xn = x + dx;
        let (trial, dz) = match at_predicted(&cur, &hist, param, xn, opts) {
            Some(t) => {
                let (t, dz) = fitted(t, opts);
                (Some(t), dz)
            }
            None => (None, 0.0),
        };
        match trial {
            Some(s) if s.status.is_valid() => {
                // easy: few Newton iterations, or chord steps with at most one fresh Jacobian
                let fast = s.iterations <= 4 || s.jacobians <= 1;
                if s.layout.unknowns == cur.layout.unknowns {
                    hist.push(Past {
                        unknowns: cur.layout.unknowns.clone(),
                        theta: cur.theta.clone(),
                        x,
                    });
                    if hist.len() > 2 {
                        hist.remove(0);
                    }
                    // a fitted step moved the shape: its past moves with it (z_end is the
                    // one absolute position among the unknowns)
                    if let Some(iz) = s.layout.index(Unknown::EndHeight) {
                        for h in &mut hist {
                            h.theta[iz] += dz;
                        }
                    }
                } else {
                    hist.clear();
                }
                cur = s;
                x = xn;
                path.push(point(&cur, x));
                if fast {
                    step *= 1.6;
                }
            }
            Some(s) if is_event(&s) => {
                // converged but invalid: locate the event between x and xn, then switch
                // (the path's past does not predict across it)
                hist.clear();
                let tev = std::time::Instant::now();
                let (mut lo, mut hi) = (x, xn);
                let mut good = cur.clone();
                let mut bad = s;
                for _ in 0..24 {
                    if (hi - lo).abs() < 1e-8 * span.max(1.0) {
                        break;
                    }
                    let mid = 0.5 * (lo + hi);
                    match at(&good, param, mid, opts).map(|m| fitted(m, opts).0) {
                        Some(m) if m.status.is_valid() => {
                            good = m;
                            lo = mid;
                        }
                        Some(m) if is_event(&m) => {
                            bad = m;
                            hi = mid;
                        }
                        _ => break,
                    }
                }
                trace(|| {
                    format!(
                        "event located at {hi:.8} in {:.4} s",
                        tev.elapsed().as_secs_f64()
                    )
                });
                if lo != x {
                    cur = good.clone();
                    x = lo;
                    path.push(point(&cur, x));
                }
                let Some(Switch {
                    topology: topo,
                    seeds: angles,
                    change,
                }) = switch_for(&bad)
                else {
                    // no local rule applies: rediscover the contact set from the shape
                    match rediscover(&bad, opts) {
                        Some(ns) => {
                            events.push(Event::Rediscovered {
                                param,
                                at: hi,
                                reason: bad.reason.clone(),
                                from: bad.topology.clone(),
                                found: ns.topology.clone(),
                            });
                            cur = ns;
                            x = hi;
                            path.push(point(&cur, x));
                            step = (step * 0.5).max(min_step * 10.0);
                            continue;
                        }
                        None => {
                            events.push(Event::NoValidSwitch {
                                param,
                                at: hi,
                                reason: bad.reason.clone(),
                                topology: bad.topology.clone(),
                            });
                            break;
                        }
                    }
                };
                switches += 1;
                if switches > MAX_SWITCHES {
                    events.push(Event::TooManySwitches);
                    break;
                }
                // a cap opening at a pole: its width is exponentially small just past
                // the touch, so it is solved at held widths (a polish at fixed x from
                // seeded angles would crawl: only tried if this fails)
                let south = topo.contacts.first() == Some(&ContactKind::SouthCap)
                    && bad.topology.contacts.first() != Some(&ContactKind::SouthCap);
                let north = topo.contacts.last() == Some(&ContactKind::NorthCap)
                    && bad.topology.contacts.last() != Some(&ContactKind::NorthCap);
                let base: Vec<(f64, f64)> =
                    bad.eval.contacts.iter().map(|c| (c[0], c[1])).collect();
                if let Some(states) = (south || north)
                    .then(|| open_cap(&cur, &topo, &base, south, param, x, dir, opts))
                    .flatten()
                {
                    let (first, last) = (&states[0], states.last().unwrap());
                    events.push(Event::ThinCapOpened {
                        param,
                        at: hi,
                        change,
                        thinnest: (
                            cap_width(&first.eval.contacts, south),
                            value_of(first, param),
                        ),
                        widest: (cap_width(&last.eval.contacts, south), value_of(last, param)),
                    });
                    switches += 1;
                    thin_states = states.clone();
                    // the states up to the target, in order; go on from the last
                    let n_before = path.len();
                    let mut next = None;
                    for st in &states {
                        let v = value_of(st, param);
                        if (target - v) * dir < 0.0 {
                            break;
                        }
                        path.push(point(st, v));
                        next = Some(st);
                    }
                    if path.len() == n_before {
                        // the target lies between the touch and the thinnest cap
                        // resolved: the path resumes past it
                        cur = states[0].clone();
                        x = value_of(&cur, param);
                        path.push(point(&cur, x));
                        resume = Some(x);
                        break;
                    }
                    cur = next.unwrap().clone();
                    x = value_of(&cur, param);
                    step = (step * 0.5).max(min_step * 10.0);
                    continue;
                }
                let pts: Vec<[f64; 2]> = bad.eval.samples.iter().map(|q| [q.rho, q.z]).collect();
                let lay = Layout::new(&topo, pts[0][1]);
                let mut found: Option<AxisymSolution> = None;
                let sopts = short_options(opts);
                for a in &angles {
                    let mut th =
                        seed_with_angles(&pts, &topo, a, bad.sigma, bad.pressure, bad.params.field);
                    if matches!(
                        change,
                        TopologyChange::ShellTouched { .. } | TopologyChange::NeckClosed { .. }
                    ) {
                        seed_inserted_ring(&bad, &topo, &mut th);
                    }
                    if let TopologyChange::SelfReleased { .. } = change {
                        if let Some(t) = theta_without_ring(&bad, &topo) {
                            th = t;
                        }
                    }
                    if let Some(ns) = polish(&bad.params, &lay, &th, bad.branch, &sopts) {
                        let better = match &found {
                            None => true,
                            Some(f) => {
                                (ns.status.is_valid() && !f.status.is_valid())
                                    || (ns.status.is_valid() == f.status.is_valid()
                                        && ns.residual < f.residual)
                            }
                        };
                        if better {
                            found = Some(ns);
                        }
                    }
                }
                trace(|| {
                    format!(
                        "switch to {} tried in {:.4} s",
                        topo.name(),
                        tev.elapsed().as_secs_f64()
                    )
                });
                match found {
                    Some(ns) if ns.status.is_valid() || ns.residual < 1e-9 => {
                        events.push(Event::Switched {
                            param,
                            at: hi,
                            change,
                        });
                        let ok = ns.status.is_valid();
                        cur = ns;
                        x = hi;
                        path.push(point(&cur, x));
                        if !ok {
                            // the switched state is itself invalid: try the next switch
                            continue;
                        }
                        step = (step * 0.5).max(min_step * 10.0);
                    }
                    other => {
                        let why = other
                            .map(|o| o.reason)
                            .unwrap_or_else(|| "evaluation failed".into());
                        if let Some(ns) = rediscover(&bad, opts) {
                            events.push(Event::SwitchRediscovered {
                                param,
                                at: hi,
                                change,
                                why,
                                found: ns.topology.clone(),
                            });
                            cur = ns;
                            x = hi;
                            path.push(point(&cur, x));
                            step = (step * 0.5).max(min_step * 10.0);
                            continue;
                        }
                        events.push(Event::SwitchFailed {
                            param,
                            at: hi,
                            change,
                            why,
                        });
                        break;
                    }
                }
            }
            _ => {
                step *= 0.5;
                if step < min_step {
                    events.push(Event::Stalled { param, x });
                    break;
                }
            }
        }
    }
    let reached = (target - x).abs() <= 1e-14 && cur.status.is_valid();
    if !reached && cur.status == Status::Converged {
        // stopped early at a valid state: say so in the solution
        cur.reason = format!("continuation stopped at {param} = {x}");
    }
    hist.retain(|h| h.unknowns == cur.layout.unknowns);
    Continuation {
        solution: cur,
        reached,
        path,
        events,
        resume,
        thin_states,
        history: hist,
    }
}

/// Continues `start` through the parameter values `grid` in order (a sweep of N steps):
/// [`continue_to`] from each value to the next, so that every grid value is a point of the
/// path (besides the event points between them). Stops at the first value not reached.
pub fn sweep(
    start: &AxisymSolution,
    param: Param,
    grid: &[f64],
    opts: &AxisymOptions,
) -> Continuation {
    sweep_observed(start, param, grid, opts, &mut |_, _| {})
}

/// [`sweep`] calling `progress(i, g)` before it continues to the grid value `g = grid[i]`
/// (i values are done then), for progress reports on long sweeps.
pub fn sweep_observed(
    start: &AxisymSolution,
    param: Param,
    grid: &[f64],
    opts: &AxisymOptions,
    progress: &mut dyn FnMut(usize, f64),
) -> Continuation {
    let mut cur = start.clone();
    let mut path = vec![point(&cur, value_of(&cur, param))];
    let mut events = Vec::new();
    let mut reached = true;
    let end = grid.last().copied().unwrap_or(f64::NAN);
    let dir = (end - value_of(start, param)).signum();
    let mut skip_to: Option<f64> = None;
    let mut thin_states: Vec<AxisymSolution> = Vec::new();
    let mut history: Vec<Past> = Vec::new();
    for (i, &g) in grid.iter().enumerate() {
        progress(i, g);
        if skip_to.is_some_and(|r| (g - r) * dir <= 0.0) {
            continue; // inside a stretch left out
        }
        // a target between two states of the last cap opening: interpolated from them
        if let Some((fix, south)) = thin_cap(&cur) {
            let pair = thin_states.windows(2).find(|w| {
                let (a, b) = (value_of(&w[0], param), value_of(&w[1], param));
                (g - a) * (g - b) <= 0.0
            });
            let t0 = std::time::Instant::now();
            if let Some(s) =
                pair.and_then(|w| thin_cap_from(&w[0], Some(&w[1]), param, fix, south, g, opts))
            {
                trace(|| {
                    format!(
                        "sweep to {param:?} = {g}: between two states of the cap opening in {:.4} s",
                        t0.elapsed().as_secs_f64()
                    )
                });
                path.push(point(&s, g));
                cur = s;
                history.clear();
                continue;
            }
        }
        // a grid step is tried whole first (it is short)
        let span = (g - value_of(&cur, param)).abs();
        let t0 = std::time::Instant::now();
        let c = continue_from(&cur, param, g, Some(span), &history, opts);
        trace(|| {
            format!(
                "sweep to {param:?} = {g}: {} points, {} ({} iterations, {} Jacobians) in {:.4} s",
                c.path.len(),
                c.solution.topology.name(),
                c.solution.iterations,
                c.solution.jacobians,
                t0.elapsed().as_secs_f64()
            )
        });
        path.extend(c.path.into_iter().skip(1));
        events.extend(c.events);
        if !c.thin_states.is_empty() {
            thin_states = c.thin_states;
        }
        history = c.history;
        cur = c.solution;
        if !c.reached {
            if let Some(r) = c.resume {
                skip_to = Some(r);
                continue;
            }
            reached = false;
            break;
        }
    }
    Continuation {
        solution: cur,
        reached,
        path,
        events,
        resume: None,
        thin_states,
        history,
    }
}

/// Result of a pseudo-arclength run on a fixed topology.
#[derive(Clone, Debug)]
pub struct ArclengthPath {
    /// θ_ext at the target, if the branch reaches it.
    pub at_target: Option<Vec<f64>>,
    /// Field values where de/ds changed sign (turning points), in order.
    pub folds: Vec<f64>,
    /// (e, energy-free summary: max residual) of accepted points: (e, θ_ext).
    pub points: Vec<Vec<f64>>,
}

/// Pseudo-arclength continuation in e on the fixed topology of `lay`, from a solved
/// θ_ext: predictor along the tangent of {R(θ, e) = 0} (null vector of the n × (n+1)
/// Jacobian), corrector by Newton on [R; t·(y − y_pred)] = 0, step control by the number of
/// corrector iterations. Turning points (de/ds changing sign) are recorded; a target beyond
/// the branch's fold is reported as unreachable (`at_target = None`).
pub fn arclength_in_field(
    lay: &super::shoot::Layout,
    theta: &[f64],
    tg: &super::shoot::Targets,
    target: f64,
    opts: &super::shoot::NewtonOptions,
    max_steps: usize,
) -> ArclengthPath {
    use super::shoot::{residual, residual_jacobian};
    use nalgebra::{DMatrix, DVector};
    let n = lay.n;
    let mut y = theta.to_vec();
    let mut points = vec![y.clone()];
    let mut folds = Vec::new();
    let tangent = |y: &[f64], prev: Option<&DVector<f64>>| -> Option<DVector<f64>> {
        let (_, j) = residual_jacobian(lay, y, tg, &opts.ode).ok()?;
        if j.nrows() != n {
            return None;
        }
        // null vector of J (n × (n+1)): [J; cᵀ] t = [0; 1] with c the previous tangent
        // (or the e direction at the start), then normalised
        let mut a = DMatrix::zeros(n + 1, n + 1);
        a.view_mut((0, 0), (n, n + 1)).copy_from(&j);
        match prev {
            Some(p) => {
                for i in 0..=n {
                    a[(n, i)] = p[i];
                }
            }
            None => a[(n, n)] = 1.0,
        }
        let mut b = DVector::zeros(n + 1);
        b[n] = 1.0;
        let mut t = a.lu().solve(&b)?;
        let norm = t.norm();
        if !norm.is_finite() || norm == 0.0 {
            return None;
        }
        t /= norm;
        let sign = match prev {
            Some(p) => p.dot(&t).signum(),
            None => (target - y[n]).signum() * t[n].signum(),
        };
        Some(t * if sign == 0.0 { 1.0 } else { sign })
    };
    let Some(mut t) = tangent(&y, None) else {
        return ArclengthPath {
            at_target: None,
            folds,
            points,
        };
    };
    let mut ds = 0.05 * (target - y[n]).abs().clamp(0.05, 1.0);
    let dir0 = (target - y[n]).signum();
    for _ in 0..max_steps {
        let yp: Vec<f64> = (0..=n).map(|i| y[i] + ds * t[i]).collect();
        // corrector
        let mut yc = yp.clone();
        let mut ok = false;
        let mut iters = 0;
        for it in 0..12 {
            iters = it;
            let Ok((r, j)) = residual_jacobian(lay, &yc, tg, &opts.ode) else {
                break;
            };
            let arc: f64 = (0..=n).map(|i| t[i] * (yc[i] - yp[i])).sum();
            let rn = r.iter().fold(arc.abs(), |a, b| a.max(b.abs()));
            if rn <= opts.tol {
                ok = true;
                break;
            }
            let mut a = DMatrix::zeros(n + 1, n + 1);
            a.view_mut((0, 0), (n, n + 1)).copy_from(&j);
            for i in 0..=n {
                a[(n, i)] = t[i];
            }
            let mut b = DVector::from_vec(
                r.iter()
                    .map(|x| -x)
                    .collect::<Vec<_>>()
                    .into_iter()
                    .chain([-arc])
                    .collect(),
            );
            let Some(dx) = a.lu().solve(&b) else { break };
            b.fill(0.0);
            for i in 0..=n {
                yc[i] += dx[i];
            }
        }
        if !ok {
            ds *= 0.5;
            if ds < 1e-8 {
                break;
            }
            continue;
        }
        let Some(tn) = tangent(&yc, Some(&t)) else {
            break;
        };
        if tn[n].signum() != t[n].signum() && t[n] != 0.0 {
            // a turning point inside this step: refine the step until the fold is resolved
            // (otherwise a target just below the fold could be stepped over)
            if ds > 1e-4 {
                ds *= 0.25;
                continue;
            }
            folds.push(yc[n]);
        }
        let crossed =
            (yc[n] - target) * (y[n] - target) <= 0.0 && (tn[n] * dir0 > 0.0 || t[n] * dir0 > 0.0);
        if crossed {
            // land on the target by Newton at fixed e from the bracketing point
            let w = (target - y[n]) / (yc[n] - y[n]);
            let mut th: Vec<f64> = (0..=n).map(|i| y[i] + w * (yc[i] - y[i])).collect();
            th[n] = target;
            let r = super::shoot::newton(lay, &th, tg, opts);
            if r.status == super::shoot::NewtonStatus::Converged {
                points.push(r.theta.clone());
                return ArclengthPath {
                    at_target: Some(r.theta),
                    folds,
                    points,
                };
            }
        }
        y = yc;
        t = tn;
        points.push(y.clone());
        if iters <= 3 {
            ds = (ds * 1.5).min(0.5);
        }
        // past a fold the branch turns away from the target: stop after the turn is clear
        if !folds.is_empty()
            && (target - y[n]) * dir0 > 0.0
            && t[n] * dir0 < 0.0
            && (y[n] - folds[0]).abs() > 0.05
        {
            break;
        }
        let _ = residual(lay, &y, tg, &opts.ode, None);
    }
    ArclengthPath {
        at_target: None,
        folds,
        points,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Confinement, Params};

    /// A confined free (no-contact) shape's axial position is a zero mode: the path keeps it
    /// fitted inside, so the wall is first touched where no shift fits it any more. At
    /// (1.2, 0.8), continued in e from 1.2 (no contact) past the pole touch e*: at e* − 1e-5
    /// the no-contact state fits, its centred position less than 1e-4 from the wall; at
    /// e* + 1e-5 no shift fits it (the drifting shape's first touch is not e*).
    #[test]
    fn touch_is_where_no_shift_fits_the_free_shape() {
        let o = AxisymOptions::default();
        let p = Params::new(1.2, Some(0.8), 1.2, Confinement::Confined).unwrap();
        let s = super::super::solve(&p, &o).unwrap().unwrap();
        assert!(s.topology.contacts.is_empty());
        let c = continue_to(&s, Param::Field, 1.5, &o);
        assert!(c.reached, "{:?}", c.events);
        let touch = c
            .events
            .iter()
            .map(|e| e.to_string())
            .find(|e| e.contains("touched the wall"))
            .expect("a touch event");
        let xs: f64 = touch
            .split("= ")
            .nth(1)
            .and_then(|t| t.split(':').next())
            .and_then(|t| t.parse().ok())
            .expect("the touch's field value");
        assert!((1.3 < xs) && (xs < 1.36), "touch at {xs}");
        let before = at(&s, Param::Field, xs - 1e-5, &o).map(|m| fitted(m, &o).0);
        let before = before.expect("a state just before the touch");
        assert!(before.status.is_valid(), "{}", before.reason);
        let (_, r) = centring_shift(&before);
        assert!(
            r < 1.0 && r > 1.0 - 1e-4,
            "clearance before the touch: {}",
            1.0 - r
        );
        let after = at(&before, Param::Field, xs + 1e-5, &o).expect("a state just after");
        assert_eq!(after.status, Status::OutsideContainer);
        assert!(centring_shift(&after).1 > 1.0, "a shift still fits it");
    }
}
