//! Method (ii): equilibrium shapes on Loop-subdivision surfaces by true constrained
//! minimisation (DESIGN.md §3, layer 4).
//!
//! - [`relax()`]/[`Relaxer`]: free vesicles at fixed area (and optionally volume) in a field,
//!   by an augmented Lagrangian ([`augmented`]) with Newton inner iterations on the exact
//!   sparse Hessian.
//! - [`start`]: starting shapes (sphere, spheroid, revolved axisymmetric profile).
//!
//! No I/O here: progress goes to an optional observer closure.

pub mod augmented;
mod linalg;
pub mod relax;
pub mod start;

pub use augmented::{AugmentedLagrangian, Quantity};
pub use relax::{lumped_areas, relax, rigid_modes, Motion, Progress, RelaxOptions, Relaxed, Relaxer};
