//! VTK XML unstructured grid (`.vtu`, ASCII) of a limit surface, for ParaView.
//!
//! The surface written is the Loop *limit* surface, not the control mesh: the control mesh
//! is subdivided `refine` times and the limit positions of the refined vertices are
//! written, with per-vertex fields (mean curvature H and energy density
//! u = 2H² + (e/2)((f·n)² − 1), area-weighted averages over the adjacent faces' quadrature
//! points) and any extra per-vertex data of the control mesh (interpolated linearly to the
//! refined vertices is not attempted: extra data are written only when `refine == 0`).
//! Format: VTK XML UnstructuredGrid, triangles (cell type 5).

use crate::error::Result;
use crate::surface::{limit_positions, loop_subdivide, Discretization, Mesh, QuadratureSpec};
use std::fmt::Write as _;
use std::path::Path;

/// Per-vertex H and u of the limit surface of (`mesh`, `x`), area-weighted averages over
/// the quadrature points of the adjacent faces.
pub fn vertex_fields(
    mesh: &Mesh,
    x: &[[f64; 3]],
    e: f64,
    f: [f64; 3],
) -> Result<(Vec<f64>, Vec<f64>)> {
    let disc = Discretization::new(mesh, &QuadratureSpec::default())?;
    let nf = mesh.n_faces();
    let mut fa = vec![0.0; nf];
    let mut fh = vec![0.0; nf];
    let mut fu = vec![0.0; nf];
    disc.for_each_geometry(x, |face, w, g| {
        let da = w * g.jacobian;
        let fn_ = f[0] * g.n[0] + f[1] * g.n[1] + f[2] * g.n[2];
        fa[face] += da;
        fh[face] += da * g.h;
        fu[face] += da * crate::model::energy_density(g.h, fn_, e);
    });
    let nv = mesh.n_vertices();
    let (mut va, mut vh, mut vu) = (vec![0.0; nv], vec![0.0; nv], vec![0.0; nv]);
    for (k, tri) in mesh.faces().iter().enumerate() {
        for &v in tri {
            va[v] += fa[k];
            vh[v] += fh[k];
            vu[v] += fu[k];
        }
    }
    for v in 0..nv {
        if va[v] > 0.0 {
            vh[v] /= va[v];
            vu[v] /= va[v];
        }
    }
    Ok((vh, vu))
}

/// Builds the VTU text of the limit surface, refined `refine` times.
pub fn limit_surface_vtu(
    mesh: &Mesh,
    x: &[[f64; 3]],
    e: f64,
    f: [f64; 3],
    refine: usize,
    extra: &[(&str, Vec<f64>)],
) -> Result<String> {
    let (mut m, mut p) = (mesh.clone(), x.to_vec());
    for _ in 0..refine {
        let (m2, p2) = loop_subdivide(&m, &p)?;
        m = m2;
        p = p2;
    }
    let (h, u) = vertex_fields(&m, &p, e, f)?;
    let lim = limit_positions(&m, &p);
    let (nv, nf) = (m.n_vertices(), m.n_faces());
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n<Piece NumberOfPoints=\"{nv}\" NumberOfCells=\"{nf}\">");
    s.push_str("<PointData Scalars=\"u\">\n");
    let mut field = |name: &str, vals: &[f64]| {
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
        );
        for v in vals {
            let _ = write!(s, "{v:.12e} ");
        }
        s.push_str("\n</DataArray>\n");
    };
    field("u", &u);
    field("H", &h);
    if refine == 0 {
        for (name, vals) in extra {
            if vals.len() == nv {
                field(name, vals);
            }
        }
    }
    s.push_str("</PointData>\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for q in &lim {
        let _ = writeln!(s, "{:.15e} {:.15e} {:.15e}", q[0], q[1], q[2]);
    }
    s.push_str("</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for t in m.faces() {
        let _ = writeln!(s, "{} {} {}", t[0], t[1], t[2]);
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for k in 0..nf {
        let _ = write!(s, "{} ", 3 * (k + 1));
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..nf {
        s.push_str("5 ");
    }
    s.push_str("\n</DataArray>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    Ok(s)
}

/// Writes the VTU atomically.
pub fn write_limit_surface_vtu(
    path: &Path,
    mesh: &Mesh,
    x: &[[f64; 3]],
    e: f64,
    f: [f64; 3],
    refine: usize,
    extra: &[(&str, Vec<f64>)],
) -> Result<()> {
    let text = limit_surface_vtu(mesh, x, e, f, refine, extra)?;
    super::write_atomic(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a limit surface through the unit sphere, H ≈ 1 and u ≈ 2 − (e/2)(1 − n_z²) at
    /// every vertex, and the VTU is well formed (counts match).
    #[test]
    fn sphere_fields_and_counts() {
        let (m, x) = crate::surface::refined_sphere(3).unwrap();
        let (h, u) = vertex_fields(&m, &x, 0.0, [0.0, 0.0, 1.0]).unwrap();
        for (hv, uv) in h.iter().zip(&u) {
            assert!((hv - 1.0).abs() < 1e-2, "{hv}");
            assert!((uv - 2.0).abs() < 5e-2, "{uv}");
        }
        let text = limit_surface_vtu(&m, &x, 1.0, [0.0, 0.0, 1.0], 1, &[]).unwrap();
        let nv = m.n_vertices() + m.n_faces() * 3 / 2; // V + E after one subdivision
        assert!(text.contains(&format!("NumberOfPoints=\"{nv}\"")));
        assert!(text.contains(&format!("NumberOfCells=\"{}\"", 4 * m.n_faces())));
    }
}
