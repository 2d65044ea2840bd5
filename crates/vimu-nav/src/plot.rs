//! Small self-written SVG line charts: error time series, CDFs and trajectories. No plotting
//! dependency: a chart is a few hundred lines of SVG text.

use std::fmt::Write;

/// One line of a chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

impl Series {
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points,
        }
    }
}

const COLORS: [&str; 8] = [
    "#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// A "nice" tick step for a range.
fn tick_step(span: f64) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    }
}

fn bounds(series: &[Series]) -> (f64, f64, f64, f64) {
    let mut b = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &(x, y) in &s.points {
            if x.is_finite() && y.is_finite() {
                b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
            }
        }
    }
    if !b.0.is_finite() {
        return (0.0, 1.0, 0.0, 1.0);
    }
    if b.1 <= b.0 {
        b.1 = b.0 + 1.0;
    }
    if b.3 <= b.2 {
        b.3 = b.2 + 1.0;
    }
    b
}

/// An SVG line chart. `equal_axes` keeps metres square (trajectories). Lines are thinned to
/// at most 4000 points each, so that an hour at the IMU rate stays a small file.
pub fn line_chart(title: &str, xlabel: &str, ylabel: &str, series: &[Series], equal_axes: bool) -> String {
    let (w, h) = (900.0, 420.0);
    let (ml, mr, mt, mb) = (70.0, 170.0, 30.0, 45.0);
    let (pw, ph) = (w - ml - mr, h - mt - mb);
    let (mut x0, mut x1, mut y0, mut y1) = bounds(series);
    if equal_axes {
        let sx = (x1 - x0) / pw;
        let sy = (y1 - y0) / ph;
        let s = sx.max(sy);
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        x0 = cx - s * pw / 2.0;
        x1 = cx + s * pw / 2.0;
        y0 = cy - s * ph / 2.0;
        y1 = cy + s * ph / 2.0;
    } else {
        let pad = 0.05 * (y1 - y0);
        y0 -= pad;
        y1 += pad;
    }
    let px = |x: f64| ml + (x - x0) / (x1 - x0) * pw;
    let py = |y: f64| mt + ph - (y - y0) / (y1 - y0) * ph;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="{}" y="18" text-anchor="middle" font-size="14">{}</text>"#,
        ml + pw / 2.0,
        esc(title)
    );
    let (sx, sy) = (tick_step(x1 - x0), tick_step(y1 - y0));
    let mut t = (x0 / sx).ceil() * sx;
    while t <= x1 + 1e-9 * sx {
        let _ = write!(
            s,
            r##"<line x1="{0:.1}" y1="{1}" x2="{0:.1}" y2="{2}" stroke="#ddd"/><text x="{0:.1}" y="{3}" text-anchor="middle">{4}</text>"##,
            px(t),
            mt,
            mt + ph,
            mt + ph + 15.0,
            fmt_tick(t, sx)
        );
        t += sx;
    }
    let mut t = (y0 / sy).ceil() * sy;
    while t <= y1 + 1e-9 * sy {
        let _ = write!(
            s,
            r##"<line x1="{1}" y1="{0:.1}" x2="{2}" y2="{0:.1}" stroke="#ddd"/><text x="{3}" y="{4:.1}" text-anchor="end">{5}</text>"##,
            py(t),
            ml,
            ml + pw,
            ml - 5.0,
            py(t) + 4.0,
            fmt_tick(t, sy)
        );
        t += sy;
    }
    let _ = write!(
        s,
        r#"<rect x="{ml}" y="{mt}" width="{pw}" height="{ph}" fill="none" stroke="black"/><text x="{}" y="{}" text-anchor="middle">{}</text><text transform="translate(16,{}) rotate(-90)" text-anchor="middle">{}</text>"#,
        ml + pw / 2.0,
        h - 8.0,
        esc(xlabel),
        mt + ph / 2.0,
        esc(ylabel)
    );
    for (i, se) in series.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        let step = se.points.len().div_ceil(4000).max(1);
        let mut d = String::new();
        for (k, &(x, y)) in se.points.iter().step_by(step).enumerate() {
            if x.is_finite() && y.is_finite() {
                let _ = write!(d, "{}{:.1},{:.1} ", if k == 0 { "M" } else { "L" }, px(x), py(y));
            }
        }
        let _ = write!(
            s,
            r#"<path d="{d}" fill="none" stroke="{c}" stroke-width="1.2"/><line x1="{0}" y1="{1}" x2="{2}" y2="{1}" stroke="{c}" stroke-width="2"/><text x="{3}" y="{4}">{5}</text>"#,
            ml + pw + 10.0,
            mt + 10.0 + 18.0 * i as f64,
            ml + pw + 30.0,
            ml + pw + 35.0,
            mt + 14.0 + 18.0 * i as f64,
            esc(&se.name)
        );
    }
    s.push_str("</svg>\n");
    s
}

fn fmt_tick(v: f64, step: f64) -> String {
    let digits = (-step.log10().floor()).max(0.0) as usize;
    format!("{v:.digits$}")
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Empirical CDF points of sorted values.
pub fn cdf_points(sorted: &[f64]) -> Vec<(f64, f64)> {
    let n = sorted.len() as f64;
    sorted
        .iter()
        .enumerate()
        .map(|(i, &x)| (x, (i + 1) as f64 / n))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chart_is_wellformed_svg_with_every_series() {
        let a = Series::new("a<b", (0..10).map(|k| (k as f64, (k * k) as f64)).collect());
        let b = Series::new("flat", vec![(0.0, 1.0), (9.0, 1.0)]);
        let svg = line_chart("t", "x", "y", &[a, b], false);
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches("<path").count(), 2);
        assert!(svg.contains("a&lt;b"));
        // Ticks on the y range 0..81 step 20.
        assert!(svg.contains(">80<"), "{svg}");
        let c = cdf_points(&[1.0, 2.0, 4.0, 8.0]);
        assert_eq!(c[3], (8.0, 1.0));
        assert_eq!(c[0], (1.0, 0.25));
    }

    #[test]
    fn tick_steps_are_round() {
        assert_eq!(tick_step(10.0), 2.0);
        assert_eq!(tick_step(0.3), 0.05);
        assert_eq!(tick_step(1000.0), 200.0);
    }
}
