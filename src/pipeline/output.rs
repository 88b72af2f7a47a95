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

    /// Method (ii)'s limit surface coloured by the energy density, in panels.
    pub fn shape_picture(s: &Solution, d: &FemDetail) -> Result<Canvas> {
        let r = &d.relaxed;
        let lim = crate::surface::limit_positions(&d.mesh, &r.positions);
        let (_, u) = crate::io::vtu::vertex_fields(
            &d.mesh,
            &r.positions,
            s.params.field,
            s.params.field_dir,
        )?;
        let mut mo = crate::render::MeshOptions::new(&lim, d.mesh.faces());
        mo.values = Some(&u);
        mo.value_label = "u".into();
        mo.title = format!(
            "a={} v={:.4} e={} E={:.6} ({} vertices)",
            s.params.area,
            r.volume,
            s.params.field,
            r.energy,
            lim.len()
        );
        let clip = crate::render::ClipPlane::facing(mo.view_from);
        Ok(crate::render::render_mesh_panels(&mo, clip))
    }
}
