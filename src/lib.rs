//! # flexovesicle
//!
//! Equilibrium shapes of fluid lipid-membrane vesicles confined in a rigid unit sphere and
//! polarised by a uniform electric field (flexoelectricity), after Abtahi, Bouzar,
//! Saidi-Amroun & Müller, "Flexoelectric fluid membrane vesicles in spherical confinement".
//!
//! Energy (units of κ, lengths in container radii; DESIGN.md §1):
//! `E = ∫ [2H² + (e/2)((f·n)² − 1)] dA` at fixed reduced area `a = A/4π` and volume
//! `v = V/(4π/3)`.
//!
//! Layers, from the ground up (a layer imports only layers below it):
//! 1. [`model`], [`error`]: parameters, validation, conventions.
//! 2. `axisym`: method (i), the Hamiltonian shape equations with shooting and
//!    continuation; [`surface`]: Loop subdivision limit surfaces.
//! 3. [`terms`]: energy terms with exact gradients and Hessians, and their assembly.
//! 4. `solve`, `io` ([`meshio`]: OFF / OBJ / PLY), `render`.
//! 5. The binaries: the CLI (`src/main.rs`) and the validation report
//!    (`src/bin/flexovesicle-validate/`: runs the studies, writes the report, runs git).
#![warn(missing_docs)]

pub mod axisym;
pub mod error;
pub mod io;
pub mod model;
pub mod pipeline;
#[cfg(feature = "render")]
pub mod render;
pub mod solve;

pub use error::{Error, Result};
pub mod meshio;
pub mod surface;
pub mod terms;
pub mod vec3;
