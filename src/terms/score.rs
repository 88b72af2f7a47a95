//! Scoring a control mesh as it is (no solving): the quantities of `flexovesicle energy`.

use super::{energy, Area, Bending, Flexo, Term, Volume};
use crate::error::{Error, Result};
use crate::surface::mesh::dot;
use crate::surface::{limit_positions, Discretization, Mesh, QuadratureSpec, Rule, Warning};
use std::f64::consts::PI;

/// Energy report of a limit surface, serialised with the keys of docs/conventions.md §5
/// (`energy --json`). Energies in units of κ, lengths in container radii.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EnergyReport {
    /// Reduced area a = A / 4π.
    pub area: f64,
    /// Reduced volume v = V / (4π/3).
    pub volume: f64,
    /// Area A = ∫ dA.
    pub area_abs: f64,
    /// Volume V = (1/3)∫ x·n dA.
    pub volume_abs: f64,
    /// ∫ 2H² dA.
    pub bending: f64,
    /// ∫ (e/2)((f·n)² − 1) dA.
    pub flexo: f64,
    /// bending + flexo.
    pub energy: f64,
    /// ∫ K dA (4π for any closed genus-0 surface, up to quadrature error).
    pub gaussian_curvature_integral: f64,
    /// Largest |x| over the limit surface, sampled at the vertex limit points and 25 points
    /// per face.
    pub max_radius: f64,
    /// Warnings about the mesh (not serialised).
    #[serde(skip)]
    pub warnings: Vec<Warning>,
}

/// Scores the limit surface of `mesh` with control points `positions` (`#V × 3`) for
/// field `e` along `field_dir` (normalised here), with the default quadrature.
pub fn score_mesh(
    mesh: &Mesh,
    positions: &[[f64; 3]],
    field: f64,
    field_dir: [f64; 3],
) -> Result<EnergyReport> {
    score_mesh_with(
        mesh,
        positions,
        field,
        field_dir,
        &QuadratureSpec::default(),
    )
}

/// [`score_mesh`] with a given quadrature.
pub fn score_mesh_with(
    mesh: &Mesh,
    positions: &[[f64; 3]],
    field: f64,
    field_dir: [f64; 3],
    spec: &QuadratureSpec,
) -> Result<EnergyReport> {
    if !field.is_finite() {
        return Err(Error::InvalidParameter {
            name: "field",
            value: field,
            allowed: "must be a finite number".into(),
        });
    }
    let r = dot(field_dir, field_dir).sqrt();
    if !(r.is_finite() && r > 0.0) {
        return Err(Error::InvalidParameter {
            name: "field-dir",
            value: r,
            allowed: "the field direction must be a finite non-zero vector".into(),
        });
    }
    mesh.check_positions(positions)?;
    let disc = Discretization::new(mesh, spec)?;
    let flexo_t = Flexo::new(field, field_dir);
    let one = |t: &dyn Term| energy(&disc, positions, &[t]);
    let area_abs = one(&Area)?;
    let volume_abs = one(&Volume)?;
    let bending = one(&Bending)?;
    let flexo = one(&flexo_t)?;
    let mut gauss = 0.0;
    disc.for_each_geometry(positions, |_, w, g| gauss += w * g.jacobian * g.k);
    let sampling = Discretization::new(
        mesh,
        &QuadratureSpec {
            rule: Rule::collapsed_gauss(5),
            extraordinary_depth: 0,
            singular_depth: 0,
        },
    )?;
    let mut max_r: f64 = limit_positions(mesh, positions)
        .iter()
        .map(|p| dot(*p, *p))
        .fold(0.0, f64::max);
    sampling.for_each_geometry(positions, |_, _, g| max_r = max_r.max(dot(g.x, g.x)));
    Ok(EnergyReport {
        area: area_abs / (4.0 * PI),
        volume: volume_abs / (4.0 * PI / 3.0),
        area_abs,
        volume_abs,
        bending,
        flexo,
        energy: bending + flexo,
        gaussian_curvature_integral: gauss,
        max_radius: max_r.sqrt(),
        warnings: disc.warnings().to_vec(),
    })
}
