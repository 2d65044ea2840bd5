//! GNSS fixes and the sequence `gnss.csv` file.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::text::{
    Delimiter, RowWriter, data_lines, exact_preimage, match_header, parse_f64, read_text, truncate,
};
use crate::validate::{
    Checker, FindingKind, ValidationConfig, ValidationReport, bad_row, order_and_rate, position_ok,
};

/// Solution status of a fix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GnssStatus {
    /// RTK with integer ambiguities fixed (RTKLIB Q=1).
    Fixed,
    /// RTK float (Q=2).
    Float,
    /// SBAS (Q=3).
    Sbas,
    /// Differential code (Q=4).
    Dgps,
    /// Single point (Q=5).
    Single,
    /// Precise point positioning (Q=6).
    Ppp,
    /// No solution.
    None,
    /// The file does not say (KF-GINS position files).
    Unknown,
}

impl GnssStatus {
    pub fn name(self) -> &'static str {
        match self {
            GnssStatus::Fixed => "fixed",
            GnssStatus::Float => "float",
            GnssStatus::Sbas => "sbas",
            GnssStatus::Dgps => "dgps",
            GnssStatus::Single => "single",
            GnssStatus::Ppp => "ppp",
            GnssStatus::None => "none",
            GnssStatus::Unknown => "unknown",
        }
    }

    /// RTKLIB's quality flag Q.
    pub fn from_rtklib_q(q: u32) -> Option<GnssStatus> {
        Some(match q {
            0 => GnssStatus::None,
            1 => GnssStatus::Fixed,
            2 => GnssStatus::Float,
            3 => GnssStatus::Sbas,
            4 => GnssStatus::Dgps,
            5 => GnssStatus::Single,
            6 => GnssStatus::Ppp,
            _ => return None,
        })
    }
}

impl fmt::Display for GnssStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for GnssStatus {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "fixed" | "fix" => GnssStatus::Fixed,
            "float" => GnssStatus::Float,
            "sbas" => GnssStatus::Sbas,
            "dgps" => GnssStatus::Dgps,
            "single" => GnssStatus::Single,
            "ppp" => GnssStatus::Ppp,
            "none" => GnssStatus::None,
            "unknown" => GnssStatus::Unknown,
            _ => return Err(format!("unknown GNSS status {:?}", truncate(s))),
        })
    }
}

/// One GNSS position (and possibly velocity) fix. Angles in radians.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GnssFix {
    /// Time stamp, s (the sequence's time scale).
    pub t: f64,
    /// Geodetic latitude (WGS84), rad.
    pub lat: f64,
    /// Longitude, rad.
    pub lon: f64,
    /// Ellipsoidal height, m.
    pub h: f64,
    /// Position standard deviations north, east, down (= up), m.
    pub std_ned: Vector3<f64>,
    pub status: GnssStatus,
    /// Satellites used; 0 when the file does not say.
    pub num_sats: u32,
    /// Velocity in NED, m/s.
    pub vel_ned: Option<Vector3<f64>>,
    /// Velocity standard deviations NED, m/s.
    pub std_vel: Option<Vector3<f64>>,
}

pub const GNSS_HEADER: &str = "t_s,lat_deg,lon_deg,h_m,std_n_m,std_e_m,std_u_m,status,num_sats";
pub const GNSS_VEL_HEADER: &str = "vel_n_m_s,vel_e_m_s,vel_d_m_s,std_vn_m_s,std_ve_m_s,std_vd_m_s";

/// Degrees to write for an angle in radians so that reading gives the same bits back where
/// any f64 of degrees does.
pub(crate) fn deg_for(rad: f64) -> f64 {
    exact_preimage(rad, rad.to_degrees(), f64::to_radians)
}

/// The GNSS part of the validation pass (values, ranges, time order, gaps), closing the
/// report. No data rows at all is an `EmptyFile` error.
pub(crate) fn check_fixes(
    rows: Vec<(usize, GnssFix)>,
    mut ck: Checker,
) -> Result<(Vec<GnssFix>, ValidationReport)> {
    if ck.report.rows_read == 0 {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "no data rows".into()));
    }
    let mut clean = Vec::with_capacity(rows.len());
    for (line, f) in rows {
        let mut stds: Vec<f64> = f.std_ned.iter().copied().collect();
        stds.extend(f.std_vel.iter().flat_map(|v| v.iter().copied()));
        let mut vals = vec![f.t, f.lat, f.lon, f.h];
        vals.extend(f.vel_ned.iter().flat_map(|v| v.iter().copied()));
        if position_ok(&mut ck, line, &vals, f.lat, f.lon, &stds)? {
            clean.push((line, f));
        }
    }
    let fixes = order_and_rate(clean, |f| f.t, "GNSS fixes", &mut ck)?;
    let n = fixes.len();
    Ok((fixes, ck.finish(n)))
}

/// Reads `gnss.csv` strictly.
pub fn read_gnss(path: impl AsRef<Path>) -> Result<Vec<GnssFix>> {
    read_gnss_with(path, &ValidationConfig::strict()).map(|(f, _)| f)
}

/// Reads `gnss.csv` (plain or gzipped) through the validation pass.
pub fn read_gnss_with(
    path: impl AsRef<Path>,
    cfg: &ValidationConfig,
) -> Result<(Vec<GnssFix>, ValidationReport)> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let mut ck = Checker::new(path, cfg);
    let mut lines = data_lines(&text, &['#']);
    let vel_header = format!("{GNSS_HEADER},{GNSS_VEL_HEADER}");
    let with_vel = match_header(&ck, &mut lines, &[GNSS_HEADER, &vel_header])? == 1;
    let n = if with_vel { 15 } else { 9 };
    let mut rows = Vec::new();
    let mut f = Vec::with_capacity(16);
    'rows: for (ln, line) in lines {
        ck.report.rows_read += 1;
        Delimiter::Comma.split(line, &mut f);
        if f.len() != n {
            let kind = if f.len() < n {
                FindingKind::ShortRow
            } else {
                FindingKind::LongRow
            };
            let found = f.len();
            bad_row(&mut ck, kind, ln, || format!("{found} fields, {n} expected"))?;
            continue;
        }
        let mut num = [0.0; 15];
        for i in (0..n).filter(|&i| i != 7 && i != 8) {
            if i >= 9 && f[i].is_empty() {
                num[i] = f64::NAN; // velocity not given in this row
                continue;
            }
            match parse_f64(f[i]) {
                Some(v) => num[i] = v,
                None => {
                    let s = f[i];
                    bad_row(&mut ck, FindingKind::NonNumeric, ln, || {
                        format!("field {} {:?} is not a number", i + 1, truncate(s))
                    })?;
                    continue 'rows;
                }
            }
        }
        let status = match f[7].parse::<GnssStatus>() {
            Ok(s) => s,
            Err(e) => {
                bad_row(&mut ck, FindingKind::NonNumeric, ln, || e)?;
                continue;
            }
        };
        let Ok(num_sats) = f[8].parse::<u32>() else {
            let s = f[8];
            bad_row(&mut ck, FindingKind::NonNumeric, ln, || {
                format!("number of satellites {:?} is not a whole number", truncate(s))
            })?;
            continue;
        };
        let opt = |a: usize| {
            let v = Vector3::new(num[a], num[a + 1], num[a + 2]);
            if with_vel && !(f[a].is_empty() && f[a + 1].is_empty() && f[a + 2].is_empty()) {
                Some(v)
            } else {
                None
            }
        };
        rows.push((
            ln,
            GnssFix {
                t: num[0],
                lat: num[1].to_radians(),
                lon: num[2].to_radians(),
                h: num[3],
                std_ned: Vector3::new(num[4], num[5], num[6]),
                status,
                num_sats,
                vel_ned: opt(9),
                std_vel: opt(12),
            },
        ));
    }
    check_fixes(rows, ck)
}

/// Writes fixes one by one into a temporary file renamed into place by `finish`.
pub struct GnssWriter {
    w: RowWriter,
    with_vel: bool,
    count: usize,
}

impl GnssWriter {
    /// `with_velocity`: write the six velocity columns (empty where a fix has none).
    pub fn create(path: impl AsRef<Path>, with_velocity: bool) -> Result<Self> {
        let header = if with_velocity {
            format!("{GNSS_HEADER},{GNSS_VEL_HEADER}")
        } else {
            GNSS_HEADER.to_string()
        };
        let w = RowWriter::create(path.as_ref(), &header)?;
        Ok(GnssWriter {
            w,
            with_vel: with_velocity,
            count: 0,
        })
    }

    pub fn push(&mut self, f: &GnssFix) -> Result<()> {
        if !self.with_vel && (f.vel_ned.is_some() || f.std_vel.is_some()) {
            return Err(Error::Write {
                path: self.w.path().to_path_buf(),
                index: self.count,
                what: "fix has a velocity but the file was created without velocity columns".into(),
            });
        }
        let w = &mut self.w;
        w.nums(&[f.t, deg_for(f.lat), deg_for(f.lon), f.h]);
        w.nums(f.std_ned.as_slice());
        w.text(f.status.name());
        w.text(&f.num_sats.to_string());
        if self.with_vel {
            for v in [f.vel_ned, f.std_vel] {
                match v {
                    Some(v) => w.nums(v.as_slice()),
                    None => (0..3).for_each(|_| w.text("")),
                }
            }
        }
        self.count += 1;
        w.end_row()
    }

    pub fn finish(self) -> Result<PathBuf> {
        self.w.finish()
    }
}

/// Writes `gnss.csv`; velocity columns when any fix has a velocity.
pub fn write_gnss(path: impl AsRef<Path>, fixes: &[GnssFix]) -> Result<()> {
    let with_vel = fixes.iter().any(|f| f.vel_ned.is_some() || f.std_vel.is_some());
    let mut w = GnssWriter::create(path, with_vel)?;
    for f in fixes {
        w.push(f)?;
    }
    w.finish().map(|_| ())
}
