//! The sequence IMU file: CSV with a header that tells rates from increments.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use vimu_core::{ImuSeries, IncrementSample, RateSample};

use crate::error::{Error, Result};
use crate::rows::map_csv_rows;
use crate::text::{RowWriter, header_and_body, match_header_line, read_text};
use crate::validate::{Checker, FindingKind, ImuRow, ValidationConfig, ValidationReport, check_imu_rows};

/// Header of a rate IMU file.
pub const RATE_HEADER: &str = "t_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2";
/// Header of an increment IMU file.
pub const INCREMENT_HEADER: &str =
    "t_s,dt_s,dtheta_x_rad,dtheta_y_rad,dtheta_z_rad,dvel_x_m_s,dvel_y_m_s,dvel_z_m_s";

/// Name of the optional last column: the unit's reported temperature.
pub const TEMPERATURE_COLUMN: &str = "temp_c";

/// Which of the two IMU output styles a file or series holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImuKind {
    Rates,
    Increments,
}

impl ImuKind {
    pub fn of(series: &ImuSeries) -> ImuKind {
        match series {
            ImuSeries::Rates(_) => ImuKind::Rates,
            ImuSeries::Increments(_) => ImuKind::Increments,
        }
    }
    pub fn header(self) -> &'static str {
        match self {
            ImuKind::Rates => RATE_HEADER,
            ImuKind::Increments => INCREMENT_HEADER,
        }
    }

    /// The header with the temperature column.
    pub fn header_with_temperature(self) -> String {
        format!("{},{TEMPERATURE_COLUMN}", self.header())
    }
}

/// The reported temperatures of the rows, where the file had a temperature column.
pub(crate) fn rows_temperature(rows: &[ImuRow]) -> Option<Vec<f64>> {
    rows.iter().map(|r| r.temp).collect()
}

pub(crate) fn rows_to_series(rows: Vec<ImuRow>, kind: ImuKind) -> ImuSeries {
    match kind {
        ImuKind::Rates => ImuSeries::Rates(
            rows.into_iter()
                .map(|r| RateSample {
                    t: r.t,
                    gyro: Vector3::from(r.g),
                    accel: Vector3::from(r.a),
                })
                .collect(),
        ),
        ImuKind::Increments => ImuSeries::Increments(
            rows.into_iter()
                .map(|r| IncrementSample {
                    t: r.t,
                    dt: r.dt,
                    dtheta: Vector3::from(r.g),
                    dvel: Vector3::from(r.a),
                })
                .collect(),
        ),
    }
}

/// The columns of a sequence IMU file, from its header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct ImuLayout {
    pub kind: ImuKind,
    /// A `temp_c` column last.
    pub temp: bool,
}

impl ImuLayout {
    pub(crate) fn of_header(ck: &Checker, header: Option<(usize, &str)>) -> Result<Self> {
        let (rt, it) = (
            ImuKind::Rates.header_with_temperature(),
            ImuKind::Increments.header_with_temperature(),
        );
        let (kind, temp) = match match_header_line(ck, header, &[RATE_HEADER, INCREMENT_HEADER, &rt, &it])? {
            0 => (ImuKind::Rates, false),
            1 => (ImuKind::Increments, false),
            2 => (ImuKind::Rates, true),
            _ => (ImuKind::Increments, true),
        };
        Ok(ImuLayout { kind, temp })
    }

    /// The rows of a piece of the body whose first line is line `first_line` of the file.
    pub(crate) fn parse(self, body: &str, first_line: usize) -> crate::rows::MappedRows<ImuRow> {
        let ImuLayout { kind, temp } = self;
        let base = if kind == ImuKind::Rates { 7 } else { 8 };
        let n = base + usize::from(temp);
        map_csv_rows(body, first_line, n, |ln, v| {
            let (dt, g) = match kind {
                ImuKind::Rates => (0.0, 1),
                ImuKind::Increments => (v[1], 2),
            };
            ImuRow {
                line: ln,
                t: v[0],
                dt,
                g: [v[g], v[g + 1], v[g + 2]],
                a: [v[g + 3], v[g + 4], v[g + 5]],
                temp: temp.then(|| v[base]),
            }
        })
    }
}

/// Reads a sequence IMU file strictly: any defect is an error.
pub fn read_imu(path: impl AsRef<Path>) -> Result<ImuSeries> {
    read_imu_with(path, &ValidationConfig::strict()).map(|(s, _)| s)
}

/// Reads a sequence IMU file (plain or gzipped) through the validation pass.
pub fn read_imu_with(
    path: impl AsRef<Path>,
    cfg: &ValidationConfig,
) -> Result<(ImuSeries, ValidationReport)> {
    read_imu_full(path, cfg).map(|f| (f.series, f.report))
}

/// An IMU file as read: the samples, the reported temperature where the file has a
/// `temp_c` column (one per sample), and the validation report.
#[derive(Clone, Debug)]
pub struct ImuFile {
    pub series: ImuSeries,
    pub temp_c: Option<Vec<f64>>,
    pub report: ValidationReport,
}

/// As [`read_imu_with`], keeping the temperature column.
pub fn read_imu_full(path: impl AsRef<Path>, cfg: &ValidationConfig) -> Result<ImuFile> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let mut ck = Checker::new(path, cfg);
    let (header, body, first_line) = header_and_body(&text, &['#']);
    let layout = ImuLayout::of_header(&ck, header)?;
    let parsed = layout.parse(body, first_line);
    drop(text);
    let rows = parsed.checked(&mut ck)?;
    if rows.is_empty() && ck.report.rows_read == 0 {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "header but no data rows".into()));
    }
    let rows = check_imu_rows(rows, layout.kind == ImuKind::Increments, false, &mut ck)?;
    let n = rows.len();
    let temp_c = rows_temperature(&rows);
    Ok(ImuFile {
        series: rows_to_series(rows, layout.kind),
        temp_c,
        report: ck.finish(n),
    })
}

/// Writes an IMU series sample by sample into a temporary file beside `path`; `finish`
/// renames it into place. Dropped without `finish` (or interrupted), it leaves nothing under
/// the final name. Refuses non-finite values and stamps that do not increase.
pub struct ImuWriter {
    w: RowWriter,
    kind: ImuKind,
    count: usize,
    last_t: f64,
    temperature: bool,
}

impl ImuWriter {
    pub fn create(path: impl AsRef<Path>, kind: ImuKind) -> Result<Self> {
        Self::open(path.as_ref(), kind, false)
    }

    /// A file with the `temp_c` column: every sample then needs a temperature
    /// ([`ImuWriter::push_rate_at`], [`ImuWriter::push_increment_at`]).
    pub fn with_temperature(path: impl AsRef<Path>, kind: ImuKind) -> Result<Self> {
        Self::open(path.as_ref(), kind, true)
    }

    fn open(path: &Path, kind: ImuKind, temperature: bool) -> Result<Self> {
        let header = if temperature {
            kind.header_with_temperature()
        } else {
            kind.header().to_string()
        };
        Ok(ImuWriter {
            w: RowWriter::create(path, &header)?,
            kind,
            count: 0,
            last_t: f64::NEG_INFINITY,
            temperature,
        })
    }

    /// Whether the file has the temperature column.
    pub fn has_temperature(&self) -> bool {
        self.temperature
    }

    pub fn kind(&self) -> ImuKind {
        self.kind
    }

    /// Samples written so far.
    pub fn count(&self) -> usize {
        self.count
    }

    fn row(&mut self, vals: &[f64], temp_c: Option<f64>) -> Result<()> {
        let bad = |what: String| Error::Write {
            path: self.w.path().to_path_buf(),
            index: self.count,
            what,
        };
        match (self.temperature, temp_c) {
            (true, None) => {
                return Err(bad(
                    "this file has a temperature column: the sample needs one".into()
                ));
            }
            (false, Some(_)) => return Err(bad("this file has no temperature column".into())),
            _ => {}
        }
        if let Some(v) = vals.iter().chain(&temp_c).find(|v| !v.is_finite()) {
            return Err(bad(format!("non-finite value {v}")));
        }
        if vals[0] <= self.last_t {
            return Err(bad(format!(
                "time {} s does not increase on {} s",
                vals[0], self.last_t
            )));
        }
        self.last_t = vals[0];
        self.w.nums(vals);
        if let Some(t) = temp_c {
            self.w.num(t);
        }
        self.count += 1;
        self.w.end_row()
    }

    fn wrong_kind(&self) -> Error {
        Error::Write {
            path: self.w.path().to_path_buf(),
            index: self.count,
            what: format!("this file holds {:?}", self.kind),
        }
    }

    pub fn push_rate(&mut self, s: &RateSample) -> Result<()> {
        self.push_rate_at(s, None)
    }

    pub fn push_increment(&mut self, s: &IncrementSample) -> Result<()> {
        self.push_increment_at(s, None)
    }

    /// A rate sample with the unit's temperature (°C) where the file has the column.
    pub fn push_rate_at(&mut self, s: &RateSample, temp_c: Option<f64>) -> Result<()> {
        if self.kind != ImuKind::Rates {
            return Err(self.wrong_kind());
        }
        let (g, a) = (s.gyro, s.accel);
        self.row(&[s.t, g.x, g.y, g.z, a.x, a.y, a.z], temp_c)
    }

    /// An increment sample with the unit's temperature (°C) where the file has the column.
    pub fn push_increment_at(&mut self, s: &IncrementSample, temp_c: Option<f64>) -> Result<()> {
        if self.kind != ImuKind::Increments {
            return Err(self.wrong_kind());
        }
        let (g, a) = (s.dtheta, s.dvel);
        self.row(&[s.t, s.dt, g.x, g.y, g.z, a.x, a.y, a.z], temp_c)
    }

    /// Writes every sample of a series of this writer's kind.
    pub fn push_series(&mut self, series: &ImuSeries) -> Result<()> {
        match series {
            ImuSeries::Rates(v) => v.iter().try_for_each(|s| self.push_rate(s)),
            ImuSeries::Increments(v) => v.iter().try_for_each(|s| self.push_increment(s)),
        }
    }

    /// Flushes and renames the file into place; returns its path.
    pub fn finish(self) -> Result<PathBuf> {
        self.w.finish()
    }
}

/// Writes a whole series to a sequence IMU file (atomically).
pub fn write_imu(path: impl AsRef<Path>, series: &ImuSeries) -> Result<()> {
    let mut w = ImuWriter::create(path, ImuKind::of(series))?;
    w.push_series(series)?;
    w.finish().map(|_| ())
}

/// As [`write_imu`], with a `temp_c` column when `temp_c` is given (one value per sample).
pub fn write_imu_with_temperature(
    path: impl AsRef<Path>,
    series: &ImuSeries,
    temp_c: Option<&[f64]>,
) -> Result<()> {
    let Some(temp) = temp_c else {
        return write_imu(path, series);
    };
    let path = path.as_ref();
    if temp.len() != series.len() {
        return Err(Error::Write {
            path: path.to_path_buf(),
            index: temp.len().min(series.len()),
            what: format!("{} temperatures for {} samples", temp.len(), series.len()),
        });
    }
    let mut w = ImuWriter::with_temperature(path, ImuKind::of(series))?;
    match series {
        ImuSeries::Rates(v) => v
            .iter()
            .zip(temp)
            .try_for_each(|(s, t)| w.push_rate_at(s, Some(*t)))?,
        ImuSeries::Increments(v) => v
            .iter()
            .zip(temp)
            .try_for_each(|(s, t)| w.push_increment_at(s, Some(*t)))?,
    }
    w.finish().map(|_| ())
}
