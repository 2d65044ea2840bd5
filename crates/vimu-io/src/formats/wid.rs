//! The WID data set's Inertial Labs MRU-P + GNSS export (`trialNN_mru.csv`, optionally
//! gzipped): IMU and GNSS read from the one file.
//!
//! ```text
//! Timestamp,Lat_GNSS,Long_GNSS,Height_GNSS,Acc_X,Acc_Y,Acc_Z,Gyro_X,Gyro_Y,Gyro_Z,Magn_X,Magn_Y,Magn_Z
//! 0.0,32.7655346,35.0136362,457.79,-0.07,0.01225,1.0055,0.06,-0.38,0.06,27640.0,13390.0,-33640.0
//! ```
//!
//! Columns are found by name: `Acc_X|Y|Z` (specific force, g), `Gyro_X|Y|Z` (deg/s),
//! `Lat_GNSS`, `Long_GNSS` (deg) and `Height_GNSS` (m); the magnetometer is not read.
//!
//! The `Timestamp` column is wrong (it steps 0.1 s per row while the rows come at about
//! 100 Hz), so it is not read: data row k (0-based, rows that fail to parse included) is
//! stamped k / `rate_hz` with a nominal rate (default [`WID_MRU_RATE_HZ`]). The unit's true
//! clock rate differs from the nominal one; that error is estimated downstream by the pair
//! command (`vimu-pair`), not here. IMU and GNSS stamps of one file share this time line.
//!
//! The GNSS position is repeated on every row between receiver fixes (a new one about every
//! 20 rows, 5 Hz): a fix is taken at the first row and at each row whose position differs
//! from the previous row's. A fix equal to the one before (a stationary receiver at the
//! file's resolution) cannot be told from a repeat and is not seen. Rows with latitude and
//! longitude both 0 (no fix) are skipped.

use std::path::Path;

use nalgebra::Vector3;
use vimu_core::ImuSeries;

use crate::error::{Error, Result};
use crate::rows::{RowFormat, map_rows};
use crate::sequence::{GnssFix, GnssStatus, ImuKind, check_fixes, rows_to_series};
use crate::text::{Delimiter, columns_by_name, header_and_body, read_text};
use crate::validate::{Checker, FindingKind, G0, ImuRow, ValidationConfig, ValidationReport, check_imu_rows};

/// The nominal row rate of the MRU export, Hz (`wid_mru` by name).
pub const WID_MRU_RATE_HZ: f64 = 100.0;

const IMU_COLUMNS: [&str; 6] = ["Acc_X", "Acc_Y", "Acc_Z", "Gyro_X", "Gyro_Y", "Gyro_Z"];
const GNSS_COLUMNS: [&str; 3] = ["Lat_GNSS", "Long_GNSS", "Height_GNSS"];

/// One data row that parsed: its line, its index among all data rows, the values read.
struct Row<const N: usize> {
    line: usize,
    k: usize,
    v: [f64; N],
}

/// Reads the IMU of an MRU export through the validation pass: rates, row k stamped
/// k / `rate_hz` seconds.
pub fn read_wid_mru(
    path: impl AsRef<Path>,
    rate_hz: f64,
    cfg: &ValidationConfig,
) -> Result<(ImuSeries, ValidationReport)> {
    let path = path.as_ref();
    check_rate(rate_hz)?;
    let mut ck = Checker::new(path, cfg);
    let rows: Vec<ImuRow> = read_rows(path, IMU_COLUMNS, &mut ck)?
        .into_iter()
        .map(|r| ImuRow {
            line: r.line,
            t: r.k as f64 / rate_hz,
            dt: f64::NAN,
            g: [r.v[3].to_radians(), r.v[4].to_radians(), r.v[5].to_radians()],
            a: [r.v[0] * G0, r.v[1] * G0, r.v[2] * G0],
            temp: None,
        })
        .collect();
    let rows = check_imu_rows(rows, false, false, &mut ck)?;
    let n = rows.len();
    Ok((rows_to_series(rows, ImuKind::Rates), ck.finish(n)))
}

/// Reads the GNSS fixes of an MRU export through the validation pass: one at each change of
/// position (see the module documentation), stamped as [`read_wid_mru`] stamps the row,
/// with standard deviation `std_m` on each axis, status `fixed`, satellites unknown (0), no
/// velocity.
pub fn read_wid_mru_gnss(
    path: impl AsRef<Path>,
    rate_hz: f64,
    std_m: f64,
    cfg: &ValidationConfig,
) -> Result<(Vec<GnssFix>, ValidationReport)> {
    let path = path.as_ref();
    check_rate(rate_hz)?;
    if !(std_m.is_finite() && std_m > 0.0) {
        return Err(Error::Options(format!(
            "GNSS standard deviation {std_m} m is not positive"
        )));
    }
    let mut ck = Checker::new(path, cfg);
    let mut fixes = Vec::new();
    let mut prev = None;
    for r in read_rows(path, GNSS_COLUMNS, &mut ck)? {
        // A NaN never equals the previous row, so such a row reaches the validation pass.
        let repeat = prev == Some(r.v);
        prev = Some(r.v);
        let [lat, lon, h] = r.v;
        if repeat || (lat == 0.0 && lon == 0.0) {
            continue;
        }
        fixes.push((
            r.line,
            GnssFix {
                t: r.k as f64 / rate_hz,
                lat: lat.to_radians(),
                lon: lon.to_radians(),
                h,
                std_ned: Vector3::repeat(std_m),
                status: GnssStatus::Fixed,
                num_sats: 0,
                vel_ned: None,
                std_vel: None,
            },
        ));
    }
    check_fixes(fixes, ck)
}

fn check_rate(rate_hz: f64) -> Result<()> {
    if rate_hz.is_finite() && rate_hz > 0.0 {
        Ok(())
    } else {
        Err(Error::Options(format!(
            "MRU row rate {rate_hz} Hz is not positive"
        )))
    }
}

/// The header's columns `names` of every data row that parses; a row that does not is a
/// defect of its line (an error under Strict, dropped under Repair) and keeps its place in
/// the row count, so that the rows after it keep their stamps.
fn read_rows<const N: usize>(path: &Path, names: [&str; N], ck: &mut Checker) -> Result<Vec<Row<N>>> {
    let text = read_text(path)?;
    let (header, body, first_line) = header_and_body(&text, &[]);
    let Some((ln, header)) = header else {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "no header and no data".into()));
    };
    let idx = columns_by_name(path, ln, header, Delimiter::Comma, names)?;
    let parsed = map_rows(
        body,
        first_line,
        &RowFormat {
            comments: &[],
            delim: Delimiter::Comma,
            columns: &idx,
            n_fields: None,
        },
        |line, v| (line, std::array::from_fn::<f64, N, _>(|i| v[i])),
    );
    drop(text);
    let bad: Vec<usize> = parsed.problems().iter().map(|p| p.0).collect();
    let rows = parsed.checked(ck)?;
    if ck.report.rows_read == 0 {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "header but no data rows".into()));
    }
    // The i-th row that parsed is data row i plus the number of bad rows before it.
    let mut j = 0;
    Ok(rows
        .into_iter()
        .enumerate()
        .map(|(i, (line, v))| {
            while bad.get(j).is_some_and(|&b| b <= i + j) {
                j += 1;
            }
            Row { line, k: i + j, v }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str, text: &str) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!("vimu-wid-{}-{name}", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p
    }

    const HEADER: &str = "Timestamp,Lat_GNSS,Long_GNSS,Height_GNSS,Acc_X,Acc_Y,Acc_Z,Gyro_X,Gyro_Y,Gyro_Z";

    #[test]
    fn a_dropped_row_keeps_its_place_on_the_time_line() {
        let good = "0,1,2,3,0,0,1,0,0,0";
        let rows = [good, "bad", good, "0,1,2,3,x,0,1,0,0,0", good];
        let p = file("gap", &format!("{HEADER}\n{}\n", rows.join("\n")));
        let (s, rep) = read_wid_mru(&p, 50.0, &ValidationConfig::repair()).unwrap();
        std::fs::remove_file(&p).ok();
        assert_eq!(s.times(), vec![0.0, 2.0 / 50.0, 4.0 / 50.0]);
        assert_eq!((rep.rows_read, rep.samples_kept), (5, 3));
        assert_eq!(
            rep.count(FindingKind::ShortRow) + rep.count(FindingKind::NonNumeric),
            2
        );
    }

    #[test]
    fn fixes_at_changes_of_position_skipping_no_fix_rows() {
        let rows = [
            "0,0,0,0", // no fix
            "0,30.5,114.25,20.0",
            "0,30.5,114.25,20.0",
            "0,30.5,114.25,20.5", // height alone changed
            "0,30.5,114.25,20.5",
            "0,0,0,0",
            "0,30.5,114.25,20.5", // back after no fix: a fix again
        ];
        let text = format!("Timestamp,Lat_GNSS,Long_GNSS,Height_GNSS\n{}\n", rows.join("\n"));
        let p = file("fix", &text);
        let (f, rep) = read_wid_mru_gnss(&p, 10.0, 2.5, &ValidationConfig::strict()).unwrap();
        std::fs::remove_file(&p).ok();
        assert_eq!(f.iter().map(|f| f.t).collect::<Vec<_>>(), [0.1, 0.3, 0.6]);
        assert_eq!(f[1].h, 20.5);
        assert_eq!(f[0].lat, 30.5f64.to_radians());
        assert_eq!(f[0].std_ned, Vector3::repeat(2.5));
        assert_eq!(
            (f[0].status, f[0].num_sats, f[0].vel_ned),
            (GnssStatus::Fixed, 0, None)
        );
        assert_eq!((rep.rows_read, rep.samples_kept), (7, 3));
    }

    #[test]
    fn options_that_cannot_stamp_or_weigh_are_refused() {
        let p = Path::new("never-read.csv");
        let cfg = ValidationConfig::strict();
        for r in [0.0, -100.0, f64::NAN, f64::INFINITY] {
            let e = read_wid_mru(p, r, &cfg).unwrap_err();
            assert!(
                matches!(e, Error::Options(_)) && e.to_string().contains("rate"),
                "{e}"
            );
        }
        let e = read_wid_mru_gnss(p, 100.0, 0.0, &cfg).unwrap_err();
        assert!(
            matches!(e, Error::Options(_)) && e.to_string().contains("deviation"),
            "{e}"
        );
    }
}
