//! The validation pass that every IMU, GNSS and truth input goes through before any
//! algorithm sees it.
//!
//! Each problem is a [`Finding`]. A *defect* (short row, non-number, non-finite value, time
//! going backwards, duplicated stamp, accelerometer in g, gyro in degrees, saturation) is an
//! [`Error::Invalid`] under [`Strictness::Strict`]; under [`Strictness::Repair`] it is
//! repaired (row dropped, channel rescaled) or, where no repair exists (saturation), kept,
//! and reported. A *note* (gap, rate jitter, constant channel) never stops reading: the data
//! are real and algorithms must use the actual stamps. Callers record the
//! [`ValidationReport`] in their run manifest.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use crate::error::FindingKind;
use crate::error::{Error, Result};
use vimu_core::stats::{median, quantile_rounded};

/// Standard gravity, m/s², used to convert accelerometer data given in g.
pub use vimu_core::G0;

/// What to do with a defect.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strictness {
    /// Every defect is an error naming file, line and what.
    #[default]
    Strict,
    /// Defects are repaired where a repair exists and reported.
    Repair,
}

/// What was done about a finding.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// The row or sample was left out.
    Dropped,
    /// The channel was converted to the right unit.
    Rescaled,
    /// The data were kept as they are; the finding is for the record.
    Kept,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Finding {
    pub kind: FindingKind,
    /// 1-based line (text) or record number (binary); none for whole-file findings.
    pub line: Option<usize>,
    pub what: String,
    pub action: Action,
}

/// Everything the validation pass found in one file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ValidationReport {
    pub path: PathBuf,
    pub strictness: Strictness,
    /// Data rows (or records) read.
    pub rows_read: usize,
    /// Samples handed to the caller.
    pub samples_kept: usize,
    /// Nominal sample rate from the median stamp interval, Hz (0 when under 2 samples).
    pub rate_hz: f64,
    /// Findings, at most `max_findings_per_kind` of each kind.
    pub findings: Vec<Finding>,
    /// How many findings of each kind there were in all.
    pub counts: BTreeMap<FindingKind, usize>,
}

impl ValidationReport {
    pub fn count(&self, kind: FindingKind) -> usize {
        self.counts.get(&kind).copied().unwrap_or(0)
    }
    pub fn is_clean(&self) -> bool {
        self.counts.is_empty()
    }

    /// The report as TOML, for run manifests.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_else(|e| format!("# report not serializable: {e}\n"))
    }
}

/// Thresholds of the validation pass; the defaults suit vehicle and handheld IMUs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ValidationConfig {
    pub strictness: Strictness,
    /// An interval longer than this many nominal intervals is a gap.
    pub gap_factor: f64,
    /// Robust spread (1.4826 MAD) of the intervals, relative to the nominal one, above which
    /// rate jitter is noted.
    pub jitter_tolerance: f64,
    /// Run length of one value at a channel's extreme (and at least half its largest
    /// magnitude) that counts as saturation; 0 disables.
    pub saturation_run: usize,
    /// A median accelerometer magnitude in this band (in the file's declared unit, m/s²)
    /// means the data are in g.
    pub accel_g_band: (f64, f64),
    /// 95th percentile of |gyro| above this (rad/s) means the data are in degrees.
    pub gyro_deg_p95_rad_s: f64,
    /// Any |gyro| above this (rad/s; 2000 deg/s is about 34.9 rad/s, the top of MEMS ranges)
    /// means the data are in degrees.
    pub gyro_deg_max_rad_s: f64,
    /// How many findings of one kind the report keeps in full.
    pub max_findings_per_kind: usize,
}

impl Default for ValidationConfig {
    fn default() -> Self {
        ValidationConfig {
            strictness: Strictness::Strict,
            gap_factor: 2.5,
            jitter_tolerance: 0.05,
            saturation_run: 100,
            accel_g_band: (0.5, 1.6),
            gyro_deg_p95_rad_s: 10.0,
            gyro_deg_max_rad_s: 40.0,
            max_findings_per_kind: 20,
        }
    }
}

impl ValidationConfig {
    pub fn strict() -> Self {
        Self::default()
    }
    pub fn repair() -> Self {
        ValidationConfig {
            strictness: Strictness::Repair,
            ..Self::default()
        }
    }
}

/// Collects findings for one file and applies the strictness.
pub(crate) struct Checker<'a> {
    pub cfg: &'a ValidationConfig,
    pub report: ValidationReport,
}

impl<'a> Checker<'a> {
    pub fn new(path: &Path, cfg: &'a ValidationConfig) -> Self {
        Checker {
            cfg,
            report: ValidationReport {
                path: path.to_path_buf(),
                strictness: cfg.strictness,
                ..Default::default()
            },
        }
    }

    fn push(&mut self, kind: FindingKind, line: Option<usize>, what: String, action: Action) {
        let n = self.report.counts.entry(kind).or_insert(0);
        *n += 1;
        if *n <= self.cfg.max_findings_per_kind {
            self.report.findings.push(Finding {
                kind,
                line,
                what,
                action,
            });
        }
    }

    /// A defect: an error under Strict, else recorded with the repair `action`.
    pub fn defect(
        &mut self,
        kind: FindingKind,
        line: Option<usize>,
        what: impl FnOnce() -> String,
        action: Action,
    ) -> Result<()> {
        match self.cfg.strictness {
            Strictness::Strict => Err(Error::Invalid {
                path: self.report.path.clone(),
                line,
                kind,
                what: what(),
            }),
            Strictness::Repair => {
                self.push(kind, line, what(), action);
                Ok(())
            }
        }
    }

    /// A note: recorded, never fatal.
    pub fn note(&mut self, kind: FindingKind, line: Option<usize>, what: String) {
        self.push(kind, line, what, Action::Kept);
    }

    /// A row left out because its format documents it as no measurement (an exporter's
    /// placeholder): recorded as dropped, never fatal, since Strict would otherwise refuse
    /// every file of the format.
    pub fn note_dropped(&mut self, kind: FindingKind, line: Option<usize>, what: String) {
        self.push(kind, line, what, Action::Dropped);
    }

    /// An error whatever the strictness.
    pub fn fatal(&self, kind: FindingKind, line: Option<usize>, what: String) -> Error {
        Error::Invalid {
            path: self.report.path.clone(),
            line,
            kind,
            what,
        }
    }

    pub fn finish(mut self, kept: usize) -> ValidationReport {
        self.report.samples_kept = kept;
        self.report
    }
}

/// Drops samples whose stamp does not increase (backwards: `TimeBackwards`, equal:
/// `DuplicateStamp`), keeping the first of each; `t` and `line` read a row.
pub(crate) fn time_order<T: Copy>(
    rows: Vec<T>,
    t: impl Fn(&T) -> f64,
    line: impl Fn(&T) -> usize,
    ck: &mut Checker,
) -> Result<Vec<T>> {
    time_order_after(rows, f64::NEG_INFINITY, t, line, ck)
}

/// [`time_order`] of a block of a file read a block at a time, `last` the stamp of the
/// previous block's last row.
pub(crate) fn time_order_after<T: Copy>(
    mut rows: Vec<T>,
    mut last: f64,
    t: impl Fn(&T) -> f64,
    line: impl Fn(&T) -> usize,
    ck: &mut Checker,
) -> Result<Vec<T>> {
    // Compacts in place: no second buffer for hours of samples.
    let mut w = 0;
    for i in 0..rows.len() {
        let r = rows[i];
        let tr = t(&r);
        if tr > last {
            last = tr;
            rows[w] = r;
            w += 1;
        } else if tr == last {
            ck.defect(
                FindingKind::DuplicateStamp,
                Some(line(&r)),
                || format!("time {tr} s repeats the previous stamp"),
                Action::Dropped,
            )?;
        } else {
            ck.defect(
                FindingKind::TimeBackwards,
                Some(line(&r)),
                || format!("time {tr} s is earlier than the previous stamp {last} s"),
                Action::Dropped,
            )?;
        }
    }
    rows.truncate(w);
    Ok(rows)
}

/// Time order, emptiness and rate notes of a non-IMU stream (GNSS, truth), rows tagged with
/// their line; `what` names the records in the error.
pub(crate) fn order_and_rate<T: Copy>(
    rows: Vec<(usize, T)>,
    t: impl Fn(&T) -> f64,
    what: &str,
    ck: &mut Checker,
) -> Result<Vec<T>> {
    let rows = time_order(rows, |r| t(&r.1), |r| r.0, ck)?;
    if rows.is_empty() {
        return Err(ck.fatal(FindingKind::EmptyFile, None, format!("no valid {what}")));
    }
    let times: Vec<f64> = rows.iter().map(|r| t(&r.1)).collect();
    let lines: Vec<usize> = rows.iter().map(|r| r.0).collect();
    rate_notes(&times, &lines, ck, false);
    Ok(rows.into_iter().map(|r| r.1).collect())
}

/// Finite values, latitude within ±90°, longitude within -180°..360°, no negative standard
/// deviation: `Ok(true)` when the record passes, `Ok(false)` when it is dropped (Repair).
pub(crate) fn position_ok(
    ck: &mut Checker,
    line: usize,
    vals: &[f64],
    lat: f64,
    lon: f64,
    stds: &[f64],
) -> Result<bool> {
    use std::f64::consts::PI;
    if let Some(v) = vals.iter().chain(stds).find(|v| !v.is_finite()) {
        ck.defect(
            FindingKind::NonFinite,
            Some(line),
            || format!("value {v}"),
            Action::Dropped,
        )?;
        return Ok(false);
    }
    let range = if lat.abs() > PI / 2.0 {
        Some(format!("latitude {}° beyond ±90°", lat.to_degrees()))
    } else if !(-PI..=2.0 * PI).contains(&lon) {
        Some(format!("longitude {}° outside -180°..360°", lon.to_degrees()))
    } else {
        stds.iter()
            .find(|s| **s < 0.0)
            .map(|s| format!("negative standard deviation {s}"))
    };
    match range {
        Some(what) => {
            ck.defect(FindingKind::OutOfRange, Some(line), || what, Action::Dropped)?;
            Ok(false)
        }
        None => Ok(true),
    }
}

/// Nominal rate, gaps and jitter of increasing stamps; returns the nominal interval.
pub(crate) fn rate_notes(times: &[f64], lines: &[usize], ck: &mut Checker, jitter: bool) -> f64 {
    if times.len() < 2 {
        return f64::NAN;
    }
    let dts: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let mut tmp = dts.clone();
    let nominal = median(&mut tmp);
    ck.report.rate_hz = 1.0 / nominal;
    let gap_limit = ck.cfg.gap_factor * nominal;
    for (k, &dt) in dts.iter().enumerate() {
        if dt > gap_limit {
            ck.note(
                FindingKind::Gap,
                Some(lines[k + 1]),
                format!(
                    "{dt} s since the previous stamp {} s, about {:.0} samples missing",
                    times[k],
                    dt / nominal - 1.0
                ),
            );
        }
    }
    if jitter && dts.len() >= 3 {
        let mut dev: Vec<f64> = dts
            .iter()
            .filter(|&&d| d <= gap_limit)
            .map(|d| (d - nominal).abs())
            .collect();
        let spread = 1.4826 * median(&mut dev);
        if spread > ck.cfg.jitter_tolerance * nominal {
            ck.note(
                FindingKind::RateJitter,
                None,
                format!(
                    "interval spread {spread:.3e} s is {:.1}% of the nominal {nominal:.6} s",
                    100.0 * spread / nominal
                ),
            );
        }
    }
    nominal
}

/// One IMU sample as parsed: rates (`dt` unused) or increments, in SI units as declared.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ImuRow {
    pub line: usize,
    pub t: f64,
    pub dt: f64,
    pub g: [f64; 3],
    pub a: [f64; 3],
    /// The unit's reported temperature (°C), where the file has a temperature column.
    pub temp: Option<f64>,
}

/// The IMU part of the pass, after parsing: values, time order, rate, units, saturation.
/// `dt_from_stamps`: increments whose file has no interval column; the interval becomes the
/// stamp difference after time ordering (the first sample takes the second one's).
pub(crate) fn check_imu_rows(
    rows: Vec<ImuRow>,
    increments: bool,
    dt_from_stamps: bool,
    ck: &mut Checker,
) -> Result<Vec<ImuRow>> {
    check_imu_block(rows, increments, dt_from_stamps, f64::NEG_INFINITY, ck)
}

/// [`check_imu_rows`] of one block of a file read a block at a time, `after` the stamp of the
/// previous block's last sample (`-inf` for the first block). The statistical checks (rate,
/// units, saturation) see the block alone.
pub(crate) fn check_imu_block(
    rows: Vec<ImuRow>,
    increments: bool,
    dt_from_stamps: bool,
    after: f64,
    ck: &mut Checker,
) -> Result<Vec<ImuRow>> {
    let rows = drop_bad_values(rows, increments, dt_from_stamps, ck)?;
    let mut rows = time_order_after(rows, after, |r| r.t, |r| r.line, ck)?;
    if rows.is_empty() {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "no valid IMU samples".to_string()));
    }
    if increments && dt_from_stamps {
        intervals_from_stamps(&mut rows, ck)?;
    }
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let lines: Vec<usize> = rows.iter().map(|r| r.line).collect();
    rate_notes(&times, &lines, ck, true);
    check_units(&mut rows, increments, ck)?;
    check_saturation(&rows, ck)?;
    Ok(rows)
}

/// Drops rows with a value that is not finite, and increments whose interval is not
/// positive (compacting in place).
fn drop_bad_values(
    mut rows: Vec<ImuRow>,
    increments: bool,
    dt_from_stamps: bool,
    ck: &mut Checker,
) -> Result<Vec<ImuRow>> {
    let mut w = 0;
    for i in 0..rows.len() {
        let r = rows[i];
        let vals = [
            r.t,
            r.g[0],
            r.g[1],
            r.g[2],
            r.a[0],
            r.a[1],
            r.a[2],
            r.temp.unwrap_or(0.0),
        ];
        if let Some(k) = vals.iter().position(|v| !v.is_finite()) {
            const NAMES: [&str; 8] = [
                "time",
                "gyro x",
                "gyro y",
                "gyro z",
                "acc x",
                "acc y",
                "acc z",
                "temperature",
            ];
            ck.defect(
                FindingKind::NonFinite,
                Some(r.line),
                || format!("{} is {}", NAMES[k], vals[k]),
                Action::Dropped,
            )?;
            continue;
        }
        if increments && !dt_from_stamps && !(r.dt.is_finite() && r.dt > 0.0) {
            ck.defect(
                FindingKind::BadInterval,
                Some(r.line),
                || format!("interval {} s is not positive", r.dt),
                Action::Dropped,
            )?;
            continue;
        }
        rows[w] = r;
        w += 1;
    }
    rows.truncate(w);
    Ok(rows)
}

/// Each increment's interval from its stamp and the one before (the first takes the second's).
fn intervals_from_stamps(rows: &mut [ImuRow], ck: &mut Checker) -> Result<()> {
    if rows.len() < 2 {
        return Err(ck.fatal(
            FindingKind::EmptyFile,
            None,
            "increments without an interval column need two samples to know the interval".into(),
        ));
    }
    for k in (1..rows.len()).rev() {
        rows[k].dt = rows[k].t - rows[k - 1].t;
    }
    rows[0].dt = rows[1].dt;
    Ok(())
}

/// Accelerometer data in g and gyro data in degrees, told by their magnitudes (as rates,
/// whatever the storage), rescaled.
fn check_units(rows: &mut [ImuRow], increments: bool, ck: &mut Checker) -> Result<()> {
    let rate = |r: &ImuRow, v: [f64; 3]| -> f64 {
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if increments { n / r.dt } else { n }
    };
    let mut amag: Vec<f64> = rows.iter().map(|r| rate(r, r.a)).collect();
    let amed = median(&mut amag);
    let (lo, hi) = ck.cfg.accel_g_band;
    if amed >= lo && amed <= hi {
        ck.defect(
            FindingKind::AccelInG,
            None,
            || {
                format!(
                    "median accelerometer magnitude is {amed:.3} m/s²; the data look like g \
                     (declare the accelerometer unit as g)"
                )
            },
            Action::Rescaled,
        )?;
        for r in rows.iter_mut() {
            r.a = r.a.map(|v| v * G0);
        }
    }
    let mut gmag: Vec<f64> = rows.iter().map(|r| rate(r, r.g)).collect();
    let gmax = gmag.iter().cloned().fold(0.0, f64::max);
    let g95 = quantile_rounded(&mut gmag, 0.95);
    if g95 > ck.cfg.gyro_deg_p95_rad_s || gmax > ck.cfg.gyro_deg_max_rad_s {
        ck.defect(
            FindingKind::GyroInDeg,
            None,
            || {
                format!(
                    "gyro magnitude reaches {gmax:.3} rad/s (95th percentile {g95:.3} rad/s); the \
                     data look like degrees (declare the gyro unit as deg)"
                )
            },
            Action::Rescaled,
        )?;
        for r in rows.iter_mut() {
            r.g = r.g.map(f64::to_radians);
        }
    }

    Ok(())
}

/// Constant channels (a note) and saturation: a long run of one value that is the
/// channel's extreme (a defect, kept).
fn check_saturation(rows: &[ImuRow], ck: &mut Checker) -> Result<()> {
    if ck.cfg.saturation_run > 0 && rows.len() >= ck.cfg.saturation_run {
        const NAMES: [&str; 6] = ["gyro x", "gyro y", "gyro z", "acc x", "acc y", "acc z"];
        let ch = |r: &ImuRow| [r.g[0], r.g[1], r.g[2], r.a[0], r.a[1], r.a[2]];
        let (mut mn, mut mx) = ([f64::INFINITY; 6], [f64::NEG_INFINITY; 6]);
        for r in rows {
            for (c, v) in ch(r).into_iter().enumerate() {
                mn[c] = mn[c].min(v);
                mx[c] = mx[c].max(v);
            }
        }
        for c in 0..6 {
            if mn[c] == mx[c] {
                ck.note(
                    FindingKind::ConstantChannel,
                    None,
                    format!("{} is {} in every sample", NAMES[c], mn[c]),
                );
            }
        }
        // A run of one value at the channel's extreme, and among its largest magnitudes (a
        // static stretch of exact simulated data sits at an extreme only by accident and is
        // usually small next to the motion).
        let mut start = [0usize; 6];
        let n = rows.len();
        for i in 1..=n {
            let cur = if i < n { ch(&rows[i]) } else { [f64::NAN; 6] };
            for c in 0..6 {
                let v = ch(&rows[start[c]])[c];
                if cur[c] == v {
                    continue;
                }
                let len = i - start[c];
                let big = v.abs() >= 0.5 * mn[c].abs().max(mx[c].abs());
                if len >= ck.cfg.saturation_run && mn[c] != mx[c] && (v == mn[c] || v == mx[c]) && big {
                    let line = rows[start[c]].line;
                    ck.defect(
                        FindingKind::Saturation,
                        Some(line),
                        || {
                            format!(
                                "{} stays at its extreme {v} for {len} samples (clipped?)",
                                NAMES[c]
                            )
                        },
                        Action::Kept,
                    )?;
                }
                start[c] = i;
            }
        }
    }
    Ok(())
}

/// A row-level problem seen by a parser: an error under Strict, a dropped row under Repair.
pub(crate) fn bad_row(
    ck: &mut Checker,
    kind: FindingKind,
    line: usize,
    what: impl FnOnce() -> String,
) -> Result<()> {
    ck.defect(kind, Some(line), what, Action::Dropped)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_serializes_to_toml_and_back() {
        let cfg = ValidationConfig::repair();
        let mut ck = Checker::new(Path::new("x.csv"), &cfg);
        ck.defect(
            FindingKind::ShortRow,
            Some(3),
            || "2 fields".into(),
            Action::Dropped,
        )
        .unwrap();
        ck.note(FindingKind::Gap, None, "gap".into());
        ck.report.rate_hz = 100.0;
        let r = ck.finish(7);
        let text = r.to_toml();
        assert!(text.contains("short_row = 1"), "{text}");
        let back: ValidationReport = toml::from_str(&text).unwrap();
        assert_eq!(back, r);
    }

    #[test]
    fn finding_kind_display_matches_serde_name() {
        for k in [
            FindingKind::AccelInG,
            FindingKind::TimeBackwards,
            FindingKind::EmptyFile,
        ] {
            let s = toml::Value::try_from(k).unwrap();
            assert_eq!(s.as_str().unwrap(), k.to_string());
        }
    }
}
