//! A run's output folder, written as the solver makes its samples: `solution.csv` row by
//! row, the errors against truth and the outage errors as the solution passes each truth
//! epoch and each outage's last fix, and what the plots and statistics need spilled to
//! binary files in the folder, read back at the end and removed. A run therefore holds a
//! few samples, not its solution; the percentiles and CDFs sort each axis on disk (sorted
//! runs of a million values, merged), so memory does not grow with the run's length.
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

/// The samples an interpolation at a time up to `s` uses: the one before `s` (where there is
/// one) and `s`, in `pair` (which holds `s` twice on entry), without an allocation per truth
/// epoch.
fn near<'p>(prev: Option<NavSample>, s: &NavSample, pair: &'p mut [NavSample; 2]) -> &'p [NavSample] {
    debug_assert!(pair[1] == *s);
    match prev {
        Some(p) => {
            pair[0] = p;
            &pair[..]
        }
        None => &pair[1..],
    }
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
            let mut pair = [*s; 2];
            if let Some(at) = interpolate(near(prev, s, &mut pair), tr.t) {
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
            let mut pair = [*s; 2];
            if let Some(e) = horizontal_error_at(near(self.prev, s, &mut pair), fix, &self.antenna) {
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
            Some(m) => Some(self::stats(m, &self.out)?),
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
                let mut sorted = SortedAxis::build(&mut m.errors, &out, |r| {
                    axis.of(&[r[1], r[2], r[3], r[4], r[5], r[6]])
                })?;
                sorted.cdf_thinned()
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

/// RMS, MAX and CEP95 from the spilled errors, each axis sorted on disk.
fn stats(m: &mut TruthMerge, dir: &Path) -> Result<Stats, NavError> {
    let sq = m.sq;
    let n = m.errors.len();
    Stats::of(&sq, n, |a, ranks| {
        SortedAxis::build(&mut m.errors, dir, |r| r[1 + a].abs())?.at_ranks(ranks)
    })
}

/// Values in sorted runs on disk, to be merged.
const RUN: usize = 1 << 20;

/// One number of every spilled row in ascending order (`f64::total_cmp`) without holding
/// them: sorted runs of [`RUN`] values in a spill (one axis at a time: the spill's name is
/// fixed), read back merged. Holds one run while it
/// is made and a block of each run while they are merged.
struct SortedAxis {
    runs: Spill,
    /// Values per run.
    run: usize,
    n: usize,
    /// Values before the finite ones (`-inf`, negative NaN) and after them (`inf`, NaN).
    low_nonfinite: usize,
    high_nonfinite: usize,
}

impl SortedAxis {
    fn build(rows: &mut Spill, dir: &Path, value: impl Fn(&[f64]) -> f64) -> Result<Self, NavError> {
        Self::build_in_runs(rows, dir, value, RUN)
    }

    fn build_in_runs(
        rows: &mut Spill,
        dir: &Path,
        value: impl Fn(&[f64]) -> f64,
        size: usize,
    ) -> Result<Self, NavError> {
        let mut out = SortedAxis {
            runs: Spill::in_folder(dir, "sorted", 1)?,
            run: size.max(1),
            n: rows.len(),
            low_nonfinite: 0,
            high_nonfinite: 0,
        };
        let size = out.run;
        let mut run = Vec::with_capacity(size.min(rows.len()));
        let mut failed = None;
        let flush = |run: &mut Vec<f64>, runs: &mut Spill| -> Result<(), NavError> {
            run.sort_by(f64::total_cmp);
            run.iter().try_for_each(|x| runs.push(&[*x]))?;
            run.clear();
            Ok(())
        };
        rows.for_each(|_, r| {
            let x = value(r);
            if !x.is_finite() {
                if x.is_sign_negative() {
                    out.low_nonfinite += 1;
                } else {
                    out.high_nonfinite += 1;
                }
            }
            run.push(x);
            if run.len() == size
                && let Err(e) = flush(&mut run, &mut out.runs)
            {
                failed.get_or_insert(e);
            }
        })?;
        if let Some(e) = failed {
            return Err(e);
        }
        flush(&mut run, &mut out.runs)?;
        Ok(out)
    }

    /// The values at `ranks` (ascending) of the merged order.
    fn at_ranks(&mut self, ranks: &[usize]) -> Result<Vec<f64>, NavError> {
        const BLOCK: usize = 4096;
        struct Cursor {
            next: usize,
            end: usize,
            buf: Vec<f64>,
            at: usize,
        }
        let size = self.run;
        let mut cursors: Vec<Cursor> = (0..self.n.div_ceil(size))
            .map(|k| Cursor {
                next: k * size,
                end: ((k + 1) * size).min(self.n),
                buf: Vec::new(),
                at: 0,
            })
            .collect();
        let runs = &mut self.runs;
        let mut head = |c: &mut Cursor| -> Result<Option<f64>, NavError> {
            if c.at == c.buf.len() {
                let k = BLOCK.min(c.end - c.next);
                if k == 0 {
                    return Ok(None);
                }
                c.buf.resize(k, 0.0);
                runs.read_rows(c.next, &mut c.buf)?;
                c.next += k;
                c.at = 0;
            }
            Ok(Some(c.buf[c.at]))
        };
        // A heap of each run's next value; ties go to the lower run, as any order of equal
        // values gives the same sorted values.
        let mut heap = std::collections::BinaryHeap::new();
        for (k, c) in cursors.iter_mut().enumerate() {
            if let Some(x) = head(c)? {
                heap.push(std::cmp::Reverse((TotalOrd(x), k)));
            }
        }
        let mut out = Vec::with_capacity(ranks.len());
        let mut want = ranks.iter().peekable();
        let mut g = 0;
        while let Some(&&r) = want.peek() {
            let Some(std::cmp::Reverse((TotalOrd(x), k))) = heap.pop() else {
                return Err(NavError::Numerical(format!(
                    "rank {r} of {} sorted values",
                    self.n
                )));
            };
            while want.peek() == Some(&&g) {
                out.push(x);
                want.next();
            }
            g += 1;
            cursors[k].at += 1;
            if let Some(y) = head(&mut cursors[k])? {
                heap.push(std::cmp::Reverse((TotalOrd(y), k)));
            }
        }
        Ok(out)
    }

    /// [`vimu_report::cdf_thinned`]'s points of the values.
    fn cdf_thinned(&mut self) -> Result<Vec<(f64, f64)>, NavError> {
        let finite = self.n - self.low_nonfinite - self.high_nonfinite;
        let ranks: Vec<usize> = vimu_report::cdf_ranks(finite, MAX_POINTS)
            .into_iter()
            .map(|r| r + self.low_nonfinite)
            .collect();
        let values = self.at_ranks(&ranks)?;
        let mut it = values.into_iter();
        Ok(vimu_report::cdf_points(finite, MAX_POINTS, |_| {
            it.next().unwrap_or(f64::NAN)
        }))
    }
}

/// `f64` ordered by `total_cmp`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct TotalOrd(f64);

impl Eq for TotalOrd {}

impl PartialOrd for TotalOrd {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for TotalOrd {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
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
        let sorted = match axis {
            CdfAxis::Horizontal => series[k].1.sorted_horizontal(),
            CdfAxis::Abs(a) => series[k].1.sorted_abs(a),
        };
        Ok(vimu_report::cdf_thinned(&sorted, MAX_POINTS))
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
    points: &mut dyn FnMut(usize, CdfAxis) -> Result<Vec<(f64, f64)>, NavError>,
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
            panel = panel.with(Series::line(n.clone(), points(k, axis)?));
        }
        Figure::single(panel).save(&out.join(file))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merged_runs_give_the_sorted_values_their_ranks_and_cdf() {
        let dir = std::env::temp_dir().join(format!("vimu-nav-sorted-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut rows = Spill::in_memory(2);
        let mut values: Vec<f64> = (0..10_007u64)
            .map(|k| ((k * 7919) % 1009) as f64 * 0.01 - 3.0)
            .chain([f64::INFINITY, f64::NAN, -f64::INFINITY, 0.0, -0.0])
            .collect();
        for (k, v) in values.iter().enumerate() {
            rows.push(&[k as f64, *v]).unwrap();
        }
        values.sort_by(f64::total_cmp);
        for size in [1, 7, 1000, RUN] {
            let mut s = SortedAxis::build_in_runs(&mut rows, &dir, |r| r[1], size).unwrap();
            let ranks: Vec<usize> = (0..values.len()).step_by(37).chain([values.len() - 1]).collect();
            let got = s.at_ranks(&ranks).unwrap();
            let want: Vec<f64> = ranks.iter().map(|&r| values[r]).collect();
            assert_eq!(
                got.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                want.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                "runs of {size}"
            );
            assert_eq!(
                s.cdf_thinned().unwrap(),
                vimu_report::cdf_thinned(&values, MAX_POINTS),
                "runs of {size}"
            );
        }
        assert!(!dir.join(".sorted.partial").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
