//! Grid sweeps of method (i) (issue 17): a 3 × 2 grid over (a, v) at e = 0 by
//! continuation between neighbours, against the same six points solved cold — the ratio
//! is what continuation saves per point.

use criterion::{criterion_group, criterion_main, Criterion};
use flexovesicle::pipeline::{self, Problem};
use flexovesicle::sweep::{self, Axis, Grid, SweepOptions};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let grid = Grid::new(
        Axis::parse("a", "1.15:1.25:0.05").unwrap(),
        Axis::parse("v", "0.75:0.8:0.05").unwrap(),
        Axis::parse("e", "0").unwrap(),
        false,
    )
    .unwrap();
    let opts = pipeline::AxisymMethod::default().options();
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10);
    g.bench_function(
        "3 x 2 grid (1.15-1.25, 0.75-0.8, e=0) by continuation",
        |b| {
            b.iter(|| {
                let order = grid.order();
                let so = SweepOptions::default();
                let mut sink = |_: &[serde_json::Value]| Ok(());
                black_box(
                    sweep::run(
                        &grid,
                        &order,
                        &opts,
                        &so,
                        &Default::default(),
                        &mut sink,
                        &mut |_| {},
                    )
                    .unwrap(),
                )
            })
        },
    );
    g.bench_function("the same 6 points solved cold", |b| {
        b.iter(|| {
            for p in grid.points() {
                let (a, v, e) = (p.values[0], p.values[1], p.values[2]);
                black_box(pipeline::solve(&Problem::axisym(a, v, e)).unwrap());
            }
        })
    });
    g.finish();
}

criterion_group!(sweep_benches, benches);
criterion_main!(sweep_benches);
