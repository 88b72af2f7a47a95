//! Starting shapes for [`super::relax()`]: a sphere or spheroid of a given area on a smooth
//! icosphere-connectivity control mesh, and an axisymmetric profile of method (i) revolved
//! into a control mesh (the natural warm start).
//!
//! All use [`refined_sphere`] connectivity (icosphere level L: `10·4^L + 2` vertices) and
//! place the *limit* points on the target surface ([`fit_limit_positions`]).

use crate::axisym::shoot::ProfileSample;
use crate::error::{Error, Result};
use crate::surface::{fit_limit_positions, limit_positions, refined_sphere, Mesh};
use std::f64::consts::PI;

fn check_area(area: f64) -> Result<()> {
    if area.is_finite() && area > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: "area",
            value: area,
            allowed: "the reduced area a = A/4π must be a finite number > 0".into(),
        })
    }
}

/// The unit-direction parameter domain: limit points of the refined sphere, normalised.
fn directions(level: usize) -> Result<(Mesh, Vec<[f64; 3]>)> {
    if level == 0 {
        return Err(Error::InvalidParameter {
            name: "level",
            value: 0.0,
            allowed: "the start-mesh level must be ≥ 1".into(),
        });
    }
    let (mesh, x) = refined_sphere(level)?;
    let dirs = limit_positions(&mesh, &x)
        .into_iter()
        .map(|p| {
            let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            [p[0] / r, p[1] / r, p[2] / r]
        })
        .collect();
    Ok((mesh, dirs))
}

/// A sphere of reduced area `area` (radius √a) centred at the origin, level `level ≥ 1`:
/// `(mesh, control points)`.
pub fn sphere(level: usize, area: f64) -> Result<(Mesh, Vec<[f64; 3]>)> {
    spheroid(level, area, 1.0)
}

/// A control mesh and its control points.
pub type StartMesh = (Mesh, Vec<[f64; 3]>);

/// The sphere start of a confined vesicle of reduced area `area`: the sphere of that area
/// (radius √a, [`sphere`]) when it fits in the unit container (a ≤ 1). `Ok(Err(reason))`
/// when a > 1: no sphere of area a fits — an outcome of the start, not bad input. `Err`
/// for an invalid level or area.
pub fn confined_sphere(level: usize, area: f64) -> Result<std::result::Result<StartMesh, String>> {
    check_area(area)?;
    if area > 1.0 {
        return Ok(Err(format!(
            "no sphere start: the sphere of reduced area a = {area} has radius {:.6} > 1 and \
             does not fit the container (use --init axisym)",
            area.sqrt()
        )));
    }
    sphere(level, area).map(Ok)
}

/// Area of the spheroid with semi-axes (b, b, k b).
pub fn spheroid_area(b: f64, k: f64) -> f64 {
    let b2 = b * b;
    if (k - 1.0).abs() < 1e-8 {
        4.0 * PI * b2 * (1.0 + 2.0 * (k - 1.0) / 3.0)
    } else if k > 1.0 {
        let e = (1.0 - 1.0 / (k * k)).sqrt();
        2.0 * PI * b2 * (1.0 + k * e.asin() / e)
    } else {
        let e = (1.0 - k * k).sqrt();
        2.0 * PI * b2 * (1.0 + k * k * e.atanh() / e)
    }
}

/// Reduced volume `V / (4π/3 R_A³)`, `R_A = √(A/4π)`, of the spheroid of aspect ratio `k`
/// (polar / equatorial semi-axis).
pub fn spheroid_reduced_volume(k: f64) -> f64 {
    let a = spheroid_area(1.0, k);
    let ra = (a / (4.0 * PI)).sqrt();
    k / ra.powi(3)
}

/// The aspect ratio `k > 1` (prolate) or `k < 1` (oblate) of the spheroid of reduced volume
/// `v_red ∈ (0, 1]`.
pub fn spheroid_aspect(v_red: f64, prolate: bool) -> Result<f64> {
    if !(v_red > 0.0 && v_red <= 1.0) {
        return Err(Error::InvalidParameter {
            name: "reduced volume",
            value: v_red,
            allowed: "must lie in (0, 1]".into(),
        });
    }
    let (mut lo, mut hi): (f64, f64) = if prolate { (1.0, 1e6) } else { (1e-6, 1.0) };
    for _ in 0..200 {
        let mid = if prolate {
            (lo * hi).sqrt()
        } else {
            0.5 * (lo + hi)
        };
        let v = spheroid_reduced_volume(mid);
        // v decreases away from k = 1 on both sides.
        if (v > v_red) == prolate {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// A spheroid with semi-axes (b, b, k b) along (x, y, z) and reduced area `area`, level
/// `level ≥ 1`, limit points on the spheroid.
pub fn spheroid(level: usize, area: f64, k: f64) -> Result<(Mesh, Vec<[f64; 3]>)> {
    check_area(area)?;
    if !(k.is_finite() && k > 0.0) {
        return Err(Error::InvalidParameter {
            name: "aspect",
            value: k,
            allowed: "the spheroid aspect ratio must be a finite number > 0".into(),
        });
    }
    let (mesh, dirs) = directions(level)?;
    let b = (4.0 * PI * area / spheroid_area(1.0, k)).sqrt();
    let targets: Vec<[f64; 3]> = dirs
        .iter()
        .map(|d| [b * d[0], b * d[1], b * k * d[2]])
        .collect();
    let x = fit_limit_positions(&mesh, &targets)?;
    Ok((mesh, x))
}

/// Revolves an axisymmetric profile (samples from pole to pole, ρ = 0 at both ends, the
/// axis along z, as in [`crate::axisym::AxisymSolution`]'s `eval.samples`) into a control
/// mesh of level `level ≥ 1` with the default grading [`REVOLVE_GRADING`]; see
/// [`revolve_graded`].
pub fn revolve(level: usize, samples: &[ProfileSample]) -> Result<(Mesh, Vec<[f64; 3]>)> {
    revolve_graded(level, samples, REVOLVE_GRADING)
}

/// Default grading exponent β of [`revolve_graded`]: between equal areas (−1) and a
/// conformal map (1); 0.5 keeps the triangles in a stomatocyte's neck within an aspect
/// ratio of about 3 while the invagination keeps enough vertices.
pub const REVOLVE_GRADING: f64 = 0.0;

/// Revolves a profile into a control mesh: each direction of the refined sphere with
/// polar angle θ (from the south pole, −z) and azimuth φ goes to the profile point at
/// arclength s(θ), at azimuth φ; then the control points are solved so that their limit
/// points lie there. The map θ(s) solves
///
/// ```text
/// dθ/ds = c (sin θ / ρ(s))^β,   θ(0) = 0,  θ(L) = π   (c by bisection),
/// ```
///
/// so the ratio of azimuthal to meridional spacing is `c (ρ/sin θ)^{1−β}`: β = −1 spreads
/// the vertices evenly in area, β = 1 is conformal (isotropic triangles everywhere, but the
/// vertex density follows the conformal factor, starving an invagination behind a narrow
/// neck). β must lie in [−1, 1).
pub fn revolve_graded(
    level: usize,
    samples: &[ProfileSample],
    beta: f64,
) -> Result<(Mesh, Vec<[f64; 3]>)> {
    revolve_mapped(level, samples, beta, CURVATURE_WEIGHT)
}

/// [`revolve_graded`] at β = 0 with the curvature weight γ of the arclength map instead of
/// [`CURVATURE_WEIGHT`] (γ ≥ 0: larger puts more vertices where the meridian bends).
pub fn revolve_curvature_weighted(
    level: usize,
    samples: &[ProfileSample],
    gamma: f64,
) -> Result<(Mesh, Vec<[f64; 3]>)> {
    revolve_mapped(level, samples, 0.0, gamma)
}

fn revolve_mapped(
    level: usize,
    samples: &[ProfileSample],
    beta: f64,
    gamma: f64,
) -> Result<(Mesh, Vec<[f64; 3]>)> {
    if !(-1.0..1.0).contains(&beta) {
        return Err(Error::InvalidParameter {
            name: "grading",
            value: beta,
            allowed: "the grading exponent β must lie in [−1, 1)".into(),
        });
    }
    let mut s: Vec<ProfileSample> = samples.to_vec();
    s.sort_by(|a, b| a.s.total_cmp(&b.s));
    s.dedup_by(|a, b| (a.s - b.s).abs() <= 1e-15 * b.s.abs().max(1.0));
    if s.len() < 3
        || s.iter()
            .any(|p| !(p.rho.is_finite() && p.z.is_finite() && p.s.is_finite()))
    {
        return Err(Error::Infeasible(
            "the profile needs at least 3 finite samples to revolve".into(),
        ));
    }
    // Arclength along the polyline (robust to the samples' own parametrisation).
    let mut len = vec![0.0; s.len()];
    for i in 1..s.len() {
        len[i] =
            len[i - 1] + ((s[i].rho - s[i - 1].rho).powi(2) + (s[i].z - s[i - 1].z).powi(2)).sqrt();
    }
    let total = *len.last().expect("non-empty");
    if total.is_nan() || total <= 0.0 {
        return Err(Error::Infeasible("the profile has no length".into()));
    }
    let theta = if beta == 0.0 {
        curvature_map(&s, &len, gamma)
    } else {
        graded_map(&s, &len, beta)?
    };
    let (mesh, dirs) = directions(level)?;
    let targets: Vec<[f64; 3]> = dirs
        .iter()
        .map(|d| {
            let want = (-d[2]).clamp(-1.0, 1.0).acos();
            let i = match theta.binary_search_by(|c| c.total_cmp(&want)) {
                Ok(i) => i.min(s.len() - 2),
                Err(i) => i.clamp(1, s.len() - 1) - 1,
            };
            let span = theta[i + 1] - theta[i];
            let t = if span > 0.0 {
                ((want - theta[i]) / span).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (rho, z) = (
                s[i].rho + t * (s[i + 1].rho - s[i].rho),
                s[i].z + t * (s[i + 1].z - s[i].z),
            );
            let rxy = (d[0] * d[0] + d[1] * d[1]).sqrt();
            let (c, sn) = if rxy > 0.0 {
                (d[0] / rxy, d[1] / rxy)
            } else {
                (1.0, 0.0)
            };
            [rho.abs() * c, rho.abs() * sn, z]
        })
        .collect();
    let x = fit_limit_positions(&mesh, &targets)?;
    Ok((mesh, x))
}

/// Weight γ of the meridional curvature in the arclength map of [`revolve_graded`] at
/// β = 0: measured on the (1.2, 0.8) stomatocyte, the revolved start's bending energy is
/// within 0.3 % of the profile's at level 4 with γ = 0.1 (8 % with γ = 0, 1.6 % with 0.25).
pub const CURVATURE_WEIGHT: f64 = 0.1;

/// θ at every sample for β = 0: `θ = π W(s)/W(L)` with `W = ∫ (1 + γ ℓ |dψ/ds|) ds`,
/// `ℓ = L/π` (uniform in arclength for γ = 0, denser where the meridian bends).
fn curvature_map(s: &[ProfileSample], len: &[f64], gamma: f64) -> Vec<f64> {
    let n = s.len();
    let total = len[n - 1];
    let ell = total / PI;
    let mut w = vec![0.0; n];
    for i in 1..n {
        let h = len[i] - len[i - 1];
        let k = if h > 0.0 {
            ((s[i].psi - s[i - 1].psi) / h).abs()
        } else {
            0.0
        };
        w[i] = w[i - 1] + h * (1.0 + gamma * ell * k);
    }
    let wt = w[n - 1];
    w.iter().map(|v| PI * v / wt).collect()
}

/// θ at every sample for [`revolve_graded`] (non-decreasing, 0 at the first sample and π
/// at the last): the ODE integrated by the midpoint rule on the polyline (ρ linear in
/// arclength on each piece), started at the first piece by the regular solution
/// `θ = c^{1/(1−β)} s`, with `c` bisected (in log) so that θ reaches π at the far end.
fn graded_map(s: &[ProfileSample], len: &[f64], beta: f64) -> Result<Vec<f64>> {
    let n = s.len();
    let run = |c: f64| -> (Vec<f64>, bool) {
        let mut th = vec![0.0; n];
        th[1] = (c.powf(1.0 / (1.0 - beta)) * len[1]).min(PI);
        for i in 1..n - 1 {
            let h = len[i + 1] - len[i];
            let rate = |t: f64, rho: f64| c * (t.sin().max(0.0) / rho.abs().max(1e-300)).powf(beta);
            let (r0, r1) = (s[i].rho, s[i + 1].rho);
            let mut t = th[i];
            // 8 midpoint substeps per piece
            let m = 8;
            for k in 0..m {
                let a = (k as f64 + 0.5) / m as f64;
                let rho_mid = r0 + a * (r1 - r0);
                let rho_a = r0 + (k as f64 / m as f64) * (r1 - r0);
                let k1 = rate(t, rho_a.max(1e-12));
                let k2 = rate(t + 0.5 * h / m as f64 * k1, rho_mid.max(1e-12));
                t += h / m as f64 * k2;
                if t >= PI {
                    // overshoot: c too large
                    th[i + 1..].iter_mut().for_each(|x| *x = PI);
                    return (th, true);
                }
            }
            th[i + 1] = t;
        }
        (th, false)
    };
    // bracket c
    let (mut lo, mut hi) = (1e-6f64.ln(), 1e6f64.ln());
    if !run(hi.exp()).1 || run(lo.exp()).1 {
        return Err(Error::Infeasible(
            "revolve: no grading map θ(s) reaches both poles".into(),
        ));
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if run(mid.exp()).1 {
            hi = mid;
        } else {
            lo = mid;
        }
        if hi - lo < 1e-13 {
            break;
        }
    }
    let (mut th, _) = run(lo.exp());
    // The last piece reaches the pole (the ODE is singular there): map it linearly.
    th[n - 1] = PI;
    for i in 1..n {
        th[i] = th[i].max(th[i - 1]);
    }
    Ok(th)
}

/// Rotates points about the origin so that +z goes to the unit vector `f` (the rotation
/// about `z × f`; a half-turn about x when `f = −z`).
pub fn rotate_z_to(x: &[[f64; 3]], f: [f64; 3]) -> Vec<[f64; 3]> {
    let n = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
    let f = [f[0] / n, f[1] / n, f[2] / n];
    let c = f[2];
    let axis = [-f[1], f[0], 0.0];
    let s = (axis[0] * axis[0] + axis[1] * axis[1]).sqrt();
    if s < 1e-15 {
        if c > 0.0 {
            return x.to_vec();
        }
        return x.iter().map(|p| [p[0], -p[1], -p[2]]).collect();
    }
    let k = [axis[0] / s, axis[1] / s, 0.0];
    // Rodrigues: v cos + (k × v) sin + k (k·v)(1 − cos)
    x.iter()
        .map(|v| {
            let kv = k[0] * v[0] + k[1] * v[1];
            let cr = [
                k[1] * v[2] - k[2] * v[1],
                k[2] * v[0] - k[0] * v[2],
                k[0] * v[1] - k[1] * v[0],
            ];
            let mut r = [0.0; 3];
            for d in 0..3 {
                r[d] = v[d] * c + cr[d] * s + k[d] * kv * (1.0 - c);
            }
            r
        })
        .collect()
}

/// A revolved start whose bending energy exceeds method (i)'s by this factor is taken as
/// unresolved by the mesh (the (1.2, 0.8) starts at |e| ≤ 1 and e = 10 are within 4 % at
/// level 3; e = −10, with a neck of radius ≈ 0.004, is 41× off).
pub const START_BENDING_TOLERANCE: f64 = 1.25;

/// The start of method (ii) from method (i) at `params` (solved there as `ax`).
#[derive(Debug, Clone)]
pub struct AxisymStart {
    /// Control mesh.
    pub mesh: Mesh,
    /// Control points (field direction +z).
    pub x: Vec<[f64; 3]>,
    /// The field e₀ = ±1 of the shape when the target is to be reached by continuation in
    /// e ([`crate::solve::Relaxer::relax_in_field`]); None: the shape is the target's.
    pub from_field: Option<f64>,
    /// Bending energy of the limit surface of the target's revolved profile over method
    /// (i)'s: how well the mesh resolves it.
    pub bending_ratio: f64,
}

/// The revolved method-(i) shape at the target, or — when the mesh does not resolve it (its
/// bending energy above [`START_BENDING_TOLERANCE`] × method (i)'s, e.g. a neck narrower
/// than the mesh spacing) and |e| > 1 — the revolved shape at e = ±1, from which method (ii)
/// is to be continued in e to the target.
///
/// `Ok(Err(reason))` when method (i) has no valid shape at e = ±1 (an outcome); `Err` for
/// bad input (a level out of range).
pub fn axisym_start(
    level: usize,
    params: &crate::model::Params,
    ax: &crate::axisym::AxisymSolution,
) -> Result<std::result::Result<AxisymStart, String>> {
    axisym_start_weighted(level, params, ax, CURVATURE_WEIGHT)
}

/// [`axisym_start`] with the curvature weight `gamma` of the revolved mesh's arclength map
/// ([`revolve_curvature_weighted`]).
pub fn axisym_start_weighted(
    level: usize,
    params: &crate::model::Params,
    ax: &crate::axisym::AxisymSolution,
    gamma: f64,
) -> Result<std::result::Result<AxisymStart, String>> {
    use crate::surface::{Discretization, QuadratureSpec};
    use crate::terms::{energy, Bending, Term};
    let (mesh, x) = revolve_curvature_weighted(level, &ax.eval.samples, gamma)?;
    let disc = Discretization::new(&mesh, &QuadratureSpec::default())?;
    let eb = energy(&disc, &x, &[&Bending as &dyn Term])?;
    let bending_ratio = eb / ax.eval.bending;
    let e = params.field;
    if e.abs() <= 1.0 || bending_ratio <= START_BENDING_TOLERANCE {
        return Ok(Ok(AxisymStart {
            mesh,
            x,
            from_field: None,
            bending_ratio,
        }));
    }
    let e0 = e.signum();
    let p0 = crate::model::Params {
        field: e0,
        ..*params
    };
    let s0 = match crate::axisym::solve(&p0, &crate::axisym::AxisymOptions::default())? {
        Ok(s0) if s0.status.is_valid() => s0,
        Ok(s0) => {
            return Ok(Err(format!(
                "method (i) found no valid start shape at e = {e0}: {}",
                s0.reason
            )))
        }
        Err(nf) => {
            return Ok(Err(format!(
                "method (i) found no valid start shape at e = {e0}: {nf}"
            )))
        }
    };
    let (mesh, x) = revolve(level, &s0.eval.samples)?;
    Ok(Ok(AxisymStart {
        mesh,
        x,
        from_field: Some(e0),
        bending_ratio,
    }))
}
