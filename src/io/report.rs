//! Method (i)'s profile as CSV (the JSON report of every solution is
//! [`crate::pipeline::report`]).

use crate::axisym::AxisymSolution;

/// Largest distance of a profile sample from a ring's circle (ρ, z) = (sin t, −cos t) for
/// it to be the sample at the ring (the free segments end there to the shooting
/// tolerance; neighbouring samples are far further apart).
const RING_SAMPLE_DISTANCE: f64 = 1e-6;

/// The profile samples as CSV: `s,rho,z,psi,u,contact`. `contact` is 1 on the wall: along
/// a contact cap or band, and at a ring touched along a line (a contact [t, t], where the
/// free segments on either side meet the wall), 0 elsewhere.
pub fn profile_csv(s: &AxisymSolution) -> String {
    let rings: Vec<f64> = s
        .eval
        .contacts
        .iter()
        .filter(|c| c[0] == c[1])
        .map(|c| c[0])
        .collect();
    let at_ring = |rho: f64, z: f64| {
        rings
            .iter()
            .any(|t| (rho - t.sin()).hypot(z + t.cos()) <= RING_SAMPLE_DISTANCE)
    };
    let mut out = String::from("s,rho,z,psi,u,contact\n");
    for q in &s.eval.samples {
        let contact = q.contact || at_ring(q.rho, q.z);
        out.push_str(&format!(
            "{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{}\n",
            q.s, q.rho, q.z, q.psi, q.u, contact as u8
        ));
    }
    out
}
