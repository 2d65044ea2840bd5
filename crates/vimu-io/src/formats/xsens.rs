//! Movella (Xsens) DOT CSV exports (`trialNN_dot.csv`, optionally gzipped): read.
//!
//! An optional first line `sep=,` (a spreadsheet's separator hint), a header naming the
//! columns, then one row per sample; every line ends in a comma (an empty last field) and
//! values follow `, `:
//!
//! ```text
//! sep=,
//! PacketCounter,SampleTimeFine,Euler_X,Euler_Y,Euler_Z,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z,
//! 1, 848112901, -5.20, -0.54, 72.85, 0.728, -0.869, 9.682, -0.80, -0.58, 0.10,
//! ```
//!
//! Columns are found by name, so that exports with another selection (`Quat_W..` instead of
//! `Euler_*`) read alike: `SampleTimeFine` (µs of the DOT's own clock), `Acc_X|Y|Z` (specific
//! force, m/s²) and `Gyr_X|Y|Z` (deg/s). The DOT's axes are kept as they are.
//!
//! Known defects of the export, handled here: the first row (packet 0) holds 0 in all six IMU
//! columns, a placeholder rather than a measurement, and is dropped with a `placeholder_row`
//! finding (never an error); `SampleTimeFine` is an unsigned 32-bit counter that wraps after
//! 2^32 µs (71.6 minutes) and is unwrapped.

use std::path::Path;

use vimu_core::ImuSeries;

use crate::error::{Error, Result};
use crate::rows::{RowFormat, map_rows};
use crate::sequence::{ImuKind, rows_to_series};
use crate::text::{Delimiter, columns_by_name, header_and_body, read_text};
use crate::validate::{
    Action, Checker, FindingKind, ImuRow, ValidationConfig, ValidationReport, check_imu_rows,
};

/// The columns read, in the order of the values handed to the row map.
const COLUMNS: [&str; 7] = [
    "SampleTimeFine",
    "Acc_X",
    "Acc_Y",
    "Acc_Z",
    "Gyr_X",
    "Gyr_Y",
    "Gyr_Z",
];

/// Where `SampleTimeFine` wraps, µs.
const WRAP_US: f64 = 4_294_967_296.0;

/// Reads a Movella DOT CSV export through the validation pass: rates, stamps in seconds of
/// the DOT's clock (the unwrapped `SampleTimeFine` / 10⁶).
pub fn read_xsens_dot(
    path: impl AsRef<Path>,
    cfg: &ValidationConfig,
) -> Result<(ImuSeries, ValidationReport)> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let mut ck = Checker::new(path, cfg);
    let (first, mut body, mut first_line) = header_and_body(&text, &[]);
    let Some((mut ln, mut header)) = first else {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "no header and no data".into()));
    };
    if let Some(sep) = header.trim_start().strip_prefix("sep=") {
        if sep.trim() != "," {
            return Err(Error::parse(
                path,
                ln,
                format!("separator {sep:?}: only comma-separated DOT exports are read"),
            ));
        }
        let (h, b, next) = header_and_body(body, &[]);
        let Some((hl, h)) = h else {
            return Err(ck.fatal(FindingKind::EmptyFile, None, "no header after `sep=,`".into()));
        };
        // Line numbers of `body` count from `first_line`.
        (ln, header, body, first_line) = (first_line + hl - 1, h, b, first_line + next - 1);
    }
    let idx = columns_by_name(path, ln, header, Delimiter::Comma, COLUMNS)?;
    let parsed = map_rows(
        body,
        first_line,
        &RowFormat {
            comments: &[],
            delim: Delimiter::Comma,
            columns: &idx,
            n_fields: None,
        },
        |line, v| ImuRow {
            line,
            // The raw count until `unwrap_sample_time` makes it seconds.
            t: v[0],
            dt: f64::NAN,
            g: [v[4].to_radians(), v[5].to_radians(), v[6].to_radians()],
            a: [v[1], v[2], v[3]],
            temp: None,
        },
    );
    drop(text);
    let first_row_parsed = parsed.problems().first().is_none_or(|p| p.0 != 0);
    let mut rows = parsed.checked(&mut ck)?;
    if ck.report.rows_read == 0 {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "header but no data rows".into()));
    }
    if first_row_parsed && rows.first().is_some_and(|r| r.g == [0.0; 3] && r.a == [0.0; 3]) {
        let r = rows.remove(0);
        ck.note_dropped(
            FindingKind::PlaceholderRow,
            Some(r.line),
            "all six IMU values are 0 in the first row: the DOT export's placeholder, not a measurement"
                .into(),
        );
    }
    let rows = unwrap_sample_time(rows, &mut ck)?;
    let rows = check_imu_rows(rows, false, false, &mut ck)?;
    let n = rows.len();
    Ok((rows_to_series(rows, ImuKind::Rates), ck.finish(n)))
}

/// Raw `SampleTimeFine` counts (in `t`) to seconds, adding 2^32 µs at each decrease by more
/// than half the range (a wrap; a smaller decrease is a real step back, which the validation
/// pass reports). A count that is not a whole number in 0..2^32 cannot be unwrapped: an
/// `out_of_range` defect. A non-finite count is left for the validation pass to name.
fn unwrap_sample_time(mut rows: Vec<ImuRow>, ck: &mut Checker) -> Result<Vec<ImuRow>> {
    let mut offset = 0.0;
    let mut prev: Option<f64> = None;
    let mut w = 0;
    for i in 0..rows.len() {
        let mut r = rows[i];
        let raw = r.t;
        if raw.is_finite() {
            if !((0.0..WRAP_US).contains(&raw) && raw.fract() == 0.0) {
                ck.defect(
                    FindingKind::OutOfRange,
                    Some(r.line),
                    || format!("SampleTimeFine {raw} is not a 32-bit count of microseconds"),
                    Action::Dropped,
                )?;
                continue;
            }
            if prev.is_some_and(|p| p - raw > WRAP_US / 2.0) {
                offset += WRAP_US;
            }
            prev = Some(raw);
            // Division, not `* 1e-6`: the stamp is the f64 nearest the exact count (and is
            // written back in its shortest decimal form).
            r.t = (raw + offset) / 1e6;
        }
        rows[w] = r;
        w += 1;
    }
    rows.truncate(w);
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(line: usize, t: f64) -> ImuRow {
        ImuRow {
            line,
            t,
            dt: f64::NAN,
            g: [0.0; 3],
            a: [0.0, 0.0, 9.8],
            temp: None,
        }
    }

    fn stamps(raw: &[f64], cfg: &ValidationConfig) -> Result<Vec<f64>> {
        let mut ck = Checker::new(Path::new("d.csv"), cfg);
        let rows = raw.iter().enumerate().map(|(k, &t)| row(k + 3, t)).collect();
        Ok(unwrap_sample_time(rows, &mut ck)?.iter().map(|r| r.t).collect())
    }

    #[test]
    fn each_wrap_adds_two_to_the_32_microseconds() {
        let top = WRAP_US - 8333.0;
        let t = stamps(
            &[top - 8333.0, top, 0.0, 8333.0, top, 100.0],
            &ValidationConfig::strict(),
        )
        .unwrap();
        let us: Vec<f64> = t.iter().map(|s| (s * 1e6).round()).collect();
        assert_eq!(
            us,
            [
                top - 8333.0,
                top,
                WRAP_US,
                WRAP_US + 8333.0,
                WRAP_US + top,
                2.0 * WRAP_US + 100.0
            ]
        );
    }

    #[test]
    fn a_small_step_back_is_not_a_wrap() {
        // Left for the validation pass to call time_backwards.
        let t = stamps(&[2e9, 1.9e9], &ValidationConfig::strict()).unwrap();
        assert_eq!(t, [2000.0, 1900.0]);
    }

    #[test]
    fn a_count_outside_32_bits_is_out_of_range_at_its_line() {
        for bad in [-1.0, WRAP_US, 12.5] {
            match stamps(&[10.0, bad], &ValidationConfig::strict()) {
                Err(Error::Invalid { kind, line, .. }) => {
                    assert_eq!((kind, line), (FindingKind::OutOfRange, Some(4)), "{bad}")
                }
                other => panic!("{bad}: {other:?}"),
            }
            assert_eq!(
                stamps(&[10.0, bad], &ValidationConfig::repair()).unwrap(),
                [10e-6]
            );
        }
        // NaN passes through for check_imu_rows to report as a non-finite time.
        assert!(stamps(&[f64::NAN], &ValidationConfig::strict()).unwrap()[0].is_nan());
    }
}
