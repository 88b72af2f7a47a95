//! Free vesicles relaxed by `solve::relax` (augmented Lagrangian + Newton on the exact
//! Hessian): the round sphere as the area-only minimum at e = 0 (Willmore) with its rate of
//! convergence, the prolate branch at reduced volume 0.8 against the axisymmetric shooting
//! method, independence of the regulariser and of the thread count.

use flexovesicle::axisym::{self, AxisymOptions, AxisymSolution, Branch};
use flexovesicle::model::{Confinement, Params, Status};
use flexovesicle::solve::{relax, start, Motion, RelaxOptions, Relaxed};
use flexovesicle::surface::{Mesh, QuadratureSpec, Rule};
use flexovesicle::terms::score_mesh_with;
use std::f64::consts::PI;

mod common;

fn fine_rule() -> QuadratureSpec {
    QuadratureSpec {
        rule: Rule::collapsed_gauss(8),
        extraordinary_depth: 8,
        singular_depth: 10,
    }
}

fn orders(err: &[f64]) -> Vec<f64> {
    err.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

fn area_only(level: usize, opts: &RelaxOptions) -> (Mesh, Relaxed) {
    let (mesh, x0) = start::spheroid(level, 1.0, 1.3).unwrap();
    let p = Params::new(1.0, None, 0.0, Confinement::Free).unwrap();
    let r = relax(&mesh, &x0, &p, opts, None).unwrap();
    (mesh, r)
}

fn converged(r: &Relaxed) {
    assert_eq!(r.status, Status::Converged, "{}", r.reason);
    assert!(r.residual <= 1e-8, "residual {}", r.residual);
    assert!(r.area_error <= 1e-10, "area error {}", r.area_error);
    assert!(
        r.volume_error.is_none_or(|e| e <= 1e-10),
        "volume error {:?}",
        r.volume_error
    );
}

/// A free vesicle with only its area fixed, at e = 0, from a spheroid 1 : 1.3, relaxes to
/// the round sphere at levels 2, 3, 4: converged to the tolerances; E ≥ 8π (Willmore) also
/// when re-evaluated with a degree-15 rule and deeper refinement at the extraordinary
/// vertices; E − 8π → 0 at order ≥ 2.3 (measured 3.20e-3, 4.21e-4, 7.33e-5: orders 2.9,
/// 2.5) and σ → 0 (5.4e-5, 7.7e-6, 1.4e-6).
#[test]
fn free_vesicle_with_fixed_area_relaxes_to_the_round_sphere() {
    let levels = [2usize, 3, 4];
    let (mut de, mut sig) = (Vec::new(), Vec::new());
    for &l in &levels {
        let (mesh, r) = area_only(l, &RelaxOptions::default());
        converged(&r);
        assert!((r.area - 1.0).abs() <= 1e-10);
        assert!(r.energy >= 8.0 * PI - 1e-10);
        let s = score_mesh_with(&mesh, &r.positions, 0.0, [0.0, 0.0, 1.0], &fine_rule()).unwrap();
        assert!(
            s.energy >= 8.0 * PI - 1e-10,
            "fine rule: E − 8π = {}",
            s.energy - 8.0 * PI
        );
        eprintln!(
            "level {l}: E − 8π = {:.3e} (fine rule {:.3e}), σ = {:.2e}, residual {:.1e}, tangential {:.1e}, {} Newton steps",
            r.energy - 8.0 * PI, s.energy - 8.0 * PI, r.sigma, r.residual, r.tangential_residual, r.iterations
        );
        de.push(r.energy - 8.0 * PI);
        sig.push(r.sigma.abs());
    }
    let o = orders(&de);
    eprintln!("orders of E − 8π: {o:.2?}; of σ: {:.2?}", orders(&sig));
    assert!(de.windows(2).all(|w| w[1] < w[0]) && sig.windows(2).all(|w| w[1] < w[0]));
    assert!(o.iter().all(|&x| x >= 2.3), "orders {o:?}");
    assert!(*sig.last().unwrap() < 1e-5);
}

/// With unrestricted motion of the control points (`Motion::Full`, 3#V unknowns) the same
/// problem converges too, the full residual (tangential components included) below 1e-8,
/// to a lower energy than with normal motion (the vertex distribution relaxes as well).
#[test]
fn full_motion_reaches_the_full_discrete_stationary_point() {
    let (mesh, r) = area_only(
        2,
        &RelaxOptions {
            motion: Motion::Full,
            ..Default::default()
        },
    );
    converged(&r);
    assert!(r.tangential_residual <= 1e-8);
    let s = score_mesh_with(&mesh, &r.positions, 0.0, [0.0, 0.0, 1.0], &fine_rule()).unwrap();
    eprintln!(
        "full motion, level 2: E − 8π = {:.3e} (fine {:.3e}), σ = {:.1e}",
        r.energy - 8.0 * PI,
        s.energy - 8.0 * PI,
        r.sigma
    );
    assert!(r.energy >= 8.0 * PI - 1e-10 && s.energy >= 8.0 * PI - 1e-10);
    let normal = area_only(2, &RelaxOptions::default()).1;
    assert!(r.energy < normal.energy);
    assert!(r.sigma.abs() < 1e-8);
}

/// Method (i)'s free vesicle at a = 1, reduced volume `v`, field `e` on `branch`.
fn free_branch(v: f64, e: f64, branch: Branch) -> (Params, AxisymSolution) {
    let p = Params::new(1.0, Some(v), e, Confinement::Free).unwrap();
    let ax = axisym::solve(
        &p,
        &AxisymOptions {
            branch: Some(branch),
            ..Default::default()
        },
    )
    .unwrap()
    .unwrap();
    assert_eq!(ax.status, Status::Converged);
    (p, ax)
}

fn prolate() -> (Params, AxisymSolution) {
    free_branch(0.8, 0.0, Branch::Prolate)
}

fn revolved_fem(level: usize, p: &Params, ax: &AxisymSolution, opts: &RelaxOptions) -> Relaxed {
    let (mesh, x0) = start::revolve(level, &ax.eval.samples).unwrap();
    relax(&mesh, &x0, p, opts, None).unwrap()
}

/// Free vesicle, e = 0, a = 1, v = 0.8, prolate: from the revolved axisymmetric profile,
/// relaxed at fixed area and volume, against `axisym::solve` (E = 34.87018): relative
/// energy difference 8.4e-4 at level 2, 1.0e-4 at level 3 (order 3.1; 1.8e-5 at level 4,
/// not run here); σ and P agree to the same order.
#[test]
fn prolate_free_vesicle_at_reduced_volume_0_8_matches_the_axisymmetric_solution() {
    let (p, ax) = prolate();
    let mut rel = Vec::new();
    for l in [2usize, 3] {
        let r = revolved_fem(l, &p, &ax, &RelaxOptions::default());
        converged(&r);
        let d = (r.energy - ax.eval.energy) / ax.eval.energy;
        eprintln!(
            "level {l}: E = {:.8} vs {:.8} (rel {:.2e}); σ = {:.5} vs {:.5}; P = {:.5} vs {:.5}; {} Newton steps",
            r.energy, ax.eval.energy, d, r.sigma, ax.sigma, r.pressure, ax.pressure, r.iterations
        );
        assert!((r.volume - 0.8).abs() <= 1e-10 * 0.8 + 1e-14);
        assert!((r.sigma - ax.sigma).abs() <= 0.02 * ax.sigma.abs());
        assert!((r.pressure - ax.pressure).abs() <= 0.02 * ax.pressure.abs());
        rel.push(d.abs());
    }
    assert!(rel[1] < rel[0] / 4.0, "{rel:?}");
    assert!(rel[1] < 2e-4, "{rel:?}");
}

/// The converged energy does not depend on the proximal shift (the regulariser) when the
/// stationary point is that of the discrete problem (`Motion::Full`): initial shifts 1e-1
/// and 1e-5, floors 1e-8 and 1e-12, area-only sphere at level 2 (measured ΔE ≈ 1e-14).
#[test]
fn reported_energy_is_independent_of_the_regulariser() {
    let full = |init: f64, min: f64| {
        area_only(
            2,
            &RelaxOptions {
                motion: Motion::Full,
                shift_init: init,
                shift_min: min,
                ..Default::default()
            },
        )
        .1
    };
    let (a, b) = (full(1e-1, 1e-8), full(1e-5, 1e-12));
    eprintln!(
        "full motion: E = {:.15} ({} steps) vs {:.15} ({} steps): ΔE = {:.2e}",
        a.energy,
        a.iterations,
        b.energy,
        b.iterations,
        a.energy - b.energy
    );
    converged(&a);
    converged(&b);
    assert!((a.energy - b.energy).abs() <= 1e-10 * a.energy);
    assert!((a.sigma - b.sigma).abs() <= 1e-8);
}

/// With normal motion the stationary shape is that of the vertex distribution the path
/// leads to, so the shift changes it, but far below the discretisation error: prolate
/// v = 0.8 at level 2, |ΔE| ≤ 1e-2 |E − E_axisym| (measured ΔE = 2.1e-5 against an error
/// of 2.9e-2, i.e. ΔE/E = 6e-7).
#[test]
fn normal_motion_depends_on_the_regulariser_only_below_the_discretisation_error() {
    let (p, ax) = prolate();
    let a = revolved_fem(
        2,
        &p,
        &ax,
        &RelaxOptions {
            shift_init: 1e-1,
            shift_min: 1e-8,
            ..Default::default()
        },
    );
    let b = revolved_fem(
        2,
        &p,
        &ax,
        &RelaxOptions {
            shift_init: 1e-5,
            shift_min: 1e-12,
            ..Default::default()
        },
    );
    eprintln!(
        "normal motion: E = {:.12} vs {:.12}: ΔE = {:.2e}; discretisation error {:.2e}",
        a.energy,
        b.energy,
        a.energy - b.energy,
        a.energy - ax.eval.energy
    );
    converged(&a);
    converged(&b);
    assert!((a.energy - b.energy).abs() <= 1e-2 * (a.energy - ax.eval.energy).abs());
}

/// The same relaxation on 1 and 2 threads gives bit-identical results.
#[test]
fn relax_is_independent_of_the_thread_count() {
    let (p, ax) = prolate();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| revolved_fem(2, &p, &ax, &RelaxOptions::default()))
    };
    let (a, b) = (run(1), run(2));
    converged(&a);
    assert_eq!(a.energy.to_bits(), b.energy.to_bits());
    assert_eq!(a.sigma.to_bits(), b.sigma.to_bits());
    assert_eq!(a.pressure.to_bits(), b.pressure.to_bits());
    assert_eq!(a.iterations, b.iterations);
    assert!(a
        .positions
        .iter()
        .zip(&b.positions)
        .all(|(p, q)| (0..3).all(|c| p[c].to_bits() == q[c].to_bits())));
}

/// Bad input is an error, not a status: full motion in the container (not implemented),
/// a wrong number of control points.
#[test]
fn bad_input_is_rejected() {
    let (mesh, x0) = start::sphere(1, 1.0).unwrap();
    // In the container only normal steps are implemented: full motion is refused.
    let confined = Params::new(1.0, Some(0.9), 0.0, Confinement::Confined).unwrap();
    let full = RelaxOptions {
        motion: Motion::Full,
        ..Default::default()
    };
    let err = relax(&mesh, &x0, &confined, &full, None).unwrap_err();
    assert!(err.to_string().contains("normal steps"), "{err}");
    let free = Params::new(1.0, None, 0.0, Confinement::Free).unwrap();
    assert!(relax(&mesh, &x0[1..], &free, &RelaxOptions::default(), None).is_err());
    assert!(relax(
        &mesh,
        &x0,
        &free,
        &RelaxOptions {
            tolerance: -1.0,
            ..Default::default()
        },
        None
    )
    .is_err());
}

/// In a field e = ±1 (along z, the axis), the prolate vesicle at a = 1, v = 0.8 against
/// `axisym::solve`: relative energy difference 6.6e-4 → 8.2e-5 (e = 1) and 1.2e-3 → 1.4e-4
/// (e = −1) from level 2 to 3 (order ≈ 3).
#[test]
fn prolate_in_a_field_matches_the_axisymmetric_solution() {
    for e in [1.0, -1.0] {
        let (p, ax) = free_branch(0.8, e, Branch::Prolate);
        let mut rel = Vec::new();
        for l in [2usize, 3] {
            let r = revolved_fem(l, &p, &ax, &RelaxOptions::default());
            converged(&r);
            let d = (r.energy - ax.eval.energy) / ax.eval.energy;
            eprintln!(
                "e = {e}, level {l}: E = {:.8} vs {:.8} (rel {d:.2e}), flexo {:.6} vs {:.6}",
                r.energy, ax.eval.energy, r.flexo, ax.eval.flexo
            );
            rel.push(d.abs());
        }
        assert!(rel[1] < rel[0] / 4.0 && rel[1] < 3e-4, "e = {e}: {rel:?}");
    }
}

/// Envelope identities of docs/conventions.md §1 for the discrete solution (level 2, e = 1, warm
/// starts from the converged state with a reusable `Relaxer`, on the normal graph over it:
/// `fixed_normals`): central differences of E* in a, v, e (h = 1e-4) against −4πσ,
/// −(4π/3)P and ½∫((f·n)² − 1) dA = flexo/e. Measured relative differences 5.5e-8, 5.1e-8,
/// 1.7e-10 (with normals moving with the iterate the path added tangential noise: 3e-6,
/// 4e-5, 9e-6).
#[test]
fn envelope_identities_hold_for_the_discrete_solution() {
    let e = 1.0;
    let (p, ax) = free_branch(0.8, e, Branch::Prolate);
    let (mesh, x0) = start::revolve(2, &ax.eval.samples).unwrap();
    let mut solver = flexovesicle::solve::Relaxer::new(&mesh).unwrap();
    let opts = RelaxOptions::default();
    let r0 = solver.relax(&x0, &p, &opts, None).unwrap();
    converged(&r0);
    let h = 1e-4;
    let graph = RelaxOptions {
        fixed_normals: true,
        ..opts.clone()
    };
    let err = common::envelope_errors(&r0, (1.0, 0.8, e), h, |a, v, f| {
        let q = Params::new(a, Some(v), f, Confinement::Free).unwrap();
        let r = solver.relax(&r0.positions, &q, &graph, None).unwrap();
        converged(&r);
        r.energy
    });
    assert!(
        err[0] <= 1e-6 && err[1] <= 1e-6 && err[2] <= 1e-8,
        "{err:?}"
    );
}

/// Free vesicle, e = 0, a = 1, v = 0.65, oblate (discocyte) branch, from the revolved
/// profile, against `axisym::solve` (E = 45.89825): relative energy difference 4.9e-4 at
/// level 2, 5.0e-5 at level 3 (order 3.3).
#[test]
fn oblate_free_vesicle_at_reduced_volume_0_65_matches_the_axisymmetric_solution() {
    let (p, ax) = free_branch(0.65, 0.0, Branch::Oblate);
    let mut rel = Vec::new();
    for l in [2usize, 3] {
        let r = revolved_fem(l, &p, &ax, &RelaxOptions::default());
        converged(&r);
        let d = (r.energy - ax.eval.energy) / ax.eval.energy;
        eprintln!("oblate level {l}: E = {:.8} vs {:.8} (rel {d:.2e}); σ = {:.5} vs {:.5}; P = {:.5} vs {:.5}", r.energy, ax.eval.energy, r.sigma, ax.sigma, r.pressure, ax.pressure);
        rel.push(d.abs());
    }
    assert!(rel[1] < rel[0] / 4.0 && rel[1] < 1e-4, "{rel:?}");
}

/// The JSON summary carries the keys of docs/conventions.md §5 with the solution's values.
#[test]
fn json_summary_has_the_design_keys() {
    let (mesh, r) = area_only(2, &RelaxOptions::default());
    let p = Params::new(1.0, None, 0.0, Confinement::Free).unwrap();
    let j = flexovesicle::pipeline::report::fem_json(&r, &p, &mesh);
    for k in [
        "method",
        "area",
        "volume",
        "field",
        "energy",
        "bending",
        "flexo",
        "sigma",
        "pressure",
        "converged",
        "residual",
        "contact_pressure_min",
        "line_force_min",
        "wall_force_total",
        "delta_p",
        "status",
        "reduced_volume",
        "field_area",
        "vertices",
        "faces",
        "contact_fraction",
        "lowest_eigenvalues",
    ] {
        assert!(j.get(k).is_some(), "missing key {k}");
    }
    assert_eq!(j["method"], "fem");
    assert_eq!(j["status"], "converged");
    assert_eq!(j["converged"], true);
    assert_eq!(j["energy"].as_f64().unwrap(), r.energy);
    assert_eq!(j["vertices"].as_u64().unwrap(), 162);
}

/// Stability: the lowest eigenvalues of the constrained second variation (normal
/// displacements, lumped mass, tangent space of A and V, rigid motions deflated). Round
/// sphere at fixed area (σ = 0): the continuum values are (l−1)l(l+1)(l+2) for l ≥ 2,
/// i.e. 24 (5-fold) and 120 (7-fold); measured 20.08 / 87.6 at level 2 and 22.94 / 110.8
/// at level 3 (errors falling by 3.7 and 2.8), multiplets complete (the rotations of the
/// round shape are tangential and not deflated). Prolate minimum at v = 0.8: positive.
#[test]
fn lowest_eigenvalues_match_the_sphere_spectrum_and_are_positive_at_minima() {
    let p = Params::new(1.0, None, 0.0, Confinement::Free).unwrap();
    let mut err2 = Vec::new();
    let mut err3 = Vec::new();
    for level in [2usize, 3] {
        let (mesh, x0) = start::sphere(level, 1.0).unwrap();
        let mut solver = flexovesicle::solve::Relaxer::new(&mesh).unwrap();
        let r = solver
            .relax(&x0, &p, &RelaxOptions::default(), None)
            .unwrap();
        converged(&r);
        let l = solver.lowest_eigenvalues(&r, &p, 13).unwrap().unwrap();
        eprintln!("sphere, level {level}: lowest eigenvalues {l:.3?}");
        // the sparse (shift-invert block Krylov) path gives the same spectrum, multiplets
        // included
        let ls = solver
            .lowest_eigenvalues_sparse(&r, &p, 13)
            .unwrap()
            .unwrap();
        for (a, b) in l.iter().zip(&ls) {
            assert!(
                (a - b).abs() <= 1e-7 * a.abs().max(1.0),
                "dense {l:?} vs sparse {ls:?}"
            );
        }
        let (l2, l3) = (&l[0..5], &l[5..12]);
        assert!(
            l2.iter().all(|v| (v - l2[0]).abs() < 0.02 * l2[0]),
            "l = 2 multiplet {l2:?}"
        );
        assert!(
            l3.iter().all(|v| (v - l3[0]).abs() < 0.02 * l3[0]),
            "l = 3 multiplet {l3:?}"
        );
        assert!(l[12] > 1.5 * l3[6]);
        err2.push((l2[0] - 24.0).abs() / 24.0);
        err3.push((l3[0] - 120.0).abs() / 120.0);
    }
    assert!(err2[1] < err2[0] / 2.0 && err2[1] < 0.06, "{err2:?}");
    assert!(err3[1] < err3[0] / 2.0 && err3[1] < 0.1, "{err3:?}");
    let (p, ax) = prolate();
    let (mesh, x0) = start::revolve(2, &ax.eval.samples).unwrap();
    let mut solver = flexovesicle::solve::Relaxer::new(&mesh).unwrap();
    let r = solver
        .relax(&x0, &p, &RelaxOptions::default(), None)
        .unwrap();
    converged(&r);
    let l = solver.lowest_eigenvalues(&r, &p, 6).unwrap().unwrap();
    eprintln!("prolate v = 0.8, level 2: lowest eigenvalues {l:.4?}");
    assert!(l[0] > 0.0);
}

/// The argmin L-BFGS warm-up far from the solution: from a crude spheroid start
/// (Φ ≈ 287 against E ≈ 34.9 at the end) 20 quasi-Newton steps lower Φ and save Newton
/// steps; the run still converges to the tolerances (measured at level 3: 22 → 13 Newton
/// steps).
#[test]
fn lbfgs_warmup_saves_newton_steps_from_a_far_start() {
    let p = Params::new(1.0, Some(0.8), 0.0, Confinement::Free).unwrap();
    let (mesh, x0) = start::spheroid(2, 1.0, 1.3).unwrap();
    let cold = relax(&mesh, &x0, &p, &RelaxOptions::default(), None).unwrap();
    let opts = RelaxOptions {
        lbfgs_iterations: 20,
        ..Default::default()
    };
    let warm = relax(&mesh, &x0, &p, &opts, None).unwrap();
    converged(&cold);
    converged(&warm);
    let w = warm.warmup.as_ref().expect("warm-up ran");
    assert!(w.iterations > 0 && w.phi_end < 0.5 * w.phi_start, "{w:?}");
    assert!(
        warm.iterations < cold.iterations,
        "{} vs {}",
        warm.iterations,
        cold.iterations
    );
    assert!(cold.warmup.is_none());
}

/// An up–down asymmetric free vesicle: the stomatocyte at (a, v, e) = (1.2, 0.8, 1). Its
/// discrete gradient has a component along the normal trace of the axial translation (a
/// rigid motion only up to a tangential reparametrisation, which the discrete energy
/// feels): with it in the step's gradient every step drifted along the pinned trace and
/// level 3 ended after 300 Newton steps at residual 5.1e-8. It converges, and approaches
/// method (i) with refinement.
#[test]
fn an_asymmetric_free_vesicle_converges() {
    let p = Params::new(1.2, Some(0.8), 1.0, Confinement::Free).unwrap();
    let ax = axisym::solve(&p, &AxisymOptions::default())
        .unwrap()
        .unwrap();
    assert_eq!(ax.status, Status::Converged);
    let mut rel = Vec::new();
    for l in [3usize, 4] {
        let r = revolved_fem(l, &p, &ax, &RelaxOptions::default());
        converged(&r);
        assert!(
            r.iterations < 50,
            "level {l}: {} Newton steps",
            r.iterations
        );
        rel.push(((r.energy - ax.eval.energy) / ax.eval.energy).abs());
    }
    assert!(rel[1] < rel[0] / 2.0 && rel[1] < 1e-2, "{rel:?}");
}
