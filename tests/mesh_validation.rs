//! Mesh construction, validation (every bad mesh refused with an error naming the
//! element), file round trips and warnings.

use flexovesicle::meshio::{format_mesh, load_mesh, parse_mesh, save_mesh, Format};
use flexovesicle::surface::{icosphere, Discretization, Mesh, QuadratureSpec, Warning};
use flexovesicle::Error;

fn mesh_err(r: flexovesicle::Result<Mesh>) -> String {
    match r {
        Err(Error::Mesh(m)) => m,
        Err(e) => panic!("unexpected error kind {e}"),
        Ok(_) => panic!("bad mesh accepted"),
    }
}

fn ico_faces() -> (usize, Vec<[usize; 3]>) {
    let (m, _) = icosphere(0).unwrap();
    (m.n_vertices(), m.faces().to_vec())
}

/// Bipyramid over a k-gon: apexes of valence k, equator of valence 4.
fn bipyramid(k: usize) -> (Mesh, Vec<[f64; 3]>) {
    let mut pos = vec![[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
    let mut faces = Vec::new();
    for i in 0..k {
        let a = 2.0 * std::f64::consts::PI * i as f64 / k as f64;
        pos.push([a.cos(), a.sin(), 0.0]);
        let (p, q) = (2 + i, 2 + (i + 1) % k);
        faces.push([0, p, q]);
        faces.push([1, q, p]);
    }
    (Mesh::new(pos.len(), faces).unwrap(), pos)
}

#[test]
fn icosphere_vertex_counts_levels_0_to_6() {
    let expect = [12, 42, 162, 642, 2562, 10242, 40962];
    for (l, &n) in expect.iter().enumerate() {
        let (m, p) = icosphere(l).unwrap();
        assert_eq!(m.n_vertices(), n);
        assert_eq!(m.n_faces(), 2 * n - 4);
        m.check_positions(&p).unwrap();
        let five = (0..n).filter(|&v| m.valence(v) == 5).count();
        assert_eq!(five, 12);
        assert!((0..n).all(|v| m.valence(v) == 5 || m.valence(v) == 6));
    }
    assert!(icosphere(99).is_err());
}

#[test]
fn open_mesh_refused_naming_the_edge() {
    let (n, mut f) = ico_faces();
    f.pop();
    let e = mesh_err(Mesh::new(n, f));
    assert!(e.contains("edge (") && e.contains("open"), "{e}");
}

#[test]
fn non_manifold_edge_refused() {
    let (n, mut f) = ico_faces();
    let [a, b, _] = f[0];
    f.push([b, a, n]); // a third face on edge (a, b), through a new vertex
    let e = mesh_err(Mesh::new(n + 1, f));
    assert!(e.contains("shared by 3 faces"), "{e}");
}

#[test]
fn inconsistent_orientation_refused_naming_faces() {
    let (n, mut f) = ico_faces();
    f[3].swap(1, 2);
    let e = mesh_err(Mesh::new(n, f));
    assert!(
        e.contains("inconsistent orientation") && e.contains("faces"),
        "{e}"
    );
}

#[test]
fn inward_orientation_refused() {
    let (m, p) = icosphere(1).unwrap();
    let flipped: Vec<[usize; 3]> = m.faces().iter().map(|f| [f[0], f[2], f[1]]).collect();
    let m2 = Mesh::new(m.n_vertices(), flipped).unwrap();
    match m2.check_positions(&p) {
        Err(Error::Mesh(e)) => assert!(e.contains("inwards"), "{e}"),
        r => panic!("{r:?}"),
    }
}

#[test]
fn genus_one_refused() {
    // 4 × 4 torus grid.
    let (nu, nv) = (4, 4);
    let id = |i: usize, j: usize| (i % nu) * nv + (j % nv);
    let mut f = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let e = mesh_err(Mesh::new(nu * nv, f));
    assert!(e.contains("genus 1"), "{e}");
}

#[test]
fn degenerate_and_duplicate_faces_refused() {
    let (n, mut f) = ico_faces();
    f[5] = [f[5][0], f[5][0], f[5][2]];
    let e = mesh_err(Mesh::new(n, f));
    assert!(e.contains("face 5 is degenerate"), "{e}");
    let (n, mut f) = ico_faces();
    let g = f[7];
    f.push([g[1], g[2], g[0]]);
    let e = mesh_err(Mesh::new(n, f));
    assert!(e.contains("duplicates face 7"), "{e}");
}

#[test]
fn index_out_of_range_and_unused_vertex_refused() {
    let (n, mut f) = ico_faces();
    f[2][1] = n + 5;
    assert!(mesh_err(Mesh::new(n, f)).contains("face 2 refers to vertex"));
    let (n, f) = ico_faces();
    assert!(mesh_err(Mesh::new(n + 1, f)).contains(&format!("vertex {n} belongs to no face")));
}

#[test]
fn disconnected_and_non_manifold_vertex_refused() {
    let (n, f) = ico_faces();
    let mut two = f.clone();
    two.extend(f.iter().map(|g| [g[0] + n, g[1] + n, g[2] + n]));
    assert!(mesh_err(Mesh::new(2 * n, two)).contains("not connected"));
    // Two icosahedra glued at one vertex (vertex 0 of the second is vertex 0 of the first).
    let map = |v: usize| if v == 0 { 0 } else { v + n - 1 };
    let mut glued = f.clone();
    glued.extend(f.iter().map(|g| [map(g[0]), map(g[1]), map(g[2])]));
    let e = mesh_err(Mesh::new(2 * n - 1, glued));
    assert!(e.contains("vertex 0 is not manifold"), "{e}");
}

#[test]
fn valence_above_12_refused() {
    let mut pos = vec![[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
    let k = 13;
    let mut faces = Vec::new();
    for i in 0..k {
        let (p, q) = (2 + i, 2 + (i + 1) % k);
        faces.push([0, p, q]);
        faces.push([1, q, p]);
        pos.push([0.0; 3]);
    }
    let e = mesh_err(Mesh::new(pos.len(), faces));
    assert!(e.contains("valence 13"), "{e}");
}

#[test]
fn nan_and_degenerate_positions_refused() {
    let (m, mut p) = icosphere(1).unwrap();
    p[17][1] = f64::NAN;
    match m.check_positions(&p) {
        Err(Error::Mesh(e)) => assert!(e.contains("vertex 17"), "{e}"),
        r => panic!("{r:?}"),
    }
    let (m, mut p) = icosphere(1).unwrap();
    let f = m.faces()[9];
    p[f[1]] = p[f[0]];
    match m.check_positions(&p) {
        Err(Error::Mesh(e)) => assert!(e.contains("is degenerate"), "{e}"),
        r => panic!("{r:?}"),
    }
}

#[test]
fn bad_files_refused_with_line_numbers() {
    let quad = "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
    match parse_mesh(quad, Format::Off, "q.off") {
        Err(Error::Parse { line, msg, .. }) => assert!(line == 7 && msg.contains("triangles")),
        r => panic!("{:?}", r.map(|_| ())),
    }
    let bad = "v 0 0 0\nv 1 x 0\n";
    match parse_mesh(bad, Format::Obj, "b.obj") {
        Err(Error::Parse { line, .. }) => assert_eq!(line, 2),
        r => panic!("{:?}", r.map(|_| ())),
    }
    let bin = "ply\nformat binary_little_endian 1.0\nend_header\n";
    assert!(matches!(
        parse_mesh(bin, Format::Ply, "b.ply"),
        Err(Error::Parse { .. })
    ));
    let (m, p) = icosphere(0).unwrap();
    let text = format_mesh(&m, &p, Format::Off);
    let mut lines: Vec<&str> = text.lines().collect();
    lines[2] = "NaN 0 0";
    match parse_mesh(&lines.join("\n"), Format::Off, "n.off") {
        Err(Error::Mesh(e)) => assert!(e.contains("vertex 0") && e.contains("non-finite"), "{e}"),
        r => panic!("{:?}", r.map(|_| ())),
    }
    assert!(load_mesh("/nonexistent/file.off").is_err());
    assert!(load_mesh("mesh.stl").is_err());
}

#[test]
fn off_obj_ply_round_trip_exactly() {
    let (m, p) = icosphere(2).unwrap();
    let dir = std::env::temp_dir().join(format!("flexovesicle-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for ext in ["off", "obj", "ply"] {
        let path = dir.join(format!("ico.{ext}"));
        save_mesh(&path, &m, &p).unwrap();
        let (m2, p2) = load_mesh(&path).unwrap();
        assert_eq!(m2.faces(), m.faces());
        assert_eq!(p2, p);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn singular_valences_give_warnings() {
    let (m, _) = icosphere(2).unwrap();
    let d = Discretization::new(&m, &QuadratureSpec::default()).unwrap();
    assert!(d.warnings().is_empty());
    for k in [3usize, 7] {
        let (m, _) = bipyramid(k);
        let d = Discretization::new(&m, &QuadratureSpec::default()).unwrap();
        assert!(d.warnings().contains(&Warning::SingularCurvature {
            vertex: 0,
            valence: k
        }));
    }
}
