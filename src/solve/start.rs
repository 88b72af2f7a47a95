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
/// mesh of level `level ≥ 1`: each direction of the refined sphere with polar angle θ (from
/// the south pole, −z) and azimuth φ goes to the profile point that has the same fraction
/// `(1 − cos θ)/2` of the area below it (so the vertices are spread evenly in area), at
/// azimuth φ; then the control points are solved so that their limit points lie there.
pub fn revolve(level: usize, samples: &[ProfileSample]) -> Result<(Mesh, Vec<[f64; 3]>)> {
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
    // Cumulative area A(s) = ∫ 2πρ |dx/ds| ds (trapezoid on chord lengths).
    let mut cum = vec![0.0; s.len()];
    for i in 1..s.len() {
        let dl = ((s[i].rho - s[i - 1].rho).powi(2) + (s[i].z - s[i - 1].z).powi(2)).sqrt();
        cum[i] = cum[i - 1] + PI * (s[i].rho.abs() + s[i - 1].rho.abs()) * dl;
    }
    let total = *cum.last().expect("non-empty");
    if total.is_nan() || total <= 0.0 {
        return Err(Error::Infeasible("the profile encloses no area".into()));
    }
    let (mesh, dirs) = directions(level)?;
    let targets: Vec<[f64; 3]> = dirs
        .iter()
        .map(|d| {
            let frac = (1.0 + d[2].clamp(-1.0, 1.0)) / 2.0;
            let want = frac * total;
            let i = match cum.binary_search_by(|c| c.total_cmp(&want)) {
                Ok(i) => i.min(s.len() - 2),
                Err(i) => i.clamp(1, s.len() - 1) - 1,
            };
            let span = cum[i + 1] - cum[i];
            let t = if span > 0.0 {
                ((want - cum[i]) / span).clamp(0.0, 1.0)
            } else {
                0.0
            };
            // Area grows like ρ² near the axis: interpolate in √area there for accuracy.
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
