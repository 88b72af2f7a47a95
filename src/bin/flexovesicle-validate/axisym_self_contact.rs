//! The method-(i) self-contact study (`--section axisym-self-contact`; issue 15,
//! docs/self-contact.md §4): the shell-ring state at (1.5, 0.7, 0) from the cold solve, its
//! dependence on the gap d, its branch in a with the self-contact events continuation
//! follows (a neck closing to the gap, rings released), the envelope identity along it, and
//! the state without self-contact beside it.

use super::studies::{Result, Section, StudyError};
use flexovesicle::axisym::continuation::{continue_to, Param};
use flexovesicle::axisym::{self, AxisymOptions, AxisymSolution};
use flexovesicle::model::{Confinement, Params};
use flexovesicle::render::profile::{
    detachment_points, profile_points, render_profile, ProfileOptions,
};
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::time::Instant;

fn params(a: f64, v: f64) -> Result<Params> {
    Ok(Params::new(a, Some(v), 0.0, Confinement::Confined)?)
}

/// One row of the state table.
fn row(md: &mut String, what: &str, s: &AxisymSolution, secs: f64) {
    let rings: Vec<String> = s
        .eval
        .self_rings
        .iter()
        .map(|r| {
            format!(
                "{} (ρ, z) = ({:.5}, {:.5}), F = {:.5}",
                r.kind(),
                r.rho,
                r.z,
                r.force
            )
        })
        .collect();
    let _ = writeln!(
        md,
        "| {what} | {} | {:?} | {:.10} | {:.7} | {:.7} | {} | {} | {:.1e} | {:.2} |",
        s.topology.name(),
        s.status,
        s.eval.energy,
        s.sigma,
        s.pressure,
        if rings.is_empty() {
            "—".to_string()
        } else {
            rings.join("; ")
        },
        s.gap_min()
            .map_or("—".into(), |g| format!("{:.12}", g.gap_min)),
        s.residual,
        secs
    );
}

pub fn study_axisym_self_contact(mut progress: impl FnMut(&str)) -> Result<Section> {
    let t0 = Instant::now();
    let mut images = Vec::new();
    let mut md = String::from(
        "Method (i) on ring contacts of self-contact (docs/self-contact.md §4): a sheet on \
         the shell of radius 1 − d inside the wall-held outer sheet (`shell-ring`), a neck \
         closed to width d (`neck`). Columns: topology, status, E, σ, P, the self-contact \
         rings (place and line force F ≥ 0), `gap_min` (d for a state in self-contact), \
         max |R|, time.\n\n\
         | state | topology | status | E | σ | P | self-contact rings | gap_min | max \\|R\\| \
         | time (s) |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    progress("axisym self-contact: the cold solve at (1.5, 0.7, 0)");
    let t = Instant::now();
    let o = AxisymOptions::default();
    let s = axisym::solve(&params(1.5, 0.7)?, &o)?
        .map_err(|nf| StudyError::Failed(format!("(1.5, 0.7, 0): {nf}")))?;
    if !s.status.is_valid() || s.topology.name() != "south-cap+shell-ring" {
        return Err(StudyError::Failed(format!(
            "(1.5, 0.7, 0) is {:?} on {}: {}",
            s.status,
            s.topology.name(),
            s.reason
        )));
    }
    row(
        &mut md,
        "(1.5, 0.7, 0), cold",
        &s,
        t.elapsed().as_secs_f64(),
    );
    images.push((
        "axisym_shell_ring.png".to_string(),
        render_profile(&ProfileOptions {
            samples: profile_points(&s),
            detachments: detachment_points(&s),
            title: format!(
                "a=1.5 v=0.7 e=0 E={:.6} {}",
                s.eval.energy,
                s.topology.name()
            ),
            ..Default::default()
        }),
    ));
    // the state without self-contact, continued in a from (1.48, 0.7)
    progress("axisym self-contact: the branch without self-contact from (1.48, 0.7)");
    let t = Instant::now();
    let s0 = axisym::solve(&params(1.48, 0.7)?, &o)?
        .map_err(|nf| StudyError::Failed(format!("(1.48, 0.7, 0): {nf}")))?;
    let c0 = continue_to(&s0, Param::Area, 1.5, &o);
    if !c0.reached {
        return Err(StudyError::Failed(
            "the branch without self-contact did not reach a = 1.5".into(),
        ));
    }
    row(
        &mut md,
        "(1.5, 0.7, 0), continued from (1.48, 0.7)",
        &c0.solution,
        t.elapsed().as_secs_f64(),
    );
    // the gap
    for d in [0.0125, 0.015, 0.02] {
        progress(&format!("axisym self-contact: the gap d = {d}"));
        let t = Instant::now();
        let od = AxisymOptions { gap: d, ..o };
        let sd = axisym::solve(&params(1.5, 0.7)?, &od)?
            .map_err(|nf| StudyError::Failed(format!("d = {d}: {nf}")))?;
        row(&mut md, &format!("d = {d}"), &sd, t.elapsed().as_secs_f64());
    }
    // the branch in a: down through the events, and up to its end
    let _ = writeln!(
        md,
        "\nThe branch in a at v = 0.7 (continuation on the topology, switching at the \
         self-contact events): the path's ends and its events.\n"
    );
    for (to, label) in [(1.3, "down"), (1.7, "up")] {
        progress(&format!("axisym self-contact: the branch {label} in a"));
        let t = Instant::now();
        let c = continue_to(&s, Param::Area, to, &o);
        let secs = t.elapsed().as_secs_f64();
        let _ = writeln!(
            md,
            "- towards a = {to}: {} points, {:.2} s; last a = {:.6} on {} (E = {:.8})",
            c.path.len(),
            secs,
            c.path.last().map_or(f64::NAN, |p| p.value),
            c.solution.topology.name(),
            c.solution.eval.energy
        );
        for e in &c.events {
            let _ = writeln!(md, "  - {e}");
        }
    }
    // the envelope identities at the cold state: central differences of states continued
    // on its topology, Richardson-extrapolated from h = 1e-3 and 5e-4
    progress("axisym self-contact: the envelope identities");
    let slope = |param: Param, x0: f64| -> Result<f64> {
        let e_at = |x: f64| -> Result<f64> {
            let c = continue_to(&s, param, x, &o);
            if !c.reached || c.solution.topology != s.topology {
                return Err(StudyError::Failed(format!("{param} = {x} not reached")));
            }
            Ok(c.solution.eval.energy)
        };
        let d = |h: f64| -> Result<f64> { Ok((e_at(x0 + h)? - e_at(x0 - h)?) / (2.0 * h)) };
        Ok((4.0 * d(5e-4)? - d(1e-3)?) / 3.0)
    };
    let de_da = slope(Param::Area, 1.5)?;
    let de_de = slope(Param::Field, 0.0)?;
    let _ = writeln!(
        md,
        "\nEnvelope identities at the cold state (central differences on its topology, \
         Richardson from h = 1e-3, 5e-4): dE*/da = {de_da:.8} against −4πσ = {:.8} \
         (relative {:.1e}); dE*/de = {de_de:.8} against J = {:.8} (relative {:.1e}).",
        -4.0 * PI * s.sigma,
        ((de_da + 4.0 * PI * s.sigma) / (4.0 * PI * s.sigma)).abs(),
        s.eval.flexo_integral,
        ((de_de - s.eval.flexo_integral) / s.eval.flexo_integral).abs()
    );
    let _ = writeln!(
        md,
        "\nMethod (ii) on this state (`relax --area 1.5 --volume 0.7 --field 0 --init axisym \
         --self-contact`) is not in this study: at levels 3 and 4 the revolved start's limit \
         surface cuts into the lip between the neck and the bud (4.7e-3 and 8.1e-3 of the gap \
         0.01); regraded and from method (i) at d = 0.01084 the level-4 start keeps the gap, \
         but its relaxation stalls near E = 60.4242 (residual ~0.9, 933 contact vertices) — \
         the wide-contact slowness of issue 15. The FE comparison of self-contact states \
         waits for that.\n\n![the shell-ring state](axisym_shell_ring.png)"
    );
    Ok(Section {
        title: "Self-contact in method (i): the shell ring at (1.5, 0.7, 0) and its branch".into(),
        body: md,
        images,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
