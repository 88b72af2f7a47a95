//! The self-contact study (`--section self-contact`; issue 15, docs/conventions.md §7):
//! method (ii) with the gap d between distinct parts of the membrane as a constraint, on a
//! free point contact (the pressed disc, level 3) and on the confined invagination
//! of the growth path to Fig. 4 at (1.3, 0.7, e = 10), level 3, where two convex sheets
//! meet between the samples.

use super::studies::{Result, Section, StudyError};
use flexovesicle::model::{Confinement, Params, Status};
use flexovesicle::solve::self_contact::{SelfContactOptions, SelfContactSet};
use flexovesicle::solve::self_term::SelfTerm;
use flexovesicle::solve::{RelaxOptions, Relaxed, Relaxer};
use flexovesicle::surface::{pinched_sphere, Discretization, Mesh, QuadratureSpec};
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::time::Instant;

/// The gap measured on a relaxed state: one subdivision finer than the rows (the finer
/// points' distances to the limit surface) and on the limit surface by the fine-point and
/// pair rows.
fn gaps(mesh: &Mesh, x: &[[f64; 3]], d: f64) -> Result<(Option<f64>, Option<f64>)> {
    let finer = SelfContactSet::new(mesh, SelfContactOptions::default())?;
    let at_finer = finer.gap_min(x, 2.0 * d)?;
    let rows = SelfContactSet::for_solve(mesh)?;
    Ok((at_finer, SelfTerm::smooth_gap_min(&rows, x, d, 2.0 * d)))
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("—".into(), |v| format!("{v:.digits$}"))
}

/// One row of the table.
fn row(
    body: &mut String,
    case: &str,
    mesh: &Mesh,
    r: &Relaxed,
    d: Option<f64>,
    seconds: f64,
) -> Result<()> {
    let (finer, smooth) = match d {
        Some(d) => gaps(mesh, &r.positions, d)?,
        None => gaps(mesh, &r.positions, 0.04)?,
    };
    let sc = r.self_contact.as_ref();
    let _ = writeln!(
        body,
        "| {case} | {} | {:?} | {:.8} | {} | {} | {} | {} | {} | {} | {} | {:.1} |",
        mesh.n_vertices(),
        r.status,
        r.energy,
        r.iterations,
        d.map_or("—".into(), |d| format!("{d:.6}")),
        opt(finer, 7),
        opt(smooth, 7),
        sc.map_or("—".into(), |s| s.pairs.to_string()),
        opt(sc.and_then(|s| s.pressure_min), 2),
        sc.map_or("—".into(), |s| format!("{:.1e}", s.force_total)),
        seconds
    );
    Ok(())
}

fn area_volume(mesh: &Mesh, x: &[[f64; 3]]) -> Result<(f64, f64)> {
    let disc = Discretization::new(mesh, &QuadratureSpec::default())?;
    let a = flexovesicle::terms::energy(&disc, x, &[&flexovesicle::terms::Area])?;
    let v = flexovesicle::terms::energy(&disc, x, &[&flexovesicle::terms::Volume])?;
    Ok((a / (4.0 * PI), v / (4.0 * PI / 3.0)))
}

/// Relaxes `x` at `params` without the gap and with it (d), a table row for each: `case`
/// then ", no constraint" and `with`.
#[allow(clippy::too_many_arguments)]
fn without_and_with(
    body: &mut String,
    relaxer: &mut Relaxer,
    mesh: &Mesh,
    x: &[[f64; 3]],
    params: &Params,
    d: f64,
    case: &str,
    with: &str,
) -> Result<()> {
    for gap in [None, Some(d)] {
        let opts = RelaxOptions {
            self_contact_gap: gap,
            ..RelaxOptions::default()
        };
        let t = Instant::now();
        let r = relaxer.relax(x, params, &opts, None)?;
        let label = match gap {
            None => format!("{case}, no constraint"),
            Some(_) => format!("{case}, {with}"),
        };
        row(body, &label, mesh, &r, gap, t.elapsed().as_secs_f64())?;
    }
    Ok(())
}

/// The study.
pub fn study_self_contact(quick: bool, mut progress: impl FnMut(&str)) -> Result<Section> {
    let t0 = Instant::now();
    let mut body = String::from(
        "Method (ii) with the gap d as a constraint (`relax --self-contact`; \
         docs/conventions.md §7): the PHR term on the fine-point rows and the pair rows \
         (the closest pair of two convex sheets between the samples). Columns: the gap \
         measured on the relaxed state one subdivision finer than the rows (`finer`: the \
         twice-subdivided points' distances to the other sheet's limit surface) and on the \
         limit surface by the fine-point and pair rows (`smooth`); a state must pass both \
         (≥ d(1 − 1e-6)); pressed rows; the smallest pressure; |Σ forces| (internal: \
         ≈ 0); time of the relax.\n\n\
         | case | vertices | status | E | Newton steps | d | gap (finer) | gap (smooth) | \
         pressed rows | pressure min | \\|Σ F\\| | time (s) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    // the pressed disc (tests/fem_self_contact.rs), free: relaxed at the volume of the
    // 0.06-apart disc, then at that of the 0.02-apart one without and with the gap
    // (level 4: the disc relaxed at the first volume does not converge in 300 Newton
    // steps, residual 1e7 — the squeezed disc is hard without the constraint too)
    let _ = quick;
    {
        let level = 3;
        progress(&format!("self-contact: the pressed disc, level {level}"));
        let (mesh, x0) = pinched_sphere(level, 0.3)?;
        let (area, _) = area_volume(&mesh, &x0)?;
        let vol = |sep: f64| -> Result<f64> {
            let (m, x) = pinched_sphere(level, sep)?;
            Ok(area_volume(&m, &x)?.1)
        };
        let p1 = Params::new(area, Some(vol(0.06)?), 0.0, Confinement::Free)?;
        let p2 = Params::new(area, Some(vol(0.02)?), 0.0, Confinement::Free)?;
        let mut relaxer = Relaxer::new(&mesh)?;
        let r1 = relaxer.relax(&x0, &p1, &RelaxOptions::default(), None)?;
        if r1.status != Status::Converged {
            return Err(StudyError::Failed(format!(
                "the pressed disc at level {level}: {}",
                r1.reason
            )));
        }
        let rows = SelfContactSet::for_solve(&mesh)?;
        let d1 = SelfTerm::smooth_gap_min(&rows, &r1.positions, 0.05, 0.1)
            .ok_or_else(|| StudyError::Failed("the disc's sheets are not near".into()))?;
        without_and_with(
            &mut body,
            &mut relaxer,
            &mesh,
            &r1.positions,
            &p2,
            0.9 * d1,
            &format!("pressed disc L{level}"),
            &format!("gap 0.9 × {d1:.4}"),
        )?;
    }
    // the confined invagination of the growth path to Fig. 4 at e = 10
    progress("self-contact: the invagination at (1.3, 0.7, e = 10), level 3");
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/invagination_a1.3_v0.7_e10_level3.off"
    );
    let (mesh, x0) = flexovesicle::meshio::load_mesh(path)?;
    let d = 0.01;
    let (p0, s0) = gaps(&mesh, &x0, d)?;
    let params = Params::new(1.3, Some(0.7), 10.0, Confinement::Confined)?;
    let mut relaxer = Relaxer::new(&mesh)?;
    without_and_with(
        &mut body,
        &mut relaxer,
        &mesh,
        &x0,
        &params,
        d,
        "invagination (1.3, 0.7, 10) L3",
        "gap 0.01",
    )?;
    let _ = write!(
        body,
        "\nThe invagination's start (`tests/data/invagination_a1.3_v0.7_e10_level3.off`) is \
         the state of the growth path relaxed with the fine-point rows alone: finer gap {} and \
         smooth gap {} for d = 0.01 — its fine points were held at d, but the outer sheet on \
         the wall and the invagination face each other between them closer than that. \
         Without the constraint the relaxation crosses itself (status above); with the \
         fine-point and pair rows it holds d on the limit surface. The pressed disc is a \
         point contact of two convex sheets, free: its constrained energy lies above the \
         unconstrained one by the work of the contact force (the envelope identity \
         ∂E*/∂d = Σλ is tested in tests/fem_self_contact.rs). Method (i) has no \
         self-contact shooting yet, so there is no axisymmetric reference here; a level-4 \
         confined self-contact state is not in the table (the level-3 state subdivided has \
         limit points outside the wall: the level-3 wall constraint holds at the vertex \
         limit points only).\n",
        opt(p0, 7),
        opt(s0, 7)
    );
    Ok(Section {
        title: "Self-contact (method (ii))".into(),
        body,
        images: Vec::new(),
        seconds: t0.elapsed().as_secs_f64(),
    })
}
