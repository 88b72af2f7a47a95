//! One `solve::relax` of a free vesicle at fixed area and volume (a = 1, v = 0.8, e = 0,
//! prolate), from the revolved axisymmetric solution, to the default tolerances (scaled
//! residual 1e-8, constraints 1e-10), at icosphere levels 3 (642 vertices) and 4 (2,562).
//! The start mesh and the solver set-up (discretisation, Hessian pattern, symbolic
//! factorisations) are built outside the timed region in `levelL`, inside it in
//! `levelL_with_setup`.
//!
//! Run: `cargo bench --bench relax` (single core: `RAYON_NUM_THREADS=1 cargo bench --bench relax`).

use criterion::{criterion_group, criterion_main, Criterion};
use flexovesicle::axisym::{self, AxisymOptions, Branch};
use flexovesicle::model::{Confinement, Params, Status};
use flexovesicle::solve::{relax, start, RelaxOptions, Relaxer};
use std::hint::black_box;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let p = Params::new(1.0, Some(0.8), 0.0, Confinement::Free).unwrap();
    let ax = axisym::solve(
        &p,
        &AxisymOptions {
            branch: Some(Branch::Prolate),
            ..Default::default()
        },
    )
    .unwrap();
    let mut g = c.benchmark_group("relax_free_a1_v0.8");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(20));
    for level in [3usize, 4] {
        let (mesh, x0) = start::revolve(level, &ax.eval.samples).unwrap();
        let mut solver = Relaxer::new(&mesh).unwrap();
        let opts = RelaxOptions::default();
        let r = solver.relax(&x0, &p, &opts, None).unwrap();
        assert_eq!(r.status, Status::Converged);
        eprintln!(
            "level {level}: {} vertices, {} Newton steps, {} factorisations, E = {:.10} (axisym {:.10})",
            mesh.n_vertices(), r.iterations, r.factorizations, r.energy, ax.eval.energy
        );
        g.bench_function(format!("level{level}"), |b| {
            b.iter(|| black_box(solver.relax(&x0, &p, &opts, None).unwrap().energy))
        });
        g.bench_function(format!("level{level}_with_setup"), |b| {
            b.iter(|| black_box(relax(&mesh, &x0, &p, &opts, None).unwrap().energy))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
