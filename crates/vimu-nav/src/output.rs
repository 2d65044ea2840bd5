//! A run's output folder, written as the solver makes its samples: `solution.csv` row by
//! row, the errors against truth and the outage errors as the solution passes each truth
//! epoch and each outage's last fix, and what the plots and statistics need spilled to
//! binary files in the folder, read back at the end and removed. A run therefore holds a
//! few samples, not its solution; the statistics hold one axis's errors at a time (the
//! percentile needs them sorted): 8 bytes per truth epoch.
//!
//! The numbers are those of the in-memory functions ([`crate::metrics::ErrorSeries`],
//! [`crate::metrics::outage_errors`], [`Series::thinned`]), computed from the same samples in
//! the same order.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use vimu_core::Geodetic;
use vimu_core::earth::enu_offset;
use vimu_io::sequence::stream::TruthStream;
use vimu_io::{GnssFix, TruthSample};
use vimu_report::{Figure, Panel, Series, Thinning};

use crate::NavError;
use crate::ekf::SampleSink;
use crate::metrics::{
    ErrorSeries, Stats, error_at, horizontal_error_at, interpolate, no_overlap, outage_fixes,
};
use crate::solution::{NavSample, SolutionWriter};
use crate::spill::Spill;

/// The rows [`Series::thinned`] would keep of all of a spill's rows, each mapped by `f`.
fn thinned<T: PartialEq + Copy>(s: &mut Spill, f: impl Fn(&[f64]) -> T) -> Result<Vec<T>, NavError> {
    let thin = Thinning::new(s.len(), MAX_POINTS);
    let (mut kept, mut last) = (Vec::new(), None);
    s.for_each(|i, row| {
        let p = f(row);
        if thin.keeps(i) {
            kept.push(p);
        }
        last = Some(p);
    })?;
    if let (Some(l), true) = (last, thin.step > 1) {
        thin.close(&mut kept, l);
    }
    Ok(kept)
}

fn io_err(path: &Path, e: std::io::Error) -> NavError {
    NavError::Io {
        path: path.to_path_buf(),
        what: e.to_string(),
    }
}

/// Truth samples in time order: a whole vector or a file read a block at a time.
pub enum TruthSource<'a> {
    Samples(&'a [TruthSample]),
    File(Box<TruthStream>),
}

/// The truth as the solution passes it: each epoch's error, and every epoch's point for the
/// trajectory plot.
struct TruthMerge<'a> {
    source: TruthSource<'a>,
    block: std::vec::IntoIter<TruthSample>,
    next: Option<TruthSample>,
    points: Spill,
    errors: Spill,
    sq: [f64; 6],
}

impl<'a> TruthMerge<'a> {
    /// The next truth epoch, reading the next block where one is used up.
    fn peek(&mut self) -> Result<Option<TruthSample>, NavError> {
        if self.next.is_none() {
            self.next = match &mut self.source {
                TruthSource::Samples(s) => s.split_first().map(|(x, rest)| {
                    *s = rest;
                    *x
                }),
                TruthSource::File(f) => loop {
                    if let Some(x) = self.block.next() {
                        break Some(x);
                    }
                    match f.next_block().map_err(NavError::Data)? {
                        Some(b) => self.block = b.into_iter(),
                        None => break None,
                    }
                },
            };
        }
        Ok(self.next)
    }
}

/// What a run's writer found beside the files.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Written {
    pub samples: usize,
    pub stats: Option<Stats>,
    /// `(start, end, horizontal error m)` at the end of each outage.
    pub outage_errors: Vec<(f64, f64, f64)>,
}

/// Writes `solution.csv`, `metrics.json` (with truth), `outages.csv` (with outages) and the
/// plots of one run into its folder from the samples pushed to it (at the output point).
pub struct RunWriter<'a> {
    out: PathBuf,
    /// Taken by [`RunWriter::finish`], which consumes the writer.
    solution: Option<SolutionWriter>,
    origin: Geodetic,
    from_t: f64,
    n: usize,
    prev: Option<NavSample>,
    traj: Spill,
    truth: Option<TruthMerge<'a>>,
    outages: &'a [(f64, f64)],
    outage_fixes: Vec<(f64, f64, &'a GnssFix)>,
    next_outage: usize,
    outage_errors: Vec<(f64, f64, f64)>,
    /// From the output point to the antenna, body frame, m.
    antenna: Vector3<f64>,
    gnss: &'a [GnssFix],
}

impl<'a> RunWriter<'a> {
    /// A writer into `out` for a run starting at `origin` at time `from_t` (errors from then
    /// on), with the fixes it was given (`gnss`, antenna positions `antenna` from the output
    /// point) and its outage windows.
    pub fn create(
        out: &Path,
        origin: Geodetic,
        from_t: f64,
        gnss: &'a [GnssFix],
        antenna: Vector3<f64>,
        outages: &'a [(f64, f64)],
        truth: Option<TruthSource<'a>>,
    ) -> Result<Self, NavError> {
        std::fs::create_dir_all(out).map_err(|e| io_err(out, e))?;
        let truth = match truth {
            Some(source) => Some(TruthMerge {
                source,
                block: Vec::new().into_iter(),
                next: None,
                points: Spill::in_folder(out, "truth-points", 2)?,
                errors: Spill::in_folder(out, "errors", 7)?,
                sq: [0.0; 6],
            }),
            None => None,
        };
        Ok(RunWriter {
            out: out.to_path_buf(),
            solution: Some(SolutionWriter::create(&out.join("solution.csv"))?),
            origin,
            from_t,
            n: 0,
            prev: None,
            traj: Spill::in_folder(out, "trajectory", 2)?,
            truth,
            outages,
            outage_fixes: outage_fixes(gnss, outages),
            next_outage: 0,
            outage_errors: Vec::new(),
            antenna,
            gnss,
        })
    }

    fn enu(&self, p: &Geodetic) -> [f64; 2] {
        let d = enu_offset(&self.origin, p);
        [d.x, d.y]
    }

    /// The truth epochs up to `s` (all that are left with `None`).
    fn pass_truth(&mut self, s: Option<&NavSample>) -> Result<(), NavError> {
        let origin = self.origin;
        let (prev, from_t) = (self.prev, self.from_t);
        let Some(m) = &mut self.truth else {
            return Ok(());
        };
        while let Some(tr) = m.peek()? {
            if s.is_some_and(|s| tr.t > s.t) {
                break;
            }
            m.next = None;
            let d = enu_offset(&origin, &Geodetic::new(tr.lat, tr.lon, tr.h));
            m.points.push(&[d.x, d.y])?;
            let Some(s) = s else {
                continue;
            };
            if tr.t < from_t {
                continue;
            }
            // `s` is the first sample at or after the epoch, `prev` the one before it: the
            // two `interpolate` uses on the whole solution.
            let near = match prev {
                Some(p) => vec![p, *s],
                None => vec![*s],
            };
            if let Some(at) = interpolate(&near, tr.t) {
                let e = error_at(&at, &tr);
                for (q, x) in m.sq.iter_mut().zip(e) {
                    *q += x * x;
                }
                m.errors.push(&[tr.t, e[0], e[1], e[2], e[3], e[4], e[5]])?;
            }
        }
        Ok(())
    }

    /// The outage errors whose fix `s` is the first sample at or after.
    fn pass_outages(&mut self, s: &NavSample) {
        while let Some(&(a, b, fix)) = self.outage_fixes.get(self.next_outage) {
            if fix.t > s.t {
                break;
            }
            let near = match self.prev {
                Some(p) => vec![p, *s],
                None => vec![*s],
            };
            if let Some(e) = horizontal_error_at(&near, fix, &self.antenna) {
                self.outage_errors.push((a, b, e));
            }
            self.next_outage += 1;
        }
    }

    /// Finishes the files; the statistics where there is truth.
    pub fn finish(mut self) -> Result<Written, NavError> {
        self.pass_truth(None)?;
        if self.n == 0 {
            return Err(NavError::Input("the run made no solution sample".into()));
        }
        let stats = match &mut self.truth {
            Some(m) if m.errors.len() == 0 => return Err(no_overlap()),
            Some(m) => Some(self::stats(m)?),
            None => None,
        };
        let out = self.out.clone();
        // The solution first: the metrics never stand beside a missing solution.
        if let Some(w) = self.solution.take() {
            w.commit()?;
        }
        if let (Some(st), Some(m)) = (&stats, &mut self.truth) {
            write(&out.join("metrics.json"), &format!("{:#}\n", st.to_json()))?;
            let t0 = self.from_t;
            let kept = thinned(&mut m.errors, |r| [r[0], r[1], r[2], r[3], r[4], r[5], r[6]])?;
            let series = ErrorSeries {
                t: kept.iter().map(|r| r[0]).collect(),
                err: kept
                    .iter()
                    .map(|r| [r[1], r[2], r[3], r[4], r[5], r[6]])
                    .collect(),
            };
            write_error_time_plots(&out, &[("solution".to_string(), series)], t0)?;
            write_cdf_plots(&out, &["solution".to_string()], &mut |_, axis| {
                let mut v = Vec::with_capacity(m.errors.len());
                m.errors
                    .for_each(|_, r| v.push(axis.of(&[r[1], r[2], r[3], r[4], r[5], r[6]])))?;
                v.sort_by(f64::total_cmp);
                Ok(v)
            })?;
        }
        if !self.outages.is_empty() {
            let mut csv = String::from("start_s,end_s,horizontal_error_m\n");
            for (a, b, e) in &self.outage_errors {
                // On the sequence's time scale, so runs of different IMUs line up.
                csv.push_str(&format!("{a:.3},{b:.3},{e:.4}\n"));
            }
            write(&out.join("outages.csv"), &csv)?;
        }
        let mut traj = vec![Series::line(
            "solution",
            thinned(&mut self.traj, |r| (r[0], r[1]))?,
        )];
        let fixes: Vec<(f64, f64)> = self
            .gnss
            .iter()
            .map(|f| {
                let d = self.enu(&Geodetic::new(f.lat, f.lon, f.h));
                (d[0], d[1])
            })
            .collect();
        traj.push(Series::scatter("GNSS", fixes).thinned(MAX_POINTS));
        if let Some(m) = &mut self.truth {
            traj.push(Series::line("truth", thinned(&mut m.points, |r| (r[0], r[1]))?));
        }
        let panel = Panel::new("Trajectory", "east (m)", "north (m)").equal_axes();
        let panel = traj.into_iter().fold(panel, |p, s| p.with(s));
        Figure::single(panel).save(&out.join("trajectory"))?;
        Ok(Written {
            samples: self.n,
            stats,
            outage_errors: std::mem::take(&mut self.outage_errors),
        })
    }
}

/// RMS, MAX and CEP95 from the spilled errors, one axis in memory at a time.
fn stats(m: &mut TruthMerge) -> Result<Stats, NavError> {
    let sq = m.sq;
    let n = m.errors.len();
    Stats::of(&sq, n, |a| {
        let mut v = Vec::with_capacity(n);
        m.errors.for_each(|_, r| v.push(r[1 + a].abs()))?;
        v.sort_by(f64::total_cmp);
        Ok(v)
    })
}

impl SampleSink for RunWriter<'_> {
    fn push(&mut self, s: NavSample) -> Result<(), NavError> {
        if let Some(w) = &mut self.solution {
            w.push(&s)?;
        }
        let p = self.enu(&s.pos);
        self.traj.push(&p)?;
        self.pass_truth(Some(&s))?;
        self.pass_outages(&s);
        self.prev = Some(s);
        self.n += 1;
        Ok(())
    }
}

pub(crate) fn write(path: &Path, text: &str) -> Result<(), NavError> {
    std::fs::write(path, text).map_err(|e| io_err(path, e))
}

/// Points per line of a plot: an hour at the IMU rate stays a small file.
pub(crate) const MAX_POINTS: usize = 4000;

/// ENU and attitude error plots over time and their CDFs for several solutions.
pub(crate) fn write_error_plots(
    out: &Path,
    series: &[(String, ErrorSeries)],
    t0: f64,
) -> Result<(), NavError> {
    write_error_time_plots(out, series, t0)?;
    let names: Vec<String> = series.iter().map(|x| x.0.clone()).collect();
    write_cdf_plots(out, &names, &mut |k, axis| {
        Ok(match axis {
            CdfAxis::Horizontal => series[k].1.sorted_horizontal(),
            CdfAxis::Abs(a) => series[k].1.sorted_abs(a),
        })
    })
}

/// The ENU and attitude errors over time.
pub(crate) fn write_error_time_plots(
    out: &Path,
    series: &[(String, ErrorSeries)],
    t0: f64,
) -> Result<(), NavError> {
    let names = ["E", "N", "U", "yaw", "pitch", "roll"];
    for (file, axes, unit) in [("errors_enu", 0..3, "m"), ("errors_attitude", 3..6, "deg")] {
        let title = if unit == "m" {
            "Position error (ENU)"
        } else {
            "Attitude error"
        };
        let mut panel = Panel::new(title, "time (s)", format!("error ({unit})"));
        for (name, e) in series {
            for a in axes.clone() {
                let label = if series.len() == 1 {
                    names[a].to_string()
                } else {
                    format!("{name} {}", names[a])
                };
                let points = e.t.iter().zip(&e.err).map(|(t, v)| (t - t0, v[a])).collect();
                panel = panel.with(Series::line(label, points).thinned(MAX_POINTS));
            }
        }
        Figure::single(panel).save(&out.join(file))?;
    }
    Ok(())
}

/// The error a CDF plot is of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CdfAxis {
    /// The E-N norm.
    Horizontal,
    /// The absolute error of one axis.
    Abs(usize),
}

impl CdfAxis {
    pub(crate) fn of(self, e: &[f64; 6]) -> f64 {
        match self {
            CdfAxis::Horizontal => e[0].hypot(e[1]),
            CdfAxis::Abs(a) => e[a].abs(),
        }
    }
}

/// The CDFs of the horizontal, vertical and yaw errors of the solutions `names`, their
/// values sorted by `sorted(solution index, axis)`, asked for one at a time.
pub(crate) fn write_cdf_plots(
    out: &Path,
    names: &[String],
    sorted: &mut dyn FnMut(usize, CdfAxis) -> Result<Vec<f64>, NavError>,
) -> Result<(), NavError> {
    for (file, title, unit, axis) in [
        (
            "cdf_horizontal",
            "CDF of horizontal position error",
            "m",
            CdfAxis::Horizontal,
        ),
        (
            "cdf_vertical",
            "CDF of vertical position error",
            "m",
            CdfAxis::Abs(2),
        ),
        ("cdf_yaw", "CDF of yaw error", "deg", CdfAxis::Abs(3)),
    ] {
        let mut panel = Panel::new(title, format!("error ({unit})"), "fraction");
        for (k, n) in names.iter().enumerate() {
            let v = sorted(k, axis)?;
            panel = panel.with(Series::line(n.clone(), vimu_report::cdf_thinned(&v, MAX_POINTS)));
        }
        Figure::single(panel).save(&out.join(file))?;
    }
    Ok(())
}
