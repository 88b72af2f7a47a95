//! The one place where the solver touches faer's sparse Cholesky (faer's API moves at every
//! minor release): a shifted factorisation `K = H + τ s I`, symbolic analysis once per mesh,
//! numeric factorisation per Newton step, always sequential (`Par::Seq`) so that results do
//! not depend on the thread count.

use crate::error::{Error, Result};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};

/// A sparse symmetric positive-definite factorisation of `H + shift·I` on a fixed pattern.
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
            .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
            .or(symbolic.solve_in_place_scratch::<f64>(8, Par::Seq));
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
    /// Returns false if it is not numerically positive definite.
    pub fn factor(&mut self, h: &mut SparseColMat<usize, f64>, shift: f64) -> bool {
        {
            let v = h.val_mut();
            for &k in &self.diag {
                v[k] += shift;
            }
        }
        let ok = {
            let stack = MemStack::new(&mut self.buf);
            self.symbolic
                .factorize_numeric_llt::<f64>(
                    &mut self.l_values,
                    h.as_ref(),
                    Side::Lower,
                    LltRegularization::default(),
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
        self.factored = ok && self.l_values.iter().all(|x| x.is_finite());
        self.factored
    }

    /// Solves `K y = b` in place for each of the columns `b` (after a successful factor).
    pub fn solve(&mut self, cols: &mut [Vec<f64>]) {
        assert!(self.factored, "solve before a successful factorisation");
        let n = self.diag.len();
        let k = cols.len();
        let mut rhs = faer::Mat::<f64>::zeros(n, k);
        for (j, c) in cols.iter().enumerate() {
            for i in 0..n {
                rhs[(i, j)] = c[i];
            }
        }
        {
            let stack = MemStack::new(&mut self.buf);
            let llt = LltRef::<'_, usize, f64>::new(&self.symbolic, &self.l_values);
            let m: MatMut<'_, f64> = rhs.as_mut();
            llt.solve_in_place_with_conj(Conj::No, m, Par::Seq, stack);
        }
        for (j, c) in cols.iter_mut().enumerate() {
            for i in 0..n {
                c[i] = rhs[(i, j)];
            }
        }
    }
}
