//! The model shared by both methods (docs/conventions.md §1).
//!
//! Energy, in units of the bending rigidity κ, lengths in container radii R:
//!
//! ```text
//! E = ∫ [ 2H² + (e/2)((f·n)² − 1) ] dA          (paper, Eq. 4)
//! ```
//!
//! with H = +1/r on a sphere of radius r (outward normal), f the unit field direction and
//! e = E_ext² R² / (D κ) (paper, Eq. 5), which may be negative. Constraints: reduced area
//! a = A/4π and reduced volume v = V/(4π/3). Stationarity is δE + σ δA + P δV = 0, so that
//! ∂E*/∂a = −4πσ, ∂E*/∂v = −(4π/3)P and ∂E*/∂e = ½∫((f·n)² − 1) dA.

use crate::error::{Error, Result};
use std::f64::consts::PI;

/// Relative slack allowed on the isoperimetric bound v ≤ a^{3/2}, so that the round sphere
/// (equality) is accepted despite rounding in the user's decimal input.
pub const ISOPERIMETRIC_SLACK: f64 = 1e-12;

/// Largest field |e| accepted. The paper's cases reach |e| = 100. Measured (release, this
/// machine): method (i) at (1.2, 0.8) converges up to e ≈ 30 and ends `stalled` /
/// `not_found` at |e| = 50–200 in 14–28 s, but runs past 150 s at |e| = 500 and 1000; the
/// field's length scale 1/√|e| (0.07 at 200) is then already the edge length of a level-4
/// mesh. Larger |e| is refused rather than left to run for minutes.
pub const MAX_FIELD: f64 = 200.0;

/// Whether the vesicle is confined in the unit sphere.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Confinement {
    /// Inside the rigid unit sphere (non-adhesive).
    Confined,
    /// No container (a, v still measured relative to the unit sphere).
    Free,
}

/// Validated physical parameters of one equilibrium problem.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Params {
    /// Reduced area a = A / 4π (> 0).
    pub area: f64,
    /// Reduced volume v = V / (4π/3) (> 0, ≤ a^{3/2}; ≤ 1 when confined). `None`: free
    /// volume (only meaningful for free vesicles).
    pub volume: Option<f64>,
    /// Field parameter e (any finite value; the sign matters, the direction's sign not).
    pub field: f64,
    /// Unit field direction f.
    pub field_dir: [f64; 3],
    /// Confined or free.
    pub confinement: Confinement,
}

fn finite(name: &'static str, x: f64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::InvalidParameter {
            name,
            value: x,
            allowed: "must be a finite number".into(),
        })
    }
}

impl Params {
    /// Validates and builds the parameters (field direction +z).
    ///
    /// Rejects: non-finite numbers; a ≤ 0; v ≤ 0; v > a^{3/2} (no closed surface of that area
    /// encloses that volume); when confined, v > 1 (does not fit) and v = 1 with a > 1 (the
    /// only shape of volume 1 in the unit ball is the unit sphere, of area 1).
    pub fn new(
        area: f64,
        volume: Option<f64>,
        field: f64,
        confinement: Confinement,
    ) -> Result<Self> {
        Self::with_direction(area, volume, field, [0.0, 0.0, 1.0], confinement)
    }

    /// As [`Params::new`] with a field direction (normalised here; must be non-zero).
    pub fn with_direction(
        area: f64,
        volume: Option<f64>,
        field: f64,
        field_dir: [f64; 3],
        confinement: Confinement,
    ) -> Result<Self> {
        let area = finite("area", area)?;
        let field = finite("field", field)?;
        if field.abs() > MAX_FIELD {
            return Err(Error::InvalidParameter {
                name: "field",
                value: field,
                allowed: format!(
                    "|e| ≤ {MAX_FIELD} (the paper reaches |e| = 100; beyond {MAX_FIELD} the solvers do not resolve the field's length scale 1/√|e|)"
                ),
            });
        }
        if area <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "area",
                value: area,
                allowed: "the reduced area a = A/4π must be > 0".into(),
            });
        }
        for (i, c) in field_dir.iter().enumerate() {
            finite(["field-dir x", "field-dir y", "field-dir z"][i], *c)?;
        }
        let norm = (field_dir[0].powi(2) + field_dir[1].powi(2) + field_dir[2].powi(2)).sqrt();
        if norm == 0.0 || !norm.is_finite() {
            return Err(Error::InvalidParameter {
                name: "field-dir",
                value: norm,
                allowed: "the field direction must be a non-zero vector".into(),
            });
        }
        let field_dir = [
            field_dir[0] / norm,
            field_dir[1] / norm,
            field_dir[2] / norm,
        ];
        if let Some(v) = volume {
            let v = finite("volume", v)?;
            if v <= 0.0 {
                return Err(Error::InvalidParameter {
                    name: "volume",
                    value: v,
                    allowed: "the reduced volume v = V/(4π/3) must be > 0".into(),
                });
            }
            let vmax = area.powf(1.5);
            // In the container both v ≤ 1 and v ≤ a^{3/2} hold; the message quotes the one
            // that binds (the container's for a ≥ 1).
            if confinement == Confinement::Confined && v > 1.0 && vmax >= 1.0 {
                return Err(Error::InvalidParameter {
                    name: "volume",
                    value: v,
                    allowed:
                        "a confined vesicle needs v ≤ 1 (it must fit in the unit-sphere container)"
                            .into(),
                });
            }
            if v > vmax * (1.0 + ISOPERIMETRIC_SLACK) {
                return Err(Error::InvalidParameter {
                    name: "volume",
                    value: v,
                    allowed: format!(
                        "must be ≤ a^(3/2) = {vmax:.12} for area a = {area} (isoperimetric inequality: no closed surface of that area encloses more)"
                    ),
                });
            }
            if confinement == Confinement::Confined {
                if v > 1.0 {
                    return Err(Error::InvalidParameter {
                        name: "volume",
                        value: v,
                        allowed: "a confined vesicle needs v ≤ 1 (it must fit in the unit-sphere container)".into(),
                    });
                }
                if v == 1.0 && area > 1.0 {
                    return Err(Error::Infeasible(format!(
                        "volume v = 1 with area a = {area} > 1: the only closed surface of volume 1 in the unit ball is the unit sphere (a = 1); use v < 1"
                    )));
                }
            }
        } else if confinement == Confinement::Confined {
            return Err(Error::Infeasible(
                "a confined vesicle needs a volume (--volume)".into(),
            ));
        }
        Ok(Params {
            area,
            volume,
            field,
            field_dir,
            confinement,
        })
    }

    /// Absolute area A = 4π a.
    pub fn area_abs(&self) -> f64 {
        4.0 * PI * self.area
    }

    /// Absolute volume V = (4π/3) v, if constrained.
    pub fn volume_abs(&self) -> Option<f64> {
        self.volume.map(|v| 4.0 * PI / 3.0 * v)
    }

    /// Reduced volume of the free problem, v_red = v / a^{3/2} (scale-free).
    pub fn reduced_volume(&self) -> Option<f64> {
        self.volume.map(|v| v / self.area.powf(1.5))
    }

    /// The scale-free field of a free vesicle, e·a.
    pub fn field_area(&self) -> f64 {
        self.field * self.area
    }
}

/// Energy density u = 2H² + (e/2)((f·n)² − 1) (docs/conventions.md §1), in units of κ/R².
///
/// `h` is the mean curvature, `fn_dot` = f·n.
#[inline]
pub fn energy_density(h: f64, fn_dot: f64, e: f64) -> f64 {
    2.0 * h * h + 0.5 * e * (fn_dot * fn_dot - 1.0)
}

/// Energy of a round sphere of radius r in a field e: 8π − (4π/3) e r² (bending is scale
/// invariant; ∫((f·n)² − 1) dA = 4πr²(1/3 − 1)).
pub fn sphere_energy(r: f64, e: f64) -> f64 {
    8.0 * PI - 4.0 * PI / 3.0 * e * r * r
}

/// How a computation ended. Only [`Status::Converged`] is a valid equilibrium.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// All residuals below tolerance and the state is physically valid.
    Converged,
    /// The iteration limit was reached before the residuals fell below tolerance.
    MaxIterations,
    /// Newton / the optimiser stalled (no decrease possible) above tolerance.
    Stalled,
    /// Converged, but the wall would have to pull (negative reaction) somewhere.
    NegativeReaction,
    /// Converged, but the shape leaves the container.
    OutsideContainer,
    /// Converged, but the profile crosses itself.
    SelfIntersecting,
    /// Converged, but distinct parts of the membrane come closer than the gap d (the
    /// bilayer thickness; docs/conventions.md §7) without a self-contact zone holding them
    /// at d.
    SelfContact,
    /// The requested contact family has no solution here (e.g. past its fold).
    NoSolutionOnBranch,
    /// No stationary state was found to report (or, for method (i), none of the free branch
    /// asked for: the state found is not a shape of that branch; for method (ii), no start
    /// shape).
    NotFound,
    /// Numerical breakdown (non-finite values, singular system).
    NumericalError,
}

impl Status {
    /// True for a converged and physically valid state.
    pub fn is_valid(self) -> bool {
        self == Status::Converged
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_parameters_with_named_values() {
        let c = Confinement::Confined;
        for (a, v) in [
            (0.0, 0.5),
            (-1.0, 0.5),
            (1.2, 0.0),
            (1.2, -0.1),
            (1.2, 1.1),
            (1.2, 1.0),
            (1.0, 1.01),
            (0.5, 0.4),
            (f64::NAN, 0.5),
            (1.2, f64::INFINITY),
        ] {
            let err = Params::new(a, Some(v), 0.0, c).unwrap_err().to_string();
            assert!(!err.is_empty(), "{a} {v}");
        }
        let err = Params::new(0.5, Some(0.4), 0.0, c).unwrap_err().to_string();
        assert!(err.contains("a^(3/2)"), "{err}");
        assert!(Params::new(1.2, Some(0.8), f64::NAN, c).is_err());
        assert!(Params::new(1.0, Some(1.0), 3.0, c).is_ok());
        assert!(Params::new(1.2, Some(0.8), -10.0, c).is_ok());
        // free vesicles may exceed the container
        assert!(Params::new(2.0, Some(1.5), 0.0, Confinement::Free).is_ok());
        assert!(Params::new(1.2, None, 0.0, Confinement::Confined).is_err());
        // the bound that binds is quoted: the container's v ≤ 1 at a = 1.2 confined, the
        // isoperimetric v ≤ a^(3/2) free and at a < 1
        let err = Params::new(1.2, Some(1.5), 0.0, c).unwrap_err().to_string();
        assert!(err.contains("v ≤ 1") && !err.contains("a^(3/2)"), "{err}");
        let err = Params::new(1.2, Some(1.5), 0.0, Confinement::Free)
            .unwrap_err()
            .to_string();
        assert!(err.contains("a^(3/2)"), "{err}");
        let err = Params::new(0.9, Some(0.95), 0.0, c)
            .unwrap_err()
            .to_string();
        assert!(err.contains("a^(3/2)"), "{err}");
        // the field is bounded
        assert!(Params::new(1.2, Some(0.8), MAX_FIELD, c).is_ok());
        assert!(Params::new(1.2, Some(0.8), -MAX_FIELD, c).is_ok());
        for e in [MAX_FIELD * 1.0001, -1e300, 1e300] {
            let err = Params::new(1.2, Some(0.8), e, c).unwrap_err().to_string();
            assert!(err.contains("|e| ≤ 200"), "{err}");
        }
    }

    #[test]
    fn sphere_energy_limits() {
        assert!((sphere_energy(1.0, 0.0) - 8.0 * PI).abs() < 1e-14);
        assert!((sphere_energy(1.0, 3.0) - (8.0 * PI - 4.0 * PI)).abs() < 1e-13);
        assert_eq!(energy_density(1.0, 1.0, 5.0), 2.0);
    }
}
