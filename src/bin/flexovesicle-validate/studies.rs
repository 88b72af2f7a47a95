//! The validation studies: what the report says (each section's Markdown and pictures)
//! and, beside it, the numbers that are checked ([`ReportData`]). Every number is
//! computed when the studies run; no I/O here.
//!
//! Studies of method (ii) (finite elements): convergence on the sphere, free vesicles
//! against method (i), the confined vesicle at (1.2, 0.8) against method (i) (energy,
//! multipliers, contact set, wall forces, shapes). Studies of method (i) (axisymmetric):
//! integrator self-convergence, envelope identities, free-vesicle branches against
//! Seifert–Berndl–Lipowsky (1991), the paper's single-cap model against the non-adhesive
//! equilibrium over e, the paper's Fig. 1 profiles, force balance and reactions (both
//! methods).

use flexovesicle::axisym::{
    self, continuation, AxisymOptions, AxisymSolution, Branch, ContactMode,
};
use flexovesicle::error::Error;
use flexovesicle::model::{Confinement, Params, Status};
use flexovesicle::pipeline::{self, AxisymMethod, Detail, Method, Problem};
use flexovesicle::render::profile::{
    detachment_points, profile_points, render_profile, render_profiles_overlay, OverlayOptions,
    OverlayProfile, ProfileOptions,
};
use flexovesicle::render::{Canvas, Plot};
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::time::Instant;

/// Why a study could not be completed: the library refused an input, or a solve the study
/// depends on ended without the state it needs (the library reports that as an outcome;
/// for the report it ends the run).
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The library refused an input.
    #[error(transparent)]
    Input(#[from] Error),
    /// A solve the study needs ended without a usable state.
    #[error("{0}")]
    Failed(String),
}

/// The studies' result type.
pub type Result<T> = std::result::Result<T, StudyError>;

/// One study of the report.
pub struct Section {
    /// Heading.
    pub title: String,
    /// Markdown body (tables, text).
    pub body: String,
    /// Pictures (file name, canvas), written beside the report.
    pub images: Vec<(String, Canvas)>,
    /// Wall time of the study.
    pub seconds: f64,
}

/// The studies' results: the sections of the report, and the numbers that are checked.
#[allow(dead_code)]
pub struct Report {
    /// The sections, in the order of the report.
    pub sections: Vec<Section>,
    /// The checked numbers, as computed (not as printed).
    pub data: ReportData,
}

/// The numbers of the report that carry a claim (one row per table row they come from),
/// unrounded. The binary writes the Markdown only; its tests check these. A row keeps
/// every column of its table, checked or not (hence `allow(dead_code)` on these types).
#[derive(Clone, Debug, Default)]
#[allow(dead_code)]
pub struct ReportData {
    /// Free-vesicle energies against Seifert–Berndl–Lipowsky 1991.
    pub sbl: Vec<SblRow>,
    /// Method (i)'s envelope identities.
    pub envelope: Vec<EnvelopeRow>,
    /// Method (ii)'s envelope identities (full report only).
    pub fe_envelope: Vec<FeEnvelopeRow>,
    /// The confined method-(ii) relaxations at (1.2, 0.8) against method (i).
    pub fe_confined: Vec<FeConfinedRow>,
    /// The wall forces of those relaxations.
    pub fe_wall_forces: Vec<WallForceRow>,
    /// The near-sphere (e-perturbation) limit: method (i) against second-order theory.
    pub near_sphere: Vec<NearSphereRow>,
    /// Observed orders of theory − method (i) as δ → 0: (energy of each branch, field
    /// splitting ∂E*/∂e|prolate − ∂E*/∂e|oblate).
    pub near_sphere_orders: Option<(f64, f64)>,
    /// Observed order of the confined near-sphere's energy error against the dimple theory.
    pub confined_near_sphere_order: Option<f64>,
}

/// One δ = 1 − v of the near-sphere study (a = 1, free): method (i)'s prolate and oblate
/// states at e = 0 against the second-order shape theory of docs/near-sphere.md.
#[derive(Clone, Debug)]
#[allow(dead_code)]
pub struct NearSphereRow {
    /// δ = 1 − v_red.
    pub delta: f64,
    /// E* − E*_theory of the prolate and the oblate branch, e = 0.
    pub energy_error: [f64; 2],
    /// ∂E*/∂e|prolate − ∂E*/∂e|oblate at e = 0 (Hellmann–Feynman, method (i)).
    pub split: f64,
    /// Its theory, −(32π/15)√(5δ/3).
    pub split_theory: f64,
    /// {[E_p − E_o](e₀) − [E_p − E_o](−e₀)}/(2e₀), a finite-field split.
    pub split_finite: f64,
    /// The small field e₀ of `split_finite`.
    pub field: f64,
}

/// One free-vesicle branch point against the energy read off SBL 1991, Fig. 8.
#[derive(Clone, Debug)]
#[allow(dead_code)]
pub struct SblRow {
    /// Branch.
    pub branch: Branch,
    /// Reduced volume.
    pub volume: f64,
    /// F/8π by method (i).
    pub energy_over_8pi: f64,
    /// F/8π read off SBL 1991 (about 1 %).
    pub reference: f64,
    /// 100 (F − F_SBL)/F_SBL.
    pub difference_percent: f64,
}

/// Method (i)'s envelope identities at (1.2, 0.8) and one e: relative residuals of
/// ∂E*/∂e = J, ∂E*/∂a = −4πσ, ∂E*/∂v = −(4π/3)P (each |x − y| / max(|y|, 1)).
#[derive(Clone, Debug)]
#[allow(dead_code)]
pub struct EnvelopeRow {
    /// Field e.
    pub e: f64,
    /// Contact topology at the centre.
    pub topology: String,
    /// Whether every side of every difference has the centre's topology.
    pub same_topology: bool,
    /// The residuals of the identities in e, a, v.
    pub residuals: [f64; 3],
}

/// Method (ii)'s envelope identities at (1.2, 0.8), one e and one mesh level.
#[derive(Clone, Debug)]
#[allow(dead_code)]
pub struct FeEnvelopeRow {
    /// Field e.
    pub e: f64,
    /// Mesh level.
    pub level: usize,
    /// How the centre ended and, if converged, the identities.
    pub outcome: FeEnvelopeOutcome,
}

/// The result of one row of method (ii)'s envelope identities.
#[derive(Clone, Debug)]
#[allow(dead_code)]
pub enum FeEnvelopeOutcome {
    /// The centre did not converge (the relaxation's reason).
    NotConverged(String),
    /// The identities were evaluated.
    Evaluated {
        /// Contact vertices at the centre.
        contact_vertices: usize,
        /// Whether every side has as many contact vertices as the centre.
        same_contact: bool,
        /// Relative residuals of the identities in e, a, v (as [`EnvelopeRow`]).
        residuals: [f64; 3],
    },
}

/// One confined relaxation by method (ii) against method (i).
#[derive(Clone, Debug)]
#[allow(dead_code)]
pub struct FeConfinedRow {
    /// Field e.
    pub e: f64,
    /// Mesh level.
    pub level: usize,
    /// Control vertices.
    pub vertices: usize,
    /// E by method (ii).
    pub energy_fe: f64,
    /// E by method (i).
    pub energy_axisym: f64,
    /// |E_FE − E_i| / |E_i|.
    pub relative_difference: f64,
    /// How the relaxation ended.
    pub status: Status,
    /// Its optimality residual.
    pub residual: f64,
}

/// The wall forces of one confined relaxation by method (ii).
#[derive(Clone, Debug)]
#[allow(dead_code)]
pub struct WallForceRow {
    /// Field e.
    pub e: f64,
    /// Mesh level.
    pub level: usize,
    /// max |p_k| − 1 over the vertex limit points (≤ 0 to solver tolerance).
    pub penetration: f64,
    /// How the relaxation ended.
    pub status: Status,
    /// The contact report's numbers (None: the relaxation has no contact report).
    pub contact: Option<WallContact>,
}

/// The numbers of a contact report (see the force-balance section of the report).
#[derive(Clone, Debug)]
#[allow(dead_code)]
pub struct WallContact {
    /// Vertices with a positive wall force λ_k.
    pub contact_vertices: usize,
    /// Σ λ_k.
    pub force_sum: f64,
    /// |Σ F| / Σ λ_k (None when Σ λ_k = 0).
    pub total_force: Option<f64>,
    /// |Σ F − P ∂V_h/∂t| / Σ λ_k, the part the volume quadrature does not explain (None
    /// when Σ λ_k = 0).
    pub unexplained_force: Option<f64>,
    /// Smallest pressure λ_k/m_k over all vertices (≥ 0: no adhesion).
    pub min_pressure: f64,
    /// Smallest and largest pressure over the contact vertices (None: no contact vertex).
    pub contact_pressure: Option<(f64, f64)>,
    /// max |x| − 1 over the quadrature points of the limit surface.
    pub bulge: f64,
}

/// Method (i) by the library's entry point; a search that found nothing is
/// [`StudyError::Failed`] with the solution's reason.
fn axisym_solve(problem: &Problem) -> Result<AxisymSolution> {
    let s = pipeline::solve(problem)?;
    match s.detail {
        Detail::Axisym(x) => Ok(*x),
        _ => Err(StudyError::Failed(s.reason.to_string())),
    }
}

/// Method (i) with `method`'s options at (a, v, e), confined or free.
fn axisym_with(a: f64, v: f64, e: f64, free: bool, method: AxisymMethod) -> Result<AxisymSolution> {
    axisym_solve(&Problem {
        free,
        method: Method::Axisym(method),
        ..Problem::axisym(a, v, e)
    })
}

/// Method (i) with its default options at (a, v, e) in the container.
fn confined(a: f64, v: f64, e: f64) -> Result<AxisymSolution> {
    axisym_solve(&Problem::axisym(a, v, e))
}

/// A free vesicle on `branch` by method (i), a = 1.
fn free_branch(v: f64, e: f64, branch: Branch) -> Result<AxisymSolution> {
    axisym_with(
        1.0,
        v,
        e,
        true,
        AxisymMethod {
            branch: Some(branch),
            ..Default::default()
        },
    )
}

fn status_str(s: &AxisymSolution) -> String {
    serde_json::to_value(s.status)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_default()
}

fn deg(x: f64) -> f64 {
    x.to_degrees()
}

fn contacts_str(s: &AxisymSolution) -> String {
    let v: Vec<String> = s
        .eval
        .contacts
        .iter()
        .map(|c| {
            if (c[0] - c[1]).abs() < 1e-12 {
                format!("ring {:.3}°", deg(c[0]))
            } else {
                format!("[{:.3}°, {:.3}°]", deg(c[0]), deg(c[1]))
            }
        })
        .collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

/// Study 1 (method ii discretisation): FE energy of limit surfaces through the unit sphere
/// against 8π − 4πe/3, vs refinement.
fn study_fe_sphere(q: bool) -> Result<Section> {
    let t0 = Instant::now();
    let levels: Vec<usize> = if q {
        vec![1, 2, 3]
    } else {
        vec![1, 2, 3, 4, 5, 6]
    };
    let mut body = String::from("Loop-subdivision limit surfaces whose vertex limit points lie on the unit sphere (`surface::icosphere::refined_sphere`), scored with the default quadrature. The energy is E = E_b + eJ with J = ½∫((z·n)² − 1) dA; the sphere has E_b = 8π and J = −4π/3, so the error of E for any e follows from the two columns (for e = −10 the two errors partly cancel). h = 2^−level (edge length ∝ h); observed order p = log₂(err_l / err_{l+1}).\n\n| level | vertices | abs(E_b − 8π) | order | abs(J + 4π/3) | order | abs(E − E_sphere), e = 10 | e = −10 |\n|---|---|---|---|---|---|---|---|\n");
    let mut plot = Plot::new("FE sphere: errors vs h")
        .x_label("h = 2^-level")
        .y_label("|error|")
        .log_log();
    let (mut pb, mut pj) = (Vec::new(), Vec::new());
    let (mut prev_b, mut prev_j): (Option<f64>, Option<f64>) = (None, None);
    for &l in &levels {
        let (m, x) = flexovesicle::surface::icosphere::refined_sphere(l)?;
        let r = flexovesicle::terms::score::score_mesh(&m, &x, 1.0, [0.0, 0.0, 1.0])?;
        let eb = (r.bending - 8.0 * PI).abs();
        let ej = (r.flexo + 4.0 * PI / 3.0).abs();
        let ord = |p: Option<f64>, e: f64| {
            p.map_or("—".to_string(), |p| format!("{:.2}", (p / e).log2()))
        };
        let e10 =
            (r.bending + 10.0 * r.flexo - flexovesicle::model::sphere_energy(1.0, 10.0)).abs();
        let em10 =
            (r.bending - 10.0 * r.flexo - flexovesicle::model::sphere_energy(1.0, -10.0)).abs();
        let _ = writeln!(
            body,
            "| {l} | {} | {eb:.3e} | {} | {ej:.3e} | {} | {e10:.3e} | {em10:.3e} |",
            x.len(),
            ord(prev_b, eb),
            ord(prev_j, ej)
        );
        prev_b = Some(eb);
        prev_j = Some(ej);
        let h = 0.5f64.powi(l as i32);
        pb.push((h, eb));
        pj.push((h, ej));
    }
    plot = plot
        .line_markers("bending |E_b - 8π|", pb)
        .line_markers("field integral |J + 4π/3|", pj)
        .reference("slope 2", (0.125, 1e-3), 2.0)
        .reference("slope 4", (0.125, 1e-4), 4.0);
    Ok(Section {
        title: "FE discretisation on the sphere (method ii)".into(),
        body,
        images: vec![("fe_sphere.png".into(), plot.render(720, 480))],
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Coverage of the (a, v) plane at e = 0 by method (i): the status of the cold solve
/// (contact-set discovery) on a grid, so that users see where the axisymmetric solver
/// does and does not deliver a valid equilibrium.
fn study_coverage(q: bool) -> Result<Section> {
    let t0 = Instant::now();
    let (areas, vols): (Vec<f64>, Vec<f64>) = if q {
        (vec![1.1, 1.2], vec![0.8])
    } else {
        (vec![1.05, 1.1, 1.2, 1.3, 1.4], vec![0.6, 0.7, 0.8, 0.9])
    };
    let mut body = String::from("Cold solves at e = 0 (`flexovesicle axisym --area a --volume v`: contact-set discovery and its fallbacks — continuation from anchors, growing the free shape into the container). A cell gives the status, the contact topology and E/8π of the lowest-energy valid state found; anything but `converged` is a state the solver refused to report as an equilibrium (see the reason in `axisym --json`). A valid state far above its neighbours in energy is a higher stationary state: the solver returns the lowest valid one it found, which need not be the global minimum. Continuation from a solved neighbour (`flexovesicle sweep`) can succeed where a cold solve does not.\n\n");
    let _ = write!(body, "| a \\ v |");
    for v in &vols {
        let _ = write!(body, " {v} |");
    }
    body.push_str("\n|---|");
    for _ in &vols {
        body.push_str("---|");
    }
    body.push('\n');
    let mut ok = 0;
    let mut total = 0;
    for &a in &areas {
        let _ = write!(body, "| {a} |");
        for &v in &vols {
            if v > a.powf(1.5) {
                body.push_str(" — |");
                continue;
            }
            total += 1;
            let cell = match confined(a, v, 0.0) {
                Ok(s) => {
                    if s.status.is_valid() {
                        ok += 1;
                    }
                    format!(
                        " {} {} {:.4} |",
                        status_str(&s),
                        s.topology.name(),
                        s.eval.energy / (8.0 * PI)
                    )
                }
                Err(e) => format!(" not found ({e}) |"),
            };
            body.push_str(&cell);
        }
        body.push('\n');
    }
    let _ = writeln!(body, "\nValid equilibria found in {ok} of {total} cells.");
    Ok(Section {
        title: "Coverage of the (a, v) plane (method i, e = 0)".into(),
        body,
        images: vec![],
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Study 3 (free part): method (ii) against method (i) for free vesicles, vs mesh level;
/// and the relaxed free vesicle with only its area fixed against 8π.
fn study_fe_free(q: bool) -> Result<Section> {
    use flexovesicle::solve::{self, RelaxOptions};
    let t0 = Instant::now();
    let levels: Vec<usize> = if q { vec![2, 3] } else { vec![2, 3, 4] };
    let mut body = String::from("Free vesicles relaxed by method (ii) (augmented Lagrangian, Newton with the exact sparse Hessian) from the revolved method-(i) shape, against method (i). Confined vesicles (where e = −10, whose neck of radius ≈ 0.004 the meshes do not resolve, starts from e = −1 continued in e in steps ≤ 1.8): the next section.\n\n| case | level | vertices | E (FE) | E (method i) | relative difference | observed order | status |\n|---|---|---|---|---|---|---|---|\n");
    let mut plot = Plot::new("FE vs method (i), free vesicles")
        .x_label("h = 2^-level")
        .y_label("|E_FE - E_axisym| / E_axisym")
        .log_log();
    for (label, v, b, e) in [
        ("prolate v=0.8", 0.8, Branch::Prolate, 0.0),
        ("oblate v=0.65", 0.65, Branch::Oblate, 0.0),
        ("prolate v=0.8, e=1", 0.8, Branch::Prolate, 1.0),
    ] {
        if q && e != 0.0 {
            continue;
        }
        let p = Params::new(1.0, Some(v), e, Confinement::Free)?;
        let ax = free_branch(v, e, b)?;
        let mut pts = Vec::new();
        let mut prev: Option<f64> = None;
        for &l in &levels {
            let (mesh, x0) = solve::start::revolve(l, &ax.eval.samples)?;
            let r = solve::relax(&mesh, &x0, &p, &RelaxOptions::default(), None)?;
            let d = (r.energy - ax.eval.energy).abs() / ax.eval.energy.abs();
            let ord = prev.map_or("—".to_string(), |pv| format!("{:.2}", (pv / d).log2()));
            prev = Some(d);
            let _ = writeln!(
                body,
                "| {label} | {l} | {} | {:.10} | {:.10} | {d:.3e} | {ord} | {:?} |",
                x0.len(),
                r.energy,
                ax.eval.energy,
                r.status
            );
            pts.push((0.5f64.powi(l as i32), d));
        }
        plot = plot.line_markers(label, pts);
    }
    body.push_str("\nSphere with only the area fixed (volume free), relaxed from a sphere start: Willmore's inequality E ≥ 8π and E → 8π.\n\n| level | E − 8π | σ | status |\n|---|---|---|---|\n");
    for &l in &levels {
        let p = Params::new(1.0, None, 0.0, Confinement::Free)?;
        let (mesh, x0) = solve::start::sphere(l, 1.0)?;
        let r = solve::relax(&mesh, &x0, &p, &RelaxOptions::default(), None)?;
        let _ = writeln!(
            body,
            "| {l} | {:.3e} | {:.2e} | {:?} |",
            r.energy - 8.0 * PI,
            r.sigma,
            r.status
        );
    }
    Ok(Section {
        title: "Method (ii) against method (i): free vesicles".into(),
        body,
        images: vec![("fe_vs_axisym_free.png".into(), plot.render(720, 480))],
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// One confined relaxation by method (ii) at (1.2, 0.8), shared by the FE–method (i)
/// comparison, the Fig. 1 pictures and the force balance.
struct FeCase {
    e: f64,
    level: usize,
    mesh: flexovesicle::surface::Mesh,
    relaxed: flexovesicle::solve::Relaxed,
    /// Wall time of the relaxation (revolving the start shape included).
    seconds: f64,
}

/// The confined FE relaxations and their method-(i) references.
struct FeConfined {
    /// Method (i) at each e (the start shapes and the references).
    axisym: Vec<(f64, AxisymSolution)>,
    /// Every (e, level), levels ascending within each e.
    cases: Vec<FeCase>,
    /// Wall time of all of it.
    seconds: f64,
}

impl FeConfined {
    fn reference(&self, e: f64) -> &AxisymSolution {
        &self.axisym.iter().find(|(x, _)| *x == e).unwrap().1
    }

    /// The finest level of each e.
    fn finest(&self) -> Vec<&FeCase> {
        self.axisym
            .iter()
            .filter_map(|(e, _)| {
                self.cases
                    .iter()
                    .filter(|c| c.e == *e)
                    .max_by_key(|c| c.level)
            })
            .collect()
    }
}

/// Mesh levels of the confined FE study (10·4^L + 2 vertices).
fn fe_confined_levels(q: bool, e: f64) -> Vec<usize> {
    if q {
        vec![2]
    } else if e.abs() > 1.0 {
        // e = ±10 (e = −10 by continuation in e from −1): level 4 in 16 s (e = 10) and
        // 5 min (e = −10, 424 contact vertices)
        vec![2, 3, 4]
    } else {
        // level 5 (10242 vertices): about 20 s at e = 1 (no contact from level 3 on), 4–5 min
        // at e = 0 and −1 (a ring contact: the contact set takes ~30 Newton steps to settle)
        vec![2, 3, 4, 5]
    }
}

/// Field values of the confined FE study.
fn fe_confined_fields(q: bool) -> Vec<f64> {
    if q {
        vec![0.0]
    } else {
        vec![0.0, 1.0, -1.0, 10.0, -10.0]
    }
}

/// Relaxes the confined (1.2, 0.8) vesicle by method (ii) from the revolved method-(i)
/// shape at every field value and level of the study.
fn fe_confined_runs(q: bool) -> Result<FeConfined> {
    use flexovesicle::solve::{self, RelaxOptions};
    let t0 = Instant::now();
    let mut axisym = Vec::new();
    let mut cases = Vec::new();
    for e in fe_confined_fields(q) {
        let p = Params::new(1.2, Some(0.8), e, Confinement::Confined)?;
        let ax = confined(1.2, 0.8, e)?;
        if !ax.status.is_valid() {
            return Err(StudyError::Failed(format!(
                "method (i) found no valid state at e = {e}: {}",
                ax.reason
            )));
        }
        for level in fe_confined_levels(q, e) {
            let t = Instant::now();
            // from e = ±1 by continuation in e where the mesh does not resolve the revolved
            // start (e = −10: a neck of radius ≈ 0.004)
            let st = solve::start::axisym_start(level, &p, &ax)?.map_err(StudyError::Failed)?;
            let mut rl = solve::Relaxer::new(&st.mesh)?;
            let o = RelaxOptions::default();
            let relaxed = match st.from_field {
                None => rl.relax(&st.x, &p, &o, None)?,
                Some(e0) => {
                    let fp = rl.relax_in_field(&st.x, &p, e0, &o, None, None)?;
                    if fp.field != e {
                        return Err(StudyError::Failed(format!(
                            "method (ii) at e = {} (continuation to e = {e}, level {level}): {}",
                            fp.field, fp.relaxed.reason
                        )));
                    }
                    fp.relaxed
                }
            };
            let mesh = st.mesh;
            cases.push(FeCase {
                e,
                level,
                mesh,
                relaxed,
                seconds: t.elapsed().as_secs_f64(),
            });
        }
        axisym.push((e, ax));
    }
    Ok(FeConfined {
        axisym,
        cases,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Polar-angle segments (radians) as text in degrees.
fn segments_str(segs: &[[f64; 2]]) -> String {
    if segs.is_empty() {
        return "none".into();
    }
    segs.iter()
        .map(|s| format!("[{:.2}°, {:.2}°]", deg(s[0]), deg(s[1])))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Least-squares slope of log y against log x.
pub fn loglog_slope(pts: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = pts
        .iter()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0)
        .map(|p| (p.0.ln(), p.1.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    Some(sxy / sxx)
}

/// Study 3 (confined part): method (ii) against method (i) at (1.2, 0.8), vs mesh level.
fn study_fe_confined(fc: &FeConfined, data: &mut ReportData) -> Result<Section> {
    let mut body = String::from("The confined vesicle at (a, v) = (1.2, 0.8) relaxed by method (ii) in the unit container (`solve::relax` with `Confinement::Confined`: every vertex limit point kept inside the wall by a second-order cone, Clarabel subproblems, then Newton on the fixed active set) from the revolved method-(i) shape, against method (i) (`flexovesicle relax --area 1.2 --volume 0.8 --field e --level L` for one case; level 5, 10242 vertices, at e = 0 and ±1: at e = 0 and −1 the status says whether the optimality residual reached 1e-8, the solver's tolerance; at this size it can end a little above it, frozen with the contact set fixed, and the energy is then still that of the stationary state to the digits shown). h = 2^−level; observed order p = log₂(d_l / d_{l+1}) of the relative energy difference d between consecutive levels, and the least-squares slope of log d against log h over all levels (the fit). Wall time: revolving the start shape and relaxing, this run.\n\n| e | level | vertices | E (FE) | E (method i) | E_FE − E_i | relative difference | observed order | status | residual | wall time (s) |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    let mut table2 = String::from("\nMultipliers and contact set. σ: tension (κ/R²), P: pressure (κ/R³); the FE contact vertices are those with a positive wall force λ_k, grouped into polar-angle segments (from the south pole of the field axis; vertices within 2.5 mesh spacings belong to one segment).\n\n| e | level | σ (FE) | σ (method i) | σ_FE − σ_i | P (FE) | P (method i) | P_FE − P_i | FE contact vertices | FE contact polar angles | method (i) contacts |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    let mut fits = String::from(
        "\nFitted order of the relative energy difference (slope of log d against log h):\n\n",
    );
    let mut plot = Plot::new("FE vs method (i), confined (1.2, 0.8)")
        .x_label("h = 2^-level")
        .y_label("|E_FE - E_axisym| / E_axisym")
        .log_log();
    for (e, ax) in &fc.axisym {
        let mut pts = Vec::new();
        let mut prev: Option<f64> = None;
        for c in fc.cases.iter().filter(|c| c.e == *e) {
            let r = &c.relaxed;
            let d = (r.energy - ax.eval.energy).abs() / ax.eval.energy.abs();
            let ord = prev.map_or("—".to_string(), |pv| format!("{:.2}", (pv / d).log2()));
            prev = Some(d);
            data.fe_confined.push(FeConfinedRow {
                e: *e,
                level: c.level,
                vertices: c.mesh.n_vertices(),
                energy_fe: r.energy,
                energy_axisym: ax.eval.energy,
                relative_difference: d,
                status: r.status,
                residual: r.residual,
            });
            let _ = writeln!(
                body,
                "| {e} | {} | {} | {:.8} | {:.8} | {:+.3e} | {d:.3e} | {ord} | {:?} | {:.1e} | {:.1} |",
                c.level,
                c.mesh.n_vertices(),
                r.energy,
                ax.eval.energy,
                r.energy - ax.eval.energy,
                r.status,
                r.residual,
                c.seconds
            );
            let (nc, segs) = r.contact.as_ref().map_or((0, "none".to_string()), |k| {
                (k.contact_vertices, segments_str(&k.segments))
            });
            let _ = writeln!(
                table2,
                "| {e} | {} | {:.6} | {:.6} | {:+.2e} | {:.6} | {:.6} | {:+.2e} | {nc} | {segs} | {} |",
                c.level,
                r.sigma,
                ax.sigma,
                r.sigma - ax.sigma,
                r.pressure,
                ax.pressure,
                r.pressure - ax.pressure,
                contacts_str(ax)
            );
            pts.push((0.5f64.powi(c.level as i32), d));
        }
        let _ = writeln!(
            fits,
            "- e = {e}: {}",
            loglog_slope(&pts).map_or("— (one level)".to_string(), |s| format!("{s:.2}"))
        );
        plot = plot.line_markers(&format!("e = {e}"), pts);
    }
    plot = plot
        .reference("slope 2", (0.125, 1e-3), 2.0)
        .reference("slope 3", (0.125, 3e-3), 3.0);
    body.push_str(&table2);
    body.push_str(&fits);
    Ok(Section {
        title: "Method (ii) against method (i): confined, (1.2, 0.8)".into(),
        body,
        images: vec![("fe_vs_axisym_confined.png".into(), plot.render(720, 480))],
        seconds: fc.seconds,
    })
}

/// Study 2: energy and contact angle vs integrator tolerance.
fn study_tolerance(q: bool) -> Result<Section> {
    let t0 = Instant::now();
    let tols: Vec<f64> = if q {
        vec![1e-8, 1e-10, 1e-12]
    } else {
        vec![1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13]
    };
    let mut body = String::from("Energy and largest contact angle α against the per-step tolerance of the RK45 integrator (relative = absolute), each re-solved by Newton on its topology from the default solution; the reference is tolerance 1e-13.\n\n");
    let mut plot = Plot::new("method (i): |E - E_ref| vs integrator tolerance")
        .x_label("tolerance")
        .y_label("|E - E_ref|")
        .log_log();
    for e in [0.0, 10.0] {
        let s = confined(1.2, 0.8, e)?;
        let mut o = AxisymOptions::default();
        o.newton.ode.rtol = 1e-13;
        o.newton.ode.atol = 1e-13;
        let r = s
            .resolve(1.2, 0.8, e, &o)
            .ok_or_else(|| StudyError::Failed("reference solve failed".into()))?;
        let _ = writeln!(
            body,
            "**e = {e}** ({}; E_ref = {:.14}, α_ref = {:.12} rad)\n",
            s.topology.name(),
            r.eval.energy,
            r.alpha().unwrap_or(0.0)
        );
        body.push_str("| tolerance | E | abs(E − E_ref) | abs(α − α_ref) | residual |\n|---|---|---|---|---|\n");
        let mut pts = Vec::new();
        for &tol in &tols {
            let mut o = AxisymOptions::default();
            o.newton.ode.rtol = tol;
            o.newton.ode.atol = tol;
            o.newton.tol = (tol * 10.0).max(1e-11);
            let t = s
                .resolve(1.2, 0.8, e, &o)
                .ok_or_else(|| StudyError::Failed("solve failed".into()))?;
            let de = (t.eval.energy - r.eval.energy).abs();
            let da = (t.alpha().unwrap_or(0.0) - r.alpha().unwrap_or(0.0)).abs();
            let _ = writeln!(
                body,
                "| {tol:.0e} | {:.14} | {de:.2e} | {da:.2e} | {:.1e} |",
                t.eval.energy, t.residual
            );
            if de > 0.0 {
                pts.push((tol, de));
            }
        }
        body.push('\n');
        plot = plot.line_markers(&format!("e = {e}"), pts);
    }
    plot = plot.reference("slope 1", (1e-10, 1e-10), 1.0);
    Ok(Section {
        title: "Method (i) self-convergence".into(),
        body,
        images: vec![("tolerance.png".into(), plot.render(720, 480))],
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Study 4 (method i): envelope identities by Richardson-extrapolated central differences.
fn study_envelope(q: bool, data: &mut ReportData) -> Result<Section> {
    let t0 = Instant::now();
    let es: Vec<f64> = if q {
        vec![0.0]
    } else {
        vec![0.0, 1.0, -1.0, 10.0, -10.0]
    };
    let o = AxisymOptions::default();
    let mut body = String::from("∂E*/∂e = ½∫((z·n)² − 1) dA, ∂E*/∂a = −4πσ, ∂E*/∂v = −(4π/3)P at (a, v) = (1.2, 0.8), by central differences (steps h and h/2, Richardson) on the same contact topology at both sides; the table gives the relative residual of each identity.\n\n| e | topology (both sides) | dE/de vs J | dE/da vs −4πσ | dE/dv vs −(4π/3)P |\n|---|---|---|---|---|\n");
    for e in es {
        let s = confined(1.2, 0.8, e)?;
        let energy = |a: f64, v: f64, ee: f64| -> Result<(f64, String)> {
            let t = s
                .resolve(a, v, ee, &o)
                .ok_or_else(|| StudyError::Failed("resolve failed".into()))?;
            Ok((t.eval.energy, t.topology.name()))
        };
        let rich = |f: &dyn Fn(f64) -> Result<(f64, String)>, h: f64| -> Result<(f64, bool)> {
            let (p1, tp) = f(h)?;
            let (m1, tm) = f(-h)?;
            let (p2, _) = f(h / 2.0)?;
            let (m2, _) = f(-h / 2.0)?;
            let d1 = (p1 - m1) / (2.0 * h);
            let d2 = (p2 - m2) / h;
            Ok(((4.0 * d2 - d1) / 3.0, tp == tm))
        };
        let (de, s1) = rich(&|h| energy(1.2, 0.8, e + h), 1e-3)?;
        let (da, s2) = rich(&|h| energy(1.2 + h, 0.8, e), 1e-4)?;
        let (dv, s3) = rich(&|h| energy(1.2, 0.8 + h, e), 1e-4)?;
        let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(1.0);
        let same_topology = s1 && s2 && s3;
        let same = if same_topology {
            s.topology.name()
        } else {
            format!("{} (differs at one side)", s.topology.name())
        };
        let residuals = [
            rel(de, s.eval.flexo_integral),
            rel(da, -4.0 * PI * s.sigma),
            rel(dv, -4.0 * PI / 3.0 * s.pressure),
        ];
        let _ = writeln!(
            body,
            "| {e} | {same} | {:.1e} | {:.1e} | {:.1e} |",
            residuals[0], residuals[1], residuals[2]
        );
        data.envelope.push(EnvelopeRow {
            e,
            topology: s.topology.name(),
            same_topology,
            residuals,
        });
    }
    if !q {
        body.push_str(&fe_envelope_rows(&mut data.fe_envelope)?);
    }
    Ok(Section {
        title: "Envelope identities (methods i and ii)".into(),
        body,
        images: vec![],
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// The envelope identities for method (ii): E*(a, v, e) relaxed on a fixed mesh from the
/// revolved method-(i) start, the sides warm-started from the centre on the normal graph
/// over it (`fixed_normals`), central differences.
fn fe_envelope_rows(rows: &mut Vec<FeEnvelopeRow>) -> Result<String> {
    use flexovesicle::solve::{start, RelaxOptions, Relaxer};
    let h = 2.5e-4;
    let mut out = format!("\nMethod (ii) at (1.2, 0.8) in the container: the discrete solution on a fixed mesh (revolved start; both sides warm-started from the centre on the normal graph over it, a fixed step space, so that E* is a function of the parameters; central differences with h = {h}, whose O(h²) truncation is about 1e-6). J = ½∫((z·n)² − 1) dA is evaluated on the relaxed limit surface.\n\n| e | level | contact vertices (centre; same at all sides) | dE/de vs J | dE/da vs −4πσ | dE/dv vs −(4π/3)P |\n|---|---|---|---|---|---|\n");
    for e in [0.0, -1.0] {
        for level in [2usize, 3] {
            let p = Params::new(1.2, Some(0.8), e, Confinement::Confined)?;
            let ax = confined(1.2, 0.8, e)?;
            let (mesh, x0) = start::revolve(level, &ax.eval.samples)?;
            let mut rx = Relaxer::new(&mesh)?;
            let opts = RelaxOptions::default();
            let r0 = rx.relax(&x0, &p, &opts, None)?;
            if r0.status != Status::Converged {
                let _ = writeln!(
                    out,
                    "| {e} | {level} | not converged: {} | | | |",
                    r0.reason
                );
                rows.push(FeEnvelopeRow {
                    e,
                    level,
                    outcome: FeEnvelopeOutcome::NotConverged(r0.reason.to_string()),
                });
                continue;
            }
            let n0 = r0.contact.as_ref().map_or(0, |c| c.contact_vertices);
            let mut same = true;
            let graph = RelaxOptions {
                fixed_normals: true,
                ..opts.clone()
            };
            let mut solve = |a: f64, v: f64, ee: f64| -> Result<f64> {
                let pp = Params::new(a, Some(v), ee, Confinement::Confined)?;
                let r = rx.relax(&r0.positions, &pp, &graph, None)?;
                if r.status != Status::Converged {
                    return Err(StudyError::Failed(format!(
                        "FE envelope side: {}",
                        r.reason
                    )));
                }
                same &= r.contact.as_ref().map_or(0, |c| c.contact_vertices) == n0;
                Ok(r.energy)
            };
            let de = (solve(1.2, 0.8, e + h)? - solve(1.2, 0.8, e - h)?) / (2.0 * h);
            let da = (solve(1.2 + h, 0.8, e)? - solve(1.2 - h, 0.8, e)?) / (2.0 * h);
            let dv = (solve(1.2, 0.8 + h, e)? - solve(1.2, 0.8 - h, e)?) / (2.0 * h);
            let j = flexovesicle::terms::score_mesh(&mesh, &r0.positions, 1.0, p.field_dir)?.flexo;
            let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(1.0);
            let residuals = [
                rel(de, j),
                rel(da, -4.0 * PI * r0.sigma),
                rel(dv, -4.0 * PI / 3.0 * r0.pressure),
            ];
            let _ = writeln!(
                out,
                "| {e} | {level} | {n0}{} | {:.1e} | {:.1e} | {:.1e} |",
                if same { "" } else { " (differs at a side)" },
                residuals[0],
                residuals[1],
                residuals[2]
            );
            rows.push(FeEnvelopeRow {
                e,
                level,
                outcome: FeEnvelopeOutcome::Evaluated {
                    contact_vertices: n0,
                    same_contact: same,
                    residuals,
                },
            });
        }
    }
    Ok(out)
}

/// Study 5: free-vesicle branches against SBL 1991 Fig. 8.
fn study_free(q: bool, data: &mut ReportData) -> Result<Section> {
    let t0 = Instant::now();
    let o = AxisymOptions::default();
    let mut plot = Plot::new("free vesicles, e = 0: F/8π vs reduced volume")
        .x_label("reduced volume v")
        .y_label("F / 8π");
    let mut body = String::from("Branches of free vesicles at e = 0 (a = 1), continued in v from a solved state; points read off Seifert, Berndl & Lipowsky, Phys. Rev. A 44, 1182 (1991), Fig. 8 (about 1 %) for comparison.\n\n| branch | v | F/8π (this code) | SBL 1991 (read off) | difference |\n|---|---|---|---|---|\n");
    let sbl = [
        (Branch::Prolate, 0.851, 1.285),
        (Branch::Prolate, 0.749, 1.507),
        (Branch::Oblate, 0.861, 1.305),
        (Branch::Oblate, 0.765, 1.537),
    ];
    for (b, v, f) in sbl {
        let s = free_branch(v, 0.0, b)?;
        let got = s.eval.energy / (8.0 * PI);
        let pct = 100.0 * (got - f) / f;
        let _ = writeln!(body, "| {b:?} | {v} | {got:.5} | {f} | {pct:+.2} % |");
        data.sbl.push(SblRow {
            branch: b,
            volume: v,
            energy_over_8pi: got,
            reference: f,
            difference_percent: pct,
        });
    }
    let ranges: Vec<(Branch, f64, f64)> = if q {
        vec![(Branch::Prolate, 0.95, 0.75)]
    } else {
        vec![
            (Branch::Prolate, 0.98, 0.65),
            (Branch::Oblate, 0.95, 0.6),
            (Branch::Stomatocyte, 0.65, 0.5),
        ]
    };
    for (b, v0, v1) in ranges {
        let s = free_branch(v0, 0.0, b)?;
        if !s.status.is_valid() {
            let _ = writeln!(body, "\n{b:?} at v = {v0}: not found ({})", s.reason);
            continue;
        }
        let c = continuation::continue_to(&s, continuation::Param::Volume, v1, &o);
        let pts: Vec<(f64, f64)> = c
            .path
            .iter()
            .map(|p| (p.value, p.energy / (8.0 * PI)))
            .collect();
        let _ = writeln!(
            body,
            "\n{b:?}: {} points from v = {v0} to v = {:.4}{}",
            pts.len(),
            c.path.last().map(|p| p.value).unwrap_or(v0),
            if c.events.is_empty() {
                String::new()
            } else {
                format!(" ({})", continuation::join_events(&c.events))
            }
        );
        plot = plot.line(&format!("{b:?}"), pts);
    }
    plot = plot.markers(
        "SBL 1991 (read off)",
        sbl.iter().map(|&(_, v, f)| (v, f)).collect(),
    );
    Ok(Section {
        title: "Free vesicles (method i) against Seifert–Berndl–Lipowsky 1991".into(),
        body,
        images: vec![("free_branches.png".into(), plot.render(720, 480))],
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Study 6: the paper's single-cap model against the non-adhesive equilibrium over e.
fn study_cap(q: bool) -> Result<Section> {
    let t0 = Instant::now();
    let o = AxisymOptions::default();
    let emax = if q { 1.0 } else { 10.0 };
    let s0 = confined(1.2, 0.8, 0.0)?;
    let mut true_pts: Vec<(f64, f64)> = Vec::new();
    let mut angle_pts: Vec<(f64, f64)> = Vec::new();
    let mut events = Vec::new();
    let mut push_path = |c: &continuation::Continuation| {
        for p in &c.path {
            true_pts.push((p.value, p.energy));
            for cc in &p.contacts {
                angle_pts.push((p.value, deg(cc[0])));
                angle_pts.push((p.value, deg(cc[1])));
            }
        }
    };
    let cm = continuation::continue_to(&s0, continuation::Param::Field, -emax, &o);
    events.extend(cm.events.iter().map(|e| e.to_string()));
    push_path(&cm);
    let cp = continuation::continue_to(&s0, continuation::Param::Field, emax, &o);
    events.extend(cp.events.iter().map(|e| e.to_string()));
    push_path(&cp);
    if !cp.reached {
        // come back from the far end
        let s10 = confined(1.2, 0.8, emax)?;
        let stop = cp.path.last().map(|p| p.value).unwrap_or(0.0);
        let cb = continuation::continue_to(&s10, continuation::Param::Field, stop, &o);
        events.extend(
            cb.events
                .iter()
                .map(|e| format!("(from e = {emax} downward) {e}")),
        );
        push_path(&cb);
    }
    true_pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    // the single-cap family
    let cap = AxisymMethod {
        contact: ContactMode::Cap,
        ..Default::default()
    };
    let mut cap_pts: Vec<(f64, f64)> = Vec::new();
    let mut gap_pts: Vec<(f64, f64)> = Vec::new();
    let mut react_pts: Vec<(f64, f64)> = Vec::new();
    let mut body = String::from("The paper's model (one cap at the south pole, whatever the sign of the wall reaction) against the lowest-energy valid non-adhesive equilibrium at (a, v) = (1.2, 0.8), as e varies (continuation with topology switches; the cap family by pseudo-arclength).\n\n| e | true: topology | true: E | contacts | cap model: status | cap: E | cap: α | cap: min reaction per area |\n|---|---|---|---|---|---|---|---|\n");
    let es: Vec<f64> = if q {
        vec![-1.0, 0.0, 0.3, 1.0]
    } else {
        vec![-10.0, -5.0, -1.0, 0.0, 0.2, 0.3, 0.5, 1.0, 5.0, 10.0]
    };
    for e in es {
        let t = confined(1.2, 0.8, e)?;
        let c = axisym_with(1.2, 0.8, e, false, cap.clone())?;
        let cap_ok = c.status != Status::NoSolutionOnBranch;
        if cap_ok {
            cap_pts.push((e, c.eval.energy));
            gap_pts.push((e, c.eval.energy - t.eval.energy));
            if let Some(f) = c.eval.contact_pressure_min {
                react_pts.push((e, f));
            }
        }
        let _ = writeln!(
            body,
            "| {e} | {} | {:.10} | {} | {} | {} | {} | {} |",
            t.topology.name(),
            t.eval.energy,
            contacts_str(&t),
            status_str(&c),
            if cap_ok {
                format!("{:.10}", c.eval.energy)
            } else {
                "—".into()
            },
            if cap_ok {
                format!("{:.3}°", deg(c.alpha().unwrap_or(0.0)))
            } else {
                "—".into()
            },
            if cap_ok {
                format!("{:.4}", c.eval.contact_pressure_min.unwrap_or(f64::NAN))
            } else {
                "—".into()
            },
        );
    }
    let fold = axisym_with(1.2, 0.8, 0.5, false, cap)?;
    let _ = writeln!(
        body,
        "\nCap family at e = 0.5: {} — {}.\n",
        status_str(&fold),
        fold.reason
    );
    body.push_str("Topology events along the true-equilibrium path:\n\n");
    for e in &events {
        let _ = writeln!(body, "- {e}");
    }
    let pe = Plot::new("(1.2, 0.8): energy vs e")
        .x_label("e")
        .y_label("E / κ")
        .line("non-adhesive equilibrium", true_pts)
        .markers("single-cap model (paper)", cap_pts);
    let pg = Plot::new("single-cap model vs the true equilibrium")
        .x_label("e")
        .y_label("energy excess, wall reaction")
        .line_markers("E_cap - E_true", gap_pts)
        .line_markers("min reaction on the cap", react_pts);
    let pa = Plot::new("(1.2, 0.8): contact polar angles vs e")
        .x_label("e")
        .y_label("polar angle from the south pole (deg)")
        .markers("contact edges and rings", angle_pts);
    Ok(Section {
        title: "The paper's single-cap model against the non-adhesive equilibrium".into(),
        body,
        images: vec![
            ("energy_vs_field.png".into(), pe.render(720, 480)),
            ("cap_vs_true.png".into(), pg.render(720, 480)),
            ("contact_angles.png".into(), pa.render(720, 480)),
        ],
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Width of the polar-angle bins of the wall-force comparison (degrees; bins centred on
/// multiples of it).
const FORCE_BIN_DEG: f64 = 5.0;

/// Method (i)'s total inward radial wall force at polar angles in [lo, hi): the line forces
/// of rings and contact edges there (F · 2π sin t each) and the reaction per area
/// integrated over the parts of caps and bands there. The first is the concentrated part.
fn axisym_wall_force(s: &AxisymSolution, lo: f64, hi: f64) -> (f64, f64) {
    let lines = s
        .eval
        .line_forces
        .iter()
        .filter(|lf| lf[0] >= lo && lf[0] < hi)
        .map(|lf| lf[1] * 2.0 * PI * lf[0].sin())
        .fold(0.0, |a, b| a + b);
    let spread: f64 = s
        .eval
        .contacts
        .iter()
        .filter(|c| c[1] - c[0] > 1e-12)
        .map(|c| {
            let (a, b) = (c[0].max(lo), c[1].min(hi));
            if b > a {
                axisym::shoot::wall_reaction_force(s.sigma, s.pressure, s.params.field, a, b)
            } else {
                0.0
            }
        })
        .sum();
    (lines + spread, lines)
}

/// The FE side of the force balance (study 9): total wall force, pressures, penetration,
/// and the radial wall force per polar-angle bin against method (i)'s rings.
fn fe_force_tables(fc: &FeConfined, rows: &mut Vec<WallForceRow>) -> String {
    use flexovesicle::solve::contact::polar_angle;
    let mut out = String::from("\n**Method (ii)** (the confined FE relaxations of the method-(ii)/method-(i) comparison above). The wall pushes vertex limit point p_k with the force −λ_k p_k (λ_k ≥ 0); the solver steps along rigid translations while the vesicle touches the wall, so at its stationary point Σ F = −Σ λ_k p_k equals the net pressure force P ∂V_h/∂t of the discrete volume (nonzero only because the volume quadrature is not exactly translation invariant): abs(Σ F)/Σ λ_k ≈ 0 to that quadrature error, and the remainder abs(Σ F − P ∂V_h/∂t)/Σ λ_k to the solver's residual. Pressure λ_k/m_k (m_k: lumped vertex area): the smallest over all vertices must be ≥ 0 (0 off contact; negative would be adhesion); smallest and largest over the contact vertices. Penetration: max |p_k| − 1 over the vertex limit points (the constraint, ≤ 0 to solver tolerance) and the bulge, max |x| − 1 over the quadrature points of the limit surface (between the constrained points: discretisation error).\n\n| e | level | contact vertices | Σ λ_k | abs(Σ F) / Σ λ_k | abs(Σ F − P ∂V_h/∂t) / Σ λ_k | min pressure (all vertices) | pressure on contact: min | max | max abs(p_k) − 1 | bulge | status |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for c in &fc.cases {
        let r = &c.relaxed;
        let lim = flexovesicle::surface::limit_positions(&c.mesh, &r.positions);
        let pen = lim
            .iter()
            .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() - 1.0)
            .fold(f64::NEG_INFINITY, f64::max);
        let Some(k) = &r.contact else {
            let _ = writeln!(
                out,
                "| {} | {} | no contact report | | | | | | | {pen:.2e} | | {:?} |",
                c.e, c.level, r.status
            );
            rows.push(WallForceRow {
                e: c.e,
                level: c.level,
                penetration: pen,
                status: r.status,
                contact: None,
            });
            continue;
        };
        let tf = k.total_force;
        let tfn = (tf[0] * tf[0] + tf[1] * tf[1] + tf[2] * tf[2]).sqrt();
        let pmin_all = k.pressures.iter().cloned().fold(f64::INFINITY, f64::min);
        let on: Vec<f64> = (0..k.forces.len())
            .filter(|&i| k.forces[i] > 0.0)
            .map(|i| k.pressures[i])
            .collect();
        let contact_pressure = (!on.is_empty()).then(|| {
            (
                on.iter().cloned().fold(f64::INFINITY, f64::min),
                on.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            )
        });
        let (pmin, pmax) = contact_pressure.map_or(("—".to_string(), "—".to_string()), |p| {
            (format!("{:.4}", p.0), format!("{:.4}", p.1))
        });
        let vf = k.volume_force;
        let rest =
            ((tf[0] - vf[0]).powi(2) + (tf[1] - vf[1]).powi(2) + (tf[2] - vf[2]).powi(2)).sqrt();
        let (total_force, unexplained_force) = if k.force_sum > 0.0 {
            (Some(tfn / k.force_sum), Some(rest / k.force_sum))
        } else {
            (None, None)
        };
        let (rel, rel_rest) = match (total_force, unexplained_force) {
            (Some(t), Some(u)) => (format!("{t:.2e}"), format!("{u:.2e}")),
            _ => (format!("— (abs(Σ F) = {tfn:.1e})"), "—".to_string()),
        };
        rows.push(WallForceRow {
            e: c.e,
            level: c.level,
            penetration: pen,
            status: r.status,
            contact: Some(WallContact {
                contact_vertices: k.contact_vertices,
                force_sum: k.force_sum,
                total_force,
                unexplained_force,
                min_pressure: pmin_all,
                contact_pressure,
                bulge: k.bulge,
            }),
        });
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.6} | {rel} | {rel_rest} | {pmin_all:.3e} | {pmin} | {pmax} | {pen:.2e} | {:.2e} | {:?} |",
            c.e, c.level, k.contact_vertices, k.force_sum, k.bulge, r.status
        );
    }
    out.push_str("\nTotal radial wall force. Method (i): the line force F of each ring and contact edge × 2π sin θ (its polar angle θ; ρ = sin θ on the unit wall), plus the reaction per area f(t) = −(2σ + P − 2e cos²t) integrated over caps and bands (∫ f 2π sin t dt). Method (ii): Σ λ_k |p_k| over the contact vertices (the inward radial component of the vertex forces −λ_k p_k). Both point radially inwards, so their magnitudes compare directly.\n\nThe concentrated part: method (i)'s line forces alone (rings and the edges of caps and bands); method (ii)'s force beyond the smooth reaction, Σ λ_k |p_k| − Σ_S ∫_S f dA over its contact segments S with its own σ and P (the force concentrated at the segments' edges: for a ring, a narrow band, nearly all of it). The last column locates the FE wall force: its λ-weighted mean polar angle Σ λ_k θ_k / Σ λ_k (θ_k: polar angle of p_k), to compare with the ring angle.\n\n| e | level | method (i) line forces (θ, F) | method (i): total | method (ii): Σ λ_k abs(p_k) | relative difference | method (i): at lines | method (ii): beyond ∫ f dA | relative difference | method (ii): mean polar angle |\n|---|---|---|---|---|---|---|---|---|---|\n");
    let radial = |k: &flexovesicle::solve::ContactReport,
                  lo: f64,
                  hi: f64,
                  lim: &[[f64; 3]],
                  axis: [f64; 3]|
     -> f64 {
        (0..k.forces.len())
            .filter(|&i| k.forces[i] > 0.0)
            .filter(|&i| {
                let t = polar_angle(lim[i], axis);
                t >= lo && t < hi
            })
            .map(|i| k.forces[i] * k.radii[i])
            .fold(0.0, |a, b| a + b)
    };
    let axis = [0.0, 0.0, 1.0];
    for c in &fc.cases {
        let ax = fc.reference(c.e);
        let Some(k) = &c.relaxed.contact else {
            continue;
        };
        let lim = flexovesicle::surface::limit_positions(&c.mesh, &c.relaxed.positions);
        let rings: Vec<String> = ax
            .eval
            .line_forces
            .iter()
            .map(|lf| format!("({:.3}°, {:.6})", deg(lf[0]), lf[1]))
            .collect();
        let (fi, fi_lines) = axisym_wall_force(ax, 0.0, PI + 1e-9);
        let fe = radial(k, 0.0, PI + 1e-9, &lim, axis);
        let smooth: f64 = k
            .segments
            .iter()
            .map(|sg| {
                axisym::shoot::wall_reaction_force(
                    c.relaxed.sigma,
                    c.relaxed.pressure,
                    c.e,
                    sg[0],
                    sg[1],
                )
            })
            .sum();
        let fe_edges = fe - smooth;
        let wsum: f64 = k.forces.iter().filter(|&&f| f > 0.0).sum();
        let mean = if wsum > 0.0 {
            let m = (0..k.forces.len())
                .filter(|&i| k.forces[i] > 0.0)
                .map(|i| k.forces[i] * polar_angle(lim[i], axis))
                .sum::<f64>()
                / wsum;
            format!("{:.3}°", deg(m))
        } else {
            "—".to_string()
        };
        let rel = |a: f64, b: f64| {
            if b.abs() > 0.0 {
                format!("{:+.2e}", (a - b) / b)
            } else {
                "—".to_string()
            }
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {fi:.6} | {fe:.6} | {} | {fi_lines:.6} | {fe_edges:.6} | {} | {mean} |",
            c.e,
            c.level,
            if rings.is_empty() {
                "none".to_string()
            } else {
                rings.join(", ")
            },
            rel(fe, fi),
            rel(fe_edges, fi_lines),
        );
    }
    let _ = write!(out, "\nThe same per polar-angle bin of width {FORCE_BIN_DEG}° (centred on multiples of {FORCE_BIN_DEG}°), at the finest level of each e; only bins where either method has a wall force are listed.\n\n| e | level | bin (polar angle) | method (i) | method (ii) | FE contact vertices in the bin |\n|---|---|---|---|---|---|\n");
    for c in fc.finest() {
        let ax = fc.reference(c.e);
        let Some(k) = &c.relaxed.contact else {
            continue;
        };
        let lim = flexovesicle::surface::limit_positions(&c.mesh, &c.relaxed.positions);
        let nb = (180.0 / FORCE_BIN_DEG).round() as i32;
        let mut any = false;
        for b in 0..=nb {
            let lo = ((b as f64 - 0.5) * FORCE_BIN_DEG).max(0.0).to_radians();
            let hi = ((b as f64 + 0.5) * FORCE_BIN_DEG).min(180.0).to_radians()
                + if b == nb { 1e-9 } else { 0.0 };
            let fi = axisym_wall_force(ax, lo, hi).0;
            let fe = radial(k, lo, hi, &lim, axis);
            let n = (0..k.forces.len())
                .filter(|&i| k.forces[i] > 0.0)
                .filter(|&i| {
                    let t = polar_angle(lim[i], axis);
                    t >= lo && t < hi
                })
                .count();
            if fe == 0.0 && fi == 0.0 {
                continue;
            }
            any = true;
            let _ = writeln!(
                out,
                "| {} | {} | [{:.1}°, {:.1}°) | {fi:.6} | {fe:.6} | {n} |",
                c.e,
                c.level,
                deg(lo),
                deg(hi).min(180.0),
            );
        }
        if !any {
            let _ = writeln!(out, "| {} | {} | no wall force | 0 | 0 | 0 |", c.e, c.level);
        }
    }
    out
}

/// Study 7 and 9: the paper's Fig. 1 profiles and the force balance of each case.
fn study_fig1(q: bool, fc: &FeConfined, data: &mut ReportData) -> Result<(Section, Section)> {
    let t0 = Instant::now();
    let es: Vec<f64> = if q {
        vec![0.0, 1.0, -1.0]
    } else {
        vec![0.0, 1.0, -1.0, 10.0, -10.0]
    };
    let mut images = Vec::new();
    let mut pics: Vec<String> = Vec::new();
    let mut overlay = Vec::new();
    let mut body = String::from("Method (i) profiles at (a, v) = (1.2, 0.8), coloured by the energy density u (as in the paper's Fig. 1b); dots mark detachment points. Where the paper saw an additional detachment at e = ±10 in its FE shapes, method (i) finds (see the table) the contact set of the valid non-adhesive equilibrium.\n\n| e | topology | contacts | E |\n|---|---|---|---|\n");
    let mut forces = String::from("**Method (i)**: total wall force (norm; ≈ 0 for an equilibrium of a translation-invariant energy) and the smallest reactions (≥ 0: the wall only pushes) of every case of the Fig. 1 study.\n\n| e | topology | total wall force | min reaction per area | min line force | status |\n|---|---|---|---|---|---|\n");
    for e in es {
        let s = confined(1.2, 0.8, e)?;
        let _ = writeln!(
            body,
            "| {e} | {} | {} | {:.10} |",
            s.topology.name(),
            contacts_str(&s),
            s.eval.energy
        );
        let _ = writeln!(
            forces,
            "| {e} | {} | {:.2e} | {} | {} | {} |",
            s.topology.name(),
            s.eval.wall_force_total,
            s.eval
                .contact_pressure_min
                .map_or("—".into(), |x| format!("{x:.6}")),
            s.eval
                .line_force_min
                .map_or("—".into(), |x| format!("{x:.6}")),
            status_str(&s)
        );
        let name = format!("profile_e{}.png", e)
            .replace('-', "m")
            .replace('.', "_")
            .replace("_png", ".png");
        images.push((
            name.clone(),
            render_profile(&ProfileOptions {
                samples: profile_points(&s),
                detachments: detachment_points(&s),
                title: format!(
                    "a=1.2 v=0.8 e={e} E={:.6} {}",
                    s.eval.energy,
                    s.topology.name()
                ),
                ..Default::default()
            }),
        ));
        pics.push(format!("![e = {e}]({name})"));
        overlay.push(OverlayProfile {
            label: format!("e = {e}"),
            samples: profile_points(&s),
            detachments: detachment_points(&s),
        });
    }
    body.push('\n');
    body.push_str(&pics.join(" "));
    body.push('\n');
    // the same shapes by method (ii): limit surfaces of the confined FE relaxations
    let mut fe_pics: Vec<String> = Vec::new();
    let mut fe_levels: Vec<usize> = Vec::new();
    for c in fc.finest() {
        let r = &c.relaxed;
        let lim = flexovesicle::surface::limit_positions(&c.mesh, &r.positions);
        let (_, u) =
            flexovesicle::io::vtu::vertex_fields(&c.mesh, &r.positions, c.e, [0.0, 0.0, 1.0])?;
        let mut mo = flexovesicle::render::mesh::MeshOptions::new(&lim, c.mesh.faces());
        mo.values = Some(&u);
        mo.value_label = "u".into();
        mo.container = true;
        mo.title = format!(
            "method (ii): a=1.2 v=0.8 e={} E={:.6} ({} vertices)",
            c.e,
            r.energy,
            lim.len()
        );
        let clip = flexovesicle::render::mesh::ClipPlane::facing(mo.view_from);
        let name = format!("fe_shape_e{}.png", c.e)
            .replace('-', "m")
            .replace('.', "_")
            .replace("_png", ".png");
        images.push((
            name.clone(),
            flexovesicle::render::mesh::render_mesh_panels(&mo, clip),
        ));
        fe_pics.push(format!("![method (ii), e = {}]({name})", c.e));
        fe_levels.push(c.level);
    }
    if !fe_pics.is_empty() {
        let _ = write!(
            body,
            "\nThe same vesicle relaxed by method (ii) in the container (level {}; the confined FE study above), limit surface coloured by u, the container dashed; each picture shows the whole shape and the near half cut away:\n\n{}\n",
            fe_levels
                .iter()
                .map(|l| l.to_string())
                .collect::<Vec<_>>()
                .join("/"),
            fe_pics.join(" ")
        );
    }
    images.push((
        "profiles_overlay.png".into(),
        render_profiles_overlay(
            &overlay,
            &OverlayOptions {
                title: "(a, v) = (1.2, 0.8): method (i) profiles".into(),
                ..Default::default()
            },
        ),
    ));
    forces.push_str(&fe_force_tables(fc, &mut data.fe_wall_forces));
    let secs = t0.elapsed().as_secs_f64();
    Ok((
        Section {
            title: "The paper's Fig. 1: profiles at (1.2, 0.8)".into(),
            body,
            images,
            seconds: secs,
        },
        Section {
            title: "Force balance and reactions".into(),
            body: forces,
            images: vec![],
            seconds: 0.0,
        },
    ))
}

/// The confined near-sphere (docs/near-sphere.md §6): method (i)'s cold solves at a = 1,
/// v = 1 − δ against the one-dimple theory with the observed order (stored in `data`), and in
/// the full report method (ii) at δ = 1e-3, levels 3 and 4. Returns the text and the points
/// (δ, |E* − theory|) of the plot.
fn study_confined_near_sphere(q: bool, data: &mut ReportData) -> Result<(String, Vec<(f64, f64)>)> {
    use flexovesicle::axisym::sphere;
    let mut body = String::new();
    // the confined near-sphere: one dimple (docs/near-sphere.md §6)
    body.push_str(
        "Confined near-sphere (a = 1, v = 1 − δ, e = 0, docs/near-sphere.md §6): the membrane \
         lies on the wall but for one dimple about the axis, a clamped plate to leading order: \
         E* = 8π + (4√2π/9) j² √δ, σ = −j²/(2√(2δ)), P = j²/(3√(2δ)), dimple radius (8δ)^(1/4) \
         (j = 5.1356223 the first zero of J₂), against method (i)'s cold solve.\n\n\
         | δ | E* (method i) | E* − theory | σ | σ (theory) | P | P (theory) | free cap | (8δ)^(1/4) | topology |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut pts_c = Vec::new();
    let cdeltas: &[f64] = if q {
        &[1e-3, 1e-4]
    } else {
        &[1e-2, 1e-3, 1e-4, 1e-5]
    };
    for &d in cdeltas {
        let p = Params::new(1.0, Some(1.0 - d), 0.0, Confinement::Confined)?;
        let s = match flexovesicle::axisym::solve(&p, &Default::default())? {
            Ok(s) if s.status.is_valid() => s,
            Ok(s) => {
                return Err(StudyError::Failed(format!(
                    "confined near-sphere δ = {d}: {:?} {}",
                    s.status, s.reason
                )))
            }
            Err(nf) => {
                return Err(StudyError::Failed(format!(
                    "confined near-sphere δ = {d}: {nf}"
                )))
            }
        };
        let th = sphere::confined_dimple(d);
        let free = match s.eval.contacts.as_slice() {
            [c] if c[0] < 1e-9 => PI - c[1],
            [c] => c[0],
            _ => f64::NAN,
        };
        let err = s.eval.energy - th.energy;
        let _ = writeln!(
            body,
            "| {d:.0e} | {:.10} | {err:.3e} | {:.3} | {:.3} | {:.3} | {:.3} | {free:.5} | {:.5} | {} |",
            s.eval.energy,
            s.sigma,
            th.sigma,
            s.pressure,
            th.pressure,
            th.radius,
            s.topology.name()
        );
        pts_c.push((d, err.abs()));
    }
    let oc = loglog_slope(&pts_c);
    let _ = writeln!(
        body,
        "\nObserved order of theory − method (i) for the confined energy: {} (expected 1: the \
         first neglected term is O(δ)); σ and P differ by O(1) while they grow like δ^(−1/2).\n",
        oc.map_or("—".into(), |x| format!("{x:.2}"))
    );
    data.confined_near_sphere_order = oc;
    if !q {
        // method (ii) at v = 0.999 through the pipeline (the compressed start of
        // `pipeline::fem::compressed_start_penalty`), levels 3 and 4
        let ax = flexovesicle::axisym::solve(
            &Params::new(1.0, Some(0.999), 0.0, Confinement::Confined)?,
            &Default::default(),
        )?
        .map_err(|nf| StudyError::Failed(format!("confined near-sphere δ = 1e-3: {nf}")))?;
        body.push_str(
            "Method (ii) at δ = 1e-3 (`relax --area 1 --volume 0.999 --level L`), started at \
             method (i)'s σ and P with the penalty 400σ² (the compressed start, README):\n\n\
             | level | vertices | status | Newton steps | E* | E* − method (i) (relative) | σ | P | \
             contact vertices | stability index | seconds |\n\
             |---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for level in [3, 4] {
            let t = Instant::now();
            let sol = pipeline::solve(&Problem::fem(1.0, Some(0.999), 0.0, level))?;
            let Some(st) = sol.state.as_ref() else {
                return Err(StudyError::Failed(format!(
                    "method (ii) confined near-sphere level {level}: no state ({:?})",
                    sol.status
                )));
            };
            let j = pipeline::report::json(&sol);
            let _ = writeln!(
                body,
                "| {level} | {} | {:?} | {} | {:.10} | {:.2e} | {:.3} | {:.3} | {} | {} | {:.0} |",
                10 * 4usize.pow(level as u32) + 2,
                sol.status,
                j["iterations"],
                st.energy.total,
                (st.energy.total - ax.eval.energy) / ax.eval.energy,
                st.sigma,
                st.pressure,
                j["contact_vertices"],
                j["stability_index"]
                    .as_u64()
                    .map_or("— (not analysed)".into(), |k| k.to_string()),
                t.elapsed().as_secs_f64()
            );
        }
        let _ = writeln!(
            body,
            "\nMethod (i) at δ = 1e-3: E* = {:.10}, σ = {:.3}, P = {:.3}.\n",
            ax.eval.energy, ax.sigma, ax.pressure
        );
    }
    Ok((body, pts_c))
}

/// The near-sphere (e-perturbation) limit, docs/near-sphere.md: free vesicles at a = 1,
/// v = 1 − δ, the prolate and oblate branches by method (i) against second-order shape
/// theory as δ → 0 (energy, and the field splitting of ∂E*/∂e by Hellmann–Feynman and by a
/// finite ±e₀ difference), with the observed orders of theory − numerics; method (ii) at
/// level 3 for two δ in the full report.
pub fn study_near_sphere(q: bool, data: &mut ReportData) -> Result<Section> {
    use flexovesicle::axisym::sphere;
    let t0 = Instant::now();
    let deltas: Vec<f64> = if q {
        vec![1e-2, 1e-3]
    } else {
        vec![1e-2, 3e-3, 1e-3, 3e-4, 1e-4]
    };
    let mut body = String::from(
        "Free vesicles near the sphere (a = 1, v = 1 − δ): the prolate (ε > 0) and oblate (ε < 0) \
         branches of method (i) against the second-order shape theory of docs/near-sphere.md, \
         E*/8π = 1 − e/6 + 2δ − s(8/35)(5δ/3)^{3/2} − s(2/15) e (5δ/3)^{1/2} + (10/189) e δ \
         (s = ±1), and the field splitting ∂E*/∂e|prolate − ∂E*/∂e|oblate = −(32π/15)(5δ/3)^{1/2}: \
         at first order in e the field separates the branches by an amount ∝ e√δ, favouring \
         prolate for e > 0 and oblate for e < 0. ∂E*/∂e is method (i)'s Hellmann–Feynman \
         integral ½∫((f·n)² − 1) dA; the finite split is {[E_p − E_o](e₀) − [E_p − E_o](−e₀)}/(2e₀).\n\n\
         | δ | E_p − theory | E_o − theory | split (method i) | split (theory) | difference | finite split (e₀) |\n\
         |---|---|---|---|---|---|---|\n",
    );
    let mut pts_e = Vec::new();
    let mut pts_s = Vec::new();
    for &d in &deltas {
        let v = 1.0 - d;
        let e0 = 0.01 * d.sqrt();
        let mut err = [0.0; 2];
        let mut j = [0.0; 2];
        let mut fin = [0.0; 2];
        for (k, (b, sg)) in [(Branch::Prolate, 1.0), (Branch::Oblate, -1.0)]
            .into_iter()
            .enumerate()
        {
            let s = free_branch(v, 0.0, b)?;
            err[k] = s.eval.energy - sphere::energy(1.0, d, 0.0, sg);
            j[k] = s.eval.flexo_integral;
            let ep = free_branch(v, e0, b)?.eval.energy;
            let em = free_branch(v, -e0, b)?.eval.energy;
            fin[k] = (ep - em) / (2.0 * e0);
        }
        let split = j[0] - j[1];
        let theory = -32.0 * PI / 15.0 * (5.0 * d / 3.0).sqrt();
        let split_finite = fin[0] - fin[1];
        let _ = writeln!(
            body,
            "| {d:.0e} | {:.3e} | {:.3e} | {split:.8} | {theory:.8} | {:.3e} | {split_finite:.8} ({e0:.1e}) |",
            err[0],
            err[1],
            split - theory
        );
        pts_e.push((d, err[0].abs().max(err[1].abs())));
        pts_s.push((d, (split - theory).abs()));
        data.near_sphere.push(NearSphereRow {
            delta: d,
            energy_error: err,
            split,
            split_theory: theory,
            split_finite,
            field: e0,
        });
    }
    let oe = loglog_slope(&pts_e);
    let os = loglog_slope(&pts_s);
    data.near_sphere_orders = oe.zip(os);
    let _ = writeln!(
        body,
        "\nObserved order of theory − method (i) as δ → 0 (log–log slope over the table): energy {}, \
         field splitting {} (the first neglected terms are O(δ²) and O(δ^(3/2)): expected 2 and 1.5).\n",
        oe.map_or("—".into(), |x| format!("{x:.2}")),
        os.map_or("—".into(), |x| format!("{x:.2}"))
    );
    let (confined_text, pts_c) = study_confined_near_sphere(q, data)?;
    body.push_str(&confined_text);
    if !q {
        use flexovesicle::solve::{self, RelaxOptions};
        body.push_str(
            "Method (ii) at level 3 (642 vertices) from the revolved method-(i) shapes at a small \
             field e₀: ∂E*/∂e = J = flexo / e₀ of each branch against method (i)'s J at e₀ and \
             theory (8) (accurate to O(δ^(3/2))); the shape relaxed is labelled by its extents \
             (prolate: axial > equatorial). Each branch at the sign of e₀ that favours it: at \
             e = 0 the oblate near-sphere is a saddle among the non-axisymmetric l = 2 shapes \
             (the cubic term of the bending energy), and at e > 0 the FE minimiser, free to \
             leave axisymmetry, slides from it to the prolate (measured: J(FE) = J(prolate)). \
             At e < 0 the axisymmetric oblate is stable against the triaxial l = 2 deformation \
             only for |e| > 9(64/35)(15/16)(5δ/3) ≈ 25.7 δ (docs/near-sphere.md §3: on the \
             shapes E(γ) = −(16π/15)|e| x cos γ + (64π/35) x³ cos 3γ, x = (5δ/3)^(1/2)): at \
             δ = 1e-2 (threshold 0.26) the FE finds the lower triaxial state, at δ = 3e-3 \
             (threshold 0.077) the axisymmetric oblate. Labels: triaxial when the two \
             equatorial extents differ by more than 1e-3.\n\n\
             | δ | branch | e₀ | J (FE) | J (method i) | J (theory) | FE − method (i) | FE shape | status |\n\
             |---|---|---|---|---|---|---|---|---|\n",
        );
        for d in [1e-2, 3e-3] {
            let v = 1.0 - d;
            for (b, sg) in [(Branch::Prolate, 1.0), (Branch::Oblate, -1.0)] {
                // the field that favours the branch (e > 0 prolate, e < 0 oblate)
                let e0 = 0.2 * sg;
                let ax = free_branch(v, e0, b)?;
                let p = Params::new(1.0, Some(v), e0, Confinement::Free)?;
                let (mesh, x0) = solve::start::revolve(3, &ax.eval.samples)?;
                let r = solve::relax(&mesh, &x0, &p, &RelaxOptions::default(), None)?;
                let ext = |k: usize| {
                    let (lo, hi) = r
                        .positions
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |m, q| {
                            (m.0.min(q[k]), m.1.max(q[k]))
                        });
                    hi - lo
                };
                let (lx, ly, lz) = (ext(0), ext(1), ext(2));
                let shape = if (lx - ly).abs() > 1e-3 * lx.max(ly) {
                    "triaxial"
                } else if lz > lx {
                    "prolate"
                } else {
                    "oblate"
                };
                let j_fe = r.flexo / e0;
                let j_th = sphere::flexo_derivative(1.0, d, sg);
                let _ = writeln!(
                    body,
                    "| {d:.0e} | {b:?} | {e0} | {j_fe:.6} | {:.6} | {j_th:.6} | {:.2e} | {shape} | {:?} |",
                    ax.eval.flexo_integral,
                    j_fe - ax.eval.flexo_integral,
                    r.status
                );
            }
        }
    }
    let plot = Plot::new("near-sphere limit: theory - method (i)")
        .x_label("delta = 1 - v")
        .y_label("|theory - numerics|")
        .log_log()
        .line_markers("energy (max of branches)", pts_e)
        .line_markers("field splitting of dE/de", pts_s)
        .line_markers("confined energy (one dimple)", pts_c);
    Ok(Section {
        title: "The near-sphere (e-perturbation) limit".into(),
        body,
        images: vec![("near_sphere.png".into(), plot.render(720, 480))],
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Runs the studies (the quick subset if `q`), telling `progress` which one begins, and
/// returns their sections and checked numbers (no I/O).
pub fn studies(q: bool, mut progress: impl FnMut(&str)) -> Result<Report> {
    let mut out = Vec::new();
    let mut data = ReportData::default();
    progress("method (ii): FE sphere convergence");
    out.push(study_fe_sphere(q)?);
    progress("method (ii) against method (i): free vesicles");
    out.push(study_fe_free(q)?);
    progress("method (ii) against method (i): confined (1.2, 0.8)");
    let fc = fe_confined_runs(q)?;
    out.push(study_fe_confined(&fc, &mut data)?);
    progress("method (i): integrator self-convergence");
    out.push(study_tolerance(q)?);
    progress("method (i): envelope identities");
    out.push(study_envelope(q, &mut data)?);
    progress("method (i): free-vesicle branches");
    out.push(study_free(q, &mut data)?);
    progress("method (i): the near-sphere (e-perturbation) limit");
    out.push(study_near_sphere(q, &mut data)?);
    progress("method (i): single-cap model vs the non-adhesive equilibrium");
    out.push(study_cap(q)?);
    if !q {
        progress("method (i): coverage of the (a, v) plane");
        out.push(study_coverage(q)?);
    }
    progress("method (i): Fig. 1 profiles and force balance");
    let (f1, f9) = study_fig1(q, &fc, &mut data)?;
    out.push(f1);
    out.push(f9);
    progress("method (ii): mesh scaling and convergence to level 7");
    out.push(super::scaling::study_mesh_scaling(q, &mut progress)?);
    Ok(Report {
        sections: out,
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form of ∫ f dA against Simpson's rule, and method (i)'s binned wall force
    /// (line forces plus the reaction on caps and bands, clipped to each bin) adding up to
    /// its total, at (1.2, 0.8, e = 10): a south cap and a ring.
    #[test]
    fn binned_wall_force_adds_up() {
        let (sigma, p, e, a, b) = (2.86, -1.83, 10.0, 0.1, 0.5);
        let f = |t: f64| axisym::shoot::wall_reaction(t, sigma, p, e) * 2.0 * PI * t.sin();
        let n = 2000;
        let h = (b - a) / n as f64;
        let simpson: f64 = (0..=n)
            .map(|i| {
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * f(a + i as f64 * h)
            })
            .sum::<f64>()
            * h
            / 3.0;
        assert!((axisym::shoot::wall_reaction_force(sigma, p, e, a, b) - simpson).abs() < 1e-12);
        let s = confined(1.2, 0.8, 10.0).unwrap();
        assert_eq!(s.topology.name(), "south-cap+ring");
        let (total, lines) = axisym_wall_force(&s, 0.0, PI + 1e-9);
        let bins: f64 = (0..36)
            .map(|i| {
                let lo = (i as f64 * 5.0).to_radians();
                let hi = ((i + 1) as f64 * 5.0).to_radians() + if i == 35 { 1e-9 } else { 0.0 };
                axisym_wall_force(&s, lo, hi).0
            })
            .sum();
        assert!((bins - total).abs() < 1e-12 * total, "{bins} vs {total}");
        // the cap carries a reaction per area (> 0), so the total exceeds the line forces
        assert!(total > lines && lines > 0.0, "total {total}, lines {lines}");
    }
}
