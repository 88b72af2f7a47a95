//! The JSON report of a [`Solution`], produced here and nowhere else: the stable keys of
//! `docs/conventions.md` §5 for both methods, plus each method's extra keys.

use super::solution::{Detail, Solution};
use crate::axisym::AxisymSolution;
use crate::model::{Confinement, Params};
#[cfg(feature = "damped")]
use crate::solve::Damped;
use crate::solve::Relaxed;
use crate::surface::Mesh;
use serde_json::{json, Value};
use std::f64::consts::PI;

/// The JSON object of a solution (`--json`, `summary.json`): method (i)'s
/// ([`axisym_json`]), method (ii)'s ([`fem_json`] with `lowest_eigenvalues`), the damped
/// baseline's ([`damped_json`]), or for a solve that found no state the parameters asked
/// for with `converged: false`, `status` and `reason`; with `timings` (the stages of the
/// solve: `stage`, `seconds`, `calls`, `peak_rss_mib`) when it has them.
pub fn json(s: &Solution) -> Value {
    let mut v = match &s.detail {
        Detail::Axisym(a) => axisym_json(a),
        Detail::Fem(d) => {
            let mut v = fem_json(&d.relaxed, &s.params, &d.mesh);
            if let Some(ev) = &d.eigenvalues {
                v["lowest_eigenvalues"] = json!(ev);
            }
            // docs/conventions.md §8: stability index, symmetry, the equilibria met
            v["stability_index"] = json!(d.stability_index);
            match &d.symmetry {
                Some(sym) => extend(&mut v, sym.json()),
                None => v["symmetry"] = Value::Null,
            }
            if !d.path.is_empty() {
                v["path"] = Value::Array(d.path.iter().map(|p| p.json()).collect());
                v["path_start"] = json!(d.path_start);
                v["path_events"] = Value::Array(
                    super::descend::path_events(&d.path)
                        .iter()
                        .map(|(e, i)| {
                            json!({"event": e, "step": i, "area": d.path[*i].params.area,
                                   "field": d.path[*i].params.field})
                        })
                        .collect(),
                );
            }
            if !d.equilibria.is_empty() {
                v["equilibria"] = Value::Array(d.equilibria.iter().map(|e| e.json()).collect());
            }
            v["status"] = json!(s.status);
            v["reason"] = json!(s.reason.to_string());
            v["converged"] = json!(s.status.is_valid());
            // the sphere: σ, P not unique (pipeline::fem_sphere)
            let sphere = crate::axisym::sphere::is_sphere(&s.params);
            v["multipliers_unique"] = json!(!sphere);
            if sphere {
                v["multipliers_note"] = json!(crate::axisym::sphere::multipliers_note(&s.params));
                v["reason"] = json!(
                    "the sphere, the only feasible shape: the Loop sphere of the level scored as \
                     it is, not relaxed (the constraints are degenerate there)"
                );
            }
            if let super::Reason::Stability(f) = &s.reason {
                v["stability_failure"] = json!(f.to_string());
            }
            // self-contact check (docs/conventions.md §7): facing distinct parts within 2d
            v["gap"] = json!(d.gap);
            v["gap_min"] = json!(d.gap_min);
            v
        }
        #[cfg(feature = "damped")]
        Detail::Damped(d) => damped_json(&d.damped, &s.params, &d.mesh),
        Detail::None => json!({
            "method": s.method, "area": s.params.area, "volume": s.params.volume,
            "field": s.params.field, "converged": false, "status": s.status,
            "reason": s.reason.to_string(),
        }),
    };
    if !s.timings.stages().is_empty() {
        v["timings"] = json!(s.timings);
    }
    v
}

/// The `axisym --json` object (docs/conventions.md §5) with the extra keys `topology`,
/// `line_forces`, `hamiltonian_max`, `reason`, `candidates` and `multipliers_unique`
/// (false where σ, P are not unique, the sphere, with `multipliers_note`); `field` is the field of
/// the state shown, and `field_requested` the one asked for when they differ (a
/// continuation stopped short, e.g. at the fold of the single-cap family).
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
    // docs/conventions.md §8: the symmetry of the surface of revolution, from its profile
    // (the axis is the field's, z); no second variation in method (i)
    if !s.eval.samples.is_empty() {
        let prof: Vec<(f64, f64)> = s.eval.samples.iter().map(|q| (q.rho, q.z)).collect();
        let (group, defect) = crate::surface::symmetry::profile_symmetry(&prof);
        v["symmetry"] = json!(group);
        v["mirror_planes"] = json!("infinite");
        v["mirror_normals"] = if group == "D∞h" {
            json!([[0.0, 0.0, 1.0]])
        } else {
            json!([])
        };
        v["axis"] = json!([0.0, 0.0, 1.0]);
        v["axis_order"] = Value::Null;
        v["slit_angle_to_field"] = Value::Null;
        v["symmetry_defect"] = json!(defect);
        v["stability_index"] = Value::Null;
    }
    // self-contact (docs/conventions.md §7): the gap d, the smallest distance between
    // distinct parts and where; the contact zones by kind (the wall's, then the shooting
    // state's self-contact rings below)
    let gap = s.gap_min();
    v["gap"] = json!(s.gap_d);
    v["gap_min"] = json!(gap.map(|g| g.gap_min));
    v["gap_min_at"] = match &gap {
        Some(g) => json!({"s": g.s, "points": g.points, "across_axis": g.across_axis}),
        None => Value::Null,
    };
    v["contact_zones"] = json!(s
        .eval
        .contacts
        .iter()
        .map(|c| json!({"kind": "wall", "from": c[0], "to": c[1]}))
        .collect::<Vec<_>>());
    if let Some(sc) = &s.discrete_self_contact {
        let mut zones: Vec<Value> = sc
            .wall
            .iter()
            .map(|c| json!({"kind": "wall", "from": c[0], "to": c[1]}))
            .collect();
        zones.extend(sc.zones.iter().map(|z| {
            let mut o = json!(z);
            o["kind"] = json!("self");
            o
        }));
        let pmin = sc
            .zones
            .iter()
            .map(|z| z.pressure[0])
            .fold(None, |m: Option<f64>, p| Some(m.map_or(p, |m| m.min(p))));
        v["discrete_self_contact"] = json!({
            "gap": sc.gap,
            "energy": sc.energy,
            "sigma": sc.sigma,
            "pressure": sc.pressure,
            "converged": sc.converged,
            "violation": sc.violation,
            "contact_zones": zones,
            "self_contact_pairs": sc.zones.iter().map(|z| z.pairs).sum::<usize>(),
            "self_contact_pressure_min": pmin,
            "self_contact_force_total": sc.zones.iter().map(|z| z.force_total_z).sum::<f64>().abs(),
        });
    }
    // the shooting state's own self-contact rings (docs/self-contact.md): a shell ring is
    // one pair (its partner, the outer sheet on the wall, passes the push to the wall); a
    // free ring pair is one pair of two rings. Rings carry line forces, not pressures.
    let rings = &s.eval.self_rings;
    if !rings.is_empty() {
        if let Some(zones) = v["contact_zones"].as_array_mut() {
            zones.extend(rings.iter().map(|r| {
                json!({"kind": r.kind(),
                       "s": r.s, "rho": r.rho, "z": r.z, "psi": r.psi,
                       "line_force": r.force, "shell_angle": r.shell_angle})
            }));
        }
    }
    // a shell ring or a neck is one pair (its partner the outer sheet, or its mirror image)
    let single = rings
        .iter()
        .filter(|r| r.shell_angle.is_some() || r.neck)
        .count();
    let pair_rings: Vec<_> = rings
        .iter()
        .filter(|r| r.shell_angle.is_none() && !r.neck)
        .collect();
    // each free pair's ring forces πG along ±n̂: their sum is π(G₁ − G₂) along n̂
    let net = pair_rings
        .chunks(2)
        .map(|q| PI * (q[0].jump - q.get(1).map_or(0.0, |r| r.jump)).abs())
        .sum::<f64>();
    v["self_contact_pairs"] = json!(single + pair_rings.len() / 2);
    v["self_contact_pressure_min"] = Value::Null;
    v["self_contact_line_force_min"] = json!(rings
        .iter()
        .map(|r| r.force)
        .fold(None, |m: Option<f64>, f| Some(m.map_or(f, |m| m.min(f)))));
    v["self_contact_force_total"] = json!(net.abs());
    v["multipliers_unique"] = json!(s.multipliers_note.is_none());
    if let Some(note) = &s.multipliers_note {
        v["multipliers_note"] = json!(note);
    }
    if let Some(e) = s.field_requested {
        v["field_requested"] = json!(e);
    }
    if free {
        let vr = s.eval.volume / s.eval.area.powf(1.5);
        v["reduced_volume"] = json!(vr);
        v["field_area"] = json!(p.field * p.area);
        v["branch"] = json!(s.branch);
        v["energy_over_8pi"] = json!(s.eval.energy / (8.0 * PI));
    }
    v
}

/// The §5 keys that both finite-element reports (Newton and damped) share: the method, the
/// parameters and energy parts reached, σ, P and Δp, the mesh size, the contact keys as
/// for a state without contact (null; `contact_fraction` 0 for a free vesicle), and for a
/// free vesicle `reduced_volume` and `field_area`.
fn fe_common(
    area: f64,
    volume: f64,
    energy: [f64; 3],
    sigma: f64,
    pressure: f64,
    params: &Params,
    mesh: &Mesh,
) -> Value {
    let free = params.confinement == Confinement::Free;
    let mut v = json!({
        "method": "fem",
        "area": area,
        "volume": volume,
        "field": params.field,
        "energy": energy[0],
        "bending": energy[1],
        "flexo": energy[2],
        "sigma": sigma,
        "pressure": pressure,
        "delta_p": -pressure,
        "contact_pressure_min": Value::Null,
        "line_force_min": Value::Null,
        "wall_force_total": Value::Null,
        "contact_fraction": if free { json!(0.0) } else { Value::Null },
        "lowest_eigenvalues": Value::Null,
        "vertices": mesh.n_vertices(),
        "faces": mesh.n_faces(),
    });
    if free {
        v["reduced_volume"] = json!(volume / area.powf(1.5));
        v["field_area"] = json!(params.field * area);
    }
    v
}

/// Sets the keys of `extra` (an object) in `v`.
fn extend(v: &mut Value, extra: Value) {
    if let (Some(o), Value::Object(e)) = (v.as_object_mut(), extra) {
        o.extend(e);
    }
}

/// The `relax --json` object with the keys of docs/conventions.md §5 (`lowest_eigenvalues` →
/// null here; `line_force_min` → null: the discrete wall forces are per vertex, a line
/// force shows as a row of large pressures), for a confined state `contacts` (polar-angle
/// segments of the contact vertices, rad), `alpha`, `wall_force_sum` (Σ λ_k, the scale of
/// `wall_force_total`), `contact_vertices`, `bulge`, the step counts; plus `iterations`,
/// `outer_iterations`, `tangential_residual`, `motion`, `area_error`, `volume_error`,
/// `triangle_quality_min` (with `triangle_quality_min_face`: [`Mesh::worst_triangle`] of the
/// relaxed control mesh) and `reason`.
pub fn fem_json(r: &Relaxed, params: &Params, mesh: &Mesh) -> Value {
    let energy = [r.energy, r.bending, r.flexo];
    let mut v = fe_common(r.area, r.volume, energy, r.sigma, r.pressure, params, mesh);
    extend(
        &mut v,
        json!({
            "converged": r.status.is_valid(),
            "self_intersections": r.self_intersections,
            "status": r.status,
            "reason": r.reason,
            "residual": r.residual,
            "tangential_residual": r.tangential_residual,
            "motion": r.motion,
            "area_error": r.area_error,
            "volume_error": r.volume_error,
            "iterations": r.iterations,
            "outer_iterations": r.outer_iterations,
        }),
    );
    // the worst control triangle (docs/conventions.md §5)
    let (face, quality) = mesh.worst_triangle(&r.positions);
    v["triangle_quality_min"] = json!(quality);
    v["triangle_quality_min_face"] = json!(face);
    // self-contact as a constraint of the solve (docs/conventions.md §7)
    v["self_contact_gap"] = json!(r.self_gap);
    v["self_gap_violation"] = json!(r.self_violation);
    match &r.self_contact {
        Some(sc) => {
            v["self_contact_pairs"] = json!(sc.pairs);
            v["self_contact_pressure_min"] = json!(sc.pressure_min);
            v["self_contact_pressure_max"] =
                json!(sc.pressures.iter().cloned().fold(0.0f64, f64::max));
            v["self_contact_force_total"] = json!(sc.force_total);
            v["self_contact_force_sum"] = json!(sc.force_sum);
            v["self_contact_pair_imbalance"] = json!(sc.pair_imbalance_max);
        }
        None => {
            v["self_contact_pairs"] = json!(0);
            v["self_contact_pressure_min"] = Value::Null;
            v["self_contact_force_total"] = json!(0.0);
        }
    }
    if let Some(c) = &r.contact {
        let t = c.total_force;
        v["contact_pressure_min"] = c.min_pressure().map_or(Value::Null, |p| json!(p));
        v["wall_force_total"] = json!((t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt());
        v["wall_force_sum"] = json!(c.force_sum);
        v["wall_force_vector"] = json!(t);
        v["volume_quadrature_force"] = json!(c.volume_force);
        v["contact_fraction"] = json!(c.contact_fraction);
        v["contact_vertices"] = json!(c.contact_vertices);
        v["contacts"] = json!(c.segments);
        v["alpha"] = c.segments.last().map_or(Value::Null, |s| json!(s[1]));
        v["bulge"] = json!(c.bulge);
        v["clarabel_steps"] = json!(c.cone_steps);
        v["active_set_steps"] = json!(c.polish_steps);
    }
    v
}

/// The `relax --method damped --json` object: the keys of docs/conventions.md §5 where they apply
/// (`converged` is true only for [`DampedStatus::Stationary`]; `sigma`, `pressure` are
/// the penalty estimates; `residual` is that of the penalised potential), plus `solver`
/// ("damped"), `steps`, `sim_time`, `dt` ([first, last]), `restarts`, `wall_time`,
/// `time_cap`, `penalties` ({area, volume, wall}), `damping`, `kinetic`, `area_error`,
/// `volume_error` (signed), `max_penetration`, and `history` ([[wall s, E], …]).
#[cfg(feature = "damped")]
pub fn damped_json(r: &Damped, params: &Params, mesh: &Mesh) -> Value {
    let energy = [r.energy, r.bending, r.flexo];
    let mut v = fe_common(r.area, r.volume, energy, r.sigma, r.pressure, params, mesh);
    extend(
        &mut v,
        json!({
            "solver": "damped",
            "converged": r.is_stationary(),
            "status": r.status,
            "reason": r.reason,
            "residual": r.residual,
            "kinetic": r.kinetic,
            "motion": r.motion,
            "area_error": r.area_error,
            "volume_error": r.volume_error,
            "steps": r.steps,
            "sim_time": r.time,
            "dt": r.dt,
            "restarts": r.restarts,
            "wall_time": r.wall_time,
            "time_cap": if r.time_cap.is_finite() { json!(r.time_cap) } else { Value::Null },
            "penalties": {"area": r.penalties[0], "volume": r.penalties[1], "wall": r.penalties[2]},
            "damping": r.damping,
            "history": r.history.iter().map(|s| [s.wall_time, s.energy]).collect::<Vec<_>>(),
        }),
    );
    if let Some(w) = &r.wall {
        let t = w.total_force;
        v["contact_pressure_min"] = w.pressure_range.map_or(Value::Null, |r| json!(r[0]));
        v["wall_force_total"] = json!((t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt());
        v["wall_force_sum"] = json!(w.force_sum);
        v["contact_fraction"] = json!(w.contact_fraction);
        v["contact_vertices"] = json!(w.contact_vertices);
        v["max_penetration"] = json!(w.max_penetration);
    }
    v
}
