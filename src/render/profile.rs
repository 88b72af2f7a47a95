//! Pictures of axisymmetric shapes: the meridian profile in the (ρ, z) plane, mirrored
//! about the symmetry axis (ρ → −ρ), inside the unit container, coloured by the energy
//! density u (like the paper's Fig. 1b).

use super::canvas::{Canvas, Color, HAlign, VAlign};
use super::colormap::{usable_range, ColorBar, ColorMap};
use super::font;
use super::palette;
use super::ticks::format_value;

/// One point of a meridian profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfilePoint {
    /// Distance from the symmetry axis ρ ≥ 0 (container radii).
    pub rho: f64,
    /// Height z along the symmetry (field) axis (container radii).
    pub z: f64,
    /// Energy density u = 2H² + (e/2)((f·n)² − 1) at the point (κ/R²).
    pub u: f64,
    /// Whether the point touches the container wall.
    pub contact: bool,
}

/// Method (i)'s profile samples as picture points (ρ, z, energy density, on the wall).
pub fn profile_points(s: &crate::axisym::AxisymSolution) -> Vec<ProfilePoint> {
    s.eval
        .samples
        .iter()
        .map(|q| ProfilePoint {
            rho: q.rho,
            z: q.z,
            u: q.u,
            contact: q.contact,
        })
        .collect()
}

/// The edges of method (i)'s contact zones, `(sin t, −cos t)` at every contact edge polar
/// angle t strictly between the poles (a pole is not an edge).
pub fn detachment_points(s: &crate::axisym::AxisymSolution) -> Vec<(f64, f64)> {
    let mut d = Vec::new();
    for c in &s.eval.contacts {
        for t in [c[0], c[1]] {
            if t > 1e-9 && t < std::f64::consts::PI - 1e-9 {
                d.push((t.sin(), -t.cos()));
            }
        }
    }
    d
}

/// What to draw in [`render_profile`].
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileOptions {
    /// The meridian, ordered along the arc (typically south pole → north pole).
    pub samples: Vec<ProfilePoint>,
    /// Detachment points (ρ, z), drawn as dots on both sides of the axis.
    pub detachments: Vec<(f64, f64)>,
    /// Colour range (u_min, u_max); `None`: the range of the finite `u` in `samples`.
    pub u_range: Option<(f64, f64)>,
    /// The title line, e.g. "a=1.20 v=0.80 e=10.0 E=45.123".
    pub title: String,
    /// Side of the square drawing area in pixels (the picture is about 1.3·size wide and
    /// 1.2·size high, for the colour bar, title and legend). Default 600.
    pub size: u32,
    /// Draw the unit container and frame the view on it (`true`, default), or fit the view
    /// to the shape (free vesicles).
    pub container: bool,
    /// Draw the field direction arrow "f" along +z (default `true`).
    pub field_arrow: bool,
    /// The colour map for u (default viridis).
    pub colormap: ColorMap,
}

impl Default for ProfileOptions {
    fn default() -> Self {
        ProfileOptions {
            samples: Vec::new(),
            detachments: Vec::new(),
            u_range: None,
            title: String::new(),
            size: 600,
            container: true,
            field_arrow: true,
            colormap: ColorMap::Viridis,
        }
    }
}

/// One profile of an overlay picture.
#[derive(Debug, Clone, PartialEq)]
pub struct OverlayProfile {
    /// Legend entry, e.g. "e = -10".
    pub label: String,
    /// The meridian (u is ignored; contact points are drawn thicker).
    pub samples: Vec<ProfilePoint>,
    /// Detachment points (ρ, z).
    pub detachments: Vec<(f64, f64)>,
}

/// What to draw in [`render_profiles_overlay`].
#[derive(Debug, Clone, PartialEq)]
pub struct OverlayOptions {
    /// The title line.
    pub title: String,
    /// Side of the square drawing area in pixels (default 600).
    pub size: u32,
    /// Draw the unit container (default `true`); otherwise fit the view to the shapes.
    pub container: bool,
    /// Draw the field arrow (default `true`).
    pub field_arrow: bool,
}

impl Default for OverlayOptions {
    fn default() -> Self {
        OverlayOptions {
            title: String::new(),
            size: 600,
            container: true,
            field_arrow: true,
        }
    }
}

/// Maps world (ρ, z) to pixels with equal aspect in a square area.
#[derive(Debug, Clone, Copy)]
struct View {
    x0: f64,
    y0: f64,
    side: f64,
    cx: f64,
    cz: f64,
    half: f64,
}

impl View {
    fn px(&self, x: f64, z: f64) -> (f64, f64) {
        let s = self.side / (2.0 * self.half);
        (
            self.x0 + self.side / 2.0 + (x - self.cx) * s,
            self.y0 + self.side / 2.0 - (z - self.cz) * s,
        )
    }

    fn scale(&self) -> f64 {
        self.side / (2.0 * self.half)
    }
}

fn finite_point(p: &ProfilePoint) -> bool {
    p.rho.is_finite() && p.z.is_finite()
}

/// The view box: the container with a margin, or the shapes' bounding box (mirrored).
fn fit_view<'a>(
    shapes: impl Iterator<Item = &'a ProfilePoint>,
    container: bool,
    x0: f64,
    y0: f64,
    side: f64,
) -> View {
    if container {
        return View {
            x0,
            y0,
            side,
            cx: 0.0,
            cz: 0.0,
            half: 1.08,
        };
    }
    let (mut rmax, mut zmin, mut zmax) = (0.0f64, f64::MAX, f64::MIN);
    for p in shapes.filter(|p| finite_point(p)) {
        rmax = rmax.max(p.rho.abs());
        zmin = zmin.min(p.z);
        zmax = zmax.max(p.z);
    }
    if zmin > zmax {
        (zmin, zmax) = (-1.0, 1.0);
    }
    let half = (rmax.max((zmax - zmin) / 2.0) * 1.15).max(1e-9);
    View {
        x0,
        y0,
        side,
        cx: 0.0,
        cz: (zmin + zmax) / 2.0,
        half,
    }
}

fn text_scale(size: u32) -> u32 {
    ((size + 100) / 250).clamp(1, 4)
}

/// Common frame: white canvas, title, container, axis, arrow. Returns the canvas, the view
/// and the text scale.
fn frame<'a>(
    title: &str,
    size: u32,
    container: bool,
    field_arrow: bool,
    extra_width: f64,
    footer_rows: u32,
    shapes: impl Iterator<Item = &'a ProfilePoint>,
) -> (Canvas, View, u32) {
    let size = size.max(100);
    let s = text_scale(size);
    let line_h = f64::from(font::GLYPH_H * s) * 1.4;
    let title_h = (line_h * 1.6).round();
    let footer_h = (line_h * f64::from(footer_rows)
        + if footer_rows > 0 { line_h * 0.4 } else { 0.0 })
    .round();
    let side = f64::from(size);
    let w = (side + extra_width).ceil() as u32;
    let h = (title_h + side + footer_h).ceil() as u32;
    let mut c = Canvas::new(w, h, Color::WHITE);
    let mut ts = s;
    while ts > 1 && f64::from(font::text_width(title, ts)) > f64::from(w) - 8.0 {
        ts -= 1;
    }
    c.text(
        f64::from(w) / 2.0,
        title_h / 2.0,
        title,
        ts,
        Color::BLACK,
        HAlign::Center,
        VAlign::Middle,
    );
    let view = fit_view(shapes, container, 0.0, title_h, side);
    let unit = side / 600.0;
    // Symmetry axis: thin dash-dot.
    let (ax, top) = view.px(0.0, view.cz + view.half);
    let (_, bottom) = view.px(0.0, view.cz - view.half);
    c.dashed_line(
        ax,
        top + 4.0 * unit,
        ax,
        bottom - 4.0 * unit,
        (1.0 * unit).max(1.0),
        Color::rgb(190, 190, 190),
        9.0 * unit,
        5.0 * unit,
    );
    if container {
        let pts: Vec<(f64, f64)> = (0..=720)
            .map(|k| {
                let t = k as f64 / 720.0 * std::f64::consts::TAU;
                view.px(t.cos(), t.sin())
            })
            .collect();
        c.dashed_polyline(
            &pts,
            (2.0 * unit).max(1.0),
            Color::GREY,
            10.0 * unit,
            7.0 * unit,
        );
    }
    if field_arrow {
        let x = view.x0 + 0.045 * side;
        let (y_tail, y_head) = (view.y0 + 0.24 * side, view.y0 + 0.05 * side);
        c.arrow(
            x,
            y_tail,
            x,
            y_head,
            (3.0 * unit).max(1.5),
            16.0 * unit,
            Color::BLACK,
        );
        c.text(
            x + 8.0 * unit + f64::from(2 * s),
            (y_tail + y_head) / 2.0,
            "f",
            s + 1,
            Color::BLACK,
            HAlign::Left,
            VAlign::Middle,
        );
    }
    (c, view, s)
}

fn mirrored(view: &View, pts: &[ProfilePoint], sign: f64) -> Vec<(f64, f64)> {
    pts.iter().map(|p| view.px(sign * p.rho, p.z)).collect()
}

/// Renders one axisymmetric profile (see [`ProfileOptions`]).
///
/// The shape is drawn as a thick line coloured by u on both sides of the axis; where
/// consecutive samples both touch the wall, a dark band is drawn on the wall side; the
/// detachment points are black dots; a colour bar shows u between u_min and u_max. Non-finite
/// samples are skipped; with no usable sample the picture says "no profile data".
pub fn render_profile(opts: &ProfileOptions) -> Canvas {
    let size = opts.size.max(100);
    let pts: Vec<ProfilePoint> = opts.samples.iter().copied().filter(finite_point).collect();
    if pts.is_empty() {
        let side = size.max(200);
        let mut c = Canvas::message(side, side, "no profile data");
        c.text(
            f64::from(side) / 2.0,
            20.0,
            &opts.title,
            1,
            Color::BLACK,
            HAlign::Center,
            VAlign::Top,
        );
        return c;
    }
    let (u_lo, u_hi) = match opts.u_range {
        Some((a, b)) => usable_range(a, b),
        None => {
            let us = pts.iter().map(|p| p.u).filter(|u| u.is_finite());
            let (lo, hi) = us.fold((f64::MAX, f64::MIN), |(l, h), u| (l.min(u), h.max(u)));
            if lo > hi {
                usable_range(0.0, 0.0)
            } else {
                usable_range(lo, hi)
            }
        }
    };
    let s = text_scale(size);
    let side = f64::from(size);
    let bar = ColorBar::new(opts.colormap, u_lo, u_hi, "u");
    let bar_w = (0.035 * side).round().max(8.0);
    let bar_h = (0.7 * side).round();
    let extra = bar.width_needed(bar_w, bar_h, s) + 0.08 * side;
    let has_contact = pts.windows(2).any(|w| w[0].contact && w[1].contact);
    let has_det = !opts.detachments.is_empty();
    let footer = u32::from(has_contact || has_det);
    let (mut c, view, s) = frame(
        &opts.title,
        size,
        opts.container,
        opts.field_arrow,
        extra,
        footer,
        pts.iter(),
    );
    let unit = side / 600.0;
    let lw = (5.5 * unit).max(2.0);
    let band = (3.0 * unit).max(1.5);
    let dark = Color::rgb(30, 30, 30);
    // Contact bands first, offset outward (towards the wall) so the coloured line stays on top.
    for sign in [1.0, -1.0] {
        for w in pts.windows(2) {
            if !(w[0].contact && w[1].contact) {
                continue;
            }
            let off = |p: &ProfilePoint| {
                let (x, z) = (sign * p.rho, p.z);
                let r = (x * x + z * z).sqrt().max(1e-12);
                let d = (lw / 2.0 + band / 2.0 - 0.5) / view.scale();
                view.px(x + x / r * d, z + z / r * d)
            };
            let (a, b) = (off(&w[0]), off(&w[1]));
            c.line(a.0, a.1, b.0, b.1, band, dark);
        }
    }
    for sign in [1.0, -1.0] {
        let px = mirrored(&view, &pts, sign);
        for (k, w) in px.windows(2).enumerate() {
            let u = 0.5 * (pts[k].u + pts[k + 1].u);
            let col = if u.is_finite() {
                opts.colormap.map_range(u, u_lo, u_hi)
            } else {
                Color::GREY
            };
            c.line(w[0].0, w[0].1, w[1].0, w[1].1, lw, col);
        }
        if px.len() == 1 {
            c.fill_circle(px[0].0, px[0].1, lw, Color::GREY);
        }
    }
    let dot = (5.0 * unit).max(2.5);
    for &(r, z) in &opts.detachments {
        if !(r.is_finite() && z.is_finite()) {
            continue;
        }
        for sign in [1.0, -1.0] {
            let (x, y) = view.px(sign * r, z);
            c.fill_circle(x, y, dot + 1.5 * unit.max(1.0), Color::WHITE);
            c.fill_circle(x, y, dot, Color::rgb(200, 20, 20));
        }
    }
    let bx = side + 0.04 * side;
    let by = view.y0 + (side - bar_h) / 2.0;
    bar.draw(&mut c, bx, by, bar_w, bar_h, s);
    if footer > 0 {
        let y = view.y0 + side + f64::from(font::GLYPH_H * s) * 0.9;
        let mut x = 0.05 * side;
        if has_contact {
            c.line(
                x,
                y,
                x + 28.0 * unit,
                y,
                lw,
                Color::from_rgb(opts.colormap.map(0.6)),
            );
            x += 6.0 * unit;
            c.line(
                x,
                y - lw / 2.0 - band / 2.0 + 0.5,
                x + 28.0 * unit,
                y - lw / 2.0 - band / 2.0 + 0.5,
                band,
                dark,
            );
            x += 36.0 * unit;
            x += c.text(
                x,
                y,
                "contact with the wall",
                s,
                Color::DARK_GREY,
                HAlign::Left,
                VAlign::Middle,
            );
            x += 30.0 * unit;
        }
        if has_det {
            c.fill_circle(x + dot, y, dot, Color::rgb(200, 20, 20));
            x += 2.0 * dot + 8.0 * unit;
            c.text(
                x,
                y,
                "detachment",
                s,
                Color::DARK_GREY,
                HAlign::Left,
                VAlign::Middle,
            );
        }
    }
    c
}

/// Renders several profiles in one picture, each in its own colour with a legend below
/// (for comparing e.g. e = 0, ±1, ±10). Contact stretches are drawn thicker; detachment
/// points are dots in the profile's colour. Profiles without usable samples are listed in
/// the legend but not drawn.
pub fn render_profiles_overlay(profiles: &[OverlayProfile], opts: &OverlayOptions) -> Canvas {
    let size = opts.size.max(100);
    if profiles.is_empty() {
        return Canvas::message(size, size, "no profiles to compare");
    }
    let s = text_scale(size);
    let side = f64::from(size);
    let unit = side / 600.0;
    // Legend layout: entries in rows that fit the width.
    let entry_w =
        |p: &OverlayProfile| 46.0 * unit + f64::from(font::text_width(&p.label, s)) + 24.0 * unit;
    let avail = side - 0.1 * side;
    let mut rows = 1u32;
    let mut x = 0.0;
    for p in profiles {
        let w = entry_w(p);
        if x > 0.0 && x + w > avail {
            rows += 1;
            x = 0.0;
        }
        x += w;
    }
    let clean: Vec<Vec<ProfilePoint>> = profiles
        .iter()
        .map(|p| p.samples.iter().copied().filter(finite_point).collect())
        .collect();
    let (mut c, view, s) = frame(
        &opts.title,
        size,
        opts.container,
        opts.field_arrow,
        0.0,
        rows,
        clean.iter().flatten(),
    );
    let lw = (3.5 * unit).max(1.5);
    for (i, pts) in clean.iter().enumerate() {
        let col = palette(i);
        for sign in [1.0, -1.0] {
            let px = mirrored(&view, pts, sign);
            c.polyline(&px, lw, col);
            for (k, w) in px.windows(2).enumerate() {
                if pts[k].contact && pts[k + 1].contact {
                    c.line(w[0].0, w[0].1, w[1].0, w[1].1, lw * 2.2, col);
                }
            }
        }
    }
    let dot = (5.0 * unit).max(2.5);
    for (i, p) in profiles.iter().enumerate() {
        for &(r, z) in &p.detachments {
            if !(r.is_finite() && z.is_finite()) {
                continue;
            }
            for sign in [1.0, -1.0] {
                let (x, y) = view.px(sign * r, z);
                c.fill_circle(x, y, dot + 1.5 * unit.max(1.0), Color::BLACK);
                c.fill_circle(x, y, dot, palette(i));
            }
        }
    }
    let line_h = f64::from(font::GLYPH_H * s) * 1.4;
    let mut x = 0.05 * side;
    let mut y = view.y0 + side + line_h * 0.7;
    for (i, p) in profiles.iter().enumerate() {
        let w = entry_w(p);
        if x > 0.05 * side && x + w > 0.05 * side + avail {
            x = 0.05 * side;
            y += line_h;
        }
        c.line(x, y, x + 30.0 * unit, y, lw, palette(i));
        c.text(
            x + 42.0 * unit,
            y,
            &p.label,
            s,
            Color::DARK_GREY,
            HAlign::Left,
            VAlign::Middle,
        );
        x += w;
    }
    c
}

/// A title line in the house format, e.g. `a=1.20 v=0.80 e=10.0 E=45.123`.
pub fn title_line(area: f64, volume: f64, field: f64, energy: f64) -> String {
    format!(
        "a={area:.2} v={volume:.2} e={field:.1} E={}",
        format_value_3(energy)
    )
}

fn format_value_3(v: f64) -> String {
    if v.is_finite() && v.abs() < 1e5 && v.abs() >= 1e-3 {
        format!("{v:.3}")
    } else {
        format_value(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sphere of radius r centred at height z0, sampled from the south to the north pole,
    /// u = 2/r² (bending only), touching the wall where it reaches radius 1.
    pub(crate) fn sphere_profile(r: f64, z0: f64, n: usize) -> Vec<ProfilePoint> {
        (0..=n)
            .map(|k| {
                let t = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / n as f64;
                let (rho, z) = (r * t.cos(), z0 + r * t.sin());
                ProfilePoint {
                    rho,
                    z,
                    u: 2.0 / (r * r) + 0.3 * t.sin(),
                    contact: (rho * rho + z * z).sqrt() > 0.999,
                }
            })
            .collect()
    }

    fn is_white(c: &Canvas, x: u32, y: u32) -> bool {
        c.pixel(x, y) == Some(Color::WHITE)
    }

    #[test]
    fn profile_is_drawn_where_the_shape_is() {
        let opts = ProfileOptions {
            samples: sphere_profile(0.6, 0.0, 200),
            title: title_line(0.36, 0.216, 0.0, 25.13),
            size: 300,
            ..Default::default()
        };
        let c = render_profile(&opts);
        assert!(c.width() > 300 && c.height() > 300);
        // Recompute the view: the drawing area starts below the title band.
        let s = text_scale(300);
        let title_h = (f64::from(font::GLYPH_H * s) * 1.4 * 1.6).round();
        let view = fit_view(std::iter::empty(), true, 0.0, title_h, 300.0);
        // On the shape at the equator (both sides): coloured, not white.
        for sign in [1.0, -1.0] {
            let (x, y) = view.px(sign * 0.6, 0.0);
            assert!(!is_white(&c, x as u32, y as u32), "side {sign}");
        }
        // Centre of the shape and between shape and wall: white.
        let (x, y) = view.px(0.3, 0.3);
        assert!(is_white(&c, x as u32, y as u32));
        let (x, y) = view.px(0.8, 0.0);
        assert!(is_white(&c, x as u32, y as u32));
        // The container passes through (1, 0) or close by (dashed: check a small window).
        let (x, y) = view.px(0.0, -1.0);
        let any_grey = (-3..=3).any(|dx: i32| {
            (-2..=2).any(|dy: i32| {
                c.pixel((x as i32 + dx) as u32, (y as i32 + dy) as u32)
                    .is_some_and(|p| p.r < 200 && p.r == p.g)
            })
        });
        assert!(any_grey);
    }

    #[test]
    fn contact_and_detachments_are_marked() {
        let mut samples = sphere_profile(1.0, 0.0, 200);
        for p in &mut samples {
            p.contact = p.z < 0.0;
        }
        let opts = ProfileOptions {
            samples,
            detachments: vec![(1.0, 0.0)],
            size: 300,
            ..Default::default()
        };
        let c = render_profile(&opts);
        let s = text_scale(300);
        let title_h = (f64::from(font::GLYPH_H * s) * 1.4 * 1.6).round();
        let view = fit_view(std::iter::empty(), true, 0.0, title_h, 300.0);
        // The detachment dot is red.
        let (x, y) = view.px(-1.0, 0.0);
        let p = c.pixel(x as u32, y as u32).unwrap();
        assert!(p.r > 150 && p.g < 80, "{p:?}");
        // The wall band just outside the south pole is dark.
        let (x, y) = view.px(0.0, -1.0);
        let dark = (0..6).any(|dy| {
            c.pixel(x as u32 + 3, y as u32 + dy)
                .is_some_and(|p| p.r < 60 && p.g < 60)
        });
        assert!(dark);
    }

    #[test]
    fn empty_and_bad_data_do_not_panic() {
        let c = render_profile(&ProfileOptions::default());
        assert!(c.width() > 0);
        let nan = ProfilePoint {
            rho: f64::NAN,
            z: 0.0,
            u: 0.0,
            contact: false,
        };
        let one = ProfilePoint {
            rho: 0.5,
            z: 0.1,
            u: f64::NAN,
            contact: false,
        };
        let opts = ProfileOptions {
            samples: vec![nan, one],
            container: false,
            u_range: Some((2.0, 2.0)),
            ..Default::default()
        };
        let _ = render_profile(&opts);
        let _ = render_profiles_overlay(&[], &OverlayOptions::default());
        let empty = OverlayProfile {
            label: "x".into(),
            samples: vec![],
            detachments: vec![(f64::NAN, 1.0)],
        };
        let _ = render_profiles_overlay(&[empty], &OverlayOptions::default());
    }

    #[test]
    fn overlay_uses_distinct_colours_and_fits_free_shapes() {
        let profiles: Vec<OverlayProfile> = [0.3, 0.5]
            .iter()
            .map(|&r| OverlayProfile {
                label: format!("r = {r}"),
                samples: sphere_profile(r, 0.0, 100),
                detachments: vec![],
            })
            .collect();
        let opts = OverlayOptions {
            size: 300,
            container: false,
            ..Default::default()
        };
        let c = render_profiles_overlay(&profiles, &opts);
        let mut seen = [0usize; 2];
        for y in 0..c.height() {
            for x in 0..c.width() {
                let p = c.pixel(x, y).unwrap();
                for (k, n) in seen.iter_mut().enumerate() {
                    if p == palette(k) {
                        *n += 1;
                    }
                }
            }
        }
        assert!(seen.iter().all(|&n| n > 50), "{seen:?}");
        // Free view fitted to the larger shape: its equator lies near the edge of the area.
        let s = text_scale(300);
        let title_h = (f64::from(font::GLYPH_H * s) * 1.4 * 1.6).round();
        let pts = sphere_profile(0.5, 0.0, 10);
        let view = fit_view(pts.iter(), false, 0.0, title_h, 300.0);
        let (x, y) = view.px(0.5, 0.0);
        assert!(x > 250.0 && x < 290.0, "{x}");
        assert_eq!(c.pixel(x as u32, y as u32), Some(palette(1)));
    }

    #[test]
    fn title_format() {
        assert_eq!(
            title_line(1.2, 0.8, 10.0, 45.1234),
            "a=1.20 v=0.80 e=10.0 E=45.123"
        );
    }
}
