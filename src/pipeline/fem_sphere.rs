//! Method (ii) at the sphere (reduced volume v = a^{3/2}; confined a = v = 1): the sphere
//! is the only shape with the given area and volume, and there the constraint gradients
//! are parallel, so the discrete area and volume constraints are degenerate (the augmented
//! Lagrangian stalls with σ, P drifting: at level 3, a = v = 1 confined, σ = −3944).
//! The answer is the Loop sphere of reduced area a — the icosphere control mesh of the
//! level with its limit points on the sphere of radius √a (`solve::start::sphere`) —
//! scored as it is, not relaxed: energy parts, area and volume by the mesh's quadrature
//! (their differences from 8π − (4π/3)e a and from v are the discretisation error), σ and
//! P the documented choice of `axisym::sphere::sphere_multipliers` (not unique; the JSON
//! says so with `multipliers_unique: false`), the residual null (no discrete equilibrium
//! was solved for), status converged.

use super::problem::FemMethod;
use super::solution::{Detail, FemDetail, MethodKind, Reason, Solution};
use crate::axisym::sphere::sphere_multipliers;
use crate::error::Result;
use crate::model::{Params, Status};
use crate::solve::{self, RelaxReason, Relaxed};

/// The sphere at `params` by method (ii) at `m.level` (module doc).
pub(super) fn sphere_solution(params: &Params, m: &FemMethod) -> Result<Solution> {
    let (mesh, x) = solve::start::sphere(m.level, params.area)?;
    let sc = crate::terms::score_mesh(&mesh, &x, params.field, params.field_dir)?;
    let (sigma, pressure, _) = sphere_multipliers(params);
    let v = params.volume.unwrap_or(sc.volume);
    let r = Relaxed {
        positions: x,
        energy: sc.energy,
        bending: sc.bending,
        flexo: sc.flexo,
        area: sc.area,
        volume: sc.volume,
        sigma,
        pressure,
        residual: f64::NAN,
        tangential_residual: f64::NAN,
        motion: m.newton.motion,
        area_error: (sc.area - params.area).abs() / params.area,
        volume_error: Some((sc.volume - v).abs() / v),
        iterations: 0,
        outer_iterations: 0,
        factorizations: 0,
        contact: None,
        warmup: None,
        self_intersections: 0,
        self_contact: None,
        self_gap: None,
        self_violation: None,
        self_rows: Vec::new(),
        status: Status::Converged,
        reason: RelaxReason::Converged,
    };
    // the Relaxed above carries σ, P and no contact: its summary has no wall
    let state = super::fem::relaxed_summary(&r);
    Ok(Solution {
        method: MethodKind::Fem,
        params: *params,
        status: Status::Converged,
        reason: Reason::Converged,
        state: Some(state),
        detail: Detail::Fem(Box::new(FemDetail {
            mesh,
            relaxed: r,
            eigenvalues: None,
            ramp: Vec::new(),
            gap: m.gap,
            gap_min: None,
            symmetry: None,
            stability_index: None,
            equilibria: Vec::new(),
            path: Vec::new(),
            path_start: None,
        })),
        timings: Default::default(),
    })
}
