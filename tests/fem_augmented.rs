//! The augmented Lagrangian that `solve::relax` minimises: its gradient and Hessian
//! (sparse part + rank-m penalty part) are consistent with its value (Taylor test), and
//! the rigid modes are exact invariances of it.

use flexovesicle::solve::{rigid_modes, AugmentedLagrangian, Quantity};
use flexovesicle::surface::{icosphere, Discretization, QuadratureSpec};
use flexovesicle::terms::HessianPattern;
use std::f64::consts::PI;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

fn perturbed(level: usize, amp: f64, seed: u64) -> (flexovesicle::surface::Mesh, Vec<[f64; 3]>) {
    let (mesh, mut x) = icosphere(level).unwrap();
    let mut r = Rng(seed);
    let h = 1.1 / 2f64.powi(level as i32);
    for p in x.iter_mut() {
        for c in p.iter_mut() {
            *c += amp * h * r.next();
        }
    }
    (mesh, x)
}

/// Φ(x + t p) − Φ − t ∇Φ·p falls as t², and minus ½t² pᵀ∇²Φ p as t³, with area and volume
/// constraints off target, non-zero multipliers, a penalty and an oblique field.
#[test]
fn augmented_lagrangian_gradient_and_hessian_pass_the_taylor_test() {
    let (mesh, x) = perturbed(2, 0.15, 3);
    let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
    let pat = HessianPattern::new(&disc).unwrap();
    let mut al = AugmentedLagrangian::new(
        &disc,
        1.5,
        [0.3, 0.4, 0.8],
        vec![
            (Quantity::Area, 4.0 * PI * 1.1),
            (Quantity::Volume, 4.0 * PI / 3.0 * 0.9),
        ],
        50.0,
    );
    al.multipliers = vec![0.7, -0.4];
    let ev = al.evaluate(&x).unwrap();
    let phi0 = al.phi(&ev);
    assert!((phi0 - al.value(&x).unwrap()).abs() <= 1e-12 * phi0.abs());
    let g = al.gradient(&ev);
    let mut rng = Rng(11);
    let p: Vec<f64> = (0..g.len()).map(|_| rng.next()).collect();
    let hp = al.hessian_vector(&x, &ev, &pat, &p).unwrap();
    let gp: f64 = g.iter().zip(&p).map(|(a, b)| a * b).sum();
    let php: f64 = hp.iter().zip(&p).map(|(a, b)| a * b).sum();
    let ts = [1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5];
    let (mut r1, mut r2) = (Vec::new(), Vec::new());
    for &t in &ts {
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
        let phi = al.value(&xt).unwrap();
        r1.push((phi - phi0 - t * gp).abs());
        r2.push((phi - phi0 - t * gp - 0.5 * t * t * php).abs());
    }
    let (s1, s2) = (slope(&ts, &r1), slope(&ts, &r2));
    eprintln!("Taylor slopes: first order {s1:.3}, second order {s2:.3}");
    assert!(
        (1.8..=2.2).contains(&s1),
        "first-order remainder slope {s1}"
    );
    assert!(
        (2.7..=3.3).contains(&s2),
        "second-order remainder slope {s2}"
    );
}

/// Translations and rotations about the field axis are invariances of Φ (its gradient is
/// orthogonal to them, up to the quadrature error of ∫ n dA = 0 in the volume term:
/// measured 3e-11 |∇Φ|); rotations about other axes are not (e ≠ 0).
#[test]
fn rigid_modes_are_invariances_of_the_augmented_lagrangian() {
    let (mesh, x) = perturbed(2, 0.15, 5);
    let disc = Discretization::new(&mesh, &QuadratureSpec::default()).unwrap();
    let f = [0.0, 0.6, 0.8];
    let al = AugmentedLagrangian::new(
        &disc,
        2.0,
        f,
        vec![(Quantity::Area, 4.0 * PI), (Quantity::Volume, 4.0)],
        10.0,
    );
    let ev = al.evaluate(&x).unwrap();
    let g = al.gradient(&ev);
    let gn = g.iter().map(|v| v * v).sum::<f64>().sqrt();
    let modes = rigid_modes(&x, Some(f), false);
    assert_eq!(modes.len(), 4);
    for m in &modes {
        let d: f64 = m.iter().zip(&g).map(|(a, b)| a * b).sum();
        assert!(
            d.abs() <= 1e-9 * gn,
            "gradient along a rigid mode: {d} (|g| = {gn})"
        );
    }
    let all = rigid_modes(&x, None, false);
    assert_eq!(all.len(), 6);
    let worst = all
        .iter()
        .map(|m| m.iter().zip(&g).map(|(a, b)| a * b).sum::<f64>().abs())
        .fold(0.0f64, f64::max);
    assert!(
        worst > 1e-6 * gn,
        "rotations off the field axis should change the flexo energy"
    );
}
