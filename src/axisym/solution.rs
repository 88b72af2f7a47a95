//! A solved state of method (i) and the one shooting solve that makes it (docs/conventions.md §2):
//! [`polish`] runs Newton's method on a fixed contact topology from a seed, evaluates the
//! profile and judges it ([`validity`](super::validity)); [`AxisymSolution::resolve`]
//! re-solves nearby from a tangent predictor on the stored Jacobian (the steps of
//! continuation); [`rediscover`] reads the contact set off an invalid state's shape clipped
//! onto the wall. Below [`continuation`](super::continuation) and the cold solve of the
//! parent module, which both build on these.
// Numerical kernels below index several arrays in lock-step; index loops read closer to the
// formulas than iterator chains.
#![allow(clippy::needless_range_loop)]

use super::discover;
use super::discrete::{self, DiscreteProfile, N_COARSE};
use super::gap::{self, Gap};
use super::shoot::{
    self, Evaluation, Layout, NewtonOptions, NewtonStatus, Targets, Topology, Unknown,
};
use super::validity;
use crate::model::{Confinement, Params, Status};

/// Newton iterations allowed for the remaining candidate topologies of a cold solve once a
/// valid state has been found.
const SHORT_NEWTON_ITERS: usize = 20;

/// Which contact model to use for a confined vesicle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactMode {
    /// Find the true non-adhesive contact set.
    Auto,
    /// The paper's model: one cap at the south pole and one free part, held whether or not
    /// the wall has to pull.
    Cap,
}

/// Free-vesicle shape branches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Branch {
    /// Elongated along the axis.
    Prolate,
    /// Flattened (discocyte at low volume).
    Oblate,
    /// With an invagination.
    Stomatocyte,
}

/// Options of the axisymmetric solver.
#[derive(Clone, Copy, Debug)]
pub struct AxisymOptions {
    /// Newton and integrator settings.
    pub newton: NewtonOptions,
    /// Contact model (confined only).
    pub contact: ContactMode,
    /// Branch (free only; None: the lowest energy found).
    pub branch: Option<Branch>,
    /// Gap d between distinct parts of the membrane (mid-surface distance, container radii;
    /// default [`gap::DEFAULT_GAP`] = 0.01): a state whose distinct profile parts come
    /// closer is [`Status::SelfContact`] (docs/conventions.md §7).
    pub gap: f64,
}

impl Default for AxisymOptions {
    fn default() -> Self {
        AxisymOptions {
            newton: NewtonOptions::default(),
            contact: ContactMode::Auto,
            branch: None,
            gap: gap::DEFAULT_GAP,
        }
    }
}

/// The coarse discretised minimiser's state with the self-contact gap d as an inequality
/// ([`discrete::minimize`] with `gap`): its energy and multipliers, its wall contact (polar
/// angles of the runs of nodes with a positive wall multiplier) and its self-contact zones
/// ([`discrete::SelfZone`]: gap d to the minimiser's tolerance, pressures ≥ 0, forces equal
/// and opposite).
#[derive(Clone, Debug, serde::Serialize)]
pub struct DiscreteSelfContact {
    /// The gap d.
    pub gap: f64,
    /// Discrete energy E/κ (64 segments: a few per cent above the continuum's).
    pub energy: f64,
    /// Tension σ and pressure P from the area and volume multipliers.
    pub sigma: f64,
    /// Pressure multiplier P.
    pub pressure: f64,
    /// Whether the augmented Lagrangian converged (violation < 1e-8).
    pub converged: bool,
    /// Its largest constraint violation.
    pub violation: f64,
    /// Wall contact runs [from, to] (polar angles from the south pole).
    pub wall: Vec<[f64; 2]>,
    /// Self-contact zones.
    pub zones: Vec<discrete::SelfZone>,
}

impl DiscreteSelfContact {
    /// The state of the discrete profile `dp` (minimised with a gap).
    pub fn of(dp: &DiscreteProfile) -> DiscreteSelfContact {
        let nodes = dp.nodes();
        let flags = discover::contact_nodes(dp, 2e-3);
        let mut wall = Vec::new();
        let mut i = 0;
        while i < flags.len() {
            if flags[i] {
                let i0 = i;
                while i + 1 < flags.len() && flags[i + 1] {
                    i += 1;
                }
                wall.push([discover::polar(nodes[i0]), discover::polar(nodes[i])]);
            }
            i += 1;
        }
        DiscreteSelfContact {
            gap: dp.gap.unwrap_or(f64::NAN),
            energy: dp.energy,
            sigma: dp.sigma,
            pressure: dp.pressure,
            converged: dp.converged,
            violation: dp.violation,
            wall,
            zones: dp.self_zones(),
        }
    }

    /// The zones in words: where (arc lengths of both sheets, or a neck), the gap and the
    /// pressures.
    pub fn describe(&self) -> String {
        let z: Vec<String> = self
            .zones
            .iter()
            .map(|z| {
                if z.across_axis {
                    format!(
                        "a neck closed to width {:.6} at s = {:.3} (pressure {:.3})",
                        z.gap[0], z.s[0], z.pressure[0]
                    )
                } else {
                    format!(
                        "sheets at s ∈ [{:.3}, {:.3}] and [{:.3}, {:.3}] at distance {:.6} (pressure {:.3}..{:.3})",
                        z.s[0],
                        z.s[1],
                        z.partner_s[0],
                        z.partner_s[1],
                        z.gap[0],
                        z.pressure[0],
                        z.pressure[1]
                    )
                }
            })
            .collect();
        z.join("; ")
    }
}

/// One stationary state found (valid or not).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Candidate {
    /// Contact topology (serialised as its name, e.g. `band`, `south-cap`, `none`).
    pub topology: Topology,
    /// Branch label for free vesicles.
    pub branch: Option<Branch>,
    /// Energy E/κ.
    pub energy: f64,
    /// Status (converged-and-valid, or why not).
    pub status: Status,
    /// Why it is invalid, in words (empty when valid).
    pub reason: String,
    /// Final residual.
    pub residual: f64,
}

/// A solved axisymmetric state.
#[derive(Clone, Debug)]
pub struct AxisymSolution {
    /// The parameters asked for.
    pub params: Params,
    /// Contact topology.
    pub topology: Topology,
    /// Branch (free vesicles).
    pub branch: Option<Branch>,
    /// Unknowns θ_ext (θ then e) of the shooting problem.
    pub theta: Vec<f64>,
    /// The unknowns, in the order of `theta` (its last entry, the field e, aside).
    pub unknowns: Vec<Unknown>,
    /// Tension σ.
    pub sigma: f64,
    /// Pressure multiplier P.
    pub pressure: f64,
    /// Physical read-out.
    pub eval: Evaluation,
    /// How it ended.
    pub status: Status,
    /// Why it is not valid (empty when valid).
    pub reason: String,
    /// Final max residual.
    pub residual: f64,
    /// Newton iterations of the final polish (corrections, chord steps included).
    pub iterations: usize,
    /// Jacobians evaluated in the final polish (0: chord / Broyden steps from the previous
    /// solution's Jacobian sufficed).
    pub jacobians: usize,
    /// Every stationary state found, including this one.
    pub candidates: Vec<Candidate>,
    /// The field asked for when the state shown is at another one (`params.field`, the
    /// field reached): a continuation stopped short of its target, e.g. at the fold of the
    /// single-cap family. None when the state is at the field asked for.
    pub field_requested: Option<f64>,
    /// Set when σ and P are not unique (the sphere, where ∇A ∥ ∇V): why, and which of them
    /// is reported (JSON `multipliers_unique: false` and `multipliers_note`). None otherwise.
    pub multipliers_note: Option<String>,
    /// The gap d between distinct parts of the membrane this state was solved with.
    pub gap_d: f64,
    /// Set when a cold solve found no valid state and the discrete minimiser with the gap
    /// as an inequality ends in self-contact: that state (the reason for `status`
    /// [`Status::SelfContact`]; method (i) has no self-contact topology to shoot on).
    pub discrete_self_contact: Option<DiscreteSelfContact>,
    /// The closest facing distinct parts of the profile if they are closer than 2d (on its
    /// samples, [`gap::profile_gap_within`]; None: none that close): what validity reads.
    /// [`AxisymSolution::gap_min`] measures at any distance.
    pub gap: Option<Gap>,
    pub(super) layout: Layout,
    /// The last Jacobian of the final polish (at or near `theta`), which starts the chord /
    /// Broyden corrections of the next solve nearby ([`AxisymSolution::resolve`]).
    pub(super) jacobian: Option<nalgebra::DMatrix<f64>>,
}

impl AxisymSolution {
    /// Largest polar angle of contact from the south pole (None without contact).
    pub fn alpha(&self) -> Option<f64> {
        self.eval
            .contacts
            .iter()
            .map(|c| c[1])
            .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.max(b))))
    }

    /// Re-solves at new parameters from this solution (same topology), e.g. for
    /// continuation or envelope-identity differences.
    pub fn resolve(
        &self,
        area: f64,
        volume: f64,
        field: f64,
        opts: &AxisymOptions,
    ) -> Option<AxisymSolution> {
        let n = self.layout.n;
        let mut th = self.theta.clone();
        th[n] = field;
        let mut p = self.params;
        p.area = area;
        p.volume = Some(volume);
        p.field = field;
        // tangent predictor from the stored Jacobian: J_θ δθ = −(∂R/∂e δe + ∂R/∂a δa +
        // ∂R/∂v δv), with ∂R/∂a = −e₀, ∂R/∂v = −e₁ (the area and volume rows), then chord /
        // Broyden corrections; a fresh Newton solve from the old θ if that fails
        if let Some(j) = self.jacobian.as_ref().filter(|j| j.ncols() == n + 1) {
            let mut d: Vec<f64> = (j.column(n) * (field - self.params.field))
                .iter()
                .copied()
                .collect();
            d[0] -= area - self.params.area;
            d[1] -= volume - self.params.volume.unwrap_or(volume);
            if let Some(dth) = shoot::solve_step(&j.columns(0, n).into_owned(), &d) {
                let mut thp = th.clone();
                for i in 0..n {
                    thp[i] += dth[i];
                }
                if thp.iter().all(|x| x.is_finite()) {
                    let s = polish_from(&p, &self.layout, &thp, Some(j), self.branch, opts);
                    if s.as_ref().is_some_and(|s| s.residual <= opts.newton.tol) {
                        return s;
                    }
                }
            }
        }
        polish(&p, &self.layout, &th, self.branch, opts)
    }

    /// The solution at `params` (same layout and branch) from the predicted unknowns `theta`
    /// (its field entry is set from `params`): chord/Broyden corrections on the stored
    /// Jacobian, Newton if they stall.
    pub(crate) fn resolve_predicted(
        &self,
        params: &Params,
        theta: &[f64],
        opts: &AxisymOptions,
    ) -> Option<AxisymSolution> {
        let n = self.layout.n;
        let mut th = theta.to_vec();
        th[n] = params.field;
        if !th.iter().all(|x| x.is_finite()) {
            return None;
        }
        polish_from(
            params,
            &self.layout,
            &th,
            self.jacobian.as_ref(),
            self.branch,
            opts,
        )
    }

    /// The closest facing distinct parts of the profile at any distance (`gap_min` of the
    /// JSON; [`gap::profile_gap`] on the samples, against d = `gap_d`); None for a profile
    /// without facing parts (a convex one).
    pub fn gap_min(&self) -> Option<Gap> {
        let pts: Vec<[f64; 2]> = self.eval.samples.iter().map(|q| [q.rho, q.z]).collect();
        let s: Vec<f64> = self.eval.samples.iter().map(|q| q.s).collect();
        gap::profile_gap(&pts, &s, self.gap_d)
    }

    /// The layout of the shooting problem.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }
}

pub(crate) fn polish(
    p: &Params,
    lay: &Layout,
    th0: &[f64],
    branch: Option<Branch>,
    opts: &AxisymOptions,
) -> Option<AxisymSolution> {
    polish_from(p, lay, th0, None, branch, opts)
}

/// [`polish`] with a starting Jacobian of a nearby point (see [`shoot::newton_from`]).
fn polish_from(
    p: &Params,
    lay: &Layout,
    th0: &[f64],
    jac0: Option<&nalgebra::DMatrix<f64>>,
    branch: Option<Branch>,
    opts: &AxisymOptions,
) -> Option<AxisymSolution> {
    let tg = Targets {
        area: p.area,
        volume: p.volume.unwrap_or(f64::NAN),
    };
    let res = shoot::newton_from(lay, th0, &tg, &opts.newton, jac0);
    let ev = shoot::evaluate_recorded(
        lay,
        &res.theta,
        &tg,
        &opts.newton.ode,
        res.recorded.as_ref(),
    )
    .ok()?;
    let confined = p.confinement == Confinement::Confined;
    let gap = samples_gap(&ev, opts.gap);
    let (mut status, mut reason) = match res.status {
        NewtonStatus::Converged => validity::judge(&ev, confined, gap.as_ref()),
        NewtonStatus::MaxIterations => (
            Status::MaxIterations,
            format!("Newton stopped at max |R| = {:.2e}", res.residual),
        ),
        NewtonStatus::Stalled => (
            Status::Stalled,
            format!("Newton stalled at max |R| = {:.2e}", res.residual),
        ),
        NewtonStatus::Singular => (Status::NumericalError, "singular Jacobian".into()),
    };
    // a contact interval must have positive width
    if status == Status::Converged && validity::has_negative_width(&ev) {
        status = Status::NoSolutionOnBranch;
        reason = "a contact band has negative width".into();
    }
    // self-contact rings hold the gap of their topology: it must be the solve's
    if let Some(d) = lay.topo.self_contact_gap().filter(|&d| d != opts.gap) {
        if status == Status::Converged {
            status = Status::SelfContact;
            reason = format!(
                "self_contact: the self-contact rings hold the gap {d}, not the solve's {}",
                opts.gap
            );
        }
    }
    // a branch label must name the shape: a state that is not a shape of its branch is no
    // solution on that branch (docs: [`super::branch`])
    if let (Status::Converged, Some(b)) = (status, branch) {
        if let Err(why) = super::branch::check(&ev.samples, b) {
            status = Status::NotFound;
            reason = why;
        }
    }
    Some(AxisymSolution {
        params: *p,
        topology: lay.topo.clone(),
        branch,
        sigma: res.theta[shoot::I_SIGMA],
        pressure: res.theta[shoot::I_P],
        theta: res.theta.clone(),
        unknowns: lay.unknowns.clone(),
        eval: ev,
        status,
        reason,
        residual: res.residual,
        iterations: res.iterations,
        jacobians: res.jacobians,
        candidates: vec![],
        field_requested: None,
        discrete_self_contact: None,
        multipliers_note: None,
        gap_d: opts.gap,
        gap,
        layout: lay.clone(),
        jacobian: res.jacobian,
    })
}

/// The closest facing distinct parts of an evaluated profile (its samples as a polyline)
/// closer than 2d, against the gap `d`.
pub(crate) fn samples_gap(ev: &Evaluation, d: f64) -> Option<Gap> {
    let pts: Vec<[f64; 2]> = ev.samples.iter().map(|q| [q.rho, q.z]).collect();
    let s: Vec<f64> = ev.samples.iter().map(|q| q.s).collect();
    gap::profile_gap_within(&pts, &s, d, 2.0 * d)
}

/// The discrete minimiser at `p` from `init`, with the self-contact gap `gap` between
/// distinct parts (None: without it, as contact-set discovery runs it).
pub(crate) fn discrete_min(
    init: &DiscreteProfile,
    p: &Params,
    confined: bool,
    gap: Option<f64>,
) -> DiscreteProfile {
    discrete::minimize(
        init,
        p.area,
        p.volume.unwrap_or(1.0),
        p.field,
        confined,
        gap,
    )
}

/// Newton options for trial solves from rough seeds: no Levenberg–Marquardt fallback and a
/// budget of [`SHORT_NEWTON_ITERS`] (a seed that needs more is far from any solution of its
/// topology).
pub(crate) fn short_options(opts: &AxisymOptions) -> AxisymOptions {
    let mut o = *opts;
    o.newton.lm_fallback = false;
    o.newton.max_iter = o.newton.max_iter.min(SHORT_NEWTON_ITERS);
    o
}

/// The shape of `s` clipped just inside the wall, the discrete energy re-minimised from it at
/// `p`, and the topology read off it with its neighbours, seeded for shooting.
pub(crate) fn clipped_attempts(
    s: &AxisymSolution,
    p: &Params,
) -> (DiscreteProfile, Vec<(Topology, Vec<f64>)>) {
    let pts: Vec<[f64; 2]> = s
        .eval
        .samples
        .iter()
        .map(|q| {
            let r = (q.rho * q.rho + q.z * q.z).sqrt();
            let f = if r > 0.999 { 0.999 / r } else { 1.0 };
            [q.rho * f, q.z * f]
        })
        .collect();
    let dp = discrete_min(&discrete::from_polyline(&pts, N_COARSE), p, true, None);
    let (t0, th0) = discover::seed(&dp, p.field);
    let mut attempts = vec![(t0.clone(), th0)];
    for alt in discover::neighbours(&t0) {
        attempts.push(discover::seed_topology(&dp, &alt, p.field));
    }
    (dp, attempts)
}

/// Re-discovers the contact set around an invalid converged state: its profile is clipped
/// onto the wall, the discrete energy re-minimised from there, and the read-off topology
/// (and its neighbours) polished. Returns the lowest-energy valid state, if any.
pub(crate) fn rediscover(s: &AxisymSolution, opts: &AxisymOptions) -> Option<AxisymSolution> {
    let p = &s.params;
    let (dp, attempts) = clipped_attempts(s, p);
    let mut best: Option<AxisymSolution> = None;
    for (topo, th) in attempts {
        if !topo.is_well_formed() {
            continue;
        }
        let lay = Layout::new(&topo, dp.z0);
        if let Some(c) = polish(p, &lay, &th, None, opts) {
            if c.status.is_valid() && best.as_ref().is_none_or(|b| c.eval.energy < b.eval.energy) {
                best = Some(c);
            }
        }
    }
    best
}
