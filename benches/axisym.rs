//! Method (i) timings (single core): a cold solve with contact-set discovery, a shooting
//! solve on a known topology, one continuation step, and a continuation run with a
//! topology switch, and a 200-step sweep of e over [−10, 10].

use criterion::{criterion_group, criterion_main, Criterion};
use flexovesicle::axisym::{self, continuation, AxisymOptions};
use flexovesicle::model::{Confinement, Params};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let o = AxisymOptions::default();
    let p0 = Params::new(1.2, Some(0.8), 0.0, Confinement::Confined).unwrap();
    let mut g = c.benchmark_group("axisym");
    g.sample_size(10);
    g.bench_function("cold solve (1.2, 0.8, e=0) with discovery", |b| {
        b.iter(|| black_box(axisym::solve(&p0, &o).unwrap().unwrap()))
    });
    let p1 = Params::new(1.2, Some(0.8), -1.0, Confinement::Confined).unwrap();
    g.bench_function("cold solve (1.2, 0.8, e=-1) with discovery", |b| {
        b.iter(|| black_box(axisym::solve(&p1, &o).unwrap().unwrap()))
    });
    let s0 = axisym::solve(&p0, &o).unwrap().unwrap();
    // a shooting solve on the known (ring) topology from the e = 0 state to e = -0.5
    g.bench_function(
        "shooting solve on a known topology (ring, e 0 -> -0.5)",
        |b| b.iter(|| black_box(s0.resolve(1.2, 0.8, -0.5, &o).unwrap())),
    );
    g.bench_function("one continuation step (de = -0.01)", |b| {
        b.iter(|| black_box(s0.resolve(1.2, 0.8, -0.01, &o).unwrap()))
    });
    g.bench_function("continuation e 0 -> -10 (ring -> band switch)", |b| {
        b.iter(|| {
            black_box(continuation::continue_to(
                &s0,
                continuation::Param::Field,
                -10.0,
                &o,
            ))
        })
    });
    // e from -10 to 10 in 200 steps from a solved e = -10 state: band -> ring -> none ->
    // ring -> south cap + ring (the cap opening at the pole's touch included)
    let pm = Params::new(1.2, Some(0.8), -10.0, Confinement::Confined).unwrap();
    let sm = axisym::solve(&pm, &o).unwrap().unwrap();
    let grid: Vec<f64> = (1..=200).map(|i| -10.0 + 0.1 * i as f64).collect();
    g.bench_function(
        "sweep e -10 -> 10 in 200 steps (4 topology switches)",
        |b| {
            b.iter(|| {
                let c = continuation::sweep(&sm, continuation::Param::Field, &grid, &o);
                assert!(c.reached);
                black_box(c)
            })
        },
    );
    g.finish();
}

criterion_group!(group, benches);
criterion_main!(group);
