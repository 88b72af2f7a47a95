//! One confined `solve::relax` at the paper's (a, v, e) = (1.2, 0.8, 1), from the revolved
//! method-(i) equilibrium, to the default tolerances (scaled residual 1e-8, constraints
//! 1e-10, limit points inside to 1e-9), at icosphere levels 3 (642 vertices) and 4 (2,562);
//! and e = −1 (a ring contact: Clarabel chooses the contact set, the active-set Newton
//! polishes it) at level 3. Set-up (discretisation, patterns, symbolic factorisations)
//! outside the timed region. The target: level 4 from the revolved start ≤ 10 s on
//! one core.
//!
//! Second group (issue 15, the contact machinery on large contact sets): the whole method
//! (ii) solve of the pipeline (start, continuation in e where the revolved start is too
//! rough, relax; no eigenvalues) at level 4 for e = 0 (the baseline: 42 contact vertices),
//! e = 10 (155) and e = −10 (a band of about 420 contact vertices, reached by the
//! continuation in e from the revolved e = −1 shape, `Relaxer::relax_in_field`: the direct
//! step converges there): the goal is every e in [−10, 10] within 5× the e = 0 median of the
//! same run.
//!
//! Third group (issue 19, the contact subproblem at large n): the confined relax at
//! (1.2, 0.8, e = −1) from the revolved start at level 4 (timed) and 5 (one run each,
//! printed), once with Clarabel and once
//! with the interior-point method on faer's LDLᵀ (`RelaxOptions::contact_solver`), with the
//! time in the contact subproblems printed for one run of each: the ratio of the medians and
//! of the subproblem times is the speed-up.
//!
//! Fourth group (issue 15, self-contact as a constraint): the free disc pressed at its
//! centre of tests/fem_self_contact.rs at level 3 — from the disc relaxed at the volume of
//! the 0.06-apart disc to the volume of the 0.02-apart one — once without self-contact (the
//! sheets come to 0.020) and once with the gap d = 0.9 × their first distance as a
//! constraint (`RelaxOptions::self_contact_gap`): the ratio of the medians is the cost of
//! the self-contact rows, the collision check and the extended factorisation.
//!
//! Fifth group (issue 15, self-contact of convex sheets with the wall contact): the
//! invagination of the growth path to Fig. 4 at (1.3, 0.7, e = 10), level 3
//! (tests/data/invagination_a1.3_v0.7_e10_level3.off, relaxed with fine-point rows only,
//! a pair 6 % below d between the samples), relaxed in the container once without
//! self-contact and once with the gap d = 0.01 held by the fine-point and pair rows.
//!
//! Run: `RAYON_NUM_THREADS=1 cargo bench --bench confined`.

use criterion::{criterion_group, criterion_main, Criterion};
use flexovesicle::axisym::{self, AxisymOptions};
use flexovesicle::model::{Confinement, Params, Status};
use flexovesicle::solve::{start, RelaxOptions, Relaxer};
use std::hint::black_box;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("relax_confined_a1.2_v0.8");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(30));
    for (e, levels) in [(1.0, vec![3usize, 4]), (-1.0, vec![3])] {
        let p = Params::new(1.2, Some(0.8), e, Confinement::Confined).unwrap();
        let ax = axisym::solve(&p, &AxisymOptions::default())
            .unwrap()
            .unwrap();
        assert_eq!(ax.status, Status::Converged);
        for level in levels {
            let (mesh, x0) = start::revolve(level, &ax.eval.samples).unwrap();
            let mut solver = Relaxer::new(&mesh).unwrap();
            let opts = RelaxOptions::default();
            let t = std::time::Instant::now();
            let r = solver.relax(&x0, &p, &opts, None).unwrap();
            assert_eq!(r.status, Status::Converged, "{}", r.reason);
            let c = r.contact.as_ref().unwrap();
            eprintln!(
                "e = {e}, level {level}: {} vertices, {} Newton steps ({} Clarabel, {} active-set), {} contact vertices, E = {:.10} (axisym {:.10}, rel {:.2e}), one run {:.2} s",
                mesh.n_vertices(),
                r.iterations,
                c.cone_steps,
                c.polish_steps,
                c.contact_vertices,
                r.energy,
                ax.eval.energy,
                (r.energy - ax.eval.energy) / ax.eval.energy,
                t.elapsed().as_secs_f64()
            );
            g.bench_function(format!("e{e}_level{level}"), |b| {
                b.iter(|| black_box(solver.relax(&x0, &p, &opts, None).unwrap().energy))
            });
        }
    }
    g.finish();
}

fn bench_pipeline(c: &mut Criterion) {
    use flexovesicle::pipeline::{self, Method, Problem};
    let mut g = c.benchmark_group("pipeline_confined_level4_a1.2_v0.8");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(60));
    for e in [0.0, 10.0, -10.0] {
        let mut p = Problem::fem(1.2, Some(0.8), e, 4);
        if let Method::Fem(m) = &mut p.method {
            m.eigenvalues = 0;
        }
        let s = pipeline::solve(&p).unwrap();
        assert!(s.is_valid(), "e = {e}: {}", s.reason);
        g.bench_function(format!("e{e}"), |b| {
            b.iter(|| black_box(pipeline::solve(&p).unwrap().status))
        });
    }
    g.finish();
}

fn bench_contact_solver(c: &mut Criterion) {
    use flexovesicle::solve::ContactSolver;
    let mut g = c.benchmark_group("contact_solver_a1.2_v0.8_e-1");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(60));
    let p = Params::new(1.2, Some(0.8), -1.0, Confinement::Confined).unwrap();
    let ax = axisym::solve(&p, &AxisymOptions::default())
        .unwrap()
        .unwrap();
    for level in [4usize, 5] {
        let (mesh, x0) = start::revolve(level, &ax.eval.samples).unwrap();
        let mut solver = Relaxer::new(&mesh).unwrap();
        for (name, cs) in [
            ("clarabel", ContactSolver::Clarabel),
            ("ipm", ContactSolver::InteriorPoint),
        ] {
            let opts = RelaxOptions {
                contact_solver: cs,
                ..RelaxOptions::default()
            };
            let (r, timings) =
                flexovesicle::timing::scope(|| solver.relax(&x0, &p, &opts, None).unwrap());
            assert_eq!(r.status, Status::Converged, "{}", r.reason);
            let sub = timings
                .stages()
                .iter()
                .filter(|s| s.stage.ends_with("contact subproblem"))
                .map(|s| (s.seconds, s.calls))
                .fold((0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
            eprintln!(
                "level {level}, {name}: {} Newton steps, {} contact vertices, E = {:.12}, contact subproblems {:.2} s in {} calls",
                r.iterations,
                r.contact.as_ref().unwrap().contact_vertices,
                r.energy,
                sub.0,
                sub.1
            );
            if level == 4 {
                g.bench_function(format!("{name}_level{level}"), |b| {
                    b.iter(|| black_box(solver.relax(&x0, &p, &opts, None).unwrap().energy))
                });
            }
        }
    }
    g.finish();
}

fn bench_self_contact(c: &mut Criterion) {
    use flexovesicle::solve::self_contact::SelfContactSet;
    use flexovesicle::surface::{pinched_sphere, Discretization, QuadratureSpec};
    use std::f64::consts::PI;
    let level = 3;
    let (mesh, x0) = pinched_sphere(level, 0.3).unwrap();
    let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
    let measure = |x: &[[f64; 3]], t: &dyn flexovesicle::terms::Term| {
        flexovesicle::terms::energy(&disc, x, &[t]).unwrap()
    };
    let area = measure(&x0, &flexovesicle::terms::Area) / (4.0 * PI);
    let vol = |sep: f64| {
        measure(
            &pinched_sphere(level, sep).unwrap().1,
            &flexovesicle::terms::Volume,
        ) / (4.0 * PI / 3.0)
    };
    let p1 = Params::new(area, Some(vol(0.06)), 0.0, Confinement::Free).unwrap();
    let p2 = Params::new(area, Some(vol(0.02)), 0.0, Confinement::Free).unwrap();
    let mut solver = Relaxer::new(&mesh).unwrap();
    let r1 = solver
        .relax(&x0, &p1, &RelaxOptions::default(), None)
        .unwrap();
    assert_eq!(r1.status, Status::Converged);
    let rows = SelfContactSet::for_solve(&mesh).unwrap();
    let d1 = rows
        .constraints(&r1.positions, 0.1, 0.1)
        .iter()
        .map(|c| c.distance)
        .fold(f64::INFINITY, f64::min);
    let mut g = c.benchmark_group("self_contact_pressed_disc_level3");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(20));
    for (name, gap) in [("without", None), ("with_gap", Some(0.9 * d1))] {
        let opts = RelaxOptions {
            self_contact_gap: gap,
            ..RelaxOptions::default()
        };
        let t = std::time::Instant::now();
        let r = solver.relax(&r1.positions, &p2, &opts, None).unwrap();
        assert_eq!(r.status, Status::Converged, "{}", r.reason);
        eprintln!(
            "{name}: {} Newton steps, E = {:.10}, {} rows pressed, one run {:.2} s",
            r.iterations,
            r.energy,
            r.self_contact.as_ref().map_or(0, |s| s.pairs),
            t.elapsed().as_secs_f64()
        );
        g.bench_function(name, |b| {
            b.iter(|| {
                black_box(
                    solver
                        .relax(&r1.positions, &p2, &opts, None)
                        .unwrap()
                        .energy,
                )
            })
        });
    }
    g.finish();
}

fn bench_self_contact_confined(c: &mut Criterion) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/invagination_a1.3_v0.7_e10_level3.off"
    );
    let (mesh, x0) = flexovesicle::meshio::load_mesh(path).unwrap();
    let params = Params::new(1.3, Some(0.7), 10.0, Confinement::Confined).unwrap();
    let mut solver = Relaxer::new(&mesh).unwrap();
    let mut g = c.benchmark_group("self_contact_invagination_a1.3_v0.7_e10_level3");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(30));
    for (name, gap) in [("without", None), ("with_gap", Some(0.01))] {
        let opts = RelaxOptions {
            self_contact_gap: gap,
            ..RelaxOptions::default()
        };
        let t = std::time::Instant::now();
        let r = solver.relax(&x0, &params, &opts, None).unwrap();
        eprintln!(
            "{name}: {:?}, {} Newton steps, E = {:.10}, {} rows pressed, one run {:.2} s",
            r.status,
            r.iterations,
            r.energy,
            r.self_contact.as_ref().map_or(0, |s| s.pairs),
            t.elapsed().as_secs_f64()
        );
        g.bench_function(name, |b| {
            b.iter(|| black_box(solver.relax(&x0, &params, &opts, None).unwrap().energy))
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    bench,
    bench_pipeline,
    bench_contact_solver,
    bench_self_contact,
    bench_self_contact_confined
);
criterion_main!(benches);
