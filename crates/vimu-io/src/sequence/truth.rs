//! Reference trajectory samples and the sequence `truth.csv` file.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::gnss::deg_for;
use crate::error::Result;
use crate::rows::map_csv_rows;
use crate::text::{RowWriter, header_and_body, match_header_line, read_text};
use crate::validate::{
    Checker, FindingKind, ValidationConfig, ValidationReport, order_and_rate, position_ok,
};

/// The true state at one instant. Angles in radians; attitude body-to-NED as roll, pitch, yaw
/// (Z-Y-X Euler angles).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthSample {
    pub t: f64,
    pub lat: f64,
    pub lon: f64,
    pub h: f64,
    pub vel_ned: Vector3<f64>,
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
}

impl TruthSample {
    /// The truth row of a trajectory point (position, NED velocity, attitude as Euler angles).
    pub fn from_point(p: &vimu_core::traj::TrajectoryPoint) -> Self {
        let e = vimu_core::Euler::from_quat(&p.att);
        TruthSample {
            t: p.t,
            lat: p.pos.lat,
            lon: p.pos.lon,
            h: p.pos.h,
            vel_ned: p.vel_ned,
            roll: e.roll,
            pitch: e.pitch,
            yaw: e.yaw,
        }
    }
}

pub const TRUTH_HEADER: &str =
    "t_s,lat_deg,lon_deg,h_m,vel_n_m_s,vel_e_m_s,vel_d_m_s,roll_deg,pitch_deg,yaw_deg";

/// The truth part of the validation pass, closing the report. No data rows at all is an
/// `EmptyFile` error.
pub(crate) fn check_truth(
    rows: Vec<(usize, TruthSample)>,
    mut ck: Checker,
) -> Result<(Vec<TruthSample>, ValidationReport)> {
    if ck.report.rows_read == 0 {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "no data rows".into()));
    }
    let clean = clean_truth_rows(rows, &mut ck)?;
    let s = order_and_rate(clean, |s| s.t, "truth samples", &mut ck)?;
    let n = s.len();
    Ok((s, ck.finish(n)))
}

/// The rows whose values are finite and whose position is on the globe (the others are
/// errors under Strict, dropped under Repair).
pub(crate) fn clean_truth_rows(
    rows: Vec<(usize, TruthSample)>,
    ck: &mut Checker,
) -> Result<Vec<(usize, TruthSample)>> {
    let mut clean = Vec::with_capacity(rows.len());
    for (line, s) in rows {
        let v = [
            s.t,
            s.lat,
            s.lon,
            s.h,
            s.vel_ned.x,
            s.vel_ned.y,
            s.vel_ned.z,
            s.roll,
            s.pitch,
            s.yaw,
        ];
        if position_ok(ck, line, &v, s.lat, s.lon, &[])? {
            clean.push((line, s));
        }
    }
    Ok(clean)
}

/// A parsed `truth.csv` row (angles in the file in degrees), tagged with its line.
pub(crate) fn truth_row(ln: usize, v: &[f64]) -> (usize, TruthSample) {
    (
        ln,
        TruthSample {
            t: v[0],
            lat: v[1].to_radians(),
            lon: v[2].to_radians(),
            h: v[3],
            vel_ned: Vector3::new(v[4], v[5], v[6]),
            roll: v[7].to_radians(),
            pitch: v[8].to_radians(),
            yaw: v[9].to_radians(),
        },
    )
}

pub fn read_truth(path: impl AsRef<Path>) -> Result<Vec<TruthSample>> {
    read_truth_with(path, &ValidationConfig::strict()).map(|(t, _)| t)
}

pub fn read_truth_with(
    path: impl AsRef<Path>,
    cfg: &ValidationConfig,
) -> Result<(Vec<TruthSample>, ValidationReport)> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let mut ck = Checker::new(path, cfg);
    let (header, body, first_line) = header_and_body(&text, &['#']);
    match_header_line(&ck, header, &[TRUTH_HEADER])?;
    let parsed = map_csv_rows(body, first_line, 10, truth_row);
    drop(text);
    let rows = parsed.checked(&mut ck)?;
    check_truth(rows, ck)
}

/// Writes truth samples one by one into a temporary file renamed into place by `finish`.
pub struct TruthWriter {
    w: RowWriter,
}

impl TruthWriter {
    pub fn create(path: impl AsRef<Path>) -> Result<Self> {
        Ok(TruthWriter {
            w: RowWriter::create(path.as_ref(), TRUTH_HEADER)?,
        })
    }

    pub fn push(&mut self, s: &TruthSample) -> Result<()> {
        self.w.nums(&[s.t, deg_for(s.lat), deg_for(s.lon), s.h]);
        self.w.nums(s.vel_ned.as_slice());
        self.w.nums(&[deg_for(s.roll), deg_for(s.pitch), deg_for(s.yaw)]);
        self.w.end_row()
    }

    pub fn finish(self) -> Result<PathBuf> {
        self.w.finish()
    }
}

pub fn write_truth(path: impl AsRef<Path>, samples: &[TruthSample]) -> Result<()> {
    let mut w = TruthWriter::create(path)?;
    for s in samples {
        w.push(s)?;
    }
    w.finish().map(|_| ())
}
