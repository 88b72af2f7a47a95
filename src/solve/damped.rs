//! The paper's method as a baseline: damped Newtonian dynamics of the control points with
//! fixed penalties (supplementary material, §"Finite Element Analysis"; docs/conventions.md §3 asks for
//! an augmented Lagrangian instead — this solver exists to measure what that buys).
//!
//! Potential (same discretisation, energy terms and quadrature as [`super::relax()`]):
//!
//! ```text
//! Φ(x) = E(x) + (k_A/2) c_A² + (k_V/2) c_V² + (k_w/2) Σ_k m_k max(0, |p_k| − 1)²,
//! c_A = (A − Ā)/Ā,   c_V = (V − V̄)/V̄,   p_k = Σ_j L_kj x_j  (vertex limit points),
//! ```
//!
//! the wall term only for a confined vesicle (a soft container, as in the paper; it is
//! weighted by the lumped areas `m_k` so that `k_w d_k` is a wall pressure and `k_w` does not
//! depend on the mesh). Differences from the paper, deliberately: the area penalty is global
//! (the paper's is local, `∫ (μ_A/2)(√g − √ḡ)²`, which also resists tangential drift of the
//! nodes; here [`Motion::Normal`] does that job, as in the Newton solver), the wall penalty is
//! quadratic in the penetration (the paper's force is `k₁ d²`), and there is no self-contact
//! force.
//!
//! Equations of motion, `M ẍ = −∇Φ(x) − γ M ẋ`, with `M` the lumped limit-surface areas of the
//! start (`m_i = ∫ N_i dA`, fixed; a membrane of unit areal density), integrated by the
//! conformal symplectic Euler scheme
//!
//! ```text
//! v ← e^{−γ Δt} v − Δt M⁻¹ ∇Φ(x),     x ← x + Δt v,
//! ```
//!
//! (symplectic Euler with the damping integrated exactly; one gradient per step). With
//! [`Motion::Normal`] (default, the Newton solver's default step space) force and velocity of
//! every control point are projected on its vertex's limit normal at every step.
//!
//! Time step: the scheme is stable for `Δt ω_max < 2`, `ω_max² = λ_max(M⁻¹ ∇²Φ)`. `λ_max` of
//! the smooth part is estimated by power iteration (in the `M` inner product, on the step
//! space) with finite-difference Hessian-vector products `(∇Φ(x + εu) − ∇Φ(x))/ε`, at the
//! start and again every [`DampedOptions::reestimate_every`] steps; the wall term's stiffness
//! (not smooth, and zero until contact) is bounded by Gershgorin on `k_w M⁻¹ Σ_k m_k L_kᵀ L_k`.
//! Then `Δt = safety · 2 / ω_max`, with `ω_max² = 1.1 λ_max + λ_wall`. If a step produces a
//! non-finite state or the mechanical energy `Φ + ½ vᵀMv` rises above its value at the last
//! checkpoint by more than 1% of `E_ref` (an instability), the solver returns to that
//! checkpoint with zero velocity and halves `Δt` for the rest of the run.
//!
//! Stopping (the first that holds): the scaled residual `‖∇Φ‖_{M⁻¹} Ā / E_ref` (projected on
//! the step space, `E_ref = 8π + |e| Ā`) ≤ `tolerance` and the kinetic energy
//! `½ vᵀMv ≤ kinetic_tolerance · E_ref` ([`DampedStatus::Stationary`] when the constraint errors
//! are also within `constraint_tolerance`, else [`DampedStatus::ConstraintsViolated`]); the
//! wall-clock cap; the step limit; a numerical breakdown. This is a penalty method: even when
//! stationary the constraints hold only to `c_A ≈ σĀ/k_A`, `c_V ≈ P V̄/k_V`, and σ, P are the
//! penalty estimates `σ = k_A c_A/Ā`, `P = k_V c_V/V̄` (so that `∇E + σ∇A + P∇V (+ wall) = 0`
//! at its stationary points). The reported energy `E` has no penalty in it.
//!
//! No I/O here: progress goes to an optional observer closure.
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas (vertex i, component c)

use super::relax::{lumped_areas, Motion};
use crate::error::{Error, Result};
use crate::model::{Confinement, Params};
use crate::surface::{limit_normals, limit_position_stencil, Discretization, Mesh, QuadratureSpec};
use crate::terms::{energy, Area, Bending, Flexo, Term, Volume};
use std::f64::consts::PI;
use std::time::Instant;

/// Options of [`relax_damped`].
#[derive(Debug, Clone, PartialEq)]
pub struct DampedOptions {
    /// Step space (default [`Motion::Normal`]).
    pub motion: Motion,
    /// Area penalty `k_A` on the relative error (default 1e6: `c_A ≈ σĀ/k_A`, about 1e-5 for
    /// σ ~ 1; the paper's penalties reach "about 1e-3").
    pub area_penalty: f64,
    /// Volume penalty `k_V` on the relative error (default 1e6).
    pub volume_penalty: f64,
    /// Wall penalty `k_w` (a pressure per unit penetration, κ/R³; default 1e5, the paper's
    /// stiffness scale). Used only for confined vesicles.
    pub wall_penalty: f64,
    /// Damping rate γ (1/time, with the area mass matrix; default 16: on the free prolate
    /// a = 1, v = 0.8 at level 3 the residual fell to 6e-4 in 1,820 steps with γ = 16, to
    /// 1.3e-2 with γ = 8 and 0.18 with γ = 4 — the slow shape modes are underdamped below
    /// about γ = 16; not tuned further).
    pub damping: f64,
    /// Fraction of the stability limit `2/ω_max` used as the step (default 0.7; in (0, 1)).
    pub safety: f64,
    /// Re-estimate `ω_max` every this many steps (default 500; 0: only at the start).
    pub reestimate_every: usize,
    /// Power iterations per estimate of `ω_max` (default 30).
    pub power_iterations: usize,
    /// Wall-clock cap in seconds, set-up included (default 60; may be infinite).
    pub time_cap: f64,
    /// Largest number of time steps (default 10⁷).
    pub max_steps: usize,
    /// Scaled residual below which the state counts as stationary (default 1e-6).
    pub tolerance: f64,
    /// Kinetic energy, relative to `E_ref`, below which the state counts as at rest
    /// (default 1e-14).
    pub kinetic_tolerance: f64,
    /// Largest relative area / volume error (and wall penetration, R) for
    /// [`DampedStatus::Stationary`] (default 1e-4).
    pub constraint_tolerance: f64,
    /// Record a [`DampedSample`] every this many steps (default 20; ≥ 1).
    pub sample_every: usize,
}

impl Default for DampedOptions {
    fn default() -> Self {
        DampedOptions {
            motion: Motion::Normal,
            area_penalty: 1e6,
            volume_penalty: 1e6,
            wall_penalty: 1e5,
            damping: 16.0,
            safety: 0.7,
            reestimate_every: 500,
            power_iterations: 30,
            time_cap: 60.0,
            max_steps: 10_000_000,
            tolerance: 1e-6,
            kinetic_tolerance: 1e-14,
            constraint_tolerance: 1e-4,
            sample_every: 20,
        }
    }
}

impl DampedOptions {
    fn validate(&self) -> Result<()> {
        let pos = super::positive_option;
        pos("area_penalty", self.area_penalty)?;
        pos("volume_penalty", self.volume_penalty)?;
        pos("wall_penalty", self.wall_penalty)?;
        pos("tolerance", self.tolerance)?;
        pos("kinetic_tolerance", self.kinetic_tolerance)?;
        pos("constraint_tolerance", self.constraint_tolerance)?;
        if !(self.damping.is_finite() && self.damping >= 0.0) {
            return Err(Error::InvalidParameter {
                name: "damping",
                value: self.damping,
                allowed: "must be a finite number ≥ 0".into(),
            });
        }
        if !(self.safety > 0.0 && self.safety < 1.0) {
            return Err(Error::InvalidParameter {
                name: "safety",
                value: self.safety,
                allowed: "the fraction of the stability limit must lie in (0, 1)".into(),
            });
        }
        if self.time_cap.is_nan() || self.time_cap <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "time-cap",
                value: self.time_cap,
                allowed: "the wall-clock cap must be > 0 seconds (may be infinite)".into(),
            });
        }
        let at_least_one = |name: &'static str, v: usize| {
            if v >= 1 {
                Ok(())
            } else {
                Err(Error::InvalidParameter {
                    name,
                    value: v as f64,
                    allowed: "must be ≥ 1".into(),
                })
            }
        };
        at_least_one("max_steps", self.max_steps)?;
        at_least_one("power_iterations", self.power_iterations)?;
        at_least_one("sample_every", self.sample_every)?;
        Ok(())
    }
}

/// How a damped run ended. Only [`DampedStatus::Stationary`] meets the tolerances, and even
/// then the constraints hold only to the penalty's accuracy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DampedStatus {
    /// At rest (residual and kinetic energy below tolerance) with the constraint errors and
    /// the wall penetration within `constraint_tolerance`.
    Stationary,
    /// At rest, but a constraint error or the penetration exceeds `constraint_tolerance`
    /// (raise the penalty).
    ConstraintsViolated,
    /// The wall-clock cap was reached first.
    TimeCap,
    /// The step limit was reached first.
    MaxSteps,
    /// Non-finite values or repeated instabilities.
    NumericalError,
}

/// One sample of the run's history (every `sample_every` steps, and the final state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DampedSample {
    /// Wall-clock seconds since the call started (set-up included).
    pub wall_time: f64,
    /// Simulated time.
    pub time: f64,
    /// Steps so far.
    pub step: usize,
    /// Energy E (no penalty).
    pub energy: f64,
    /// Penalised potential Φ.
    pub potential: f64,
    /// Signed relative area error c_A.
    pub area_error: f64,
    /// Signed relative volume error c_V (0 when the volume is free).
    pub volume_error: f64,
    /// Scaled residual of ∇Φ.
    pub residual: f64,
    /// Kinetic energy ½ vᵀMv.
    pub kinetic: f64,
    /// Current time step.
    pub dt: f64,
}

/// The soft container at the final state.
#[derive(Debug, Clone, PartialEq)]
pub struct DampedWall {
    /// Largest `|p_k| − 1` over the vertex limit points (negative: none touches).
    pub max_penetration: f64,
    /// Vertices with `|p_k| > 1`.
    pub contact_vertices: usize,
    /// Their lumped area over the total.
    pub contact_fraction: f64,
    /// Smallest and largest penalty pressure `k_w d_k` over them (κ/R³; None without).
    pub pressure_range: Option<[f64; 2]>,
    /// Total wall force `−Σ_k k_w m_k d_k p_k/|p_k|` (≈ 0 at equilibrium).
    pub total_force: [f64; 3],
    /// `Σ_k k_w m_k d_k` (its scale).
    pub force_sum: f64,
    /// Wall penalty energy.
    pub energy: f64,
}

/// The result of [`relax_damped`].
#[derive(Debug, Clone)]
pub struct Damped {
    /// Control points `#V × 3`.
    pub positions: Vec<[f64; 3]>,
    /// Energy E/κ = bending + flexo (no penalty).
    pub energy: f64,
    /// `∫ 2H² dA`.
    pub bending: f64,
    /// `∫ (e/2)((f·n)² − 1) dA`.
    pub flexo: f64,
    /// Reduced area reached.
    pub area: f64,
    /// Reduced volume reached.
    pub volume: f64,
    /// Signed relative area error `c_A = (A − Ā)/Ā`.
    pub area_error: f64,
    /// Signed relative volume error (None when the volume is free).
    pub volume_error: Option<f64>,
    /// Penalty estimate of the tension, `σ = k_A c_A / Ā`.
    pub sigma: f64,
    /// Penalty estimate of the pressure, `P = k_V c_V / V̄` (0 when the volume is free).
    pub pressure: f64,
    /// Final scaled residual of `∇Φ` (on the step space).
    pub residual: f64,
    /// Final kinetic energy.
    pub kinetic: f64,
    /// The soft container (None for a free vesicle).
    pub wall: Option<DampedWall>,
    /// Time steps taken.
    pub steps: usize,
    /// Simulated time.
    pub time: f64,
    /// First and last time step.
    pub dt: [f64; 2],
    /// Instabilities caught (each returned to a checkpoint and halved Δt).
    pub restarts: usize,
    /// Wall-clock seconds, set-up included.
    pub wall_time: f64,
    /// The options' cap, for the report.
    pub time_cap: f64,
    /// The run's history (every `sample_every` steps and the final state).
    pub history: Vec<DampedSample>,
    /// Step space used.
    pub motion: Motion,
    /// The penalties `[k_A, k_V, k_w]` and damping γ used.
    pub penalties: [f64; 3],
    /// Damping γ.
    pub damping: f64,
    /// How the run ended.
    pub status: DampedStatus,
    /// Why it stopped, in words.
    pub reason: String,
}

/// `(k_w, lumped areas m_k, limit-point stencils L_k)` of the soft container.
type SoftWall = (f64, Vec<f64>, Vec<Vec<(usize, f64)>>);

/// The penalised potential of the module documentation on one discretisation.
struct Potential<'a> {
    disc: &'a Discretization,
    flexo: Flexo,
    a_bar: f64,
    v_bar: Option<f64>,
    k_a: f64,
    k_v: f64,
    /// `(k_w, lumped areas, limit stencils)` when confined.
    wall: Option<SoftWall>,
}

/// Φ and its parts at one point.
struct State {
    energy: f64,
    area: f64,
    volume: f64,
    potential: f64,
    gradient: Vec<f64>,
}

impl Potential<'_> {
    fn energy_terms(&self) -> Vec<&dyn Term> {
        let mut t: Vec<&dyn Term> = vec![&Bending];
        if self.flexo.e != 0.0 {
            t.push(&self.flexo);
        }
        t
    }

    /// `E`, `A`, `V` and `∇Φ` in one pass over the quadrature points (see [`fused_gradient`]).
    fn evaluate(&self, x: &[[f64; 3]]) -> Result<State> {
        let (e, a, vol, mut g) = fused_gradient(
            self.disc,
            x,
            &self.energy_terms(),
            self.v_bar.is_some(),
            |a, v| {
                let sigma = self.k_a * (a - self.a_bar) / (self.a_bar * self.a_bar);
                let p = self.v_bar.map_or(0.0, |vb| self.k_v * (v - vb) / (vb * vb));
                (sigma, p)
            },
        )?;
        let ca = (a - self.a_bar) / self.a_bar;
        let mut phi = e + 0.5 * self.k_a * ca * ca;
        let mut volume = f64::NAN;
        if let Some(vb) = self.v_bar {
            let cv = (vol - vb) / vb;
            phi += 0.5 * self.k_v * cv * cv;
            volume = vol;
        }
        if let Some((kw, m, stencils)) = &self.wall {
            for (k, st) in stencils.iter().enumerate() {
                let p = limit_point(st, x);
                let r = norm3(p);
                let d = r - 1.0;
                if d > 0.0 {
                    phi += 0.5 * kw * m[k] * d * d;
                    let f = kw * m[k] * d / r;
                    for &(j, w) in st {
                        for c in 0..3 {
                            g[3 * j + c] += f * w * p[c];
                        }
                    }
                }
            }
        }
        Ok(State {
            energy: e,
            area: a,
            volume,
            potential: phi,
            gradient: g,
        })
    }

    /// `∇Φ` without the wall by three [`energy_gradient`] passes (the reference for
    /// [`fused_gradient`]).
    #[cfg(test)]
    fn gradient_by_passes(&self, x: &[[f64; 3]]) -> Vec<f64> {
        let (_, mut g) = crate::terms::energy_gradient(self.disc, x, &self.energy_terms()).unwrap();
        let (a, ga) = crate::terms::energy_gradient(self.disc, x, &[&Area]).unwrap();
        let sigma = self.k_a * (a - self.a_bar) / (self.a_bar * self.a_bar);
        g.iter_mut().zip(&ga).for_each(|(gi, q)| *gi += sigma * q);
        if let Some(vb) = self.v_bar {
            let (v, gv) = crate::terms::energy_gradient(self.disc, x, &[&Volume]).unwrap();
            let p = self.k_v * (v - vb) / (vb * vb);
            g.iter_mut().zip(&gv).for_each(|(gi, q)| *gi += p * q);
        }
        g
    }

    /// The volume when it is free (for the report).
    fn volume_of(&self, x: &[[f64; 3]]) -> Result<f64> {
        energy(self.disc, x, &[&Volume])
    }

    /// Gershgorin bound on the largest eigenvalue of `k_w M⁻¹ Σ_k m_k L_kᵀ L_k`.
    fn wall_bound(&self) -> f64 {
        let Some((kw, m, stencils)) = &self.wall else {
            return 0.0;
        };
        let n = m.len();
        let mut row = vec![0.0; n];
        for (k, st) in stencils.iter().enumerate() {
            let s: f64 = st.iter().map(|&(_, w)| w.abs()).sum();
            for &(i, w) in st {
                row[i] += m[k] * w.abs() * s;
            }
        }
        kw * (0..n).map(|i| row[i] / m[i]).fold(0.0, f64::max)
    }
}

/// `E = Σ terms`, `A`, `V` (NaN unless `with_volume`) and the gradient
/// `∇E + σ∇A + P∇V` with `(σ, P) = coefficients(A, V)`, exactly as
/// [`crate::terms::energy_gradient`] would give from three passes, but with one evaluation of
/// the jets: per face, the integrands' jet derivatives of E, A, V are kept per quadrature point
/// (phase 1, parallel), combined once A and V are summed, and pulled back to the stencil by one
/// chain rule (phase 2, parallel; the scatter is sequential in face order, so the result does
/// not depend on the thread count).
fn fused_gradient(
    disc: &Discretization,
    x: &[[f64; 3]],
    terms: &[&dyn Term],
    with_volume: bool,
    coefficients: impl Fn(f64, f64) -> (f64, f64),
) -> Result<(f64, f64, f64, Vec<f64>)> {
    use crate::surface::loop_basis::SLOTS;
    use crate::terms::dual::NV as NV_JET;
    use crate::terms::D1;
    use rayon::prelude::*;
    if x.len() != disc.n_vertices() || x.iter().flatten().any(|c| !c.is_finite()) {
        return Err(Error::Mesh(format!(
            "{} positions (finite) expected for {} vertices",
            disc.n_vertices(),
            disc.n_vertices()
        )));
    }
    let nf = disc.n_faces();
    // Phase 1: per face (E, A, V) and the per-point jet gradients [g_E, g_A, g_V].
    let phase1: Vec<([f64; 3], Vec<f64>)> = (0..nf)
        .into_par_iter()
        .map_init(Vec::new, |local, f| {
            let o = disc.gather(f, x, local);
            let t = disc.table(f);
            let nq = t.weights.len();
            let mut buf = vec![0.0; nq * 3 * NV_JET];
            let mut vals = [0.0; 3];
            disc.for_each_point(f, local, o, |q, w, _, jet| {
                let mut acc = D1 {
                    v: 0.0,
                    g: [0.0; NV_JET],
                };
                for t in terms {
                    t.add_d1(jet, w, &mut acc);
                }
                let da = Area.d1(jet);
                let b = &mut buf[q * 3 * NV_JET..(q + 1) * 3 * NV_JET];
                vals[0] += acc.v;
                vals[1] += w * da.v;
                for i in 0..NV_JET {
                    b[i] = acc.g[i];
                    b[NV_JET + i] = w * da.g[i];
                }
                if with_volume {
                    let dv = Volume.d1(jet);
                    vals[2] += w * dv.v;
                    for i in 0..NV_JET {
                        b[2 * NV_JET + i] = w * dv.g[i];
                    }
                }
            });
            (vals, buf)
        })
        .collect();
    let (mut e, mut a, mut v) = (0.0, 0.0, 0.0);
    for (vals, _) in &phase1 {
        e += vals[0];
        a += vals[1];
        v += vals[2];
    }
    let (sigma, p) = coefficients(a, v);
    // Phase 2: combine and pull back.
    let locals: Vec<Vec<f64>> = phase1
        .par_iter()
        .enumerate()
        .map(|(f, (_, buf))| {
            let t = disc.table(f);
            let n = t.n;
            let mut out = vec![0.0; 3 * n];
            for q in 0..t.weights.len() {
                let b = &buf[q * 3 * NV_JET..(q + 1) * 3 * NV_JET];
                let rows = &t.values[q * SLOTS * n..(q + 1) * SLOTS * n];
                for s in 0..SLOTS {
                    let r = &rows[s * n..(s + 1) * n];
                    for c in 0..3 {
                        let i = 3 * s + c;
                        let gc = b[i] + sigma * b[NV_JET + i] + p * b[2 * NV_JET + i];
                        if gc != 0.0 {
                            for (j, &rj) in r.iter().enumerate() {
                                out[3 * j + c] += rj * gc;
                            }
                        }
                    }
                }
            }
            out
        })
        .collect();
    let mut g = vec![0.0; 3 * disc.n_vertices()];
    for (f, l) in locals.iter().enumerate() {
        for (k, &vtx) in disc.stencil(f).iter().enumerate() {
            for c in 0..3 {
                g[3 * vtx + c] += l[3 * k + c];
            }
        }
    }
    Ok((e, a, if with_volume { v } else { f64::NAN }, g))
}

fn limit_point(st: &[(usize, f64)], x: &[[f64; 3]]) -> [f64; 3] {
    let mut p = [0.0; 3];
    for &(j, w) in st {
        for c in 0..3 {
            p[c] += w * x[j][c];
        }
    }
    p
}

use crate::vec3::norm as norm3;

/// Projects every vertex's 3-vector of `u` on its normal (in place).
fn project_normal(u: &mut [f64], normals: &[[f64; 3]]) {
    for (i, n) in normals.iter().enumerate() {
        let s = u[3 * i] * n[0] + u[3 * i + 1] * n[1] + u[3 * i + 2] * n[2];
        for c in 0..3 {
            u[3 * i + c] = s * n[c];
        }
    }
}

/// `uᵀ M⁻¹ u` per-vertex blocks (`m_inv` false: `uᵀ M u`).
fn m_norm2(u: &[f64], m: &[f64], inverse: bool) -> f64 {
    m.iter()
        .enumerate()
        .map(|(i, &mi)| {
            let s = u[3 * i].powi(2) + u[3 * i + 1].powi(2) + u[3 * i + 2].powi(2);
            if inverse {
                s / mi
            } else {
                s * mi
            }
        })
        .sum()
}

/// Relaxes `x0` (control points of `mesh`) by damped Newtonian dynamics with fixed penalties
/// (module documentation), with the default quadrature. `observer` is called with every
/// history sample.
///
/// Errors: bad input (wrong number of points, non-finite values, invalid options). Outcomes
/// are in `status`: a run that hits the cap is not an error.
pub fn relax_damped(
    mesh: &Mesh,
    x0: &[[f64; 3]],
    params: &Params,
    opts: &DampedOptions,
    observer: Option<&mut dyn FnMut(&DampedSample)>,
) -> Result<Damped> {
    let started = Instant::now();
    opts.validate()?;
    mesh.check_positions(x0)?;
    let disc = Discretization::new(mesh, &QuadratureSpec::default())?;
    relax_damped_on(&disc, mesh, x0, params, opts, observer, started)
}

#[allow(clippy::too_many_arguments)]
fn relax_damped_on(
    disc: &Discretization,
    mesh: &Mesh,
    x0: &[[f64; 3]],
    params: &Params,
    opts: &DampedOptions,
    mut observer: Option<&mut dyn FnMut(&DampedSample)>,
    started: Instant,
) -> Result<Damped> {
    let nv = x0.len();
    let confined = params.confinement == Confinement::Confined;
    let a_bar = params.area_abs();
    let v_bar = params.volume_abs();
    let e_ref = 8.0 * PI + params.field.abs() * a_bar;
    let mass = lumped_areas(disc, x0);
    if let Some((i, &m)) = mass
        .iter()
        .enumerate()
        .find(|(_, m)| !(m.is_finite() && **m > 0.0))
    {
        return Err(Error::Mesh(format!(
            "vertex {i} has lumped limit-surface area {m}: the start shape is degenerate"
        )));
    }
    let wall = confined.then(|| {
        let st: Vec<Vec<(usize, f64)>> = (0..nv).map(|v| limit_position_stencil(mesh, v)).collect();
        (opts.wall_penalty, mass.clone(), st)
    });
    let pot = Potential {
        disc,
        flexo: Flexo::new(params.field, params.field_dir),
        a_bar,
        v_bar,
        k_a: opts.area_penalty,
        k_v: opts.volume_penalty,
        wall,
    };
    let normal = opts.motion == Motion::Normal;
    let length = (a_bar / (4.0 * PI)).sqrt();
    let lam_wall = pot.wall_bound();

    let mut x = x0.to_vec();
    let mut v = vec![0.0; 3 * nv];
    let mut st = pot.evaluate(&x)?;
    let mut normals = if normal {
        limit_normals(mesh, &x)
    } else {
        Vec::new()
    };
    let force = |st: &State, normals: &[[f64; 3]]| -> Vec<f64> {
        let mut f: Vec<f64> = st.gradient.iter().map(|g| -g).collect();
        if normal {
            project_normal(&mut f, normals);
        }
        f
    };
    let mut f = force(&st, &normals);

    // Power iteration for λ_max(M⁻¹∇²Φ) on the step space, warm-started.
    let mut power_vec: Vec<f64> = (0..3 * nv)
        .map(|k| ((k * 7919 % 1000) as f64 / 500.0 - 1.0) + 0.1)
        .collect();
    let estimate =
        |x: &[[f64; 3]], g0: &[f64], normals: &[[f64; 3]], u: &mut Vec<f64>| -> Result<f64> {
            let mut lam: f64 = 0.0;
            for _ in 0..opts.power_iterations {
                if normal {
                    project_normal(u, normals);
                }
                let nu = m_norm2(u, &mass, false).sqrt();
                if nu == 0.0 || !nu.is_finite() {
                    break;
                }
                u.iter_mut().for_each(|a| *a /= nu);
                let umax = u.iter().fold(0.0f64, |a, b| a.max(b.abs()));
                let eps = 1e-7 * length / umax;
                let xp: Vec<[f64; 3]> = x
                    .iter()
                    .enumerate()
                    .map(|(i, p)| {
                        [
                            p[0] + eps * u[3 * i],
                            p[1] + eps * u[3 * i + 1],
                            p[2] + eps * u[3 * i + 2],
                        ]
                    })
                    .collect();
                let gp = pot.evaluate(&xp)?.gradient;
                let mut w: Vec<f64> = gp.iter().zip(g0).map(|(a, b)| (a - b) / eps).collect();
                if normal {
                    project_normal(&mut w, normals);
                }
                // Rayleigh quotient uᵀHu (u is M-normalised), then u ← M⁻¹Hu.
                lam = lam.max(u.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>());
                for i in 0..nv {
                    for c in 0..3 {
                        w[3 * i + c] /= mass[i];
                    }
                }
                *u = w;
            }
            Ok(lam)
        };
    let dt_from = |lam: f64| opts.safety * 2.0 / (1.1 * lam.max(0.0) + lam_wall).sqrt().max(1e-300);
    let lam0 = estimate(&x, &st.gradient, &normals, &mut power_vec)?;
    let mut halvings = 0usize;
    let mut dt = dt_from(lam0);
    // A stiffness estimate that gives no usable step is a breakdown of the run (an
    // outcome), not bad input: the run ends at its start with NumericalError.
    let mut no_step = (!(dt.is_finite() && dt > 0.0))
        .then(|| format!("no stable time step: the stiffness estimate is {lam0}"));
    let dt_first = dt;

    let mut history = Vec::new();
    let ca_of = |a: f64| (a - a_bar) / a_bar;
    let cv_of = |vol: f64| v_bar.map_or(0.0, |vb| (vol - vb) / vb);
    let residual_of = |f: &[f64]| m_norm2(f, &mass, true).sqrt() * a_bar / e_ref;
    let sample = |step: usize, time: f64, dt: f64, st: &State, f: &[f64], v: &[f64]| DampedSample {
        wall_time: started.elapsed().as_secs_f64(),
        time,
        step,
        energy: st.energy,
        potential: st.potential,
        area_error: ca_of(st.area),
        volume_error: cv_of(st.volume),
        residual: residual_of(f),
        kinetic: 0.5 * m_norm2(v, &mass, false),
        dt,
    };

    let mut checkpoint = (x.clone(), st.potential, 0usize);
    let mut time = 0.0;
    let mut step = 0usize;
    let mut restarts = 0usize;
    let decay_of = |dt: f64| (-opts.damping * dt).exp();
    let mut decay = decay_of(dt);
    let (status, reason) = loop {
        if let Some(why) = no_step.take() {
            break (DampedStatus::NumericalError, why);
        }
        let res = residual_of(&f);
        let kin = 0.5 * m_norm2(&v, &mass, false);
        if res <= opts.tolerance && kin <= opts.kinetic_tolerance * e_ref {
            let ca = ca_of(st.area).abs();
            let cv = cv_of(st.volume).abs();
            let pen = wall_penetration(&pot, &x);
            if ca.max(cv).max(pen) <= opts.constraint_tolerance {
                break (
                    DampedStatus::Stationary,
                    format!(
                        "at rest after {step} steps (residual {res:.2e}, kinetic {kin:.1e}); penalty constraint errors |c_A| {ca:.1e}, |c_V| {cv:.1e}, penetration {:.1e} ≤ {:.0e}",
                        pen.max(0.0),
                        opts.constraint_tolerance
                    ),
                );
            }
            break (
                DampedStatus::ConstraintsViolated,
                format!(
                    "at rest after {step} steps, but the penalty leaves |c_A| {ca:.1e}, |c_V| {cv:.1e}, penetration {:.1e} > {:.0e}: raise the penalties",
                    pen.max(0.0),
                    opts.constraint_tolerance
                ),
            );
        }
        let elapsed = started.elapsed().as_secs_f64();
        if elapsed >= opts.time_cap {
            break (
                DampedStatus::TimeCap,
                format!(
                    "time cap {:.3} s reached after {step} steps (residual {res:.2e}, kinetic {kin:.1e})",
                    opts.time_cap
                ),
            );
        }
        if step >= opts.max_steps {
            break (
                DampedStatus::MaxSteps,
                format!("{step} steps (residual {res:.2e}, kinetic {kin:.1e})"),
            );
        }
        if step % opts.sample_every == 0 {
            let s = sample(step, time, dt, &st, &f, &v);
            if let Some(o) = observer.as_mut() {
                o(&s);
            }
            history.push(s);
        }
        // One conformal symplectic Euler step.
        for i in 0..nv {
            for c in 0..3 {
                let k = 3 * i + c;
                v[k] = decay * v[k] + dt * f[k] / mass[i];
            }
        }
        if normal {
            project_normal(&mut v, &normals);
        }
        for i in 0..nv {
            for c in 0..3 {
                x[i][c] += dt * v[3 * i + c];
            }
        }
        step += 1;
        time += dt;
        let next = if x.iter().flatten().all(|c| c.is_finite()) {
            pot.evaluate(&x).ok()
        } else {
            None
        };
        let unstable = match &next {
            None => true,
            Some(s) => {
                !s.potential.is_finite()
                    || s.potential + 0.5 * m_norm2(&v, &mass, false) > checkpoint.1 + 1e-2 * e_ref
            }
        };
        if unstable {
            restarts += 1;
            halvings += 1;
            if halvings > 30 {
                break (
                    DampedStatus::NumericalError,
                    format!("unstable after {restarts} step halvings (Δt = {dt:.2e})"),
                );
            }
            x = checkpoint.0.clone();
            st = pot.evaluate(&x)?;
            v.iter_mut().for_each(|a| *a = 0.0);
            dt *= 0.5;
            decay = decay_of(dt);
            if normal {
                normals = limit_normals(mesh, &x);
            }
            f = force(&st, &normals);
            continue;
        }
        st = next.unwrap();
        if normal {
            normals = limit_normals(mesh, &x);
        }
        f = force(&st, &normals);
        if step % 100 == 0 {
            let mech = st.potential + 0.5 * m_norm2(&v, &mass, false);
            checkpoint = (x.clone(), mech, step);
        }
        if opts.reestimate_every > 0 && step % opts.reestimate_every == 0 {
            let lam = estimate(&x, &st.gradient, &normals, &mut power_vec)?;
            let d = dt_from(lam) * 0.5f64.powi(halvings as i32);
            if d.is_finite() && d > 0.0 {
                dt = d;
                decay = decay_of(dt);
            }
        }
    };
    let last = sample(step, time, dt, &st, &f, &v);
    if let Some(o) = observer.as_mut() {
        o(&last);
    }
    history.push(last);

    let bending = energy(disc, &x, &[&Bending])?;
    let flexo = if params.field != 0.0 {
        energy(disc, &x, &[&pot.flexo])?
    } else {
        0.0
    };
    let volume = match v_bar {
        Some(_) => st.volume,
        None => pot.volume_of(&x)?,
    };
    let ca = ca_of(st.area);
    let cv = v_bar.map(|vb| (st.volume - vb) / vb);
    let wall_report = pot.wall.as_ref().map(|(kw, m, stencils)| {
        let mut rep = DampedWall {
            max_penetration: f64::NEG_INFINITY,
            contact_vertices: 0,
            contact_fraction: 0.0,
            pressure_range: None,
            total_force: [0.0; 3],
            force_sum: 0.0,
            energy: 0.0,
        };
        let mtot: f64 = m.iter().sum();
        for (k, s) in stencils.iter().enumerate() {
            let p = limit_point(s, &x);
            let r = norm3(p);
            let d = r - 1.0;
            rep.max_penetration = rep.max_penetration.max(d);
            if d > 0.0 {
                rep.contact_vertices += 1;
                rep.contact_fraction += m[k] / mtot;
                let pr = kw * d;
                rep.pressure_range = Some(match rep.pressure_range {
                    None => [pr, pr],
                    Some([lo, hi]) => [lo.min(pr), hi.max(pr)],
                });
                for c in 0..3 {
                    rep.total_force[c] -= kw * m[k] * d * p[c] / r;
                }
                rep.force_sum += kw * m[k] * d;
                rep.energy += 0.5 * kw * m[k] * d * d;
            }
        }
        rep
    });
    Ok(Damped {
        residual: residual_of(&f),
        kinetic: 0.5 * m_norm2(&v, &mass, false),
        positions: x,
        energy: st.energy,
        bending,
        flexo,
        area: st.area / (4.0 * PI),
        volume: volume / (4.0 * PI / 3.0),
        area_error: ca,
        volume_error: cv,
        sigma: opts.area_penalty * ca / a_bar,
        pressure: match (cv, v_bar) {
            (Some(c), Some(vb)) => opts.volume_penalty * c / vb,
            _ => 0.0,
        },
        wall: wall_report,
        steps: step,
        time,
        dt: [dt_first, dt],
        restarts,
        wall_time: started.elapsed().as_secs_f64(),
        time_cap: opts.time_cap,
        history,
        motion: opts.motion,
        penalties: [
            opts.area_penalty,
            opts.volume_penalty,
            if confined { opts.wall_penalty } else { 0.0 },
        ],
        damping: opts.damping,
        status,
        reason,
    })
}

/// Largest `|p_k| − 1` (0 for a free vesicle).
fn wall_penetration(pot: &Potential, x: &[[f64; 3]]) -> f64 {
    match &pot.wall {
        None => 0.0,
        Some((_, _, stencils)) => stencils
            .iter()
            .map(|s| norm3(limit_point(s, x)) - 1.0)
            .fold(0.0, f64::max),
    }
}

impl Damped {
    /// Whether the run ended [`DampedStatus::Stationary`].
    pub fn is_stationary(&self) -> bool {
        self.status == DampedStatus::Stationary
    }

    /// The energy error of every history sample against a reference energy:
    /// `(wall_time, |E − e_ref|)`.
    pub fn energy_errors(&self, e_ref: f64) -> Vec<(f64, f64)> {
        self.history
            .iter()
            .map(|s| (s.wall_time, (s.energy - e_ref).abs()))
            .collect()
    }

    /// The first wall time after which `|E − e_ref| ≤ eps` holds for every later sample
    /// (None if the last sample misses it).
    pub fn time_to_accuracy(&self, e_ref: f64, eps: f64) -> Option<f64> {
        let errs = self.energy_errors(e_ref);
        let mut t = None;
        for &(w, e) in errs.iter().rev() {
            if e <= eps {
                t = Some(w);
            } else {
                break;
            }
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::start;

    /// The one-pass gradient equals the sum of the three `energy_gradient` passes, and its
    /// values those of `energy`.
    #[test]
    fn fused_gradient_matches_separate_passes() {
        let (mesh, x) = start::spheroid(2, 1.1, 1.4).unwrap();
        let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
        for (field, vbar) in [(0.0, None), (2.0, Some(3.5))] {
            let pot = Potential {
                disc: &disc,
                flexo: Flexo::new(field, [0.3, 0.0, 1.0]),
                a_bar: 4.0 * PI,
                v_bar: vbar,
                k_a: 1e3,
                k_v: 1e2,
                wall: None,
            };
            let st = pot.evaluate(&x).unwrap();
            let g = pot.gradient_by_passes(&x);
            let scale = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (a, b) in st.gradient.iter().zip(&g) {
                assert!((a - b).abs() <= 1e-12 * scale, "{a} vs {b}");
            }
            let e = energy(&disc, &x, &pot.energy_terms()).unwrap();
            let a = energy(&disc, &x, &[&Area]).unwrap();
            assert!((st.energy - e).abs() <= 1e-12 * e.abs());
            assert!((st.area - a).abs() <= 1e-12 * a);
            if vbar.is_some() {
                let v = energy(&disc, &x, &[&Volume]).unwrap();
                assert!((st.volume - v).abs() <= 1e-12 * v);
            }
        }
    }
}
