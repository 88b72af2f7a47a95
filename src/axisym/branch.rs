//! Which free-vesicle branch a profile is: the label a state carries is checked against the
//! shape it names ([`check`]), so that `--branch stomatocyte` never returns an oblate shape
//! under that name.
//!
//! The profile runs from the south axis point (ψ = 0) to the north one (ψ = π), ψ the
//! tangent angle to the ρ axis (docs/conventions.md §2). From its samples:
//!
//! - L = z_max − z_min (axial extent), D = 2 ρ_max (equatorial diameter);
//! - the fold: ψ_max > 3π/2 or ψ_min < −π/2 — the profile turns past the downward
//!   (upward) vertical, so part of the membrane hangs inside under an overhang: an
//!   invagination (a discocyte's dimple keeps ψ within (−π/2, 3π/2));
//! - the necks: interior local minima of ρ along the profile (strict, below the
//!   neighbouring maxima by more than 1e-6 of D);
//! - the pole curvatures ψ'(0) and ψ'(s̄) (finite differences on the first and last
//!   samples; > 0: the pole bulges outward, < 0: a dimple).
//!
//! The branches:
//!
//! - **prolate**: no fold, z monotone along the profile (sin ψ ≥ −1e-9: no inward fold),
//!   elongated (L ≥ D), both poles convex (ψ' > 0), at most one neck (the dumbbell end of
//!   the branch);
//! - **oblate**: no fold, flattened (D > L), no neck (its rim is the one maximum of ρ), the
//!   north axis point above the south one (the dimples of a discocyte do not meet);
//! - **stomatocyte**: a fold (an invagination turned past the vertical).
//!
//! At the sphere (L = D) the near-sphere branches meet; within 1e-9 of L = D both prolate
//! and oblate are accepted.

use super::shoot::ProfileSample;
use super::solution::Branch;
use std::f64::consts::PI;

/// The geometry of a profile that the branch criteria read (module doc).
#[derive(Clone, Copy, Debug)]
pub struct ProfileShape {
    /// Axial extent z_max − z_min.
    pub length: f64,
    /// Equatorial diameter 2 ρ_max.
    pub diameter: f64,
    /// Largest and smallest tangent angle.
    pub psi_max: f64,
    /// Smallest tangent angle.
    pub psi_min: f64,
    /// Smallest sin ψ (negative: z decreases somewhere along the profile).
    pub sin_psi_min: f64,
    /// Interior local minima of ρ.
    pub necks: usize,
    /// ψ' at the south and north axis points.
    pub pole_curvature: [f64; 2],
    /// z of the south and north axis points.
    pub pole_z: [f64; 2],
}

/// The geometry of the profile `samples` (south to north axis point; at least 3 samples).
pub fn shape(samples: &[ProfileSample]) -> ProfileShape {
    let n = samples.len();
    let zmax = samples
        .iter()
        .map(|q| q.z)
        .fold(f64::NEG_INFINITY, f64::max);
    let zmin = samples.iter().map(|q| q.z).fold(f64::INFINITY, f64::min);
    let rmax = samples.iter().map(|q| q.rho).fold(0.0, f64::max);
    let psi_max = samples
        .iter()
        .map(|q| q.psi)
        .fold(f64::NEG_INFINITY, f64::max);
    let psi_min = samples.iter().map(|q| q.psi).fold(f64::INFINITY, f64::min);
    let sin_psi_min = samples
        .iter()
        .map(|q| q.psi.sin())
        .fold(f64::INFINITY, f64::min);
    // necks: a local minimum of ρ between two larger maxima, by more than the tolerance
    let tol = 1e-6 * 2.0 * rmax;
    let mut necks = 0;
    let mut peak = 0.0f64;
    let mut trough: Option<f64> = None;
    for q in samples {
        match trough {
            None => {
                if q.rho > peak {
                    peak = q.rho;
                } else if q.rho < peak - tol {
                    trough = Some(q.rho);
                }
            }
            Some(t) => {
                if q.rho < t {
                    trough = Some(q.rho);
                } else if q.rho > t + tol {
                    // risen again from a trough: a neck, once ρ climbs above it
                    necks += 1;
                    peak = q.rho;
                    trough = None;
                }
            }
        }
    }
    let curv = |a: &ProfileSample, b: &ProfileSample| (b.psi - a.psi) / (b.s - a.s);
    let (south, north) = if n >= 2 {
        (
            curv(&samples[0], &samples[1]),
            curv(&samples[n - 2], &samples[n - 1]),
        )
    } else {
        (f64::NAN, f64::NAN)
    };
    ProfileShape {
        length: zmax - zmin,
        diameter: 2.0 * rmax,
        psi_max,
        psi_min,
        sin_psi_min,
        necks,
        pole_curvature: [south, north],
        pole_z: [
            samples.first().map_or(f64::NAN, |q| q.z),
            samples.last().map_or(f64::NAN, |q| q.z),
        ],
    }
}

/// Checks that `samples` is a shape of branch `b` (criteria in the module doc): `Err` with
/// the criterion that fails, in words.
pub fn check(samples: &[ProfileSample], b: Branch) -> Result<(), String> {
    if samples.len() < 3 {
        return Err("the profile has too few samples to classify".into());
    }
    let g = shape(samples);
    let folded = g.psi_max > 1.5 * PI || g.psi_min < -0.5 * PI;
    let sphere_like = (g.length - g.diameter).abs() <= 1e-9 * g.diameter;
    let fail = |what: String| Err(format!("not a {} shape: {what}", name(b)));
    match b {
        Branch::Stomatocyte => {
            if !folded {
                return fail(format!(
                    "no invagination (ψ stays within [{:.4}, {:.4}] ⊂ [−π/2, 3π/2]; L = {:.4}, D = {:.4})",
                    g.psi_min, g.psi_max, g.length, g.diameter
                ));
            }
        }
        Branch::Prolate => {
            if folded || g.sin_psi_min < -1e-9 {
                return fail(format!(
                    "the profile folds back (ψ within [{:.4}, {:.4}])",
                    g.psi_min, g.psi_max
                ));
            }
            if g.length < g.diameter && !sphere_like {
                return fail(format!(
                    "flattened (axial extent {:.6} < diameter {:.6})",
                    g.length, g.diameter
                ));
            }
            if !(g.pole_curvature[0] > 0.0 && g.pole_curvature[1] > 0.0) {
                return fail(format!(
                    "a pole is not convex (ψ' = {:.4}, {:.4})",
                    g.pole_curvature[0], g.pole_curvature[1]
                ));
            }
            if g.necks > 1 {
                return fail(format!(
                    "{} necks (a prolate shape has at most one)",
                    g.necks
                ));
            }
        }
        Branch::Oblate => {
            if folded {
                return fail(format!(
                    "the profile folds past the vertical (ψ within [{:.4}, {:.4}])",
                    g.psi_min, g.psi_max
                ));
            }
            if g.diameter < g.length && !sphere_like {
                return fail(format!(
                    "elongated (diameter {:.6} < axial extent {:.6})",
                    g.diameter, g.length
                ));
            }
            if g.necks > 0 {
                return fail(format!("{} neck(s) (an oblate shape has none)", g.necks));
            }
            if g.pole_z[1] <= g.pole_z[0] {
                return fail(format!(
                    "the dimples meet (north axis point z = {:.6} ≤ south z = {:.6})",
                    g.pole_z[1], g.pole_z[0]
                ));
            }
        }
    }
    Ok(())
}

/// The branch the profile `samples` is a shape of ([`check`]): stomatocyte, prolate or
/// oblate, tried in that order; None if none fits.
pub fn classify(samples: &[ProfileSample]) -> Option<Branch> {
    [Branch::Stomatocyte, Branch::Prolate, Branch::Oblate]
        .into_iter()
        .find(|&b| check(samples, b).is_ok())
}

fn name(b: Branch) -> &'static str {
    match b {
        Branch::Prolate => "prolate",
        Branch::Oblate => "oblate",
        Branch::Stomatocyte => "stomatocyte",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The profile of the spheroid with semi-axes (b, b, c), south to north.
    fn spheroid(b: f64, c: f64) -> Vec<ProfileSample> {
        let n = 400;
        let mut out: Vec<ProfileSample> = Vec::new();
        let mut s = 0.0;
        for i in 0..=n {
            let t = PI * i as f64 / n as f64;
            let (rho, z) = (b * t.sin(), -c * t.cos());
            // tangent (b cos t, c sin t)
            let psi = (c * t.sin()).atan2(b * t.cos());
            if let Some(q) = out.last() {
                s += (rho - q.rho).hypot(z - q.z);
            }
            out.push(ProfileSample {
                s,
                rho,
                z,
                psi: if i == n { PI } else { psi },
                u: 0.0,
                contact: false,
                momenta: None,
            });
        }
        out
    }

    #[test]
    fn spheroids_are_classified_by_their_aspect() {
        let pro = spheroid(0.8, 1.3);
        let obl = spheroid(1.2, 0.7);
        assert!(check(&pro, Branch::Prolate).is_ok());
        assert!(check(&pro, Branch::Oblate).is_err());
        assert!(check(&obl, Branch::Oblate).is_ok());
        assert!(check(&obl, Branch::Prolate).is_err());
        for p in [&pro, &obl] {
            let e = check(p, Branch::Stomatocyte).unwrap_err();
            assert!(e.contains("no invagination"), "{e}");
        }
        // the sphere is both near-sphere branches
        let sph = spheroid(1.0, 1.0);
        assert!(check(&sph, Branch::Prolate).is_ok() && check(&sph, Branch::Oblate).is_ok());
    }
}
