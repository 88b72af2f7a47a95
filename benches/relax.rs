//! One `solve::relax` of a free vesicle at fixed area and volume (a = 1, v = 0.8, e = 0,
//! prolate), from the revolved axisymmetric solution, to the default tolerances (scaled
//! residual 1e-8, constraints 1e-10), at icosphere levels 3 (642 vertices) and 4 (2,562).
//! The start mesh and the solver set-up (discretisation, Hessian pattern, symbolic
//! factorisations) are built outside the timed region in `levelL`, inside it in
//! `levelL_with_setup`.
//!
//! Also `newton_spheroid_start/level3`: the same problem from `start::spheroid` (the start
//! of the damped comparison).
//!
//! Run: `cargo bench --bench relax` (single core: `RAYON_NUM_THREADS=1 cargo bench --bench relax`).
//!
//! Baseline comparison (not criterion: the damped runs are capped): with
//! `DAMPED_COMPARE=<cap seconds>` (e.g. `DAMPED_COMPARE=20 cargo bench --bench relax`) the
//! bench first prints, for the free prolate a = 1, v = 0.8, e = 0 at level 3 from
//! `start::spheroid`, Newton (`solve::relax`, default tolerances) against the paper's damped
//! dynamics (`solve::relax_damped`, default options, penalties 1e6 and 1e8) under the cap: the
//! energy error each reached against Newton's converged energy and method (i), and the wall
//! time each needed to stay within 1e-1 … 1e-4 of Newton's energy. `DAMPED_COMPARE_ONLY=1`
//! skips the criterion benches.

use criterion::{criterion_group, Criterion};
use flexovesicle::axisym::{self, AxisymOptions, Branch};
use flexovesicle::model::{Confinement, Params, Status};
use flexovesicle::solve::{relax, relax_damped, start, DampedOptions, RelaxOptions, Relaxer};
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
    .unwrap()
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
    let (mesh, x0) = start::spheroid(3, 1.0, start::spheroid_aspect(0.8, true).unwrap()).unwrap();
    let opts = RelaxOptions::default();
    let mut g = c.benchmark_group("newton_spheroid_start");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(20));
    g.bench_function("level3", |b| {
        b.iter(|| black_box(relax(&mesh, &x0, &p, &opts, None).unwrap().energy))
    });
    g.finish();
}

/// The first time after which `|E − e_ref| ≤ eps` holds for every later sample of `h`
/// (`(wall s, E)`, time order).
fn time_to(h: &[(f64, f64)], e_ref: f64, eps: f64) -> Option<f64> {
    let mut t = None;
    for &(w, e) in h.iter().rev() {
        if (e - e_ref).abs() <= eps {
            t = Some(w);
        } else {
            break;
        }
    }
    t
}

/// Newton against damped dynamics under a wall-clock cap (module documentation).
fn compare(cap: f64) {
    let p = Params::new(1.0, Some(0.8), 0.0, Confinement::Free).unwrap();
    let ax = axisym::solve(
        &p,
        &AxisymOptions {
            branch: Some(Branch::Prolate),
            ..Default::default()
        },
    )
    .unwrap()
    .unwrap();
    let (mesh, x0) = start::spheroid(3, 1.0, start::spheroid_aspect(0.8, true).unwrap()).unwrap();
    let t0 = std::time::Instant::now();
    let mut hn = Vec::new();
    let mut obs =
        |pr: &flexovesicle::solve::Progress| hn.push((t0.elapsed().as_secs_f64(), pr.energy));
    let n = relax(&mesh, &x0, &p, &RelaxOptions::default(), Some(&mut obs)).unwrap();
    let tn = t0.elapsed().as_secs_f64();
    hn.push((tn, n.energy));
    println!(
        "free prolate a = 1, v = 0.8, e = 0, level 3 ({} vertices), start: spheroid",
        mesh.n_vertices()
    );
    println!("method (i)  E = {:.10}", ax.eval.energy);
    println!(
        "newton      E = {:.10} ({:?}, {} steps, {:.3} s; E − E(i) = {:.3e}; σ = {:.6}, P = {:.6})",
        n.energy,
        n.status,
        n.iterations,
        tn,
        n.energy - ax.eval.energy,
        n.sigma,
        n.pressure
    );
    let epss = [1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4];
    for k in [1e6, 1e8] {
        let opts = DampedOptions {
            time_cap: cap,
            area_penalty: k,
            volume_penalty: k,
            ..Default::default()
        };
        let r = relax_damped(&mesh, &x0, &p, &opts, None).unwrap();
        let a_bar = 4.0 * std::f64::consts::PI;
        let v_bar = a_bar / 3.0 * 0.8;
        let bias = -n.sigma * r.area_error * a_bar - n.pressure * r.volume_error.unwrap() * v_bar;
        println!(
            "damped k = {k:.0e}: {:?} after {} steps, {:.3} s (cap {cap} s): E = {:.10}, E − E_newton = {:.3e}, E − E(i) = {:.3e}; ΔA/A = {:.2e}, ΔV/V = {:.2e} (first-order penalty bias −σΔA − PΔV = {:.3e}); σ ≈ {:.6}, P ≈ {:.6}; residual {:.2e}, Δt {:.2e}",
            r.status,
            r.steps,
            r.wall_time,
            r.energy,
            r.energy - n.energy,
            r.energy - ax.eval.energy,
            r.area_error,
            r.volume_error.unwrap(),
            bias,
            r.sigma,
            r.pressure,
            r.residual,
            r.dt[1]
        );
        let hd: Vec<(f64, f64)> = r.history.iter().map(|s| (s.wall_time, s.energy)).collect();
        for eps in epss {
            let td = time_to(&hd, n.energy, eps);
            let tnewton = time_to(&hn, n.energy, eps);
            println!(
                "    |E − E_newton| ≤ {eps:.0e}: damped {}, newton {}, ratio {}",
                td.map_or("not within cap".into(), |t| format!("{t:.2} s")),
                tnewton.map_or("-".into(), |t| format!("{t:.2} s")),
                match (td, tnewton) {
                    (Some(a), Some(b)) => format!("{:.1}", a / b),
                    _ => "-".into(),
                }
            );
        }
    }
}

criterion_group!(benches, bench);

fn main() {
    if let Ok(v) = std::env::var("DAMPED_COMPARE") {
        let cap: f64 = v.parse().unwrap_or(20.0);
        compare(cap);
        if std::env::var("DAMPED_COMPARE_ONLY").is_ok() {
            return;
        }
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
