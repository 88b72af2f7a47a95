//! Self-contact as a constraint of method (ii) (docs/conventions.md §7,
//! `solve::self_term`): a sphere whose caps are squeezed together until its volume is too
//! small for the sheets to stay apart stops at the gap d, with non-negative pressures and
//! forces that cancel, and never crosses itself.

use flexovesicle::model::{Confinement, Params, Status};
use flexovesicle::solve::{RelaxOptions, Relaxer};
use flexovesicle::surface::{icosphere, Discretization, QuadratureSpec};
use std::f64::consts::PI;

/// A sphere whose caps over r ≤ 0.4 are squeezed flat towards z = 0 until they are `sep`
/// apart there (control point z scaled by 1 − s φ(r), φ = 1 for r ≤ 0.4, smoothly 0 from
/// r = 0.7): a red-blood-cell-like disc with a flat centre.
fn pinched(level: usize, sep: f64) -> (flexovesicle::surface::Mesh, Vec<[f64; 3]>) {
    let (mesh, mut x) = icosphere(level).unwrap();
    let s = 1.0 - sep / 2.0;
    for p in &mut x {
        let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
        let t = ((r - 0.4) / 0.3).clamp(0.0, 1.0);
        let phi = 1.0 - t * t * (3.0 - 2.0 * t);
        p[2] *= 1.0 - s * phi;
    }
    (mesh, x)
}

fn area_volume(mesh: &flexovesicle::surface::Mesh, x: &[[f64; 3]]) -> (f64, f64) {
    let disc = Discretization::new(mesh, &QuadratureSpec::default()).unwrap();
    let a = flexovesicle::terms::energy(&disc, x, &[&flexovesicle::terms::Area]).unwrap();
    let v = flexovesicle::terms::energy(&disc, x, &[&flexovesicle::terms::Volume]).unwrap();
    (a, v)
}

/// The closest distinct facing pair of the fine-point rows at `x` (∞ if none within 2d).
fn closest_rows(mesh: &flexovesicle::surface::Mesh, x: &[[f64; 3]], gap: f64) -> f64 {
    let set = flexovesicle::solve::self_contact::SelfContactSet::new(
        mesh,
        flexovesicle::solve::self_contact::SelfContactOptions {
            points: flexovesicle::solve::self_contact::ContactPoints::Fine,
            edge_edge: false,
            ..Default::default()
        },
    )
    .unwrap();
    set.constraints(x, gap, gap)
        .iter()
        .map(|c| c.distance)
        .fold(f64::INFINITY, f64::min)
}

/// Free, at the area of a disc whose centre sheets are 0.3 apart and the volume of one
/// whose sheets are 0.02 apart, gap d = 0.05, 60 Newton steps: without the constraint the
/// sheets come closer than d (measured: converged, 0.021 apart, E = 56.52); with it no
/// iterate crosses itself and the sheets stay apart by more than the collision check's floor
/// d/4 (measured: 0.0486 after 60 steps, 8 rows pressed, E = 77.26). What this case does
/// not reach yet: convergence with the constraint on (after 300 steps the residual is still
/// ~1e4; docs/conventions.md §7).
#[test]
fn a_squeezed_disc_keeps_the_gap_and_never_crosses() {
    let (mesh, x0) = pinched(3, 0.3);
    let (a0, _) = area_volume(&mesh, &x0);
    let (_, v1) = area_volume(&mesh, &pinched(3, 0.02).1);
    let params = Params::new(
        a0 / (4.0 * PI),
        Some(v1 / (4.0 * PI / 3.0)),
        0.0,
        Confinement::Free,
    )
    .unwrap();
    let gap = 0.05;
    let budget = RelaxOptions {
        max_iterations: 60,
        ..RelaxOptions::default()
    };
    let mut relaxer = Relaxer::new(&mesh).unwrap();
    let free = relaxer.relax(&x0, &params, &budget, None).unwrap();
    assert_eq!(free.status, Status::Converged, "{}", free.reason);
    let d_free = closest_rows(&mesh, &free.positions, gap);
    assert!(
        d_free < gap || free.self_intersections > 0,
        "unconstrained: closest {d_free}, {} crossings",
        free.self_intersections
    );
    let opts = RelaxOptions {
        self_contact_gap: Some(gap),
        ..budget
    };
    let r = relaxer.relax(&x0, &params, &opts, None).unwrap();
    let worst = closest_rows(&mesh, &r.positions, gap);
    assert_eq!(r.self_intersections, 0);
    assert!(
        worst > 0.25 * gap,
        "closest {worst} (unconstrained {d_free})"
    );
    assert_eq!(r.self_gap, Some(gap));
    let sc = r.self_contact.as_ref().expect("self-contact report");
    assert!(
        sc.pressure_min.is_none_or(|p| p >= 0.0),
        "{:?}",
        sc.pressure_min
    );
    let fsum: f64 = sc
        .forces
        .iter()
        .map(|f| (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt())
        .sum();
    assert!(
        sc.force_total <= 1e-9 * fsum.max(1.0),
        "{} of {fsum}",
        sc.force_total
    );
    eprintln!(
        "constrained: {:?} E = {}, closest {worst}, {} pairs; unconstrained: {:?} E = {}, closest {d_free}, {} crossings",
        r.status, r.energy, sc.pairs, free.status, free.energy, free.self_intersections
    );
}
