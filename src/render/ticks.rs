//! Tick selection and number formatting shared by plots and colour bars.

/// A tick label: a mantissa and, for powers of ten on logarithmic axes, an exponent drawn
/// as a superscript (`10` with exponent `-3` for 10⁻³).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TickLabel {
    /// The main text ("0.25", "10").
    pub text: String,
    /// The superscript exponent, if any.
    pub exponent: Option<String>,
}

impl TickLabel {
    fn plain(text: String) -> TickLabel {
        TickLabel {
            text,
            exponent: None,
        }
    }
}

/// A "nice" step (1, 2 or 5 times a power of ten) giving at most about `max_ticks` ticks
/// over `span` (> 0).
pub fn nice_step(span: f64, max_ticks: usize) -> f64 {
    let raw = span / max_ticks.max(1) as f64;
    if raw.is_nan() || raw <= 0.0 || !raw.is_finite() {
        return 1.0;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let n = raw / mag;
    let m = if n <= 1.0 {
        1.0
    } else if n <= 2.0 {
        2.0
    } else if n <= 5.0 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// Multiples of a nice step inside `[lo, hi]` (at most about `max_ticks` of them) and the
/// step. An empty or degenerate range gives its single value.
pub fn nice_ticks(lo: f64, hi: f64, max_ticks: usize) -> (Vec<f64>, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (Vec::new(), 1.0);
    }
    let (lo, hi) = (lo.min(hi), lo.max(hi));
    if hi - lo <= f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) {
        return (vec![lo], 1.0);
    }
    let step = nice_step(hi - lo, max_ticks);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let ticks = (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            if v.abs() < step * 1e-9 {
                0.0
            } else {
                v
            }
        })
        .collect();
    (ticks, step)
}

/// Formats `v` for a tick series with spacing `step`: just enough decimals to tell ticks
/// apart, scientific notation (`1.5e-4`) for very large or small magnitudes, never `-0`.
pub fn format_tick(v: f64, step: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        // Significant digits from the step relative to the value.
        let digits = if step > 0.0 && step.is_finite() {
            ((a.log10().floor() - step.log10().floor()).max(0.0) as usize).min(6)
        } else {
            2
        };
        let s = format!("{v:.digits$e}");
        return tidy_exponent(&s);
    }
    let decimals = if step > 0.0 && step.is_finite() {
        let d = -(step.log10() + 1e-9).floor();
        d.clamp(0.0, 10.0) as usize
    } else {
        3
    };
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        s
    }
}

/// Formats a value on its own (legends, titles): 4 significant digits.
pub fn format_value(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return tidy_exponent(&format!("{v:.3e}"));
    }
    let decimals = (3 - a.log10().floor() as i64).clamp(0, 6) as usize;
    format!("{v:.decimals$}")
}

fn tidy_exponent(s: &str) -> String {
    // Rust prints 1.5e-4 already; strip a trailing ".0" mantissa like "2.0e3" -> "2e3".
    match s.split_once('e') {
        Some((m, e)) => {
            let m = if m.contains('.') {
                m.trim_end_matches('0').trim_end_matches('.')
            } else {
                m
            };
            format!("{m}e{e}")
        }
        None => s.to_string(),
    }
}

/// Ticks of a logarithmic axis over `[lo, hi]` (both > 0): `(value, label, major)`.
///
/// Whole decades are major ticks labelled 10ⁿ (every k-th decade when there are many);
/// with at most 6 decades the 2…9 multiples are added as unlabelled minor ticks. A range
/// narrower than two decades is labelled at nice linear values instead.
pub fn log_ticks(lo: f64, hi: f64, max_ticks: usize) -> Vec<(f64, Option<TickLabel>, bool)> {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Vec::new();
    }
    let (l0, l1) = (lo.log10(), hi.log10());
    let d0 = (l0 - 1e-9).ceil() as i64;
    let d1 = (l1 + 1e-9).floor() as i64;
    let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
    let mut out = Vec::new();
    if d1 - d0 < 1 {
        // Less than two whole decades inside: nice linear ticks in value.
        let (ticks, step) = nice_ticks(lo, hi, max_ticks);
        let mut ticks: Vec<f64> = ticks.into_iter().filter(|&v| v > 0.0).collect();
        if ticks.len() < 2 {
            // Very narrow relative to its magnitude: use finer steps.
            let (t2, s2) = nice_ticks(lo, hi, max_ticks * 2);
            ticks = t2.into_iter().filter(|&v| v > 0.0).collect();
            for v in ticks {
                out.push((v, Some(TickLabel::plain(format_tick(v, s2))), true));
            }
            return out;
        }
        for v in ticks {
            out.push((v, Some(TickLabel::plain(format_tick(v, step))), true));
        }
        return out;
    }
    let n = (d1 - d0 + 1) as usize;
    // Two or three decades of moderate magnitude: plain labels at 1, 2 and 5 × 10ⁿ read
    // better than two lonely powers of ten.
    let plain = n <= 2 && lo >= 1e-4 && hi <= 1e5 && 3 * (n + 1) <= max_ticks.max(1) * 2;
    if plain {
        for d in (d0 - 1)..=d1 {
            let base = 10f64.powi(d as i32);
            for m in 1..10 {
                let v = base * f64::from(m);
                if inside(v) {
                    let label = matches!(m, 1 | 2 | 5).then(|| TickLabel::plain(format_tick(v, v)));
                    out.push((v, label, m == 1));
                }
            }
        }
        return out;
    }
    let every = n.div_ceil(max_ticks.max(1)).max(1) as i64;
    let minor = d1 - d0 <= 6;
    for d in (d0 - 1)..=d1 {
        let base = 10f64.powi(d as i32);
        if d >= d0 && inside(base) {
            let label = (d.rem_euclid(every) == 0).then(|| TickLabel {
                text: "10".into(),
                exponent: Some(d.to_string()),
            });
            out.push((base, label, true));
        }
        if minor {
            for m in 2..10 {
                let v = base * f64::from(m);
                if inside(v) {
                    out.push((v, None, false));
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_linear_ticks() {
        let (t, s) = nice_ticks(0.0, 1.0, 5);
        assert_eq!(s, 0.2);
        assert_eq!(t.len(), 6);
        assert_eq!(format_tick(t[1], s), "0.2");
        let (t, s) = nice_ticks(-3.7, 12.2, 6);
        assert_eq!(s, 5.0);
        assert_eq!(t, vec![0.0, 5.0, 10.0]);
        let (t, _) = nice_ticks(2.0, 2.0, 5);
        assert_eq!(t, vec![2.0]);
        assert!(nice_ticks(f64::NAN, 1.0, 5).0.is_empty());
    }

    #[test]
    fn tick_formatting() {
        assert_eq!(format_tick(-0.0, 0.1), "0");
        assert_eq!(format_tick(2.5, 0.5), "2.5");
        assert_eq!(format_tick(40.0, 20.0), "40");
        assert_eq!(format_tick(1.5e-4, 5e-5), "1.5e-4");
        assert_eq!(format_tick(2e6, 1e6), "2e6");
        assert_eq!(format_value(45.1234), "45.12");
    }

    #[test]
    fn log_axis_ticks() {
        let t = log_ticks(1e-3, 1e2, 8);
        let majors: Vec<_> = t.iter().filter(|x| x.2).collect();
        assert_eq!(majors.len(), 6);
        assert_eq!(
            majors[0].1.as_ref().unwrap().exponent.as_deref(),
            Some("-3")
        );
        assert!(t.iter().any(|x| !x.2 && (x.0 - 0.002).abs() < 1e-12));
        // Narrow range: linear-looking labels.
        let t = log_ticks(2.0, 9.0, 5);
        assert!(t
            .iter()
            .all(|x| x.1.as_ref().is_some_and(|l| l.exponent.is_none())));
        assert!(log_ticks(-1.0, 1.0, 5).is_empty());
        // Two decades: plain 1-2-5 labels.
        let t = log_ticks(1.5e-3, 0.25, 8);
        let labels: Vec<String> = t
            .iter()
            .filter_map(|x| x.1.as_ref().map(|l| l.text.clone()))
            .collect();
        assert_eq!(
            labels,
            ["0.002", "0.005", "0.01", "0.02", "0.05", "0.1", "0.2"]
        );
        // Many decades: only every other labelled.
        let t = log_ticks(1e-12, 1e12, 8);
        let labelled = t.iter().filter(|x| x.1.is_some()).count();
        assert!(labelled <= 9, "{labelled}");
    }
}
