//! The files of a run (`--out DIR`): `summary.json` (the report of [`super::report::json`]),
//! and for method (i) `profile.csv` and `profile.png`, for method (ii) `shape.vtu`,
//! `shape.png` (pictures with the `render` feature) and the relaxed control mesh
//! `control.off` / `control.ply` (readable by `energy --mesh` and `relax --init`). Every
//! file is written atomically, the summary last.

use super::report;
use super::solution::{Detail, Solution};
use crate::error::{Error, Result};
use crate::io::write_atomic;
use std::path::Path;

fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::Io {
        path: dir.display().to_string(),
        source: e,
    })
}

/// Writes the files of `s` into `dir` (created if needed); returns their names.
pub fn write_outputs(dir: &Path, s: &Solution) -> Result<Vec<&'static str>> {
    create_dir(dir)?;
    let js = report::json(s);
    let mut names = Vec::new();
    match &s.detail {
        Detail::Axisym(a) => {
            #[cfg(feature = "render")]
            {
                let png = pictures::profile_picture(a);
                save_png(&png, &dir.join("profile.png"))?;
                names.push("profile.png");
            }
            write_atomic(
                &dir.join("profile.csv"),
                crate::io::report::profile_csv(a).as_bytes(),
            )?;
            names.push("profile.csv");
        }
        Detail::Fem(d) => {
            let r = &d.relaxed;
            // Confined: the limit points of the control vertices with the contact pressure
            // and wall force per vertex (extra data need the unrefined surface).
            let mut extra: Vec<(&str, Vec<f64>)> = match &r.contact {
                Some(c) => vec![
                    ("contact_pressure", c.pressures.clone()),
                    ("wall_force", c.forces.clone()),
                ],
                None => Vec::new(),
            };
            // Self-contact as a constraint (--self-contact): the pressure at the vertex
            // limit points (the first #V fine limit points of the rows)
            if let Some(sc) = &r.self_contact {
                let nv = d.mesh.n_vertices();
                extra.push(("self_contact_pressure", sc.pressures[..nv].to_vec()));
            }
            crate::timing::timed("write shape.vtu", || {
                crate::io::vtu::write_limit_surface_vtu(
                    &dir.join("shape.vtu"),
                    &d.mesh,
                    &r.positions,
                    s.params.field,
                    s.params.field_dir,
                    if extra.is_empty() { 1 } else { 0 },
                    &extra,
                )
            })?;
            names.push("shape.vtu");
            names.extend(write_control_mesh(dir, &d.mesh, &r.positions)?);
            #[cfg(feature = "render")]
            {
                crate::timing::timed("write shape.png", || {
                    let pic = pictures::shape_picture(s, d)?;
                    save_png(&pic, &dir.join("shape.png"))
                })?;
                names.push("shape.png");
            }
        }
        #[cfg(feature = "damped")]
        Detail::Damped(d) => {
            crate::io::vtu::write_limit_surface_vtu(
                &dir.join("shape.vtu"),
                &d.mesh,
                &d.damped.positions,
                s.params.field,
                s.params.field_dir,
                1,
                &[],
            )?;
            names.push("shape.vtu");
            names.extend(write_control_mesh(dir, &d.mesh, &d.damped.positions)?);
        }
        Detail::None => {}
    }
    write_atomic(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&js)
            .expect("a report serialises")
            .as_bytes(),
    )?;
    names.insert(0, "summary.json");
    Ok(names)
}

/// The relaxed control mesh as `control.off` and `control.ply` (ASCII; coordinates with
/// 17 significant digits, so they read back exactly): the control points of the Loop
/// surface, which is how `energy --mesh` and `relax --init` read a mesh.
fn write_control_mesh(
    dir: &Path,
    mesh: &crate::surface::Mesh,
    positions: &[[f64; 3]],
) -> Result<[&'static str; 2]> {
    use crate::meshio::{format_mesh, Format};
    write_atomic(
        &dir.join("control.off"),
        format_mesh(mesh, positions, Format::Off).as_bytes(),
    )?;
    write_atomic(
        &dir.join("control.ply"),
        format_mesh(mesh, positions, Format::Ply).as_bytes(),
    )?;
    Ok(["control.off", "control.ply"])
}

#[cfg(feature = "render")]
fn save_png(c: &crate::render::Canvas, path: &Path) -> Result<()> {
    c.save_png(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        source: e,
    })
}

/// The picture of a method-(ii) solution as `shape.png` draws it.
#[cfg(feature = "render")]
pub use pictures::shape_picture;

#[cfg(feature = "render")]
mod pictures {
    use super::super::solution::{FemDetail, Solution};
    use crate::axisym::AxisymSolution;
    use crate::error::Result;
    use crate::model::Confinement;
    use crate::render::canvas::Canvas;
    use crate::render::profile::{
        detachment_points, profile_points, render_profile, ProfileOptions,
    };

    /// Method (i)'s profile coloured by the energy density, with the detachment points.
    pub(super) fn profile_picture(s: &AxisymSolution) -> Canvas {
        let samples = profile_points(s);
        let det = detachment_points(s);
        let title = format!(
            "a={:.3} v={:.3} e={} E={:.6} {} [{}]",
            s.eval.area,
            s.eval.volume,
            s.params.field,
            s.eval.energy,
            s.topology.name(),
            serde_json::to_value(s.status)
                .expect("a status serialises")
                .as_str()
                .unwrap_or("")
        );
        render_profile(&ProfileOptions {
            samples,
            detachments: det,
            title,
            container: s.params.confinement == Confinement::Confined,
            ..Default::default()
        })
    }

    /// Method (ii)'s limit surface coloured by the energy density u (2–98 % of its values;
    /// the control mesh
    /// Loop-subdivided [`picture_refinements`] times, at its limit points: the smooth
    /// surface, not the control polygon), in three panels with the field direction drawn:
    /// a side view (f upwards), the same cut by the plane through the centre containing f
    /// and facing the viewer (the near half removed: the invagination from the side), and
    /// the top view along f.
    pub fn shape_picture(s: &Solution, d: &FemDetail) -> Result<Canvas> {
        let r = &d.relaxed;
        let (mut m, mut x) = (d.mesh.clone(), r.positions.clone());
        for _ in 0..picture_refinements(m.n_vertices()) {
            (m, x) = crate::surface::loop_subdivide(&m, &x)?;
        }
        let lim = crate::surface::limit_positions(&m, &x);
        let (_, u) = crate::io::vtu::vertex_fields(&m, &x, s.params.field, s.params.field_dir)?;
        let mut mo = crate::render::MeshOptions::new(&lim, m.faces());
        mo.values = Some(&u);
        mo.value_range = percentile_range(&u, 0.02);
        mo.value_label = "u".into();
        mo.field_dir = Some(s.params.field_dir);
        mo.title = format!(
            "a={} v={:.4} e={} E={:.6} ({} vertices)",
            s.params.area,
            r.volume,
            s.params.field,
            r.energy,
            r.positions.len()
        );
        Ok(crate::render::render_mesh_views(
            &mo,
            &shape_views(s.params.field_dir),
        ))
    }

    /// The colour range of a picture: from the `q` to the `1 − q` quantile of the finite
    /// values, so that a narrow neck of large u does not darken the rest (the paper's colour
    /// bars saturate there too); None without finite values.
    pub fn percentile_range(u: &[f64], q: f64) -> Option<(f64, f64)> {
        let mut v: Vec<f64> = u.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let at = |t: f64| v[((t * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        Some((at(q), at(1.0 - q)))
    }

    /// Loop subdivisions of a control mesh of `n` vertices for its picture: the limit surface
    /// drawn with about 10⁴–4·10⁴ vertices (none above 12 000).
    pub fn picture_refinements(n: usize) -> usize {
        match n {
            0..=3000 => 2,
            3001..=12000 => 1,
            _ => 0,
        }
    }

    /// The three views of [`Outputs::shape_picture`] for the field direction `f`: side (from a
    /// direction p ⊥ f, slightly from above, f up), cut-away (the plane containing f normal to
    /// p), top (from f, p up).
    pub fn shape_views(f: [f64; 3]) -> Vec<crate::render::View> {
        use crate::render::{ClipPlane, View};
        let n = crate::vec3::norm(f);
        let f = if n > 0.0 {
            [f[0] / n, f[1] / n, f[2] / n]
        } else {
            [0.0, 0.0, 1.0]
        };
        // p: −y for f = z (the default side view), else −y with its f part removed
        let mut p = [0.0, -1.0, 0.0];
        let k = p[1] * f[1];
        p = [p[0] - k * f[0], p[1] - k * f[1], p[2] - k * f[2]];
        if crate::vec3::norm(p) < 1e-6 {
            p = [1.0, 0.0, 0.0];
            let k = f[0];
            p = [p[0] - k * f[0], p[1] - k * f[1], p[2] - k * f[2]];
        }
        let np = crate::vec3::norm(p);
        let p = [p[0] / np, p[1] / np, p[2] / np];
        let side = [p[0] + 0.3 * f[0], p[1] + 0.3 * f[1], p[2] + 0.3 * f[2]];
        vec![
            View {
                from: side,
                up: f,
                clip: None,
                label: "side view".into(),
            },
            View {
                from: side,
                up: f,
                clip: Some(ClipPlane::new(p)),
                label: "cut-away".into(),
            },
            View {
                from: f,
                up: [-p[0], -p[1], -p[2]],
                clip: None,
                label: "top view (along f)".into(),
            },
        ]
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn the_views_follow_the_field_and_the_colour_range_its_quantiles() {
            let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            for f in [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.6, 0.8]] {
                let v = shape_views(f);
                assert_eq!(v.len(), 3);
                let p = v[1].clip.expect("the cut").normal;
                // the cut contains f; side and cut-away look from p (and above), f up
                assert!(dot(p, f).abs() < 1e-12, "{p:?} {f:?}");
                assert!((dot(p, p) - 1.0).abs() < 1e-12);
                assert_eq!(v[0].up, f);
                assert!(dot(v[0].from, p) > 0.9);
                assert_eq!(v[2].from, f);
            }
            assert_eq!(
                shape_views([0.0, 0.0, 1.0])[1].clip.unwrap().normal,
                [0.0, -1.0, 0.0]
            );
            let u: Vec<f64> = (0..=100).map(f64::from).chain([f64::NAN]).collect();
            assert_eq!(percentile_range(&u, 0.02), Some((2.0, 98.0)));
            assert_eq!(percentile_range(&[f64::NAN], 0.02), None);
            assert_eq!(picture_refinements(642), 2);
            assert_eq!(picture_refinements(10242), 1);
            assert_eq!(picture_refinements(40962), 0);
        }
    }
}
