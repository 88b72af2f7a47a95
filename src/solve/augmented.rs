//! The augmented Lagrangian of the constrained shape problem (docs/conventions.md §1, §3).
//!
//! With the energy `E(x) = ∫ 2H² dA + ∫ (e/2)((f·n)² − 1) dA` of the control points `x`
//! (`3#V`, ordered `x₀, y₀, z₀, x₁, …`) and the constraints written relative to their targets,
//! `c_A = (A(x) − Ā)/Ā`, `c_V = (V(x) − V̄)/V̄` (V optional), the augmented Lagrangian is
//!
//! ```text
//! Φ(x; ν, ρ) = E(x) + Σ_k ν_k c_k(x) + (ρ/2) Σ_k c_k(x)²,
//! ∇Φ  = ∇E + Σ_k μ_k ∇Q_k,          μ_k = (ν_k + ρ c_k)/Q̄_k,
//! ∇²Φ = ∇²E + Σ_k μ_k ∇²Q_k + ρ Σ_k ∇c_k ∇c_kᵀ,
//! ```
//!
//! `Q_k ∈ {A, V}`. The sparse part `∇²E + Σ μ_k ∇²Q_k` is assembled by
//! [`crate::terms::hessian`]; the dense rank-`m` part is kept as the columns `∇c_k`
//! (applied by the Sherman–Morrison–Woodbury identity in the Newton solve). At a stationary
//! point with `c = 0`, `∇E + μ_A ∇A + μ_V ∇V = 0`: `μ_A = σ`, `μ_V = P` with the signs of
//! docs/conventions.md §1 (`δE + σ δA + P δV = 0`).

use crate::error::Result;
use crate::solve::self_term::{SelfEval, SelfTerm};
use crate::surface::Discretization;
use crate::terms::{
    energy, energy_gradient, energy_gradient_split, energy_split, hessian, Area, Bending, Flexo,
    HessianPattern, Scaled, Term, Volume,
};
use faer::sparse::SparseColMat;

/// A constrained global quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Area `A = ∫ dA`.
    Area,
    /// Volume `V = (1/3)∫ x·n dA`.
    Volume,
}

impl Quantity {
    fn term(self) -> &'static dyn Term {
        match self {
            Quantity::Area => &Area,
            Quantity::Volume => &Volume,
        }
    }
}

/// Everything first-order at one point: energy, constraint values and their gradients.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// `E` (bending + flexo).
    pub energy: f64,
    /// `∇E` (`3#V`).
    pub energy_gradient: Vec<f64>,
    /// `Q_k` (absolute area, volume).
    pub values: Vec<f64>,
    /// `∇Q_k` (`3#V` each).
    pub gradients: Vec<Vec<f64>>,
    /// The self-contact term at this point (None without one).
    pub self_contact: Option<SelfEval>,
}

/// The augmented Lagrangian `Φ(x; ν, ρ)` of the module documentation.
#[derive(Debug, Clone)]
pub struct AugmentedLagrangian<'a> {
    disc: &'a Discretization,
    flexo: Flexo,
    /// Constrained quantities and their (absolute) targets `Q̄_k > 0`.
    pub constraints: Vec<(Quantity, f64)>,
    /// Multipliers `ν_k` of the relative constraints `c_k`.
    pub multipliers: Vec<f64>,
    /// Penalty `ρ` on `Σ c_k²/2`.
    pub penalty: f64,
    /// Self-contact as the term `S` of [`crate::solve::self_term`] (None: none); `Φ` then
    /// includes `S`.
    pub self_contact: Option<SelfTerm<'a>>,
}

impl<'a> AugmentedLagrangian<'a> {
    /// Builds `Φ` for field `e` along `field_dir` with the given constraints, `ν = 0`.
    pub fn new(
        disc: &'a Discretization,
        field: f64,
        field_dir: [f64; 3],
        constraints: Vec<(Quantity, f64)>,
        penalty: f64,
    ) -> Self {
        let m = constraints.len();
        AugmentedLagrangian {
            disc,
            flexo: Flexo::new(field, field_dir),
            constraints,
            multipliers: vec![0.0; m],
            penalty,
            self_contact: None,
        }
    }

    /// The energy terms (flexo omitted at e = 0).
    fn energy_terms(&self) -> Vec<&dyn Term> {
        let mut t: Vec<&dyn Term> = vec![&Bending];
        if self.flexo.e != 0.0 {
            t.push(&self.flexo);
        }
        t
    }

    /// Bending and flexoelectric energies separately.
    pub fn energy_parts(&self, x: &[[f64; 3]]) -> Result<(f64, f64)> {
        let b = energy(self.disc, x, &[&Bending])?;
        let f = if self.flexo.e != 0.0 {
            energy(self.disc, x, &[&self.flexo])?
        } else {
            0.0
        };
        Ok((b, f))
    }

    /// Energy, constraint values and all gradients at `x`.
    pub fn evaluate(&self, x: &[[f64; 3]]) -> Result<Evaluation> {
        self.evaluate_split(x, None)
    }

    /// [`Self::evaluate`] at split positions `x + lo` (`lo` the low parts of a double-f64
    /// iterate, [`crate::terms::energy_split`]).
    pub fn evaluate_split(&self, x: &[[f64; 3]], lo: Option<&[[f64; 3]]>) -> Result<Evaluation> {
        crate::timing::timed("energy and gradient", || self.evaluate_untimed(x, lo))
    }

    fn evaluate_untimed(&self, x: &[[f64; 3]], lo: Option<&[[f64; 3]]>) -> Result<Evaluation> {
        let eg = |terms: &[&dyn Term]| match lo {
            Some(l) => energy_gradient_split(self.disc, x, l, terms),
            None => energy_gradient(self.disc, x, terms),
        };
        let (e, g) = eg(&self.energy_terms())?;
        let mut values = Vec::new();
        let mut gradients = Vec::new();
        for &(q, _) in &self.constraints {
            let (v, gq) = eg(&[q.term()])?;
            values.push(v);
            gradients.push(gq);
        }
        Ok(Evaluation {
            energy: e,
            energy_gradient: g,
            values,
            gradients,
            self_contact: self.self_contact.as_ref().map(|t| t.evaluate(x)),
        })
    }

    /// Relative constraint violations `c_k = (Q_k − Q̄_k)/Q̄_k`.
    pub fn violations(&self, ev: &Evaluation) -> Vec<f64> {
        self.constraints
            .iter()
            .zip(&ev.values)
            .map(|(&(_, t), &v)| (v - t) / t)
            .collect()
    }

    /// First-order multipliers of the absolute constraints, `μ_k = (ν_k + ρ c_k)/Q̄_k`
    /// (σ and P).
    pub fn first_order_multipliers(&self, ev: &Evaluation) -> Vec<f64> {
        self.violations(ev)
            .iter()
            .zip(&self.constraints)
            .zip(&self.multipliers)
            .map(|((&c, &(_, t)), &nu)| (nu + self.penalty * c) / t)
            .collect()
    }

    /// `Φ` from an evaluation.
    pub fn phi(&self, ev: &Evaluation) -> f64 {
        self.phi_from(ev.energy, &ev.values) + ev.self_contact.as_ref().map_or(0.0, |s| s.value)
    }

    fn phi_from(&self, e: f64, values: &[f64]) -> f64 {
        let mut phi = e;
        for ((&(_, t), &v), &nu) in self.constraints.iter().zip(values).zip(&self.multipliers) {
            let c = (v - t) / t;
            phi += nu * c + 0.5 * self.penalty * c * c;
        }
        phi
    }

    /// `Φ(x)` by value-only passes (for line searches).
    pub fn value(&self, x: &[[f64; 3]]) -> Result<f64> {
        self.value_split(x, None)
    }

    /// [`Self::value`] at split positions `x + lo`.
    pub fn value_split(&self, x: &[[f64; 3]], lo: Option<&[[f64; 3]]>) -> Result<f64> {
        let en = |terms: &[&dyn Term]| match lo {
            Some(l) => energy_split(self.disc, x, l, terms),
            None => energy(self.disc, x, terms),
        };
        let e = en(&self.energy_terms())?;
        let mut values = Vec::new();
        for &(q, _) in &self.constraints {
            values.push(en(&[q.term()])?);
        }
        let s = self.self_contact.as_ref().map_or(0.0, |t| t.value(x));
        Ok(self.phi_from(e, &values) + s)
    }

    /// `∇Φ = ∇E + Σ μ_k ∇Q_k (+ ∇S)`.
    pub fn gradient(&self, ev: &Evaluation) -> Vec<f64> {
        let mu = self.first_order_multipliers(ev);
        let mut g = ev.energy_gradient.clone();
        for (gq, &m) in ev.gradients.iter().zip(&mu) {
            for (gi, &q) in g.iter_mut().zip(gq) {
                *gi += m * q;
            }
        }
        if let (Some(t), Some(s)) = (&self.self_contact, &ev.self_contact) {
            t.add_gradient(s, &mut g);
        }
        g
    }

    /// The columns `∇c_k = ∇Q_k / Q̄_k` of the dense rank-`m` part `ρ Σ ∇c_k∇c_kᵀ`.
    pub fn constraint_columns(&self, ev: &Evaluation) -> Vec<Vec<f64>> {
        ev.gradients
            .iter()
            .zip(&self.constraints)
            .map(|(g, &(_, t))| g.iter().map(|v| v / t).collect())
            .collect()
    }

    /// The sparse part `∇²E + Σ μ_k ∇²Q_k` of `∇²Φ`, with `μ` from [`Self::first_order_multipliers`].
    pub fn sparse_hessian(
        &self,
        x: &[[f64; 3]],
        mu: &[f64],
        pattern: &HessianPattern,
    ) -> Result<SparseColMat<usize, f64>> {
        let scaled: Vec<Scaled> = self
            .constraints
            .iter()
            .zip(mu)
            .map(|(&(q, _), &m)| Scaled {
                term: q.term(),
                factor: m,
            })
            .collect();
        let mut terms = self.energy_terms();
        for s in &scaled {
            terms.push(s);
        }
        crate::timing::timed("hessian assembly", || {
            hessian(self.disc, x, &terms, pattern)
        })
    }

    /// `∇²Φ p` (sparse part assembled, plus the rank-`m` part): for derivative tests.
    #[allow(clippy::needless_range_loop)]
    pub fn hessian_vector(
        &self,
        x: &[[f64; 3]],
        ev: &Evaluation,
        pattern: &HessianPattern,
        p: &[f64],
    ) -> Result<Vec<f64>> {
        let mu = self.first_order_multipliers(ev);
        let h = self.sparse_hessian(x, &mu, pattern)?;
        let mut out = vec![0.0; p.len()];
        let hr = h.as_ref();
        for j in 0..hr.ncols() {
            for (i, v) in hr.row_idx_of_col(j).zip(hr.val_of_col(j)) {
                out[i] += v * p[j];
            }
        }
        for c in self.constraint_columns(ev) {
            let cp: f64 = c.iter().zip(p).map(|(a, b)| a * b).sum();
            for (o, &ci) in out.iter_mut().zip(&c) {
                *o += self.penalty * cp * ci;
            }
        }
        Ok(out)
    }
}
