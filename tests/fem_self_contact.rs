//! Self-contact as a constraint of method (ii) (docs/conventions.md §7,
//! `solve::self_term`): a sphere whose caps are squeezed together until its volume is too
//! small for the sheets to stay apart stops at the gap d, with non-negative pressures and
//! forces that cancel, and never crosses itself.

use flexovesicle::model::{Confinement, Params, Status};
use flexovesicle::solve::{RelaxOptions, Relaxer};
use flexovesicle::surface::{pinched_sphere, Discretization, QuadratureSpec};
use std::f64::consts::PI;

mod common;
use common::run;

/// The squeezed disc of [`pinched_sphere`].
fn pinched(level: usize, sep: f64) -> (flexovesicle::surface::Mesh, Vec<[f64; 3]>) {
    pinched_sphere(level, sep).unwrap()
}

fn area_volume(mesh: &flexovesicle::surface::Mesh, x: &[[f64; 3]]) -> (f64, f64) {
    let disc = Discretization::new(mesh, &QuadratureSpec::default()).unwrap();
    let a = flexovesicle::terms::energy(&disc, x, &[&flexovesicle::terms::Area]).unwrap();
    let v = flexovesicle::terms::energy(&disc, x, &[&flexovesicle::terms::Volume]).unwrap();
    (a, v)
}

/// The closest distinct facing pair of the fine-point rows at `x` (∞ if none within 2d).
fn closest_rows(mesh: &flexovesicle::surface::Mesh, x: &[[f64; 3]], gap: f64) -> f64 {
    let set = flexovesicle::solve::self_contact::SelfContactSet::for_solve(mesh).unwrap();
    set.constraints(x, gap, gap)
        .iter()
        .map(|c| c.distance)
        .fold(f64::INFINITY, f64::min)
}

/// The sum of the self-contact forces `Σ λ_p` of a report.
fn force_sum(r: &flexovesicle::solve::Relaxed) -> f64 {
    r.self_contact.as_ref().map_or(0.0, |sc| sc.force_sum)
}

/// The pressed disc's set-up at `level`: the mesh, the disc's area with the volume of the
/// 0.02-apart disc (`p2`), a relaxer, and the state relaxed from the 0.3-apart disc at the
/// volume of the 0.06-apart one (converged; its centre sheets about 0.0392 apart).
struct PressedDisc {
    mesh: flexovesicle::surface::Mesh,
    p2: Params,
    relaxer: Relaxer,
    r1: flexovesicle::solve::Relaxed,
}

fn pressed_disc(level: usize) -> PressedDisc {
    let (mesh, x0) = pinched(level, 0.3);
    let (a0, _) = area_volume(&mesh, &x0);
    let vol = |sep: f64| area_volume(&mesh, &pinched(level, sep).1).1 / (4.0 * PI / 3.0);
    let area = a0 / (4.0 * PI);
    let p1 = Params::new(area, Some(vol(0.06)), 0.0, Confinement::Free).unwrap();
    let p2 = Params::new(area, Some(vol(0.02)), 0.0, Confinement::Free).unwrap();
    let mut relaxer = Relaxer::new(&mesh).unwrap();
    let r1 = relaxer
        .relax(&x0, &p1, &RelaxOptions::default(), None)
        .unwrap();
    assert_eq!(r1.status, Status::Converged, "{}", r1.reason);
    PressedDisc {
        mesh,
        p2,
        relaxer,
        r1,
    }
}

/// A converged self-contact state of method (ii): the disc relaxed (without self-contact)
/// at the volume of the 0.06-apart disc has its sheets 0.0392 apart at the centre; at the
/// volume of the 0.02-apart disc they would come to 0.0204 (converged, E = 56.5057). With
/// d = 0.9 × 0.0392 as a constraint, started from the first state on its normal graph
/// (fixed normals), the solve converges (measured: 16 Newton steps, E = 56.5114454, the
/// centre in a point contact of 2 rows, pressure 143.0; with moving normals, the bench's
/// case: 22 steps, E = 56.5115644, with the pair rows; 23 steps, 56.5115120 with the
/// fine-point rows alone): every row within 1e-7 d, the proxy's closest pair
/// at d, the forces internal (their total ≈ 0), E above the unconstrained minimum, and the
/// envelope identity ∂E*/∂d = Σ λ_p (the Lagrangian's d-derivative) by central differences
/// on the normal graph (measured: 0.7749629 against 0.7749636, 9e-7).
#[test]
fn a_pressed_disc_converges_at_the_gap() {
    let PressedDisc {
        mesh,
        p2,
        mut relaxer,
        r1,
    } = pressed_disc(3);
    let d1 = closest_rows(&mesh, &r1.positions, 0.1);
    assert!((d1 - 0.0392).abs() < 1e-3, "{d1}");
    let free = relaxer
        .relax(&r1.positions, &p2, &RelaxOptions::default(), None)
        .unwrap();
    assert_eq!(free.status, Status::Converged, "{}", free.reason);
    let gap = 0.9 * d1;
    assert!(closest_rows(&mesh, &free.positions, 0.1) < 0.7 * gap);
    // on the normal graph over the first state (fixed normals): E*(d) a function of d
    // alone, whose derivative the envelope identity gives (with moving normals the state
    // also depends on the path by the tangential residual times the drift)
    let solve = |relaxer: &mut Relaxer, d: f64| {
        let opts = RelaxOptions {
            self_contact_gap: Some(d),
            fixed_normals: true,
            ..RelaxOptions::default()
        };
        relaxer.relax(&r1.positions, &p2, &opts, None).unwrap()
    };
    let r = solve(&mut relaxer, gap);
    assert_eq!(r.status, Status::Converged, "{}", r.reason);
    assert_eq!(r.self_intersections, 0);
    assert!(r.self_violation.unwrap() <= 1e-7, "{:?}", r.self_violation);
    let sc = r.self_contact.as_ref().expect("self-contact report");
    assert!(sc.pairs >= 1, "{} pairs", sc.pairs);
    assert!(sc.pressure_min.unwrap() > 0.0, "{:?}", sc.pressure_min);
    let lam = force_sum(&r);
    assert!(sc.force_total <= 1e-10 * lam, "{} of {lam}", sc.force_total);
    let closest = closest_rows(&mesh, &r.positions, 0.1);
    assert!((closest - gap).abs() <= 1e-6 * gap, "{closest} vs {gap}");
    let finer = flexovesicle::solve::self_contact::SelfContactSet::new(
        &mesh,
        flexovesicle::solve::self_contact::SelfContactOptions::default(),
    )
    .unwrap()
    .gap_min(&r.positions, 2.0 * gap)
    .unwrap();
    // one subdivision finer than the rows (docs/conventions.md §7): ≥ d (1 − 1e-6)
    // (measured: 1.1e-9 below d)
    let finer = finer.expect("the pressed pair");
    assert!(finer >= gap * (1.0 - 1e-6), "{finer} vs {gap}");
    assert!(
        r.energy > free.energy + 1e-3,
        "{} vs {}",
        r.energy,
        free.energy
    );
    // ∂E*/∂d = Σ λ_p (the PHR forces are the constrained problem's multipliers)
    let h = 1e-3 * gap;
    let (ep, em) = (solve(&mut relaxer, gap + h), solve(&mut relaxer, gap - h));
    assert_eq!(
        (ep.status, em.status),
        (Status::Converged, Status::Converged)
    );
    let de = (ep.energy - em.energy) / (2.0 * h);
    assert!(
        (de - lam).abs() <= 1e-5 * lam,
        "dE*/dd = {de}, sum of the forces {lam}"
    );
    eprintln!(
        "pressed disc: E = {}, {} Newton steps, {} rows, pressure_min {:?}, Σλ = {lam}, dE*/dd = {de}, unconstrained E = {}",
        r.energy, r.iterations, sc.pairs, sc.pressure_min, free.energy
    );
}

/// Free, at the area of a disc whose centre sheets are 0.3 apart and the volume of one
/// whose sheets are 0.02 apart, gap d = 0.05, 60 Newton steps: without the constraint the
/// sheets come closer than d (measured: converged, 0.021 apart, E = 56.52); with it no
/// iterate crosses itself and the sheets stay apart by more than the collision check's floor
/// d/4 (measured: 0.0486 after 60 steps, 8 rows pressed, E = 77.26). This relaxation is
/// hard without the constraint too (the same disc rotated off the mesh's poles ends at 300
/// steps, residual 1.5e3, unconstrained); with it, it does not converge in 300 steps.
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

/// The command line: `relax --self-contact` reports the gap it held and the self-contact
/// keys; with `--method damped` it is refused (exit 2, one line naming the option); a gap
/// larger than the start allows is refused naming the value and the allowed bound.
#[test]
fn the_self_contact_option_on_the_command_line() {
    let (code, out, err) = run(&[
        "relax",
        "--area",
        "1",
        "--volume",
        "0.5",
        "--free",
        "--level",
        "2",
        "--gap",
        "0.05",
        "--self-contact",
        "--json",
    ]);
    assert!(code == 0 || code == 1, "{code}: {err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["self_contact_gap"], 0.05);
    for key in [
        "self_contact_pairs",
        "self_contact_pressure_min",
        "self_contact_force_total",
        "self_gap_violation",
    ] {
        assert!(v.get(key).is_some(), "{key} missing");
    }
    // without the option: no constraint (null gap)
    let (_, out, _) = run(&[
        "relax", "--area", "1", "--volume", "0.5", "--free", "--level", "2", "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["self_contact_gap"].is_null());
    let (code, out, err) = run(&[
        "relax",
        "--area",
        "1",
        "--volume",
        "0.5",
        "--free",
        "--method",
        "damped",
        "--self-contact",
    ]);
    assert_eq!(code, 2);
    assert!(
        out.is_empty() && err.contains("--self-contact") && err.trim().lines().count() == 1,
        "{err}"
    );
    // the method-(i) start at (1, 0.5) has distinct parts 0.059 apart at level 3
    let (code, _, err) = run(&[
        "relax",
        "--area",
        "1",
        "--volume",
        "0.5",
        "--free",
        "--gap",
        "0.1",
        "--self-contact",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("invalid gap = 0.1") && err.contains("allowed: 0 < gap ≤"),
        "{err}"
    );
}

/// Two convex sheets closest between the samples (docs/conventions.md §7): the state of the
/// growth path to Fig. 4 at (a, v, e) = (1.3, 0.7, 10), level 3, relaxed with the gap held at
/// the fine points only (session 20, `tests/data/invagination_a1.3_v0.7_e10_level3.off`):
/// its fine-point rows are at d, but the outer sheet on the wall and the invagination face
/// each other between them 6 % closer (measured 0.009385 for d = 0.01). Relaxed again with
/// the pair rows of the solve, the state converges with the gap held on the limit surface
/// itself (the pair rows and one subdivision finer: ≥ d (1 − 1e-6)), the pressures ≥ 0.
#[test]
fn the_gap_holds_between_the_samples_where_convex_sheets_meet() {
    use flexovesicle::solve::self_contact::SelfContactSet;
    use flexovesicle::solve::self_term::SelfTerm;
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/invagination_a1.3_v0.7_e10_level3.off"
    );
    let (mesh, x) = flexovesicle::meshio::load_mesh(path).unwrap();
    let gap = 0.01;
    let set = SelfContactSet::for_solve(&mesh).unwrap();
    let between = SelfTerm::smooth_gap_min(&set, &x, gap, 2.0 * gap).expect("a close pair");
    assert!(between < 0.95 * gap, "{between}");
    let rows = set
        .constraints(&x, gap, gap)
        .iter()
        .map(|c| c.distance)
        .fold(f64::INFINITY, f64::min);
    assert!(rows > 0.99 * gap, "the fine points' proxy pairs {rows}");
    let (code, out, err) = run(&[
        "relax",
        "--area",
        "1.3",
        "--volume",
        "0.7",
        "--field",
        "10",
        "--init",
        path,
        "--self-contact",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["status"], "converged", "{}", v["reason"]);
    let gap_min = v["gap_min"].as_f64().expect("a pressed pair");
    assert!(gap_min >= gap * (1.0 - 1e-6), "{gap_min}");
    assert!(v["self_contact_pairs"].as_u64().unwrap() >= 1);
    assert!(v["self_contact_pressure_min"].as_f64().unwrap() > 0.0);
    assert!(v["self_intersections"].as_u64() == Some(0));
    eprintln!(
        "between the samples: {between} before; after E = {}, gap_min {gap_min}, {} pairs, {} steps",
        v["energy"], v["self_contact_pairs"], v["iterations"]
    );
}

/// The stability of a state held by self-contact (`Relaxer::lowest_eigenpairs`): the pressed
/// rows are equalities of the constrained second variation and add their curvature
/// `λ_p ∇²c_p`. The pressed disc (d = 0.9 × 0.0392, moving normals) is a minimum: index 0.
/// Its modes are tangent to every pressed row, and each is the curvature of the Lagrangian
/// `L = E + σA + PV + Σ λ_p c_p` (multipliers fixed) along the straight normal path
/// `x + t N v`: `L(t) − 2L(0) + L(−t) = λ vᵀMv t² + O(t⁴)` (M the lumped areas), the error
/// falling as t². Checked on the mode of the lowest eight whose rows' curvature
/// `Σ λ_p vᵀ∇²c_p v` is largest (measured: mode 6, 0.171 of λ vᵀMv = 278.1): the error
/// must lie well below it, so the operator must hold that curvature.
#[test]
fn the_stability_of_a_pressed_state_holds_its_rows() {
    use flexovesicle::solve::self_contact::SelfContactSet;
    use flexovesicle::solve::self_smooth::reproject;
    use flexovesicle::surface::limit_normals;
    let PressedDisc {
        mesh,
        p2,
        mut relaxer,
        r1,
    } = pressed_disc(3);
    let gap = 0.9 * closest_rows(&mesh, &r1.positions, 0.1);
    let opts = RelaxOptions {
        self_contact_gap: Some(gap),
        ..RelaxOptions::default()
    };
    let r = relaxer.relax(&r1.positions, &p2, &opts, None).unwrap();
    assert_eq!(r.status, Status::Converged, "{}", r.reason);
    assert!(!r.self_rows.is_empty());
    let pairs = relaxer
        .lowest_eigenpairs(&r, &p2, 8)
        .unwrap()
        .expect("the eigen-solve");
    assert!(pairs[0].value > 0.0, "index > 0: {}", pairs[0].value);
    let x = &r.positions;
    let normals = limit_normals(&mesh, x);
    let set = SelfContactSet::for_solve(&mesh).unwrap();
    let disc = relaxer.discretization();
    let mass = flexovesicle::solve::lumped_areas(disc, x);
    let moved = |v: &[f64], t: f64| -> Vec<[f64; 3]> {
        x.iter()
            .zip(&normals)
            .zip(v)
            .map(|((p, n), vi)| {
                [
                    p[0] + t * vi * n[0],
                    p[1] + t * vi * n[1],
                    p[2] + t * vi * n[2],
                ]
            })
            .collect()
    };
    // Σ λ_p c_p and E + σA + PV along the path
    let rows = |y: &[[f64; 3]]| -> f64 {
        let pts = set.limit_points(y);
        r.self_rows
            .iter()
            .map(|(l, row)| {
                l * reproject(&set, y, row, pts[row.point], gap)
                    .expect("a held row stays a strict closest point")
                    .value
            })
            .sum()
    };
    let lagrangian = |y: &[[f64; 3]]| -> f64 {
        let q =
            |t: &dyn flexovesicle::terms::Term| flexovesicle::terms::energy(disc, y, &[t]).unwrap();
        q(&flexovesicle::terms::Bending)
            + r.sigma * q(&flexovesicle::terms::Area)
            + r.pressure * q(&flexovesicle::terms::Volume)
            + rows(y)
    };
    let second = |f: &dyn Fn(&[[f64; 3]]) -> f64, v: &[f64], t: f64| {
        (f(&moved(v, t)) - 2.0 * f(x) + f(&moved(v, -t))) / (t * t)
    };
    for p in &pairs {
        // tangent to the pressed rows
        for (_, row) in &r.self_rows {
            let g = row.normal_gradient(&normals);
            let dot: f64 = g.iter().map(|&(j, gj)| gj * p.normal[j]).sum();
            let size: f64 = g.iter().map(|&(_, gj)| gj * gj).sum::<f64>().sqrt();
            assert!(
                dot.abs() <= 1e-8 * size,
                "row {}: {dot} of {size}",
                row.point
            );
        }
    }
    let curv: Vec<f64> = pairs
        .iter()
        .map(|p| second(&rows, &p.normal, 1e-3))
        .collect();
    let k = (0..pairs.len())
        .max_by(|&a, &b| curv[a].abs().total_cmp(&curv[b].abs()))
        .unwrap();
    let v = &pairs[k].normal;
    let vmv: f64 = v.iter().zip(&mass).map(|(a, m)| a * a * m).sum();
    let want = pairs[k].value * vmv;
    let (t1, t2) = (2e-3, 1e-3);
    let (e1, e2) = (
        (second(&lagrangian, v, t1) - want).abs(),
        (second(&lagrangian, v, t2) - want).abs(),
    );
    eprintln!(
        "pressed disc stability: mode {k}, λ = {}, λ vᵀMv = {want}, rows' curvature {}, errors {e1:.3e} (t = {t1}), {e2:.3e} (t = {t2})",
        pairs[k].value, curv[k]
    );
    assert!(curv[k].abs() >= 1e-4 * want.abs(), "{} of {want}", curv[k]);
    assert!(
        e2 <= 0.1 * curv[k].abs(),
        "{e2} against the rows' curvature {}",
        curv[k]
    );
    assert!(e1 / e2 > 3.0, "not O(t²): {e1} / {e2}");
}

/// One row per fine point of the self-contact term, also where the closest point of the
/// other sheet is a vertex (`SelfContactSet::constraints`, `SelfTerm::rows`). The pinched
/// disc is mirror-symmetric in z, so each fine point of its flat centre faces its own
/// mirror image, a fine vertex of the other sheet: the pair is vertex–vertex from both
/// sides. Deduplicated by the closest feature alone, one side's pair hid the other's row
/// (the point's own row was lost), and the term dropped the row of a point that moved onto
/// such a pair — a jump of S that stalled the line search at (1.3, 0.7, 100), level 3.
#[test]
fn every_point_facing_a_vertex_of_the_other_sheet_has_its_own_row() {
    use flexovesicle::solve::self_contact::SelfContactSet;
    use flexovesicle::solve::self_term::SelfTerm;
    let (mesh, x) = pinched(3, 0.02);
    let set = SelfContactSet::for_solve(&mesh).unwrap();
    let gap = 0.03;
    let n = set.fine_mesh().n_vertices();
    let term = SelfTerm {
        set: &set,
        gap,
        weights: vec![1.0; n],
        multipliers: vec![0.0; 2 * n],
        penalty: 1.0,
    };
    let rows = term.rows(&x);
    let pts = set.limit_points(&x);
    let centre: Vec<usize> = (0..pts.len())
        .filter(|&p| pts[p][0].hypot(pts[p][1]) < 0.3)
        .collect();
    assert!(centre.len() > 20, "{}", centre.len());
    for &p in &centre {
        let own: Vec<_> = rows.iter().filter(|r| r.point == p).collect();
        assert_eq!(
            own.len(),
            1,
            "fine point {p} at {:?}: {} rows",
            pts[p],
            own.len()
        );
        // no farther than its mirror image on the other sheet (twice its height), and
        // near it: the sheets are nearly flat there
        let (d, h) = (own[0].distance, 2.0 * pts[p][2].abs());
        assert!(d <= h + 1e-12 && d > 0.9 * h, "{p}: {d} against {h}");
    }
}
