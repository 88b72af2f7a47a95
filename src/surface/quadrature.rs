//! Quadrature on the parameter triangle `T = {s¹, s² ≥ 0, s¹ + s² ≤ 1}` (area ½).
//!
//! * [`Rule::strang_fix6`]: the symmetric 6-point rule of degree 4 (Strang & Fix 1973;
//!   Dunavant 1985, rule 4) — the default of this crate.
//! * [`Rule::radon7`]: the symmetric 7-point rule of degree 5 (Radon 1948; Dunavant rule 5).
//! * [`Rule::collapsed_gauss`]: the `n × n` Gauss–Legendre product rule mapped to `T` by
//!   the Duffy map `(ξ, η) ↦ (ξ(1 − η), η)`: degree `2n − 2`, for reference computations.
//!
//! Near a vertex of valence 3 or ≥ 7 the curvature of the limit surface is unbounded
//! (docs/conventions.md §3); [`adaptive_points`] refines the face geometrically towards such corners
//! (the subdivision domains of Loop's scheme: at each level the three children away from the
//! corner get the base rule, the corner child is split again).

/// A quadrature rule on the unit triangle: points `#Q × 2` and weights `#Q` summing to ½.
#[derive(Debug, Clone, PartialEq)]
pub struct Rule {
    /// Parameter points `(s¹, s²)`.
    pub points: Vec<[f64; 2]>,
    /// Weights (sum ½, the area of the triangle).
    pub weights: Vec<f64>,
    /// Polynomial degree integrated exactly.
    pub degree: usize,
}

fn orbit3(a: f64, w: f64, pts: &mut Vec<[f64; 2]>, ws: &mut Vec<f64>) {
    let b = 1.0 - 2.0 * a;
    for p in [[a, a], [b, a], [a, b]] {
        pts.push(p);
        ws.push(0.5 * w);
    }
}

impl Rule {
    /// 6 points, degree 4 (Dunavant 1985, rule 4).
    pub fn strang_fix6() -> Rule {
        let (mut p, mut w) = (Vec::new(), Vec::new());
        orbit3(0.445_948_490_915_965, 0.223_381_589_678_011, &mut p, &mut w);
        orbit3(0.091_576_213_509_771, 0.109_951_743_655_322, &mut p, &mut w);
        Rule {
            points: p,
            weights: w,
            degree: 4,
        }
    }

    /// 7 points, degree 5 (Radon 1948; Dunavant 1985, rule 5).
    pub fn radon7() -> Rule {
        let s15 = 15f64.sqrt();
        let (mut p, mut w) = (vec![[1.0 / 3.0, 1.0 / 3.0]], vec![0.5 * 9.0 / 40.0]);
        orbit3((6.0 - s15) / 21.0, (155.0 - s15) / 1200.0, &mut p, &mut w);
        orbit3((6.0 + s15) / 21.0, (155.0 + s15) / 1200.0, &mut p, &mut w);
        Rule {
            points: p,
            weights: w,
            degree: 5,
        }
    }

    /// `n²` points, degree `2n − 2` (Gauss–Legendre × Gauss–Legendre with the Duffy map).
    pub fn collapsed_gauss(n: usize) -> Rule {
        let (x, w) = gauss_legendre(n);
        let (mut p, mut ws) = (Vec::new(), Vec::new());
        for i in 0..n {
            for j in 0..n {
                let xi = 0.5 * (x[i] + 1.0);
                let eta = 0.5 * (x[j] + 1.0);
                p.push([xi * (1.0 - eta), eta]);
                ws.push(0.25 * w[i] * w[j] * (1.0 - eta));
            }
        }
        Rule {
            points: p,
            weights: ws,
            degree: 2 * n - 2,
        }
    }
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on `P_n`, Golub–Welsch-free).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    let nf = n as f64;
    for i in 0..n {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * z * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 {
                1.0
            } else if n == 1 {
                z
            } else {
                p1
            };
            let pm = if n == 1 { 1.0 } else { p0 };
            dp = nf * (z * pn - pm) / (z * z - 1.0);
            let dz = pn / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

/// Quadrature points and weights on the unit triangle refined geometrically towards its
/// corners: `depth[c]` levels towards corner c (0 = no refinement): `(points, weights)`.
/// With all depths 0 this is `rule` itself.
pub fn adaptive_points(rule: &Rule, depth: [usize; 3]) -> (Vec<[f64; 2]>, Vec<f64>) {
    let mut pts = Vec::new();
    let mut ws = Vec::new();
    let tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    refine(rule, tri, depth, 1.0, &mut pts, &mut ws);
    (pts, ws)
}

fn refine(
    rule: &Rule,
    tri: [[f64; 2]; 3],
    depth: [usize; 3],
    scale: f64,
    pts: &mut Vec<[f64; 2]>,
    ws: &mut Vec<f64>,
) {
    if depth == [0; 3] {
        for (p, &w) in rule.points.iter().zip(&rule.weights) {
            let (a, b) = (p[0], p[1]);
            let c = 1.0 - a - b;
            pts.push([
                c * tri[0][0] + a * tri[1][0] + b * tri[2][0],
                c * tri[0][1] + a * tri[1][1] + b * tri[2][1],
            ]);
            ws.push(w * scale);
        }
        return;
    }
    let mid = |i: usize, j: usize| [0.5 * (tri[i][0] + tri[j][0]), 0.5 * (tri[i][1] + tri[j][1])];
    let (m01, m12, m20) = (mid(0, 1), mid(1, 2), mid(2, 0));
    let s = scale * 0.25;
    let dec = |d: usize| d.saturating_sub(1);
    refine(rule, [tri[0], m01, m20], [dec(depth[0]), 0, 0], s, pts, ws);
    refine(rule, [m01, tri[1], m12], [0, dec(depth[1]), 0], s, pts, ws);
    refine(rule, [m20, m12, tri[2]], [0, 0, dec(depth[2])], s, pts, ws);
    refine(rule, [m12, m20, m01], [0; 3], s, pts, ws);
}
