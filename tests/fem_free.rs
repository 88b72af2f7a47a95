//! Free vesicles relaxed by `solve::relax` (augmented Lagrangian + Newton on the exact
//! Hessian): the round sphere as the area-only minimum at e = 0 (Willmore), convergence with
//! refinement, independence of the regulariser and of the thread count.

use flexovesicle::model::{Confinement, Params, Status};
use flexovesicle::solve::{relax, start, RelaxOptions, Relaxed};
use flexovesicle::surface::{Mesh, QuadratureSpec, Rule};
use flexovesicle::terms::score_mesh_with;
use std::f64::consts::PI;

fn free_area_only(level: usize, opts: &RelaxOptions) -> (Mesh, Relaxed) {
    let (mesh, x0) = start::spheroid(level, 1.0, 1.3).unwrap();
    let p = Params::new(1.0, None, 0.0, Confinement::Free).unwrap();
    let r = relax(&mesh, &x0, &p, opts, None).unwrap();
    (mesh, r)
}

/// A free vesicle with only its area fixed, at e = 0, from a spheroid 1 : 1.3, relaxes to
/// the round sphere: converged to the tolerances, σ ≈ 0, E ≥ 8π (Willmore) also when
/// re-evaluated with a higher-degree rule and deeper refinement at the extraordinary
/// vertices, E − 8π small.
#[test]
fn free_vesicle_with_fixed_area_relaxes_to_the_round_sphere() {
    let (mesh, r) = free_area_only(2, &RelaxOptions::default());
    eprintln!(
        "level 2: {:?} E − 8π = {:.4e}, σ = {:.2e}, residual {:.2e}, area error {:.1e}, {} Newton steps, {} outer",
        r.status, r.energy - 8.0 * PI, r.sigma, r.residual, r.area_error, r.iterations, r.outer_iterations
    );
    assert_eq!(r.status, Status::Converged, "{}", r.reason);
    assert!(r.residual <= 1e-8 && r.area_error <= 1e-10);
    assert!((r.area - 1.0).abs() <= 1e-10);
    assert!(r.energy >= 8.0 * PI - 1e-10);
    assert!(r.energy - 8.0 * PI < 1e-3, "E − 8π = {}", r.energy - 8.0 * PI);
    assert!(r.sigma.abs() < 1e-6, "σ = {}", r.sigma);
    // Re-evaluate with a finer rule.
    let fine = QuadratureSpec {
        rule: Rule::collapsed_gauss(8),
        extraordinary_depth: 8,
        singular_depth: 10,
    };
    let s = score_mesh_with(&mesh, &r.positions, 0.0, [0.0, 0.0, 1.0], &fine).unwrap();
    eprintln!("fine rule: E − 8π = {:.4e} (default rule {:.4e})", s.energy - 8.0 * PI, r.energy - 8.0 * PI);
    assert!(s.energy >= 8.0 * PI - 1e-10);
    assert!((s.energy - r.energy).abs() < 1e-4);
}

/// The converged energy does not depend on the proximal shift (the regulariser): initial
/// shifts 1e-1 and 1e-5, floors 1e-8 and 1e-12.
#[test]
fn reported_energy_is_independent_of_the_regulariser() {
    let a = free_area_only(2, &RelaxOptions { shift_init: 1e-1, shift_min: 1e-8, ..Default::default() }).1;
    let b = free_area_only(2, &RelaxOptions { shift_init: 1e-5, shift_min: 1e-12, ..Default::default() }).1;
    eprintln!(
        "E = {:.15} ({} steps) vs {:.15} ({} steps): ΔE = {:.2e}",
        a.energy, a.iterations, b.energy, b.iterations, a.energy - b.energy
    );
    assert_eq!(a.status, Status::Converged, "{}", a.reason);
    assert_eq!(b.status, Status::Converged, "{}", b.reason);
    assert!((a.energy - b.energy).abs() <= 1e-10 * a.energy);
    assert!((a.sigma - b.sigma).abs() <= 1e-8);
}

/// The same relaxation on 1 and 2 threads gives bit-identical results.
#[test]
fn relax_is_independent_of_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| free_area_only(2, &RelaxOptions::default()).1)
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.energy.to_bits(), b.energy.to_bits());
    assert_eq!(a.sigma.to_bits(), b.sigma.to_bits());
    assert_eq!(a.iterations, b.iterations);
    assert!(a
        .positions
        .iter()
        .zip(&b.positions)
        .all(|(p, q)| (0..3).all(|c| p[c].to_bits() == q[c].to_bits())));
}
