//! xy plots for validation reports: several series on linear or logarithmic axes.
//!
//! ```no_run
//! use flexovesicle::render::{Plot, Scale};
//! let h = [0.1, 0.05, 0.025];
//! let err = [1e-2, 2.5e-3, 6.3e-4];
//! let plot = Plot::new("Taylor test")
//!     .x_label("h")
//!     .y_label("error")
//!     .log_log()
//!     .line_markers("first order", h.iter().copied().zip(err.iter().copied()).collect())
//!     .reference("slope 2", (0.1, 1e-2), 2.0);
//! plot.render(800, 600).save_png("/tmp/taylor.png").unwrap();
//! ```

use super::canvas::{Canvas, Color, HAlign, VAlign};
use super::font;
use super::palette;
use super::ticks::{format_tick, log_ticks, nice_ticks, TickLabel};

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear (default).
    #[default]
    Linear,
    /// Base-10 logarithmic; non-positive values are not drawn.
    Log10,
}

impl Scale {
    fn forward(self, v: f64) -> Option<f64> {
        match self {
            Scale::Linear => v.is_finite().then_some(v),
            Scale::Log10 => (v > 0.0 && v.is_finite()).then(|| v.log10()),
        }
    }

    fn inverse(self, t: f64) -> f64 {
        match self {
            Scale::Linear => t,
            Scale::Log10 => 10f64.powf(t),
        }
    }
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SeriesStyle {
    /// A line through the points (default).
    #[default]
    Line,
    /// A dot at each point.
    Markers,
    /// Both.
    LineMarkers,
    /// A filled rectangle centred on each point, as wide and high as the closest spacing
    /// of the series' points in x and in y (a grid's cells: a phase diagram).
    Cells,
}

/// One data series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry (an empty label is left out of the legend).
    pub label: String,
    /// The points (x, y), drawn in the given order; non-finite points (or non-positive ones on
    /// a log axis) break the line.
    pub points: Vec<(f64, f64)>,
    /// Line, markers or both.
    pub style: SeriesStyle,
    /// Colour; `None`: the next colour of the [`palette`].
    pub color: Option<Color>,
}

/// A straight guide line in the plotted coordinates through `through` with `slope` in
/// those coordinates: on log–log axes y = y₀ (x/x₀)^slope (a power-law guide, "slope 2");
/// on linear axes y = y₀ + slope (x − x₀). Drawn dashed in grey and clipped to the plot.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceLine {
    /// Legend entry.
    pub label: String,
    /// A point (x₀, y₀) on the line, in data units.
    pub through: (f64, f64),
    /// Slope in plotted (transformed) units.
    pub slope: f64,
}

/// An xy plot; build it with the chained setters, then [`Plot::render`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Plot {
    /// Title above the plot.
    pub title: String,
    /// Label under the x axis.
    pub x_label: String,
    /// Label left of the y axis (drawn vertically).
    pub y_label: String,
    /// x-axis scale.
    pub x_scale: Scale,
    /// y-axis scale.
    pub y_scale: Scale,
    /// Fixed x range in data units; `None`: fitted to the data with a small margin.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range in data units; `None`: fitted to the data with a small margin.
    pub y_range: Option<(f64, f64)>,
    /// The data.
    pub series: Vec<Series>,
    /// Guide lines.
    pub references: Vec<ReferenceLine>,
}

/// Pixel mapping of the plot area.
struct Frame {
    left: f64,
    top: f64,
    right: f64,
    bottom: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl Frame {
    fn px(&self, tx: f64, ty: f64) -> (f64, f64) {
        (
            self.left + (tx - self.x.0) / (self.x.1 - self.x.0) * (self.right - self.left),
            self.bottom - (ty - self.y.0) / (self.y.1 - self.y.0) * (self.bottom - self.top),
        )
    }
}

struct AxisTicks {
    /// (transformed position, label, major)
    ticks: Vec<(f64, Option<TickLabel>, bool)>,
}

fn axis_ticks(scale: Scale, lo: f64, hi: f64, max: usize) -> AxisTicks {
    let ticks = match scale {
        Scale::Linear => {
            let (t, step) = nice_ticks(lo, hi, max);
            t.into_iter()
                .map(|v| {
                    let l = TickLabel {
                        text: format_tick(v, step),
                        exponent: None,
                    };
                    (v, Some(l), true)
                })
                .collect()
        }
        Scale::Log10 => log_ticks(10f64.powf(lo), 10f64.powf(hi), max)
            .into_iter()
            .map(|(v, l, m)| (v.log10(), l, m))
            .collect(),
    };
    AxisTicks { ticks }
}

fn label_width(l: &TickLabel, s: u32) -> f64 {
    let es = s.saturating_sub(1).max(1);
    f64::from(font::text_width(&l.text, s))
        + l.exponent
            .as_ref()
            .map_or(0.0, |e| f64::from(s) + f64::from(font::text_width(e, es)))
}

/// Draws a tick label with its reference point at (x, y) aligned by h (vertical: middle).
fn draw_label(c: &mut Canvas, x: f64, y: f64, l: &TickLabel, s: u32, h: HAlign) {
    let w = label_width(l, s);
    let left = match h {
        HAlign::Left => x,
        HAlign::Center => x - w / 2.0,
        HAlign::Right => x - w,
    };
    let mw = c.text(
        left,
        y,
        &l.text,
        s,
        Color::DARK_GREY,
        HAlign::Left,
        VAlign::Middle,
    );
    if let Some(e) = &l.exponent {
        let es = s.saturating_sub(1).max(1);
        let top = y - f64::from(font::CAP_H * s) / 2.0 - f64::from(font::CAP_H * es) / 2.0;
        c.draw_text(left + mw + f64::from(s), top, e, es, Color::DARK_GREY);
    }
}

fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    if hi > lo {
        let p = (hi - lo) * frac;
        (lo - p, hi + p)
    } else {
        let p = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - p, hi + p)
    }
}

impl Plot {
    /// An empty plot with a title.
    pub fn new(title: &str) -> Plot {
        Plot {
            title: title.to_string(),
            ..Default::default()
        }
    }

    /// Sets the x-axis label.
    pub fn x_label(mut self, label: &str) -> Plot {
        self.x_label = label.to_string();
        self
    }

    /// Sets the y-axis label.
    pub fn y_label(mut self, label: &str) -> Plot {
        self.y_label = label.to_string();
        self
    }

    /// Sets the x-axis scale.
    pub fn x_scale(mut self, scale: Scale) -> Plot {
        self.x_scale = scale;
        self
    }

    /// Sets the y-axis scale.
    pub fn y_scale(mut self, scale: Scale) -> Plot {
        self.y_scale = scale;
        self
    }

    /// Logarithmic x and y axes.
    pub fn log_log(self) -> Plot {
        self.x_scale(Scale::Log10).y_scale(Scale::Log10)
    }

    /// Fixes the x range (data units).
    pub fn x_range(mut self, lo: f64, hi: f64) -> Plot {
        self.x_range = Some((lo, hi));
        self
    }

    /// Fixes the y range (data units).
    pub fn y_range(mut self, lo: f64, hi: f64) -> Plot {
        self.y_range = Some((lo, hi));
        self
    }

    /// Adds a series.
    pub fn add_series(mut self, series: Series) -> Plot {
        self.series.push(series);
        self
    }

    /// Adds a line series in the next palette colour.
    pub fn line(self, label: &str, points: Vec<(f64, f64)>) -> Plot {
        self.styled(label, points, SeriesStyle::Line)
    }

    /// Adds a marker series in the next palette colour.
    pub fn markers(self, label: &str, points: Vec<(f64, f64)>) -> Plot {
        self.styled(label, points, SeriesStyle::Markers)
    }

    /// Adds a line-and-marker series in the next palette colour.
    pub fn line_markers(self, label: &str, points: Vec<(f64, f64)>) -> Plot {
        self.styled(label, points, SeriesStyle::LineMarkers)
    }

    fn styled(self, label: &str, points: Vec<(f64, f64)>, style: SeriesStyle) -> Plot {
        self.add_series(Series {
            label: label.to_string(),
            points,
            style,
            color: None,
        })
    }

    /// Adds a guide line (see [`ReferenceLine`]).
    pub fn reference(mut self, label: &str, through: (f64, f64), slope: f64) -> Plot {
        self.references.push(ReferenceLine {
            label: label.to_string(),
            through,
            slope,
        });
        self
    }

    fn transformed(&self, s: &Series) -> Vec<Option<(f64, f64)>> {
        s.points
            .iter()
            .map(|&(x, y)| Some((self.x_scale.forward(x)?, self.y_scale.forward(y)?)))
            .collect()
    }

    fn range(&self, fixed: Option<(f64, f64)>, scale: Scale, vals: &[f64]) -> (f64, f64) {
        if let Some((a, b)) = fixed {
            if let (Some(a), Some(b)) = (scale.forward(a), scale.forward(b)) {
                if b > a {
                    return (a, b);
                }
            }
        }
        let (lo, hi) = vals
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
        if lo > hi {
            return (0.0, 1.0);
        }
        padded(lo, hi, 0.05)
    }

    /// Renders the plot on a `width × height` white canvas (each at least 120 pixels).
    ///
    /// Text scale grows with the picture (1 below 480 pixels, 2 from 480 × 480 up). Ticks: nice 1–2–5 steps on
    /// linear axes; decades labelled 10ⁿ with unlabelled 2…9 minor ticks on log axes. The
    /// legend goes into the corner of the plot area that covers the fewest data points.
    /// Without any drawable point the axes are drawn with the message "no data".
    pub fn render(&self, width: u32, height: u32) -> Canvas {
        let (w, h) = (width.max(120), height.max(120));
        let s = (w.min(h) / 240).clamp(1, 4);
        let unit = f64::from(w.min(h)) / 450.0;
        let mut c = Canvas::new(w, h, Color::WHITE);
        let data: Vec<Vec<Option<(f64, f64)>>> =
            self.series.iter().map(|s| self.transformed(s)).collect();
        let xs: Vec<f64> = data.iter().flatten().flatten().map(|p| p.0).collect();
        let ys: Vec<f64> = data.iter().flatten().flatten().map(|p| p.1).collect();
        let xr = self.range(self.x_range, self.x_scale, &xs);
        let yr = self.range(self.y_range, self.y_scale, &ys);
        let glyph_h = f64::from(font::GLYPH_H * s);
        let cap = f64::from(font::CAP_H * s);
        let gap = f64::from(4 * s);
        let max_y_ticks = ((f64::from(h) / (glyph_h * 3.0)) as usize).clamp(2, 10);
        let yt = axis_ticks(self.y_scale, yr.0, yr.1, max_y_ticks);
        let ylw = yt
            .ticks
            .iter()
            .filter_map(|t| t.1.as_ref())
            .map(|l| label_width(l, s))
            .fold(0.0, f64::max);
        let title_h = if self.title.is_empty() {
            gap * 2.0
        } else {
            glyph_h * 2.2
        };
        let left = (gap * 2.0
            + ylw
            + gap
            + if self.y_label.is_empty() {
                0.0
            } else {
                cap + gap * 2.0
            })
        .round();
        let bottom_margin = gap * 2.0
            + cap * 1.5
            + if self.x_label.is_empty() {
                0.0
            } else {
                glyph_h + gap * 2.0
            };
        // Room on the right for the last x label to hang over the frame.
        let right_margin = (f64::from(font::text_width("0.000", s)) / 2.0 + gap).round();
        let frame_w = f64::from(w) - left - right_margin;
        let max_x_ticks =
            ((frame_w / (f64::from(font::text_width("0.000", s)) * 1.8)) as usize).clamp(2, 10);
        let xt = axis_ticks(self.x_scale, xr.0, xr.1, max_x_ticks);
        let fr = Frame {
            left: left + 0.5,
            top: title_h.round() + 0.5,
            right: (f64::from(w) - right_margin).round() + 0.5,
            bottom: (f64::from(h) - bottom_margin).round() + 0.5,
            x: xr,
            y: yr,
        };
        // Title.
        let mut ts = s;
        while ts > 1 && f64::from(font::text_width(&self.title, ts)) > f64::from(w) - 8.0 {
            ts -= 1;
        }
        c.text(
            f64::from(w) / 2.0,
            title_h / 2.0,
            &self.title,
            ts,
            Color::BLACK,
            HAlign::Center,
            VAlign::Middle,
        );
        // Grid and ticks.
        let tick_len = 5.0 * unit.max(1.0);
        for (t, l, major) in &yt.ticks {
            let (_, y) = fr.px(xr.0, *t);
            if *major {
                c.line(fr.left, y, fr.right, y, 1.0, Color::LIGHT_GREY);
            }
            let len = if *major { tick_len } else { tick_len * 0.6 };
            c.line(fr.left, y, fr.left + len, y, 1.0, Color::DARK_GREY);
            if let Some(l) = l {
                draw_label(&mut c, fr.left - gap, y, l, s, HAlign::Right);
            }
        }
        for (t, l, major) in &xt.ticks {
            let (x, _) = fr.px(*t, yr.0);
            if *major {
                c.line(x, fr.top, x, fr.bottom, 1.0, Color::LIGHT_GREY);
            }
            let len = if *major { tick_len } else { tick_len * 0.6 };
            c.line(x, fr.bottom, x, fr.bottom - len, 1.0, Color::DARK_GREY);
            if let Some(l) = l {
                draw_label(
                    &mut c,
                    x,
                    fr.bottom + gap + cap * 0.75,
                    l,
                    s,
                    HAlign::Center,
                );
            }
        }
        // Axis labels.
        if !self.x_label.is_empty() {
            c.text(
                (fr.left + fr.right) / 2.0,
                f64::from(h) - gap - glyph_h / 2.0,
                &self.x_label,
                s,
                Color::BLACK,
                HAlign::Center,
                VAlign::Middle,
            );
        }
        if !self.y_label.is_empty() {
            c.text_vertical(
                gap * 2.0 + cap / 2.0,
                (fr.top + fr.bottom) / 2.0,
                &self.y_label,
                s,
                Color::BLACK,
            );
        }
        // Data, clipped to the frame.
        c.set_clip(Some([
            fr.left as i64 + 1,
            fr.top as i64 + 1,
            fr.right as i64,
            fr.bottom as i64,
        ]));
        for r in &self.references {
            if let (Some(tx), Some(ty)) = (
                self.x_scale.forward(r.through.0),
                self.y_scale.forward(r.through.1),
            ) {
                if r.slope.is_finite() {
                    let a = fr.px(xr.0, ty + r.slope * (xr.0 - tx));
                    let b = fr.px(xr.1, ty + r.slope * (xr.1 - tx));
                    if a.1.abs() < 1e7 && b.1.abs() < 1e7 {
                        c.dashed_line(
                            a.0,
                            a.1,
                            b.0,
                            b.1,
                            1.5 * unit.max(1.0),
                            Color::GREY,
                            8.0 * unit,
                            5.0 * unit,
                        );
                    }
                }
            }
        }
        let lw = (2.0 * unit).max(1.0);
        let mr = (3.5 * unit).max(2.0);
        // cells: the closest spacing in x and in y over all cell series (one grid)
        let cell = {
            let px: Vec<(f64, f64)> = self
                .series
                .iter()
                .zip(&data)
                .filter(|(s, _)| s.style == SeriesStyle::Cells)
                .flat_map(|(_, p)| p.iter().flatten().map(|&(x, y)| fr.px(x, y)))
                .collect();
            let spacing = |mut v: Vec<f64>| {
                v.sort_by(f64::total_cmp);
                let d = v
                    .windows(2)
                    .map(|w| w[1] - w[0])
                    .filter(|d| *d > 0.5)
                    .fold(f64::INFINITY, f64::min);
                if d.is_finite() {
                    d
                } else {
                    12.0 * unit
                }
            };
            (
                spacing(px.iter().map(|p| p.0).collect()),
                spacing(px.iter().map(|p| p.1).collect()),
            )
        };
        for (i, (ser, pts)) in self.series.iter().zip(&data).enumerate() {
            let col = ser.color.unwrap_or_else(|| palette(i));
            if matches!(ser.style, SeriesStyle::Line | SeriesStyle::LineMarkers) {
                for run in pts.split(|p| p.is_none()) {
                    let px: Vec<(f64, f64)> =
                        run.iter().flatten().map(|&(x, y)| fr.px(x, y)).collect();
                    if px.len() >= 2 {
                        c.polyline(&px, lw, col);
                    }
                }
            }
            if ser.style == SeriesStyle::Cells {
                let px: Vec<(f64, f64)> = pts.iter().flatten().map(|&(x, y)| fr.px(x, y)).collect();
                let (cw, ch) = cell;
                for (x, y) in px {
                    c.fill_rect(x - cw / 2.0, y - ch / 2.0, x + cw / 2.0, y + ch / 2.0, col);
                }
                continue;
            }
            if matches!(ser.style, SeriesStyle::Markers | SeriesStyle::LineMarkers)
                || pts.iter().flatten().count() == 1
            {
                for &(x, y) in pts.iter().flatten() {
                    let (x, y) = fr.px(x, y);
                    c.fill_circle(x, y, mr + 1.0, Color::WHITE);
                    c.fill_circle(x, y, mr, col);
                }
            }
        }
        c.set_clip(None);
        c.stroke_rect(fr.left, fr.top, fr.right, fr.bottom, 1.0, Color::DARK_GREY);
        if xs.is_empty() {
            c.text(
                (fr.left + fr.right) / 2.0,
                (fr.top + fr.bottom) / 2.0,
                "no data",
                s,
                Color::GREY,
                HAlign::Center,
                VAlign::Middle,
            );
        }
        self.legend(&mut c, &fr, &data, s, unit);
        c
    }

    fn legend(
        &self,
        c: &mut Canvas,
        fr: &Frame,
        data: &[Vec<Option<(f64, f64)>>],
        s: u32,
        unit: f64,
    ) {
        let mut entries: Vec<(String, Color, Option<SeriesStyle>)> = self
            .series
            .iter()
            .enumerate()
            .filter(|(_, ser)| !ser.label.is_empty())
            .map(|(i, ser)| {
                (
                    ser.label.clone(),
                    ser.color.unwrap_or_else(|| palette(i)),
                    Some(ser.style),
                )
            })
            .collect();
        entries.extend(
            self.references
                .iter()
                .filter(|r| !r.label.is_empty())
                .map(|r| (r.label.clone(), Color::GREY, None)),
        );
        if entries.is_empty() {
            return;
        }
        let glyph_h = f64::from(font::GLYPH_H * s);
        let row_h = glyph_h * 1.35;
        let pad = f64::from(5 * s);
        let sample_w = 26.0 * unit.max(1.0);
        let text_w = entries
            .iter()
            .map(|e| f64::from(font::text_width(&e.0, s)))
            .fold(0.0, f64::max);
        let bw = pad * 3.0 + sample_w + text_w;
        let bh = pad * 1.5 + row_h * entries.len() as f64;
        let inset = 8.0 * unit.max(1.0);
        let corners = [
            (fr.right - inset - bw, fr.top + inset),
            (fr.left + inset, fr.top + inset),
            (fr.right - inset - bw, fr.bottom - inset - bh),
            (fr.left + inset, fr.bottom - inset - bh),
        ];
        // Count data points (and line samples) under each candidate box.
        let mut best = corners[0];
        let mut best_n = usize::MAX;
        for &(x0, y0) in &corners {
            let mut n = 0;
            for pts in data {
                let px: Vec<(f64, f64)> = pts.iter().flatten().map(|&(x, y)| fr.px(x, y)).collect();
                for w in px.windows(2) {
                    for k in 0..=8 {
                        let t = f64::from(k) / 8.0;
                        let (x, y) = (
                            w[0].0 + (w[1].0 - w[0].0) * t,
                            w[0].1 + (w[1].1 - w[0].1) * t,
                        );
                        if x >= x0 && x <= x0 + bw && y >= y0 && y <= y0 + bh {
                            n += 1;
                        }
                    }
                }
                n += px
                    .iter()
                    .filter(|p| p.0 >= x0 && p.0 <= x0 + bw && p.1 >= y0 && p.1 <= y0 + bh)
                    .count()
                    * 4;
            }
            if n < best_n {
                best_n = n;
                best = (x0, y0);
            }
        }
        let (x0, y0) = (best.0.round() + 0.5, best.1.round() + 0.5);
        c.fill_rect(x0, y0, x0 + bw, y0 + bh, Color::rgba(255, 255, 255, 235));
        c.stroke_rect(x0, y0, x0 + bw, y0 + bh, 1.0, Color::rgb(170, 170, 170));
        let lw = (2.0 * unit).max(1.0);
        let mr = (3.5 * unit).max(2.0);
        for (k, (label, col, style)) in entries.iter().enumerate() {
            let y = y0 + pad * 0.75 + row_h * (k as f64 + 0.5);
            let (xa, xb) = (x0 + pad, x0 + pad + sample_w);
            match style {
                None => c.dashed_line(
                    xa,
                    y,
                    xb,
                    y,
                    1.5 * unit.max(1.0),
                    *col,
                    6.0 * unit,
                    4.0 * unit,
                ),
                Some(st) => {
                    if matches!(st, SeriesStyle::Line | SeriesStyle::LineMarkers) {
                        c.line(xa, y, xb, y, lw, *col);
                    }
                    if matches!(st, SeriesStyle::Markers | SeriesStyle::LineMarkers) {
                        c.fill_circle((xa + xb) / 2.0, y, mr, *col);
                    }
                    if *st == SeriesStyle::Cells {
                        let m = (xa + xb) / 2.0;
                        c.fill_rect(m - 2.0 * mr, y - 1.5 * mr, m + 2.0 * mr, y + 1.5 * mr, *col);
                    }
                }
            }
            c.text(
                xb + pad,
                y,
                label,
                s,
                Color::BLACK,
                HAlign::Left,
                VAlign::Middle,
            );
        }
    }

    /// The data value at the left, right, bottom and top edges of the plot area (for tests
    /// and annotations), in data units.
    pub fn data_ranges(&self) -> ((f64, f64), (f64, f64)) {
        let data: Vec<Vec<Option<(f64, f64)>>> =
            self.series.iter().map(|s| self.transformed(s)).collect();
        let xs: Vec<f64> = data.iter().flatten().flatten().map(|p| p.0).collect();
        let ys: Vec<f64> = data.iter().flatten().flatten().map(|p| p.1).collect();
        let xr = self.range(self.x_range, self.x_scale, &xs);
        let yr = self.range(self.y_range, self.y_scale, &ys);
        (
            (self.x_scale.inverse(xr.0), self.x_scale.inverse(xr.1)),
            (self.y_scale.inverse(yr.0), self.y_scale.inverse(yr.1)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(c: &Canvas, f: impl Fn(Color) -> bool) -> usize {
        let mut n = 0;
        for y in 0..c.height() {
            for x in 0..c.width() {
                if f(c.pixel(x, y).unwrap()) {
                    n += 1;
                }
            }
        }
        n
    }

    #[test]
    fn series_colour_appears() {
        let red = Color::rgb(230, 0, 0);
        let p = Plot::new("t").x_label("x").y_label("y").add_series(Series {
            label: "data".into(),
            points: (0..20).map(|i| (f64::from(i), f64::from(i * i))).collect(),
            style: SeriesStyle::LineMarkers,
            color: Some(red),
        });
        let c = p.render(400, 300);
        assert_eq!((c.width(), c.height()), (400, 300));
        assert!(count(&c, |p| p == red) > 100);
    }

    #[test]
    fn log_axes_skip_nonpositive_and_range_fits() {
        let p = Plot::new("log")
            .log_log()
            .markers("m", vec![(1e-3, 1e-6), (1.0, 1.0), (0.0, 5.0), (-1.0, 2.0)])
            .reference("slope 2", (1.0, 1.0), 2.0);
        let ((x0, x1), (y0, y1)) = p.data_ranges();
        assert!(x0 < 1e-3 && x0 > 1e-4 && x1 > 1.0 && x1 < 10.0);
        assert!(y0 < 1e-6 && y1 > 1.0);
        let _ = p.render(500, 400);
    }

    #[test]
    fn reference_line_and_legend_avoid_the_data() {
        // Data rising to the top right: the legend must not go there.
        let pts: Vec<(f64, f64)> = (1..=20).map(|i| (f64::from(i), f64::from(i))).collect();
        let p = Plot::new("")
            .line("diag", pts)
            .reference("flat", (1.0, 10.0), 0.0);
        let c = p.render(400, 300);
        // The legend box has a light grey frame (170, 170, 170); find it.
        let grey = Color::rgb(170, 170, 170);
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for y in 0..c.height() {
            for x in 0..c.width() {
                if c.pixel(x, y) == Some(grey) {
                    xs.push(x);
                    ys.push(y);
                }
            }
        }
        assert!(!xs.is_empty());
        let cx = xs.iter().sum::<u32>() as f64 / xs.len() as f64;
        let cy = ys.iter().sum::<u32>() as f64 / ys.len() as f64;
        // Top-left or bottom-right, never on the diagonal's ends.
        let top_left = cx < 200.0 && cy < 150.0;
        let bottom_right = cx > 200.0 && cy > 150.0;
        assert!(top_left || bottom_right, "legend at ({cx}, {cy})");
        // The horizontal guide at y = 10 is drawn in grey somewhere in the middle row band.
        let greyish = |p: Color| p.r == p.g && p.g == p.b && p.r > 90 && p.r < 215;
        let any_ref = (0..c.height()).any(|y| {
            (150..250)
                .filter(|&x| c.pixel(x, y).is_some_and(greyish))
                .count()
                > 20
        });
        assert!(any_ref);
    }

    #[test]
    fn empty_plot_does_not_panic() {
        let c = Plot::new("empty").render(0, 0);
        assert!(c.width() >= 120);
        let c = Plot::new("nan")
            .log_log()
            .line("x", vec![(f64::NAN, 1.0), (-1.0, -1.0)])
            .render(300, 200);
        assert!(c.height() == 200);
        let _ = Plot::new("one")
            .line("x", vec![(1.0, 1.0)])
            .x_range(2.0, 1.0)
            .render(300, 200);
    }
}
