//! Reading and writing triangle meshes: OFF, OBJ and PLY (ASCII, binary little- and
//! big-endian) (layer 4, I/O).
//!
//! Every reader returns `(Mesh, positions #V × 3)` after full validation
//! ([`Mesh::new`], [`Mesh::check_positions`]); malformed files give [`Error::Parse`] with
//! the line number (0 inside binary PLY data, whose messages give the byte offset),
//! unusable meshes [`Error::Mesh`]. The readers never panic and never reserve memory for
//! more elements than the bytes left in the file can hold: a header count is checked
//! against the smallest number of bytes its elements take before anything is allocated.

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
    /// Stanford PLY (`.ply`): ASCII, binary_little_endian or binary_big_endian.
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

/// Fewest bytes a valid OFF vertex line takes (`0 0 0` and a line break): the vertices
/// reserved are at most the bytes left over this.
const OFF_VERTEX_MIN_BYTES: usize = 6;
/// Fewest bytes a valid OFF face line takes (`3 0 1 2` and a line break).
const OFF_FACE_MIN_BYTES: usize = 8;
/// Fewest bytes any content line takes (one character and a line break): a header count
/// above the bytes left over this is refused before reading on.
const LINE_MIN_BYTES: usize = 2;

/// Reads and validates a mesh file, dispatching on its extension.
pub fn load_mesh(path: impl AsRef<Path>) -> Result<(Mesh, Vec<[f64; 3]>)> {
    let path = path.as_ref();
    let fmt = Format::from_path(path)?;
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_mesh_bytes(&bytes, fmt, &path.display().to_string())
}

/// Parses mesh text of a given format (`name` is used in error messages).
pub fn parse_mesh(text: &str, fmt: Format, name: &str) -> Result<(Mesh, Vec<[f64; 3]>)> {
    parse_mesh_bytes(text.as_bytes(), fmt, name)
}

/// Parses the bytes of a mesh file of a given format (`name` is used in error messages):
/// OFF and OBJ are text (UTF-8), PLY is an ASCII header followed by ASCII or binary data.
pub fn parse_mesh_bytes(bytes: &[u8], fmt: Format, name: &str) -> Result<(Mesh, Vec<[f64; 3]>)> {
    let (pos, faces) = match fmt {
        Format::Off => parse_off(as_text(bytes, name, "OFF")?, name)?,
        Format::Obj => parse_obj(as_text(bytes, name, "OBJ")?, name)?,
        Format::Ply => parse_ply(bytes, name)?,
    };
    let mesh = Mesh::new(pos.len(), faces)?;
    mesh.check_positions(&pos)?;
    Ok((mesh, pos))
}

/// Writes a mesh, format by extension (PLY as ASCII).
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

/// The bytes of a binary PLY file (`binary_big_endian` if `big_endian`, else
/// `binary_little_endian`): vertices as three doubles, faces as a `uchar` count and
/// `int` indices (round trip exact).
pub fn format_ply_binary(mesh: &Mesh, positions: &[[f64; 3]], big_endian: bool) -> Vec<u8> {
    let (nv, nf) = (positions.len(), mesh.n_faces());
    let order = if big_endian { "big" } else { "little" };
    let mut b = format!(
        "ply\nformat binary_{order}_endian 1.0\ncomment flexovesicle control mesh\nelement vertex {nv}\nproperty double x\nproperty double y\nproperty double z\nelement face {nf}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    .into_bytes();
    for p in positions {
        for c in p {
            b.extend(if big_endian {
                c.to_be_bytes()
            } else {
                c.to_le_bytes()
            });
        }
    }
    for f in mesh.faces() {
        b.push(3);
        for &i in f {
            let i = i as i32;
            b.extend(if big_endian {
                i.to_be_bytes()
            } else {
                i.to_le_bytes()
            });
        }
    }
    b
}

fn perr(name: &str, line: usize, msg: impl Into<String>) -> Error {
    Error::Parse {
        path: name.to_string(),
        line,
        msg: msg.into(),
    }
}

/// The text of an OFF or OBJ file; a file that is not UTF-8 is refused naming the first
/// byte that is not (and a binary PLY file under another name as such).
fn as_text<'a>(bytes: &'a [u8], name: &str, what: &str) -> Result<&'a str> {
    std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        let line = bytes[..at].iter().filter(|&&c| c == b'\n').count() + 1;
        let hint = if bytes.starts_with(b"ply") {
            " (this is a PLY file: name it .ply)"
        } else {
            ""
        };
        perr(
            name,
            line,
            format!(
                "not a text {what} file: byte {at} (0x{:02x}) is not UTF-8 text{hint}",
                bytes[at]
            ),
        )
    })
}

fn num<T: std::str::FromStr>(tok: &str, name: &str, line: usize, what: &str) -> Result<T> {
    tok.parse::<T>().map_err(|_| {
        perr(
            name,
            line,
            format!("expected {what}, found `{}`", shown(tok)),
        )
    })
}

/// A token for a message: at most 40 characters.
fn shown(tok: &str) -> String {
    if tok.chars().count() > 40 {
        let mut s: String = tok.chars().take(40).collect();
        s.push('…');
        s
    } else {
        tok.to_string()
    }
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

/// Bytes of `text` after line `line` (1-based).
fn bytes_after_line(text: &str, line: usize) -> usize {
    let mut seen = 0;
    for (i, c) in text.bytes().enumerate() {
        if c == b'\n' {
            seen += 1;
            if seen == line {
                return text.len() - i - 1;
            }
        }
    }
    0
}

/// Refuses header counts that need more bytes than `left`: `counts` are (count, fewest
/// bytes per element, the count as the message names it) triples.
fn check_counts(
    counts: &[(usize, usize, String)],
    left: usize,
    name: &str,
    line: usize,
) -> Result<()> {
    let need = counts.iter().try_fold(0usize, |acc, &(n, b, _)| {
        n.checked_mul(b).and_then(|x| acc.checked_add(x))
    });
    // The last line may lack its line break.
    if need.is_none_or(|need| need > left.saturating_add(1)) {
        let claims: Vec<&str> = counts.iter().map(|(_, _, w)| w.as_str()).collect();
        return Err(perr(
            name,
            line,
            format!(
                "the header claims {}, more than the {left} bytes after it can hold",
                claims.join(" and ")
            ),
        ));
    }
    Ok(())
}

/// A triangle's three indices from the tokens after the count, refusing other counts.
fn triangle(toks: &[&str], k: &str, name: &str, l: usize) -> Result<[usize; 3]> {
    let k: usize = num(k, name, l, "the number of vertices of a face")?;
    if k != 3 {
        return Err(perr(
            name,
            l,
            format!("face with {k} vertices: only triangles are supported"),
        ));
    }
    if toks.len() < 3 {
        return Err(perr(
            name,
            l,
            format!(
                "the face declares 3 vertices but lists {} indices",
                toks.len()
            ),
        ));
    }
    Ok([
        num(toks[0], name, l, "a vertex index")?,
        num(toks[1], name, l, "a vertex index")?,
        num(toks[2], name, l, "a vertex index")?,
    ])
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
    let left = bytes_after_line(text, lc);
    check_counts(
        &[
            (nv, LINE_MIN_BYTES, format!("{nv} vertices")),
            (nf, LINE_MIN_BYTES, format!("{nf} faces")),
        ],
        left,
        name,
        lc,
    )?;
    let mut pos = Vec::with_capacity(nv.min(left / OFF_VERTEX_MIN_BYTES));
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
    let mut faces = Vec::with_capacity(nf.min(left / OFF_FACE_MIN_BYTES));
    for _ in 0..nf {
        let (l, t) = it
            .next()
            .ok_or_else(|| perr(name, lc, format!("file ends before {nf} faces")))?;
        faces.push(triangle(&t[1..], t[0], name, l)?);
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
                    // 1-based; negative: relative to the vertices read so far
                    let idx = if i > 0 {
                        i - 1
                    } else if i < 0 {
                        pos.len() as i64 + i
                    } else {
                        -1
                    };
                    if idx < 0 {
                        return Err(perr(
                            name,
                            l,
                            format!(
                                "invalid vertex index {i} ({} vertices read so far; indices are 1-based)",
                                pos.len()
                            ),
                        ));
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

/// A PLY scalar type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

/// A PLY property: a scalar, or a list (count type, item type).
#[derive(Debug, Clone)]
enum Property {
    Scalar(String, Scalar),
    List(String, Scalar, Scalar),
}

impl Property {
    fn name(&self) -> &str {
        match self {
            Property::Scalar(n, _) | Property::List(n, _, _) => n,
        }
    }

    /// Fewest bytes the property takes in binary data (a list may be empty).
    fn min_binary(&self) -> usize {
        match self {
            Property::Scalar(_, t) | Property::List(_, t, _) => t.size(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
    line: usize,
}

/// A value read from PLY data: integers exactly, floats as f64.
#[derive(Debug, Clone, Copy)]
enum Value {
    Int(i64),
    Float(f64),
}

impl Value {
    fn as_f64(self) -> f64 {
        match self {
            Value::Int(i) => i as f64,
            Value::Float(x) => x,
        }
    }
}

/// The cursor over binary PLY data.
struct Binary<'a> {
    data: &'a [u8],
    at: usize,
    big: bool,
    name: &'a str,
    start: usize,
}

impl Binary<'_> {
    fn read(&mut self, t: Scalar, what: &dyn Fn() -> String) -> Result<Value> {
        let n = t.size();
        let Some(b) = self.data.get(self.at..self.at + n) else {
            return Err(perr(
                self.name,
                0,
                format!(
                    "the binary data ends at byte {} inside {}",
                    self.start + self.data.len(),
                    what()
                ),
            ));
        };
        self.at += n;
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(b);
        if self.big {
            a[..n].reverse();
        }
        // `a[..n]` now holds the little-endian bytes
        Ok(match t {
            Scalar::I8 => Value::Int(a[0] as i8 as i64),
            Scalar::U8 => Value::Int(a[0] as i64),
            Scalar::I16 => Value::Int(i16::from_le_bytes([a[0], a[1]]) as i64),
            Scalar::U16 => Value::Int(u16::from_le_bytes([a[0], a[1]]) as i64),
            Scalar::I32 => Value::Int(i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as i64),
            Scalar::U32 => Value::Int(u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as i64),
            Scalar::F32 => Value::Float(f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64),
            Scalar::F64 => Value::Float(f64::from_le_bytes(a)),
        })
    }
}

/// The header of a PLY file: encoding, elements, and the byte where the data begin.
fn ply_header(bytes: &[u8], name: &str) -> Result<(Encoding, Vec<Element>, usize, usize)> {
    if !bytes.starts_with(b"ply") {
        return Err(perr(name, 1, "a PLY file starts with `ply`"));
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut at = 0;
    let mut line = 0;
    while at < bytes.len() {
        let end = bytes[at..]
            .iter()
            .position(|&c| c == b'\n')
            .map_or(bytes.len(), |k| at + k);
        line += 1;
        let raw = &bytes[at..end];
        at = (end + 1).min(bytes.len());
        let Ok(text) = std::str::from_utf8(raw) else {
            return Err(perr(
                name,
                line,
                "the PLY header is not text (missing `end_header`?)",
            ));
        };
        let t: Vec<&str> = text.split_whitespace().collect();
        let Some(&key) = t.first() else { continue };
        match key {
            "ply" if line == 1 => {}
            "comment" | "obj_info" => {}
            "format" => {
                encoding = Some(match t.get(1).copied() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::Little,
                    Some("binary_big_endian") => Encoding::Big,
                    other => {
                        return Err(perr(
                            name,
                            line,
                            format!(
                                "unknown PLY format `{}`: ascii, binary_little_endian or binary_big_endian",
                                shown(other.unwrap_or(""))
                            ),
                        ))
                    }
                });
            }
            "element" => {
                if t.len() != 3 {
                    return Err(perr(name, line, "expected `element NAME COUNT`"));
                }
                elements.push(Element {
                    name: t[1].to_string(),
                    count: num(t[2], name, line, "an element count")?,
                    props: Vec::new(),
                    line,
                });
            }
            "property" => {
                let e = elements
                    .last_mut()
                    .ok_or_else(|| perr(name, line, "property before any element"))?;
                let ty = |s: &str| {
                    Scalar::parse(s).ok_or_else(|| {
                        perr(name, line, format!("unknown property type `{}`", shown(s)))
                    })
                };
                let p = match t.get(1).copied() {
                    Some("list") if t.len() == 5 => {
                        let count = ty(t[2])?;
                        if !count.is_integer() {
                            return Err(perr(name, line, "a list count must have an integer type"));
                        }
                        Property::List(t[4].to_string(), count, ty(t[3])?)
                    }
                    Some(s) if s != "list" && t.len() == 3 => {
                        Property::Scalar(t[2].to_string(), ty(s)?)
                    }
                    _ => {
                        return Err(perr(
                            name,
                            line,
                            "expected `property TYPE NAME` or `property list COUNT_TYPE ITEM_TYPE NAME`",
                        ))
                    }
                };
                e.props.push(p);
            }
            "end_header" => {
                let encoding =
                    encoding.ok_or_else(|| perr(name, line, "the header has no `format` line"))?;
                return Ok((encoding, elements, at, line));
            }
            other => {
                return Err(perr(
                    name,
                    line,
                    format!("unknown PLY header line `{}`", shown(other)),
                ))
            }
        }
    }
    Err(perr(name, line.max(1), "missing end_header"))
}

/// Where the vertex coordinates and the face indices sit among an element's properties.
struct Layout {
    xyz: Option<[usize; 3]>,
    indices: Option<usize>,
}

fn layout(e: &Element, name: &str) -> Result<Layout> {
    let find = |n: &str| e.props.iter().position(|p| p.name() == n);
    let mut l = Layout {
        xyz: None,
        indices: None,
    };
    if e.name == "vertex" {
        let mut xyz = [0; 3];
        for (k, c) in ["x", "y", "z"].iter().enumerate() {
            xyz[k] = find(c)
                .filter(|&j| matches!(e.props[j], Property::Scalar(..)))
                .ok_or_else(|| {
                    perr(
                        name,
                        e.line,
                        format!("the vertex element has no scalar property {c}"),
                    )
                })?;
        }
        l.xyz = Some(xyz);
    } else if e.name == "face" {
        let j = find("vertex_indices")
            .or_else(|| find("vertex_index"))
            .filter(|&j| matches!(e.props[j], Property::List(_, _, t) if t.is_integer()))
            .ok_or_else(|| {
                perr(
                    name,
                    e.line,
                    "the face element has no integer list property vertex_indices",
                )
            })?;
        l.indices = Some(j);
    }
    Ok(l)
}

/// A face's vertex indices from a list of values, refusing other lengths and negatives.
fn face_indices(vals: &[Value], fi: usize, name: &str, line: usize) -> Result<[usize; 3]> {
    if vals.len() != 3 {
        return Err(perr(
            name,
            line,
            format!(
                "face {fi} has {} vertices: only triangles are supported",
                vals.len()
            ),
        ));
    }
    let mut f = [0usize; 3];
    for (k, v) in vals.iter().enumerate() {
        let i = match *v {
            Value::Int(i) => i,
            Value::Float(x) => x as i64,
        };
        f[k] = usize::try_from(i).map_err(|_| {
            perr(
                name,
                line,
                format!("face {fi} has a negative vertex index {i}"),
            )
        })?;
    }
    Ok(f)
}

fn parse_ply(bytes: &[u8], name: &str) -> Result<Raw> {
    let (encoding, elements, start, header_end) = ply_header(bytes, name)?;
    let data = &bytes[start..];
    for kind in ["vertex", "face"] {
        if !elements.iter().any(|e| e.name == kind) {
            return Err(perr(
                name,
                header_end,
                format!("the header declares no `element {kind}`"),
            ));
        }
    }
    // Bound the counts by the bytes left: per element, the fewest bytes its properties
    // take (binary), or one token and a separator per property (ASCII).
    let counts: Vec<(usize, usize, String)> = elements
        .iter()
        .map(|e| {
            let min = match encoding {
                Encoding::Ascii => 2 * e.props.len(),
                _ => e.props.iter().map(Property::min_binary).sum(),
            };
            (e.count, min, format!("element {} {}", e.name, e.count))
        })
        .collect();
    check_counts(&counts, data.len(), name, header_end)?;
    let layouts = elements
        .iter()
        .map(|e| layout(e, name))
        .collect::<Result<Vec<_>>>()?;
    // At most the bytes left (checked above): what the elements can really hold.
    let total = |kind: &str| {
        elements
            .iter()
            .filter(|e| e.name == kind)
            .map(|e| e.count)
            .fold(0usize, usize::saturating_add)
    };
    let (nv, nf) = (total("vertex"), total("face"));
    let mut pos = Vec::with_capacity(nv);
    let mut faces = Vec::with_capacity(nf);
    match encoding {
        Encoding::Ascii => {
            let text = std::str::from_utf8(data).map_err(|e| {
                let line = header_end
                    + data[..e.valid_up_to()]
                        .iter()
                        .filter(|&&c| c == b'\n')
                        .count()
                    + 1;
                perr(name, line, "ASCII PLY data that is not text")
            })?;
            let mut it = content_lines(text);
            for (e, lay) in elements.iter().zip(&layouts) {
                if e.props.is_empty() {
                    continue;
                }
                for k in 0..e.count {
                    let (l, t) = it.next().ok_or_else(|| {
                        perr(
                            name,
                            header_end,
                            format!(
                                "the file ends inside element {} ({k} of {} read)",
                                e.name, e.count
                            ),
                        )
                    })?;
                    let l = l + header_end;
                    let mut toks = t.into_iter();
                    let mut scalars: Vec<f64> = Vec::new();
                    let mut list: Vec<Value> = Vec::new();
                    for (j, p) in e.props.iter().enumerate() {
                        let mut next = |what: &str| {
                            toks.next().ok_or_else(|| {
                                perr(
                                    name,
                                    l,
                                    format!("too few values for {} {k}: missing {what}", e.name),
                                )
                            })
                        };
                        let value = |tok: &str, t: Scalar| -> Result<Value> {
                            Ok(if t.is_integer() {
                                Value::Int(num(tok, name, l, "an integer")?)
                            } else {
                                Value::Float(num(tok, name, l, "a number")?)
                            })
                        };
                        match p {
                            Property::Scalar(pn, t) => {
                                let v = value(next(pn)?, *t)?;
                                scalars.push(v.as_f64());
                            }
                            Property::List(pn, _, t) => {
                                let n: usize = num(next(pn)?, name, l, "a list length")?;
                                let keep = lay.indices == Some(j);
                                for _ in 0..n {
                                    let v = value(next(pn)?, *t)?;
                                    if keep {
                                        list.push(v);
                                    }
                                }
                                scalars.push(0.0);
                            }
                        }
                    }
                    if let Some([x, y, z]) = lay.xyz {
                        pos.push([scalars[x], scalars[y], scalars[z]]);
                    }
                    if lay.indices.is_some() {
                        faces.push(face_indices(&list, faces.len(), name, l)?);
                    }
                }
            }
        }
        Encoding::Little | Encoding::Big => {
            let mut b = Binary {
                data,
                at: 0,
                big: encoding == Encoding::Big,
                name,
                start,
            };
            for (e, lay) in elements.iter().zip(&layouts) {
                if e.props.is_empty() {
                    continue;
                }
                for k in 0..e.count {
                    let mut scalars = [0.0f64; 3];
                    let mut list: Vec<Value> = Vec::new();
                    for (j, p) in e.props.iter().enumerate() {
                        let what = || format!("{} {k} (property {})", e.name, p.name());
                        match p {
                            Property::Scalar(_, t) => {
                                let v = b.read(*t, &what)?;
                                if let Some(xyz) = lay.xyz {
                                    if let Some(c) = xyz.iter().position(|&q| q == j) {
                                        scalars[c] = v.as_f64();
                                    }
                                }
                            }
                            Property::List(_, ct, t) => {
                                let n = match b.read(*ct, &what)? {
                                    Value::Int(n) if n >= 0 => n as usize,
                                    v => {
                                        return Err(perr(
                                            name,
                                            0,
                                            format!(
                                                "{}: negative list length {}",
                                                what(),
                                                v.as_f64()
                                            ),
                                        ))
                                    }
                                };
                                let keep = lay.indices == Some(j);
                                if keep && n != 3 {
                                    return Err(perr(
                                        name,
                                        0,
                                        format!(
                                            "face {} has {n} vertices: only triangles are supported",
                                            faces.len()
                                        ),
                                    ));
                                }
                                let bytes_needed = n.checked_mul(t.size());
                                if bytes_needed.is_none_or(|m| m > data.len() - b.at) {
                                    return Err(perr(
                                        name,
                                        0,
                                        format!(
                                            "the binary data ends at byte {} inside {} (a list of {n} items)",
                                            start + data.len(),
                                            what()
                                        ),
                                    ));
                                }
                                for _ in 0..n {
                                    let v = b.read(*t, &what)?;
                                    if keep {
                                        list.push(v);
                                    }
                                }
                            }
                        }
                    }
                    if lay.xyz.is_some() {
                        pos.push(scalars);
                    }
                    if lay.indices.is_some() {
                        faces.push(face_indices(&list, faces.len(), name, 0)?);
                    }
                }
            }
        }
    }
    Ok((pos, faces))
}
