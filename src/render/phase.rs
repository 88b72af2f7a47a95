//! The phase diagram of a grid sweep (the paper's Fig. 2): the (a, v) plane with each grid
//! point's cell coloured by the class of its lowest valid state (docs/conventions.md §9),
//! and the phase boundaries located by bisection drawn over it — those of other fields
//! too, each in its own colour, as the paper's Fig. 2b draws e = ±10 over e = 0.

use super::plot::{Plot, Series, SeriesStyle};
use super::{Canvas, Color};
use serde_json::Value;

/// The colour of a class: the paper's green for single contacts (ring, band, cap), pink
/// for self-contact, grey without contact, orange for a non-axisymmetric lowest state
/// (method (ii)); combinations in between.
pub fn class_color(class: &str) -> Color {
    match class {
        "free" => Color::rgb(215, 215, 215),
        "ring" => Color::rgb(120, 190, 110),
        "band" => Color::rgb(70, 150, 80),
        "cap" => Color::rgb(160, 215, 120),
        "self" => Color::rgb(235, 150, 190),
        "nonaxisymmetric" => Color::rgb(240, 175, 70),
        "-" => Color::rgb(110, 110, 110),
        _ => Color::rgb(90, 170, 170),
    }
}

/// Colours of boundary sets, in order (black first: the field of the regions).
const BOUNDARY_COLORS: [Color; 4] = [
    Color::rgb(0, 0, 0),
    Color::rgb(200, 40, 40),
    Color::rgb(40, 70, 200),
    Color::rgb(150, 90, 0),
];

/// The boundary points (a, v) of one class pair joined into polylines: greedily to the
/// nearest remaining point, a new line where that is farther than `max_step`.
fn chains(mut pts: Vec<(f64, f64)>, max_step: f64) -> Vec<Vec<(f64, f64)>> {
    pts.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    while !pts.is_empty() {
        let mut line = vec![pts.remove(0)];
        loop {
            let last = *line.last().unwrap();
            let next = pts
                .iter()
                .enumerate()
                .map(|(i, p)| (i, (p.0 - last.0).hypot(p.1 - last.1)))
                .min_by(|x, y| x.1.total_cmp(&y.1));
            match next {
                Some((i, d)) if d <= max_step => line.push(pts.remove(i)),
                _ => break,
            }
        }
        out.push(line);
    }
    out
}

/// The diagram of `records` (the lines of a sweep file, branch 0 of each point, at the
/// field `field`) with boundary sets `(label, boundary points as JSON)`, the first drawn
/// in black; `spacing` the grid step (boundary points farther apart than 1.5 steps are
/// not joined).
pub fn render_phase_diagram(
    title: &str,
    records: &[Value],
    field: f64,
    boundaries: &[(String, Vec<Value>)],
    spacing: f64,
    width: u32,
    height: u32,
) -> Canvas {
    let mut by_class: std::collections::BTreeMap<String, Vec<(f64, f64)>> = Default::default();
    for r in records {
        if r["branch"].as_u64() != Some(0) || r["field"].as_f64().is_none() {
            continue;
        }
        // the grid point's own (a, v): a failed solve reports where it stopped
        let Some(p) = grid_values(r) else { continue };
        if (p[2] - field).abs() > 1e-9 {
            continue;
        }
        let class = r["class"].as_str().unwrap_or("-").to_string();
        by_class.entry(class).or_default().push((p[0], p[1]));
    }
    let mut plot = Plot::new(title)
        .x_label("reduced area a")
        .y_label("reduced volume v");
    let order = [
        "free",
        "ring",
        "band",
        "cap",
        "self",
        "nonaxisymmetric",
        "-",
    ];
    let mut classes: Vec<&String> = by_class.keys().collect();
    classes.sort_by_key(|c| order.iter().position(|o| o == c).unwrap_or(4));
    for c in classes {
        let label = if c == "-" {
            "no valid state"
        } else {
            c.as_str()
        };
        plot = plot.add_series(Series {
            label: label.to_string(),
            points: by_class[c].clone(),
            style: SeriesStyle::Cells,
            color: Some(class_color(c)),
        });
    }
    for (i, (label, pts)) in boundaries.iter().enumerate() {
        let color = BOUNDARY_COLORS[i % BOUNDARY_COLORS.len()];
        let mut groups: std::collections::BTreeMap<String, Vec<(f64, f64)>> = Default::default();
        for b in pts {
            let (Some(a), Some(v)) = (b["at"][0].as_f64(), b["at"][1].as_f64()) else {
                continue;
            };
            let key = format!("{}|{}", b["classes"][0], b["classes"][1]);
            groups.entry(key).or_default().push((a, v));
        }
        let mut first = true;
        for (_, g) in groups {
            for line in chains(g, 1.5 * spacing * std::f64::consts::SQRT_2) {
                plot = plot.add_series(Series {
                    label: if first { label.clone() } else { String::new() },
                    points: line,
                    style: SeriesStyle::LineMarkers,
                    color: Some(color),
                });
                first = false;
            }
        }
    }
    plot.render(width, height)
}

/// The grid point (a, v, e) of a record, from its `sweep_grid` signature and `grid_index`.
pub fn grid_values(r: &Value) -> Option<[f64; 3]> {
    let g = crate::sweep::grid_of(r["sweep_grid"].as_str()?).ok()?;
    let at = r["grid_index"].as_array()?;
    let i = |k: usize| at.get(k).and_then(Value::as_u64).map(|x| x as usize);
    let (ia, iv, ie) = (i(0)?, i(1)?, i(2)?);
    Some([
        *g.a.values.get(ia)?,
        *g.v.values.get(iv)?,
        *g.e.values.get(ie)?,
    ])
}
