//! Method (ii) behind the entry point: the start shape, the continuation in e where the
//! mesh does not resolve the start, the relaxation (with checkpoints and resume), and the
//! stability step (the lowest eigenvalues of the constrained Hessian of a valid state).

use super::problem::{FemMethod, FemSolver, Start};
#[cfg(feature = "damped")]
use super::solution::DampedDetail;
use super::solution::{
    Detail, EnergyParts, FemDetail, MethodKind, Reason, Solution, Summary, WallSummary,
};
use super::Observer;
use crate::error::{Error, Result};
use crate::io::write_atomic;
use crate::model::{Confinement, Params, Status};
use crate::solve::{self, Progress, RelaxOptions, RelaxState, Relaxed};
use crate::surface::Mesh;
use crate::timing::timed;
use crate::vec3::norm;
use std::path::Path;

/// The start shape: the mesh, its control points, and the fields to relax at first.
struct StartShape {
    mesh: Mesh,
    x: Vec<[f64; 3]>,
    /// The field e₀ of the start when the target is reached by continuation in e from there
    /// ([`solve::Relaxer::relax_in_field`]).
    from_field: Option<f64>,
    /// The start is a sphere (the L-BFGS warm-up's default is on).
    sphere: bool,
    /// The growth path to relax through before the target (`--init grow`; the target last).
    path: Vec<Params>,
    /// σ and P of the confined method-(i) state the start was revolved from, when they are
    /// large enough to need [`compressed_start_penalty`] (with a path: before its first
    /// state).
    warm: Option<[f64; 2]>,
    /// What the growth path starts from: "spheroid" or "axisym" (`--init continue`).
    path_start: Option<String>,
}

/// Factor C of [`compressed_start_penalty`].
pub const COMPRESSED_START_PENALTY: f64 = 400.0;

/// The initial penalty ρ₀ = C σ² of the augmented Lagrangian for a confined start revolved
/// from a method-(i) state of tension σ (C = [`COMPRESSED_START_PENALTY`]), used with the
/// start's σ and P as the first multipliers when it exceeds the configured penalty (default
/// 1e4; |σ| ≲ 5 at (1.2, 0.8) for |e| ≤ 10, so those runs are unchanged).
///
/// Why: under a strong compressive tension (the confined near-sphere at a = 1: σ ≈ −77 at
/// v = 0.99, −278 at v = 0.999, docs/near-sphere.md §6) the multipliers from 0 first press
/// the dimple out onto the wall, where the contact set then cycles and the inner Newton
/// loop never converges to its multiplier update (300 steps, area 4.6e-4 short); started at
/// method (i)'s multipliers with ρ = 1e4, Φ is not convex along the dimple's deepening and
/// the area error grew to 8 %. Measured at level 3: ρ₀ = 1e6 converges at v = 0.99, 1e5
/// does not; at v = 0.999 1e7 does and 1e6 stalls: the threshold grows about as σ², and
/// C = 400 is twice the larger measured ratio ρ/σ².
pub fn compressed_start_penalty(sigma: f64) -> f64 {
    COMPRESSED_START_PENALTY * sigma * sigma
}

/// The start of `m` at `params`; `Err(reason)` inside `Ok` when method (i) has no valid
/// shape to revolve (an outcome, not bad input).
fn start_shape(
    params: &Params,
    m: &FemMethod,
    resuming: bool,
    observer: &mut dyn Observer,
    given: Option<&crate::axisym::AxisymSolution>,
) -> Result<std::result::Result<StartShape, String>> {
    let free = params.confinement == Confinement::Free;
    let start = m.start.clone().unwrap_or(if params.volume.is_some() {
        Start::Axisym
    } else {
        Start::Sphere
    });
    let sphere = start == Start::Sphere;
    let plain = |(mesh, x): (Mesh, Vec<[f64; 3]>)| {
        Ok(Ok(StartShape {
            mesh,
            x,
            from_field: None,
            sphere,
            path: Vec::new(),
            warm: None,
            path_start: None,
        }))
    };
    if resuming {
        // The mesh of the level; the positions come from the checkpoint.
        return plain(crate::surface::refined_sphere(m.level)?);
    }
    match start {
        Start::Sphere if free => plain(solve::start::sphere(m.level, params.area)?),
        // In the container: the sphere of the target area (radius √a, reduced area a) when
        // it fits (a ≤ 1); the augmented Lagrangian then brings the volume to its target.
        // For a > 1 no sphere of that area fits: an outcome, not bad input.
        Start::Sphere => match solve::start::confined_sphere(m.level, params.area)? {
            Ok(start) => plain(start),
            Err(why) => Ok(Err(why)),
        },
        Start::Axisym => {
            let v = params
                .volume
                .ok_or_else(|| Error::Infeasible("--init axisym needs --volume".into()))?;
            observer.stage(&format!(
                "starting shape: method (i) {} vesicle at a = {}, v = {v}, e = {}",
                if free { "free" } else { "confined" },
                params.area,
                params.field
            ));
            // method (i) at the same (a, v, e), field along +z: the profile's axis; with
            // self-contact at method (ii)'s gap
            let pz = Params::new(params.area, Some(v), params.field, params.confinement)?;
            let gap = m.newton.self_contact_gap;
            let aopts = crate::axisym::AxisymOptions {
                gap: gap.unwrap_or(crate::axisym::gap::DEFAULT_GAP),
                ..Default::default()
            };
            let s = match given {
                Some(s) => s.clone(),
                None => match timed("method (i)", || crate::axisym::solve(&pz, &aopts))? {
                    Ok(s) => s,
                    Err(nf) => {
                        return Ok(Err(format!("method (i) found no valid start shape: {nf}")))
                    }
                },
            };
            if !s.status.is_valid() {
                return Ok(Err(format!(
                    "method (i) found no valid start shape: {}",
                    s.reason
                )));
            }
            // A feature narrower than the mesh (at (1.2, 0.8, e = −10) a neck of radius
            // 0.004) makes the revolved start far too bent, and Newton's method from there
            // far too slow: start instead from e = ±1 and continue method (ii) in e.
            let (st, s, d_start) = match revolve_keeping_gap(m.level, &pz, s, gap, observer)? {
                Ok(x) => x,
                Err(why) => return Ok(Err(why)),
            };
            if gap.is_some_and(|d| d_start != d) {
                observer.stage(&format!(
                    "starting shape: method (i)'s state at the gap {d_start:.6}, revolved"
                ));
            }
            if let Some(e0) = st.from_field {
                observer.stage(&format!(
                    "the revolved start has {:.1}x method (i)'s bending energy (a feature \
                     narrower than the mesh): starting from e = {e0} and continuing in e",
                    st.bending_ratio,
                ));
            }
            // The profile runs along z; the field direction may differ.
            let x = solve::start::rotate_z_to(&st.x, params.field_dir);
            Ok(Ok(StartShape {
                mesh: st.mesh,
                x,
                warm: (!free
                    && st.from_field.is_none()
                    && compressed_start_penalty(s.sigma) > m.newton.penalty)
                    .then_some([s.sigma, s.pressure]),
                from_field: st.from_field,
                sphere: false,
                path: Vec::new(),
                path_start: None,
            }))
        }
        Start::Grow | Start::Continue => {
            if params.volume.is_none() {
                return Err(Error::Infeasible(format!(
                    "--init {} needs --volume",
                    if start == Start::Grow {
                        "grow"
                    } else {
                        "continue"
                    }
                )));
            }
            let path = super::descend::grow_path(params);
            if start == Start::Continue {
                if let Some(s) = continue_start(params, m, &path, observer)? {
                    return Ok(Ok(s));
                }
            }
            let first = path[0];
            let v = first.volume.unwrap_or(1.0);
            // the oblate spheroid of the first state's area and volume, its axis along f
            let nu = v / first.area.powf(1.5);
            let k = solve::start::spheroid_aspect(nu.min(1.0), true)?;
            let (mesh, x) = solve::start::spheroid(m.level, first.area, k)?;
            observer.stage(&format!(
                "starting shape: the oblate spheroid (aspect {k:.4}) of a = {:.4}, v = {v}; \
                 growing to (a, v) = ({}, {}), then e = 0 → {} ({} states)",
                first.area,
                params.area,
                params.volume.unwrap_or(1.0),
                params.field,
                path.len()
            ));
            let x = solve::start::rotate_z_to(&x, params.field_dir);
            Ok(Ok(StartShape {
                mesh,
                x,
                from_field: None,
                sphere: false,
                path,
                warm: None,
                path_start: Some("spheroid".into()),
            }))
        }
        Start::Mesh(path) => plain(crate::meshio::load_mesh(&path)?),
    }
}

/// How many times [`revolve_keeping_gap`] solves method (i) again at a wider gap.
pub const START_GAP_WIDENINGS: usize = 3;

/// The curvature weight of the revolved mesh's arclength map when the default
/// ([`solve::start::CURVATURE_WEIGHT`]) does not keep the gap: at (1.5, 0.7, 0), level 4, the
/// shell-ring state's start keeps 8.1e-3 of d = 0.01 with 0.1, 9.3e-3 with 0.3 (6.6e-3 with
/// 1: too few vertices left elsewhere).
pub const START_GAP_CURVATURE_WEIGHT: f64 = 0.3;

/// The revolved start of method (i)'s state `s` at `p` (`Ok(Err(why))`: not revolved),
/// with method (i)'s gap. With method (ii)'s self-contact gap `gap` and a state in
/// self-contact (its rings at the gap), a start whose limit surface comes closer than the
/// gap (the Loop limit of a coarse control mesh cuts into a tight fold) is revolved again
/// with more vertices where the meridian bends ([`START_GAP_CURVATURE_WEIGHT`]), then from
/// method (i) at a gap widened by 1.2 times the shortfall, up to [`START_GAP_WIDENINGS`]
/// times (the sheets further apart by what the mesh loses); the start then relaxes to the
/// gap of the problem. At (1.5, 0.7, 0), level 4: kept after one widening (d = 0.01084).
/// Another start that does not keep the gap is refused by the relaxation (the gap is too
/// large for it). `Ok(Err)` when method (i) has no valid state at a widened gap or the start
/// still does not keep it.
fn revolve_keeping_gap(
    level: usize,
    p: &Params,
    s: crate::axisym::AxisymSolution,
    gap: Option<f64>,
    observer: &mut dyn Observer,
) -> Result<
    std::result::Result<
        (
            solve::start::AxisymStart,
            crate::axisym::AxisymSolution,
            f64,
        ),
        String,
    >,
> {
    let mut s = s;
    let mut d_start = s.gap_d;
    let mut weight = solve::start::CURVATURE_WEIGHT;
    let mut widening = 0;
    loop {
        let st = match timed("revolve", || {
            solve::start::axisym_start_weighted(level, p, &s, weight)
        })? {
            Ok(st) => st,
            Err(why) => return Ok(Err(why)),
        };
        // only a state in self-contact (its rings at the gap) is moved by a wider gap; any
        // other start that does not keep the gap is refused by the relaxation's check
        let Some(d) = gap.filter(|_| !s.eval.self_rings.is_empty()) else {
            return Ok(Ok((st, s, d_start)));
        };
        let Some(g) = solve::self_contact::start_gap_shortfall(&st.mesh, &st.x, d)? else {
            return Ok(Ok((st, s, d_start)));
        };
        if weight != START_GAP_CURVATURE_WEIGHT {
            weight = START_GAP_CURVATURE_WEIGHT;
            observer.stage(&format!(
                "the revolved start keeps {g:.6e} of the gap {d} on the limit surface: \
                 revolved again with the curvature weight {weight}"
            ));
            continue;
        }
        if widening == START_GAP_WIDENINGS {
            return Ok(Err(format!(
                "the revolved start of method (i) at the gap {d_start:.6} keeps only {g:.6e} \
                 of the gap {d} on the limit surface (the mesh does not resolve its folds)"
            )));
        }
        widening += 1;
        d_start = (d_start + 1.2 * (d - g)).min(crate::axisym::gap::MAX_GAP);
        observer.stage(&format!(
            "the revolved start keeps {g:.6e} of the gap {d} on the limit surface: method (i) \
             again with the gap {d_start:.6}"
        ));
        let opts = crate::axisym::AxisymOptions {
            gap: d_start,
            ..Default::default()
        };
        s = match timed("method (i)", || crate::axisym::solve(p, &opts))? {
            Ok(s) if s.status.is_valid() => s,
            Ok(s) => {
                return Ok(Err(format!(
                    "method (i) at the widened gap {d_start:.6}: {}",
                    s.reason
                )))
            }
            Err(nf) => {
                return Ok(Err(format!(
                    "method (i) at the widened gap {d_start:.6}: {nf}"
                )))
            }
        };
    }
}

/// How many states of the growth path's e = 0 line `--init continue` tries method (i) at,
/// from the target's (a, v) back towards the spheroid (0.2 in a at the path's steps).
pub const CONTINUE_TRIES: usize = 8;

/// The start of `--init continue`: method (i)'s cold solve at the states of the growth
/// path `path` with e = 0, the last (the target's (a, v)) first and back along the line
/// (at most [`CONTINUE_TRIES`]); the first valid one, revolved, starts the rest of the path
/// (that state relaxed first, then on to the target); a state whose revolved start the mesh
/// does not resolve, or (with the gap as a constraint) that does not keep the gap on the
/// limit surface, is passed over. None where method (i) has no such state there (the
/// caller then grows from the spheroid). At the target itself (e = 0) the revolved start
/// is relaxed directly.
fn continue_start(
    params: &Params,
    m: &FemMethod,
    path: &[Params],
    observer: &mut dyn Observer,
) -> Result<Option<StartShape>> {
    let line = path.iter().take_while(|p| p.field == 0.0).count();
    for k in (0..line).rev().take(CONTINUE_TRIES) {
        let p = Params {
            field: 0.0,
            field_dir: [0.0, 0.0, 1.0],
            ..path[k]
        };
        let aopts = crate::axisym::AxisymOptions {
            gap: m
                .newton
                .self_contact_gap
                .unwrap_or(crate::axisym::gap::DEFAULT_GAP),
            ..Default::default()
        };
        let s = match timed("method (i)", || crate::axisym::solve(&p, &aopts))? {
            Ok(s) if s.status.is_valid() => s,
            Ok(s) => {
                observer.stage(&format!(
                    "method (i) at a = {:.4}, v = {:.4}, e = 0: {}",
                    p.area,
                    p.volume.unwrap_or(1.0),
                    s.reason
                ));
                continue;
            }
            Err(nf) => {
                observer.stage(&format!(
                    "method (i) at a = {:.4}, v = {:.4}, e = 0: {nf}",
                    p.area,
                    p.volume.unwrap_or(1.0)
                ));
                continue;
            }
        };
        let at = format!(
            "a = {:.4}, v = {:.4}, e = 0",
            p.area,
            p.volume.unwrap_or(1.0)
        );
        // with the gap as a constraint the revolved start keeps it on the limit surface
        // (method (i) measures the gap on the profile, method (ii) on the limit surface)
        let (st, s) =
            match revolve_keeping_gap(m.level, &p, s, m.newton.self_contact_gap, observer)? {
                Ok((st, s, _)) if st.from_field.is_none() => (st, s),
                Ok(_) => {
                    observer.stage(&format!(
                        "method (i) at {at}: the mesh does not resolve it (revolved start \
                         refused)"
                    ));
                    continue;
                }
                Err(why) => {
                    observer.stage(&format!("method (i) at {at}: not revolved ({why})"));
                    continue;
                }
            };
        if let Some(gap) = m.newton.self_contact_gap {
            if let Err(e) = solve::self_contact::check_start(&st.mesh, &st.x, gap) {
                observer.stage(&format!(
                    "method (i) at {at}: the revolved start is refused ({e})"
                ));
                continue;
            }
        }
        let rest = path[k..].to_vec();
        observer.stage(&format!(
            "starting shape: method (i) at a = {:.4}, v = {:.4}, e = 0 ({}), revolved{}",
            p.area,
            p.volume.unwrap_or(1.0),
            s.reason,
            if rest.len() > 1 {
                format!(
                    "; continued to (a, v) = ({}, {}), then e = 0 → {} ({} states)",
                    params.area,
                    params.volume.unwrap_or(1.0),
                    params.field,
                    rest.len()
                )
            } else {
                String::new()
            }
        ));
        return Ok(Some(StartShape {
            mesh: st.mesh,
            x: solve::start::rotate_z_to(&st.x, params.field_dir),
            from_field: None,
            sphere: false,
            warm: (params.confinement != Confinement::Free
                && compressed_start_penalty(s.sigma) > m.newton.penalty)
                .then_some([s.sigma, s.pressure]),
            path_start: (rest.len() > 1).then(|| "axisym".into()),
            path: if rest.len() > 1 { rest } else { Vec::new() },
        }));
    }
    observer.stage(
        "method (i) found no valid state on the path's line at e = 0: growing from the spheroid",
    );
    Ok(None)
}

/// Numbers as a comma-separated list (`-1, -2.8, -4.6`).
fn list(xs: &[f64]) -> String {
    xs.iter().map(f64::to_string).collect::<Vec<_>>().join(", ")
}

/// Reads a checkpoint for a run at `params` on `mesh`, the mesh of `level`
/// ([`parse_checkpoint`]).
fn read_checkpoint(path: &Path, params: &Params, level: usize, mesh: &Mesh) -> Result<RelaxState> {
    let bytes = std::fs::read(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    parse_checkpoint(&bytes, &path.display().to_string(), params, level, mesh)
}

/// Parses the bytes of a checkpoint (`name` is used in messages) and checks it for a run
/// at `params` on `mesh`, the mesh of `level` (control points 10·4^L + 2): the checks of
/// [`check_checkpoint`], then the positions against the mesh ([`Mesh::check_positions`])
/// and, when confined, the container ([`RelaxState::check_container`]). Nothing is
/// solved: a state that passes is one [`solve::Relaxer::relax_with`] can continue.
///
/// Errors: [`Error::Parse`] (not UTF-8, not a checkpoint), [`Error::Infeasible`] or
/// [`Error::Mesh`] naming what does not fit, prefixed by `name`.
pub fn parse_checkpoint(
    bytes: &[u8],
    name: &str,
    params: &Params,
    level: usize,
    mesh: &Mesh,
) -> Result<RelaxState> {
    let text = std::str::from_utf8(bytes).map_err(|e| Error::Parse {
        path: name.to_string(),
        line: bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&c| c == b'\n')
            .count()
            + 1,
        msg: format!(
            "not a relax checkpoint: byte {} is not UTF-8 text",
            e.valid_up_to()
        ),
    })?;
    let st: RelaxState = serde_json::from_str(text).map_err(|e| Error::Parse {
        path: name.to_string(),
        line: e.line(),
        msg: format!("not a relax checkpoint: {e}"),
    })?;
    let named = |e: Error| match e {
        Error::Infeasible(msg) => Error::Infeasible(format!("{name}: {msg}")),
        Error::Mesh(msg) => {
            Error::Infeasible(format!("{name}: invalid checkpoint positions: {msg}"))
        }
        e => e,
    };
    check_checkpoint(&st, params, level).map_err(named)?;
    mesh.check_positions(&st.positions).map_err(named)?;
    if params.confinement == Confinement::Confined {
        st.check_container(mesh).map_err(named)?;
    }
    Ok(st)
}

/// Refuses a checkpoint that a run at `params` on the mesh of `level` cannot continue:
/// the control point count of the level (10·4^L + 2), then [`RelaxState::validate`]
/// (version, parameters, lengths, finite values, indices). The container is checked
/// against the limit points when the run starts ([`solve::Relaxer::relax_with`]).
pub fn check_checkpoint(st: &RelaxState, params: &Params, level: usize) -> Result<()> {
    let n = 10 * 4usize.pow(level as u32) + 2;
    if st.positions.len() != n {
        return Err(Error::Infeasible(format!(
            "the checkpoint has {} control points; level {level} has {n}",
            st.positions.len()
        )));
    }
    st.validate(params, n)
}

/// Method (ii) at `params`.
pub(crate) fn solve(
    params: &Params,
    m: &FemMethod,
    observer: &mut dyn Observer,
) -> Result<Solution> {
    solve_given(params, m, observer, None)
}

/// Method (ii) at `params`, the axisymmetric start from `given` when there is one (instead
/// of method (i)'s cold solve).
pub(crate) fn solve_given(
    params: &Params,
    m: &FemMethod,
    observer: &mut dyn Observer,
    given: Option<&crate::axisym::AxisymSolution>,
) -> Result<Solution> {
    if m.solver == FemSolver::Damped && m.resume.is_some() {
        return Err(Error::Infeasible(
            "--resume continues a Newton run; the damped baseline has no checkpoints".into(),
        ));
    }
    // reduced volume 1: the sphere, the only feasible shape (degenerate constraints)
    if crate::axisym::sphere::is_sphere(params) && m.resume.is_none() {
        return super::fem_sphere::sphere_solution(params, m);
    }
    let start = match timed("start shape", || {
        start_shape(params, m, m.resume.is_some(), observer, given)
    })? {
        Ok(s) => s,
        Err(why) => {
            return Ok(Solution {
                method: MethodKind::Fem,
                params: *params,
                status: Status::NotFound,
                reason: Reason::NoStartShape(why),
                state: None,
                detail: Detail::None,
                timings: Default::default(),
            })
        }
    };
    let state = match &m.resume {
        Some(path) => Some(read_checkpoint(path, params, m.level, &start.mesh)?),
        None => None,
    };
    if m.solver == FemSolver::Damped {
        #[cfg(feature = "damped")]
        return damped(params, m, start, observer);
        #[cfg(not(feature = "damped"))]
        return Err(Error::Infeasible(
            "the damped baseline is not in this build (cargo feature `damped`)".into(),
        ));
    }
    if start.x.len() > 10_000 {
        observer.stage(&format!(
            "setting up {} vertices (quadrature, Hessian pattern, symbolic factorisation)",
            start.x.len()
        ));
    }
    let mut relaxer = timed("set-up", || solve::Relaxer::new(&start.mesh))?;
    observer.stage(&format!("relaxing {} vertices", start.x.len()));
    // The checkpoint's directory is made at the first write: a run refused at its start
    // (e.g. a checkpoint that leaves the container) leaves no directory behind.
    let mut ckpt_error: Option<Error> = None;
    let mut save = |st: &RelaxState| {
        if let (Some(path), None) = (&m.checkpoint, &ckpt_error) {
            let text = serde_json::to_string(st).expect("a state serialises");
            let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
            let made = dir.map_or(Ok(()), |d| {
                std::fs::create_dir_all(d).map_err(|e| Error::Io {
                    path: d.display().to_string(),
                    source: e,
                })
            });
            if let Err(e) = made.and_then(|()| write_atomic(path, text.as_bytes())) {
                ckpt_error = Some(e);
            }
        }
    };
    let opts = RelaxOptions {
        lbfgs_iterations: m.lbfgs.unwrap_or(if start.sphere { 20 } else { 0 }),
        penalty: match start.warm {
            Some([sigma, _]) => compressed_start_penalty(sigma).min(m.newton.penalty_max),
            None => m.newton.penalty,
        },
        ..m.newton.clone()
    };
    // A checkpoint written where a run was resumed past its limit (a growth path's target,
    // `descend::relax_path_state`) continues with as many Newton steps more.
    let opts = match &state {
        Some(st) if st.newton >= opts.max_iterations => RelaxOptions {
            max_iterations: st.newton + opts.max_iterations,
            ..opts
        },
        _ => opts,
    };
    if let Some(e0) = start.from_field {
        observer.stage(&format!(
            "relaxing at e = {e0} first, then at e = {} directly (continuation in e; the \
             field step halved where an attempt does not converge)",
            params.field
        ));
    }
    // the self-contact check of every relaxed state (docs/conventions.md §7)
    let gaps = solve::self_contact::SelfContactSet::new(
        &start.mesh,
        solve::self_contact::SelfContactOptions::default(),
    )?;
    // --init grow: through the growth path to the target's neighbour
    let mut path_steps = Vec::new();
    let mut path_warm = (0.0, 0.0);
    let mut grown = None;
    if !start.path.is_empty() {
        if let Some([sigma, pressure]) = start.warm {
            relaxer.warm_start(sigma, pressure);
        }
        match super::descend::follow_path(
            &mut relaxer,
            &gaps,
            &start.x,
            &start.path,
            m,
            &opts,
            observer,
        )? {
            Ok((x, steps, (sigma, pressure))) => {
                grown = Some(x);
                relaxer.warm_start(sigma, pressure);
                path_warm = (sigma, pressure);
                path_steps = steps;
            }
            Err((a, steps)) => {
                let last = steps.last().map(|s| s.params).unwrap_or(*params);
                let reason = Reason::GrowthPath {
                    area: last.area,
                    field: last.field,
                    reason: a.reason.to_string(),
                };
                let mut sol =
                    fem_solution(last, start.mesh, a.r, a.eigenvalues, Vec::new(), reason);
                if let Detail::Fem(d) = &mut sol.detail {
                    d.gap = m.gap;
                    d.gap_min = a.gap_min;
                    d.path = steps;
                    d.path_start = start.path_start.clone();
                }
                sol.status = Status::NotFound;
                return Ok(sol);
            }
        }
    }
    let start_x = grown.unwrap_or_else(|| start.x.clone());
    if let (Some([sigma, pressure]), true) = (start.warm, start.path.is_empty()) {
        relaxer.warm_start(sigma, pressure);
    }
    // Self-contact (docs/conventions.md §7): a constraint of the solve only with
    // --self-contact (solve::self_term), so a valid
    // state is checked: facing distinct parts of the limit surface closer than d make it
    // `self_contact`. Stability: the lowest eigenvalues of the constrained second variation
    // (dense up to a thousand vertices, sparse shift-invert above), and the symmetry, for a
    // valid state. From a saddle (and with `explore` from a minimum) the solve steps along
    // the unstable (softest) modes to a lower state (pipeline::descend).
    let (a, ramp) = if !start.path.is_empty() {
        // after a growth path (never a resumed run: a resume has no path), the target as
        // a path state
        let a = super::descend::reach_target(
            &mut relaxer,
            &gaps,
            start_x,
            params,
            m,
            &opts,
            observer,
            &mut save,
            &mut path_steps,
            path_warm,
        )?;
        (a, Vec::new())
    } else {
        let mut obs = |p: &Progress| observer.relax_step(p);
        let (r, ramp) = match start.from_field {
            None => {
                let r = timed("relax", || {
                    relaxer.relax_with(
                        &start_x,
                        params,
                        &opts,
                        Some(&mut obs),
                        state.as_ref(),
                        Some(&mut save),
                    )
                })?;
                (r, Vec::new())
            }
            Some(e0) => {
                let fp = timed("relax", || {
                    relaxer.relax_in_field(
                        &start_x,
                        params,
                        e0,
                        &opts,
                        Some(&mut obs),
                        Some(&mut save),
                    )
                })?;
                if !fp.failed.is_empty() {
                    observer.stage(&format!(
                        "continuation in e: relaxed at e = {}; retried at half the step after \
                         e = {}",
                        list(&fp.taken),
                        list(&fp.failed)
                    ));
                }
                if fp.field != params.field {
                    if let Some(e) = ckpt_error {
                        return Err(e);
                    }
                    let pk = Params {
                        field: fp.field,
                        ..*params
                    };
                    let reason = Reason::FieldRamp {
                        field: fp.field,
                        reason: fp.relaxed.reason.clone(),
                    };
                    return Ok(fem_solution(
                        pk, start.mesh, fp.relaxed, None, fp.taken, reason,
                    ));
                }
                (fp.relaxed, fp.taken)
            }
        };
        (
            super::descend::assess(&relaxer, &gaps, r, params, m, observer)?,
            ramp,
        )
    };
    if let Some(e) = ckpt_error {
        return Err(e);
    }
    let unstable = a.index().is_some_and(|i| i > 0);
    let (a, equilibria) = if a.valid() && ((m.descend && unstable) || m.explore > 0) {
        super::descend::descend(&mut relaxer, &gaps, a, params, m, &opts, observer)?
    } else {
        let e = vec![a.summary_of_start()];
        (a, e)
    };
    let stability_index = a.index();
    let mut sol = fem_solution(*params, start.mesh, a.r, a.eigenvalues, ramp, a.reason);
    if let Detail::Fem(d) = &mut sol.detail {
        d.gap = m.gap;
        d.gap_min = a.gap_min;
        d.symmetry = a.symmetry;
        d.stability_index = stability_index;
        d.equilibria = equilibria;
        d.path = path_steps;
        d.path_start = start.path_start.clone();
    }
    Ok(sol)
}

/// A relaxed state as a [`Solution`]; a [`Reason::Stability`] makes a converged state a
/// numerical error.
fn fem_solution(
    params: Params,
    mesh: Mesh,
    r: Relaxed,
    eigenvalues: Option<Vec<f64>>,
    ramp: Vec<f64>,
    reason: Reason,
) -> Solution {
    let status = match reason {
        Reason::Stability(_) => Status::NumericalError,
        Reason::SelfContact { .. } => Status::SelfContact,
        _ => r.status,
    };
    let state = relaxed_summary(&r);
    Solution {
        method: MethodKind::Fem,
        params,
        status,
        reason,
        state: Some(state),
        detail: Detail::Fem(Box::new(FemDetail {
            mesh,
            relaxed: r,
            eigenvalues,
            ramp,
            gap: crate::axisym::gap::DEFAULT_GAP,
            gap_min: None,
            symmetry: None,
            stability_index: None,
            equilibria: Vec::new(),
            path: Vec::new(),
            path_start: None,
        })),
        timings: Default::default(),
    }
}

/// The state summary of a relaxation: energy parts, area, volume, σ, P, residual and the
/// wall (smallest contact pressure, norm of the total wall force) when confined.
pub(super) fn relaxed_summary(r: &Relaxed) -> Summary {
    Summary {
        energy: EnergyParts {
            total: r.energy,
            bending: r.bending,
            flexo: r.flexo,
        },
        area: r.area,
        volume: r.volume,
        sigma: r.sigma,
        pressure: r.pressure,
        residual: r.residual,
        wall: r.contact.as_ref().map(|c| WallSummary {
            pressure_min: c.min_pressure(),
            line_force_min: None,
            force_total: norm(c.total_force),
        }),
    }
}

/// The damped-dynamics baseline from the start shape.
#[cfg(feature = "damped")]
fn damped(
    params: &Params,
    m: &FemMethod,
    start: StartShape,
    observer: &mut dyn Observer,
) -> Result<Solution> {
    let mut opts = solve::DampedOptions::default();
    if let Some(t) = m.time_cap {
        opts.time_cap = t;
    }
    observer.stage(&format!(
        "damped dynamics on {} vertices (cap {} s)",
        start.x.len(),
        opts.time_cap
    ));
    let mut obs = |s: &solve::DampedSample| observer.damped_step(s);
    let r = solve::relax_damped(&start.mesh, &start.x, params, &opts, Some(&mut obs))?;
    use crate::solve::DampedStatus as D;
    let status = match r.status {
        D::Stationary => Status::Converged,
        D::ConstraintsViolated => Status::Stalled,
        D::TimeCap | D::MaxSteps => Status::MaxIterations,
        D::NumericalError => Status::NumericalError,
    };
    let state = Summary {
        energy: EnergyParts {
            total: r.energy,
            bending: r.bending,
            flexo: r.flexo,
        },
        area: r.area,
        volume: r.volume,
        sigma: r.sigma,
        pressure: r.pressure,
        residual: r.residual,
        wall: r.wall.as_ref().map(|w| WallSummary {
            pressure_min: w.pressure_range.map(|p| p[0]),
            line_force_min: None,
            force_total: norm(w.total_force),
        }),
    };
    Ok(Solution {
        method: MethodKind::Fem,
        params: *params,
        status,
        reason: if r.is_stationary() {
            Reason::Converged
        } else {
            Reason::Damped(r.reason.clone())
        },
        state: Some(state),
        detail: Detail::Damped(Box::new(DampedDetail {
            mesh: start.mesh,
            damped: r,
        })),
        timings: Default::default(),
    })
}
