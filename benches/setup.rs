//! The set-up of method (ii) on the level-6 icosphere (40,962 vertices, 81,920 faces):
//! the quadrature tables (`Discretization::new`), the Hessian pattern by the per-vertex
//! construction (`HessianPattern::new`, linear in the mesh size) against the reference
//! that sorts every index pair (`HessianPattern::by_sorting`, the baseline of the same
//! run), and the symbolic LDLᵀ analysis of the pattern (`Relaxer::new` does all three).
//!
//! Run: `cargo bench --bench setup` (each sample of the sorting baseline takes seconds:
//! the group runs the minimum of 10 samples).

use criterion::{criterion_group, criterion_main, Criterion};
use flexovesicle::solve::Relaxer;
use flexovesicle::surface::{refined_sphere, Discretization, QuadratureSpec};
use flexovesicle::terms::HessianPattern;
use std::hint::black_box;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let level = 6;
    let (mesh, _) = refined_sphere(level).unwrap();
    let spec = QuadratureSpec::default();
    let disc = Discretization::new(&mesh, &spec).unwrap();
    let mut g = c.benchmark_group(format!("setup_level{level}"));
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10));
    g.bench_function("quadrature", |b| {
        b.iter(|| black_box(Discretization::new(&mesh, &spec).unwrap().n_faces()))
    });
    g.bench_function("hessian_pattern", |b| {
        b.iter(|| black_box(HessianPattern::new(&disc).unwrap().symbolic().compute_nnz()))
    });
    g.bench_function("hessian_pattern_by_sorting", |b| {
        b.iter(|| {
            black_box(
                HessianPattern::by_sorting(&disc)
                    .unwrap()
                    .symbolic()
                    .compute_nnz(),
            )
        })
    });
    g.bench_function("relaxer_new", |b| {
        b.iter(|| black_box(Relaxer::new(&mesh).unwrap().mesh().n_vertices()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
