//! Generic assembly of energy terms into the global value, gradient (`3#V`, ordered
//! `x₀, y₀, z₀, x₁, …`) and sparse Hessian (`3#V × 3#V`, faer CSC).
//!
//! Parallel over faces with rayon; every face's local result is computed independently and
//! the results are summed sequentially in face order, so the output is bit-identical for
//! any number of threads.

use super::dual::{MetricDet, PointGeom, D1, D2, NV};
use super::Term;
use crate::error::{Error, Result};
use crate::surface::geometry::BLOCK;
use crate::surface::loop_basis::SLOTS;
use crate::surface::{Discretization, Jet};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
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

/// Reusable per-thread buffers (stencil positions and gradient in structure-of-arrays
/// form, so that the jet sums and the gradient chain rule vectorise).
#[derive(Debug, Default)]
struct Scratch {
    xyz: [Vec<f64>; 3],
    gxyz: [Vec<f64>; 3],
    m: Vec<f64>,
    /// Kernel derivatives `Σ_terms w ∂ᵏW` of the face's quadrature points, `#Q`.
    kh: Vec<D2>,
    row: Vec<f64>,
}

/// `Σ_j a_j b_j` with four partial sums (fixed order: deterministic).
#[inline]
fn dot4(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut r = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        r += x * y;
    }
    r
}

/// The contribution of face `f` of `terms` (summed) on its stencil.
pub fn local(
    disc: &Discretization,
    f: usize,
    positions: &[[f64; 3]],
    terms: &[&dyn Term],
    order: Order,
) -> Local {
    let m = 3 * disc.stencil(f).len();
    let mut grad = if order >= Order::Gradient {
        vec![0.0; m]
    } else {
        Vec::new()
    };
    let mut hess = if order == Order::Hessian {
        vec![0.0; m * m]
    } else {
        Vec::new()
    };
    let mut sc = Scratch::default();
    let value = local_into(
        disc, f, positions, None, terms, order, &mut sc, &mut grad, &mut hess,
    );
    Local { value, grad, hess }
}

/// As [`local`], into caller buffers: adds the gradient into `grad` (3n interleaved) and
/// writes (overwrites) the Hessian into `hess` (3n × 3n); returns the value.
#[allow(clippy::too_many_arguments)]
fn local_into(
    disc: &Discretization,
    f: usize,
    positions: &[[f64; 3]],
    lo: Option<&[[f64; 3]]>,
    terms: &[&dyn Term],
    order: Order,
    sc: &mut Scratch,
    grad: &mut [f64],
    hess: &mut [f64],
) -> f64 {
    let st = disc.stencil(f);
    let n = st.len();
    if order != Order::Hessian {
        // Fixed sizes: regular faces (12) and faces at one vertex of valence 4, 5 or 7.
        let grad_too = order == Order::Gradient;
        let fixed = match (n, grad_too) {
            (10, true) => Some(local_grad_n::<10, true>(
                disc, f, positions, lo, terms, grad,
            )),
            (11, true) => Some(local_grad_n::<11, true>(
                disc, f, positions, lo, terms, grad,
            )),
            (12, true) => Some(local_grad_n::<12, true>(
                disc, f, positions, lo, terms, grad,
            )),
            (13, true) => Some(local_grad_n::<13, true>(
                disc, f, positions, lo, terms, grad,
            )),
            (10, false) => Some(local_grad_n::<10, false>(
                disc, f, positions, lo, terms, grad,
            )),
            (11, false) => Some(local_grad_n::<11, false>(
                disc, f, positions, lo, terms, grad,
            )),
            (12, false) => Some(local_grad_n::<12, false>(
                disc, f, positions, lo, terms, grad,
            )),
            (13, false) => Some(local_grad_n::<13, false>(
                disc, f, positions, lo, terms, grad,
            )),
            _ => None,
        };
        if let Some(v) = fixed {
            return v;
        }
    }
    let (o, ol) = face_origin(st, positions, lo);
    for c in 0..3 {
        sc.xyz[c].clear();
        sc.xyz[c].extend(st.iter().map(|&v| relative(positions, lo, v, c, o, ol)));
        sc.gxyz[c].clear();
        sc.gxyz[c].resize(n, 0.0);
    }
    let table = disc.table(f);
    let mut value = 0.0;
    sc.kh.clear();
    for (q, &w) in table.weights.iter().enumerate() {
        let rows = &table.values[q * SLOTS * n..(q + 1) * SLOTS * n];
        let mut jet = [[0.0; 3]; SLOTS];
        for (k, jk) in jet.iter_mut().enumerate() {
            let r = &rows[k * n..(k + 1) * n];
            *jk = [
                dot4(r, &sc.xyz[0]),
                dot4(r, &sc.xyz[1]),
                dot4(r, &sc.xyz[2]),
            ];
        }
        for c in 0..3 {
            jet[0][c] += o[c] + ol[c];
        }
        match order {
            Order::Value => {
                for t in terms {
                    value += w * t.value(&jet);
                }
            }
            Order::Gradient => {
                let mut g = [0.0; NV];
                for t in terms {
                    let d = t.d1(&jet);
                    value += w * d.v;
                    for i in 0..NV {
                        g[i] += w * d.g[i];
                    }
                }
                chain_grad_soa(rows, n, &g, &mut sc.gxyz);
            }
            Order::Hessian => {
                sc.kh.push(D2::default());
                let acc = sc.kh.last_mut().expect("just pushed");
                for t in terms {
                    t.add_d2(&jet, w, acc);
                }
                value += acc.v;
                chain_grad_soa(rows, n, &acc.g, &mut sc.gxyz);
            }
        }
    }
    if order == Order::Hessian {
        chain_hess_face(&table.values, n, table.weights.len(), sc, hess);
    }
    if order >= Order::Gradient {
        for j in 0..n {
            for c in 0..3 {
                grad[3 * j + c] += sc.gxyz[c][j];
            }
        }
    }
    value
}

/// The basis rows (one per slot) of point `q` of a table with stencil size `N`.
#[inline(always)]
fn rows_of<const N: usize>(values: &[f64], q: usize) -> [&[f64; N]; SLOTS] {
    std::array::from_fn(|s| {
        values[(q * SLOTS + s) * N..(q * SLOTS + s + 1) * N]
            .try_into()
            .expect("row of length N")
    })
}

/// The local origin `o` of a face: its first stencil point (with its low part `o_lo` for
/// split positions `x = x_hi + x_lo`). The jets are computed from `x_j − o` and `o` is added
/// back to the position slot: `Σ_j N_j x_j = o + Σ_j N_j (x_j − o)` (`Σ_j N_j = 1`; the
/// derivative rows sum to 0). Mathematically the same, but the rounding error of a
/// derivative slot is `ε Σ_j |N_j| |x_j − o|` (about the stencil's size, `~2h`) instead of
/// `ε Σ_j |N_j| |x_j|` (the distance from the origin): at (1.2, 0.8, e = −1), 10242
/// vertices, the residual's evaluation noise falls from 7e-9 to 1e-10 and the energy is
/// translation invariant to rounding in the stencil's size. The differences of nearby
/// points are mostly exact (Sterbenz).
#[inline(always)]
fn face_origin(
    st: &[usize],
    positions: &[[f64; 3]],
    lo: Option<&[[f64; 3]]>,
) -> ([f64; 3], [f64; 3]) {
    (positions[st[0]], lo.map_or([0.0; 3], |l| l[st[0]]))
}

/// Component `c` of `x_v − o`: `(x_hi,v − o) + (x_lo,v − o_lo)` for split positions.
#[inline(always)]
fn relative(
    positions: &[[f64; 3]],
    lo: Option<&[[f64; 3]]>,
    v: usize,
    c: usize,
    o: [f64; 3],
    ol: [f64; 3],
) -> f64 {
    let d = positions[v][c] - o[c];
    match lo {
        Some(l) => d + (l[v][c] - ol[c]),
        None => d,
    }
}

/// Stencil positions of face `f` relative to its origin ([`face_origin`]) in
/// structure-of-arrays form.
#[inline(always)]
fn gather_soa<const N: usize>(
    st: &[usize],
    positions: &[[f64; 3]],
    lo: Option<&[[f64; 3]]>,
    o: [f64; 3],
    ol: [f64; 3],
) -> [[f64; N]; 3] {
    let mut xyz = [[0.0; N]; 3];
    for (j, &v) in st.iter().enumerate() {
        for c in 0..3 {
            xyz[c][j] = relative(positions, lo, v, c, o, ol);
        }
    }
    xyz
}

/// The jet slots that some term of `terms` depends on ([`Term::slots`]).
fn used_slots(terms: &[&dyn Term]) -> [bool; SLOTS] {
    let mut used = [false; SLOTS];
    for t in terms {
        for (u, s) in used.iter_mut().zip(t.slots()) {
            *u |= s;
        }
    }
    used
}

/// Value and gradient of face `f` for a fixed stencil size (unrolled loops); the jet only
/// in the slots the terms use. On x86-64 CPUs with AVX2 the same code compiled for it (4-wide
/// vectors; the same operations in the same order, so the same bits as the baseline
/// SSE2 build: no FMA contraction).
fn local_grad_n<const N: usize, const GRAD: bool>(
    disc: &Discretization,
    f: usize,
    positions: &[[f64; 3]],
    lo: Option<&[[f64; 3]]>,
    terms: &[&dyn Term],
    grad: &mut [f64],
) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { local_grad_avx2::<N, GRAD>(disc, f, positions, lo, terms, grad) };
    }
    local_grad_body::<N, GRAD>(disc, f, positions, lo, terms, grad)
}

/// [`local_grad_body`] compiled with AVX2 enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn local_grad_avx2<const N: usize, const GRAD: bool>(
    disc: &Discretization,
    f: usize,
    positions: &[[f64; 3]],
    lo: Option<&[[f64; 3]]>,
    terms: &[&dyn Term],
    grad: &mut [f64],
) -> f64 {
    local_grad_body::<N, GRAD>(disc, f, positions, lo, terms, grad)
}

/// The body of [`local_grad_n`].
#[inline(always)]
fn local_grad_body<const N: usize, const GRAD: bool>(
    disc: &Discretization,
    f: usize,
    positions: &[[f64; 3]],
    lo: Option<&[[f64; 3]]>,
    terms: &[&dyn Term],
    grad: &mut [f64],
) -> f64 {
    let (o, ol) = face_origin(disc.stencil(f), positions, lo);
    let xyz = gather_soa::<N>(disc.stencil(f), positions, lo, o, ol);
    let mut gxyz = [[0.0; N]; 3];
    let table = disc.table(f);
    let used = used_slots(terms);
    let mut value = 0.0;
    let mut jb = [[0.0; SLOTS * BLOCK]; 3];
    let mut jets: [Jet; BLOCK] = [[[0.0; 3]; SLOTS]; BLOCK];
    let mut mds = [MetricDet::new(&jets[0]); BLOCK];
    let (mut sq, mut isq) = ([1.0; BLOCK], [1.0; BLOCK]);
    for (q, &w) in table.weights.iter().enumerate() {
        let k = q % BLOCK;
        if k == 0 {
            // the jets of the block's points: per slot, Σ_j N_j x_j in stencil order with
            // the block's 3 × BLOCK sums in registers
            let tb = &table.blocked[(q / BLOCK) * N * SLOTS * BLOCK..];
            for s in 0..SLOTS {
                if !used[s] {
                    continue;
                }
                let mut acc = [[0.0; BLOCK]; 3];
                for j in 0..N {
                    let o = (j * SLOTS + s) * BLOCK;
                    let row: &[f64; BLOCK] = tb[o..o + BLOCK].try_into().expect("block row");
                    for c in 0..3 {
                        let x = xyz[c][j];
                        for i in 0..BLOCK {
                            acc[c][i] += row[i] * x;
                        }
                    }
                }
                if s == 0 {
                    for c in 0..3 {
                        acc[c].iter_mut().for_each(|a| *a += o[c] + ol[c]);
                    }
                }
                for c in 0..3 {
                    jb[c][s * BLOCK..(s + 1) * BLOCK].copy_from_slice(&acc[c]);
                }
            }
            // the block's jets, and (for gradients) their metrics and area elements √s,
            // 1/√s together (vectorised: the square roots' and divisions' latencies overlap)
            jets = std::array::from_fn(|i| {
                std::array::from_fn(|s| {
                    [
                        jb[0][s * BLOCK + i],
                        jb[1][s * BLOCK + i],
                        jb[2][s * BLOCK + i],
                    ]
                })
            });
            if GRAD {
                mds = std::array::from_fn(|i| MetricDet::new(&jets[i]));
                for i in 0..BLOCK {
                    sq[i] = mds[i].s.sqrt();
                }
                for i in 0..BLOCK {
                    isq[i] = 1.0 / sq[i];
                }
            }
        }
        let jet = &jets[k];
        if !GRAD {
            for t in terms {
                value += w * t.value(jet);
            }
            continue;
        }
        // the metric, normal and area element once per point for all terms
        let geom = PointGeom::with_area_element(jet, mds[k], sq[k], isq[k]);
        let mut acc = D1 {
            v: 0.0,
            g: [0.0; NV],
        };
        for t in terms {
            t.add_d1_at(jet, &geom, w, &mut acc);
        }
        let rows = rows_of::<N>(&table.values, q);
        value += acc.v;
        // Component-major: each gradient row stays in registers over the slots (the
        // sum for every entry still runs over the slots in order).
        for c in 0..3 {
            let mut out = gxyz[c];
            for s in 0..SLOTS {
                let gc = acc.g[3 * s + c];
                if gc != 0.0 {
                    for j in 0..N {
                        out[j] += rows[s][j] * gc;
                    }
                }
            }
            gxyz[c] = out;
        }
    }
    if GRAD {
        for j in 0..N {
            for c in 0..3 {
                grad[3 * j + c] += gxyz[c][j];
            }
        }
    }
    value
}

/// `g_c[j] += Σ_slot N[slot][j] g[3 slot + c]` (structure of arrays).
#[inline]
fn chain_grad_soa(rows: &[f64], n: usize, g: &[f64; NV], out: &mut [Vec<f64>; 3]) {
    for s in 0..SLOTS {
        let r = &rows[s * n..(s + 1) * n];
        for c in 0..3 {
            let gc = g[3 * s + c];
            if gc == 0.0 {
                continue;
            }
            for (o, &rj) in out[c].iter_mut().zip(r) {
                *o += rj * gc;
            }
        }
    }
}

/// `hess[(3i+c)(3j+d)] += Σ_q Σ_{s,t} N_q[s][i] N_q[t][j] h_q[3s+c][3t+d]` for a whole face,
/// per component pair (c ≤ d): `M_{q,s} = Σ_t K_q[s][t] N_q[t]` for every point, then
/// `H_cd = Σ_{(q,s)} N_q[s] M_{q,s}ᵀ` (one write per entry and face); `H_dc = H_cdᵀ`, and
/// `H_cc` is symmetric (upper triangle computed, mirrored).
fn chain_hess_face(values: &[f64], n: usize, nq: usize, sc: &mut Scratch, hess: &mut [f64]) {
    match n {
        10 => chain_hess_face_n::<10>(values, nq, sc, hess),
        11 => chain_hess_face_n::<11>(values, nq, sc, hess),
        12 => chain_hess_face_n::<12>(values, nq, sc, hess),
        13 => chain_hess_face_n::<13>(values, nq, sc, hess),
        _ => chain_hess_face_dyn(values, n, nq, sc, hess),
    }
}

/// The jet slots (x, a₁, a₂, a₁₁, a₁₂, a₂₂) whose rows of the local Hessians `kh` (one
/// NV × NV block per quadrature point) are non-zero at some point: only those enter the
/// chain rule.
fn active_slots(kh: &[D2], nq: usize) -> Vec<usize> {
    let mut active = [false; SLOTS];
    for q in 0..nq {
        let h = kh[q].h.as_flattened();
        for (s, a) in active.iter_mut().enumerate() {
            if !*a && h[3 * s * NV..(3 * s + 3) * NV].iter().any(|&x| x != 0.0) {
                *a = true;
            }
        }
    }
    (0..SLOTS).filter(|&s| active[s]).collect()
}

/// [`chain_hess_face`] for a fixed stencil size (fully unrolled inner loops); with AVX2
/// where the CPU has it (the same operations in the same order: the same bits).
fn chain_hess_face_n<const N: usize>(
    values: &[f64],
    nq: usize,
    sc: &mut Scratch,
    hess: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { chain_hess_face_avx2::<N>(values, nq, sc, hess) };
    }
    chain_hess_face_body::<N>(values, nq, sc, hess)
}

/// [`chain_hess_face_body`] compiled with AVX2 enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn chain_hess_face_avx2<const N: usize>(
    values: &[f64],
    nq: usize,
    sc: &mut Scratch,
    hess: &mut [f64],
) {
    chain_hess_face_body::<N>(values, nq, sc, hess)
}

/// The body of [`chain_hess_face_n`].
#[inline(always)]
fn chain_hess_face_body<const N: usize>(
    values: &[f64],
    nq: usize,
    sc: &mut Scratch,
    hess: &mut [f64],
) {
    let m = 3 * N;
    let kh = &sc.kh;
    let act = active_slots(kh, nq);
    let na = act.len();
    if na == 0 {
        hess.fill(0.0);
        return;
    }
    let row = |q: usize, s: usize| -> &[f64; N] {
        values[(q * SLOTS + s) * N..(q * SLOTS + s + 1) * N]
            .try_into()
            .expect("row of length N")
    };
    let mut mst: Vec<[f64; N]> = vec![[0.0; N]; nq * na];
    let mut nst: Vec<[f64; N]> = Vec::with_capacity(nq * na);
    for q in 0..nq {
        for &s in &act {
            nst.push(*row(q, s));
        }
    }
    for c in 0..3 {
        for d in c..3 {
            for q in 0..nq {
                let h = kh[q].h.as_flattened();
                for (si, &s) in act.iter().enumerate() {
                    let mut mk = [0.0; N];
                    for &t in &act {
                        let k = h[(3 * s + c) * NV + 3 * t + d];
                        let r = row(q, t);
                        for j in 0..N {
                            mk[j] += k * r[j];
                        }
                    }
                    mst[q * na + si] = mk;
                }
            }
            // Two rows at a time, kept in registers over (q, s); per entry the sum over
            // (q, s) runs in the same order.
            let mut hcd = [[0.0; N]; N];
            let mut i = 0;
            while i + 1 < N {
                let (mut h0, mut h1) = ([0.0; N], [0.0; N]);
                for (nk, mk) in nst.iter().zip(mst.iter()) {
                    let (n0, n1) = (nk[i], nk[i + 1]);
                    for j in 0..N {
                        h0[j] += n0 * mk[j];
                        h1[j] += n1 * mk[j];
                    }
                }
                hcd[i] = h0;
                hcd[i + 1] = h1;
                i += 2;
            }
            if i < N {
                let mut h0 = [0.0; N];
                for (nk, mk) in nst.iter().zip(mst.iter()) {
                    let n0 = nk[i];
                    for j in 0..N {
                        h0[j] += n0 * mk[j];
                    }
                }
                hcd[i] = h0;
            }
            for i in 0..N {
                let hi = hcd[i];
                let r = (3 * i + c) * m;
                for j in 0..N {
                    hess[r + 3 * j + d] = hi[j];
                }
                if c != d {
                    for j in 0..N {
                        hess[(3 * j + d) * m + 3 * i + c] = hi[j];
                    }
                }
            }
        }
    }
}

fn chain_hess_face_dyn(values: &[f64], n: usize, nq: usize, sc: &mut Scratch, hess: &mut [f64]) {
    let m = 3 * n;
    let kh = &sc.kh;
    let act = active_slots(kh, nq);
    let na = act.len();
    if na == 0 {
        hess.fill(0.0);
        return;
    }
    let nk = nq * na;
    sc.m.resize(nk * n, 0.0);
    sc.row.resize(n, 0.0);
    let rows_of = |q: usize, s: usize| &values[(q * SLOTS + s) * n..(q * SLOTS + s + 1) * n];
    for c in 0..3 {
        for d in c..3 {
            // Stage 1: M[k = q·na + si][j].
            for q in 0..nq {
                let h = kh[q].h.as_flattened();
                for (si, &s) in act.iter().enumerate() {
                    let mk = &mut sc.m[(q * na + si) * n..(q * na + si + 1) * n];
                    mk.iter_mut().for_each(|x| *x = 0.0);
                    for &t in &act {
                        let k = h[(3 * s + c) * NV + 3 * t + d];
                        if k == 0.0 {
                            continue;
                        }
                        for (x, &r) in mk.iter_mut().zip(rows_of(q, t)) {
                            *x += k * r;
                        }
                    }
                }
            }
            // Stage 2: rows of H_cd.
            for i in 0..n {
                let j0 = if c == d { i } else { 0 };
                let acc = &mut sc.row[j0..n];
                acc.iter_mut().for_each(|x| *x = 0.0);
                for q in 0..nq {
                    for (si, &s) in act.iter().enumerate() {
                        let ni = values[(q * SLOTS + s) * n + i];
                        if ni == 0.0 {
                            continue;
                        }
                        let mk = &sc.m[(q * na + si) * n + j0..(q * na + si + 1) * n];
                        for (x, &y) in acc.iter_mut().zip(mk) {
                            *x += ni * y;
                        }
                    }
                }
                let row = (3 * i + c) * m;
                for (jj, &v) in acc.iter().enumerate() {
                    let j = j0 + jj;
                    hess[row + 3 * j + d] = v;
                    if c != d || j != i {
                        hess[(3 * j + d) * m + 3 * i + c] = v;
                    }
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
    energy_impl(disc, positions, None, terms)
}

/// [`energy`] at split positions `x = hi + lo` (a double-f64 iterate: `lo` holds what `hi`
/// cannot represent, so that positions are resolved beyond f64's `ε|x|`).
pub fn energy_split(
    disc: &Discretization,
    hi: &[[f64; 3]],
    lo: &[[f64; 3]],
    terms: &[&dyn Term],
) -> Result<f64> {
    check(disc, lo)?;
    energy_impl(disc, hi, Some(lo), terms)
}

fn energy_impl(
    disc: &Discretization,
    positions: &[[f64; 3]],
    lo: Option<&[[f64; 3]]>,
    terms: &[&dyn Term],
) -> Result<f64> {
    check(disc, positions)?;
    let vals: Vec<f64> = (0..disc.n_faces())
        .into_par_iter()
        .map_init(Scratch::default, |sc, f| {
            local_into(
                disc,
                f,
                positions,
                lo,
                terms,
                Order::Value,
                sc,
                &mut [],
                &mut [],
            )
        })
        .collect();
    Ok(vals.iter().sum())
}

/// Splits `buf` into per-face chunks of lengths `len(f)`.
fn face_chunks(
    buf: &mut [f64],
    faces: std::ops::Range<usize>,
    len: impl Fn(usize) -> usize,
) -> Vec<(usize, &mut [f64])> {
    let mut out = Vec::with_capacity(faces.len());
    let mut rest = buf;
    for f in faces {
        let (a, b) = rest.split_at_mut(len(f));
        out.push((f, a));
        rest = b;
    }
    out
}

/// Faces per block of the gradient assembly: the block's face gradients (`≤ 36` numbers per
/// regular face) stay in the core's cache between their computation and their summation.
const GRADIENT_BLOCK: usize = 256;

/// Runs `compute` on consecutive blocks of `block` faces (each in parallel inside) and
/// `consume` on every computed block in face order, the consumption of block k overlapping
/// the computation of block k + 1 (`rayon::join`, two buffers). The order of everything
/// `consume` does is fixed, so the result does not depend on the number of threads.
fn pipelined<B: Send>(
    nf: usize,
    block: usize,
    bufs: [B; 2],
    compute: impl Fn(std::ops::Range<usize>, &mut B) + Sync,
    mut consume: impl FnMut(std::ops::Range<usize>, &mut B) + Send,
) {
    let range = |k: usize| k * block..((k + 1) * block).min(nf);
    let nb = nf.div_ceil(block);
    let [mut cur, mut next] = bufs;
    if nb > 0 {
        compute(range(0), &mut cur);
    }
    for k in 0..nb {
        rayon::join(
            || consume(range(k), &mut cur),
            || {
                if k + 1 < nb {
                    compute(range(k + 1), &mut next)
                }
            },
        );
        std::mem::swap(&mut cur, &mut next);
    }
}

/// Energy and gradient (`3#V`).
pub fn energy_gradient(
    disc: &Discretization,
    positions: &[[f64; 3]],
    terms: &[&dyn Term],
) -> Result<(f64, Vec<f64>)> {
    energy_gradient_impl(disc, positions, None, terms)
}

/// [`energy_gradient`] at split positions `x = hi + lo` ([`energy_split`]).
pub fn energy_gradient_split(
    disc: &Discretization,
    hi: &[[f64; 3]],
    lo: &[[f64; 3]],
    terms: &[&dyn Term],
) -> Result<(f64, Vec<f64>)> {
    check(disc, lo)?;
    energy_gradient_impl(disc, hi, Some(lo), terms)
}

fn energy_gradient_impl(
    disc: &Discretization,
    positions: &[[f64; 3]],
    lo: Option<&[[f64; 3]]>,
    terms: &[&dyn Term],
) -> Result<(f64, Vec<f64>)> {
    check(disc, positions)?;
    let nf = disc.n_faces();
    let len = |f: usize| 3 * disc.stencil(f).len();
    let mut e = 0.0;
    let mut g = vec![0.0; 3 * disc.n_vertices()];
    // Per block: the faces' values and their stencil gradients, concatenated.
    let bufs: [(Vec<f64>, Vec<f64>); 2] = Default::default();
    pipelined(
        nf,
        GRADIENT_BLOCK,
        bufs,
        |faces, (vals, buf)| {
            let total: usize = faces.clone().map(len).sum();
            buf.clear();
            buf.resize(total, 0.0);
            let chunks = face_chunks(buf, faces, len);
            vals.clear();
            chunks
                .into_par_iter()
                .map_init(Scratch::default, |sc, (f, gf)| {
                    local_into(
                        disc,
                        f,
                        positions,
                        lo,
                        terms,
                        Order::Gradient,
                        sc,
                        gf,
                        &mut [],
                    )
                })
                .collect_into_vec(vals);
        },
        |faces, (vals, buf)| {
            let mut off = 0;
            for (f, v) in faces.zip(vals.iter()) {
                e += v;
                for &vtx in disc.stencil(f) {
                    for c in 0..3 {
                        g[3 * vtx + c] += buf[off + c];
                    }
                    off += 3;
                }
            }
        },
    );
    Ok((e, g))
}

/// The sparsity pattern of the Hessian of a discretisation (`3#V × 3#V`, full symmetric
/// storage), built once per mesh and reused by every numeric assembly.
///
/// The numeric assembly scatters each face's dense `3n × 3n` block into the CSC values
/// through a precomputed map (one index per pair of stencil vertices: the three rows of a
/// vertex block are consecutive in every column), in face order. This gives the same sums
/// as `SparseColMat::new_from_argsort` without its `8·Σ(3n)²`-byte value buffer.
#[derive(Debug, Clone)]
pub struct HessianPattern {
    symbolic: SymbolicSparseColMat<usize>,
    /// Per face, per stencil pair (a, b) (row-major, `n²`): offset of row `3·st[a]` within
    /// column `3·st[b]` (the same in columns `3·st[b] + 1, + 2`).
    map: Vec<u32>,
    map_offsets: Vec<usize>,
}

/// Faces per block of the numeric Hessian assembly (bounded memory, `≈ 10 kB` of dense face
/// Hessian per regular face; fixed order). Large enough that the two threads of a
/// two-core machine rarely wait for each other at the end of a block.
const HESSIAN_BLOCK: usize = 256;

impl HessianPattern {
    /// Builds the pattern: every face contributes its dense `3n × 3n` stencil block, so
    /// vertex `a` couples to vertex `b` when some face's stencil holds both, and the
    /// `3 × 3` block of every coupled pair is stored.
    ///
    /// Cost linear in the mesh size: the coupled vertices of each vertex (its column of
    /// the vertex graph) are gathered from the stencils of the faces around it, sorted and
    /// deduplicated per column (`O(#F · n² log n)`, n ≤ 12 + valence), and the `3#V`
    /// columns are written from them in order. The structure is the one that sorting and
    /// deduplicating all `Σ (3n)²` index pairs gives (tested).
    pub fn new(disc: &Discretization) -> Result<HessianPattern> {
        let nf = disc.n_faces();
        let nv = disc.n_vertices();
        // coupled[b]: the vertices a with (a, b) in some stencil, sorted, distinct
        let mut coupled: Vec<Vec<usize>> = vec![Vec::new(); nv];
        for f in 0..nf {
            let st = disc.stencil(f);
            for &b in st {
                coupled[b].extend_from_slice(st);
            }
        }
        for c in &mut coupled {
            c.sort_unstable();
            c.dedup();
        }
        let n = 3 * nv;
        let entries: usize = coupled.iter().map(|c| 9 * c.len()).sum();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(entries);
        col_ptr.push(0);
        for c in &coupled {
            for _ in 0..3 {
                for &a in c {
                    row_idx.extend_from_slice(&[3 * a, 3 * a + 1, 3 * a + 2]);
                }
                col_ptr.push(row_idx.len());
            }
        }
        let symbolic = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let mut map = Vec::new();
        let mut map_offsets = Vec::with_capacity(nf + 1);
        map_offsets.push(0);
        for f in 0..nf {
            let st = disc.stencil(f);
            for &a in st {
                for &b in st {
                    let k = coupled[b]
                        .binary_search(&a)
                        .map_err(|_| Error::Mesh("Hessian pattern: missing entry".into()))?;
                    map.push(u32::try_from(3 * k).map_err(|_| {
                        Error::Mesh("Hessian pattern: a column longer than 2^32".into())
                    })?);
                }
            }
            map_offsets.push(map.len());
        }
        Ok(HessianPattern {
            symbolic,
            map,
            map_offsets,
        })
    }

    /// The reference construction [`HessianPattern::new`] is tested and benchmarked
    /// against (`benches/setup.rs`): every `(row, col)` index pair of every face block
    /// collected (`Σ (3n)²` pairs, 16 bytes each: 6.8 GB at level 7), sorted and
    /// deduplicated by faer (`try_new_from_indices`, `O(N log N)`), the map by binary
    /// search in the columns. The same structure and map as [`HessianPattern::new`].
    pub fn by_sorting(disc: &Discretization) -> Result<HessianPattern> {
        let nf = disc.n_faces();
        let mut idx = Vec::new();
        for f in 0..nf {
            let st = disc.stencil(f);
            for &a in st {
                for &b in st {
                    for c in 0..3 {
                        for d in 0..3 {
                            idx.push(Pair {
                                row: 3 * a + c,
                                col: 3 * b + d,
                            });
                        }
                    }
                }
            }
        }
        let n = 3 * disc.n_vertices();
        use faer::sparse::{Argsort, Pair};
        let (symbolic, _argsort): (SymbolicSparseColMat<usize>, Argsort<usize>) =
            SymbolicSparseColMat::try_new_from_indices(n, n, &idx)
                .map_err(|e| Error::Mesh(format!("Hessian pattern: {e:?}")))?;
        let mut map = Vec::new();
        let mut map_offsets = vec![0];
        let cp = symbolic.col_ptr();
        let ri = symbolic.row_idx();
        for f in 0..nf {
            let st = disc.stencil(f);
            for &a in st {
                for &b in st {
                    let col = 3 * b;
                    let rows = &ri[cp[col]..cp[col + 1]];
                    let k = rows
                        .binary_search(&(3 * a))
                        .map_err(|_| Error::Mesh("Hessian pattern: missing entry".into()))?;
                    map.push(k as u32);
                }
            }
            map_offsets.push(map.len());
        }
        Ok(HessianPattern {
            symbolic,
            map,
            map_offsets,
        })
    }

    /// The symbolic structure.
    pub fn symbolic(&self) -> &SymbolicSparseColMat<usize> {
        &self.symbolic
    }
}

/// Sparse Hessian `3#V × 3#V` of the summed terms, on a pattern from [`HessianPattern::new`].
///
/// Work linear in the mesh size (one local 3m × 3m Hessian per face, m = 12 control points
/// on a regular patch, scattered through the pattern's precomputed offsets). The scatter
/// into the values array is memory bound: on one thread the throughput falls
/// from 35.6k to 31.9k to 27.5k vertices/s from levels 5 to 6 to 7 (`cargo bench --bench
/// energy -- scaling`, 2026-12-22), a slope of 1.1 in log time against log #V, as the array
/// outgrows the caches (energy + gradient, with no scatter of that size: 0.73M–0.77M
/// vertices/s at all three levels).
pub fn hessian(
    disc: &Discretization,
    positions: &[[f64; 3]],
    terms: &[&dyn Term],
    pattern: &HessianPattern,
) -> Result<SparseColMat<usize, f64>> {
    check(disc, positions)?;
    let nf = disc.n_faces();
    let cp = pattern.symbolic.col_ptr();
    let mut values = vec![0.0; pattern.symbolic.row_idx().len()];
    let len = |f: usize| {
        let m = 3 * disc.stencil(f).len();
        m * m
    };
    pipelined(
        nf,
        HESSIAN_BLOCK,
        Default::default(),
        |faces, buf: &mut Vec<f64>| {
            let total: usize = faces.clone().map(len).sum();
            // No zeroing: `local_into` overwrites every entry of a face's Hessian.
            buf.resize(total, 0.0);
            let chunks = face_chunks(buf, faces, len);
            chunks.into_par_iter().for_each_init(
                || (Scratch::default(), Vec::new()),
                |(sc, g), (f, h)| {
                    g.clear();
                    g.resize(3 * disc.stencil(f).len(), 0.0);
                    local_into(disc, f, positions, None, terms, Order::Hessian, sc, g, h);
                },
            );
        },
        |faces, buf| {
            let mut off = 0;
            for f in faces {
                let st = disc.stencil(f);
                let n = st.len();
                let m = 3 * n;
                let map = &pattern.map[pattern.map_offsets[f]..pattern.map_offsets[f + 1]];
                for a in 0..n {
                    for b in 0..n {
                        let k = map[a * n + b] as usize;
                        for d in 0..3 {
                            let base = cp[3 * st[b] + d] + k;
                            for c in 0..3 {
                                values[base + c] += buf[off + (3 * a + c) * m + 3 * b + d];
                            }
                        }
                    }
                }
                off += m * m;
            }
        },
    );
    Ok(SparseColMat::new(pattern.symbolic.clone(), values))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The per-vertex construction gives exactly the structure and scatter map of sorting
    /// and deduplicating every index pair, on a mesh with extraordinary vertices (the
    /// icosahedron's valence-5 vertices) and on a non-spherical mesh.
    #[test]
    fn pattern_equals_the_sorted_index_pairs() {
        for level in [1, 3] {
            let (mesh, _) = crate::surface::icosphere(level).unwrap();
            let disc =
                Discretization::new(&mesh, &crate::surface::QuadratureSpec::default()).unwrap();
            let fast = HessianPattern::new(&disc).unwrap();
            let sorted = HessianPattern::by_sorting(&disc).unwrap();
            assert_eq!(fast.symbolic().col_ptr(), sorted.symbolic().col_ptr());
            assert_eq!(fast.symbolic().row_idx(), sorted.symbolic().row_idx());
            assert_eq!(
                (fast.map, fast.map_offsets),
                (sorted.map, sorted.map_offsets)
            );
        }
    }
    use crate::surface::{icosphere, QuadratureSpec};
    use crate::terms::{Area, Bending, Flexo, Volume};

    /// The fixed-size gradient path (AVX2 where the CPU has it) gives the same bits as its
    /// baseline build, and agrees with the generic path (other summation order) to rounding.
    #[test]
    fn fixed_size_gradient_paths_agree() {
        let (mesh, mut x) = icosphere(2).unwrap();
        for (i, p) in x.iter_mut().enumerate() {
            let t = i as f64;
            p[0] *= 1.0 + 0.05 * (1.3 * t).sin();
            p[1] *= 1.0 + 0.04 * (0.7 * t).cos();
            p[2] *= 0.9 + 0.03 * (2.1 * t).sin();
        }
        let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
        let fl = Flexo::new(-3.0, [0.2, 0.3, 0.9]);
        let terms: [&dyn Term; 4] = [&Bending, &fl, &Area, &Volume];
        let mut seen = [false; 2];
        for f in 0..disc.n_faces() {
            let n = disc.stencil(f).len();
            let (mut g1, mut g2) = (vec![0.0; 3 * n], vec![0.0; 3 * n]);
            let (v1, v2) = match n {
                12 => (
                    local_grad_n::<12, true>(&disc, f, &x, None, &terms, &mut g1),
                    local_grad_body::<12, true>(&disc, f, &x, None, &terms, &mut g2),
                ),
                11 => (
                    local_grad_n::<11, true>(&disc, f, &x, None, &terms, &mut g1),
                    local_grad_body::<11, true>(&disc, f, &x, None, &terms, &mut g2),
                ),
                _ => unreachable!("icospheres have valences 5 and 6"),
            };
            seen[12 - n] = true;
            assert_eq!(v1.to_bits(), v2.to_bits(), "face {f}");
            assert!(g1.iter().zip(&g2).all(|(a, b)| a.to_bits() == b.to_bits()));
            // the generic path (taken for Hessians): the same sums in another order
            let gen = local(&disc, f, &x, &terms, Order::Hessian);
            let (v3, g3) = (gen.value, gen.grad);
            let v4 = match n {
                12 => local_grad_n::<12, false>(&disc, f, &x, None, &terms, &mut []),
                _ => local_grad_n::<11, false>(&disc, f, &x, None, &terms, &mut []),
            };
            assert!((v4 - v2).abs() <= 1e-13 * v2.abs().max(1.0), "face {f}");
            let scale = g2.iter().fold(1e-300f64, |m, a| m.max(a.abs()));
            assert!((v3 - v2).abs() <= 1e-13 * v2.abs().max(1.0), "face {f}");
            for (a, b) in g3.iter().zip(&g2) {
                assert!((a - b).abs() <= 1e-12 * scale, "face {f}: {a} vs {b}");
            }
        }
        assert_eq!(seen, [true, true]);
    }
}

#[cfg(test)]
mod precision_tests {
    use super::*;
    use crate::surface::{icosphere, QuadratureSpec};
    use crate::terms::{Area, Bending, Flexo};

    fn wobbly(level: usize) -> (crate::surface::Mesh, Vec<[f64; 3]>) {
        let (mesh, mut x) = icosphere(level).unwrap();
        for (i, p) in x.iter_mut().enumerate() {
            let t = i as f64;
            p[0] *= 1.0 + 0.05 * (1.3 * t).sin();
            p[1] *= 1.0 + 0.04 * (0.7 * t).cos();
            p[2] *= 0.9 + 0.03 * (2.1 * t).sin();
        }
        (mesh, x)
    }

    fn max_abs(v: &[f64]) -> f64 {
        v.iter().fold(0.0f64, |m, a| m.max(a.abs()))
    }

    /// Jets from position differences within each face: translating a shape by 10 container
    /// radii changes the gradient of the translation-invariant terms (bending, flexo, area)
    /// only at the rounding level of the stencil's size. With jets from absolute positions
    /// the change is ε|x| / ε h ≈ 100 times larger (measured at 10242 vertices: scaled
    /// residual noise 2.8e-7 at offset 10 against 3.6e-11 now).
    #[test]
    fn the_gradient_is_translation_invariant_to_stencil_rounding() {
        let (mesh, x) = wobbly(3);
        let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
        let fl = Flexo::new(-1.0, [0.0, 0.0, 1.0]);
        let terms: [&dyn Term; 3] = [&Bending, &fl, &Area];
        let (e0, g0) = energy_gradient(&disc, &x, &terms).unwrap();
        let c = [10.0, -7.0, 3.0];
        let xc: Vec<[f64; 3]> = x
            .iter()
            .map(|p| [p[0] + c[0], p[1] + c[1], p[2] + c[2]])
            .collect();
        let (e1, g1) = energy_gradient(&disc, &xc, &terms).unwrap();
        let d: Vec<f64> = g0.iter().zip(&g1).map(|(a, b)| a - b).collect();
        // the translated positions themselves carry rounding ε·10 per coordinate
        let rel = max_abs(&d) / max_abs(&g0);
        assert!(rel < 1e-11, "gradient change {rel:e}");
        assert!((e1 - e0).abs() < 1e-12 * e0.abs(), "{e0} vs {e1}");
    }
}
