//! Line figures: one or more panels in a grid, each with any number of labelled series, on
//! linear or logarithmic axes.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::ReportError;

/// Where Debian's fonts-dejavu-core puts the font.
pub const FONT_PATH: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

fn ensure_font() -> Result<(), ReportError> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let bytes = std::fs::read(FONT_PATH).map_err(|e| e.to_string())?;
        // plotters keeps fonts for the life of the program; the leak is one font, once.
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| "not a TrueType/OpenType font".to_string())
    })
    .clone()
    .map_err(|msg| ReportError::Font {
        path: FONT_PATH.into(),
        msg,
    })
}

#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Draw markers at the points as well as the line.
    pub markers: bool,
    /// Draw the points only, as dots (point clouds, cross-sections).
    pub scatter: bool,
    /// Palette slot; by default the series' position in its panel.
    pub colour: Option<usize>,
    /// A vertical bar `(low, high)` at each point (confidence intervals), or none.
    pub bars: Vec<(f64, f64)>,
    /// A thin dashed line (a model's terms beside the model): it does not widen the panel's
    /// axes, and only its part inside them is drawn.
    pub dashed: bool,
}

impl Series {
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            label: label.into(),
            points,
            markers: false,
            scatter: false,
            colour: None,
            bars: Vec::new(),
            dashed: false,
        }
    }
    /// Dots without a line.
    pub fn scatter(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            scatter: true,
            ..Series::line(label, points)
        }
    }
    /// Points with a vertical bar `(low, high)` each (one per point).
    pub fn with_bars(mut self, bars: Vec<(f64, f64)>) -> Self {
        self.bars = bars;
        self
    }
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
    pub fn with_markers(mut self) -> Self {
        self.markers = true;
        self
    }
    /// Draw in palette slot `i` (0 red, 1 green, 2 amber, 3 blue, ...), so that a class keeps
    /// its colour whatever order the series are drawn in.
    pub fn with_colour(mut self, i: usize) -> Self {
        self.colour = Some(i);
        self
    }
    /// At most `max` points, evenly picked, the last kept (an hour at the IMU rate stays a
    /// small file and draws in a moment).
    pub fn thinned(mut self, max: usize) -> Self {
        let n = self.points.len();
        let thin = Thinning::new(n, max);
        if thin.step > 1 {
            let last = self.points[n - 1];
            self.points = self.points.iter().step_by(thin.step).copied().collect();
            thin.close(&mut self.points, last);
        }
        self
    }
}

/// Which of `n` points [`Series::thinned`] keeps, for points that come one at a time (read
/// back from a file) and are never all held: every `step`-th from the first, then the last.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Thinning {
    pub step: usize,
}

impl Thinning {
    pub fn new(n: usize, max: usize) -> Self {
        Thinning {
            step: if max >= 2 && n > max {
                n.div_ceil(max - 1)
            } else {
                1
            },
        }
    }

    /// Whether the point of index `i` is kept (the last one aside: [`Thinning::close`]).
    pub fn keeps(&self, i: usize) -> bool {
        i.is_multiple_of(self.step)
    }

    /// Appends the last point where the kept ones do not end with it.
    pub fn close<T: PartialEq>(&self, kept: &mut Vec<T>, last: T) {
        if kept.last() != Some(&last) {
            kept.push(last);
        }
    }
}

/// The points of `Series::line(_, cdf(sorted)).thinned(max)` without the CDF's copy of every
/// value: `sorted` ascending (by `f64::total_cmp`).
pub fn cdf_thinned(sorted: &[f64], max: usize) -> Vec<(f64, f64)> {
    let a = sorted.partition_point(|x| !x.is_finite() && x.is_sign_negative());
    let b = a + sorted[a..].partition_point(|x| x.is_finite());
    cdf_points(b - a, max, |i| sorted[a + i])
}

/// The ranks (of `n` finite sorted values) whose points [`cdf_thinned`] keeps, ascending.
pub fn cdf_ranks(n: usize, max: usize) -> Vec<usize> {
    let thin = Thinning::new(n, max);
    let mut r: Vec<usize> = (0..n).step_by(thin.step).collect();
    // Points of different ranks differ in their fraction: the last is kept unless picked.
    if thin.step > 1 && r.last() != Some(&(n - 1)) {
        r.push(n - 1);
    }
    r
}

/// [`cdf_thinned`]'s points of `n` finite sorted values from the value at each rank of
/// [`cdf_ranks`] (values that are never all held at once).
pub fn cdf_points(n: usize, max: usize, mut value_at: impl FnMut(usize) -> f64) -> Vec<(f64, f64)> {
    cdf_ranks(n, max)
        .into_iter()
        .map(|i| (value_at(i), (i + 1) as f64 / n as f64))
        .collect()
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    /// One unit on the x axis as long as on the y axis (maps, trajectories).
    pub equal_axes: bool,
    pub series: Vec<Series>,
}

impl Panel {
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Default::default()
        }
    }
    pub fn log_log(mut self) -> Self {
        self.log_x = true;
        self.log_y = true;
        self
    }
    pub fn equal_axes(mut self) -> Self {
        self.equal_axes = true;
        self
    }
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Points as drawn: log axes are drawn as log10 of the values on a linear axis, and points
    /// that a log axis or a non-finite value cannot show are left out.
    fn drawn(&self, s: &Series) -> Vec<(f64, f64)> {
        let map = |v: f64, log: bool| if log { v.log10() } else { v };
        s.points
            .iter()
            .filter(|(x, y)| (!self.log_x || *x > 0.0) && (!self.log_y || *y > 0.0))
            .map(|&(x, y)| (map(x, self.log_x), map(y, self.log_y)))
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect()
    }

    /// The bars as drawn: `(x, low, high)` on the panel's axes, clipped to what a log axis
    /// can show.
    fn drawn_bars(&self, s: &Series) -> Vec<(f64, f64, f64)> {
        let map = |v: f64, log: bool| if log { v.log10() } else { v };
        s.points
            .iter()
            .zip(&s.bars)
            .filter(|((x, _), (lo, hi))| {
                (!self.log_x || *x > 0.0) && (!self.log_y || (*lo > 0.0 && *hi > 0.0))
            })
            .map(|(&(x, _), &(lo, hi))| (map(x, self.log_x), map(lo, self.log_y), map(hi, self.log_y)))
            .filter(|(x, lo, hi)| x.is_finite() && lo.is_finite() && hi.is_finite())
            .collect()
    }

    fn bounds(&self) -> ((f64, f64), (f64, f64)) {
        let mut xb = (f64::INFINITY, f64::NEG_INFINITY);
        let mut yb = xb;
        for s in self.series.iter().filter(|s| !s.dashed) {
            for (x, y) in self.drawn(s) {
                xb = (xb.0.min(x), xb.1.max(x));
                yb = (yb.0.min(y), yb.1.max(y));
            }
        }
        let widen = |(lo, hi): (f64, f64)| {
            if !lo.is_finite() {
                (0.0, 1.0)
            } else if hi - lo < 1e-12 * (1.0 + lo.abs()) {
                (
                    lo - 0.5 * (1.0 + lo.abs()) * 1e-3,
                    hi + 0.5 * (1.0 + hi.abs()) * 1e-3,
                )
            } else {
                let m = 0.03 * (hi - lo);
                (lo - m, hi + m)
            }
        };
        (widen(xb), widen(yb))
    }
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(0xd6, 0x27, 0x28), // red: raw low-cost data, by the paper's Fig. 3 convention
    RGBColor(0x2c, 0xa0, 0x2c), // green: reference
    RGBColor(0xe6, 0xa1, 0x00), // amber: virtual
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0x17, 0xbe, 0xcf),
    RGBColor(0x7f, 0x7f, 0x7f),
];

/// A grid of panels written as one PNG and one SVG.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    pub panels: Vec<Panel>,
    pub cols: usize,
    /// Size of one panel in pixels.
    pub panel_size: (u32, u32),
}

impl Figure {
    pub fn single(panel: Panel) -> Self {
        Figure {
            panels: vec![panel],
            cols: 1,
            panel_size: (900, 560),
        }
    }
    pub fn grid(panels: Vec<Panel>, cols: usize) -> Self {
        Figure {
            panels,
            cols: cols.max(1),
            panel_size: (640, 360),
        }
    }

    fn size(&self) -> (u32, u32) {
        let rows = self.panels.len().div_ceil(self.cols).max(1) as u32;
        (self.panel_size.0 * self.cols as u32, self.panel_size.1 * rows)
    }

    /// Writes `<stem>.png` and `<stem>.svg` (each drawn in memory and written atomically by
    /// vimu-io) and returns both paths.
    pub fn save(&self, stem: &Path) -> Result<(PathBuf, PathBuf), ReportError> {
        ensure_font()?;
        let png = stem.with_extension("png");
        let svg = stem.with_extension("svg");
        let (w, h) = self.size();
        let mut rgb = vec![0u8; 3 * w as usize * h as usize];
        self.render(
            BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area(),
            &png,
        )?;
        let mut svg_text = String::new();
        self.render(
            SVGBackend::with_string(&mut svg_text, (w, h)).into_drawing_area(),
            &svg,
        )?;
        let mut png_bytes = Vec::new();
        image::ImageEncoder::write_image(
            image::codecs::png::PngEncoder::new(&mut png_bytes),
            &rgb,
            w,
            h,
            image::ColorType::Rgb8,
        )
        .map_err(|e| ReportError::Draw {
            path: png.display().to_string(),
            msg: e.to_string(),
        })?;
        for (path, bytes) in [(&png, png_bytes.as_slice()), (&svg, svg_text.as_bytes())] {
            vimu_io::text::write_atomic(path, bytes)?;
        }
        Ok((png, svg))
    }

    fn render<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
        path: &Path,
    ) -> Result<(), ReportError> {
        let err = |e: &dyn std::fmt::Display| ReportError::Draw {
            path: path.display().to_string(),
            msg: e.to_string(),
        };
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let rows = self.panels.len().div_ceil(self.cols).max(1);
        let areas = root.split_evenly((rows, self.cols));
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            draw_panel(panel, area).map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
        Ok(())
    }
}

fn axis_label(v: f64, log: bool) -> String {
    if log {
        let p = 10f64.powf(v);
        if (v - v.round()).abs() < 1e-9 {
            format!("1e{}", v.round() as i64)
        } else {
            format!("{p:.2e}")
        }
    } else if v.abs() < 1e-12 {
        // A tick at zero lands a rounding error away from it.
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-2 {
        format!("{v:.1e}")
    } else {
        format!("{v:.3}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    }
}

/// A panel's layout in pixels: margin, the x and y label areas, and the caption's row (its
/// 20 px font with its spacing).
const MARGIN: u32 = 10;
const X_LABELS: u32 = 40;
const Y_LABELS: u32 = 70;
const CAPTION_ROW: u32 = 30;

/// Widens the shorter of two ranges about its centre so that both have the scale of a plot
/// area `w` × `h` pixels.
fn equalize((x0, x1): (f64, f64), (y0, y1): (f64, f64), w: f64, h: f64) -> ((f64, f64), (f64, f64)) {
    let (sx, sy) = ((x1 - x0) / w.max(1.0), (y1 - y0) / h.max(1.0));
    let s = sx.max(sy);
    let around = |lo: f64, hi: f64, px: f64| {
        let c = 0.5 * (lo + hi);
        (c - 0.5 * s * px, c + 0.5 * s * px)
    };
    (around(x0, x1, w), around(y0, y1, h))
}

fn draw_panel<DB: DrawingBackend>(
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let ((mut x0, mut x1), (mut y0, mut y1)) = panel.bounds();
    if panel.equal_axes {
        // The plot area: the panel less the margins, the label areas and the caption.
        let (w, h) = area.dim_in_pixel();
        let (pw, ph) = (
            f64::from(w) - f64::from(2 * MARGIN + Y_LABELS),
            f64::from(h) - f64::from(2 * MARGIN + X_LABELS + CAPTION_ROW),
        );
        ((x0, x1), (y0, y1)) = equalize((x0, x1), (y0, y1), pw, ph);
    }
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 20))
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let (lx, ly) = (panel.log_x, panel.log_y);
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_label_formatter(&|v| axis_label(*v, lx))
        .y_label_formatter(&|v| axis_label(*v, ly))
        .label_style(("sans-serif", 13))
        .draw()?;
    for (i, s) in panel.series.iter().enumerate() {
        let color = PALETTE[s.colour.unwrap_or(i) % PALETTE.len()];
        let mut pts = panel.drawn(s);
        if s.dashed {
            pts.retain(|&(x, y)| (x0..=x1).contains(&x) && (y0..=y1).contains(&y));
        }
        if !s.bars.is_empty() {
            chart.draw_series(panel.drawn_bars(s).into_iter().map(|(x, lo, hi)| {
                PathElement::new(vec![(x, lo.max(y0)), (x, hi.min(y1))], color.stroke_width(1))
            }))?;
        }
        let drawn = if s.scatter {
            let r = if s.bars.is_empty() { 1 } else { 3 };
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, r, color.filled())))?
        } else if s.dashed {
            chart.draw_series(DashedLineSeries::new(
                pts.iter().copied(),
                5,
                4,
                color.mix(0.7).stroke_width(1),
            ))?
        } else {
            chart.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?
        };
        // A series without a label (a model's terms) stays out of the legend.
        if !s.label.is_empty() {
            let scatter = s.scatter;
            drawn
                .label(s.label.as_str())
                .legend(move |(x, y)| -> DynElement<'static, DB, (i32, i32)> {
                    if scatter {
                        Circle::new((x + 9, y), 4, color.filled()).into_dyn()
                    } else {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)).into_dyn()
                    }
                });
        }
        if s.markers {
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
        }
    }
    if panel.series.iter().any(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()?;
    }
    Ok(())
}

/// Empirical CDF of `values` as (value, fraction ≤ value) steps; non-finite values are left out.
pub fn cdf(values: &[f64]) -> Vec<(f64, f64)> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    v.iter()
        .enumerate()
        .map(|(i, &x)| (x, (i + 1) as f64 / n))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinned_cdf_is_the_cdf_thinned() {
        let mut v: Vec<f64> = (0..10_007).map(|k| ((k * 7919) % 10_007) as f64 * 0.37).collect();
        v.extend([f64::NAN, f64::INFINITY, -f64::INFINITY, 2.0, 2.0]);
        let mut sorted = v.clone();
        sorted.sort_by(f64::total_cmp);
        for max in [1, 2, 3, 4000, 20_000] {
            let want = Series::line("", cdf(&v)).thinned(max).points;
            assert_eq!(cdf_thinned(&sorted, max), want, "max {max}");
        }
    }

    #[test]
    fn cdf_of_known_values() {
        assert_eq!(
            cdf(&[3.0, 1.0, f64::NAN, 2.0, 4.0]),
            vec![(1.0, 0.25), (2.0, 0.5), (3.0, 0.75), (4.0, 1.0)]
        );
        assert!(cdf(&[]).is_empty());
    }

    #[test]
    fn log_axes_drop_what_they_cannot_show() {
        let p = Panel::new("t", "x", "y")
            .log_log()
            .with(Series::line("a", vec![(0.0, 1.0), (10.0, 100.0), (100.0, -1.0)]));
        assert_eq!(p.drawn(&p.series[0]), vec![(1.0, 2.0)]);
        assert_eq!(axis_label(2.0, true), "1e2");
        assert_eq!(axis_label(0.25, false), "0.25");
        assert_eq!(axis_label(-2.2e-16, false), "0");
    }

    #[test]
    fn writes_png_and_svg_with_the_drawn_text() {
        let dir = std::env::temp_dir().join(format!("vimu-report-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let sine: Vec<(f64, f64)> = (0..200)
            .map(|k| (k as f64 * 0.05, (k as f64 * 0.05).sin()))
            .collect();
        let fig = Figure::grid(
            vec![
                Panel::new("sine", "t [s]", "y").with(Series::line("raw", sine.clone())),
                Panel::new("allan", "tau [s]", "adev")
                    .log_log()
                    .with(Series::line("ref", vec![(0.01, 1e-3), (100.0, 1e-5)]).with_markers()),
            ],
            2,
        );
        let (png, svg) = fig.save(&dir.join("fig")).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(
            text.starts_with("<svg") && text.contains("tau [s]") && text.contains("allan"),
            "{}",
            &text[..200]
        );
        assert!(!dir.join("fig.tmp.png").exists());
        if std::env::var_os("VIMU_KEEP_FIGURES").is_none() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }

    #[test]
    fn thinning_keeps_the_ends_and_at_most_the_asked_count() {
        let pts: Vec<(f64, f64)> = (0..10_001).map(|i| (i as f64, 0.0)).collect();
        let s = Series::line("x", pts).thinned(4000);
        assert!(s.points.len() <= 4000, "{}", s.points.len());
        assert_eq!(s.points.first(), Some(&(0.0, 0.0)));
        assert_eq!(s.points.last(), Some(&(10_000.0, 0.0)));
        let short = Series::line("x", vec![(0.0, 1.0), (1.0, 2.0)]).thinned(4000);
        assert_eq!(short.points.len(), 2);
    }

    #[test]
    fn equal_axes_give_both_the_same_scale_about_the_same_centres() {
        let ((x0, x1), (y0, y1)) = super::equalize((0.0, 100.0), (0.0, 10.0), 800.0, 400.0);
        assert!(((x1 - x0) / 800.0 - (y1 - y0) / 400.0).abs() < 1e-12);
        assert!((x0, x1) == (0.0, 100.0) && ((y0 + y1) / 2.0 - 5.0).abs() < 1e-12);
    }
}
