//! Pictures of triangle meshes: orthographic projection, z-buffer, Lambert shading of the
//! colour-mapped per-vertex value, optional cut-away.
//!
//! Conventions: `positions` is a #V list of points (container radii), `triangles` a #F list
//! of vertex-index triples, wound anticlockwise seen from outside (outward normals), as in
//! the rest of the crate. `view_from` points from the origin **towards the viewer**; `up` is
//! the world direction drawn upwards (default +z, the field axis).
//!
//! Triangles are rasterised on a canvas [`SUPERSAMPLE`] times larger and averaged down,
//! which anti-aliases silhouettes.

use super::canvas::{Canvas, Color, DepthBuffer, HAlign, VAlign};
use super::colormap::{usable_range, ColorBar, ColorMap};
use super::font;

/// Linear supersampling factor of the triangle rasteriser.
pub const SUPERSAMPLE: u32 = 3;

/// A cut-away plane through the origin: the part of the mesh in the half-space
/// `x · normal > 0` is removed (triangles crossing the plane are cut exactly). Make it point towards
/// the viewer to open the near half and look inside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClipPlane {
    /// Normal of the plane (need not be unit length; zero disables the cut).
    pub normal: [f64; 3],
}

impl ClipPlane {
    /// A cut with the given normal.
    pub fn new(normal: [f64; 3]) -> ClipPlane {
        ClipPlane { normal }
    }

    /// The vertical plane (containing the z axis, the symmetry and field axis) that faces a
    /// viewer at `view_from`: it removes the near half of an axisymmetric shape. Falls back to
    /// the plane normal to `view_from` when looking straight along z.
    pub fn facing(view_from: [f64; 3]) -> ClipPlane {
        let h = [view_from[0], view_from[1], 0.0];
        if norm(h) > 1e-9 * norm(view_from).max(1e-300) {
            ClipPlane { normal: h }
        } else {
            ClipPlane { normal: view_from }
        }
    }
}

/// What to draw in [`render_mesh`] / [`render_mesh_panels`].
#[derive(Debug, Clone, PartialEq)]
pub struct MeshOptions<'a> {
    /// #V vertex positions.
    pub positions: &'a [[f64; 3]],
    /// #F triangles (indices into `positions`); triangles with an index out of range or a
    /// non-finite vertex are skipped.
    pub triangles: &'a [[usize; 3]],
    /// #V values to colour by (e.g. the energy density u); `None`: a uniform colour and no
    /// colour bar.
    pub values: Option<&'a [f64]>,
    /// Colour range; `None`: the range of the finite values.
    pub value_range: Option<(f64, f64)>,
    /// Colour-bar label (default "u").
    pub value_label: String,
    /// The colour map (default viridis).
    pub colormap: ColorMap,
    /// Direction from the origin towards the viewer (default a side view slightly from
    /// above, `[0, -1, 0.3]`).
    pub view_from: [f64; 3],
    /// World direction that appears upwards (default `[0, 0, 1]`; replaced by another axis
    /// if parallel to `view_from`).
    pub up: [f64; 3],
    /// Cut-away plane for [`render_mesh`] (ignored by [`render_mesh_panels`], which takes
    /// its own).
    pub clip: Option<ClipPlane>,
    /// Half-width of the view in world units, centred on the origin; `None`: fit the mesh.
    pub extent: Option<f64>,
    /// Draw the outline of the unit container (the unit circle in projection), dashed.
    pub container: bool,
    /// Side of one square view in pixels (default 500).
    pub size: u32,
    /// Title line.
    pub title: String,
    /// Smooth (Gouraud) shading with area-weighted vertex normals (default `true`);
    /// `false`: flat shading per triangle, which shows the facets.
    pub smooth: bool,
    /// The field direction f, drawn as an arrow in the top-left corner of each view (its
    /// projection; a circled dot or cross when it points at or away from the viewer);
    /// `None`: no arrow.
    pub field_dir: Option<[f64; 3]>,
}

impl<'a> MeshOptions<'a> {
    /// Options for a mesh with defaults for everything else.
    pub fn new(positions: &'a [[f64; 3]], triangles: &'a [[usize; 3]]) -> MeshOptions<'a> {
        MeshOptions {
            positions,
            triangles,
            values: None,
            value_range: None,
            value_label: "u".into(),
            colormap: ColorMap::Viridis,
            view_from: [0.0, -1.0, 0.3],
            up: [0.0, 0.0, 1.0],
            clip: None,
            extent: None,
            container: false,
            size: 500,
            title: String::new(),
            smooth: true,
            field_dir: None,
        }
    }
}

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
fn unit(a: V3) -> Option<V3> {
    let n = norm(a);
    (n > 1e-300 && n.is_finite()).then(|| [a[0] / n, a[1] / n, a[2] / n])
}
fn add_scaled(a: V3, b: V3, s: f64) -> V3 {
    [a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s]
}

/// Camera basis: right, up, towards the viewer.
struct Camera {
    r: V3,
    u: V3,
    f: V3,
}

impl Camera {
    fn new(view_from: V3, up: V3) -> Camera {
        let f = unit(view_from).unwrap_or([0.0, -1.0, 0.0]);
        let mut r = unit(cross(up, f));
        for alt in [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]] {
            if r.is_some() {
                break;
            }
            r = unit(cross(alt, f));
        }
        let r = r.unwrap_or([1.0, 0.0, 0.0]);
        let u = cross(f, r);
        Camera { r, u, f }
    }

    fn project(&self, p: V3) -> V3 {
        [dot(p, self.r), dot(p, self.u), dot(p, self.f)]
    }
}

/// The valid triangles (indices in range, finite vertices, non-zero area).
fn valid_triangles(opts: &MeshOptions) -> Vec<[usize; 3]> {
    let n = opts.positions.len();
    opts.triangles
        .iter()
        .copied()
        .filter(|t| {
            t.iter()
                .all(|&i| i < n && opts.positions[i].iter().all(|x| x.is_finite()))
                && norm(cross(
                    sub(opts.positions[t[1]], opts.positions[t[0]]),
                    sub(opts.positions[t[2]], opts.positions[t[0]]),
                )) > 0.0
        })
        .collect()
}

/// The colour range, or `None` without values.
fn value_range(opts: &MeshOptions) -> Option<(f64, f64)> {
    let vals = opts.values?;
    if let Some((a, b)) = opts.value_range {
        return Some(usable_range(a, b));
    }
    let (lo, hi) = vals
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    Some(if lo > hi {
        usable_range(0.0, 0.0)
    } else {
        usable_range(lo, hi)
    })
}

/// Screen centre and half-width (world units) of the view.
fn framing(opts: &MeshOptions, cam: &Camera, tris: &[[usize; 3]]) -> (f64, f64, f64) {
    if let Some(e) = opts.extent.filter(|e| *e > 0.0 && e.is_finite()) {
        return (0.0, 0.0, e);
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &i in tris.iter().flatten() {
        let p = cam.project(opts.positions[i]);
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    if opts.container {
        x0 = x0.min(-1.0);
        x1 = x1.max(1.0);
        y0 = y0.min(-1.0);
        y1 = y1.max(1.0);
    }
    if x0 > x1 {
        return (0.0, 0.0, 1.0);
    }
    let half = ((x1 - x0).max(y1 - y0) / 2.0 * 1.06).max(1e-9);
    ((x0 + x1) / 2.0, (y0 + y1) / 2.0, half)
}

/// A polygon corner carried through clipping: position, unit normal, value.
#[derive(Debug, Clone, Copy, Default)]
struct Corner {
    p: V3,
    n: V3,
    value: f64,
}

/// Clips a convex polygon to the half-space `p · n ≤ 0` (Sutherland–Hodgman), interpolating
/// normals and values linearly along cut edges.
fn clip_polygon(poly: &[Corner], n: V3) -> Vec<Corner> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let (da, db) = (dot(a.p, n), dot(b.p, n));
        if da <= 0.0 {
            out.push(a);
        }
        if (da <= 0.0) != (db <= 0.0) {
            let t = da / (da - db);
            let lerp = |x: V3, y: V3| add_scaled(x, sub(y, x), t);
            let nn = lerp(a.n, b.n);
            out.push(Corner {
                p: lerp(a.p, b.p),
                n: unit(nn).unwrap_or(a.n),
                value: a.value + (b.value - a.value) * t,
            });
        }
    }
    out
}

/// Renders one square view (`size × size`, white background) of the valid triangles.
fn render_view(
    opts: &MeshOptions,
    tris: &[[usize; 3]],
    clip: Option<ClipPlane>,
    range: Option<(f64, f64)>,
    size: u32,
) -> Canvas {
    let cam = Camera::new(opts.view_from, opts.up);
    let (cx, cy, half) = framing(opts, &cam, tris);
    let big = size * SUPERSAMPLE;
    let sb = f64::from(big);
    let to_px = |p: V3| -> V3 {
        let q = cam.project(p);
        [
            sb / 2.0 + (q[0] - cx) / half * sb / 2.0,
            sb / 2.0 - (q[1] - cy) / half * sb / 2.0,
            q[2],
        ]
    };
    let mut c = Canvas::new(big, big, Color::WHITE);
    let mut depth = DepthBuffer::new(big, big);
    // Area-weighted vertex normals.
    let pos = opts.positions;
    let mut vn = vec![[0.0; 3]; pos.len()];
    for t in tris {
        let n = cross(sub(pos[t[1]], pos[t[0]]), sub(pos[t[2]], pos[t[0]]));
        for &i in t {
            vn[i] = add_scaled(vn[i], n, 1.0);
        }
    }
    let light = unit(add_scaled(add_scaled(cam.f, cam.u, 0.6), cam.r, -0.4)).unwrap_or(cam.f);
    let base = Color::rgb(176, 190, 214);
    let has_values = opts.values.is_some_and(|v| v.len() == pos.len());
    let colour_of = |value: f64| -> Color {
        match (has_values, range) {
            (true, Some((lo, hi))) if value.is_finite() => opts.colormap.map_range(value, lo, hi),
            (true, _) => Color::GREY,
            _ => base,
        }
    };
    let cut = clip.and_then(|p| unit(p.normal));
    let ambient = 0.42;
    let mut rim: Vec<(V3, V3)> = Vec::new();
    for t in tris {
        let nf = cross(sub(pos[t[1]], pos[t[0]]), sub(pos[t[2]], pos[t[0]]));
        let front = dot(nf, cam.f) >= 0.0;
        let mut corners = [Corner::default(); 3];
        for k in 0..3 {
            let i = t[k];
            let mut n = if opts.smooth {
                unit(vn[i]).unwrap_or_else(|| unit(nf).unwrap_or(cam.f))
            } else {
                unit(nf).unwrap_or(cam.f)
            };
            if dot(n, nf) < 0.0 {
                n = [-n[0], -n[1], -n[2]];
            }
            let value = if has_values {
                opts.values.map_or(f64::NAN, |v| v[i])
            } else {
                0.0
            };
            corners[k] = Corner {
                p: pos[i],
                n,
                value,
            };
        }
        let poly = match cut {
            Some(plane) => {
                let d: Vec<f64> = corners.iter().map(|cn| dot(cn.p, plane)).collect();
                let crossing: Vec<V3> = (0..3)
                    .filter(|&k| (d[k] <= 0.0) != (d[(k + 1) % 3] <= 0.0))
                    .map(|k| {
                        let t = d[k] / (d[k] - d[(k + 1) % 3]);
                        let (a, b) = (corners[k].p, corners[(k + 1) % 3].p);
                        add_scaled(a, sub(b, a), t)
                    })
                    .collect();
                if crossing.len() == 2 {
                    rim.push((crossing[0], crossing[1]));
                }
                clip_polygon(&corners, plane)
            }
            None => corners.to_vec(),
        };
        if poly.len() < 3 {
            continue;
        }
        let shaded: Vec<([f64; 3], Color)> = poly
            .iter()
            .map(|cn| {
                let n = if front {
                    cn.n
                } else {
                    [-cn.n[0], -cn.n[1], -cn.n[2]]
                };
                let lambert = dot(n, light).max(0.0);
                let mut shade = ambient + (1.0 - ambient) * lambert;
                let mut col = colour_of(cn.value);
                if !front && cut.is_some() {
                    // The inside, seen through the cut: darker and slightly greyed.
                    shade *= 0.75;
                    col = col.mix(Color::rgb(128, 128, 128), 0.2);
                }
                (to_px(cn.p), col.scaled(shade))
            })
            .collect();
        for k in 1..shaded.len() - 1 {
            c.fill_triangle_z(
                &mut depth,
                [shaded[0].0, shaded[k].0, shaded[k + 1].0],
                [shaded[0].1, shaded[k].1, shaded[k + 1].1],
            );
        }
    }
    let mut out = c.downsample(SUPERSAMPLE);
    // The cut edge, drawn as a thin dark line on top.
    let f = f64::from(SUPERSAMPLE);
    let rim_w = (f64::from(size) / 500.0 * 1.5).max(1.0);
    for (a, b) in rim {
        let (pa, pb) = (to_px(a), to_px(b));
        out.line(
            pa[0] / f,
            pa[1] / f,
            pb[0] / f,
            pb[1] / f,
            rim_w,
            Color::rgb(25, 25, 25),
        );
    }
    if let Some(fd) = opts.field_dir.and_then(unit) {
        // the projection of f on the view plane, from a corner
        let s = f64::from(size);
        let q = [dot(fd, cam.r), dot(fd, cam.u)];
        let (x0, y0, len) = (0.1 * s, 0.12 * s, 0.07 * s);
        let colour = Color::rgb(200, 30, 30);
        let w = (s / 500.0 * 2.0).max(1.0);
        if q[0].hypot(q[1]) > 0.2 {
            out.arrow(
                x0 - 0.5 * len * q[0],
                y0 + 0.5 * len * q[1],
                x0 + 0.5 * len * q[0],
                y0 - 0.5 * len * q[1],
                w,
                0.35 * len,
                colour,
            );
        } else {
            // along the line of sight: ⊙ towards the viewer, ⊗ away
            let r = 0.25 * len;
            out.stroke_circle(x0, y0, r, w, colour);
            if dot(fd, cam.f) > 0.0 {
                out.fill_circle(x0, y0, 0.3 * r, colour);
            } else {
                let k = 0.7 * r;
                out.line(x0 - k, y0 - k, x0 + k, y0 + k, w, colour);
                out.line(x0 - k, y0 + k, x0 + k, y0 - k, w, colour);
            }
        }
        out.draw_text(
            x0 + 0.6 * len,
            y0 - 0.25 * len,
            "f",
            text_scale(size),
            colour,
        );
    }
    if opts.container {
        let s = f64::from(size);
        let center = (s / 2.0 - cx / half * s / 2.0, s / 2.0 + cy / half * s / 2.0);
        let r = s / 2.0 / half;
        let pts: Vec<(f64, f64)> = (0..=720)
            .map(|k| {
                let t = f64::from(k) / 720.0 * std::f64::consts::TAU;
                (center.0 + r * t.cos(), center.1 + r * t.sin())
            })
            .collect();
        let unit_px = s / 500.0;
        out.dashed_polyline(
            &pts,
            (1.5 * unit_px).max(1.0),
            Color::GREY,
            9.0 * unit_px,
            6.0 * unit_px,
        );
    }
    out
}

fn text_scale(size: u32) -> u32 {
    (size / 250).clamp(1, 4)
}

/// Checks the input; `Err(message)` when nothing can be drawn.
fn check(opts: &MeshOptions) -> Result<Vec<[usize; 3]>, &'static str> {
    if opts.positions.is_empty() || opts.triangles.is_empty() {
        return Err("empty mesh");
    }
    if let Some(v) = opts.values {
        if v.len() != opts.positions.len() {
            return Err("values do not match the vertices");
        }
    }
    let tris = valid_triangles(opts);
    if tris.is_empty() {
        return Err("no valid triangle");
    }
    Ok(tris)
}

/// Lays out titled panels with one colour bar on the right.
fn compose(opts: &MeshOptions, panels: &[(Canvas, &str)], range: Option<(f64, f64)>) -> Canvas {
    let size = opts.size.max(100);
    let s = text_scale(size);
    let side = f64::from(size);
    let line_h = f64::from(font::GLYPH_H * s) * 1.4;
    let title_h = (line_h * 1.6).round();
    let sub_h = if panels.iter().any(|p| !p.1.is_empty()) {
        line_h.round()
    } else {
        0.0
    };
    let bar = range.map(|(lo, hi)| ColorBar::new(opts.colormap, lo, hi, &opts.value_label));
    let bar_w = (0.04 * side).round().max(8.0);
    let bar_h = (0.7 * side).round();
    let extra = bar
        .as_ref()
        .map_or(0.0, |b| b.width_needed(bar_w, bar_h, s) + 0.08 * side);
    let w = (side * panels.len() as f64 + extra).ceil() as u32;
    let h = (title_h + sub_h + side + line_h * 0.5).ceil() as u32;
    let mut c = Canvas::new(w, h, Color::WHITE);
    let mut ts = s;
    while ts > 1 && f64::from(font::text_width(&opts.title, ts)) > f64::from(w) - 8.0 {
        ts -= 1;
    }
    c.text(
        f64::from(w) / 2.0,
        title_h / 2.0,
        &opts.title,
        ts,
        Color::BLACK,
        HAlign::Center,
        VAlign::Middle,
    );
    for (k, (panel, label)) in panels.iter().enumerate() {
        let x = side * k as f64;
        c.blit(panel, x as i64, (title_h + sub_h) as i64);
        c.text(
            x + side / 2.0,
            title_h + sub_h / 2.0,
            label,
            s,
            Color::DARK_GREY,
            HAlign::Center,
            VAlign::Middle,
        );
    }
    if let Some(bar) = bar {
        let bx = side * panels.len() as f64 + 0.04 * side;
        let by = title_h + sub_h + (side - bar_h) / 2.0;
        bar.draw(&mut c, bx, by, bar_w, bar_h, s);
    }
    c
}

/// Renders a triangle mesh (see [`MeshOptions`]) from `view_from`, with a colour bar when
/// `values` are given and the cut-away `clip` if set (back faces seen through the cut are
/// drawn darker, so the inside of an invagination reads as inside).
///
/// Empty input, a `values` list of the wrong length or no valid triangle give a picture
/// with a message instead of a panic.
pub fn render_mesh(opts: &MeshOptions) -> Canvas {
    let size = opts.size.max(100);
    let tris = match check(opts) {
        Ok(t) => t,
        Err(msg) => return Canvas::message(size, size, msg),
    };
    let range = value_range(opts);
    let view = render_view(opts, &tris, opts.clip, range, size);
    compose(opts, &[(view, "")], range)
}

/// A side view and a cut-away (by `cut`) of the same mesh side by side, at the same scale,
/// with one colour bar and the title. `opts.clip` is ignored. A good cut for an
/// axisymmetric shape is [`ClipPlane::facing`]`(opts.view_from)`, the vertical plane facing
/// the viewer.
pub fn render_mesh_panels(opts: &MeshOptions, cut: ClipPlane) -> Canvas {
    let size = opts.size.max(100);
    let tris = match check(opts) {
        Ok(t) => t,
        Err(msg) => return Canvas::message(2 * size, size, msg),
    };
    let range = value_range(opts);
    let left = render_view(opts, &tris, None, range, size);
    let right = render_view(opts, &tris, Some(cut), range, size);
    compose(opts, &[(left, "side view"), (right, "cut-away")], range)
}

/// One panel of [`render_mesh_views`]: the viewer's direction, the world direction drawn
/// upwards, an optional cut-away, the label.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// Direction from the origin towards the viewer.
    pub from: [f64; 3],
    /// World direction drawn upwards.
    pub up: [f64; 3],
    /// Cut-away plane.
    pub clip: Option<ClipPlane>,
    /// Panel label.
    pub label: String,
}

/// Several views of the same mesh side by side (each fitted to the mesh), with one colour
/// bar and the title; `opts.view_from`, `opts.up` and `opts.clip` are replaced by each
/// view's.
pub fn render_mesh_views(opts: &MeshOptions, views: &[View]) -> Canvas {
    let size = opts.size.max(100);
    let tris = match check(opts) {
        Ok(t) => t,
        Err(msg) => return Canvas::message(size * views.len().max(1) as u32, size, msg),
    };
    let range = value_range(opts);
    let canvases: Vec<Canvas> = views
        .iter()
        .map(|v| {
            let o = MeshOptions {
                view_from: v.from,
                up: v.up,
                ..opts.clone()
            };
            render_view(&o, &tris, v.clip, range, size)
        })
        .collect();
    let panels: Vec<(Canvas, &str)> = canvases
        .into_iter()
        .zip(views)
        .map(|(c, v)| (c, v.label.as_str()))
        .collect();
    compose(opts, &panels, range)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The regular icosahedron on the unit sphere, outward-wound (faces found as the
    /// triples of mutually adjacent vertices).
    pub(crate) fn icosahedron() -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
        let g = (1.0 + 5f64.sqrt()) / 2.0;
        let mut v = Vec::new();
        for &a in &[-1.0, 1.0] {
            for &b in &[-g, g] {
                v.push([0.0, a, b]);
                v.push([a, b, 0.0]);
                v.push([b, 0.0, a]);
            }
        }
        let r = norm(v[0]);
        let v: Vec<V3> = v.iter().map(|p| [p[0] / r, p[1] / r, p[2] / r]).collect();
        let edge = 2.0 / r;
        let adj = |i: usize, j: usize| (norm(sub(v[i], v[j])) - edge).abs() < 1e-9;
        let mut f = Vec::new();
        for i in 0..12 {
            for j in i + 1..12 {
                for k in j + 1..12 {
                    if adj(i, j) && adj(j, k) && adj(i, k) {
                        let n = cross(sub(v[j], v[i]), sub(v[k], v[i]));
                        f.push(if dot(n, v[i]) > 0.0 {
                            [i, j, k]
                        } else {
                            [i, k, j]
                        });
                    }
                }
            }
        }
        (v, f)
    }

    /// Loop-style 1→4 refinement projected to the unit sphere.
    pub(crate) fn icosphere(levels: usize) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
        let (mut v, mut f) = icosahedron();
        for _ in 0..levels {
            let mut mid = std::collections::HashMap::new();
            let mut nf = Vec::new();
            let mut m = |a: usize, b: usize, v: &mut Vec<V3>| -> usize {
                *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    let p = add_scaled(v[a], v[b], 1.0);
                    v.push(unit(p).unwrap());
                    v.len() - 1
                })
            };
            for t in &f {
                let ab = m(t[0], t[1], &mut v);
                let bc = m(t[1], t[2], &mut v);
                let ca = m(t[2], t[0], &mut v);
                nf.extend_from_slice(&[
                    [t[0], ab, ca],
                    [t[1], bc, ab],
                    [t[2], ca, bc],
                    [ab, bc, ca],
                ]);
            }
            f = nf;
        }
        (v, f)
    }

    #[test]
    fn icosahedron_is_closed_and_outward() {
        let (v, f) = icosahedron();
        assert_eq!((v.len(), f.len()), (12, 20));
        for t in &f {
            let n = cross(sub(v[t[1]], v[t[0]]), sub(v[t[2]], v[t[0]]));
            assert!(dot(n, v[t[0]]) > 0.0);
        }
    }

    #[test]
    fn mesh_is_drawn_in_the_middle_and_not_in_the_corner() {
        let (v, f) = icosphere(2);
        let vals: Vec<f64> = v.iter().map(|p| p[2]).collect();
        let mut o = MeshOptions::new(&v, &f);
        o.values = Some(&vals);
        o.size = 200;
        o.extent = Some(1.2);
        let c = render_mesh(&o);
        let s = text_scale(200);
        let title_h = (f64::from(font::GLYPH_H * s) * 1.4 * 1.6).round() as u32;
        let mid = c.pixel(100, title_h + 100).unwrap();
        assert_ne!(mid, Color::WHITE);
        assert_eq!(c.pixel(3, title_h + 3), Some(Color::WHITE));
        // Lit from the viewer's side: the centre is brighter than the rim.
        let rim = c.pixel(100 + 78, title_h + 100).unwrap();
        let lum = |p: Color| u32::from(p.r) + u32::from(p.g) + u32::from(p.b);
        assert!(lum(mid) > lum(rim), "{mid:?} {rim:?}");
    }

    #[test]
    fn views_sit_side_by_side_with_the_field_arrow() {
        let (v, f) = icosphere(2);
        let mut o = MeshOptions::new(&v, &f);
        o.size = 200;
        let views: Vec<View> = [[0.0, -1.0, 0.3], [0.0, 0.0, 1.0]]
            .iter()
            .map(|&from| View {
                from,
                up: [0.0, 0.0, 1.0],
                clip: None,
                label: "v".into(),
            })
            .collect();
        let red = |c: &Canvas, x0: u32, x1: u32| {
            (x0..x1.min(c.width()))
                .flat_map(|x| (0..c.height()).map(move |y| (x, y)))
                .filter(|&(x, y)| {
                    let p = c.pixel(x, y).unwrap();
                    p.r > 150 && p.g < 80 && p.b < 80
                })
                .count()
        };
        let plain = render_mesh_views(&o, &views);
        assert!(plain.width() >= 400, "{}", plain.width());
        assert_eq!(red(&plain, 0, u32::MAX), 0);
        o.field_dir = Some([0.0, 0.0, 1.0]);
        let with = render_mesh_views(&o, &views);
        assert_eq!(
            (with.width(), with.height()),
            (plain.width(), plain.height())
        );
        // an arrow in the side view, a circled dot in the top view (f towards the viewer)
        assert!(red(&with, 0, 200) > 10, "{}", red(&with, 0, 200));
        assert!(red(&with, 200, 400) > 5, "{}", red(&with, 200, 400));
    }

    #[test]
    fn cut_away_shows_darker_inside() {
        let (v, f) = icosphere(3);
        let mut o = MeshOptions::new(&v, &f);
        o.size = 200;
        o.extent = Some(1.2);
        o.view_from = [0.0, -1.0, 0.0];
        let whole = render_mesh(&o);
        o.clip = Some(ClipPlane {
            normal: [0.0, -1.0, 0.0],
        });
        let cut = render_mesh(&o);
        let s = text_scale(200);
        let title_h = (f64::from(font::GLYPH_H * s) * 1.4 * 1.6).round() as u32;
        let (a, b) = (
            whole.pixel(100, title_h + 100).unwrap(),
            cut.pixel(100, title_h + 100).unwrap(),
        );
        assert!(b.r < a.r && b.g < a.g && b.b < a.b, "{a:?} {b:?}");
        assert_ne!(b, Color::WHITE);
    }

    #[test]
    fn zbuffer_shows_the_near_side_colour() {
        // Colour by y; viewed from −y the near side (y < 0) has the low-value colour.
        let (v, f) = icosphere(2);
        let vals: Vec<f64> = v.iter().map(|p| p[1]).collect();
        let mut o = MeshOptions::new(&v, &f);
        o.values = Some(&vals);
        o.value_range = Some((-1.0, 1.0));
        o.view_from = [0.0, -1.0, 0.0];
        o.size = 200;
        o.extent = Some(1.2);
        let c = render_mesh(&o);
        let s = text_scale(200);
        let title_h = (f64::from(font::GLYPH_H * s) * 1.4 * 1.6).round() as u32;
        let p = c.pixel(100, title_h + 100).unwrap();
        // Low end of viridis is violet (blue > green); the high end is yellow.
        assert!(p.b > p.g, "{p:?}");
    }

    #[test]
    fn facing_cut_is_vertical() {
        assert_eq!(ClipPlane::facing([0.0, -1.0, 0.3]).normal, [0.0, -1.0, 0.0]);
        assert_eq!(ClipPlane::facing([0.0, 0.0, 2.0]).normal, [0.0, 0.0, 2.0]);
        let (v, f) = icosphere(2);
        let mut o = MeshOptions::new(&v, &f);
        o.size = 150;
        let c = render_mesh_panels(&o, ClipPlane::facing(o.view_from));
        assert!(c.width() >= 300 && c.height() >= 150);
    }

    #[test]
    fn bad_input_gives_a_message_picture() {
        let o = MeshOptions::new(&[], &[]);
        let c = render_mesh(&o);
        assert!(c.width() >= 100);
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [f64::NAN, 1.0, 0.0]];
        let f = [[0, 1, 2], [0, 1, 7]];
        let o = MeshOptions::new(&v, &f);
        let _ = render_mesh(&o);
        let vals = [1.0];
        let mut o = MeshOptions::new(&v, &f);
        o.values = Some(&vals);
        let _ = render_mesh_panels(&o, ClipPlane { normal: [0.0; 3] });
        // Degenerate view direction.
        let (v, f) = icosahedron();
        let mut o = MeshOptions::new(&v, &f);
        o.view_from = [0.0, 0.0, 0.0];
        o.up = [0.0, 0.0, 0.0];
        let _ = render_mesh(&o);
    }
}
