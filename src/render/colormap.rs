//! Colour maps and a vertical colour bar.
//!
//! [`ColorMap::Viridis`] is a perceptually ordered sequential map (dark violet → blue →
//! green → yellow) built from nine hand-picked control points with linear interpolation
//! in sRGB; [`ColorMap::Diverging`] goes blue → light grey → red for signed quantities.

use super::canvas::{Canvas, Color, HAlign, VAlign};
use super::font;
use super::ticks::{format_tick, nice_ticks};

/// Viridis-like control points, evenly spaced on `[0, 1]`.
const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 44, 122],
    [59, 81, 139],
    [44, 113, 142],
    [33, 144, 141],
    [39, 173, 129],
    [92, 200, 99],
    [170, 220, 50],
    [253, 231, 37],
];

/// Blue – grey – red control points, evenly spaced on `[0, 1]`.
const DIVERGING: [[u8; 3]; 5] = [
    [59, 76, 192],
    [141, 176, 254],
    [221, 221, 221],
    [244, 154, 123],
    [180, 4, 38],
];

/// A colour map from `[0, 1]` to sRGB.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColorMap {
    /// Sequential, perceptually ordered (viridis-like). The default.
    #[default]
    Viridis,
    /// Diverging blue – grey – red, grey at 0.5 (for signed values centred on zero).
    Diverging,
}

fn interpolate(points: &[[u8; 3]], t: f64) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let n = points.len() - 1;
    let x = t * n as f64;
    let i = (x.floor() as usize).min(n - 1);
    let f = x - i as f64;
    let (a, b) = (points[i], points[i + 1]);
    let mut out = [0u8; 3];
    for k in 0..3 {
        out[k] = (f64::from(a[k]) * (1.0 - f) + f64::from(b[k]) * f).round() as u8;
    }
    out
}

impl ColorMap {
    /// The colour at `t ∈ [0, 1]` (clamped; NaN maps to 0).
    pub fn map(self, t: f64) -> [u8; 3] {
        match self {
            ColorMap::Viridis => interpolate(&VIRIDIS, t),
            ColorMap::Diverging => interpolate(&DIVERGING, t),
        }
    }

    /// The colour of `value` on the range `[lo, hi]` (a degenerate range maps to 0.5).
    pub fn map_range(self, value: f64, lo: f64, hi: f64) -> Color {
        let t = if hi > lo {
            (value - lo) / (hi - lo)
        } else {
            0.5
        };
        Color::from_rgb(self.map(t))
    }
}

/// The viridis-like map at `t ∈ [0, 1]`.
pub fn viridis(t: f64) -> [u8; 3] {
    ColorMap::Viridis.map(t)
}

/// The diverging map at `t ∈ [0, 1]`.
pub fn diverging(t: f64) -> [u8; 3] {
    ColorMap::Diverging.map(t)
}

/// Widens a degenerate or inverted range so that it can be drawn: `lo < hi` on return.
pub fn usable_range(lo: f64, hi: f64) -> (f64, f64) {
    let (lo, hi) = match (lo.is_finite(), hi.is_finite()) {
        (true, true) => (lo.min(hi), lo.max(hi)),
        (true, false) => (lo, lo),
        (false, true) => (hi, hi),
        (false, false) => (0.0, 1.0),
    };
    if hi - lo > 1e-12 * lo.abs().max(hi.abs()) && hi > lo {
        (lo, hi)
    } else {
        let pad = (lo.abs() * 0.05).max(0.5);
        (lo - pad, hi + pad)
    }
}

/// A vertical colour bar: `u_max` at the top, `u_min` at the bottom, tick labels on the right,
/// the label above.
#[derive(Debug, Clone, PartialEq)]
pub struct ColorBar {
    /// The colour map.
    pub colormap: ColorMap,
    /// Value at the bottom.
    pub u_min: f64,
    /// Value at the top.
    pub u_max: f64,
    /// Title above the bar (e.g. "u").
    pub label: String,
}

impl ColorBar {
    /// A colour bar for `[u_min, u_max]` (a degenerate range is widened).
    pub fn new(colormap: ColorMap, u_min: f64, u_max: f64, label: &str) -> ColorBar {
        let (u_min, u_max) = usable_range(u_min, u_max);
        ColorBar {
            colormap,
            u_min,
            u_max,
            label: label.to_string(),
        }
    }

    fn labels(&self, height: f64, scale: u32) -> Vec<(f64, String)> {
        let max = ((height / (f64::from(font::GLYPH_H * scale) * 2.2)) as usize).clamp(2, 8);
        let (ticks, step) = nice_ticks(self.u_min, self.u_max, max);
        ticks
            .into_iter()
            .map(|v| (v, format_tick(v, step)))
            .collect()
    }

    /// Total width in pixels that [`ColorBar::draw`] uses for a bar `bar_width` wide and
    /// `height` high at text `scale` (bar, ticks and labels).
    pub fn width_needed(&self, bar_width: f64, height: f64, scale: u32) -> f64 {
        let lw = self
            .labels(height, scale)
            .iter()
            .map(|(_, s)| font::text_width(s, scale))
            .chain(std::iter::once(font::text_width(&self.label, scale) / 2))
            .max()
            .unwrap_or(0);
        bar_width + f64::from(6 * scale) + f64::from(lw)
    }

    /// Draws the bar with its top-left corner at `(x, y)`, `bar_width × height` pixels; the
    /// label goes above (`y − 3·scale` baseline), tick labels to the right.
    #[allow(clippy::too_many_arguments)]
    pub fn draw(&self, c: &mut Canvas, x: f64, y: f64, bar_width: f64, height: f64, scale: u32) {
        if !(height > 2.0 && bar_width > 0.0) {
            return;
        }
        let rows = height.ceil() as i64;
        for j in 0..rows {
            let t = 1.0 - (j as f64 + 0.5) / height;
            let col = Color::from_rgb(self.colormap.map(t));
            c.fill_rect(
                x,
                y + j as f64,
                x + bar_width,
                (y + j as f64 + 1.0).min(y + height),
                col,
            );
        }
        c.stroke_rect(x, y, x + bar_width, y + height, 1.0, Color::DARK_GREY);
        let tick = f64::from(3 * scale);
        for (v, s) in self.labels(height, scale) {
            let ty = y + height * (1.0 - (v - self.u_min) / (self.u_max - self.u_min));
            c.line(
                x + bar_width,
                ty,
                x + bar_width + tick,
                ty,
                1.0,
                Color::DARK_GREY,
            );
            c.text(
                x + bar_width + tick + f64::from(3 * scale),
                ty,
                &s,
                scale,
                Color::DARK_GREY,
                HAlign::Left,
                VAlign::Middle,
            );
        }
        c.text(
            x + bar_width / 2.0,
            y - f64::from(4 * scale),
            &self.label,
            scale,
            Color::DARK_GREY,
            HAlign::Center,
            VAlign::Baseline,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_and_clamping() {
        assert_eq!(viridis(0.0), VIRIDIS[0]);
        assert_eq!(viridis(1.0), VIRIDIS[8]);
        assert_eq!(viridis(-3.0), VIRIDIS[0]);
        assert_eq!(viridis(7.0), VIRIDIS[8]);
        assert_eq!(viridis(f64::NAN), VIRIDIS[0]);
        assert_eq!(diverging(0.0), DIVERGING[0]);
        assert_eq!(diverging(0.5), [221, 221, 221]);
        assert_eq!(diverging(1.0), DIVERGING[4]);
    }

    #[test]
    fn viridis_gets_lighter() {
        // Perceptual ordering: luminance increases monotonically.
        let lum = |c: [u8; 3]| {
            0.2126 * f64::from(c[0]) + 0.7152 * f64::from(c[1]) + 0.0722 * f64::from(c[2])
        };
        let mut prev = -1.0;
        for k in 0..=100 {
            let l = lum(viridis(k as f64 / 100.0));
            assert!(l >= prev, "at {k}");
            prev = l;
        }
    }

    #[test]
    fn midpoint_interpolates() {
        let c = viridis(1.0 / 16.0);
        for k in 0..3 {
            let mid = (f64::from(VIRIDIS[0][k]) + f64::from(VIRIDIS[1][k])) / 2.0;
            assert!((f64::from(c[k]) - mid).abs() <= 1.0);
        }
    }

    #[test]
    fn colorbar_draws_gradient() {
        let mut c = Canvas::new(120, 220, Color::WHITE);
        let bar = ColorBar::new(ColorMap::Viridis, 0.0, 10.0, "u");
        bar.draw(&mut c, 10.0, 20.0, 16.0, 180.0, 1);
        assert_eq!(
            c.pixel(18, 21).map(|p| [p.r, p.g, p.b]),
            Some(viridis(1.0 - 1.5 / 180.0))
        );
        let bottom = c.pixel(18, 198).unwrap();
        assert!(bottom.r < 80 && bottom.b > 70, "{bottom:?}");
        assert!(bar.width_needed(16.0, 180.0, 1) > 16.0);
        let flat = ColorBar::new(ColorMap::Viridis, 3.0, 3.0, "u");
        assert!(flat.u_max > flat.u_min);
    }
}
