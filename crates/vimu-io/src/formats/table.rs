//! GNSS fixes and reference solutions in generic delimited text: a column map names what each
//! field is, in which unit and frame, so that a file from any receiver or post-processing tool
//! reads without a conversion script. The IMU counterpart is [`super::generic`].
//!
//! Column names (`_` skips a field):
//!
//! * both: `t` (with `time`, `time_unit_s`; `week` for `time = "week-sow"`), `lat`, `lon`
//!   (in `angle_unit`), `h` (ellipsoidal height, m);
//! * GNSS: `std_n`, `std_e`, `std_u` (or `std_d`, the same number; or `std` for all three), m;
//!   optional `q` (RTKLIB quality: 1 fixed, 2 float, 5 single ...) and `ns` (satellites);
//! * truth: velocity as `vn`, `ve`, `vd` (NED) or `ve`, `vn`, `vu` (ENU), m/s; attitude as
//!   `roll`, `pitch` and one heading column in `angle_unit`: `yaw` (clockwise from north, the
//!   NED yaw and a receiver's heading), `yaw_ccw` (counter-clockwise from north, as ENU
//!   right-forward-up systems such as PSINS give it) or `yaw_ccw_east` (counter-clockwise
//!   from east, an ENU forward-left-up body). Roll and pitch have the same sign in NED and ENU
//!   conventions (right side down, nose up positive).

use std::path::Path;

use nalgebra::Vector3;
use serde::Deserialize;

use super::generic::{AngleUnit, HeaderMode, TimeInput};
use crate::error::{Error, Result};
use crate::rows::numeric_row;
use crate::sequence::{GnssFix, GnssStatus, TruthSample, check_fixes, check_truth};
use crate::text::{Delimiter, data_lines, parse_f64, read_text};
use crate::time::{unix_gpst_to_gps, week_sow_to_gps};
use crate::validate::{Checker, ValidationConfig, ValidationReport};

/// A text table's layout: the column map and how to read its time and angles.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextTableSpec {
    /// Comma-separated column names, in file order (see the module documentation).
    pub columns: String,
    /// `deg` (default) or `rad`, for latitude, longitude and attitude.
    #[serde(default = "deg", deserialize_with = "by_name")]
    pub angle_unit: AngleUnit,
    /// `seconds` (default), `week-sow` or `unix-gpst`.
    #[serde(default, deserialize_with = "by_name")]
    pub time: TimeInput,
    /// Seconds per unit of the `t` column.
    #[serde(default = "one")]
    pub time_unit_s: f64,
    /// `auto` (default), `comma`, `whitespace`, `semicolon` or `tab`.
    #[serde(default = "auto", deserialize_with = "by_name")]
    pub delimiter: Delimiter,
    /// `auto` (default: a first line with a non-number is a header), `present` or `absent`.
    #[serde(default, deserialize_with = "by_name")]
    pub header: HeaderMode,
}

fn deg() -> AngleUnit {
    AngleUnit::Deg
}

pub(crate) fn auto() -> Delimiter {
    Delimiter::Auto
}

pub(crate) fn one() -> f64 {
    1.0
}

/// A value by the name the command line takes (`week-sow`, `m/s2`, ...).
pub(crate) fn by_name<'de, D, T>(d: D) -> std::result::Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    T: std::str::FromStr<Err = String>,
{
    let s = String::deserialize(d)?;
    s.parse().map_err(serde::de::Error::custom)
}

impl TextTableSpec {
    /// A spec with degrees, seconds and automatic delimiter and header.
    pub fn new(columns: &str) -> Self {
        TextTableSpec {
            columns: columns.into(),
            angle_unit: AngleUnit::Deg,
            time: TimeInput::Seconds,
            time_unit_s: 1.0,
            delimiter: Delimiter::Auto,
            header: HeaderMode::Auto,
        }
    }

    fn names(&self) -> Vec<&str> {
        self.columns.split(',').map(str::trim).collect()
    }

    /// The column map checked against `known` names (each known, none twice, a `week` column
    /// exactly with `week-sow` time) and the time unit.
    fn columns(&self, known: &[&str]) -> Result<Columns<'_>> {
        let names = self.names();
        for (i, n) in names.iter().enumerate() {
            if *n != "_" && !known.contains(n) {
                return Err(Error::Options(format!(
                    "column {} {n:?} of {:?}: known names are {}, and _ to skip",
                    i + 1,
                    self.columns,
                    known.join(", ")
                )));
            }
            if *n != "_" && names[..i].contains(n) {
                return Err(Error::Options(format!(
                    "column {n:?} appears twice in {:?}",
                    self.columns
                )));
            }
        }
        if (self.time == TimeInput::WeekSow) != names.contains(&"week") {
            return Err(Error::Options(
                "time week-sow and a `week` column go together".into(),
            ));
        }
        if !(self.time_unit_s.is_finite() && self.time_unit_s > 0.0) {
            return Err(Error::Options(format!(
                "time_unit_s {} is not positive",
                self.time_unit_s
            )));
        }
        Ok(Columns(names))
    }

    fn angle(&self, v: f64) -> f64 {
        match self.angle_unit {
            AngleUnit::Deg => v.to_radians(),
            AngleUnit::Rad => v,
        }
    }

    fn time_s(&self, t: f64, week: Option<f64>) -> f64 {
        let t = t * self.time_unit_s;
        match self.time {
            TimeInput::Seconds => t,
            TimeInput::WeekSow => week_sow_to_gps(week.unwrap_or(0.0), t),
            TimeInput::UnixGpst => unix_gpst_to_gps(t),
        }
    }
}

/// The numeric rows of a table: for each data line, the values of the fields at `idx`.
fn rows(
    path: &Path,
    spec: &TextTableSpec,
    idx: &[usize],
    ck: &mut Checker,
) -> Result<Vec<(usize, Vec<f64>)>> {
    let text = read_text(path)?;
    let mut lines = data_lines(&text, &['#', '%']).peekable();
    let first = lines.peek().map(|(_, l)| *l).unwrap_or("");
    let delim = spec.delimiter.resolve(first);
    let mut fields = Vec::new();
    let header = match spec.header {
        HeaderMode::Present => true,
        HeaderMode::Absent => false,
        HeaderMode::Auto => {
            delim.split(first, &mut fields);
            fields.iter().any(|f| parse_f64(f.trim()).is_none())
        }
    };
    if header {
        lines.next();
    }
    let n_fields = Some(spec.names().len());
    let mut out = Vec::new();
    let mut v = vec![0.0; idx.len()];
    for (ln, line) in lines {
        ck.report.rows_read += 1;
        if numeric_row(ck, ln, line, delim, idx, n_fields, &mut fields, &mut v)? {
            out.push((ln, v.clone()));
        }
    }
    Ok(out)
}

/// A checked column map.
struct Columns<'a>(Vec<&'a str>);

impl Columns<'_> {
    /// The field index of column `name`, where the map has it.
    fn at(&self, name: &str) -> Option<usize> {
        self.0.iter().position(|n| *n == name)
    }
}

const COMMON: [&str; 5] = ["t", "week", "lat", "lon", "h"];

fn required(idx: &[Option<usize>], names: &[&str], what: &str, spec: &TextTableSpec) -> Result<Vec<usize>> {
    idx.iter()
        .zip(names)
        .map(|(i, n)| {
            i.ok_or_else(|| Error::Options(format!("{what} columns {:?} lack {n:?}", spec.columns)))
        })
        .collect()
}

/// Reads GNSS fixes from a text table through the validation pass.
pub fn read_text_gnss(
    path: impl AsRef<Path>,
    spec: &TextTableSpec,
    cfg: &ValidationConfig,
) -> Result<(Vec<GnssFix>, ValidationReport)> {
    let path = path.as_ref();
    let known = [
        &COMMON[..],
        &["std_n", "std_e", "std_u", "std_d", "std", "q", "ns"],
    ]
    .concat();
    let cols = spec.columns(&known)?;
    let pos = |n: &str| cols.at(n);
    let std_u = pos("std_u").or(pos("std_d"));
    let stds = match (pos("std_n"), pos("std_e"), std_u, pos("std")) {
        (Some(n), Some(e), Some(u), None) => [n, e, u],
        (None, None, None, Some(s)) => [s, s, s],
        _ => {
            return Err(Error::Options(format!(
                "GNSS columns {:?}: give std_n, std_e and std_u (or std_d), or one std",
                spec.columns
            )));
        }
    };
    let mut idx = required(
        &[pos("t"), pos("lat"), pos("lon"), pos("h")],
        &["t", "lat", "lon", "h"],
        "GNSS",
        spec,
    )?;
    idx.extend(stds);
    let mut optional = |i: Option<usize>| {
        i.map(|i| {
            idx.push(i);
            idx.len() - 1
        })
    };
    let slot = [optional(pos("week")), optional(pos("q")), optional(pos("ns"))];
    let mut ck = Checker::new(path, cfg);
    let table = rows(path, spec, &idx, &mut ck)?;
    let mut fixes = Vec::with_capacity(table.len());
    for (ln, v) in table {
        let get = |s: Option<usize>| s.map(|i| v[i]);
        let status = match get(slot[1]) {
            None => GnssStatus::Unknown,
            Some(q) => GnssStatus::from_rtklib_q(q as u32)
                .ok_or_else(|| Error::parse(path, ln, format!("q {q} is not an RTKLIB quality (1 to 6)")))?,
        };
        fixes.push((
            ln,
            GnssFix {
                t: spec.time_s(v[0], get(slot[0])),
                lat: spec.angle(v[1]),
                lon: spec.angle(v[2]),
                h: v[3],
                std_ned: Vector3::new(v[4], v[5], v[6]),
                status,
                num_sats: get(slot[2]).map_or(0, |n| n.max(0.0) as u32),
                vel_ned: None,
                std_vel: None,
            },
        ));
    }
    check_fixes(fixes, ck)
}

/// Reads a reference solution (truth) from a text table through the validation pass.
pub fn read_text_truth(
    path: impl AsRef<Path>,
    spec: &TextTableSpec,
    cfg: &ValidationConfig,
) -> Result<(Vec<TruthSample>, ValidationReport)> {
    let path = path.as_ref();
    let known = [
        &COMMON[..],
        &[
            "vn",
            "ve",
            "vd",
            "vu",
            "roll",
            "pitch",
            "yaw",
            "yaw_ccw",
            "yaw_ccw_east",
        ],
    ]
    .concat();
    let cols = spec.columns(&known)?;
    let pos = |n: &str| cols.at(n);
    let headings: Vec<&str> = ["yaw", "yaw_ccw", "yaw_ccw_east"]
        .into_iter()
        .filter(|n| pos(n).is_some())
        .collect();
    let [heading] = headings[..] else {
        return Err(Error::Options(format!(
            "truth columns {:?}: give exactly one of yaw (clockwise from north), yaw_ccw (counter-clockwise from north), yaw_ccw_east (counter-clockwise from east)",
            spec.columns
        )));
    };
    let (vel, up) = match (pos("vd"), pos("vu")) {
        (Some(_), None) => ("vd", false),
        (None, Some(_)) => ("vu", true),
        _ => {
            return Err(Error::Options(format!(
                "truth columns {:?}: give the velocity as vn, ve, vd (NED) or ve, vn, vu (ENU)",
                spec.columns
            )));
        }
    };
    let names = ["t", "lat", "lon", "h", "vn", "ve", vel, "roll", "pitch", heading];
    let mut idx = required(&names.map(pos), &names, "truth", spec)?;
    let week = pos("week").map(|i| {
        idx.push(i);
        idx.len() - 1
    });
    let mut ck = Checker::new(path, cfg);
    let table = rows(path, spec, &idx, &mut ck)?;
    let samples = table
        .into_iter()
        .map(|(ln, v)| {
            let h = spec.angle(v[9]);
            let yaw = match heading {
                "yaw" => h,
                "yaw_ccw" => -h,
                _ => std::f64::consts::FRAC_PI_2 - h,
            };
            let yaw = (yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            (
                ln,
                TruthSample {
                    t: spec.time_s(v[0], week.map(|i| v[i])),
                    lat: spec.angle(v[1]),
                    lon: spec.angle(v[2]),
                    h: v[3],
                    vel_ned: Vector3::new(v[4], v[5], if up { -v[6] } else { v[6] }),
                    roll: spec.angle(v[7]),
                    pitch: spec.angle(v[8]),
                    yaw,
                },
            )
        })
        .collect();
    check_truth(samples, ck)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str, text: &str) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!("vimu-table-{}-{name}", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn the_three_heading_conventions_and_enu_velocity_give_one_ned_state() {
        // Heading 30 deg east of north, moving along it at 10 m/s and climbing at 1 m/s.
        let (s, c) = (30f64.to_radians().sin() * 10.0, 30f64.to_radians().cos() * 10.0);
        let rows = [
            (
                "yaw",
                format!("100.0,30.5,114.25,20.0,{c},{s},-1.0,1.5,-2.0,30.0"),
                "t,lat,lon,h,vn,ve,vd,roll,pitch,yaw",
            ),
            (
                "yaw_ccw",
                format!("100.0,30.5,114.25,20.0,{s},{c},1.0,-2.0,1.5,-30.0"),
                "t,lat,lon,h,ve,vn,vu,pitch,roll,yaw_ccw",
            ),
            (
                "east",
                format!("100.0,30.5,114.25,20.0,{s},{c},1.0,-2.0,1.5,60.0"),
                "t,lat,lon,h,ve,vn,vu,pitch,roll,yaw_ccw_east",
            ),
        ];
        for (name, row, columns) in rows {
            let p = file(name, &format!("{columns}\n{row}\n"));
            let (t, _) =
                read_text_truth(&p, &TextTableSpec::new(columns), &ValidationConfig::strict()).unwrap();
            std::fs::remove_file(&p).ok();
            let x = &t[0];
            assert!(
                (x.yaw - 30f64.to_radians()).abs() < 1e-12,
                "{name}: yaw {}",
                x.yaw.to_degrees()
            );
            assert!(
                (x.roll - 1.5f64.to_radians()).abs() < 1e-12 && (x.pitch + 2f64.to_radians()).abs() < 1e-12,
                "{name}"
            );
            assert!(
                (x.vel_ned - Vector3::new(c, s, -1.0)).norm() < 1e-12,
                "{name}: {:?}",
                x.vel_ned
            );
            assert!((x.lat - 30.5f64.to_radians()).abs() < 1e-15 && x.t == 100.0);
        }
    }

    #[test]
    fn gnss_text_reads_one_std_quality_and_week_seconds() {
        let p = file(
            "gnss",
            "# week sow lat lon h std q\n2374 345600.0 30.5 114.25 20.0 0.02 1\n2374 345601.0 30.5 114.25 20.1 0.5 2\n",
        );
        let mut spec = TextTableSpec::new("week,t,lat,lon,h,std,q");
        spec.time = TimeInput::WeekSow;
        let (f, _) = read_text_gnss(&p, &spec, &ValidationConfig::strict()).unwrap();
        std::fs::remove_file(&p).ok();
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].t, 2374.0 * 604_800.0 + 345_600.0);
        assert_eq!(f[1].std_ned, Vector3::repeat(0.5));
        assert_eq!((f[0].status, f[1].status), (GnssStatus::Fixed, GnssStatus::Float));
    }

    #[test]
    fn a_column_map_that_cannot_be_read_says_why() {
        let p = file("bad", "1 2 3 4\n");
        let strict = ValidationConfig::strict();
        let e = read_text_gnss(&p, &TextTableSpec::new("t,lat,lon,height"), &strict)
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"height\"") && e.contains("std_n"), "{e}");
        let e = read_text_gnss(&p, &TextTableSpec::new("t,lat,lon,h"), &strict)
            .unwrap_err()
            .to_string();
        assert!(e.contains("std_n, std_e and std_u"), "{e}");
        let e = read_text_truth(
            &p,
            &TextTableSpec::new("t,lat,lon,h,vn,ve,vd,roll,pitch,yaw,yaw_ccw"),
            &strict,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("exactly one of yaw"), "{e}");
        std::fs::remove_file(&p).ok();
    }
}
