//! The gap between distinct parts of an axisymmetric membrane (docs/conventions.md §7,
//! docs/self-contact.md): the self-contact measure of method (i).
//!
//! A surface of revolution is its meridian profile (ρ(s), z(s)), s ∈ [0, L] from the south
//! axis point to the north one, turned about the axis. The 3-D distance between the
//! parallel circles through two profile points P_i = (ρ_i, z_i) and P_j is the meridian
//! distance |P_i − P_j| (same azimuth); the distance across the axis (opposite azimuths) is
//! |P_i − P̄_j| with P̄_j = (−ρ_j, z_j). Both are distances in the closed meridian curve C =
//! profile ∪ its mirror image, of length 2L, with the mirror point at the curve parameter
//! 2L − s. Two points of C are *distinct* when the shorter arc ℓ of C between them is longer
//! than c·d ([`DISTINCT_ARCLENGTHS`] = c, d the gap): across the axis that arc passes a pole,
//! so a neck of radius ρ_n is a pair at distance 2ρ_n, distinct unless it lies within c·d/2
//! of a pole. Distinct points closer than d violate self-contact (two sheets closer than the
//! bilayer allows).
//!
//! `gap_min` is the smallest distance δ over the distinct pairs that *face* each other,
//! δ < ℓ/c: on one smooth sheet, points just beyond the exclusion arc are as far apart in
//! space as along the sheet (δ ≈ ℓ ≈ c·d, and the minimum over all distinct pairs would be
//! that, whatever the shape), while facing sheets are much closer than the arc between
//! them. Every violating pair faces (δ < d < ℓ/c), so `gap_min < d` exactly when distinct
//! parts come closer than d; a profile without facing parts has no `gap_min` (None).
//!
//! Measured on the profile's samples as a polyline: segment–segment distances, pairs pruned
//! by a sweep in z, O(n log n) for a profile whose parts are apart.

/// Default gap d between distinct parts of the membrane (mid-surface to mid-surface), in
/// container radii: a bilayer of ~5 nm in a container of R = 0.5 µm (docs/conventions.md §7).
pub const DEFAULT_GAP: f64 = 0.01;

/// The largest gap d the command line accepts (container radii), and the widest a revolved
/// start's method-(i) state is solved at (`pipeline::fem`).
pub const MAX_GAP: f64 = 0.1;

/// c: two points of the closed meridian curve are distinct when the arc between them is
/// longer than c·d. With c = 2 a smooth profile whose meridian curvature radius is at least
/// 0.53 d never has distinct points closer than d (the chord of an arc 2d on a circle of
/// radius r is 2r sin(d/r) ≥ d for r ≥ 0.53 d); a tighter hairpin is a fold sharper than
/// the bilayer and counts as contact.
pub const DISTINCT_ARCLENGTHS: f64 = 2.0;

/// Where the gap of a profile is smallest.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Gap {
    /// The gap d the profile was measured against (distinctness is c·d of arc).
    pub d: f64,
    /// Smallest distance between distinct points of the closed meridian curve.
    pub gap_min: f64,
    /// The two closest points (ρ, z) of the profile (the second reflected back onto the
    /// profile when the pair lies across the axis).
    pub points: [[f64; 2]; 2],
    /// Their arc lengths from the south axis point.
    pub s: [f64; 2],
    /// Whether the closest pair lies across the axis (opposite azimuths: a neck, or a
    /// sheet against its own reflection).
    pub across_axis: bool,
}

impl Gap {
    /// Whether distinct parts come closer than d beyond `tol` (absolute).
    pub fn violated(&self, tol: f64) -> bool {
        self.gap_min < self.d - tol
    }

    /// The violation in words: `gap_min`, and where (both points and their arc lengths).
    pub fn describe(&self) -> String {
        format!(
            "distinct parts of the profile come closer than the gap d = {}: gap_min = {:.6} \
             between (ρ, z) = ({:.4}, {:.4}) at s = {:.4} and ({:.4}, {:.4}) at s = {:.4}{}",
            self.d,
            self.gap_min,
            self.points[0][0],
            self.points[0][1],
            self.s[0],
            self.points[1][0],
            self.points[1][1],
            self.s[1],
            if self.across_axis {
                " (across the axis)"
            } else {
                ""
            }
        )
    }
}

/// One segment of the closed meridian curve: end points and their curve parameters.
#[derive(Clone, Copy)]
struct Seg {
    a: [f64; 2],
    b: [f64; 2],
    ta: f64,
    tb: f64,
    mirrored: bool,
}

/// A closest pair found: distance, the two points, their curve parameters, and whether each
/// lies on the mirror image.
type Closest = (f64, [f64; 2], [f64; 2], f64, f64, bool, bool);

/// The gap of the profile polyline `pts` (ρ, z) with arc lengths `s` (increasing, from the
/// south axis point s = 0 to the north one s = L), measured against the gap `d` (module
/// doc). None when no two distinct parts face each other.
pub fn profile_gap(pts: &[[f64; 2]], s: &[f64], d: f64) -> Option<Gap> {
    profile_gap_within(pts, s, d, f64::INFINITY)
}

/// [`profile_gap`] over the facing pairs closer than `within` only (None when there is
/// none): the sweep in z then scans a band of height `within` around each segment, O(n)
/// for a profile whose parts are apart, where the full search is O(n²) on shapes with
/// facing parts far apart (a prolate's two sides).
pub fn profile_gap_within(pts: &[[f64; 2]], s: &[f64], d: f64, within: f64) -> Option<Gap> {
    assert_eq!(pts.len(), s.len());
    let n = pts.len();
    if n < 2 {
        return None;
    }
    let total = s[n - 1];
    let period = 2.0 * total;
    let exclude = DISTINCT_ARCLENGTHS * d;
    let mut segs: Vec<Seg> = Vec::with_capacity(2 * n);
    for i in 0..n - 1 {
        let (a, b) = (pts[i], pts[i + 1]);
        if (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-14 {
            continue;
        }
        segs.push(Seg {
            a,
            b,
            ta: s[i],
            tb: s[i + 1],
            mirrored: false,
        });
        segs.push(Seg {
            a: [-a[0], a[1]],
            b: [-b[0], b[1]],
            ta: period - s[i],
            tb: period - s[i + 1],
            mirrored: true,
        });
    }
    let zlo = |g: &Seg| g.a[1].min(g.b[1]);
    let zhi = |g: &Seg| g.a[1].max(g.b[1]);
    segs.sort_by(|x, y| zlo(x).total_cmp(&zlo(y)));
    // arc of the closed curve between two parameter intervals (0 when they overlap)
    let circ = |x: f64, y: f64| {
        let t = (x - y).abs().rem_euclid(period);
        t.min(period - t)
    };
    let arc_between = |g: &Seg, h: &Seg| {
        let (g0, g1) = (g.ta.min(g.tb), g.ta.max(g.tb));
        let (h0, h1) = (h.ta.min(h.tb), h.ta.max(h.tb));
        if g0 <= h1 && h0 <= g1 {
            return 0.0;
        }
        circ(g0, h0)
            .min(circ(g0, h1))
            .min(circ(g1, h0))
            .min(circ(g1, h1))
    };
    // (distance, closest points, their curve parameters, whether each is mirrored)
    let mut best: Option<Closest> = None;
    for u in 0..segs.len() {
        let g = segs[u];
        let top = zhi(&g);
        for h in &segs[u + 1..] {
            let bound = best.map_or(within, |b| b.0);
            if zlo(h) > top + bound {
                break;
            }
            // a pair of mirrored segments is the mirror of a pair of profile segments
            if g.mirrored && h.mirrored {
                continue;
            }
            // horizontal separation bounds the distance from below
            let (gx0, gx1) = (g.a[0].min(g.b[0]), g.a[0].max(g.b[0]));
            let (hx0, hx1) = (h.a[0].min(h.b[0]), h.a[0].max(h.b[0]));
            if (hx0 - gx1).max(gx0 - hx1) > bound {
                continue;
            }
            if arc_between(&g, h) <= exclude {
                continue;
            }
            let (dist, p, q) = segment_distance(g.a, g.b, h.a, h.b);
            if dist < bound {
                let (tp, tq) = (param_at(&g, p), param_at(h, q));
                let arc = circ(tp, tq);
                if arc > exclude && dist * DISTINCT_ARCLENGTHS < arc {
                    best = Some((dist, p, q, tp, tq, g.mirrored, h.mirrored));
                }
            }
        }
    }
    best.map(|(gap_min, p, q, tp, tq, mp, mq)| {
        // back onto the profile: a mirrored point reflected, its parameter 2L − s
        let back = |x: [f64; 2], t: f64, m: bool| {
            if m {
                ([-x[0], x[1]], period - t)
            } else {
                (x, t)
            }
        };
        let (p, sp) = back(p, tp, mp);
        let (q, sq) = back(q, tq, mq);
        let (points, s) = if sp <= sq {
            ([p, q], [sp, sq])
        } else {
            ([q, p], [sq, sp])
        };
        Gap {
            d,
            gap_min,
            points,
            s,
            across_axis: mp != mq,
        }
    })
}

/// The curve parameter of the point `x` on segment `g` (linear along it).
fn param_at(g: &Seg, x: [f64; 2]) -> f64 {
    let (dx, dz) = (g.b[0] - g.a[0], g.b[1] - g.a[1]);
    let l2 = dx * dx + dz * dz;
    let w = if l2 > 0.0 {
        (((x[0] - g.a[0]) * dx + (x[1] - g.a[1]) * dz) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    g.ta + w * (g.tb - g.ta)
}

/// The point of segment [a, b] closest to `p`, and the weight t ∈ [0, 1] of b in it.
pub fn closest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> ([f64; 2], f64) {
    let (dx, dz) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dz * dz;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dz) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ([a[0] + t * dx, a[1] + t * dz], t)
}

/// Distance between segments [a, b] and [c, e] in the plane, with a closest point on each
/// (0 and the crossing point when they cross).
fn segment_distance(
    a: [f64; 2],
    b: [f64; 2],
    c: [f64; 2],
    e: [f64; 2],
) -> (f64, [f64; 2], [f64; 2]) {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (d1, d2) = (orient(a, b, c), orient(a, b, e));
    let (d3, d4) = (orient(c, e, a), orient(c, e, b));
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        let w = d1 / (d1 - d2);
        let x = [c[0] + w * (e[0] - c[0]), c[1] + w * (e[1] - c[1])];
        return (0.0, x, x);
    }
    let mut best = (f64::INFINITY, a, a);
    for (p, s0, s1, flip) in [
        (a, c, e, false),
        (b, c, e, false),
        (c, a, b, true),
        (e, a, b, true),
    ] {
        let (q, _) = closest_on_segment(p, s0, s1);
        let dist = (p[0] - q[0]).hypot(p[1] - q[1]);
        if dist < best.0 {
            best = if flip { (dist, q, p) } else { (dist, p, q) };
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn arc_samples(f: impl Fn(f64) -> [f64; 2], n: usize) -> (Vec<[f64; 2]>, Vec<f64>) {
        let pts: Vec<[f64; 2]> = (0..=n).map(|i| f(i as f64 / n as f64)).collect();
        let mut s = vec![0.0];
        for w in pts.windows(2) {
            s.push(s.last().unwrap() + (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]));
        }
        (pts, s)
    }

    /// A sphere of radius r has no facing parts (a diameter 2r is more than the half
    /// arc πr/2 between its ends), so no gap; a cup (a sphere with its north half pushed in
    /// to the south one, at distance 0.05) has it at the distance of its sheets.
    #[test]
    fn sphere_has_no_facing_parts_and_a_cup_has_its_clearance() {
        let r = 0.9;
        let (pts, s) = arc_samples(|u| [r * (PI * u).sin(), -r * (PI * u).cos()], 400);
        assert!(profile_gap(&pts, &s, DEFAULT_GAP).is_none());
        let w = 0.05;
        let (pts, s) = arc_samples(
            |u| {
                if u <= 0.5 {
                    let t = PI * u;
                    [r * t.sin(), -r * t.cos()]
                } else {
                    let t = PI * (1.0 - u);
                    [(r - w) * t.sin(), -(r - w) * t.cos()]
                }
            },
            800,
        );
        let g = profile_gap(&pts, &s, DEFAULT_GAP).unwrap();
        // the polyline's chords sag by r(1 − cos(π/1600)) ≈ 2e-6 inside the circle
        assert!((g.gap_min - w).abs() < 3e-6, "{}", g.gap_min);
        assert!(!g.violated(1e-12));
        // the same cup against a gap of 0.06 is in self-contact
        assert!(profile_gap(&pts, &s, 0.06).unwrap().violated(1e-12));
    }

    /// Two parallel sheets at distance 0.004 (a U-turn of radius 0.002 joining them):
    /// the gap is their distance, not across the axis.
    #[test]
    fn hairpin_sheets_at_their_distance() {
        let w = 0.004;
        let mut pts = vec![];
        for i in 0..=100 {
            pts.push([0.3 + 0.4 * i as f64 / 100.0, -0.5]);
        }
        for i in 1..=50 {
            let t = PI * i as f64 / 50.0;
            pts.push([0.7 + 0.5 * w * t.sin(), -0.5 + 0.5 * w * (1.0 - t.cos())]);
        }
        for i in 1..=100 {
            pts.push([0.7 - 0.4 * i as f64 / 100.0, -0.5 + w]);
        }
        let mut s = vec![0.0];
        for q in pts.windows(2) {
            s.push(s.last().unwrap() + (q[1][0] - q[0][0]).hypot(q[1][1] - q[0][1]));
        }
        let g = profile_gap(&pts, &s, DEFAULT_GAP).unwrap();
        assert!((g.gap_min - w).abs() < 1e-12, "{}", g.gap_min);
        assert!(g.violated(1e-9) && !g.across_axis);
        assert!(g.describe().contains("gap_min = 0.004000"));
    }

    /// A neck: the profile passes the axis at distance ρ_n = 0.003 far from the poles; the
    /// gap is 2ρ_n across the axis.
    #[test]
    fn neck_is_measured_across_the_axis() {
        let rn = 0.003;
        let (pts, s) = arc_samples(
            |u| {
                let z = -0.8 + 1.6 * u;
                [rn + 0.5 * (2.0 * u - 1.0).powi(2), z]
            },
            2000,
        );
        // the ends are off the axis (ρ = 0.503); the neck is at s ≈ L/2, far from both
        let g = profile_gap(&pts, &s, DEFAULT_GAP).unwrap();
        assert!(g.across_axis);
        assert!((g.gap_min - 2.0 * rn).abs() < 1e-9, "{}", g.gap_min);
    }
}
