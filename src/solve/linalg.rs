//! The one place where the solver touches faer's sparse Cholesky (faer's API moves at every
//! minor release): a shifted factorisation `K = H + shift·I = L D Lᵀ`, symbolic analysis once
//! per mesh, numeric factorisation per Newton step, always sequential (`Par::Seq`) so that
//! results do not depend on the thread count. The signs of `D` give the inertia of `K`
//! (Sylvester), which the solver needs because only `K + ρ C Cᵀ` must be positive definite.
//!
//! Cost, the one super-linear step of a Newton iteration: the Hessian of a surface mesh has
//! the graph of a planar-like mesh (each vertex coupled to its 2-ring), for which the best
//! orderings give `O(n log n)` fill and `O(n^{3/2})` flops (George's nested-dissection
//! bound, Lipton–Rose–Tarjan); faer's fill-reducing ordering reaches that growth. Measured
//! (REPORT.md, mesh scaling): time per numeric factorisation ∝ n^1.5 from 10k to 164k
//! vertices (5.6 s at level 7, a quarter of a Newton step there); the symbolic analysis
//! ∝ n^1.2 (ordering and elimination tree), once per mesh.

use crate::error::{Error, Result};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::cholesky::supernodal::SupernodalLdltRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LdltRef, SymbolicCholesky, SymbolicCholeskyRaw,
};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};

/// A sparse symmetric `L D Lᵀ` factorisation (no pivoting) of `H + shift·I` on a fixed pattern.
pub struct ShiftedCholesky {
    symbolic: SymbolicCholesky<usize>,
    /// Position of the diagonal entry of every column in the CSC values.
    diag: Vec<usize>,
    l_values: Vec<f64>,
    buf: MemBuffer,
    factored: bool,
}

impl std::fmt::Debug for ShiftedCholesky {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShiftedCholesky")
            .field("n", &self.diag.len())
            .field("factor_len", &self.l_values.len())
            .field("factored", &self.factored)
            .finish()
    }
}

impl ShiftedCholesky {
    /// Symbolic analysis (fill-reducing ordering, elimination tree) of a full-storage
    /// symmetric pattern whose diagonal is structurally present.
    pub fn new(pattern: &SymbolicSparseColMat<usize>) -> Result<ShiftedCholesky> {
        let n = pattern.ncols();
        let cp = pattern.col_ptr();
        let ri = pattern.row_idx();
        let mut diag = Vec::with_capacity(n);
        for j in 0..n {
            let rows = &ri[cp[j]..cp[j + 1]];
            let k = rows
                .binary_search(&j)
                .map_err(|_| Error::Mesh(format!("Hessian pattern lacks diagonal entry {j}")))?;
            diag.push(cp[j] + k);
        }
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_ref(),
            Side::Lower,
            Default::default(),
            Default::default(),
        )
        .map_err(|e| Error::Mesh(format!("symbolic Cholesky: {e:?}")))?;
        let req = symbolic
            .factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default())
            .or(symbolic.solve_in_place_scratch::<f64>(SOLVE_BLOCK, Par::Seq));
        let l_values = vec![0.0; symbolic.len_val()];
        Ok(ShiftedCholesky {
            symbolic,
            diag,
            l_values,
            buf: MemBuffer::new(req),
            factored: false,
        })
    }

    /// Mean of the diagonal of `h` (a scale for the shift).
    pub fn mean_diagonal(&self, h: &SparseColMat<usize, f64>) -> f64 {
        let v = h.val();
        let s: f64 = self.diag.iter().map(|&k| v[k].abs()).sum();
        s / self.diag.len().max(1) as f64
    }

    /// Factorises `h + shift·I` (`h` on the pattern given to [`ShiftedCholesky::new`]).
    /// Returns the inertia `(negative, zero)` pivot counts of `D`, or None on breakdown
    /// (a zero pivot, non-finite values).
    pub fn factor(
        &mut self,
        h: &mut SparseColMat<usize, f64>,
        shift: f64,
    ) -> Option<(usize, usize)> {
        crate::timing::timed("factorization", || self.factor_untimed(h, shift))
    }

    fn factor_untimed(
        &mut self,
        h: &mut SparseColMat<usize, f64>,
        shift: f64,
    ) -> Option<(usize, usize)> {
        {
            let v = h.val_mut();
            for &k in &self.diag {
                v[k] += shift;
            }
        }
        let ok = {
            let stack = MemStack::new(&mut self.buf);
            self.symbolic
                .factorize_numeric_ldlt::<f64>(
                    &mut self.l_values,
                    h.as_ref(),
                    Side::Lower,
                    LdltRegularization::default(),
                    Par::Seq,
                    stack,
                    Default::default(),
                )
                .is_ok()
        };
        let v = h.val_mut();
        for &k in &self.diag {
            v[k] -= shift;
        }
        self.factored = false;
        if !ok || !self.l_values.iter().all(|x| x.is_finite()) {
            return None;
        }
        let d = self.pivots();
        let scale = d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let neg = d.iter().filter(|&&x| x < 0.0).count();
        let zero = d.iter().filter(|&&x| x.abs() <= 1e-14 * scale).count();
        self.factored = true;
        Some((neg, zero))
    }

    /// The pivots `D` of the last factorisation (in elimination order).
    fn pivots(&self) -> Vec<f64> {
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(sym) => {
                let l = SupernodalLdltRef::new(sym, &self.l_values);
                let mut d = Vec::with_capacity(sym.nrows());
                for s in 0..sym.n_supernodes() {
                    let node = l.supernode(s).val();
                    for i in 0..node.ncols() {
                        d.push(node[(i, i)]);
                    }
                }
                d
            }
            SymbolicCholeskyRaw::Simplicial(sym) => {
                let f = sym.factor();
                let (cp, ri) = (f.col_ptr(), f.row_idx());
                (0..sym.nrows())
                    .map(|j| {
                        (cp[j]..cp[j + 1])
                            .find(|&k| ri[k] == j)
                            .map_or(0.0, |k| self.l_values[k])
                    })
                    .collect()
            }
        }
    }

    /// Solves `K y = b` in place for each of the columns `b` (after a successful factor),
    /// in blocks of [`SOLVE_BLOCK`] columns (the scratch space is sized for one block).
    pub fn solve(&mut self, cols: &mut [Vec<f64>]) {
        assert!(self.factored, "solve before a successful factorisation");
        let n = self.diag.len();
        for block in cols.chunks_mut(SOLVE_BLOCK) {
            let k = block.len();
            let mut rhs = faer::Mat::<f64>::zeros(n, k);
            for (j, c) in block.iter().enumerate() {
                for i in 0..n {
                    rhs[(i, j)] = c[i];
                }
            }
            {
                let stack = MemStack::new(&mut self.buf);
                let ldlt = LdltRef::<'_, usize, f64>::new(&self.symbolic, &self.l_values);
                let m: MatMut<'_, f64> = rhs.as_mut();
                ldlt.solve_in_place_with_conj(Conj::No, m, Par::Seq, stack);
            }
            for (j, c) in block.iter_mut().enumerate() {
                for i in 0..n {
                    c[i] = rhs[(i, j)];
                }
            }
        }
    }
}

/// Right-hand sides per triangular solve (the scratch space of [`ShiftedCholesky`]).
pub const SOLVE_BLOCK: usize = 16;
