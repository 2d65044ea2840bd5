//! KF-GINS text files (whitespace separated, no header):
//!
//! * IMU: `sow dtheta_x dtheta_y dtheta_z dvel_x dvel_y dvel_z` (s, rad, m/s; increments over
//!   the interval ending at the stamp). The interval is the stamp difference; the first
//!   sample takes the second one's.
//! * GNSS positions: `sow lat_deg lon_deg h_m std_n_m std_e_m std_u_m`.
//! * Reference navigation: `week sow lat_deg lon_deg h_m vn ve vd roll_deg pitch_deg yaw_deg`.

use std::path::Path;

use nalgebra::Vector3;
use vimu_core::{ImuSeries, IncrementSample};

use super::generic::{TextImuSpec, read_text_imu, write_maybe_gz};
use crate::error::{Error, Result};
use crate::rows::numeric_row;
use crate::sequence::{GnssFix, GnssStatus, TruthSample, check_fixes, check_truth, deg_for};
use crate::text::{Delimiter, data_lines, fmt_f64, read_text};
use crate::time::{gps_to_week_sow, week_sow_to_gps};
use crate::validate::{Checker, FindingKind, ValidationConfig, ValidationReport};

pub fn read_kfgins_imu(
    path: impl AsRef<Path>,
    cfg: &ValidationConfig,
) -> Result<(ImuSeries, ValidationReport)> {
    read_text_imu(path, &TextImuSpec::kf_gins(), cfg)
}

/// Writes increments; their intervals are not stored (KF-GINS derives them from the stamps).
pub fn write_kfgins_imu(path: impl AsRef<Path>, samples: &[IncrementSample]) -> Result<()> {
    write_rows(
        path.as_ref(),
        samples.iter().map(|s| {
            vec![
                s.t, s.dtheta.x, s.dtheta.y, s.dtheta.z, s.dvel.x, s.dvel.y, s.dvel.z,
            ]
        }),
    )
}

fn write_rows(path: &Path, rows: impl Iterator<Item = Vec<f64>>) -> Result<()> {
    let mut out = String::new();
    for r in rows {
        for (i, v) in r.into_iter().enumerate() {
            if i > 0 {
                out.push(' ');
            }
            fmt_f64(&mut out, v);
        }
        out.push('\n');
    }
    write_maybe_gz(path, out.as_bytes())
}

/// Reads every data line of a whitespace file with exactly `n` numeric fields.
fn numeric_lines<const N: usize>(path: &Path, ck: &mut Checker) -> Result<Vec<(usize, [f64; N])>> {
    let text = read_text(path)?;
    let idx: Vec<usize> = (0..N).collect();
    let mut f = Vec::with_capacity(N + 1);
    let mut out = Vec::new();
    for (ln, line) in data_lines(&text, &['#', '%']) {
        ck.report.rows_read += 1;
        let mut v = [0.0; N];
        if numeric_row(ck, ln, line, Delimiter::Whitespace, &idx, Some(N), &mut f, &mut v)? {
            out.push((ln, v));
        }
    }
    if ck.report.rows_read == 0 {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "no data lines".into()));
    }
    Ok(out)
}

/// Reads a KF-GINS GNSS position file; status `unknown`, satellites 0 (not in the format).
pub fn read_kfgins_gnss(
    path: impl AsRef<Path>,
    cfg: &ValidationConfig,
) -> Result<(Vec<GnssFix>, ValidationReport)> {
    let path = path.as_ref();
    let mut ck = Checker::new(path, cfg);
    let rows = numeric_lines::<7>(path, &mut ck)?
        .into_iter()
        .map(|(ln, v)| {
            (
                ln,
                GnssFix {
                    t: v[0],
                    lat: v[1].to_radians(),
                    lon: v[2].to_radians(),
                    h: v[3],
                    std_ned: Vector3::new(v[4], v[5], v[6]),
                    status: GnssStatus::Unknown,
                    num_sats: 0,
                    vel_ned: None,
                    std_vel: None,
                },
            )
        })
        .collect();
    check_fixes(rows, ck)
}

/// Writes positions only (status, satellites and velocity are not in the format).
pub fn write_kfgins_gnss(path: impl AsRef<Path>, fixes: &[GnssFix]) -> Result<()> {
    write_rows(
        path.as_ref(),
        fixes.iter().map(|f| {
            vec![
                f.t,
                deg_for(f.lat),
                deg_for(f.lon),
                f.h,
                f.std_ned.x,
                f.std_ned.y,
                f.std_ned.z,
            ]
        }),
    )
}

/// Reads a KF-GINS reference navigation file; stamps become GPS seconds (week·604800 + sow).
pub fn read_kfgins_truth(
    path: impl AsRef<Path>,
    cfg: &ValidationConfig,
) -> Result<(Vec<TruthSample>, ValidationReport)> {
    let path = path.as_ref();
    let mut ck = Checker::new(path, cfg);
    let rows = numeric_lines::<11>(path, &mut ck)?
        .into_iter()
        .map(|(ln, v)| {
            (
                ln,
                TruthSample {
                    t: week_sow_to_gps(v[0], v[1]),
                    lat: v[2].to_radians(),
                    lon: v[3].to_radians(),
                    h: v[4],
                    vel_ned: Vector3::new(v[5], v[6], v[7]),
                    roll: v[8].to_radians(),
                    pitch: v[9].to_radians(),
                    yaw: v[10].to_radians(),
                },
            )
        })
        .collect();
    check_truth(rows, ck)
}

/// Writes a reference navigation file; `t` must be GPS seconds (non-negative).
pub fn write_kfgins_truth(path: impl AsRef<Path>, samples: &[TruthSample]) -> Result<()> {
    if let Some((k, s)) = samples
        .iter()
        .enumerate()
        .find(|(_, s)| !s.t.is_finite() || s.t < 0.0)
    {
        return Err(Error::Write {
            path: path.as_ref().to_path_buf(),
            index: k,
            what: format!("time {} s is not GPS seconds", s.t),
        });
    }
    write_rows(
        path.as_ref(),
        samples.iter().map(|s| {
            let (w, sow) = gps_to_week_sow(s.t);
            vec![
                w,
                sow,
                deg_for(s.lat),
                deg_for(s.lon),
                s.h,
                s.vel_ned.x,
                s.vel_ned.y,
                s.vel_ned.z,
                deg_for(s.roll),
                deg_for(s.pitch),
                deg_for(s.yaw),
            ]
        }),
    )
}
