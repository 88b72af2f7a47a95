//! Mesh scaling of method (ii): the free prolate (a, v, e) = (1, 0.8, 0) solved by the
//! pipeline at every level (`flexovesicle relax --free --area 1 --volume 0.8 --level L`),
//! the wall time and peak memory of each stage (`timing`, peaks per stage), the exponent
//! of the cost in the mesh size, and the energy's convergence against method (i) with a
//! Richardson extrapolation.

use super::studies::{loglog_slope, Result, Section, StudyError};
use flexovesicle::axisym::{self, AxisymOptions, Branch};
use flexovesicle::model::{Confinement, Params};
use flexovesicle::pipeline::{self, output, Detail, Method, Problem};
use flexovesicle::timing::{self, Timings};
use std::fmt::Write as _;
use std::time::Instant;

/// One level of the study.
struct Run {
    level: usize,
    vertices: usize,
    energy: f64,
    residual: f64,
    newton_steps: usize,
    seconds: f64,
    /// The solve's stages and the writers' (`write shape.vtu`, `write shape.png`).
    timings: Timings,
}

/// The stages shown, in order (names of `timing::Timings`; a stage that did not run at a
/// level is left blank).
const STAGES: &[&str] = &[
    "start shape/method (i)",
    "start shape/revolve",
    "set-up/quadrature",
    "set-up/hessian pattern",
    "set-up/symbolic analysis",
    "relax",
    "relax/energy and gradient",
    "relax/hessian assembly",
    "relax/factorization",
    "relax/self-intersection check",
    "eigenvalues",
    "write shape.vtu",
    "write shape.png",
];

/// Richardson extrapolation of three values on meshes h, h/2, h/4 (`e0, e1, e2`), with
/// the observed order `p = log₂((e0 − e1)/(e1 − e2))`: `E∞ = e2 − (e1 − e2)/(2^p − 1)`.
/// None when the differences do not shrink monotonically (no asymptotic range).
pub fn richardson(e0: f64, e1: f64, e2: f64) -> Option<(f64, f64)> {
    let (d1, d2) = (e0 - e1, e1 - e2);
    if d1 == 0.0 || d2 == 0.0 || d1.signum() != d2.signum() || d2.abs() >= d1.abs() {
        return None;
    }
    let p = (d1 / d2).log2();
    Some((e2 - d2 / (2f64.powf(p) - 1.0), p))
}

fn run_level(level: usize) -> Result<Run> {
    let problem = Problem::fem(1.0, Some(0.8), 0.0, level).unconfined();
    timing::set_peaks_per_stage(true);
    let t0 = Instant::now();
    let sol = pipeline::solve(&problem);
    let seconds = t0.elapsed().as_secs_f64();
    let sol = sol?;
    if !sol.status.is_valid() {
        timing::set_peaks_per_stage(false);
        return Err(StudyError::Failed(format!(
            "the free prolate at level {level} ended {:?}: {}",
            sol.status, sol.reason
        )));
    }
    let dir = std::env::temp_dir().join(format!(
        "flexovesicle-scaling-{}-{level}",
        std::process::id()
    ));
    let (written, wt) = timing::scope(|| output::write_outputs(&dir, &sol));
    timing::set_peaks_per_stage(false);
    let _ = std::fs::remove_dir_all(&dir);
    written?;
    let Detail::Fem(d) = &sol.detail else {
        return Err(StudyError::Failed("not a method-(ii) solution".into()));
    };
    let st = sol.state.as_ref().expect("a converged state");
    let mut timings = sol.timings.clone();
    timings.extend(&wt);
    Ok(Run {
        level,
        vertices: d.relaxed.positions.len(),
        energy: st.energy.total,
        residual: st.residual,
        newton_steps: d.relaxed.iterations,
        seconds,
        timings,
    })
}

/// The study: levels 3–7 (quick: 2–3).
pub fn study_mesh_scaling(q: bool, mut progress: impl FnMut(&str)) -> Result<Section> {
    let t0 = Instant::now();
    let levels: Vec<usize> = if q { vec![2, 3] } else { (3..=7).collect() };
    let p = Params::new(1.0, Some(0.8), 0.0, Confinement::Free)?;
    let ax = axisym::solve(
        &p,
        &AxisymOptions {
            branch: Some(Branch::Prolate),
            ..Default::default()
        },
    )?
    .map_err(|nf| StudyError::Failed(format!("method (i), free prolate: {nf}")))?;
    let e_ax = ax.eval.energy;
    let mut runs = Vec::new();
    for &l in &levels {
        progress(&format!("mesh scaling: level {l}"));
        runs.push(run_level(l)?);
    }
    let mut body = String::from(
        "The free prolate (a, v, e) = (1, 0.8, 0) solved by the whole pipeline at each level (`flexovesicle relax --free --area 1 --volume 0.8 --level L`: method (i) start, revolved onto the level-L mesh, Newton on the exact sparse Hessian, the lowest eigenvalues, then the writers of `--out`), one process, this machine. Each cell: wall time in seconds (number of calls), then the stage's own peak resident set in MiB (the high-water mark reset at the start of every stage: `timing::set_peaks_per_stage`; it includes what the process already holds, about 300 MiB from the earlier studies of this report). The exponent is the least-squares slope of log(time per call) against log(#vertices) over the three finest levels (blank where a stage takes under 20 ms there: timer noise). Method (i)'s start does not depend on the level. The symbolic analysis is faer's supernodal LDLᵀ (fill-reducing ordering, then the elimination tree); the numeric factorisation runs on one thread (`Par::Seq`) so that results do not depend on the thread count.\n\n",
    );
    let _ = write!(body, "| stage |");
    for r in &runs {
        let _ = write!(body, " level {} ({} vertices) |", r.level, r.vertices);
    }
    body.push_str(" exponent |\n|---|");
    for _ in &runs {
        body.push_str("---|");
    }
    body.push_str("---|\n");
    for &name in STAGES {
        let _ = write!(body, "| {name} |");
        let mut pts = Vec::new();
        for r in &runs {
            match r.timings.get(name).filter(|s| s.calls > 0) {
                Some(s) => {
                    let _ = write!(
                        body,
                        " {:.3} ({}); {} |",
                        s.seconds,
                        s.calls,
                        s.peak_rss_mib.map_or("—".into(), |m| format!("{m:.0} MiB"))
                    );
                    pts.push((r.vertices as f64, s.seconds / s.calls as f64));
                }
                None => body.push_str(" |"),
            }
        }
        let top: Vec<(f64, f64)> = pts.iter().rev().take(3).copied().collect();
        let exponent = if top.len() >= 2 && top.iter().all(|p| p.1 >= 0.02) {
            loglog_slope(&top).map_or(String::new(), |s| format!("{s:.2}"))
        } else {
            String::new()
        };
        let _ = writeln!(body, " {exponent} |");
    }
    let _ = write!(body, "| whole solve |");
    let pts: Vec<(f64, f64)> = runs
        .iter()
        .map(|r| (r.vertices as f64, r.seconds))
        .collect();
    for r in &runs {
        let peak = r
            .timings
            .stages()
            .iter()
            .filter_map(|s| s.peak_rss_mib)
            .fold(0.0f64, f64::max);
        let _ = write!(body, " {:.2}; {peak:.0} MiB |", r.seconds);
    }
    let top: Vec<(f64, f64)> = pts.iter().rev().take(3).copied().collect();
    let _ = writeln!(
        body,
        " {} |",
        loglog_slope(&top).map_or(String::new(), |s| format!("{s:.2}"))
    );
    let _ = write!(
        body,
        "\nConvergence of the energy against method (i) (E = {e_ax:.12}, free prolate). Observed order p = log₂(d_{{l−1}}/d_l) of the differences d_l = E_l − E_{{l−1}} between consecutive levels; Richardson: E∞ = E_l − d_l/(2^p − 1) from levels l − 2, l − 1, l with that p.\n\n| level | vertices | E (FE) | E − E(i) | relative | Newton steps | residual | observed order | Richardson E∞ | relative E∞ − E(i) |\n|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for (k, r) in runs.iter().enumerate() {
        let rich = (k >= 2)
            .then(|| richardson(runs[k - 2].energy, runs[k - 1].energy, r.energy))
            .flatten();
        let _ = writeln!(
            body,
            "| {} | {} | {:.10} | {:.2e} | {:.2e} | {} | {:.1e} | {} | {} | {} |",
            r.level,
            r.vertices,
            r.energy,
            r.energy - e_ax,
            (r.energy - e_ax) / e_ax,
            r.newton_steps,
            r.residual,
            rich.map_or("—".into(), |(_, p)| format!("{p:.2}")),
            rich.map_or("—".into(), |(e, _)| format!("{e:.10}")),
            rich.map_or("—".into(), |(e, _)| format!("{:.1e}", (e - e_ax) / e_ax)),
        );
    }
    Ok(Section {
        title: "Mesh scaling of method (ii): stages, memory, convergence to level 7".into(),
        body,
        images: Vec::new(),
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// One confined relaxation of [`study_confined_levels`].
struct ConfinedRun {
    energy: f64,
    status: flexovesicle::model::Status,
    residual: f64,
    newton_steps: usize,
    contacts: usize,
    seconds: f64,
}

/// The confined (1.2, 0.8) vesicle relaxed from the revolved method-(i) shape at `level`
/// (the pipeline of `relax`, default options but `--no-descend`: the study follows the
/// axisymmetric equilibrium that method (i) computes over the levels; a state of lower
/// energy that a step off a saddle might reach is another equilibrium).
fn run_confined(e: f64, level: usize) -> Result<ConfinedRun> {
    let mut problem = Problem::fem(1.2, Some(0.8), e, level);
    if let Method::Fem(m) = &mut problem.method {
        m.descend = false;
    }
    let t0 = Instant::now();
    let sol = pipeline::solve(&problem)?;
    let seconds = t0.elapsed().as_secs_f64();
    let Detail::Fem(d) = &sol.detail else {
        return Err(StudyError::Failed("not a method-(ii) solution".into()));
    };
    let st = sol.state.as_ref().ok_or_else(|| {
        StudyError::Failed(format!(
            "the confined vesicle at e = {e}, level {level}, has no state: {}",
            sol.reason
        ))
    })?;
    Ok(ConfinedRun {
        energy: st.energy.total,
        status: sol.status,
        residual: st.residual,
        newton_steps: d.relaxed.iterations,
        contacts: d.relaxed.contact.as_ref().map_or(0, |c| c.contact_vertices),
        seconds,
    })
}

/// Levels 4–6 of the confined (a, v) = (1.2, 0.8) vesicle at e = 0, ±1 (issue 19): the
/// energies, their observed order and the Richardson extrapolation over levels 4–6
/// against method (i) (quick: levels 2–4 at e = 0).
pub fn study_confined_levels(q: bool, mut progress: impl FnMut(&str)) -> Result<Section> {
    let t0 = Instant::now();
    let (levels, fields): (Vec<usize>, Vec<f64>) = if q {
        (vec![2, 3, 4], vec![0.0])
    } else {
        (vec![4, 5, 6], vec![0.0, 1.0, -1.0])
    };
    let mut body = format!(
        "The confined vesicle at (a, v) = (1.2, 0.8) by method (ii) at levels {}–{} \
         (`flexovesicle relax --area 1.2 --volume 0.8 --field e --level L --no-descend`, \
         otherwise default options: residual tolerance 1e-8; the axisymmetric equilibrium \
         that method (i) computes, followed over the levels) against method (i). Observed order p = log₂(d_{{l−1}}/d_l) of \
         the differences d_l = E_l − E_{{l−1}} between consecutive levels; Richardson: E∞ = E_l − \
         d_l/(2^p − 1) from the three levels, with that p. Wall time: the whole solve (method \
         (i) start, revolve, set-up, relax, eigenvalues), one process, this machine.\n\n\
         | e | level | vertices | E (FE) | E − E(i) | relative | status | residual | Newton steps | contact vertices | wall time (s) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n",
        levels[0],
        levels[levels.len() - 1]
    );
    let mut extrapolated = String::from(
        "\nRichardson extrapolation over the three levels:\n\n\
         | e | E (method i) | observed order p | E∞ | E∞ − E(i) | relative |\n|---|---|---|---|---|---|\n",
    );
    for &e in &fields {
        let ax = flexovesicle::axisym::solve(
            &flexovesicle::model::Params::new(
                1.2,
                Some(0.8),
                e,
                flexovesicle::model::Confinement::Confined,
            )?,
            &flexovesicle::axisym::AxisymOptions::default(),
        )?
        .map_err(|nf| StudyError::Failed(format!("method (i) at e = {e}: {nf}")))?;
        let ei = ax.eval.energy;
        let mut es = Vec::new();
        for &level in &levels {
            progress(&format!("confined (1.2, 0.8, e = {e}) at level {level}"));
            let r = run_confined(e, level)?;
            let row = format!(
                "| {e} | {level} | {} | {:.10} | {:+.3e} | {:.3e} | {:?} | {:.1e} | {} | {} | {:.1} |",
                10 * 4usize.pow(level as u32) + 2,
                r.energy,
                r.energy - ei,
                (r.energy - ei) / ei,
                r.status,
                r.residual,
                r.newton_steps,
                r.contacts,
                r.seconds
            );
            // each row as it is measured: an hour-long study that is stopped keeps them
            progress(&row);
            let _ = writeln!(body, "{row}");
            es.push(r.energy);
        }
        match richardson(es[0], es[1], es[2]) {
            Some((inf, p)) => {
                let _ = writeln!(
                    extrapolated,
                    "| {e} | {ei:.10} | {p:.2} | {inf:.10} | {:+.2e} | {:.2e} |",
                    inf - ei,
                    (inf - ei).abs() / ei.abs()
                );
            }
            None => {
                let _ = writeln!(
                    extrapolated,
                    "| {e} | {ei:.10} | — (differences not monotone) | — | — | — |"
                );
            }
        }
    }
    body.push_str(&extrapolated);
    Ok(Section {
        title: "Method (ii) confined at levels 4–6 against method (i)".into(),
        body,
        images: Vec::new(),
        seconds: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Richardson recovers the limit and the order of an exact power law, and refuses
    /// differences that do not shrink.
    #[test]
    fn richardson_recovers_a_power_law() {
        let e = |l: i32| 3.0 + 0.7 * 2f64.powi(-2 * l);
        let (lim, p) = richardson(e(3), e(4), e(5)).unwrap();
        assert!((lim - 3.0).abs() < 1e-14 && (p - 2.0).abs() < 1e-10);
        assert!(richardson(1.0, 2.0, 1.5).is_none());
        assert!(richardson(1.0, 1.1, 1.3).is_none());
    }
}
