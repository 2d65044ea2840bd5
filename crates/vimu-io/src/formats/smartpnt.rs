//! The SmartPNT layout (as read by third-party code; see `docs/formats.md` for what could not
//! be checked against a vendor file):
//!
//! * `<IMU>.imr`: NovAtel Inertial Explorer raw IMU binary. A 512-byte little-endian header,
//!   then 32-byte records `f64 GPS seconds of week, i32 gx gy gz ax ay az`. Gyro counts times
//!   `gyro_scale` are deg/s (or deg per sample when `delta_theta`), accelerometer counts times
//!   `accel_scale` are m/s² (or m/s per sample when `delta_velocity`).
//! * `*GroundTruth.txt`: Inertial Explorer text export, whitespace separated, at least 24
//!   columns: 0 GPS week, 1 seconds of week, 9-11 ECEF X Y Z (m), 15-17 ECEF velocity (m/s),
//!   21-23 heading, pitch, roll (deg).
//! * `README.xml`: `<ROVE>` entries with `<ID>`, `<SINS_IMUType>`, `<SINS_RotAngle_IMU>`
//!   (three mounting angles, deg), `<SINS_LeverArm_GNSS>` (three values, m, IMU to antenna).

use std::path::Path;

use nalgebra::Vector3;
use vimu_core::ImuSeries;
use vimu_core::earth::{Geodetic, dcm_ecef_to_ned, ecef_to_geodetic, geodetic_to_ecef};

use crate::error::{Error, Result};
use crate::rows::numeric_row;
use crate::sequence::{ImuKind, TruthSample, check_truth, rows_to_series};
use crate::text::{Delimiter, data_lines, fmt_f64, parse_f64, read_bytes, read_text, write_atomic};
use crate::time::{gps_to_week_sow, week_sow_to_gps};
use crate::validate::{
    Action, Checker, FindingKind, ImuRow, ValidationConfig, ValidationReport, check_imu_rows,
};

pub const IMR_HEADER_LEN: usize = 512;
pub const IMR_RECORD_LEN: usize = 32;

/// The fields of the 512-byte IMR header (NovAtel's published layout).
#[derive(Clone, Debug, PartialEq)]
pub struct ImrHeader {
    /// 0 Intel (little-endian); other values are refused.
    pub is_intel_or_motorola: u8,
    pub version: f64,
    /// Gyro records are angle increments (else rates).
    pub delta_theta: bool,
    /// Accelerometer records are velocity increments (else specific force).
    pub delta_velocity: bool,
    pub data_rate_hz: f64,
    /// deg/s (or deg) per count.
    pub gyro_scale: f64,
    /// m/s² (or m/s) per count.
    pub accel_scale: f64,
    /// 0 unknown, 1 UTC, 2 GPS.
    pub utc_or_gps_time: i32,
    /// 0 unknown, 1 receiver time, 2 corrected time.
    pub rcv_or_corr_time: i32,
    /// Time tag bias as stored (not applied to the stamps).
    pub time_tag_bias: f64,
    pub imu_name: String,
    pub program_name: String,
    /// Creation time: year, month, day, hour, minute, second.
    pub created: [i16; 6],
    pub lever_arm_valid: bool,
    /// Lever arm, mm.
    pub lever_arm_mm: [i32; 3],
}

impl ImrHeader {
    /// A header for increments at `rate_hz` with the given count scales.
    pub fn new(imu_name: &str, rate_hz: f64, delta: bool, gyro_scale: f64, accel_scale: f64) -> Self {
        ImrHeader {
            is_intel_or_motorola: 0,
            version: 8.8,
            delta_theta: delta,
            delta_velocity: delta,
            data_rate_hz: rate_hz,
            gyro_scale,
            accel_scale,
            utc_or_gps_time: 2,
            rcv_or_corr_time: 2,
            time_tag_bias: 0.0,
            imu_name: imu_name.into(),
            program_name: format!("vimu-io {}", env!("CARGO_PKG_VERSION")),
            created: [0; 6],
            lever_arm_valid: false,
            lever_arm_mm: [0; 3],
        }
    }

    pub fn to_bytes(&self) -> [u8; IMR_HEADER_LEN] {
        let mut b = [0u8; IMR_HEADER_LEN];
        b[..8].copy_from_slice(b"$IMURAW\0");
        b[8] = self.is_intel_or_motorola;
        b[9..17].copy_from_slice(&self.version.to_le_bytes());
        b[17..21].copy_from_slice(&(self.delta_theta as i32).to_le_bytes());
        b[21..25].copy_from_slice(&(self.delta_velocity as i32).to_le_bytes());
        b[25..33].copy_from_slice(&self.data_rate_hz.to_le_bytes());
        b[33..41].copy_from_slice(&self.gyro_scale.to_le_bytes());
        b[41..49].copy_from_slice(&self.accel_scale.to_le_bytes());
        b[49..53].copy_from_slice(&self.utc_or_gps_time.to_le_bytes());
        b[53..57].copy_from_slice(&self.rcv_or_corr_time.to_le_bytes());
        b[57..65].copy_from_slice(&self.time_tag_bias.to_le_bytes());
        put_str(&mut b[65..97], &self.imu_name);
        put_str(&mut b[101..133], &self.program_name);
        for (k, v) in self.created.iter().enumerate() {
            b[133 + 2 * k..135 + 2 * k].copy_from_slice(&v.to_le_bytes());
        }
        b[145] = self.lever_arm_valid as u8;
        for (k, v) in self.lever_arm_mm.iter().enumerate() {
            b[146 + 4 * k..150 + 4 * k].copy_from_slice(&v.to_le_bytes());
        }
        b
    }

    pub fn from_bytes(path: &Path, b: &[u8]) -> Result<Self> {
        let bad = |what: String| Error::format(path, what);
        if b.len() < IMR_HEADER_LEN {
            return Err(bad(format!(
                "{} bytes, shorter than the 512-byte IMR header",
                b.len()
            )));
        }
        if &b[..7] != b"$IMURAW" {
            return Err(bad(
                "not a NovAtel IMR file (header does not start with $IMURAW)".into()
            ));
        }
        let f64_at = |o: usize| f64::from_le_bytes(b[o..o + 8].try_into().expect("8 bytes"));
        let i32_at = |o: usize| i32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"));
        let h = ImrHeader {
            is_intel_or_motorola: b[8],
            version: f64_at(9),
            delta_theta: i32_at(17) != 0,
            delta_velocity: i32_at(21) != 0,
            data_rate_hz: f64_at(25),
            gyro_scale: f64_at(33),
            accel_scale: f64_at(41),
            utc_or_gps_time: i32_at(49),
            rcv_or_corr_time: i32_at(53),
            time_tag_bias: f64_at(57),
            imu_name: get_str(&b[65..97]),
            program_name: get_str(&b[101..133]),
            created: std::array::from_fn(|k| i16::from_le_bytes([b[133 + 2 * k], b[134 + 2 * k]])),
            lever_arm_valid: b[145] != 0,
            lever_arm_mm: std::array::from_fn(|k| i32_at(146 + 4 * k)),
        };
        if h.is_intel_or_motorola != 0 {
            return Err(bad(format!(
                "byte order flag {} (Motorola, big-endian) is not supported",
                h.is_intel_or_motorola
            )));
        }
        for (v, what) in [
            (h.data_rate_hz, "data rate"),
            (h.gyro_scale, "gyro scale"),
            (h.accel_scale, "accelerometer scale"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(format!("{what} {v} in the header is not a positive number")));
            }
        }
        Ok(h)
    }
}

fn put_str(dst: &mut [u8], s: &str) {
    let n = s.len().min(dst.len() - 1);
    dst[..n].copy_from_slice(&s.as_bytes()[..n]);
}

fn get_str(b: &[u8]) -> String {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).into_owned()
}

/// Reads an IMR file through the validation pass. Both channels increments: an increment
/// series (interval from the stamps); both rates: a rate series; mixed: rates (increments
/// times the data rate). Stamps are GPS seconds of week as stored; gyro converted to rad.
pub fn read_imr(
    path: impl AsRef<Path>,
    cfg: &ValidationConfig,
) -> Result<(ImrHeader, ImuSeries, ValidationReport)> {
    let path = path.as_ref();
    let b = read_bytes(path)?;
    let h = ImrHeader::from_bytes(path, &b)?;
    let body = &b[IMR_HEADER_LEN..];
    let mut ck = Checker::new(path, cfg);
    if body.is_empty() {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "header but no records".into()));
    }
    let tail = body.len() % IMR_RECORD_LEN;
    if tail != 0 {
        ck.defect(
            FindingKind::ShortRow,
            Some(body.len() / IMR_RECORD_LEN + 1),
            || format!("last record has {tail} of {IMR_RECORD_LEN} bytes (file cut short?)"),
            Action::Dropped,
        )?;
    }
    let both_delta = h.delta_theta && h.delta_velocity;
    let gf = h.gyro_scale
        * if h.delta_theta && !both_delta {
            h.data_rate_hz
        } else {
            1.0
        };
    let af = h.accel_scale
        * if h.delta_velocity && !both_delta {
            h.data_rate_hz
        } else {
            1.0
        };
    let rows: Vec<ImuRow> = body
        .chunks_exact(IMR_RECORD_LEN)
        .enumerate()
        .map(|(k, r)| {
            let c =
                |i: usize| i32::from_le_bytes(r[8 + 4 * i..12 + 4 * i].try_into().expect("4 bytes")) as f64;
            ImuRow {
                line: k + 1,
                t: f64::from_le_bytes(r[..8].try_into().expect("8 bytes")),
                dt: f64::NAN,
                g: [0, 1, 2].map(|i| (c(i) * gf).to_radians()),
                a: [3, 4, 5].map(|i| c(i) * af),
                temp: None,
            }
        })
        .collect();
    ck.report.rows_read = rows.len();
    let rows = check_imu_rows(rows, both_delta, both_delta, &mut ck)?;
    let n = rows.len();
    let kind = if both_delta {
        ImuKind::Increments
    } else {
        ImuKind::Rates
    };
    Ok((h, rows_to_series(rows, kind), ck.finish(n)))
}

/// Writes an IMR file: the series is quantized to the header's count scales (rates for a
/// rate header, increments for an increment header). Values that came from IMR counts with
/// the same scales come back bit-identical.
pub fn write_imr(path: impl AsRef<Path>, series: &ImuSeries, header: &ImrHeader) -> Result<()> {
    let path = path.as_ref();
    let both = header.delta_theta && header.delta_velocity;
    if header.delta_theta != header.delta_velocity || both != (ImuKind::of(series) == ImuKind::Increments) {
        return Err(Error::Options(format!(
            "the IMR header says delta theta {} / delta velocity {} but the series holds {:?}",
            header.delta_theta,
            header.delta_velocity,
            ImuKind::of(series)
        )));
    }
    let mut out = Vec::with_capacity(IMR_HEADER_LEN + series.len() * IMR_RECORD_LEN);
    out.extend_from_slice(&header.to_bytes());
    let rows: Vec<(f64, Vector3<f64>, Vector3<f64>)> = match series {
        ImuSeries::Rates(v) => v.iter().map(|s| (s.t, s.gyro, s.accel)).collect(),
        ImuSeries::Increments(v) => v.iter().map(|s| (s.t, s.dtheta, s.dvel)).collect(),
    };
    for (k, (t, g, a)) in rows.into_iter().enumerate() {
        out.extend_from_slice(&t.to_le_bytes());
        let counts = g
            .iter()
            .map(|x| x.to_degrees() / header.gyro_scale)
            .chain(a.iter().map(|x| x / header.accel_scale));
        for c in counts {
            let r = c.round();
            if !(r.is_finite() && r.abs() <= i32::MAX as f64) {
                return Err(Error::Write {
                    path: path.to_path_buf(),
                    index: k,
                    what: format!("value of {c} counts does not fit an i32 IMR count"),
                });
            }
            out.extend_from_slice(&(r as i32).to_le_bytes());
        }
    }
    write_atomic(path, &out)
}

/// Reads an Inertial Explorer truth export (see the module documentation): stamps become
/// GPS seconds, ECEF position and velocity become geodetic and NED, heading becomes yaw.
/// Lines before the first data line whose first field is not a number are header lines.
pub fn read_ie_truth(
    path: impl AsRef<Path>,
    cfg: &ValidationConfig,
) -> Result<(Vec<TruthSample>, ValidationReport)> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let mut ck = Checker::new(path, cfg);
    let idx = [0, 1, 9, 10, 11, 15, 16, 17, 21, 22, 23];
    let mut v = [0.0; 11];
    let mut f = Vec::with_capacity(32);
    let mut rows = Vec::new();
    let mut in_data = false;
    for (ln, line) in data_lines(&text, &['#', '%']) {
        if !in_data {
            let first = line.split_ascii_whitespace().next().unwrap_or("");
            if parse_f64(first).is_none() {
                continue;
            }
            in_data = true;
        }
        ck.report.rows_read += 1;
        if !numeric_row(
            &mut ck,
            ln,
            line,
            Delimiter::Whitespace,
            &idx,
            None,
            &mut f,
            &mut v,
        )? {
            continue;
        }
        let r = Vector3::new(v[2], v[3], v[4]);
        let p = match ecef_to_geodetic(&r) {
            Ok(p) => p,
            Err(e) => {
                ck.defect(
                    FindingKind::OutOfRange,
                    Some(ln),
                    || e.to_string(),
                    Action::Dropped,
                )?;
                continue;
            }
        };
        let vel_ned = dcm_ecef_to_ned(p.lat, p.lon) * Vector3::new(v[5], v[6], v[7]);
        rows.push((
            ln,
            TruthSample {
                t: week_sow_to_gps(v[0], v[1]),
                lat: p.lat,
                lon: p.lon,
                h: p.h,
                vel_ned,
                roll: v[10].to_radians(),
                pitch: v[9].to_radians(),
                yaw: v[8].to_radians(),
            },
        ));
    }
    check_truth(rows, ck)
}

/// Writes truth in the column layout [`read_ie_truth`] reads (24 columns; the columns it does
/// not read are written as 0: their content in a vendor file is not known here).
pub fn write_ie_truth(path: impl AsRef<Path>, samples: &[TruthSample]) -> Result<()> {
    let mut out = String::from(
        "Week GPSTime 2 3 4 5 6 7 8 X-ECEF Y-ECEF Z-ECEF 12 13 14 VX-ECEF VY-ECEF VZ-ECEF 18 19 20 Heading Pitch Roll\n",
    );
    for s in samples {
        let (w, sow) = gps_to_week_sow(s.t);
        let r = geodetic_to_ecef(&Geodetic {
            lat: s.lat,
            lon: s.lon,
            h: s.h,
        });
        let ve = dcm_ecef_to_ned(s.lat, s.lon).transpose() * s.vel_ned;
        let mut cols = [0.0; 24];
        cols[0] = w;
        cols[1] = sow;
        cols[9..12].copy_from_slice(r.as_slice());
        cols[15..18].copy_from_slice(ve.as_slice());
        cols[21] = s.yaw.to_degrees();
        cols[22] = s.pitch.to_degrees();
        cols[23] = s.roll.to_degrees();
        for (i, c) in cols.iter().enumerate() {
            if i > 0 {
                out.push(' ');
            }
            fmt_f64(&mut out, *c);
        }
        out.push('\n');
    }
    write_atomic(path.as_ref(), out.as_bytes())
}

/// One `<ROVE>` entry of a SmartPNT `README.xml`.
#[derive(Clone, Debug, PartialEq)]
pub struct SmartPntRover {
    pub id: String,
    /// IMU type string, also the stem of the `.imr` file.
    pub imu_type: String,
    /// `SINS_RotAngle_IMU`, deg, as stored (applied as Ry(b)·Rx(g)·Rz(a) by the third-party
    /// reader; not converted here).
    pub rot_angle_imu_deg: [f64; 3],
    /// `SINS_LeverArm_GNSS`, m, vehicle frame, IMU to antenna.
    pub lever_arm_gnss_m: [f64; 3],
}

fn tag<'a>(s: &'a str, name: &str) -> Option<&'a str> {
    let open = format!("<{name}>");
    let close = format!("</{name}>");
    let a = s.find(&open)? + open.len();
    let b = s[a..].find(&close)? + a;
    Some(s[a..b].trim())
}

fn three(path: &Path, s: &str, name: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = s
        .split(|c: char| c == ',' || c == ';' || c.is_whitespace())
        .filter(|x| !x.is_empty())
        .map(|x| parse_f64(x).filter(|v| v.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(|| Error::format(path, format!("<{name}> {s:?} is not three numbers")))?;
    v.try_into()
        .map_err(|_| Error::format(path, format!("<{name}> {s:?} is not three numbers")))
}

/// Reads the `<ROVE>` entries of a SmartPNT `README.xml`.
pub fn read_smartpnt_readme(path: impl AsRef<Path>) -> Result<Vec<SmartPntRover>> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let mut out = Vec::new();
    let mut rest = text.as_str();
    while let Some(a) = rest.find("<ROVE>") {
        let Some(b) = rest[a..].find("</ROVE>") else {
            return Err(Error::format(path, "<ROVE> without </ROVE>"));
        };
        let block = &rest[a + 6..a + b];
        let get = |name: &str| {
            tag(block, name)
                .ok_or_else(|| Error::format(path, format!("<ROVE> entry {} has no <{name}>", out.len() + 1)))
        };
        out.push(SmartPntRover {
            id: get("ID")?.to_string(),
            imu_type: get("SINS_IMUType")?.to_string(),
            rot_angle_imu_deg: three(path, get("SINS_RotAngle_IMU")?, "SINS_RotAngle_IMU")?,
            lever_arm_gnss_m: three(path, get("SINS_LeverArm_GNSS")?, "SINS_LeverArm_GNSS")?,
        });
        rest = &rest[a + b + 7..];
    }
    if out.is_empty() {
        return Err(Error::format(path, "no <ROVE> entries"));
    }
    Ok(out)
}

/// Writes a `README.xml` with the given entries (the fields [`read_smartpnt_readme`] reads).
pub fn write_smartpnt_readme(path: impl AsRef<Path>, rovers: &[SmartPntRover]) -> Result<()> {
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<README>\n");
    let join = |v: &[f64; 3]| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(" ");
    for r in rovers {
        s.push_str(&format!(
            "  <ROVE>\n    <ID>{}</ID>\n    <SINS_IMUType>{}</SINS_IMUType>\n    <SINS_RotAngle_IMU>{}</SINS_RotAngle_IMU>\n    <SINS_LeverArm_GNSS>{}</SINS_LeverArm_GNSS>\n  </ROVE>\n",
            r.id, r.imu_type, join(&r.rot_angle_imu_deg), join(&r.lever_arm_gnss_m)
        ));
    }
    s.push_str("</README>\n");
    write_atomic(path.as_ref(), s.as_bytes())
}
