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
    /// Whether the surface is a valid state (inside the container, not crossing itself):
    /// filled by [`score_mesh_checked`], serialised inline; `None` from [`score_mesh`].
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub validity: Option<Validity>,
    /// Warnings about the mesh (not serialised).
    #[serde(skip)]
    pub warnings: Vec<Warning>,
}

/// How far beyond the unit sphere a limit point may lie and still count as inside: the
/// default wall tolerance of method (ii) (`RelaxOptions::wall_tolerance`), to which a
/// converged confined state holds its vertex limit points.
pub const WALL_TOLERANCE: f64 = 1e-9;

/// The validity of a scored surface (keys of `energy --json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Validity {
    /// Scored against the unit container (false: `--free`, the container is not checked).
    pub confined: bool,
    /// Vertex limit points with |x| > 1 + [`WALL_TOLERANCE`]: the points at which method
    /// (ii) constrains the surface to the container (None when free).
    pub outside_vertices: Option<usize>,
    /// Points of the finer sampling (vertex limit points and 25 per face, as
    /// `max_radius`) with |x| > 1 + [`WALL_TOLERANCE`] (None when free). Between vertices
    /// the limit surface of a state touching the wall bulges out by O(h⁴), a discretisation
    /// error of the container constraint: these alone do not make the state invalid.
    pub outside_samples: Option<usize>,
    /// Crossing face pairs of the surface (`surface::self_intersections`).
    pub self_intersections: usize,
    /// No self-intersection, and when confined no vertex limit point outside.
    pub valid: bool,
}

/// [`score_mesh`] with the [`Validity`] of the surface: against the unit container when
/// `confined`, and for self-intersection.
pub fn score_mesh_checked(
    mesh: &Mesh,
    positions: &[[f64; 3]],
    field: f64,
    field_dir: [f64; 3],
    confined: bool,
) -> Result<EnergyReport> {
    let mut r = score_mesh(mesh, positions, field, field_dir)?;
    let limit = 1.0 + WALL_TOLERANCE;
    let (outside_vertices, outside_samples) = if confined {
        let lim = limit_positions(mesh, positions);
        let ov = lim.iter().filter(|p| dot(**p, **p).sqrt() > limit).count();
        let sampling = sampling(mesh)?;
        let mut os = ov;
        sampling.for_each_geometry(positions, |_, _, g| {
            if dot(g.x, g.x).sqrt() > limit {
                os += 1;
            }
        });
        (Some(ov), Some(os))
    } else {
        (None, None)
    };
    let self_intersections = crate::surface::self_intersections(mesh, positions)?.len();
    r.validity = Some(Validity {
        confined,
        outside_vertices,
        outside_samples,
        self_intersections,
        valid: self_intersections == 0 && outside_vertices.unwrap_or(0) == 0,
    });
    Ok(r)
}

/// The sampling of `max_radius`: 25 points per face (collapsed Gauss 5), no refinement.
fn sampling(mesh: &Mesh) -> Result<Discretization> {
    Discretization::new(
        mesh,
        &QuadratureSpec {
            rule: Rule::collapsed_gauss(5),
            extraordinary_depth: 0,
            singular_depth: 0,
        },
    )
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
    let sampling = sampling(mesh)?;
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
        validity: None,
        warnings: disc.warnings().to_vec(),
    })
}
