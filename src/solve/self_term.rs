//! Self-contact as a term of the augmented Lagrangian (issue 15; docs/conventions.md §7):
//! the inequality constraints `c_p = d − dist_p ≤ 0` of [`SelfContactSet`] handled by the
//! Powell–Hestenes–Rockafellar augmented Lagrangian for inequalities (Rockafellar 1973;
//! Bertsekas 1982, §3.1; Nocedal & Wright, *Numerical Optimization*, §17.4).
//!
//! **Rows.** One constraint per fine limit point p: `dist_p` is its distance to the
//! closest point of the limit surface of a distinct part that faces it
//! ([`super::self_smooth`]; found from the proxy's closest facing pair of p, with the set's
//! [`super::self_contact::ContactPoints::Fine`] point–triangle rows). Both sheets of a
//! contact carry rows; the multipliers of a flat contact are then not unique, the
//! regularised ones below are.
//!
//! **The term.** With a pressure multiplier `π_p ≥ 0` per point, a penalty `ρ` (a pressure
//! per length) and the point weights `a_p` (the lumped proxy areas of the start, fixed),
//!
//! ```text
//! S(x) = Σ_p a_p (ρ/2) [ max(0, c_p + π_p/ρ)² − (π_p/ρ)² ],
//! ∇S  = Σ_p λ_p ∇c_p,                 λ_p = a_p max(0, π_p + ρ c_p)   (a force),
//! ∇²S = Σ_{λ_p > 0} a_p ρ ∇c_p ∇c_pᵀ + λ_p ∇²c_p.
//! ```
//!
//! `S` is C¹ (C² off the kinks `c_p = −π_p/ρ`). After the inner minimisation the update is
//! `π_p ← max(0, π_p + ρ c_p)`; at a KKT point `π_p c_p = 0`, `c_p ≤ 0`, and `λ_p` are the
//! self-contact forces of the constrained problem (not of a barrier): the term leaves no
//! bias in E once the violation is below the tolerance.
//!
//! **Why not a hard constraint in the active-set step** (as for the wall): a pair's row
//! couples two far-apart stencils, so its curvature lies outside the Hessian's pattern
//! either way; here the step's sparse matrix is extended by those couplings
//! (`relax::step`), and the term needs no second working set beside the wall's.

#![allow(clippy::needless_range_loop)] // index loops mirror the formulas (coordinates)

use super::self_contact::{SelfContactReport, SelfContactSet, FACING_COS};
use super::self_smooth::{pair_row, project, SmoothRow};

/// How far beyond `d + band` (in units of d) rows are kept in an evaluation although they
/// are not pressed: rows a Newton step may press (`relax::step` adds the entering ones to
/// its model).
pub const ENTER_REACH: f64 = 0.5;

/// The self-contact term of Φ: the set, the gap, the weights and the multipliers.
#[derive(Debug, Clone)]
pub struct SelfTerm<'a> {
    /// The constraint set (fine-point rows).
    pub set: &'a SelfContactSet,
    /// The gap d (container radii).
    pub gap: f64,
    /// Point weights `a_p` (#fine points).
    pub weights: Vec<f64>,
    /// Pressure multipliers `π ≥ 0`: of the fine-point rows, then of the pair rows keyed by
    /// their fine vertex (2 #fine points).
    pub multipliers: Vec<f64>,
    /// Penalty ρ.
    pub penalty: f64,
}

/// One active or near-active row at an evaluation.
#[derive(Debug, Clone)]
pub struct SelfRow {
    /// The fine point (of a pair row: the fine vertex nearest to its side-1 point).
    pub point: usize,
    /// Its multiplier's index: `point` for a fine-point row, `#fine points + point` for a
    /// pair row.
    pub slot: usize,
    /// Its constraint: the distance to the closest point of the other sheet's limit
    /// surface ([`super::self_smooth`]).
    pub constraint: SmoothRow,
    /// `λ_p = a_p max(0, π_p + ρ c_p)`: the force magnitude.
    pub force: f64,
}

/// The term at one point `x`.
#[derive(Debug, Clone)]
pub struct SelfEval {
    /// `S(x)`.
    pub value: f64,
    /// The rows within reach ([`SelfTerm::rows`]; every row with `λ_p > 0` among them).
    pub rows: Vec<SelfRow>,
    /// `max(0, max_p c_p) / d`: the relative gap violation.
    pub violation: f64,
}

impl SelfTerm<'_> {
    /// The search band beyond d: every point with `c_p + π_p/ρ > 0` lies within it.
    fn band(&self) -> f64 {
        let pmax = self.multipliers.iter().fold(0.0f64, |m, &p| m.max(p));
        pmax / self.penalty + 1e-3 * self.gap
    }

    /// The rows at `x`: for every fine point with a facing distinct proxy pair within
    /// `reach + d`, reach = `d (1 + ENTER_REACH) + band` (the proxy's closest pair per
    /// point), the distance to the other sheet's limit surface, projected from that pair's
    /// closest point; those within reach are kept (the pressed ones within `d + band`).
    pub fn rows(&self, x: &[[f64; 3]]) -> Vec<SmoothRow> {
        self.rows_within(x, self.gap * (1.0 + ENTER_REACH) + self.band())
    }

    /// The fine-point rows closer than `reach` (from the proxy pairs closer than `reach + d`).
    fn rows_within(&self, x: &[[f64; 3]], reach: f64) -> Vec<SmoothRow> {
        let mut all = self.set.constraints(x, self.gap, reach);
        // point–triangle pairs only (a set with edge–edge rows, as the check's, must not
        // let one hide a point's row in the dedup below)
        all.retain(|c| c.face.is_some());
        all.sort_by(|a, b| {
            a.points[0]
                .cmp(&b.points[0])
                .then(b.value.total_cmp(&a.value))
        });
        all.dedup_by_key(|c| c.points[0]);
        let pts = self.set.limit_points(x);
        let normals = self.set.fine_normals(x);
        all.iter()
            .filter_map(|c| {
                let (f, s0) = self.set.triangle_parameters(c)?;
                let p = c.points[0];
                let row = project(self.set, x, p, pts[p], f, s0, self.gap);
                // the closest point must face p (the line between them within 60° of p's
                // normal, as for the proxy pair; it is along the surface normal there) and
                // lie on a distinct part
                let n = normals[p];
                let facing = (row.r[0] * n[0] + row.r[1] * n[1] + row.r[2] * n[2]).abs()
                    >= FACING_COS * row.distance;
                (row.distance < reach && facing && !self.set.near_control_face(p, row.face))
                    .then_some(row)
            })
            .collect()
    }

    /// The pair rows ([`pair_row`]) of the fine-point rows `fine` at `x`: tried only from a
    /// row whose distance is a local minimum over its fine neighbours' rows (a neighbour
    /// without a row is farther), where the closest pair of two convex sheets lies between
    /// the samples; one per fine vertex nearest to side 1's point (the closest kept). A
    /// flat contact has none (its pairs are not strict minima): its fine-point rows hold it.
    pub fn pair_rows(&self, x: &[[f64; 3]], fine: &[SmoothRow]) -> Vec<SmoothRow> {
        let mesh = self.set.fine_mesh();
        let mut dist = vec![f64::INFINITY; mesh.n_vertices()];
        for r in fine {
            dist[r.point] = dist[r.point].min(r.distance);
        }
        let mut pairs: Vec<SmoothRow> = fine
            .iter()
            .filter(|r| mesh.ring(r.point).iter().all(|&q| dist[q] >= r.distance))
            .filter_map(|r| pair_row(self.set, x, r, self.gap))
            .collect();
        pairs.sort_by(|a, b| {
            a.point
                .cmp(&b.point)
                .then(a.distance.total_cmp(&b.distance))
        });
        pairs.dedup_by_key(|c| c.point);
        pairs
    }

    /// The smallest distance between facing distinct parts of the limit surface closer than
    /// `cutoff` (None: none), from the fine-point rows and the pair rows of `set` at `x`
    /// (docs/conventions.md §7): the limit surface itself, between the samples where two
    /// convex sheets are closest there, where the proxies of any subdivision level see such
    /// a pair O(h²κ) late.
    pub fn smooth_gap_min(
        set: &SelfContactSet,
        x: &[[f64; 3]],
        gap: f64,
        cutoff: f64,
    ) -> Option<f64> {
        let term = SelfTerm {
            set,
            gap,
            weights: Vec::new(),
            multipliers: Vec::new(),
            penalty: 1.0,
        };
        let fine = term.rows_within(x, cutoff);
        let pairs = term.pair_rows(x, &fine);
        fine.iter()
            .chain(&pairs)
            .map(|r| r.distance)
            .reduce(f64::min)
    }

    /// The rows of `ev` not pressed at its point that the step `d` (`3#V`) presses to first
    /// order, `c̃_k + ∇c_k·d > 0` with `c̃_k = c_k + π_k/ρ` (indices into `ev.rows`, those in
    /// `known` left out): the rows a Newton step enters (`relax::step`).
    pub fn entering(&self, ev: &SelfEval, d: &[f64], known: &[usize]) -> Vec<usize> {
        ev.rows
            .iter()
            .enumerate()
            .filter(|(k, r)| r.force <= 0.0 && !known.contains(k))
            .filter(|(_, r)| {
                let dc: f64 = r
                    .constraint
                    .gradient()
                    .iter()
                    .map(|(j, g)| g[0] * d[3 * j] + g[1] * d[3 * j + 1] + g[2] * d[3 * j + 2])
                    .sum();
                r.constraint.value + self.multipliers[r.slot] / self.penalty + dc > 0.0
            })
            .map(|(k, _)| k)
            .collect()
    }

    /// The quadratic pieces `(a_k ρ/2)(c̃_k + ∇c_k·d)²` of the rows `rows` of `ev` (indices)
    /// as `(∇c_k on #V control points, a_k ρ, c̃_k)`: the terms a Newton step's model takes
    /// for the rows it enters ([`SelfTerm::entering`]).
    pub fn entering_pieces(
        &self,
        ev: &SelfEval,
        rows: &[usize],
        nv: usize,
    ) -> Vec<(Vec<f64>, f64, f64)> {
        rows.iter()
            .map(|&k| {
                let r = &ev.rows[k];
                let mut full = vec![0.0; 3 * nv];
                for (j, g) in r.constraint.gradient() {
                    full[3 * j..3 * j + 3].copy_from_slice(&g);
                }
                let ct = r.constraint.value + self.multipliers[r.slot] / self.penalty;
                (full, self.weight(r.slot) * self.penalty, ct)
            })
            .collect()
    }

    /// The weight of multiplier slot `k` (that of its fine point).
    fn weight(&self, k: usize) -> f64 {
        self.weights[k % self.weights.len()]
    }

    /// `S(x)`, its rows and the violation at `x`: the fine-point rows and the pair rows
    /// ([`SelfTerm::pair_rows`]).
    pub fn evaluate(&self, x: &[[f64; 3]]) -> SelfEval {
        let rho = self.penalty;
        let mut value: f64 = -self
            .multipliers
            .iter()
            .enumerate()
            .map(|(k, p)| self.weight(k) * p * p)
            .sum::<f64>()
            / (2.0 * rho);
        let mut violation = 0.0f64;
        let n = self.weights.len();
        let fine = self.rows(x);
        let pairs = self.pair_rows(x, &fine);
        // a pair row's multiplier slot: that of its fine vertex, or, where that slot holds
        // none, a neighbour's that holds one and no other pair row claims (the vertex
        // nearest to a sliding pair moves on; its pressure goes with it)
        let mut claimed: Vec<usize> = pairs.iter().map(|c| c.point).collect();
        let mesh = self.set.fine_mesh();
        let pair_slots: Vec<usize> = pairs
            .iter()
            .map(|c| {
                let k = c.point;
                if self.multipliers[n + k] > 0.0 {
                    return n + k;
                }
                match mesh
                    .ring(k)
                    .iter()
                    .copied()
                    .find(|&q| self.multipliers[n + q] > 0.0 && !claimed.contains(&q))
                {
                    Some(q) => {
                        claimed.push(q);
                        n + q
                    }
                    None => n + k,
                }
            })
            .collect();
        let rows = fine
            .into_iter()
            .map(|c| (c.point, c))
            .chain(pair_slots.into_iter().zip(pairs))
            .map(|(slot, c)| {
                let (a, pi) = (self.weight(slot), self.multipliers[slot]);
                let s = (c.value + pi / rho).max(0.0);
                value += 0.5 * a * rho * s * s;
                violation = violation.max(c.value / self.gap);
                SelfRow {
                    point: c.point,
                    slot,
                    force: a * rho * s,
                    constraint: c,
                }
            })
            .collect();
        SelfEval {
            value,
            rows,
            violation,
        }
    }

    /// `S(x)` alone (line searches).
    pub fn value(&self, x: &[[f64; 3]]) -> f64 {
        self.evaluate(x).value
    }

    /// Adds `∇S = Σ λ_p ∇c_p` to `g` (`3#V`).
    pub fn add_gradient(&self, ev: &SelfEval, g: &mut [f64]) {
        for r in ev.rows.iter().filter(|r| r.force > 0.0) {
            for (j, v) in r.constraint.gradient() {
                for k in 0..3 {
                    g[3 * j + k] += r.force * v[k];
                }
            }
        }
    }

    /// Visits `∇²S` in the normal step space `x_j = x_j⁰ + u_j n_j` as entries `(i, j, v)`
    /// (both triangles; repeated entries to be summed).
    pub fn for_each_normal_hessian(
        &self,
        ev: &SelfEval,
        normals: &[[f64; 3]],
        mut visit: impl FnMut(usize, usize, f64),
    ) {
        for r in ev.rows.iter().filter(|r| r.force > 0.0) {
            let c = &r.constraint;
            let w = self.weight(r.slot) * self.penalty;
            let gn = c.normal_gradient(normals);
            for &(i, gi) in &gn {
                for &(j, gj) in &gn {
                    visit(i, j, w * gi * gj);
                }
            }
            c.for_each_normal_hessian(normals, |i, j, v| visit(i, j, r.force * v));
        }
    }

    /// Visits `∇²S` on the control points as entries `(3i + a, 3j + b, v)` (repeated
    /// entries to be summed): for derivative tests.
    pub fn for_each_hessian(&self, ev: &SelfEval, mut visit: impl FnMut(usize, usize, f64)) {
        for r in ev.rows.iter().filter(|r| r.force > 0.0) {
            let c = &r.constraint;
            let w = self.weight(r.slot) * self.penalty;
            let g = c.gradient();
            for &(i, gi) in &g {
                for &(j, gj) in &g {
                    for a in 0..3 {
                        for b in 0..3 {
                            visit(3 * i + a, 3 * j + b, w * gi[a] * gj[b]);
                        }
                    }
                }
            }
            c.for_each_hessian_block(|i, j, blk| {
                for a in 0..3 {
                    for b in 0..3 {
                        visit(3 * i + a, 3 * j + b, r.force * blk[a][b]);
                    }
                }
            });
        }
    }

    /// The self-contact numbers of the rows of `ev` at `x` (docs/conventions.md §7): the
    /// forces `−λ_p ∇ₓc_p` on the control points, the pressure `λ_p / a_p(x)` at every
    /// pressed fine point, their smallest value, the total force (≈ 0: internal) and the
    /// largest imbalance of one row's two sides.
    pub fn report(&self, x: &[[f64; 3]], ev: &SelfEval) -> SelfContactReport {
        let n = self.set.control_mesh().n_vertices();
        let area = self.set.point_areas(x);
        let mut forces = vec![[0.0; 3]; n];
        let mut pressures = vec![0.0; area.len()];
        let mut imbalance = 0.0f64;
        let mut pairs = 0;
        for r in ev.rows.iter().filter(|r| r.force > 0.0) {
            pairs += 1;
            let mut sum = [0.0; 3];
            for (j, g) in r.constraint.gradient() {
                for k in 0..3 {
                    forces[j][k] -= r.force * g[k];
                    sum[k] -= r.force * g[k];
                }
            }
            imbalance = imbalance.max((sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]).sqrt());
            pressures[r.point] += r.force / area[r.point];
        }
        let pressure_min = ev
            .rows
            .iter()
            .filter(|r| r.force > 0.0)
            .map(|r| pressures[r.point])
            .reduce(f64::min);
        let mut total = [0.0; 3];
        for f in &forces {
            for k in 0..3 {
                total[k] += f[k];
            }
        }
        SelfContactReport {
            pairs,
            pressure_min,
            force_total: (total[0] * total[0] + total[1] * total[1] + total[2] * total[2]).sqrt(),
            pair_imbalance_max: imbalance,
            force_sum: ev.rows.iter().map(|r| r.force).sum(),
            forces,
            pressures,
        }
    }

    /// The multiplier update `π_k ← max(0, π_k + ρ c_k)` from the rows of `ev` (a slot
    /// without a row has `c_k < −π_k/ρ`: its multiplier becomes 0).
    pub fn updated_multipliers(&self, ev: &SelfEval) -> Vec<f64> {
        let mut pi = vec![0.0; self.multipliers.len()];
        for r in &ev.rows {
            pi[r.slot] = (self.multipliers[r.slot] + self.penalty * r.constraint.value).max(0.0);
        }
        pi
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::self_smooth::{pair_row, reproject};
    use crate::surface::icosphere;

    /// A sphere whose caps over r ≤ 0.4 are squeezed flat towards z = 0 until they are
    /// `sep` apart there (control point z scaled by 1 − s φ(r), φ = 1 for r ≤ 0.4, smoothly 0
    /// from r = 0.7), and its self-contact set of fine-point rows.
    fn pinched(level: usize, sep: f64) -> (crate::surface::Mesh, Vec<[f64; 3]>, SelfContactSet) {
        let (mesh, mut x) = icosphere(level).unwrap();
        let s = 1.0 - sep / 2.0;
        // a little noise: no point lies exactly over a vertex or edge of the other sheet
        // (the mirror-symmetric mesh puts them there, where the closest feature is a tie)
        let mut rng = crate::surface::proximity::tests::Rng(5);
        for p in &mut x {
            for c in p.iter_mut() {
                *c += 2e-3 * rng.next();
            }
            let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
            let t = ((r - 0.4) / 0.3).clamp(0.0, 1.0);
            let phi = 1.0 - t * t * (3.0 - 2.0 * t);
            p[2] *= 1.0 - s * phi;
        }
        let set = SelfContactSet::for_solve(&mesh).unwrap();
        (mesh, x, set)
    }

    fn term<'a>(set: &'a SelfContactSet, x: &[[f64; 3]], gap: f64, pi: f64) -> SelfTerm<'a> {
        let n = set.fine_mesh().n_vertices();
        let weights = set.point_areas(x);
        SelfTerm {
            set,
            gap,
            weights,
            multipliers: vec![pi; 2 * n],
            penalty: 1e3,
        }
    }

    fn moved(x: &[[f64; 3]], v: &[f64], h: f64) -> Vec<[f64; 3]> {
        x.iter()
            .enumerate()
            .map(|(i, p)| {
                [
                    p[0] + h * v[3 * i],
                    p[1] + h * v[3 * i + 1],
                    p[2] + h * v[3 * i + 2],
                ]
            })
            .collect()
    }

    /// A perturbation that keeps the active rows and their closest features: the flat
    /// sheets pressed together non-uniformly (the points move across the sheets, not along
    /// them).
    fn direction(x: &[[f64; 3]]) -> Vec<f64> {
        x.iter()
            .flat_map(|p| {
                let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
                let phi = (1.0 - r / 0.6).max(0.0);
                [
                    0.0,
                    0.0,
                    -p[2].signum() * phi * (1.0 + 0.3 * (3.0 * p[0]).sin()),
                ]
            })
            .collect()
    }

    /// `S` at `x` on the active rows of `ev` held (each row's point kept, its closest point
    /// on the limit surface projected anew from the row's): the smooth function whose
    /// derivatives at the point of `ev` are the term's (rows entering or leaving at their
    /// kinks c = −π/ρ left out).
    fn frozen(t: &SelfTerm<'_>, ev: &SelfEval, x: &[[f64; 3]]) -> f64 {
        let rho = t.penalty;
        let mut s = -t
            .multipliers
            .iter()
            .enumerate()
            .map(|(k, p)| t.weight(k) * p * p)
            .sum::<f64>()
            / (2.0 * rho);
        let pts = t.set.limit_points(x);
        for r in ev.rows.iter().filter(|r| r.force > 0.0) {
            let c = reproject(t.set, x, &r.constraint, pts[r.point], t.gap)
                .expect("a held pair row stays a strict closest pair");
            let z = c.value + t.multipliers[r.slot] / rho;
            s += 0.5 * t.weight(r.slot) * rho * z * z;
        }
        s
    }

    /// Pair rows (`self_smooth::pair_row`): on the noisy pinched disc strict closest pairs
    /// lie between the fine points; the distance of each, followed by Newton's method as the
    /// control points move, has the row's gradient and Hessian (Taylor: first-order
    /// remainder ∝ h², second-order ∝ h³).
    #[test]
    fn pair_rows_are_strict_closest_pairs_with_exact_derivatives() {
        let (_, x, set) = pinched(3, 0.08);
        let t = term(&set, &x, 0.085, 0.0);
        let ev = t.evaluate(&x);
        let pts = set.limit_points(&x);
        let v = direction(&x);
        let pairs: Vec<SmoothRow> = ev
            .rows
            .iter()
            .filter_map(|r| pair_row(&set, &x, &r.constraint, 0.085))
            .collect();
        assert!(!pairs.is_empty(), "no pair row");
        for c in &pairs {
            assert_eq!(c.dims, 4);
            assert!(c.own.is_some());
            let dist = |h: f64| {
                reproject(&set, &moved(&x, &v, h), c, pts[c.point], 0.085)
                    .expect("a strict closest pair")
                    .distance
            };
            assert!(
                (dist(0.0) - c.distance).abs() < 1e-15,
                "{} {}",
                dist(0.0),
                c.distance
            );
            // dc/dx·v and vᵀ∇²c v (c = d − distance)
            let gv: f64 = c
                .gradient()
                .iter()
                .map(|(j, g)| g[0] * v[3 * j] + g[1] * v[3 * j + 1] + g[2] * v[3 * j + 2])
                .sum();
            let mut hvv = 0.0;
            c.for_each_hessian_block(|i, j, b| {
                for p in 0..3 {
                    for q in 0..3 {
                        hvv += v[3 * i + p] * b[p][q] * v[3 * j + q];
                    }
                }
            });
            let cval = |h: f64| 0.085 - dist(h);
            let r1 = |h: f64| (cval(h) - cval(0.0) - h * gv).abs();
            let r2 = |h: f64| (cval(h) - cval(0.0) - h * gv - 0.5 * h * h * hvv).abs();
            let (h1, h2) = (1e-3, 5e-4);
            let o1 = (r1(h1) / r1(h2)).log2();
            let o2 = (r2(h1) / r2(h2)).log2();
            assert!(o1 > 1.9, "first-order remainder order {o1}");
            assert!(o2 > 2.8, "second-order remainder order {o2}");
        }
    }

    #[test]
    fn the_term_gradient_and_hessian_pass_taylor_tests() {
        // sheets at most 0.08 apart over r ≤ 0.4, gap 0.085: a central patch of violated
        // rows (the rim, where the facing test decides, far outside the band)
        let (_, x, set) = pinched(3, 0.08);
        let t = term(&set, &x, 0.085, 0.0);
        let ev = t.evaluate(&x);
        let active = ev.rows.iter().filter(|r| r.force > 0.0).count();
        assert!(active > 10, "{active} active rows");
        // the held rows give the term's value at the point itself
        assert!((frozen(&t, &ev, &x) - ev.value).abs() <= 1e-14 * ev.value.abs().max(1.0));
        let v = direction(&x);
        let mut g = vec![0.0; 3 * x.len()];
        t.add_gradient(&ev, &mut g);
        let mut hv = vec![0.0; 3 * x.len()];
        t.for_each_hessian(&ev, |i, j, w| hv[i] += w * v[j]);
        let g1: f64 = g.iter().zip(&v).map(|(a, b)| a * b).sum();
        let g2: f64 = hv.iter().zip(&v).map(|(a, b)| a * b).sum();
        let errs: Vec<[f64; 2]> = [1e-3, 5e-4, 2.5e-4, 1.25e-4]
            .iter()
            .map(|&h| {
                let s = frozen(&t, &ev, &moved(&x, &v, h));
                let e1 = (s - ev.value - h * g1).abs();
                let e2 = (s - ev.value - h * g1 - 0.5 * h * h * g2).abs();
                [e1, e2]
            })
            .collect();
        for w in errs.windows(2) {
            let o1 = (w[0][0] / w[1][0]).log2();
            let o2 = (w[0][1] / w[1][1]).log2();
            assert!(o1 > 1.9, "first-order Taylor order {o1}: {errs:?}");
            assert!(o2 > 2.8, "second-order Taylor order {o2}: {errs:?}");
        }
    }

    #[test]
    fn the_normal_space_hessian_is_the_second_derivative_along_normals() {
        let (mesh, x, set) = pinched(3, 0.08);
        let t = term(&set, &x, 0.085, 0.0);
        let ev = t.evaluate(&x);
        let normals = crate::surface::limit_normals(&mesh, &x);
        // inward along the normals over the flat part (the rows' features stay)
        let u: Vec<f64> = x
            .iter()
            .map(|p| {
                let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
                (1.0 - r / 0.6).max(0.0) * (1.0 + 0.3 * (3.0 * p[0]).sin())
            })
            .collect();
        let v: Vec<f64> = (0..x.len())
            .flat_map(|i| {
                [
                    u[i] * normals[i][0],
                    u[i] * normals[i][1],
                    u[i] * normals[i][2],
                ]
            })
            .collect();
        let mut hu = vec![0.0; x.len()];
        t.for_each_normal_hessian(&ev, &normals, |i, j, w| hu[i] += w * u[j]);
        let quad: f64 = hu.iter().zip(&u).map(|(a, b)| a * b).sum();
        let h = 1e-4;
        let sp = frozen(&t, &ev, &moved(&x, &v, h));
        let sm = frozen(&t, &ev, &moved(&x, &v, -h));
        let second = (sp - 2.0 * ev.value + sm) / (h * h);
        assert!(
            (second - quad).abs() <= 1e-4 * quad.abs(),
            "{second} vs {quad}"
        );
    }

    #[test]
    fn the_multiplier_update_keeps_pressures_nonnegative_and_zero_where_free() {
        let (_, x, set) = pinched(3, 0.08);
        let t = term(&set, &x, 0.085, 0.0);
        let ev = t.evaluate(&x);
        let pi = t.updated_multipliers(&ev);
        assert!(pi.iter().all(|&p| p >= 0.0));
        // the violated rows get π = ρ c > 0; the points far from the other sheet none
        for r in &ev.rows {
            if r.constraint.value > 0.0 {
                assert!((pi[r.slot] - 1e3 * r.constraint.value).abs() < 1e-12);
            }
        }
        assert!(pi.iter().filter(|&&p| p == 0.0).count() > pi.len() / 2);
        // the centre's sheets are 0.08 apart (less towards r = 0.4, where the sphere's
        // z = √(1 − r²) is scaled down the same): violation about (0.085 − 0.073)/0.085
        assert!(
            ev.violation > 0.03 && ev.violation < 0.2,
            "{}",
            ev.violation
        );
    }
}
