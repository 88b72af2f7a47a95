//! Reports of solutions in the stable keys of DESIGN.md §5.

use crate::axisym::AxisymSolution;
use crate::model::Confinement;
use serde_json::{json, Value};
use std::f64::consts::PI;

/// The `axisym --json` object (DESIGN.md §5) with the extra keys `topology`,
/// `line_forces`, `hamiltonian_max`, `reason` and `candidates`.
pub fn axisym_json(s: &AxisymSolution) -> Value {
    let p = &s.params;
    let free = p.confinement == Confinement::Free;
    let mut v = json!({
        "method": "axisym",
        "area": s.eval.area,
        "volume": s.eval.volume,
        "field": p.field,
        "energy": s.eval.energy,
        "bending": s.eval.bending,
        "flexo": s.eval.flexo,
        "sigma": s.sigma,
        "pressure": s.pressure,
        "delta_p": -s.pressure,
        "converged": s.status.is_valid(),
        "status": s.status,
        "reason": s.reason,
        "residual": s.residual,
        "hamiltonian_max": s.eval.hamiltonian_max,
        "topology": s.topology.name(),
        "contacts": s.eval.contacts,
        "alpha": s.alpha(),
        "contact_pressure_min": s.eval.contact_pressure_min,
        "line_force_min": s.eval.line_force_min,
        "line_forces": s.eval.line_forces,
        "wall_force_total": if free { Value::Null } else { json!(s.eval.wall_force_total) },
        "flexo_integral": s.eval.flexo_integral,
        "candidates": s.candidates,
    });
    if free {
        let vr = s.eval.volume / s.eval.area.powf(1.5);
        v["reduced_volume"] = json!(vr);
        v["field_area"] = json!(p.field * p.area);
        v["branch"] = json!(s.branch);
        v["energy_over_8pi"] = json!(s.eval.energy / (8.0 * PI));
    }
    v
}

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
