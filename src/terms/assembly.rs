//! Generic assembly of energy terms into the global value, gradient (`3#V`, ordered
//! `x₀, y₀, z₀, x₁, …`) and sparse Hessian (`3#V × 3#V`, faer CSC).
//!
//! Parallel over faces with rayon; every face's local result is computed independently and
//! the results are summed sequentially in face order, so the output is bit-identical for
//! any number of threads.

use super::dual::NV;
use super::Term;
use crate::error::{Error, Result};
use crate::surface::loop_basis::SLOTS;
use crate::surface::Discretization;
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat};
use rayon::prelude::*;

/// Which derivatives to compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Order {
    /// Value only.
    Value,
    /// Value and gradient.
    Gradient,
    /// Value, gradient and Hessian.
    Hessian,
}

/// A face's contribution on its stencil (`n` control points).
#[derive(Debug, Clone)]
pub struct Local {
    /// Energy.
    pub value: f64,
    /// Gradient, `3n` (stencil point j, component c at `3j + c`); empty for `Order::Value`.
    pub grad: Vec<f64>,
    /// Hessian, `3n × 3n` row-major; empty unless `Order::Hessian`.
    pub hess: Vec<f64>,
}

/// The contribution of face `f` of `terms` (summed) on its stencil.
pub fn local(
    disc: &Discretization,
    f: usize,
    positions: &[[f64; 3]],
    terms: &[&dyn Term],
    order: Order,
) -> Local {
    let st = disc.stencil(f);
    let n = st.len();
    let m = 3 * n;
    let pts: Vec<[f64; 3]> = st.iter().map(|&v| positions[v]).collect();
    let mut out = Local {
        value: 0.0,
        grad: if order >= Order::Gradient {
            vec![0.0; m]
        } else {
            Vec::new()
        },
        hess: if order == Order::Hessian {
            vec![0.0; m * m]
        } else {
            Vec::new()
        },
    };
    let mut tbuf = vec![0.0; NV * m];
    disc.for_each_point(f, &pts, |_, w, rows, jet| match order {
        Order::Value => {
            for t in terms {
                out.value += w * t.value(jet);
            }
        }
        Order::Gradient => {
            let mut g = [0.0; NV];
            for t in terms {
                let d = t.d1(jet);
                out.value += w * d.v;
                for i in 0..NV {
                    g[i] += w * d.g[i];
                }
            }
            chain_grad(rows, n, &g, &mut out.grad);
        }
        Order::Hessian => {
            let mut g = [0.0; NV];
            let mut h = [[0.0; NV]; NV];
            for t in terms {
                let d = t.d2(jet);
                out.value += w * d.v;
                for i in 0..NV {
                    g[i] += w * d.g[i];
                    for j in 0..NV {
                        h[i][j] += w * d.h[i][j];
                    }
                }
            }
            chain_grad(rows, n, &g, &mut out.grad);
            chain_hess(rows, n, &h, &mut tbuf, &mut out.hess);
        }
    });
    out
}

/// `grad[3j + c] += Σ_slot N[slot][j] g[3 slot + c]`.
#[inline]
fn chain_grad(rows: &[f64], n: usize, g: &[f64; NV], grad: &mut [f64]) {
    for s in 0..SLOTS {
        let (g0, g1, g2) = (g[3 * s], g[3 * s + 1], g[3 * s + 2]);
        if g0 == 0.0 && g1 == 0.0 && g2 == 0.0 {
            continue;
        }
        let r = &rows[s * n..(s + 1) * n];
        for j in 0..n {
            grad[3 * j] += r[j] * g0;
            grad[3 * j + 1] += r[j] * g1;
            grad[3 * j + 2] += r[j] * g2;
        }
    }
}

/// `hess[(3i+c)(3j+d)] += Σ_{s,t} N[s][i] N[t][j] h[3s+c][3t+d]`.
#[inline]
fn chain_hess(rows: &[f64], n: usize, h: &[[f64; NV]; NV], tbuf: &mut [f64], hess: &mut [f64]) {
    let m = 3 * n;
    let active: Vec<bool> = (0..SLOTS)
        .map(|s| (3 * s..3 * s + 3).any(|i| h[i].iter().any(|&x| x != 0.0)))
        .collect();
    // T[a][3j + d] = Σ_t h[a][3t + d] N[t][j]   (a = 3s + c)
    for a in 0..NV {
        if !active[a / 3] {
            continue;
        }
        let ta = &mut tbuf[a * m..(a + 1) * m];
        ta.iter_mut().for_each(|x| *x = 0.0);
        for t in 0..SLOTS {
            if !active[t] {
                continue;
            }
            let r = &rows[t * n..(t + 1) * n];
            let (h0, h1, h2) = (h[a][3 * t], h[a][3 * t + 1], h[a][3 * t + 2]);
            for j in 0..n {
                ta[3 * j] += h0 * r[j];
                ta[3 * j + 1] += h1 * r[j];
                ta[3 * j + 2] += h2 * r[j];
            }
        }
    }
    // H[3i + c][:] += Σ_s N[s][i] T[3s + c][:]
    for s in 0..SLOTS {
        if !active[s] {
            continue;
        }
        let r = &rows[s * n..(s + 1) * n];
        for i in 0..n {
            let ni = r[i];
            if ni == 0.0 {
                continue;
            }
            for c in 0..3 {
                let ta = &tbuf[(3 * s + c) * m..(3 * s + c + 1) * m];
                let hrow = &mut hess[(3 * i + c) * m..(3 * i + c + 1) * m];
                for (hx, tx) in hrow.iter_mut().zip(ta) {
                    *hx += ni * tx;
                }
            }
        }
    }
}

fn check(disc: &Discretization, positions: &[[f64; 3]]) -> Result<()> {
    if positions.len() != disc.n_vertices() {
        return Err(Error::Mesh(format!(
            "{} positions for a discretisation of {} vertices",
            positions.len(),
            disc.n_vertices()
        )));
    }
    Ok(())
}

/// Total energy `Σ_terms E_term`.
pub fn energy(disc: &Discretization, positions: &[[f64; 3]], terms: &[&dyn Term]) -> Result<f64> {
    check(disc, positions)?;
    let vals: Vec<f64> = (0..disc.n_faces())
        .into_par_iter()
        .map(|f| local(disc, f, positions, terms, Order::Value).value)
        .collect();
    Ok(vals.iter().sum())
}

/// Energy and gradient (`3#V`).
pub fn energy_gradient(
    disc: &Discretization,
    positions: &[[f64; 3]],
    terms: &[&dyn Term],
) -> Result<(f64, Vec<f64>)> {
    check(disc, positions)?;
    let locals: Vec<Local> = (0..disc.n_faces())
        .into_par_iter()
        .map(|f| local(disc, f, positions, terms, Order::Gradient))
        .collect();
    let mut e = 0.0;
    let mut g = vec![0.0; 3 * disc.n_vertices()];
    for (f, l) in locals.iter().enumerate() {
        e += l.value;
        for (j, &v) in disc.stencil(f).iter().enumerate() {
            for c in 0..3 {
                g[3 * v + c] += l.grad[3 * j + c];
            }
        }
    }
    Ok((e, g))
}

/// The sparsity pattern of the Hessian of a discretisation (`3#V × 3#V`, full symmetric
/// storage), built once per mesh with `SymbolicSparseColMat::try_new_from_indices` and
/// reused by every numeric assembly through `SparseColMat::new_from_argsort`.
#[derive(Debug, Clone)]
pub struct HessianPattern {
    symbolic: SymbolicSparseColMat<usize>,
    argsort: Argsort<usize>,
    offsets: Vec<usize>,
}

impl HessianPattern {
    /// Builds the pattern: every face contributes its dense `3n × 3n` stencil block.
    pub fn new(disc: &Discretization) -> Result<HessianPattern> {
        let mut offsets = vec![0usize];
        for f in 0..disc.n_faces() {
            let m = 3 * disc.stencil(f).len();
            offsets.push(offsets[f] + m * m);
        }
        let mut idx = Vec::with_capacity(offsets[disc.n_faces()]);
        for f in 0..disc.n_faces() {
            let st = disc.stencil(f);
            for a in 0..3 * st.len() {
                let row = 3 * st[a / 3] + a % 3;
                for b in 0..3 * st.len() {
                    idx.push(Pair {
                        row,
                        col: 3 * st[b / 3] + b % 3,
                    });
                }
            }
        }
        let n = 3 * disc.n_vertices();
        let (symbolic, argsort) = SymbolicSparseColMat::try_new_from_indices(n, n, &idx)
            .map_err(|e| Error::Mesh(format!("Hessian pattern: {e:?}")))?;
        Ok(HessianPattern {
            symbolic,
            argsort,
            offsets,
        })
    }

    /// The symbolic structure.
    pub fn symbolic(&self) -> &SymbolicSparseColMat<usize> {
        &self.symbolic
    }
}

/// Sparse Hessian `3#V × 3#V` of the summed terms, on a pattern from [`HessianPattern::new`].
pub fn hessian(
    disc: &Discretization,
    positions: &[[f64; 3]],
    terms: &[&dyn Term],
    pattern: &HessianPattern,
) -> Result<SparseColMat<usize, f64>> {
    check(disc, positions)?;
    let total = *pattern.offsets.last().unwrap_or(&0);
    let mut values = vec![0.0; total];
    let mut chunks: Vec<(usize, &mut [f64])> = Vec::with_capacity(disc.n_faces());
    let mut rest: &mut [f64] = &mut values;
    for f in 0..disc.n_faces() {
        let len = pattern.offsets[f + 1] - pattern.offsets[f];
        let (a, b) = rest.split_at_mut(len);
        chunks.push((f, a));
        rest = b;
    }
    chunks.into_par_iter().for_each(|(f, out)| {
        let l = local(disc, f, positions, terms, Order::Hessian);
        out.copy_from_slice(&l.hess);
    });
    SparseColMat::new_from_argsort(pattern.symbolic.clone(), &pattern.argsort, &values)
        .map_err(|e| Error::Mesh(format!("Hessian assembly: {e:?}")))
}

/// Hessian-vector product `H p` (`p`, result: `3#V`) without assembling `H`.
pub fn hessian_vector_product(
    disc: &Discretization,
    positions: &[[f64; 3]],
    terms: &[&dyn Term],
    p: &[f64],
) -> Result<Vec<f64>> {
    check(disc, positions)?;
    if p.len() != 3 * disc.n_vertices() {
        return Err(Error::Mesh(format!(
            "direction of length {} for {} unknowns",
            p.len(),
            3 * disc.n_vertices()
        )));
    }
    let locals: Vec<Vec<f64>> = (0..disc.n_faces())
        .into_par_iter()
        .map(|f| {
            let st = disc.stencil(f);
            let m = 3 * st.len();
            let l = local(disc, f, positions, terms, Order::Hessian);
            let pl: Vec<f64> = (0..m).map(|a| p[3 * st[a / 3] + a % 3]).collect();
            (0..m)
                .map(|a| (0..m).map(|b| l.hess[a * m + b] * pl[b]).sum())
                .collect()
        })
        .collect();
    let mut out = vec![0.0; p.len()];
    for (f, l) in locals.iter().enumerate() {
        for (a, &v) in l.iter().enumerate() {
            out[3 * disc.stencil(f)[a / 3] + a % 3] += v;
        }
    }
    Ok(out)
}
