//! Symmetry, saddles, reorientation and starts without method (i) (issue 16): the point
//! groups found on limit surfaces of known symmetry, the free prolate put in a field along
//! its axis (a saddle) and the descent from it, the prolate tilted against the field turning
//! to it, and `--init grow` where the revolved method-(i) start fails. Level 3.

use super::studies::{Result, Section, StudyError};
use flexovesicle::pipeline::{self, Detail, FemMethod, Method, Problem, Solution, Start};
use flexovesicle::surface::{
    fit_limit_positions, limit_positions, refined_sphere, symmetry, Mesh, Symmetry, SymmetryOptions,
};
use std::fmt::Write as _;
use std::time::Instant;

/// The control points whose limit surface is `shape` of the unit sphere (level `level`).
fn shaped(level: usize, shape: impl Fn([f64; 3]) -> [f64; 3]) -> Result<(Mesh, Vec<[f64; 3]>)> {
    let (mesh, x) = refined_sphere(level)?;
    let targets: Vec<[f64; 3]> = limit_positions(&mesh, &x)
        .iter()
        .map(|&p| {
            let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            shape([p[0] / r, p[1] / r, p[2] / r])
        })
        .collect();
    let x = fit_limit_positions(&mesh, &targets)?;
    Ok((mesh, x))
}

fn bump(p: [f64; 3], d: [f64; 3], a: f64) -> f64 {
    let c = p[0] * d[0] + p[1] * d[1] + p[2] * d[2];
    1.0 + a * (-(1.0 - c) * 8.0).exp()
}

fn scaled(p: [f64; 3], r: f64, s: [f64; 3]) -> [f64; 3] {
    [s[0] * r * p[0], s[1] * r * p[1], s[2] * r * p[2]]
}

fn fem(field: f64, start: Option<Start>, descend: bool, free: bool) -> Problem {
    let mut p = Problem::fem(1.0, Some(0.8), field, 3);
    p.free = free;
    p.method = Method::Fem(FemMethod {
        level: 3,
        start,
        descend,
        ..FemMethod::default()
    });
    p
}

fn detail(s: &Solution) -> Result<&pipeline::FemDetail> {
    match &s.detail {
        Detail::Fem(d) => Ok(d),
        _ => Err(StudyError::Failed(format!(
            "no method-(ii) state: {}",
            s.reason
        ))),
    }
}

/// The status word of a solution.
fn status(s: &Solution) -> String {
    serde_json::to_value(s.status)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

fn group(d: &pipeline::FemDetail) -> String {
    d.symmetry.as_ref().map_or("—".into(), |s| s.group.clone())
}

fn margins(s: &Symmetry) -> String {
    let f = |x: Option<f64>| x.map_or("—".into(), |v| format!("{v:.4}"));
    format!("{} / {}", f(s.accepted_max), f(s.rejected_min))
}

/// The study (quick: the synthetic shapes only).
pub fn study_symmetry(q: bool, mut progress: impl FnMut(&str)) -> Result<Section> {
    let t0 = Instant::now();
    let mut body = String::from(
        "Point groups from the shape (`surface::symmetry`, docs/conventions.md §8) on limit \
         surfaces of known symmetry (level 3, fitted through their control points; f = z): \
         the margins are the largest accepted and the smallest rejected defect in mesh \
         spacings h (tolerance 0.1; a rejected defect is summed up to 10 tolerances, so 1.0 \
         there reads \"at least\").\n\n\
         | shape | expected | found | axis | mirror planes | accepted / rejected defect (h) |\n\
         |---|---|---|---|---|---|\n",
    );
    let z = [0.0, 0.0, 1.0];
    let ell = |p: [f64; 3], r: f64| scaled(p, r, [1.3, 1.0, 0.7]);
    let d2 = [0.6f64.cos(), 0.6f64.sin(), 0.0];
    let d3 = [0.0, 0.5f64.sin(), 0.5f64.cos()];
    type Shape = Box<dyn Fn([f64; 3]) -> [f64; 3]>;
    let cases: Vec<(&str, &str, Shape)> = vec![
        ("sphere", "Kh", Box::new(|p| p)),
        (
            "spheroid 0.8 × 0.8 × 1.3",
            "D∞h",
            Box::new(|p| scaled(p, 1.0, [0.8, 0.8, 1.3])),
        ),
        (
            "pear r = 1 + 0.15 P₃(cos θ)",
            "C∞v",
            Box::new(|p| scaled(p, 1.0 + 0.075 * (5.0 * p[2].powi(3) - 3.0 * p[2]), [1.0; 3])),
        ),
        (
            "ellipsoid 1.3 × 1 × 0.7",
            "D2h",
            Box::new(move |p| ell(p, 1.0)),
        ),
        (
            "ellipsoid + bump on x",
            "C2v",
            Box::new(move |p| ell(p, bump(p, [1.0, 0.0, 0.0], 0.3))),
        ),
        (
            "+ a bump in the x–y plane",
            "Cs",
            Box::new(move |p| ell(p, bump(p, [1.0, 0.0, 0.0], 0.3) * bump(p, d2, 0.2))),
        ),
        (
            "+ a bump out of it",
            "C1",
            Box::new(move |p| {
                ell(
                    p,
                    bump(p, [1.0, 0.0, 0.0], 0.3) * bump(p, d2, 0.2) * bump(p, d3, 0.25),
                )
            }),
        ),
    ];
    for (name, want, shape) in &cases {
        let (mesh, x) = shaped(3, shape)?;
        let s = symmetry(&mesh, &x, z, &SymmetryOptions::default())?;
        let axis = s.axis.map_or("—".into(), |a| {
            format!("({:.3}, {:.3}, {:.3})", a[0], a[1], a[2])
        });
        let planes = match s.mirror_planes {
            flexovesicle::surface::MirrorCount::Finite(n) => n.to_string(),
            flexovesicle::surface::MirrorCount::Infinite => "∞".into(),
        };
        let _ = writeln!(
            body,
            "| {name} | {want} | {} | {axis} | {planes} | {} |",
            s.group,
            margins(&s)
        );
    }
    let mut images = Vec::new();
    if !q {
        // the saddle and its descent
        progress("symmetry: the free prolate at e = 0, then at e = −1 along its axis");
        let dir = std::env::temp_dir().join(format!("fv-validate-sym-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| StudyError::Failed(e.to_string()))?;
        let p0 = pipeline::solve(&fem(0.0, None, true, true))?;
        let d0 = detail(&p0)?;
        let path = dir.join("prolate.off");
        flexovesicle::meshio::save_mesh(&path, &d0.mesh, &d0.relaxed.positions)?;
        let t = Instant::now();
        let saddle = pipeline::solve(&fem(-1.0, Some(Start::Mesh(path.clone())), false, true))?;
        let ts = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let down = pipeline::solve(&fem(-1.0, Some(Start::Mesh(path.clone())), true, true))?;
        let td = t.elapsed().as_secs_f64();
        let (ds, dd) = (detail(&saddle)?, detail(&down)?);
        let ev = |d: &pipeline::FemDetail| {
            d.eigenvalues.as_ref().map_or("—".into(), |e| {
                e.iter()
                    .take(3)
                    .map(|v| format!("{v:.4}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
        };
        let _ = write!(
            body,
            "\n**From a saddle to a minimum.** The free prolate (1, 0.8) relaxed at e = 0 \
             (E = {:.10}, {}, index {}) and relaxed again at e = −1 with f along its axis \
             (e < 0 favours normals along f, so both tilts of the axis lower the energy):\n\n\
             | run | E | status | stability index | lowest eigenvalues | symmetry | time (s) |\n\
             |---|---|---|---|---|---|---|\n\
             | `--no-descend` | {:.10} | {} | {} | {} | {} | {ts:.1} |\n\
             | default (descent) | {:.10} | {} | {} | {} | {} | {td:.1} |\n\n\
             Every equilibrium the default run met, lowest first:\n\n\
             | E | status | index | symmetry | from |\n|---|---|---|---|---|\n",
            p0.energy().unwrap_or(f64::NAN),
            group(d0),
            d0.stability_index.map_or("—".into(), |i| i.to_string()),
            saddle.energy().unwrap_or(f64::NAN),
            status(&saddle),
            ds.stability_index.map_or("—".into(), |i| i.to_string()),
            ev(ds),
            group(ds),
            down.energy().unwrap_or(f64::NAN),
            status(&down),
            dd.stability_index.map_or("—".into(), |i| i.to_string()),
            ev(dd),
            group(dd),
        );
        for e in &dd.equilibria {
            let _ = writeln!(
                body,
                "| {:.10} | {} | {} | {} | {} |",
                e.energy,
                e.status,
                e.stability_index.map_or("—".into(), |i| i.to_string()),
                e.symmetry.as_ref().map_or("—".into(), |s| s.group.clone()),
                e.origin
            );
        }
        images.push((
            "symmetry_saddle.png".to_string(),
            pipeline::output::shape_picture(&saddle, ds)?,
        ));
        images.push((
            "symmetry_descended.png".to_string(),
            pipeline::output::shape_picture(&down, dd)?,
        ));
        body.push_str(
            "\n![the saddle](symmetry_saddle.png)\n![after the descent](symmetry_descended.png)\n",
        );
        // reorientation
        progress("symmetry: the prolate tilted 30° against the field at e = 1");
        let f = [0.5, 0.0, 0.75f64.sqrt()];
        let with_dir = |start: Option<Start>, dir: [f64; 3]| {
            let mut p = fem(1.0, start, true, true);
            p.field_dir = dir;
            pipeline::solve(&p)
        };
        let turned = with_dir(Some(Start::Mesh(path)), f)?;
        let aligned = with_dir(None, f)?;
        let along_z = with_dir(None, z)?;
        let dt = detail(&turned)?;
        let angle = dt
            .symmetry
            .as_ref()
            .and_then(|s| s.axis)
            .map_or(f64::NAN, |a| {
                (a[0] * f[0] + a[1] * f[1] + a[2] * f[2])
                    .abs()
                    .min(1.0)
                    .acos()
                    .to_degrees()
            });
        let (et, ea, ez) = (
            turned.energy().unwrap_or(f64::NAN),
            aligned.energy().unwrap_or(f64::NAN),
            along_z.energy().unwrap_or(f64::NAN),
        );
        let _ = write!(
            body,
            "\n**Reorientation.** The same prolate (axis z) at e = 1 with f tilted 30° \
             towards x (e > 0 favours the prolate along f): it turns until its symmetry axis \
             lies {angle:.2}° from f ({}), E = {et:.10}; started along f (the revolved \
             method-(i) start rotated to f) E = {ea:.10}, and with f = z E = {ez:.10}. The \
             turned state lies {:.2e} (relative) above the aligned one: normal steps cannot \
             slide the control mesh, which the rotation leaves distorted. The aligned solve \
             does not depend on the direction of f ({:.1e}).\n",
            group(dt),
            (et - ea) / ea,
            (ea - ez).abs() / ez,
        );
        let _ = std::fs::remove_dir_all(&dir);
        // --init grow
        progress("symmetry: --init grow at (0.5, 0.3, 2)");
        let grow_at = |start: Start| {
            let mut p = Problem::fem(0.5, Some(0.3), 2.0, 3);
            p.method = Method::Fem(FemMethod {
                level: 3,
                start: Some(start),
                ..FemMethod::default()
            });
            let t = Instant::now();
            pipeline::solve(&p).map(|s| (s, t.elapsed().as_secs_f64()))
        };
        let (g, tg) = grow_at(Start::Grow)?;
        let (r, tr) = grow_at(Start::Axisym)?;
        let _ = write!(
            body,
            "\n**A start without method (i)** (`--init grow`) at (a, v, e) = (0.5, 0.3, 2): \
             {} (E = {:.10}, {:.1} s, {}); from the revolved method-(i) start: {} ({:.1} s; \
             {}). The path (each state relaxed from the previous one):\n\n\
             | a | v | e | E | status | contact vertices | index | symmetry |\n\
             |---|---|---|---|---|---|---|---|\n",
            status(&g),
            g.energy().unwrap_or(f64::NAN),
            tg,
            detail(&g).map(group).unwrap_or_default(),
            status(&r),
            tr,
            r.reason,
        );
        if let Ok(dg) = detail(&g) {
            for s in &dg.path {
                let _ = writeln!(
                    body,
                    "| {:.4} | {:.4} | {} | {:.10} | {} | {} | {} | {} |",
                    s.params.area,
                    s.params.volume.unwrap_or(f64::NAN),
                    s.params.field,
                    s.state.energy,
                    s.state.status,
                    s.state.contact_vertices,
                    s.state
                        .stability_index
                        .map_or("—".into(), |i| i.to_string()),
                    s.state
                        .symmetry
                        .as_ref()
                        .map_or("—".into(), |x| x.group.clone())
                );
            }
        }
    }
    Ok(Section {
        title: "Symmetry, saddles, reorientation and starts without method (i)".into(),
        body,
        images,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
