//! The paper's strong-field shapes (issue 16; the paper's section "Strong electric field and
//! symmetry breaking", Figs. 3 and 4): each target reached by `--init grow` (a near-sphere
//! grown in (a, v), then in e, each state an equilibrium of its own parameters) with
//! self-contact as a constraint (gap d = 0.01), level 3; for each the status, energy, point
//! group, slit orientation, contact and self-contact sets, the gap measured one subdivision
//! finer, the worst control triangle and the time, the field ramp's states, and a picture.

use super::studies::{Result, Section};
use flexovesicle::pipeline::{self, Detail, FemMethod, Method, Problem, Start};
use flexovesicle::solve::RelaxOptions;
use flexovesicle::surface::MirrorCount;
use std::fmt::Write as _;
use std::time::Instant;

/// One target: (a, v, e), the paper's figure and what the paper says of it.
struct Target {
    area: f64,
    volume: f64,
    field: f64,
    figure: &'static str,
    paper: &'static str,
    file: &'static str,
}

const TARGETS: [Target; 2] = [
    Target {
        area: 1.2,
        volume: 0.7,
        field: 100.0,
        figure: "Fig. 4, a = 1.2",
        paper: "axisymmetric invagination (the transition is between a = 1.2 and 1.3)",
        file: "strong_field_a1.2_e100.png",
    },
    Target {
        area: 1.3,
        volume: 0.7,
        field: 100.0,
        figure: "Fig. 4, a = 1.3",
        paper: "two mirror planes, a slit parallel to the field",
        file: "strong_field_a1.3_e100.png",
    },
];

/// The grown, self-contact-constrained solve of `t` at level 3.
fn problem(t: &Target) -> Problem {
    let mut p = Problem::fem(t.area, Some(t.volume), t.field, 3);
    p.method = Method::Fem(FemMethod {
        level: 3,
        start: Some(Start::Grow),
        newton: RelaxOptions {
            self_contact_gap: Some(0.01),
            ..RelaxOptions::default()
        },
        ..FemMethod::default()
    });
    p
}

/// The study (quick: nothing is solved, the section says so).
pub fn study_strong_field(q: bool, mut progress: impl FnMut(&str)) -> Result<Section> {
    let t0 = Instant::now();
    let mut body = String::from(
        "Each target reached without method (i) (`relax --init grow --self-contact`, level \
         3, gap d = 0.01): a near-sphere grown along a straight line in (a, v) to the target \
         at e = 0, then in e (steps ≤ 10), each state relaxed from the previous one. \
         Symmetry from the shape (docs/conventions.md §8); the slit angle is that of the \
         invaginated part's long axis to f (0°: parallel); `gap_min` one subdivision finer \
         than the constraint points; the stability index with the pressed self-contact rows \
         held as equalities (their curvature in the second variation), a saddle left \
         downhill on the way. Level 3 (642 vertices) does not resolve the \
         neck: the hairpin where a sheet turns at the slit's edge has a radius of about d/2, \
         far below the mesh spacing; these are level-3 shapes, not converged energies.\n\n",
    );
    let mut images = Vec::new();
    if q {
        body.push_str("(quick run: not solved; about 3 minutes per target.)\n");
    } else {
        body.push_str(
            "| target | paper | status | E | symmetry | mirror planes | slit to f | slit \
             aspect | wall contact vertices | self-contact pairs | gap_min / d | index | \
             worst triangle | time |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        let mut ramps = String::new();
        for t in &TARGETS {
            progress(&format!(
                "strong field: ({}, {}, {}) grown, with self-contact",
                t.area, t.volume, t.field
            ));
            let started = Instant::now();
            let s = pipeline::solve(&problem(t))?;
            let seconds = started.elapsed().as_secs_f64();
            let Detail::Fem(d) = &s.detail else {
                let _ = writeln!(
                    body,
                    "| ({}, {}, {}) {} | {} | {} | — | — | — | — | — | — | — | — | — | — | {seconds:.0} s |",
                    t.area,
                    t.volume,
                    t.field,
                    t.figure,
                    t.paper,
                    s.reason.to_string().replace('|', "\\|")
                );
                continue;
            };
            let sym = d.symmetry.as_ref();
            let (_, quality) = d.mesh.worst_triangle(&d.relaxed.positions);
            let status = serde_json::to_value(s.status)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default();
            let _ = writeln!(
                body,
                "| ({}, {}, {}) {} | {} | {}{} | {:.8} | {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {:.0} s |",
                t.area,
                t.volume,
                t.field,
                t.figure,
                t.paper,
                status,
                match &s.reason {
                    pipeline::Reason::Converged => String::new(),
                    // a table cell: its bars escaped
                    r => format!(" ({})", r.to_string().replace('|', "\\|")),
                },
                d.relaxed.energy,
                sym.map_or("—".into(), |x| x.group.clone()),
                sym.map_or("—".into(), |x| match x.mirror_planes {
                    MirrorCount::Finite(n) => n.to_string(),
                    MirrorCount::Infinite => "∞".into(),
                }),
                sym.and_then(|x| x.slit_angle_to_field)
                    .map_or("—".into(), |a| format!("{:.1}°", a.to_degrees())),
                sym.and_then(|x| x.slit_aspect)
                    .map_or("—".into(), |a| format!("{a:.2}")),
                d.relaxed.contact.as_ref().map_or(0, |c| c.contact_vertices),
                d.relaxed.self_contact.as_ref().map_or(0, |c| c.pairs),
                d.gap_min
                    .map_or("—".into(), |g| format!("{:.10}", g / d.gap)),
                d.stability_index.map_or("—".into(), |k| k.to_string()),
                quality,
                seconds
            );
            let _ = write!(
                ramps,
                "\n**{} — ({}, {}, {})**, the states of the field ramp:\n\n\
                 | e | E | status | index | symmetry | slit to f | wall contact vertices | \
                 self-contact pairs |\n|---|---|---|---|---|---|---|---|\n",
                t.figure, t.area, t.volume, t.field
            );
            for p in d.path.iter().filter(|p| p.params.field != 0.0) {
                let sym = p.state.symmetry.as_ref();
                let _ = writeln!(
                    ramps,
                    "| {} | {:.8} | {} | {} | {} | {} | {} | {} |",
                    p.params.field,
                    p.state.energy,
                    p.state.status,
                    p.state
                        .stability_index
                        .map_or("—".into(), |k| k.to_string()),
                    sym.map_or("—".into(), |x| x.group.clone()),
                    sym.and_then(|x| x.slit_angle_to_field)
                        .map_or("—".into(), |a| format!("{:.1}°", a.to_degrees())),
                    p.state.contact_vertices,
                    p.state.self_contact_pairs,
                );
            }
            let events: Vec<String> = pipeline::descend::path_events(&d.path)
                .iter()
                .map(|(e, k)| {
                    let p = &d.path[*k].params;
                    format!(
                        "{e} at (a, v, e) = ({:.4}, {:.4}, {})",
                        p.area,
                        p.volume.unwrap_or(f64::NAN),
                        p.field
                    )
                })
                .collect();
            let _ = writeln!(
                ramps,
                "\nPath events: {}. ![{}]({})",
                if events.is_empty() {
                    "none".into()
                } else {
                    events.join("; ")
                },
                t.figure,
                t.file
            );
            images.push((t.file.to_string(), pipeline::output::shape_picture(&s, d)?));
        }
        body.push_str(&ramps);
    }
    Ok(Section {
        title: "Strong fields: the paper's Fig. 4 shapes grown with self-contact".into(),
        body,
        images,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
