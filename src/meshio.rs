//! Reading and writing triangle meshes: OFF, OBJ and ASCII PLY (layer 4, I/O).
//!
//! Every reader returns `(Mesh, positions #V × 3)` after full validation
//! ([`Mesh::new`], [`Mesh::check_positions`]); malformed files give
//! [`Error::Parse`] with the line number, unusable meshes [`Error::Mesh`].

use crate::error::{Error, Result};
use crate::surface::Mesh;
use std::path::Path;

/// Mesh file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Object File Format (`.off`).
    Off,
    /// Wavefront OBJ (`.obj`), triangles only.
    Obj,
    /// Stanford PLY (`.ply`), ASCII.
    Ply,
}

impl Format {
    /// The format of a path, by its extension.
    pub fn from_path(path: &Path) -> Result<Format> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("off") => Ok(Format::Off),
            Some("obj") => Ok(Format::Obj),
            Some("ply") => Ok(Format::Ply),
            _ => Err(Error::Parse {
                path: path.display().to_string(),
                line: 0,
                msg: "unknown mesh format: use a .off, .obj or .ply file".into(),
            }),
        }
    }
}

/// Reads and validates a mesh file, dispatching on its extension.
pub fn load_mesh(path: impl AsRef<Path>) -> Result<(Mesh, Vec<[f64; 3]>)> {
    let path = path.as_ref();
    let fmt = Format::from_path(path)?;
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_mesh(&text, fmt, &path.display().to_string())
}

/// Parses mesh text of a given format (`name` is used in error messages).
pub fn parse_mesh(text: &str, fmt: Format, name: &str) -> Result<(Mesh, Vec<[f64; 3]>)> {
    let (pos, faces) = match fmt {
        Format::Off => parse_off(text, name)?,
        Format::Obj => parse_obj(text, name)?,
        Format::Ply => parse_ply(text, name)?,
    };
    let mesh = Mesh::new(pos.len(), faces)?;
    mesh.check_positions(&pos)?;
    Ok((mesh, pos))
}

/// Writes a mesh, format by extension.
pub fn save_mesh(path: impl AsRef<Path>, mesh: &Mesh, positions: &[[f64; 3]]) -> Result<()> {
    let path = path.as_ref();
    let text = format_mesh(mesh, positions, Format::from_path(path)?);
    std::fs::write(path, text).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })
}

/// The text of a mesh file (coordinates with 17 significant digits: round trip exact).
pub fn format_mesh(mesh: &Mesh, positions: &[[f64; 3]], fmt: Format) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let (nv, nf) = (positions.len(), mesh.n_faces());
    match fmt {
        Format::Off => {
            let _ = writeln!(s, "OFF\n{nv} {nf} 0");
        }
        Format::Obj => {
            let _ = writeln!(s, "# flexovesicle control mesh");
        }
        Format::Ply => {
            let _ = write!(
                s,
                "ply\nformat ascii 1.0\nelement vertex {nv}\nproperty double x\nproperty double y\nproperty double z\nelement face {nf}\nproperty list uchar int vertex_indices\nend_header\n"
            );
        }
    }
    for p in positions {
        let pre = if fmt == Format::Obj { "v " } else { "" };
        let _ = writeln!(s, "{pre}{:e} {:e} {:e}", p[0], p[1], p[2]);
    }
    for f in mesh.faces() {
        match fmt {
            Format::Obj => {
                let _ = writeln!(s, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
            }
            _ => {
                let _ = writeln!(s, "3 {} {} {}", f[0], f[1], f[2]);
            }
        }
    }
    s
}

fn perr(name: &str, line: usize, msg: impl Into<String>) -> Error {
    Error::Parse {
        path: name.to_string(),
        line,
        msg: msg.into(),
    }
}

fn num<T: std::str::FromStr>(tok: &str, name: &str, line: usize, what: &str) -> Result<T> {
    tok.parse::<T>()
        .map_err(|_| perr(name, line, format!("expected {what}, found `{tok}`")))
}

type Raw = (Vec<[f64; 3]>, Vec<[usize; 3]>);

/// Lines without comments and blanks, with 1-based line numbers.
fn content_lines(text: &str) -> impl Iterator<Item = (usize, Vec<&str>)> {
    text.lines().enumerate().filter_map(|(i, l)| {
        let l = l.split('#').next().unwrap_or("");
        let toks: Vec<&str> = l.split_whitespace().collect();
        (!toks.is_empty()).then_some((i + 1, toks))
    })
}

fn parse_off(text: &str, name: &str) -> Result<Raw> {
    let mut it = content_lines(text);
    let (l0, mut toks) = it.next().ok_or_else(|| perr(name, 1, "empty file"))?;
    if toks[0] != "OFF" {
        return Err(perr(name, l0, "an OFF file starts with `OFF`"));
    }
    toks.remove(0);
    let (lc, counts) = if toks.is_empty() {
        it.next().ok_or_else(|| perr(name, l0, "missing counts"))?
    } else {
        (l0, toks)
    };
    if counts.len() < 2 {
        return Err(perr(name, lc, "expected `#vertices #faces #edges`"));
    }
    let nv: usize = num(counts[0], name, lc, "a vertex count")?;
    let nf: usize = num(counts[1], name, lc, "a face count")?;
    let mut pos = Vec::with_capacity(nv);
    for _ in 0..nv {
        let (l, t) = it
            .next()
            .ok_or_else(|| perr(name, lc, format!("file ends before {nv} vertices")))?;
        if t.len() < 3 {
            return Err(perr(name, l, "a vertex needs 3 coordinates"));
        }
        pos.push([
            num(t[0], name, l, "a number")?,
            num(t[1], name, l, "a number")?,
            num(t[2], name, l, "a number")?,
        ]);
    }
    let mut faces = Vec::with_capacity(nf);
    for _ in 0..nf {
        let (l, t) = it
            .next()
            .ok_or_else(|| perr(name, lc, format!("file ends before {nf} faces")))?;
        let k: usize = num(t[0], name, l, "a vertex count")?;
        if k != 3 || t.len() < 4 {
            return Err(perr(
                name,
                l,
                format!("face with {k} vertices: only triangles are supported"),
            ));
        }
        faces.push([
            num(t[1], name, l, "a vertex index")?,
            num(t[2], name, l, "a vertex index")?,
            num(t[3], name, l, "a vertex index")?,
        ]);
    }
    Ok((pos, faces))
}

fn parse_obj(text: &str, name: &str) -> Result<Raw> {
    let mut pos = Vec::new();
    let mut faces = Vec::new();
    for (l, t) in content_lines(text) {
        match t[0] {
            "v" => {
                if t.len() < 4 {
                    return Err(perr(name, l, "a vertex needs 3 coordinates"));
                }
                pos.push([
                    num(t[1], name, l, "a number")?,
                    num(t[2], name, l, "a number")?,
                    num(t[3], name, l, "a number")?,
                ]);
            }
            "f" => {
                if t.len() != 4 {
                    return Err(perr(
                        name,
                        l,
                        format!(
                            "face with {} vertices: only triangles are supported",
                            t.len() - 1
                        ),
                    ));
                }
                let mut f = [0usize; 3];
                for k in 0..3 {
                    let first = t[k + 1].split('/').next().unwrap_or("");
                    let i: i64 = num(first, name, l, "a vertex index")?;
                    let idx = if i > 0 {
                        i - 1
                    } else if i < 0 {
                        pos.len() as i64 + i
                    } else {
                        -1
                    };
                    if idx < 0 {
                        return Err(perr(name, l, format!("invalid vertex index {i}")));
                    }
                    f[k] = idx as usize;
                }
                faces.push(f);
            }
            _ => {}
        }
    }
    Ok((pos, faces))
}

fn parse_ply(text: &str, name: &str) -> Result<Raw> {
    let mut it = content_lines(text);
    match it.next() {
        Some((_, t)) if t[0] == "ply" => {}
        _ => return Err(perr(name, 1, "a PLY file starts with `ply`")),
    }
    // Elements: (name, count, property names).
    let mut elements: Vec<(String, usize, Vec<String>)> = Vec::new();
    let mut header_end = 0;
    for (l, t) in it.by_ref() {
        match t[0] {
            "format" if t.get(1) != Some(&"ascii") => {
                return Err(perr(name, l, "only ASCII PLY is supported"));
            }
            "element" if t.len() >= 3 => {
                elements.push((t[1].to_string(), num(t[2], name, l, "a count")?, Vec::new()));
            }
            "property" => {
                let e = elements
                    .last_mut()
                    .ok_or_else(|| perr(name, l, "property before any element"))?;
                e.2.push(t.last().unwrap_or(&"").to_string());
            }
            "end_header" => {
                header_end = l;
                break;
            }
            _ => {}
        }
    }
    if header_end == 0 {
        return Err(perr(name, 1, "missing end_header"));
    }
    let mut pos = Vec::new();
    let mut faces = Vec::new();
    for (ename, count, props) in &elements {
        for _ in 0..*count {
            let (l, t) = it.next().ok_or_else(|| {
                perr(
                    name,
                    header_end,
                    format!("file ends inside element {ename}"),
                )
            })?;
            if ename == "vertex" {
                let mut p = [0.0; 3];
                for (k, c) in ["x", "y", "z"].iter().enumerate() {
                    let j = props.iter().position(|q| q == c).ok_or_else(|| {
                        perr(name, header_end, format!("vertex has no property {c}"))
                    })?;
                    let tok = t
                        .get(j)
                        .ok_or_else(|| perr(name, l, "too few vertex values"))?;
                    p[k] = num(tok, name, l, "a number")?;
                }
                pos.push(p);
            } else if ename == "face" {
                let k: usize = num(t[0], name, l, "a vertex count")?;
                if k != 3 || t.len() < 4 {
                    return Err(perr(
                        name,
                        l,
                        format!("face with {k} vertices: only triangles are supported"),
                    ));
                }
                faces.push([
                    num(t[1], name, l, "a vertex index")?,
                    num(t[2], name, l, "a vertex index")?,
                    num(t[3], name, l, "a vertex index")?,
                ]);
            }
        }
    }
    Ok((pos, faces))
}
