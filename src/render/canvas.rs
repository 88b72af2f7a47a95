//! An RGBA8 raster with anti-aliased drawing primitives, bitmap text and PNG output.
//!
//! Coordinates are in pixels, `x` to the right and `y` downwards, with the centre of pixel
//! `(i, j)` at `(i + 0.5, j + 0.5)`. Shapes are anti-aliased by coverage: a pixel is blended
//! with the shape colour in proportion to (an estimate of) the fraction of the pixel the
//! shape covers. Triangles for 3D meshes are not anti-aliased themselves; render them on a
//! larger canvas and [`Canvas::downsample`].

use super::font;
use std::fs;
use std::io;
use std::path::Path;

/// An 8-bit sRGB colour with alpha (`a = 255` opaque).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Color {
    /// Red.
    pub r: u8,
    /// Green.
    pub g: u8,
    /// Blue.
    pub b: u8,
    /// Alpha (opacity).
    pub a: u8,
}

impl Color {
    /// Opaque black.
    pub const BLACK: Color = Color::rgb(0, 0, 0);
    /// Opaque white.
    pub const WHITE: Color = Color::rgb(255, 255, 255);
    /// Mid grey (the container, reference lines).
    pub const GREY: Color = Color::rgb(128, 128, 128);
    /// Light grey (grid lines).
    pub const LIGHT_GREY: Color = Color::rgb(225, 225, 225);
    /// Dark grey (axes text).
    pub const DARK_GREY: Color = Color::rgb(60, 60, 60);
    /// Fully transparent.
    pub const TRANSPARENT: Color = Color::rgba(0, 0, 0, 0);

    /// An opaque colour.
    pub const fn rgb(r: u8, g: u8, b: u8) -> Color {
        Color { r, g, b, a: 255 }
    }

    /// A colour with alpha.
    pub const fn rgba(r: u8, g: u8, b: u8, a: u8) -> Color {
        Color { r, g, b, a }
    }

    /// An opaque colour from `[r, g, b]` (as returned by the colour maps).
    pub const fn from_rgb(c: [u8; 3]) -> Color {
        Color::rgb(c[0], c[1], c[2])
    }

    /// The colour with its RGB channels multiplied by `f` (clamped to `[0, 1]`): `f < 1`
    /// darkens. Alpha is kept.
    pub fn scaled(self, f: f64) -> Color {
        let f = if f.is_finite() {
            f.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let s = |c: u8| (f64::from(c) * f).round() as u8;
        Color::rgba(s(self.r), s(self.g), s(self.b), self.a)
    }

    /// Linear blend `(1 − t)·self + t·other` of all four channels, `t` clamped to `[0, 1]`.
    pub fn mix(self, other: Color, t: f64) -> Color {
        let t = if t.is_finite() {
            t.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let m = |a: u8, b: u8| (f64::from(a) * (1.0 - t) + f64::from(b) * t).round() as u8;
        Color::rgba(
            m(self.r, other.r),
            m(self.g, other.g),
            m(self.b, other.b),
            m(self.a, other.a),
        )
    }

    /// The colour with alpha replaced by `a`.
    pub const fn with_alpha(self, a: u8) -> Color {
        Color::rgba(self.r, self.g, self.b, a)
    }
}

/// Horizontal anchor of a text label relative to the given `x`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HAlign {
    /// `x` is the left edge.
    Left,
    /// `x` is the centre.
    Center,
    /// `x` is the right edge.
    Right,
}

/// Vertical anchor of a text label relative to the given `y`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VAlign {
    /// `y` is the top of the character cell.
    Top,
    /// `y` is the middle of the capitals.
    Middle,
    /// `y` is the baseline (bottom of capitals and digits).
    Baseline,
}

/// Per-pixel depth for z-buffered triangles: larger values are nearer the viewer.
#[derive(Debug, Clone)]
pub struct DepthBuffer {
    width: u32,
    height: u32,
    z: Vec<f64>,
}

impl DepthBuffer {
    /// A buffer of `width × height` depths, all at −∞ (infinitely far).
    pub fn new(width: u32, height: u32) -> DepthBuffer {
        DepthBuffer {
            width,
            height,
            z: vec![f64::NEG_INFINITY; width as usize * height as usize],
        }
    }

    /// The depth stored at pixel `(x, y)` (−∞ where nothing was drawn or out of bounds).
    pub fn get(&self, x: u32, y: u32) -> f64 {
        if x < self.width && y < self.height {
            self.z[y as usize * self.width as usize + x as usize]
        } else {
            f64::NEG_INFINITY
        }
    }
}

/// An RGBA8 image (row-major, top row first) with an optional clip rectangle.
#[derive(Debug, Clone)]
pub struct Canvas {
    width: u32,
    height: u32,
    pixels: Vec<u8>,
    /// Clip rectangle `[x0, y0, x1, y1)` in whole pixels.
    clip: [i64; 4],
}

fn clamp01(x: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(0.0, 1.0)
    }
}

/// Distance from `(px, py)` to the segment `a`–`b`.
fn dist_to_segment(px: f64, py: f64, a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((px - a.0) * dx + (py - a.1) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (qx, qy) = (a.0 + t * dx - px, a.1 + t * dy - py);
    (qx * qx + qy * qy).sqrt()
}

/// `x > 0` (false for NaN).
fn pos(x: f64) -> bool {
    x > 0.0
}

/// `x ≥ 0` (false for NaN).
fn nonneg(x: f64) -> bool {
    x >= 0.0
}

/// A line segment between two points.
type Segment = ((f64, f64), (f64, f64));

fn finite2(p: (f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite()
}

impl Canvas {
    /// A `width × height` canvas filled with `background` (sizes of 0 are raised to 1).
    pub fn new(width: u32, height: u32, background: Color) -> Canvas {
        let (width, height) = (width.max(1), height.max(1));
        let mut pixels = Vec::with_capacity(width as usize * height as usize * 4);
        for _ in 0..width as usize * height as usize {
            pixels.extend_from_slice(&[background.r, background.g, background.b, background.a]);
        }
        Canvas {
            width,
            height,
            pixels,
            clip: [0, 0, i64::from(width), i64::from(height)],
        }
    }

    /// A white canvas with `message` centred in it: what the renderers return for empty or
    /// unusable input, so that a picture is always produced.
    pub fn message(width: u32, height: u32, message: &str) -> Canvas {
        let mut c = Canvas::new(width, height, Color::WHITE);
        let scale = if c.width >= 400 { 2 } else { 1 };
        let (cx, cy) = (f64::from(c.width) / 2.0, f64::from(c.height) / 2.0);
        c.text(
            cx,
            cy,
            message,
            scale,
            Color::DARK_GREY,
            HAlign::Center,
            VAlign::Middle,
        );
        c
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The raw RGBA8 bytes, row-major, top row first (`4 · width · height` bytes).
    pub fn pixels(&self) -> &[u8] {
        &self.pixels
    }

    /// The colour of pixel `(x, y)`, `None` outside the canvas.
    pub fn pixel(&self, x: u32, y: u32) -> Option<Color> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 4;
        let p = &self.pixels[i..i + 4];
        Some(Color::rgba(p[0], p[1], p[2], p[3]))
    }

    /// Restricts all later drawing to the pixel rectangle `[x0, x1) × [y0, y1)` (clamped to
    /// the canvas); `None` removes the restriction.
    pub fn set_clip(&mut self, rect: Option<[i64; 4]>) {
        let (w, h) = (i64::from(self.width), i64::from(self.height));
        self.clip = match rect {
            Some([x0, y0, x1, y1]) => [
                x0.clamp(0, w),
                y0.clamp(0, h),
                x1.clamp(0, w),
                y1.clamp(0, h),
            ],
            None => [0, 0, w, h],
        };
    }

    /// Overwrites pixel `(x, y)` with `c` (ignored outside the canvas or the clip).
    pub fn set_pixel(&mut self, x: i64, y: i64, c: Color) {
        if x < self.clip[0] || y < self.clip[1] || x >= self.clip[2] || y >= self.clip[3] {
            return;
        }
        let i = (y as usize * self.width as usize + x as usize) * 4;
        self.pixels[i..i + 4].copy_from_slice(&[c.r, c.g, c.b, c.a]);
    }

    /// Blends `c` over pixel `(x, y)` with weight `coverage · c.a / 255` (source-over).
    pub fn blend_pixel(&mut self, x: i64, y: i64, c: Color, coverage: f64) {
        if x < self.clip[0] || y < self.clip[1] || x >= self.clip[2] || y >= self.clip[3] {
            return;
        }
        let alpha = clamp01(coverage) * f64::from(c.a) / 255.0;
        if alpha <= 0.0 {
            return;
        }
        let i = (y as usize * self.width as usize + x as usize) * 4;
        let p = &mut self.pixels[i..i + 4];
        let dst_a = f64::from(p[3]) / 255.0;
        let out_a = alpha + dst_a * (1.0 - alpha);
        if out_a <= 0.0 {
            return;
        }
        let src = [c.r, c.g, c.b];
        for k in 0..3 {
            let v = (f64::from(src[k]) * alpha + f64::from(p[k]) * dst_a * (1.0 - alpha)) / out_a;
            p[k] = v.round().clamp(0.0, 255.0) as u8;
        }
        p[3] = (out_a * 255.0).round() as u8;
    }

    /// Integer pixel bounds `[x0, y0, x1, y1)` of a float box grown by `pad`, within the clip.
    fn bounds(&self, xmin: f64, ymin: f64, xmax: f64, ymax: f64, pad: f64) -> Option<[i64; 4]> {
        if !(xmin.is_finite() && ymin.is_finite() && xmax.is_finite() && ymax.is_finite()) {
            return None;
        }
        let x0 = ((xmin - pad).floor() as i64).max(self.clip[0]);
        let y0 = ((ymin - pad).floor() as i64).max(self.clip[1]);
        let x1 = ((xmax + pad).ceil() as i64)
            .saturating_add(1)
            .min(self.clip[2]);
        let y1 = ((ymax + pad).ceil() as i64)
            .saturating_add(1)
            .min(self.clip[3]);
        (x0 < x1 && y0 < y1).then_some([x0, y0, x1, y1])
    }

    /// Strokes a set of segments with round caps and blends them once, so that the joins of
    /// a polyline are not darkened by double blending.
    fn stroke_segments(&mut self, segs: &[Segment], width: f64, color: Color) {
        let segs: Vec<_> = segs
            .iter()
            .copied()
            .filter(|(a, b)| finite2(*a) && finite2(*b))
            .collect();
        if segs.is_empty() || !pos(width) {
            return;
        }
        let eff = width.max(1.0);
        let hw = eff / 2.0;
        let gain = width.min(1.0);
        let (mut xmin, mut ymin, mut xmax, mut ymax) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for (a, b) in &segs {
            xmin = xmin.min(a.0.min(b.0));
            xmax = xmax.max(a.0.max(b.0));
            ymin = ymin.min(a.1.min(b.1));
            ymax = ymax.max(a.1.max(b.1));
        }
        let Some([x0, y0, x1, y1]) = self.bounds(xmin, ymin, xmax, ymax, hw + 1.0) else {
            return;
        };
        let bw = (x1 - x0) as usize;
        let mut cov = vec![0f32; bw * (y1 - y0) as usize];
        for (a, b) in &segs {
            let Some([sx0, sy0, sx1, sy1]) = self.bounds(
                a.0.min(b.0),
                a.1.min(b.1),
                a.0.max(b.0),
                a.1.max(b.1),
                hw + 1.0,
            ) else {
                continue;
            };
            for y in sy0..sy1 {
                for x in sx0..sx1 {
                    let d = dist_to_segment(x as f64 + 0.5, y as f64 + 0.5, *a, *b);
                    let c = (clamp01(hw + 0.5 - d) * gain) as f32;
                    let k = (y - y0) as usize * bw + (x - x0) as usize;
                    if c > cov[k] {
                        cov[k] = c;
                    }
                }
            }
        }
        for y in y0..y1 {
            for x in x0..x1 {
                let c = cov[(y - y0) as usize * bw + (x - x0) as usize];
                if c > 0.0 {
                    self.blend_pixel(x, y, color, f64::from(c));
                }
            }
        }
    }

    /// An anti-aliased line of the given `width` (pixels) with round caps.
    pub fn line(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, width: f64, color: Color) {
        self.stroke_segments(&[((x0, y0), (x1, y1))], width, color);
    }

    /// An anti-aliased polyline through `points` (non-finite points break the line).
    pub fn polyline(&mut self, points: &[(f64, f64)], width: f64, color: Color) {
        let segs: Vec<_> = points.windows(2).map(|w| (w[0], w[1])).collect();
        if segs.is_empty() {
            if let Some(&p) = points.first() {
                self.stroke_segments(&[(p, p)], width, color);
            }
            return;
        }
        self.stroke_segments(&segs, width, color);
    }

    /// A dashed line: dashes of length `dash` separated by gaps of length `gap` (pixels).
    #[allow(clippy::too_many_arguments)]
    pub fn dashed_line(
        &mut self,
        x0: f64,
        y0: f64,
        x1: f64,
        y1: f64,
        width: f64,
        color: Color,
        dash: f64,
        gap: f64,
    ) {
        self.dashed_polyline(&[(x0, y0), (x1, y1)], width, color, dash, gap);
    }

    /// A dashed polyline; the dash pattern runs on continuously across vertices.
    pub fn dashed_polyline(
        &mut self,
        points: &[(f64, f64)],
        width: f64,
        color: Color,
        dash: f64,
        gap: f64,
    ) {
        if !pos(dash) || !nonneg(gap) {
            self.polyline(points, width, color);
            return;
        }
        let period = dash + gap;
        // Distance along the polyline at the start of each segment; dash k covers
        // [k·period, k·period + dash].
        let mut d0 = 0.0;
        let mut segs = Vec::new();
        for w in points.windows(2) {
            let (a, b) = (w[0], w[1]);
            if !finite2(a) || !finite2(b) {
                continue;
            }
            let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
            if !pos(len) || !len.is_finite() {
                continue;
            }
            if len / period > 100_000.0 {
                // Far too many dashes to matter (a guide line far off the canvas).
                segs.push((a, b));
                d0 += len;
                continue;
            }
            let at = |d: f64| {
                let s = ((d - d0) / len).clamp(0.0, 1.0);
                (a.0 + (b.0 - a.0) * s, a.1 + (b.1 - a.1) * s)
            };
            let mut k = (d0 / period).floor();
            while k * period < d0 + len {
                let (s0, s1) = ((k * period).max(d0), (k * period + dash).min(d0 + len));
                if s1 > s0 {
                    segs.push((at(s0), at(s1)));
                }
                k += 1.0;
            }
            d0 += len;
        }
        self.stroke_segments(&segs, width, color);
    }

    /// A filled, anti-aliased disc (markers, dots).
    pub fn fill_circle(&mut self, cx: f64, cy: f64, r: f64, color: Color) {
        if !pos(r) {
            return;
        }
        let Some([x0, y0, x1, y1]) = self.bounds(cx - r, cy - r, cx + r, cy + r, 1.0) else {
            return;
        };
        for y in y0..y1 {
            for x in x0..x1 {
                let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
                let c = clamp01(r + 0.5 - d) * r.min(1.0);
                if c > 0.0 {
                    self.blend_pixel(x, y, color, c);
                }
            }
        }
    }

    /// An anti-aliased circle outline of the given stroke `width`.
    pub fn stroke_circle(&mut self, cx: f64, cy: f64, r: f64, width: f64, color: Color) {
        if !nonneg(r) || !pos(width) {
            return;
        }
        let hw = width.max(1.0) / 2.0;
        let ro = r + hw;
        let Some([x0, y0, x1, y1]) = self.bounds(cx - ro, cy - ro, cx + ro, cy + ro, 1.0) else {
            return;
        };
        for y in y0..y1 {
            for x in x0..x1 {
                let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
                let c = clamp01(hw + 0.5 - (d - r).abs()) * width.min(1.0);
                if c > 0.0 {
                    self.blend_pixel(x, y, color, c);
                }
            }
        }
    }

    /// Fills the axis-aligned rectangle `[x0, x1] × [y0, y1]`; partly covered edge pixels
    /// are blended by their covered area.
    pub fn fill_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, color: Color) {
        let (xa, xb) = (x0.min(x1), x0.max(x1));
        let (ya, yb) = (y0.min(y1), y0.max(y1));
        let Some([px0, py0, px1, py1]) = self.bounds(xa, ya, xb, yb, 0.0) else {
            return;
        };
        for y in py0..py1 {
            let oy = ((y + 1) as f64).min(yb) - (y as f64).max(ya);
            if oy <= 0.0 {
                continue;
            }
            for x in px0..px1 {
                let ox = ((x + 1) as f64).min(xb) - (x as f64).max(xa);
                if ox > 0.0 {
                    self.blend_pixel(x, y, color, ox.min(1.0) * oy.min(1.0));
                }
            }
        }
    }

    /// The outline of a rectangle (pixel-aligned edges look crisp with integer coordinates
    /// and odd widths at half-integer positions).
    pub fn stroke_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, width: f64, color: Color) {
        let h = width / 2.0;
        self.fill_rect(x0 - h, y0 - h, x1 + h, y0 + h, color);
        self.fill_rect(x0 - h, y1 - h, x1 + h, y1 + h, color);
        self.fill_rect(x0 - h, y0 + h, x0 + h, y1 - h, color);
        self.fill_rect(x1 - h, y0 + h, x1 + h, y1 - h, color);
    }

    /// A filled, anti-aliased convex polygon (vertices in either winding order), e.g. an
    /// arrow head. Coverage is estimated from the signed distance to the nearest edge.
    pub fn fill_convex_polygon(&mut self, pts: &[(f64, f64)], color: Color) {
        if pts.len() < 3 || !pts.iter().all(|&p| finite2(p)) {
            return;
        }
        let n = pts.len();
        let area2: f64 = (0..n)
            .map(|i| {
                let (a, b) = (pts[i], pts[(i + 1) % n]);
                a.0 * b.1 - b.0 * a.1
            })
            .sum();
        if area2 == 0.0 {
            return;
        }
        let sign = area2.signum();
        let (mut xmin, mut ymin, mut xmax, mut ymax) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in pts {
            xmin = xmin.min(p.0);
            xmax = xmax.max(p.0);
            ymin = ymin.min(p.1);
            ymax = ymax.max(p.1);
        }
        let Some([x0, y0, x1, y1]) = self.bounds(xmin, ymin, xmax, ymax, 1.0) else {
            return;
        };
        for y in y0..y1 {
            for x in x0..x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let mut dmin = f64::MAX;
                for i in 0..n {
                    let (a, b) = (pts[i], pts[(i + 1) % n]);
                    let (ex, ey) = (b.0 - a.0, b.1 - a.1);
                    let len = (ex * ex + ey * ey).sqrt();
                    if len == 0.0 {
                        continue;
                    }
                    let d = sign * (ex * (py - a.1) - ey * (px - a.0)) / len;
                    dmin = dmin.min(d);
                }
                let c = clamp01(dmin + 0.5);
                if c > 0.0 {
                    self.blend_pixel(x, y, color, c);
                }
            }
        }
    }

    /// A line from `(x0, y0)` to `(x1, y1)` ending in a filled arrow head of length `head`.
    #[allow(clippy::too_many_arguments)]
    pub fn arrow(
        &mut self,
        x0: f64,
        y0: f64,
        x1: f64,
        y1: f64,
        width: f64,
        head: f64,
        color: Color,
    ) {
        let (dx, dy) = (x1 - x0, y1 - y0);
        let len = (dx * dx + dy * dy).sqrt();
        if !pos(len) {
            return;
        }
        let (ux, uy) = (dx / len, dy / len);
        let head = head.min(len);
        let (bx, by) = (x1 - ux * head, y1 - uy * head);
        self.line(x0, y0, bx + ux * 0.5, by + uy * 0.5, width, color);
        let hw = head * 0.45;
        self.fill_convex_polygon(
            &[
                (x1, y1),
                (bx - uy * hw, by + ux * hw),
                (bx + uy * hw, by - ux * hw),
            ],
            color,
        );
    }

    /// Fills a triangle with per-vertex colours (interpolated linearly) through a depth test.
    ///
    /// `p[k] = [x, y, z]`: pixel coordinates and depth, larger `z` nearer the viewer. A pixel
    /// whose centre lies inside the triangle (edges inclusive) is written when its
    /// interpolated depth is greater than the stored one; the depth is then stored.
    /// `depth` must have the canvas's size (pixels outside it are skipped).
    pub fn fill_triangle_z(&mut self, depth: &mut DepthBuffer, p: [[f64; 3]; 3], c: [Color; 3]) {
        if !p.iter().flatten().all(|v| v.is_finite()) {
            return;
        }
        let area =
            (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
        if area == 0.0 {
            return;
        }
        let xmin = p[0][0].min(p[1][0]).min(p[2][0]);
        let xmax = p[0][0].max(p[1][0]).max(p[2][0]);
        let ymin = p[0][1].min(p[1][1]).min(p[2][1]);
        let ymax = p[0][1].max(p[1][1]).max(p[2][1]);
        let Some([x0, y0, x1, y1]) = self.bounds(xmin, ymin, xmax, ymax, 0.0) else {
            return;
        };
        let dw = i64::from(depth.width);
        let dh = i64::from(depth.height);
        let edge = |a: [f64; 3], b: [f64; 3], x: f64, y: f64| {
            (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
        };
        for y in y0..y1.min(dh) {
            for x in x0..x1.min(dw) {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let w0 = edge(p[1], p[2], px, py) / area;
                let w1 = edge(p[2], p[0], px, py) / area;
                let w2 = edge(p[0], p[1], px, py) / area;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * p[0][2] + w1 * p[1][2] + w2 * p[2][2];
                let k = y as usize * depth.width as usize + x as usize;
                if z <= depth.z[k] {
                    continue;
                }
                depth.z[k] = z;
                let ch = |f: fn(&Color) -> u8| {
                    (w0 * f64::from(f(&c[0])) + w1 * f64::from(f(&c[1])) + w2 * f64::from(f(&c[2])))
                        .round()
                        .clamp(0.0, 255.0) as u8
                };
                let col = Color::rgba(ch(|c| c.r), ch(|c| c.g), ch(|c| c.b), ch(|c| c.a));
                self.set_pixel(x, y, col);
            }
        }
    }

    /// Draws `text` with its top-left corner at `(x, y)` at integer `scale` (each font pixel
    /// becomes a `scale × scale` block). Returns the width drawn, in pixels.
    pub fn draw_text(&mut self, x: f64, y: f64, text: &str, scale: u32, color: Color) -> f64 {
        let s = scale.max(1);
        let (x0, y0) = (x.round() as i64, y.round() as i64);
        let si = i64::from(s);
        for (i, ch) in text.chars().enumerate() {
            let gx = x0 + i as i64 * i64::from(font::ADVANCE) * si;
            for (row, bits) in font::glyph(ch).iter().enumerate() {
                for col in 0..font::GLYPH_W {
                    if bits & (1 << (font::GLYPH_W - 1 - col)) == 0 {
                        continue;
                    }
                    let px = gx + i64::from(col) * si;
                    let py = y0 + row as i64 * si;
                    for dy in 0..si {
                        for dx in 0..si {
                            self.blend_pixel(px + dx, py + dy, color, 1.0);
                        }
                    }
                }
            }
        }
        f64::from(font::text_width(text, s))
    }

    /// Draws `text` anchored at `(x, y)` by `h` and `v`. Returns the width in pixels.
    #[allow(clippy::too_many_arguments)]
    pub fn text(
        &mut self,
        x: f64,
        y: f64,
        text: &str,
        scale: u32,
        color: Color,
        h: HAlign,
        v: VAlign,
    ) -> f64 {
        let s = scale.max(1);
        let w = f64::from(font::text_width(text, s));
        let left = match h {
            HAlign::Left => x,
            HAlign::Center => x - w / 2.0,
            HAlign::Right => x - w,
        };
        let cap = f64::from(font::CAP_H * s);
        let top = match v {
            VAlign::Top => y,
            VAlign::Middle => y - cap / 2.0,
            VAlign::Baseline => y - cap,
        };
        self.draw_text(left, top, text, s, color)
    }

    /// Draws `text` rotated 90° anticlockwise (reading upwards), centred at `(cx, cy)`:
    /// the usual y-axis label.
    pub fn text_vertical(&mut self, cx: f64, cy: f64, text: &str, scale: u32, color: Color) {
        let s = scale.max(1);
        let si = i64::from(s);
        let w = i64::from(font::text_width(text, s));
        let cap = i64::from(font::CAP_H * s);
        // Unrotated (u, v) with u along the text, v down; rotated: x = left + v, y = bottom − u.
        let left = cx.round() as i64 - cap / 2;
        let bottom = cy.round() as i64 + w / 2;
        for (i, ch) in text.chars().enumerate() {
            let gu = i as i64 * i64::from(font::ADVANCE) * si;
            for (row, bits) in font::glyph(ch).iter().enumerate() {
                for col in 0..font::GLYPH_W {
                    if bits & (1 << (font::GLYPH_W - 1 - col)) == 0 {
                        continue;
                    }
                    let u = gu + i64::from(col) * si;
                    let v = row as i64 * si;
                    for a in 0..si {
                        for b in 0..si {
                            self.blend_pixel(left + v + b, bottom - u - a - 1, color, 1.0);
                        }
                    }
                }
            }
        }
    }

    /// Copies `src` onto this canvas with its top-left corner at `(x, y)` (alpha-blended).
    pub fn blit(&mut self, src: &Canvas, x: i64, y: i64) {
        for j in 0..src.height {
            for i in 0..src.width {
                if let Some(c) = src.pixel(i, j) {
                    self.blend_pixel(x + i64::from(i), y + i64::from(j), c, 1.0);
                }
            }
        }
    }

    /// A canvas `factor` times smaller, each pixel the average of a `factor × factor` block
    /// (premultiplied by alpha): supersampling anti-aliasing for z-buffered triangles.
    pub fn downsample(&self, factor: u32) -> Canvas {
        let f = factor.max(1);
        let (w, h) = ((self.width / f).max(1), (self.height / f).max(1));
        let mut out = Canvas::new(w, h, Color::TRANSPARENT);
        for y in 0..h {
            for x in 0..w {
                let mut acc = [0f64; 4];
                let mut n = 0.0;
                for dy in 0..f {
                    for dx in 0..f {
                        if let Some(c) = self.pixel(x * f + dx, y * f + dy) {
                            let a = f64::from(c.a);
                            acc[0] += f64::from(c.r) * a;
                            acc[1] += f64::from(c.g) * a;
                            acc[2] += f64::from(c.b) * a;
                            acc[3] += a;
                            n += 1.0;
                        }
                    }
                }
                if acc[3] > 0.0 {
                    let ch = |v: f64| (v / acc[3]).round().clamp(0.0, 255.0) as u8;
                    let a = (acc[3] / n).round().clamp(0.0, 255.0) as u8;
                    out.set_pixel(
                        i64::from(x),
                        i64::from(y),
                        Color::rgba(ch(acc[0]), ch(acc[1]), ch(acc[2]), a),
                    );
                }
            }
        }
        out
    }

    /// Encodes the canvas as an 8-bit RGBA PNG.
    pub fn to_png_bytes(&self) -> io::Result<Vec<u8>> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Rgba);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc.write_header().map_err(io::Error::other)?;
            writer
                .write_image_data(&self.pixels)
                .map_err(io::Error::other)?;
            writer.finish().map_err(io::Error::other)?;
        }
        Ok(out)
    }

    /// Writes the canvas to `path` as a PNG, atomically: the bytes go to `path` + `.tmp` in
    /// the same directory, which is then renamed onto `path`. On failure the temporary file
    /// is removed and no partial `path` is left behind.
    pub fn save_png<P: AsRef<Path>>(&self, path: P) -> io::Result<()> {
        let path = path.as_ref();
        let bytes = self.to_png_bytes()?;
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = std::path::PathBuf::from(tmp);
        let result = fs::write(&tmp, &bytes).and_then(|()| fs::rename(&tmp, path));
        if result.is_err() {
            let _ = fs::remove_file(&tmp);
        }
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lit(c: &Canvas, x: u32, y: u32) -> bool {
        c.pixel(x, y).is_some_and(|p| p != Color::WHITE)
    }

    #[test]
    fn horizontal_line_lights_its_pixels_only() {
        let mut c = Canvas::new(20, 10, Color::WHITE);
        c.line(2.0, 5.0, 17.0, 5.0, 2.0, Color::BLACK);
        for x in 3..17 {
            assert_eq!(c.pixel(x, 4), Some(Color::BLACK), "x = {x}");
            assert_eq!(c.pixel(x, 5), Some(Color::BLACK), "x = {x}");
            assert!(!lit(&c, x, 1) && !lit(&c, x, 8));
        }
        assert!(!lit(&c, 19, 5));
    }

    #[test]
    fn diagonal_line_is_antialiased_and_continuous() {
        let mut c = Canvas::new(20, 20, Color::WHITE);
        c.line(0.0, 0.0, 20.0, 20.0, 1.0, Color::BLACK);
        for i in 0..20 {
            assert!(c.pixel(i, i).unwrap().r < 60, "diagonal pixel {i}");
        }
        // Off-diagonal neighbours get partial coverage, far pixels none.
        let p = c.pixel(5, 6).unwrap().r;
        assert!(p > 60 && p < 255, "{p}");
        assert!(!lit(&c, 15, 3));
    }

    #[test]
    fn circle_outline_passes_through_expected_pixels() {
        let mut c = Canvas::new(41, 41, Color::WHITE);
        c.stroke_circle(20.5, 20.5, 15.0, 1.5, Color::BLACK);
        for &(x, y) in &[(35, 20), (5, 20), (20, 5), (20, 35)] {
            assert!(c.pixel(x, y).unwrap().r < 100, "({x},{y})");
        }
        // At 45°: 20.5 + 15/√2 ≈ 31.1.
        assert!(c.pixel(31, 31).unwrap().r < 160);
        assert!(!lit(&c, 20, 20));
        assert!(!lit(&c, 0, 0));
    }

    #[test]
    fn filled_circle_and_rect() {
        let mut c = Canvas::new(30, 30, Color::WHITE);
        c.fill_circle(10.0, 10.0, 4.0, Color::rgb(255, 0, 0));
        assert_eq!(c.pixel(10, 10), Some(Color::rgb(255, 0, 0)));
        assert!(!lit(&c, 10, 16));
        c.fill_rect(20.0, 20.0, 25.0, 28.0, Color::rgb(0, 0, 255));
        assert_eq!(c.pixel(22, 27), Some(Color::rgb(0, 0, 255)));
        assert!(!lit(&c, 25, 27) && !lit(&c, 22, 28));
    }

    #[test]
    fn dashed_line_has_gaps() {
        let mut c = Canvas::new(40, 5, Color::WHITE);
        c.dashed_line(0.0, 2.5, 40.0, 2.5, 1.0, Color::BLACK, 4.0, 4.0);
        let row: Vec<bool> = (0..40).map(|x| c.pixel(x, 2).unwrap().r < 128).collect();
        assert!(row[1] && row[2]);
        assert!(!row[6]);
        assert!(row[9] && row[10]);
        assert!(!row[14]);
    }

    #[test]
    fn zbuffer_keeps_the_nearer_triangle() {
        let mut c = Canvas::new(20, 20, Color::WHITE);
        let mut z = DepthBuffer::new(20, 20);
        let red = Color::rgb(255, 0, 0);
        let blue = Color::rgb(0, 0, 255);
        let tri = |d: f64| [[0.0, 0.0, d], [20.0, 0.0, d], [0.0, 20.0, d]];
        // Near red first, then far blue: red stays; then nearer blue wins.
        c.fill_triangle_z(&mut z, tri(1.0), [red; 3]);
        c.fill_triangle_z(&mut z, tri(-1.0), [blue; 3]);
        assert_eq!(c.pixel(3, 3), Some(red));
        assert_eq!(z.get(3, 3), 1.0);
        c.fill_triangle_z(&mut z, tri(2.0), [blue; 3]);
        assert_eq!(c.pixel(3, 3), Some(blue));
        // Outside the triangle untouched.
        assert_eq!(c.pixel(18, 18), Some(Color::WHITE));
    }

    #[test]
    fn triangle_interpolates_vertex_colours() {
        let mut c = Canvas::new(30, 30, Color::WHITE);
        let mut z = DepthBuffer::new(30, 30);
        let p = [[0.0, 0.0, 0.0], [30.0, 0.0, 0.0], [0.0, 30.0, 0.0]];
        c.fill_triangle_z(
            &mut z,
            p,
            [Color::BLACK, Color::rgb(255, 0, 0), Color::BLACK],
        );
        let near_x = c.pixel(27, 0).unwrap().r;
        let near_o = c.pixel(1, 1).unwrap().r;
        assert!(near_x > 200 && near_o < 30, "{near_x} {near_o}");
    }

    #[test]
    fn text_is_drawn_and_measured() {
        let mut c = Canvas::new(40, 20, Color::WHITE);
        let w = c.draw_text(1.0, 1.0, "1", 2, Color::BLACK);
        assert_eq!(w, 10.0);
        // The stem of '1' is font column 2, rows 0..6: pixels x = 1 + 4..6, y = 1 + 0..14.
        assert_eq!(c.pixel(5, 8), Some(Color::BLACK));
        assert!(!lit(&c, 1, 8));
        let mut v = Canvas::new(20, 40, Color::WHITE);
        v.text_vertical(10.0, 20.0, "ab", 1, Color::BLACK);
        assert!((0..20).any(|x| (0..40).any(|y| lit(&v, x, y))));
    }

    #[test]
    fn clip_restricts_drawing() {
        let mut c = Canvas::new(20, 20, Color::WHITE);
        c.set_clip(Some([5, 5, 10, 10]));
        c.fill_rect(0.0, 0.0, 20.0, 20.0, Color::BLACK);
        assert_eq!(c.pixel(7, 7), Some(Color::BLACK));
        assert_eq!(c.pixel(2, 2), Some(Color::WHITE));
        c.set_clip(None);
        c.fill_rect(0.0, 0.0, 3.0, 3.0, Color::BLACK);
        assert_eq!(c.pixel(2, 2), Some(Color::BLACK));
    }

    #[test]
    fn degenerate_input_does_not_panic() {
        let mut c = Canvas::new(0, 0, Color::WHITE);
        assert_eq!((c.width(), c.height()), (1, 1));
        c.line(f64::NAN, 0.0, 1.0, 1.0, 2.0, Color::BLACK);
        c.polyline(&[], 1.0, Color::BLACK);
        c.fill_circle(1e300, -1e300, 5.0, Color::BLACK);
        c.dashed_polyline(&[(0.0, 0.0)], 1.0, Color::BLACK, 0.0, 0.0);
        c.text(
            0.0,
            0.0,
            "",
            1,
            Color::BLACK,
            HAlign::Center,
            VAlign::Middle,
        );
        let _ = c.downsample(4);
    }

    #[test]
    fn downsample_averages_blocks() {
        let mut c = Canvas::new(4, 2, Color::WHITE);
        c.fill_rect(0.0, 0.0, 1.0, 2.0, Color::BLACK);
        let d = c.downsample(2);
        assert_eq!((d.width(), d.height()), (2, 1));
        let p = d.pixel(0, 0).unwrap();
        assert!((126..=129).contains(&p.r), "{p:?}");
        assert_eq!(d.pixel(1, 0), Some(Color::WHITE));
    }

    #[test]
    fn png_round_trip_and_atomic_write() {
        let dir = std::env::temp_dir().join(format!("flexovesicle-render-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("roundtrip.png");
        let mut c = Canvas::new(7, 5, Color::WHITE);
        c.set_pixel(3, 2, Color::rgb(10, 200, 30));
        c.set_pixel(0, 4, Color::rgba(1, 2, 3, 128));
        c.save_png(&path).unwrap();
        assert!(!dir.join("roundtrip.png.tmp").exists());
        let file = std::io::BufReader::new(std::fs::File::open(&path).unwrap());
        let mut reader = png::Decoder::new(file).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (7, 5));
        assert_eq!(info.color_type, png::ColorType::Rgba);
        let px = |x: usize, y: usize| &buf[(y * 7 + x) * 4..(y * 7 + x) * 4 + 4];
        assert_eq!(px(3, 2), &[10, 200, 30, 255]);
        assert_eq!(px(0, 4), &[1, 2, 3, 128]);
        assert_eq!(px(6, 0), &[255, 255, 255, 255]);
        // A write into a missing directory fails cleanly without leaving anything.
        let bad = dir.join("no-such-dir").join("x.png");
        assert!(c.save_png(&bad).is_err());
        assert!(!dir.join("no-such-dir").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
