//! The sequence IMU file: CSV with a header that tells rates from increments.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use vimu_core::{ImuSeries, IncrementSample, RateSample};

use crate::error::{Error, Result};
use crate::text::{Delimiter, RowWriter, data_lines, match_header, numeric_row, read_text};
use crate::validate::{Checker, FindingKind, ImuRow, ValidationConfig, ValidationReport, check_imu_rows};

/// Header of a rate IMU file.
pub const RATE_HEADER: &str = "t_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2";
/// Header of an increment IMU file.
pub const INCREMENT_HEADER: &str =
    "t_s,dt_s,dtheta_x_rad,dtheta_y_rad,dtheta_z_rad,dvel_x_m_s,dvel_y_m_s,dvel_z_m_s";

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

/// Reads a sequence IMU file strictly: any defect is an error.
pub fn read_imu(path: impl AsRef<Path>) -> Result<ImuSeries> {
    read_imu_with(path, &ValidationConfig::strict()).map(|(s, _)| s)
}

/// Reads a sequence IMU file (plain or gzipped) through the validation pass.
pub fn read_imu_with(
    path: impl AsRef<Path>,
    cfg: &ValidationConfig,
) -> Result<(ImuSeries, ValidationReport)> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let mut ck = Checker::new(path, cfg);
    let mut lines = data_lines(&text, &['#']);
    let kind = match match_header(&ck, &mut lines, &[RATE_HEADER, INCREMENT_HEADER])? {
        0 => ImuKind::Rates,
        _ => ImuKind::Increments,
    };
    let n = if kind == ImuKind::Rates { 7 } else { 8 };
    let idx: Vec<usize> = (0..n).collect();
    let mut rows = Vec::with_capacity(text.len() / 64);
    let mut fields = Vec::with_capacity(n + 1);
    let mut v = [0.0; 8];
    for (ln, line) in lines {
        ck.report.rows_read += 1;
        if !numeric_row(
            &mut ck,
            ln,
            line,
            Delimiter::Comma,
            &idx,
            Some(n),
            &mut fields,
            &mut v[..n],
        )? {
            continue;
        }
        rows.push(if kind == ImuKind::Rates {
            ImuRow {
                line: ln,
                t: v[0],
                dt: 0.0,
                g: [v[1], v[2], v[3]],
                a: [v[4], v[5], v[6]],
            }
        } else {
            ImuRow {
                line: ln,
                t: v[0],
                dt: v[1],
                g: [v[2], v[3], v[4]],
                a: [v[5], v[6], v[7]],
            }
        });
    }
    if rows.is_empty() && ck.report.rows_read == 0 {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "header but no data rows".into()));
    }
    let rows = check_imu_rows(rows, kind == ImuKind::Increments, false, &mut ck)?;
    let n = rows.len();
    Ok((rows_to_series(rows, kind), ck.finish(n)))
}

/// Writes an IMU series sample by sample into a temporary file beside `path`; `finish`
/// renames it into place. Dropped without `finish` (or interrupted), it leaves nothing under
/// the final name. Refuses non-finite values and stamps that do not increase.
pub struct ImuWriter {
    w: RowWriter,
    kind: ImuKind,
    count: usize,
    last_t: f64,
}

impl ImuWriter {
    pub fn create(path: impl AsRef<Path>, kind: ImuKind) -> Result<Self> {
        Ok(ImuWriter {
            w: RowWriter::create(path.as_ref(), kind.header())?,
            kind,
            count: 0,
            last_t: f64::NEG_INFINITY,
        })
    }

    pub fn kind(&self) -> ImuKind {
        self.kind
    }

    /// Samples written so far.
    pub fn count(&self) -> usize {
        self.count
    }

    fn row(&mut self, vals: &[f64]) -> Result<()> {
        let bad = |what: String| Error::Write {
            path: self.w.path().to_path_buf(),
            index: self.count,
            what,
        };
        if let Some(v) = vals.iter().find(|v| !v.is_finite()) {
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
        if self.kind != ImuKind::Rates {
            return Err(self.wrong_kind());
        }
        let (g, a) = (s.gyro, s.accel);
        self.row(&[s.t, g.x, g.y, g.z, a.x, a.y, a.z])
    }

    pub fn push_increment(&mut self, s: &IncrementSample) -> Result<()> {
        if self.kind != ImuKind::Increments {
            return Err(self.wrong_kind());
        }
        let (g, a) = (s.dtheta, s.dvel);
        self.row(&[s.t, s.dt, g.x, g.y, g.z, a.x, a.y, a.z])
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
