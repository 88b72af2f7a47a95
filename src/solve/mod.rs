//! Layer 4: solvers of method (ii).
pub mod container;
