//! Exactness of gradients and Hessians (Taylor tests), the Hessian-vector product, and
//! thread-count independence of the assembly.
#![allow(clippy::needless_range_loop)]

mod common;
use common::{perturbed, slope, Rng};
use flexovesicle::surface::{Discretization, QuadratureSpec};
use flexovesicle::terms::*;

/// Taylor test: r1(h) = |E(x+hp) − E − h gᵀp| ∝ h², r2(h) = |r1-model − ½h² pᵀHp| ∝ h³.
fn taylor(terms: &[&dyn Term], seed: u64) -> (f64, f64) {
    let (mesh, x) = perturbed(2, 0.15, seed);
    let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
    let pat = HessianPattern::new(&disc).unwrap();
    let (e0, g) = energy_gradient(&disc, &x, terms).unwrap();
    let hm = hessian(&disc, &x, terms, &pat).unwrap();
    let mut rng = Rng(seed ^ 0x9e37_79b9);
    let p: Vec<f64> = (0..g.len()).map(|_| rng.next()).collect();
    let hp = hessian_vector_product(&disc, &x, terms, &p).unwrap();
    // Assembled Hessian times p equals the matrix-free product.
    let mut hp2 = vec![0.0; p.len()];
    let h = hm.as_ref();
    for j in 0..h.ncols() {
        for (i, v) in h.row_idx_of_col(j).zip(h.val_of_col(j)) {
            hp2[i] += v * p[j];
        }
    }
    let scale = hp.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (a, b) in hp.iter().zip(&hp2) {
        assert!((a - b).abs() <= 1e-12 * scale.max(1.0));
    }
    let gp: f64 = g.iter().zip(&p).map(|(a, b)| a * b).sum();
    let php: f64 = hp.iter().zip(&p).map(|(a, b)| a * b).sum();
    let hs = [1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5];
    let (mut r1, mut r2) = (Vec::new(), Vec::new());
    for &t in &hs {
        let xt: Vec<[f64; 3]> = x
            .iter()
            .enumerate()
            .map(|(v, q)| {
                [
                    q[0] + t * p[3 * v],
                    q[1] + t * p[3 * v + 1],
                    q[2] + t * p[3 * v + 2],
                ]
            })
            .collect();
        let e = energy(&disc, &xt, terms).unwrap();
        r1.push((e - e0 - t * gp).abs());
        r2.push((e - e0 - t * gp - 0.5 * t * t * php).abs());
    }

    (slope(&hs, &r1), slope(&hs, &r2))
}

fn check(name: &str, terms: &[&dyn Term], seed: u64) {
    let (s1, s2) = taylor(terms, seed);
    eprintln!("{name}: first-order slope {s1:.3}, second-order slope {s2:.3}");
    assert!(
        (1.8..=2.2).contains(&s1),
        "{name}: first-order remainder slope {s1}"
    );
    assert!(
        (2.7..=3.3).contains(&s2),
        "{name}: second-order remainder slope {s2}"
    );
}

#[test]
fn taylor_area() {
    check("area", &[&Area], 1);
}

#[test]
fn taylor_volume() {
    check("volume", &[&Volume], 2);
}

#[test]
fn taylor_flexo_oblique_field() {
    let f = Flexo::new(-3.0, [0.3, -0.5, 0.8]);
    check("flexo", &[&f], 3);
}

#[test]
fn taylor_bending() {
    check("bending", &[&Bending], 4);
}

#[test]
fn taylor_sum_of_all_terms() {
    let f = Flexo::new(10.0, [0.0, 0.0, 1.0]);
    let sa = Scaled {
        term: &Area,
        factor: 0.7,
    };
    let sv = Scaled {
        term: &Volume,
        factor: -1.3,
    };
    check("sum", &[&Bending, &f, &sa, &sv], 5);
}

#[test]
fn hessian_is_symmetric() {
    let (mesh, x) = perturbed(2, 0.15, 11);
    let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
    let pat = HessianPattern::new(&disc).unwrap();
    let f = Flexo::new(2.0, [1.0, 0.0, 0.0]);
    let h = hessian(&disc, &x, &[&Bending, &f], &pat).unwrap();
    let dense = h.as_ref().to_dense();
    let mut max: f64 = 0.0;
    let mut asym: f64 = 0.0;
    for i in 0..dense.nrows() {
        for j in 0..dense.ncols() {
            max = max.max(dense[(i, j)].abs());
            asym = asym.max((dense[(i, j)] - dense[(j, i)]).abs());
        }
    }
    assert!(asym <= 1e-13 * max, "asymmetry {asym} of {max}");
}

#[test]
fn assembly_is_bit_identical_for_1_and_2_threads() {
    let (mesh, x) = perturbed(3, 0.1, 7);
    let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
    let pat = HessianPattern::new(&disc).unwrap();
    let f = Flexo::new(1.5, [0.0, 0.6, 0.8]);
    let terms: [&dyn Term; 4] = [&Bending, &f, &Area, &Volume];
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let (e, g) = energy_gradient(&disc, &x, &terms).unwrap();
            let h = hessian(&disc, &x, &terms, &pat).unwrap();
            let hv = hessian_vector_product(&disc, &x, &terms, &g).unwrap();
            (e, g, h.as_ref().val().to_vec(), hv)
        })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.0.to_bits(), b.0.to_bits());
    assert!(a
        .1
        .iter()
        .zip(&b.1)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(a
        .2
        .iter()
        .zip(&b.2)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(a
        .3
        .iter()
        .zip(&b.3)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
}
