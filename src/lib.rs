//! # flexovesicle
//!
//! Equilibrium shapes of fluid lipid-membrane vesicles confined in a rigid unit sphere and
//! polarised by a uniform electric field (flexoelectricity), after Abtahi, Bouzar,
//! Saidi-Amroun & Müller, "Flexoelectric fluid membrane vesicles in spherical confinement".
//!
//! Energy (units of κ, lengths in container radii; docs/conventions.md §1):
//! `E = ∫ [2H² + (e/2)((f·n)² − 1)] dA` at fixed reduced area `a = A/4π` and volume
//! `v = V/(4π/3)`.
//!
//! Start at [`pipeline`]: a [`pipeline::Problem`] (parameters, method and its options,
//! start, container) → [`pipeline::solve`] → a [`pipeline::Solution`] (energy parts, σ, P,
//! wall summary, status and typed reason, the method's detail); [`pipeline::report`] is its
//! JSON. `Err` means bad input; how a solve ended is the solution's status.
//!
//! Layers, from the ground up (a layer imports only layers below it):
//! 1. [`model`], [`error`]: parameters, validation, conventions.
//! 2. `axisym`: method (i), the Hamiltonian shape equations with shooting and
//!    continuation; [`surface`]: Loop subdivision limit surfaces.
//! 3. [`terms`]: energy terms with exact gradients and Hessians, and their assembly.
//! 4. `solve`, `io` ([`meshio`]: OFF / OBJ / PLY), `render`.
//! 5. [`pipeline`] (problem → solve → solution, the JSON report, the files of a run).
//! 6. The binaries: the CLI (`src/main.rs`) and the validation report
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
pub mod sweep;
pub mod terms;
pub mod timing;
pub mod vec3;
