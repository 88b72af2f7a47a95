//! Method (i)'s profile as CSV (the JSON report of every solution is
//! [`crate::pipeline::report`]).

use crate::axisym::AxisymSolution;

/// The profile samples as CSV: `s,rho,z,psi,u,contact`.
pub fn profile_csv(s: &AxisymSolution) -> String {
    let mut out = String::from("s,rho,z,psi,u,contact\n");
    for q in &s.eval.samples {
        out.push_str(&format!(
            "{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{}\n",
            q.s, q.rho, q.z, q.psi, q.u, q.contact as u8
        ));
    }
    out
}
