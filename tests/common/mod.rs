#![allow(dead_code)]
//! Shared helpers for the integration tests.

use flexovesicle::surface::{icosphere, Mesh};
use std::process::Command;

/// Deterministic xorshift generator (uniform in [−1, 1)).
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// Icosphere of `level` with every vertex moved by a random vector of size ≤ `amp`·h,
/// h ≈ the edge length.
pub fn perturbed(level: usize, amp: f64, seed: u64) -> (Mesh, Vec<[f64; 3]>) {
    let (mesh, mut pos) = icosphere(level).unwrap();
    let h = 1.1 / 2f64.powi(level as i32);
    let mut r = Rng(seed);
    for p in pos.iter_mut() {
        for c in p.iter_mut() {
            *c += amp * h * r.next();
        }
    }
    (mesh, pos)
}

/// Least-squares slope of log(y) against log(x).
pub fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Observed order between successive levels (h halves): log2(err_L / err_{L+1}).
pub fn orders(err: &[f64]) -> Vec<f64> {
    err.windows(2)
        .map(|w| (w[0].abs() / w[1].abs()).log2())
        .collect()
}

/// The envelope identities of docs/conventions.md §1 at a relaxed state `r0` with parameters
/// `(a, v, e)`: central differences (step h) of the stationary energy `energy(a, v, e)`
/// against ∂E*/∂a = −4πσ, ∂E*/∂v = −(4π/3)P and ∂E*/∂e = ½∫((f·n)² − 1) dA = E_flexo/e.
/// Returns the relative differences `[a, v, e]` (printed too).
pub fn envelope_errors(
    r0: &flexovesicle::solve::Relaxed,
    (a, v, e): (f64, f64, f64),
    h: f64,
    mut energy: impl FnMut(f64, f64, f64) -> f64,
) -> [f64; 3] {
    use std::f64::consts::PI;
    let measured = [
        (energy(a + h, v, e) - energy(a - h, v, e)) / (2.0 * h),
        (energy(a, v + h, e) - energy(a, v - h, e)) / (2.0 * h),
        (energy(a, v, e + h) - energy(a, v, e - h)) / (2.0 * h),
    ];
    let predicted = [
        -4.0 * PI * r0.sigma,
        -4.0 * PI / 3.0 * r0.pressure,
        r0.flexo / e,
    ];
    let rel: Vec<f64> = measured
        .iter()
        .zip(&predicted)
        .map(|(m, p)| ((m - p) / p).abs())
        .collect();
    eprintln!(
        "dE*/da {:.9} vs {:.9} ({:.1e}); dE*/dv {:.9} vs {:.9} ({:.1e}); dE*/de {:.9} vs {:.9} ({:.1e})",
        measured[0], predicted[0], rel[0], measured[1], predicted[1], rel[1], measured[2],
        predicted[2], rel[2]
    );
    [rel[0], rel[1], rel[2]]
}

/// Runs the `flexovesicle` binary with `args`: (exit code, stdout, stderr).
pub fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_flexovesicle"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}
