//! Loop subdivision surfaces: connectivity, basis functions, quadrature and limit-surface
//! geometry (docs/conventions.md §3, layer 2). Nothing here knows about energies.
//!
//! References: C. Loop, *Smooth subdivision surfaces based on triangles* (1987);
//! J. Stam, *Evaluation of Loop subdivision surfaces* (1998); F. Cirak, M. Ortiz &
//! P. Schröder, *Subdivision surfaces: a new paradigm for thin-shell finite-element
//! analysis*, IJNME 47 (2000).
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas (i, j, c, slot)

pub mod geometry;
pub mod icosphere;
pub mod intersect;
pub mod loop_basis;
pub mod mesh;
pub mod proximity;
pub mod quadrature;
pub mod symmetry;

pub use geometry::{point_geometry, Discretization, Jet, PointGeometry, QuadratureSpec, Warning};
pub use icosphere::{icosphere, pinched_sphere, refined_sphere};
pub use intersect::self_intersections;
pub use loop_basis::{
    face_basis, face_basis_by_subdivision, fit_limit_positions, limit_normals,
    limit_position_matrix, limit_position_stencil, limit_position_weights, limit_positions,
    loop_subdivide,
};
pub use mesh::Mesh;
pub use quadrature::Rule;
pub use symmetry::{symmetry, MirrorCount, Symmetry, SymmetryOptions};
