//! The symmetry of a shape (issue 16, docs/conventions.md §8): `surface::symmetry` on a
//! C2v shape (a triaxial ellipsoid with a bump) at levels 3 and 4, against one energy
//! evaluation of the same mesh in the same run (the cost of a symmetry check in units of
//! what a Newton step already spends).

use criterion::{criterion_group, criterion_main, Criterion};
use flexovesicle::solve::AugmentedLagrangian;
use flexovesicle::surface::{
    fit_limit_positions, limit_positions, refined_sphere, symmetry, Discretization, QuadratureSpec,
    SymmetryOptions,
};
use std::hint::black_box;

fn shape(level: usize) -> (flexovesicle::surface::Mesh, Vec<[f64; 3]>) {
    let (mesh, x) = refined_sphere(level).unwrap();
    let targets: Vec<[f64; 3]> = limit_positions(&mesh, &x)
        .iter()
        .map(|&p| {
            let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            let q = [p[0] / r, p[1] / r, p[2] / r];
            let b = 1.0 + 0.3 * (-(1.0 - q[0]) * 8.0).exp();
            [1.3 * b * q[0], b * q[1], 0.7 * b * q[2]]
        })
        .collect();
    let x = fit_limit_positions(&mesh, &targets).unwrap();
    (mesh, x)
}

fn benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("symmetry");
    g.sample_size(10);
    for level in [3usize, 4] {
        let (mesh, x) = shape(level);
        let nv = mesh.n_vertices();
        g.bench_function(format!("point group, level {level} ({nv} vertices)"), |b| {
            b.iter(|| {
                black_box(
                    symmetry(&mesh, &x, [0.0, 0.0, 1.0], &SymmetryOptions::default()).unwrap(),
                )
            })
        });
        let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
        let al = AugmentedLagrangian::new(&disc, 0.0, [0.0, 0.0, 1.0], Vec::new(), 0.0);
        g.bench_function(
            format!("baseline: energy and gradient, level {level} ({nv} vertices)"),
            |b| b.iter(|| black_box(al.evaluate(&x).unwrap())),
        );
    }
    g.finish();
}

criterion_group!(group, benches);
criterion_main!(group);
