//! The library entry point end to end (`pipeline::solve`: start choice, solve, stability),
//! as a user's program or the CLI runs it. Compare with the method-level benches of the
//! same run (`axisym`: the cold solve at e = −1 is the same work minus the entry point).

use criterion::{criterion_group, criterion_main, Criterion};
use flexovesicle::model::Status;
use flexovesicle::pipeline::{solve, Problem};
use std::hint::black_box;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("pipeline");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(15));
    let axisym = Problem::axisym(1.2, 0.8, -1.0);
    g.bench_function("axisym (1.2, 0.8, e=-1)", |b| {
        b.iter(|| black_box(solve(&axisym).unwrap().energy()))
    });
    // method (ii): method (i)'s revolved start, the relaxation, six eigenvalues
    let free = Problem::fem(1.0, Some(0.8), 0.0, 3).unconfined();
    let confined = Problem::fem(1.2, Some(0.8), -1.0, 3);
    for (name, p) in [
        ("fem free prolate v=0.8 level3", free),
        ("fem confined (1.2, 0.8, e=-1) level3", confined),
    ] {
        assert_eq!(solve(&p).unwrap().status, Status::Converged);
        g.bench_function(name, |b| b.iter(|| black_box(solve(&p).unwrap().energy())));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
