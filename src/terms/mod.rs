//! Energy terms (docs/conventions.md §3, layer 3): one file per term, one generic assembly.
//!
//! Every term is an integral over the limit surface of a pointwise integrand of the local
//! jet `q = (x, a₁, a₂, a₁₁, a₁₂, a₂₂)` (18 variables, see [`dual`]):
//! `E = Σ_faces Σ_quad w_q W(q(s_q))`, where `W` includes the area element `|a₁ × a₂|`.
//! Since `q = Σ_j N_j(s) x_j` is linear in the face's stencil control points `x_j`, the
//! stencil gradient and Hessian follow exactly from the integrand's by the chain rule
//! (`∂E/∂x_j = Σ_slot N_{j,slot} ∂W/∂q_slot`, `∂²E/∂x_i∂x_j = Σ N_{i,s} N_{j,t} ∂²W/∂q_s∂q_t`).
//! The integrand derivatives are exact (hand-derived invariants + product and chain rules).
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas (i, j, c, slot)

pub mod area;
pub mod assembly;
pub mod bending;
pub mod dual;
pub mod flexo;
pub mod score;
pub mod volume;

pub use area::Area;
pub use assembly::{
    energy, energy_gradient, energy_gradient_split, energy_split, hessian, hessian_vector_product,
    local, HessianPattern, Local, Order,
};
pub use bending::Bending;
pub use dual::{Dual, MetricDet, PointGeom, D1, D2};
pub use flexo::Flexo;
pub use score::{score_mesh, score_mesh_checked, score_mesh_with, EnergyReport, Validity};
pub use volume::Volume;

/// A generic (non-degenerate, non-symmetric) point jet (x, a₁, a₂, a₁₁, a₁₂, a₂₂) for the
/// terms' oracle tests.
#[cfg(test)]
pub(crate) fn test_jet() -> crate::surface::geometry::Jet {
    [
        [0.3, -0.2, 0.9],
        [0.8, 0.1, -0.3],
        [-0.2, 0.7, 0.25],
        [0.4, -0.6, 0.2],
        [-0.1, 0.3, 0.5],
        [0.2, 0.2, -0.7],
    ]
}

use crate::surface::loop_basis::SLOTS;
use crate::surface::Jet;

/// An energy term: the integrand `W(q)` per unit parameter area (area element included),
/// with value, gradient and Hessian in the 18 jet variables.
pub trait Term: Sync + Send {
    /// Name used in reports.
    fn name(&self) -> &'static str;
    /// `W(q)`.
    fn value(&self, jet: &Jet) -> f64;
    /// `W(q)` and `∂W/∂q`.
    fn d1(&self, jet: &Jet) -> D1 {
        let mut d = D1 {
            v: 0.0,
            g: [0.0; dual::NV],
        };
        self.add_d1(jet, 1.0, &mut d);
        d
    }
    /// `W(q)`, `∂W/∂q` and `∂²W/∂q²`.
    fn d2(&self, jet: &Jet) -> D2;
    /// Adds `w·W` and `w·∂W/∂q` into `acc`.
    fn add_d1(&self, jet: &Jet, w: f64, acc: &mut D1) {
        self.add_d1_at(jet, &PointGeom::new(jet), w, acc);
    }
    /// [`Term::add_d1`] with the point's shared geometry `geom` (= `PointGeom::new(jet)`)
    /// already computed by the caller (the assembly computes it once per point for all
    /// terms): the one first-order method a term implements.
    fn add_d1_at(&self, jet: &Jet, geom: &PointGeom, w: f64, acc: &mut D1);
    /// The jet slots (x, a₁, a₂, a₁₁, a₁₂, a₂₂) that `W` depends on: the assembly computes
    /// only the slots some term needs (a term must not read the others).
    fn slots(&self) -> [bool; SLOTS] {
        [true; SLOTS]
    }
    /// Adds `w·W`, `w·∂W/∂q`, `w·∂²W/∂q²` into `acc` (override to avoid the temporary).
    fn add_d2(&self, jet: &Jet, w: f64, acc: &mut D2) {
        let d = self.d2(jet);
        acc.v += w * d.v;
        for i in 0..dual::NV {
            acc.g[i] += w * d.g[i];
            for j in 0..dual::NV {
                acc.h[i][j] += w * d.h[i][j];
            }
        }
    }
}

/// A term multiplied by a constant: `c · E_term` (for multipliers and penalties).
pub struct Scaled<'a> {
    /// The term.
    pub term: &'a dyn Term,
    /// The factor c.
    pub factor: f64,
}

impl Term for Scaled<'_> {
    fn name(&self) -> &'static str {
        self.term.name()
    }
    fn value(&self, jet: &Jet) -> f64 {
        self.factor * self.term.value(jet)
    }
    fn d2(&self, jet: &Jet) -> D2 {
        let d = self.term.d2(jet);
        d.compose(self.factor * d.v, self.factor, 0.0)
    }
    fn add_d1_at(&self, jet: &Jet, geom: &PointGeom, w: f64, acc: &mut D1) {
        self.term.add_d1_at(jet, geom, w * self.factor, acc);
    }
    fn add_d2(&self, jet: &Jet, w: f64, acc: &mut D2) {
        self.term.add_d2(jet, w * self.factor, acc);
    }
    fn slots(&self) -> [bool; SLOTS] {
        self.term.slots()
    }
}

/// `s = |a₁ × a₂|² = g₁₁g₂₂ − g₁₂²` (Lagrange's identity), and `(g₁₁, g₁₂, g₂₂)`.
pub(crate) fn metric_det<T: Dual>(jet: &Jet) -> (T, T, T, T) {
    let g11 = T::dot(jet, 1, 1);
    let g12 = T::dot(jet, 1, 2);
    let g22 = T::dot(jet, 2, 2);
    let s = g11.mul(&g22).lin(1.0, &g12.mul(&g12), -1.0);
    (s, g11, g12, g22)
}
