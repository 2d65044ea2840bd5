//! Reading and writing any supported IMU format by name, kind changes and resampling: the
//! library side of `vimu convert`.

use std::path::Path;

use nalgebra::Vector3;
use vimu_core::{ImuSeries, IncrementSample, RateSample};

use crate::error::{Error, Result};
use crate::formats::{
    ImrHeader, TextImuOptions, TextImuSpec, WID_MRU_RATE_HZ, read_imr, read_npy, read_text_imu_full,
    read_wid_mru, read_xsens_dot, write_imr, write_kfgins_imu, write_npy, write_text_imu_with,
};
use crate::sequence::{ImuFile, ImuKind, read_imu_full, write_imu_with_temperature};
use crate::validate::{ValidationConfig, ValidationReport};

/// An IMU file format.
#[derive(Clone, Debug, PartialEq)]
pub enum ImuFormat {
    /// The sequence IMU CSV (`imu_*.csv`), rates or increments by header.
    Vimu,
    /// Generic delimited text with a column map, units and time scale.
    Text(TextImuSpec),
    /// KF-GINS increment file.
    KfGins,
    /// NovAtel Inertial Explorer `.imr`; for writing, the count scales (gyro deg/s or deg per
    /// count, accelerometer m/s² or m/s per count).
    Imr { gyro_scale: f64, accel_scale: f64 },
    /// NumPy `.npy`, (N, 7) rates or (N, 8) increments.
    Npy,
    /// Movella (Xsens) DOT CSV export; read-only.
    XsensDot,
    /// The WID data set's MRU-P export, whose rows are stamped at a nominal `rate_hz` (its
    /// own time column is wrong); read-only.
    WidMru { rate_hz: f64 },
}

impl ImuFormat {
    /// The format names the CLI takes.
    pub const NAMES: [&'static str; 7] = ["vimu", "text", "kf-gins", "imr", "npy", "xsens_dot", "wid_mru"];

    /// A format by name; `text` takes its spec (column map and units) from `text`, `imr`
    /// gets default scales suited to the output kind (see [`default_imr_scales`]) and
    /// `wid_mru` the nominal rate [`WID_MRU_RATE_HZ`].
    pub fn by_name(name: &str, text: Option<TextImuSpec>) -> Result<ImuFormat> {
        Ok(match name {
            "vimu" | "csv" => ImuFormat::Vimu,
            "text" => ImuFormat::Text(
                text.ok_or_else(|| Error::Options("format text needs a column map (--columns)".into()))?,
            ),
            "kf-gins" | "kfgins" => ImuFormat::KfGins,
            "imr" => ImuFormat::Imr {
                gyro_scale: f64::NAN,
                accel_scale: f64::NAN,
            },
            "npy" => ImuFormat::Npy,
            "xsens_dot" | "xsens-dot" => ImuFormat::XsensDot,
            "wid_mru" | "wid-mru" => ImuFormat::WidMru {
                rate_hz: WID_MRU_RATE_HZ,
            },
            other => {
                return Err(Error::Options(format!(
                    "unknown IMU format {other:?}; known: {}",
                    Self::NAMES.join(", ")
                )));
            }
        })
    }
}

impl ImuFormat {
    /// The format a configuration file names (`format = NAME` with an optional text table, as
    /// `vimu nav --config`'s `[imu]` and `vimu pair`'s `[lowcost]` write it): the names of
    /// [`ImuFormat::NAMES`] and `rtklib_car_csv`; a text table (`[TABLE.text]`, `table` naming
    /// the configuration's table in errors) goes with `text` and only with it.
    pub fn configured(
        name: &str,
        text: Option<&TextImuOptions>,
        table: &str,
    ) -> std::result::Result<ImuFormat, String> {
        match (name, text) {
            ("text", Some(t)) => Ok(ImuFormat::Text(
                t.spec().map_err(|e| format!("[{table}.text] {e}"))?,
            )),
            ("text", None) => Err(format!(
                "format \"text\" needs a [{table}.text] table (columns, units)"
            )),
            (f, Some(_)) => Err(format!("[{table}.text] goes with format \"text\", not {f:?}")),
            ("rtklib_car_csv", None) => Ok(ImuFormat::Text(TextImuSpec::rtklib_car_csv())),
            (f, None) => ImuFormat::by_name(f, None).map_err(|_| {
                format!(
                    "IMU format {f:?}: one of {}, rtklib_car_csv",
                    ImuFormat::NAMES.join(", ")
                )
            }),
        }
    }
}

/// Count scales for writing IMR when none are given: rates 1e-6 deg/s and 1e-6 m/s² per
/// count (range ±2147 deg/s, ±2147 m/s²); increments 1e-8 deg and 1e-8 m/s per count (range
/// ±21 deg and ±21 m/s per sample).
pub fn default_imr_scales(kind: ImuKind) -> (f64, f64) {
    match kind {
        ImuKind::Rates => (1e-6, 1e-6),
        ImuKind::Increments => (1e-8, 1e-8),
    }
}

/// Reads an IMU file of any format through the validation pass.
pub fn read_any(
    path: &Path,
    format: &ImuFormat,
    cfg: &ValidationConfig,
) -> Result<(ImuSeries, ValidationReport)> {
    read_any_full(path, format, cfg).map(|f| (f.series, f.report))
}

/// As [`read_any`], keeping the temperature of the formats that carry one (the sequence
/// CSV's `temp_c`, a text column map's `temp_c`).
pub fn read_any_full(path: &Path, format: &ImuFormat, cfg: &ValidationConfig) -> Result<ImuFile> {
    let plain = |(series, report)| ImuFile {
        series,
        temp_c: None,
        report,
    };
    match format {
        ImuFormat::Vimu => read_imu_full(path, cfg),
        ImuFormat::Text(spec) => read_text_imu_full(path, spec, cfg),
        ImuFormat::KfGins => read_text_imu_full(path, &TextImuSpec::kf_gins(), cfg),
        ImuFormat::Imr { .. } => read_imr(path, cfg).map(|(_, s, r)| plain((s, r))),
        ImuFormat::Npy => read_npy(path, cfg).map(plain),
        ImuFormat::XsensDot => read_xsens_dot(path, cfg).map(plain),
        ImuFormat::WidMru { rate_hz } => read_wid_mru(path, *rate_hz, cfg).map(plain),
    }
}

/// Whether `format` can hold a temperature column.
pub fn carries_temperature(format: &ImuFormat) -> bool {
    match format {
        ImuFormat::Vimu => true,
        ImuFormat::Text(spec) => spec
            .columns
            .columns
            .contains(&crate::formats::Column::Temperature),
        _ => false,
    }
}

/// Temperatures at `grid` from samples (`times`, `temp`), linear between stamps and held
/// beyond the ends (temperature changes over minutes, far slower than any IMU interval).
pub fn resample_temperature(times: &[f64], temp: &[f64], grid: &[f64]) -> Vec<f64> {
    let mut j = 0;
    grid.iter()
        .map(|&t| {
            if times.len() < 2 {
                return temp.first().copied().unwrap_or(f64::NAN);
            }
            while j + 2 < times.len() && times[j + 1] <= t {
                j += 1;
            }
            let w = ((t - times[j]) / (times[j + 1] - times[j])).clamp(0.0, 1.0);
            temp[j] + (temp[j + 1] - temp[j]) * w
        })
        .collect()
}

/// The series as the other kind: rates become increments over the stamp intervals (the first
/// sample over the second interval), increments become mean rates.
pub fn to_kind(series: &ImuSeries, kind: ImuKind) -> Result<ImuSeries> {
    if ImuKind::of(series) == kind {
        return Ok(series.clone());
    }
    Ok(match kind {
        ImuKind::Rates => ImuSeries::Rates(series.to_rates()),
        ImuKind::Increments => {
            let t = series.times();
            if t.len() < 2 {
                return Err(Error::Options(
                    "rates to increments needs at least two samples".into(),
                ));
            }
            let inc = series
                .to_increments(t[1] - t[0])
                .map_err(|e| Error::Options(format!("rates to increments: {e}")))?;
            ImuSeries::Increments(inc)
        }
    })
}

/// Writes a series in any writable format, converting the kind where the format needs one
/// (KF-GINS: increments) or where `kind` asks for one. The device exports (`xsens_dot`,
/// `wid_mru`) are read-only: an options error.
pub fn write_any(path: &Path, series: &ImuSeries, format: &ImuFormat, kind: Option<ImuKind>) -> Result<()> {
    write_any_with(path, series, None, format, kind)
}

/// As [`write_any`], with a temperature per sample for the formats that carry one
/// ([`carries_temperature`]); the others leave it out.
pub fn write_any_with(
    path: &Path,
    series: &ImuSeries,
    temp_c: Option<&[f64]>,
    format: &ImuFormat,
    kind: Option<ImuKind>,
) -> Result<()> {
    let kind = match format {
        ImuFormat::KfGins => ImuKind::Increments,
        ImuFormat::Text(spec) => spec.columns.kind,
        _ => kind.unwrap_or(ImuKind::of(series)),
    };
    // Converted in each writer's arm, so that a read-only format is refused before any
    // conversion can fail for another reason.
    let s = || to_kind(series, kind);
    match format {
        ImuFormat::Vimu => write_imu_with_temperature(path, &s()?, temp_c),
        ImuFormat::Text(spec) => write_text_imu_with(path, &s()?, temp_c, spec),
        ImuFormat::KfGins => match &s()? {
            ImuSeries::Increments(v) => write_kfgins_imu(path, v),
            ImuSeries::Rates(_) => Err(Error::Options("KF-GINS files hold increments".into())),
        },
        ImuFormat::Npy => write_npy(path, &s()?),
        ImuFormat::XsensDot => Err(read_only("xsens_dot", "Movella DOT")),
        ImuFormat::WidMru { .. } => Err(read_only("wid_mru", "WID MRU-P")),
        ImuFormat::Imr {
            gyro_scale,
            accel_scale,
        } => {
            let s = s()?;
            let (dg, da) = default_imr_scales(kind);
            let gs = if gyro_scale.is_finite() { *gyro_scale } else { dg };
            let as_ = if accel_scale.is_finite() { *accel_scale } else { da };
            let t = s.times();
            let rate = if t.len() >= 2 {
                (t.len() - 1) as f64 / (t[t.len() - 1] - t[0])
            } else {
                1.0
            };
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let h = ImrHeader::new(&name, rate, kind == ImuKind::Increments, gs, as_);
            write_imr(path, &s, &h)
        }
    }
}

/// The refusal to write a device export: vimu reads these files but makes none.
fn read_only(name: &str, device: &str) -> Error {
    Error::Options(format!(
        "IMU format {name} ({device} export) is read-only; write vimu, text, kf-gins, imr or npy instead"
    ))
}

/// The most samples [`resample`] produces.
pub const MAX_RESAMPLED: usize = 1 << 31;

/// Resamples onto a uniform grid of `hz`. Rates: linear interpolation, grid from the first
/// stamp to the last. Increments: the cumulative angle and velocity are interpolated
/// linearly (rate constant within each source interval) and differenced, so the total
/// increment over the common span is kept; the grid starts where the first interval starts.
pub fn resample(series: &ImuSeries, hz: f64) -> Result<ImuSeries> {
    if !(hz.is_finite() && hz > 0.0) {
        return Err(Error::Options(format!("resample rate {hz} Hz is not positive")));
    }
    let step = 1.0 / hz;
    let span = {
        let t = series.times();
        match (t.first(), t.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    };
    let out_len = span * hz;
    if out_len.is_nan() || out_len >= MAX_RESAMPLED as f64 {
        return Err(Error::Options(format!(
            "resampling {span} s at {hz} Hz would give {out_len:.3e} samples (limit {MAX_RESAMPLED})"
        )));
    }
    match series {
        ImuSeries::Rates(v) => {
            if v.len() < 2 {
                return Err(Error::Options("resampling needs at least two samples".into()));
            }
            let (t0, t1) = (v[0].t, v[v.len() - 1].t);
            let n = ((t1 - t0) * hz + 1e-9).floor() as usize + 1;
            let mut out = Vec::with_capacity(n);
            let mut j = 0;
            for k in 0..n {
                let t = t0 + k as f64 * step;
                while j + 2 < v.len() && v[j + 1].t <= t {
                    j += 1;
                }
                let (a, b) = (&v[j], &v[j + 1]);
                let w = ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0);
                out.push(RateSample {
                    t,
                    gyro: a.gyro.lerp(&b.gyro, w),
                    accel: a.accel.lerp(&b.accel, w),
                });
            }
            Ok(ImuSeries::Rates(out))
        }
        ImuSeries::Increments(v) => {
            if v.is_empty() {
                return Err(Error::Options("resampling needs at least one sample".into()));
            }
            // Cumulative knots: (time, angle, velocity).
            let mut knots = Vec::with_capacity(v.len() + 1);
            knots.push((v[0].t - v[0].dt, Vector3::zeros(), Vector3::zeros()));
            for s in v {
                let (_, a, b) = knots[knots.len() - 1];
                knots.push((s.t, a + s.dtheta, b + s.dvel));
            }
            let (t0, t1) = (knots[0].0, knots[knots.len() - 1].0);
            let n = ((t1 - t0) * hz + 1e-9).floor() as usize;
            let at = |t: f64, j: &mut usize| {
                while *j + 2 < knots.len() && knots[*j + 1].0 <= t {
                    *j += 1;
                }
                let (a, b) = (&knots[*j], &knots[*j + 1]);
                let w = ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0);
                (a.1.lerp(&b.1, w), a.2.lerp(&b.2, w))
            };
            let mut j = 0;
            let mut prev = (Vector3::zeros(), Vector3::zeros());
            let mut out = Vec::with_capacity(n);
            for k in 1..=n {
                let t = t0 + k as f64 * step;
                let cur = at(t, &mut j);
                out.push(IncrementSample {
                    t,
                    dt: step,
                    dtheta: cur.0 - prev.0,
                    dvel: cur.1 - prev.1,
                });
                prev = cur;
            }
            if out.is_empty() {
                return Err(Error::Options(format!(
                    "the series is shorter than one interval at {hz} Hz"
                )));
            }
            Ok(ImuSeries::Increments(out))
        }
    }
}
