//! Diagnosis of the stalled method-(i) cases (docs/self-contact.md): for each, the shape
//! the contact-set discovery's discrete minimiser finds (energy, wall contact, the gap
//! between distinct parts of its profile, the narrowest neck) and the gap of the states
//! shooting ends in.
//!
//! Run with `cargo run --release --example self_contact_diagnosis [a v e ...]`.

use flexovesicle::axisym::{self, gap, AxisymOptions};
use flexovesicle::model::{Confinement, Params};

fn main() -> Result<(), flexovesicle::Error> {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numbers: a v e ..."))
        .collect();
    let cases: Vec<[f64; 3]> = if args.is_empty() {
        vec![
            [1.5, 0.7, 0.0],
            [1.2, 0.7, 100.0],
            [1.2, 0.9, 0.0],
            [1.3, 0.8, 0.0],
            [1.4, 0.8, 0.0],
            [1.4, 0.9, 0.0],
        ]
    } else {
        args.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
    };
    for [a, v, e] in cases {
        let p = Params::new(a, Some(v), e, Confinement::Confined)?;
        let dp = axisym::discovery_profile(&p, v, Some(gap::DEFAULT_GAP));
        let nodes = dp.nodes();
        let h = dp.length / dp.psi.len() as f64;
        let s: Vec<f64> = (0..nodes.len()).map(|i| i as f64 * h).collect();
        let g = gap::profile_gap(&nodes, &s, gap::DEFAULT_GAP).unwrap();
        let wall: Vec<usize> = (0..nodes.len())
            .filter(|&i| dp.wall.get(i).copied().unwrap_or(0.0) > 1e-9)
            .collect();
        let neck = (2..nodes.len() - 2)
            .filter(|&i| nodes[i][0] < nodes[i - 1][0] && nodes[i][0] <= nodes[i + 1][0])
            .map(|i| (nodes[i][0], i))
            .fold(None, |m: Option<(f64, usize)>, x| {
                Some(m.map_or(x, |m| if x.0 < m.0 { x } else { m }))
            });
        println!("== (a, v, e) = ({a}, {v}, {e})");
        println!(
            "discrete: E = {:.5}, converged {}, violation {:.1e}, σ = {:.4}, P = {:.4}, L = {:.4}, h = {:.4}",
            dp.energy, dp.converged, dp.violation, dp.sigma, dp.pressure, dp.length, h
        );
        println!("  wall nodes (multiplier > 0): {wall:?}");
        println!("  narrowest neck (interior local min of ρ): {neck:?}");
        println!("  gap: {}", g.describe());
        for z in dp.self_zones() {
            println!("  self-contact zone: {z:?}");
        }
        // the same minimisation refined (the neck of a coarse profile cannot be narrower
        // than about h/2)
        let mut fine = dp.clone();
        for nseg in [128, 256] {
            fine = axisym::discrete::minimize(
                &axisym::discrete::from_polyline(&fine.nodes(), nseg),
                a,
                v,
                e,
                true,
                Some(gap::DEFAULT_GAP),
            );
            let fnodes = fine.nodes();
            let neck = (2..fnodes.len() - 2)
                .filter(|&i| fnodes[i][0] < fnodes[i - 1][0] && fnodes[i][0] <= fnodes[i + 1][0])
                .map(|i| fnodes[i][0])
                .fold(f64::INFINITY, f64::min);
            let sc = axisym::DiscreteSelfContact::of(&fine);
            let wall_deg: Vec<[f64; 2]> = sc
                .wall
                .iter()
                .map(|w| [w[0].to_degrees(), w[1].to_degrees()])
                .collect();
            println!(
                "  refined to {nseg} segments: E = {:.5}, converged {}, wall runs {wall_deg:.1?} (deg), narrowest neck ρ = {neck:.5}, zones {:?}",
                fine.energy,
                fine.converged,
                fine.self_zones()
                    .iter()
                    .map(|z| (z.across_axis, z.s, z.partner_s, z.gap[0], z.pressure))
                    .collect::<Vec<_>>()
            );
        }
        println!("  nodes (ρ, z):");
        for (i, q) in nodes.iter().enumerate() {
            println!(
                "    {i:3} {:8.5} {:8.5} {:9.3e}",
                q[0],
                q[1],
                dp.wall.get(i).copied().unwrap_or(0.0)
            );
        }
        let t0 = std::time::Instant::now();
        match axisym::solve(&p, &AxisymOptions::default())? {
            Ok(sol) => {
                println!(
                    "shooting: {:?} ({}) on {}, E = {:.5}, |R| = {:.1e} in {:.2} s",
                    sol.status,
                    sol.reason,
                    sol.topology.name(),
                    sol.eval.energy,
                    sol.residual,
                    t0.elapsed().as_secs_f64()
                );
                let pts: Vec<[f64; 2]> = sol.eval.samples.iter().map(|q| [q.rho, q.z]).collect();
                let ss: Vec<f64> = sol.eval.samples.iter().map(|q| q.s).collect();
                if let Some(g) = gap::profile_gap(&pts, &ss, gap::DEFAULT_GAP) {
                    println!("  its gap ({} samples): {}", pts.len(), g.describe());
                }
            }
            Err(nf) => println!("shooting: nothing found ({nf})"),
        }
    }
    Ok(())
}
