//! Mesh construction, validation (every bad mesh refused with an error naming the
//! element), file round trips and warnings.

use flexovesicle::meshio::{
    format_mesh, format_ply_binary, load_mesh, parse_mesh, parse_mesh_bytes, save_mesh, Format,
};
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

/// The error of a file that must be refused (any kind), as its one-line message.
fn file_err(bytes: &[u8], fmt: Format, name: &str) -> String {
    match parse_mesh_bytes(bytes, fmt, name) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("{name} accepted"),
    }
}

/// A header claiming 1e12 or 2^64 − 1 elements is refused naming the count, before any
/// allocation (these aborted with "memory allocation of 24000000000000 bytes failed" and
/// panicked with "capacity overflow"), in every format and encoding.
#[test]
fn header_counts_beyond_the_file_are_refused_naming_the_count() {
    let max = u64::MAX.to_string();
    for (nv, nf) in [
        ("1000000000000", "20"),
        (max.as_str(), max.as_str()),
        ("12", &max),
    ] {
        let off = format!("OFF\n{nv} {nf} 0\n0 0 0\n1 0 0\n");
        let e = file_err(off.as_bytes(), Format::Off, "h.off");
        assert!(
            e.contains("h.off:2") && e.contains(&format!("claims {nv} vertices")),
            "{e}"
        );
        for enc in ["ascii", "binary_little_endian", "binary_big_endian"] {
            let ply = format!(
                "ply\nformat {enc} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\nproperty float z\nelement face {nf}\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n"
            );
            let e = file_err(ply.as_bytes(), Format::Ply, "h.ply");
            assert!(
                e.contains(&format!("claims element vertex {nv}")) && e.contains("bytes"),
                "{enc}: {e}"
            );
        }
    }
    // a count that is not a number at all
    let e = file_err(b"OFF\n-5 1 0\n", Format::Off, "n.off");
    assert!(e.contains("expected a vertex count, found `-5`"), "{e}");
}

/// Appends `v` in the byte order of `big`.
fn put<const N: usize>(b: &mut Vec<u8>, le: [u8; N], big: bool) {
    let mut a = le;
    if big {
        a.reverse();
    }
    b.extend(a);
}

/// Binary PLY in both byte orders reads back exactly what was written: the crate's writer
/// (double coordinates, uchar/int faces), and a file with float coordinates, other vertex
/// properties of several types (skipped by size), an extra element, uint list counts and
/// uint indices.
#[test]
fn binary_ply_reads_back_in_both_byte_orders() {
    let (m, p) = icosphere(2).unwrap();
    for big in [false, true] {
        let bytes = format_ply_binary(&m, &p, big);
        let (m2, p2) = parse_mesh_bytes(&bytes, Format::Ply, "b.ply").unwrap();
        assert_eq!(m2.faces(), m.faces());
        assert_eq!(p2, p);
    }
    let (m, p) = icosphere(1).unwrap();
    for big in [false, true] {
        let order = if big { "big" } else { "little" };
        let mut b = format!(
            "ply\r\nformat binary_{order}_endian 1.0\ncomment made by hand\nelement vertex {}\nproperty uchar red\nproperty float x\nproperty double w\nproperty float y\nproperty list uchar short tags\nproperty float z\nproperty int16 s\nelement edge 2\nproperty int vertex1\nproperty uint vertex2\nelement face {}\nproperty uint flags\nproperty list uint uint vertex_indices\nproperty char c\nend_header\n",
            p.len(),
            m.n_faces()
        )
        .into_bytes();
        for (i, q) in p.iter().enumerate() {
            b.push(i as u8);
            put(&mut b, (q[0] as f32).to_le_bytes(), big);
            put(&mut b, (i as f64).to_le_bytes(), big);
            put(&mut b, (q[1] as f32).to_le_bytes(), big);
            b.push(2);
            put(&mut b, 7i16.to_le_bytes(), big);
            put(&mut b, (-3i16).to_le_bytes(), big);
            put(&mut b, (q[2] as f32).to_le_bytes(), big);
            put(&mut b, (-1i16).to_le_bytes(), big);
        }
        for e in 0..2i32 {
            put(&mut b, e.to_le_bytes(), big);
            put(&mut b, (e as u32 + 1).to_le_bytes(), big);
        }
        for f in m.faces() {
            put(&mut b, 0xdeadu32.to_le_bytes(), big);
            put(&mut b, 3u32.to_le_bytes(), big);
            for &i in f {
                put(&mut b, (i as u32).to_le_bytes(), big);
            }
            b.push(0x80);
        }
        let (m2, p2) = parse_mesh_bytes(&b, Format::Ply, "f.ply").unwrap();
        assert_eq!(m2.faces(), m.faces(), "{order}");
        let want: Vec<[f64; 3]> = p.iter().map(|q| q.map(|c| c as f32 as f64)).collect();
        assert_eq!(p2, want, "{order}");
        // truncated: refused naming where the data end
        let e = file_err(&b[..b.len() - 3], Format::Ply, "t.ply");
        assert!(e.contains("ends at byte") && e.contains("face"), "{e}");
    }
    // a quad in binary data is refused as such, naming the face
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    b.extend([0u8; 96]);
    b.push(4);
    b.extend([0u8; 16]);
    let e = file_err(&b, Format::Ply, "q.ply");
    assert!(e.contains("face 0 has 4 vertices"), "{e}");
}

/// A binary file that is not PLY gets a message saying so (it said "stream did not contain
/// valid UTF-8"); a binary PLY under another name is pointed to its format.
#[test]
fn binary_files_that_are_not_ply_are_refused_clearly() {
    let e = file_err(b"OFF\n3 1 0\n\xff\xfe\x00\n", Format::Off, "x.off");
    assert!(
        e.contains("x.off:3") && e.contains("not a text OFF file") && e.contains("0xff"),
        "{e}"
    );
    let (m, p) = icosphere(0).unwrap();
    let e = file_err(&format_ply_binary(&m, &p, false), Format::Obj, "x.obj");
    assert!(
        e.contains("not a text OFF file") || e.contains("name it .ply"),
        "{e}"
    );
    let e = file_err(b"\x00\x01binary", Format::Ply, "x.ply");
    assert!(e.contains("starts with `ply`"), "{e}");
}

/// A coordinate of 1e300 (or non-finite) is reported naming its vertex; it was reported as
/// "face 0 is degenerate" (the squared scale overflowed), face 0 not containing it.
#[test]
fn huge_and_non_finite_coordinates_name_the_vertex() {
    let (m, p) = icosphere(1).unwrap();
    let text = format_mesh(&m, &p, Format::Off);
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    // vertex 30 is on line 2 + 30 (0-based), in no face with index 0
    assert!(!m.faces()[0].contains(&30));
    for bad in ["1e300", "-1e7", "inf", "1e400", "NaN"] {
        lines[2 + 30] = format!("{bad} 0 0");
        let e = file_err(lines.join("\n").as_bytes(), Format::Off, "c.off");
        assert!(
            e.contains("vertex 30") && !e.contains("degenerate"),
            "{bad}: {e}"
        );
    }
    // a degenerate face message names a face that is degenerate
    let mut q = p.clone();
    let f = m.faces()[17];
    q[f[2]] = q[f[0]];
    let e = file_err(
        format_mesh(&m, &q, Format::Off).as_bytes(),
        Format::Off,
        "d.off",
    );
    let named: usize = e
        .split("face ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap();
    assert!(m.faces()[named].contains(&f[2]), "{e}");
    assert!(e.contains("degenerate"), "{e}");
}

/// Faces with too few indices, indices out of range and negative indices are refused with
/// the line or face named; open and non-manifold meshes from files too.
#[test]
fn bad_faces_in_files_are_refused_clearly() {
    let head = "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n";
    let e = file_err(
        format!("{head}3 0 2\n3 0 1 3\n3 0 3 2\n3 1 2 3\n").as_bytes(),
        Format::Off,
        "f.off",
    );
    assert!(
        e.contains("f.off:7") && e.contains("lists 2 indices"),
        "{e}"
    );
    let e = file_err(
        format!("{head}3 0 2 1\n3 0 1 9\n3 0 3 2\n3 1 2 3\n").as_bytes(),
        Format::Off,
        "f.off",
    );
    assert!(
        e.contains("face 1 refers to vertex 9") && e.contains("4 vertices"),
        "{e}"
    );
    let e = file_err(
        format!("{head}3 0 2 1\n3 0 1 3\n3 0 3 2\n").as_bytes(),
        Format::Off,
        "f.off",
    );
    assert!(e.contains("file ends before 4 faces"), "{e}");
    let e = file_err(
        format!("{head}3 0 2 1\n3 0 1 3\n3 0 3 2\n3 0 2 3\n").as_bytes(),
        Format::Off,
        "f.off",
    );
    assert!(
        e.contains("duplicates") || e.contains("not manifold") || e.contains("orientation"),
        "{e}"
    );
    let e = file_err(
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n",
        Format::Obj,
        "f.obj",
    );
    assert!(
        e.contains("f.obj:4") && e.contains("invalid vertex index -4"),
        "{e}"
    );
    let e = file_err(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", Format::Obj, "f.obj");
    assert!(e.contains("face with 2 vertices"), "{e}");
    let ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -2\n";
    let e = file_err(ply.as_bytes(), Format::Ply, "f.ply");
    assert!(
        e.contains("f.ply:13") && e.contains("negative vertex index -2"),
        "{e}"
    );
    let e = file_err(
        ply.replace("3 0 1 -2", "3 0 1 2").as_bytes(),
        Format::Ply,
        "f.ply",
    );
    assert!(e.contains("open"), "{e}");
    let e = file_err(
        ply.replace("3 0 1 -2", "3 0 1").as_bytes(),
        Format::Ply,
        "f.ply",
    );
    assert!(e.contains("too few values for face 0"), "{e}");
}
