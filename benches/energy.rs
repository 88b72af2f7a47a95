//! Energy + gradient and sparse Hessian assembly on icospheres (issue 3 speed targets), and
//! their scaling with the mesh size (issue 19): group `scaling`, one thread, levels 5–7
//! (10,242 to 163,842 vertices), with the throughput in vertices per second, so that a cost
//! linear in the mesh size shows as a constant throughput.
//!
//! Run: `cargo bench --bench energy -- --warm-up-time 1 --measurement-time 3`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use flexovesicle::surface::{icosphere, Discretization, QuadratureSpec};
use flexovesicle::terms::{energy_gradient, hessian, Bending, Flexo, HessianPattern, Term};
use std::hint::black_box;

fn pool(n: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
}

fn bench(c: &mut Criterion) {
    let fl = Flexo::new(1.0, [0.0, 0.0, 1.0]);
    let terms: [&dyn Term; 2] = [&Bending, &fl];
    let one = pool(1);
    let two = pool(2);
    for level in [4usize, 5] {
        let (mesh, x) = icosphere(level).unwrap();
        let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
        let name = format!("energy_gradient/{}_vertices/1_thread", mesh.n_vertices());
        c.bench_function(&name, |b| {
            b.iter(|| one.install(|| energy_gradient(&disc, black_box(&x), &terms).unwrap()))
        });
        if level == 4 {
            let pat = HessianPattern::new(&disc).unwrap();
            for (t, p) in [(1, &one), (2, &two)] {
                let name = format!("hessian/{}_vertices/{t}_threads", mesh.n_vertices());
                c.bench_function(&name, |b| {
                    b.iter(|| p.install(|| hessian(&disc, black_box(&x), &terms, &pat).unwrap()))
                });
            }
        }
    }
}

/// Energy + gradient and the Hessian's numeric assembly per vertex at levels 5–7 (the
/// pattern built outside the timed region).
fn scaling(c: &mut Criterion) {
    let fl = Flexo::new(1.0, [0.0, 0.0, 1.0]);
    let terms: [&dyn Term; 2] = [&Bending, &fl];
    let one = pool(1);
    let mut g = c.benchmark_group("scaling");
    g.sample_size(10);
    for level in [5usize, 6, 7] {
        let (mesh, x) = icosphere(level).unwrap();
        let nv = mesh.n_vertices();
        let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
        let pat = HessianPattern::new(&disc).unwrap();
        g.throughput(Throughput::Elements(nv as u64));
        g.bench_function(format!("energy_gradient/{nv}_vertices"), |b| {
            b.iter(|| one.install(|| energy_gradient(&disc, black_box(&x), &terms).unwrap()))
        });
        g.bench_function(format!("hessian/{nv}_vertices"), |b| {
            b.iter(|| one.install(|| hessian(&disc, black_box(&x), &terms, &pat).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench, scaling);
criterion_main!(benches);
