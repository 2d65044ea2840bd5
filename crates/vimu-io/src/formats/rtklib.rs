//! RTKLIB position solutions (`.pos`, as written by rnx2rtkp / RTKPOST): read.
//!
//! Header lines start with `%`; the last one before the data names the columns, e.g.
//! `%  GPST  latitude(deg) longitude(deg) height(m) Q ns sdn(m) sde(m) sdu(m) ... vn(m/s)
//! ve(m/s) vu(m/s) sdvn sdve sdvu ...`. Time as `yyyy/mm/dd hh:mm:ss.sss` or `week tow`,
//! GPST only; position as latitude/longitude in degrees and ellipsoidal height.

use std::path::Path;

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::sequence::{GnssFix, GnssStatus, check_fixes};
use crate::text::{parse_f64, read_text, truncate};
use crate::time::{gpst_calendar_to_gps, week_sow_to_gps};
use crate::validate::{Checker, FindingKind, ValidationConfig, ValidationReport, bad_row};

const DEFAULT_COLUMNS: [&str; 22] = [
    "latitude(deg)",
    "longitude(deg)",
    "height(m)",
    "Q",
    "ns",
    "sdn(m)",
    "sde(m)",
    "sdu(m)",
    "sdne(m)",
    "sdeu(m)",
    "sdun(m)",
    "age(s)",
    "ratio",
    "vn(m/s)",
    "ve(m/s)",
    "vu(m/s)",
    "sdvn",
    "sdve",
    "sdvu",
    "sdvne",
    "sdveu",
    "sdvun",
];

/// Parses `yyyy/mm/dd` and `hh:mm:ss.sss` into GPS seconds.
fn calendar(date: &str, time: &str) -> Option<f64> {
    let mut d = date.split('/');
    let (y, mo, da) = (
        d.next()?.parse::<i64>().ok()?,
        d.next()?.parse::<u32>().ok()?,
        d.next()?.parse::<u32>().ok()?,
    );
    let mut t = time.split(':');
    let (h, mi, s) = (
        t.next()?.parse::<u32>().ok()?,
        t.next()?.parse::<u32>().ok()?,
        parse_f64(t.next()?)?,
    );
    if !(1900..=2500).contains(&y)
        || d.next().is_some()
        || t.next().is_some()
        || !(1..=12).contains(&mo)
        || !(1..=31).contains(&da)
        || h > 23
        || mi > 59
        || !(0.0..61.0).contains(&s)
    {
        return None;
    }
    Some(gpst_calendar_to_gps(y, mo, da, h, mi, s))
}

/// The value of the column `name` in a data row: `Ok(None)` when the file has no such column
/// (or the row ends before it), `Err` when the field is not a number.
fn field(f: &[&str], names: &[String], name: &str) -> std::result::Result<Option<f64>, String> {
    let Some(k) = names.iter().position(|n| n == name) else {
        return Ok(None);
    };
    let Some(s) = f.get(k + 2) else { return Ok(None) };
    parse_f64(s)
        .map(Some)
        .ok_or_else(|| format!("{name} {:?} is not a number", truncate(s)))
}

/// Reads an RTKLIB `.pos` file through the validation pass; stamps become GPS seconds.
pub fn read_rtklib_pos(
    path: impl AsRef<Path>,
    cfg: &ValidationConfig,
) -> Result<(Vec<GnssFix>, ValidationReport)> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let mut ck = Checker::new(path, cfg);
    let mut names: Vec<String> = DEFAULT_COLUMNS.iter().map(|s| s.to_string()).collect();
    let mut rows = Vec::new();
    let mut f: Vec<&str> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        let s = line.trim();
        if s.is_empty() {
            continue;
        }
        if let Some(h) = s.strip_prefix('%') {
            if let Some(cols) = header_columns(path, ln, h)? {
                names = cols;
            }
            continue;
        }
        ck.report.rows_read += 1;
        f.clear();
        f.extend(s.split_whitespace());
        match record(&f, &names) {
            Ok(fix) => rows.push((ln, fix)),
            Err((kind, what)) => bad_row(&mut ck, kind, ln, || what)?,
        }
    }
    check_fixes(rows, ck)
}

/// The column names of a `%` line that is the solution header (`None`: another comment);
/// an error for a time system other than GPST or positions other than llh in degrees.
fn header_columns(path: &Path, ln: usize, h: &str) -> Result<Option<Vec<String>>> {
    let toks: Vec<&str> = h.split_whitespace().collect();
    if !toks
        .iter()
        .any(|t| t.starts_with("latitude") || t.starts_with("x-ecef") || t.starts_with("e-baseline"))
    {
        return Ok(None);
    }
    match toks[0] {
        "GPST" => {}
        other => {
            return Err(Error::parse(
                path,
                ln,
                format!(
                    "time system {other}: only GPST solutions are read (UTC needs leap seconds; set RTKLIB's time format to GPST)"
                ),
            ));
        }
    }
    if !toks.contains(&"latitude(deg)") {
        return Err(Error::parse(
            path,
            ln,
            "positions must be latitude/longitude in degrees and height (RTKLIB solution format llh, degrees)",
        ));
    }
    Ok(Some(toks[1..].iter().map(|s| s.to_string()).collect()))
}

/// One solution line's fix, or what is wrong with it.
fn record(f: &[&str], names: &[String]) -> std::result::Result<GnssFix, (FindingKind, String)> {
    if f.len() < 2 + names.len().min(8) {
        return Err((
            FindingKind::ShortRow,
            format!("{} fields, at least {} expected", f.len(), 2 + names.len().min(8)),
        ));
    }
    let t = if f[0].contains('/') {
        calendar(f[0], f[1])
    } else {
        match (parse_f64(f[0]), parse_f64(f[1])) {
            (Some(w), Some(tow)) => Some(week_sow_to_gps(w, tow)),
            _ => None,
        }
    };
    let Some(t) = t else {
        return Err((
            FindingKind::NonNumeric,
            format!(
                "time {:?} is neither yyyy/mm/dd hh:mm:ss nor week tow",
                truncate(&format!("{} {}", f[0], f[1]))
            ),
        ));
    };
    // Position, Q, ns, standard deviations; then velocity and its deviations.
    const KEY_IDX: [usize; 14] = [0, 1, 2, 3, 4, 5, 6, 7, 13, 14, 15, 16, 17, 18];
    let mut vals = [0.0; 14];
    let mut present = [false; 14];
    for (k, &i) in KEY_IDX.iter().enumerate() {
        match field(f, names, DEFAULT_COLUMNS[i]) {
            Ok(Some(v)) => (vals[k], present[k]) = (v, true),
            Ok(None) => {}
            Err(msg) => return Err((FindingKind::NonNumeric, msg)),
        }
    }
    if !present[..8].iter().all(|p| *p) {
        return Err((FindingKind::ShortRow, "a position column is missing".into()));
    }
    let q = vals[3];
    let status = if q.fract() == 0.0 && q >= 0.0 {
        GnssStatus::from_rtklib_q(q as u32)
    } else {
        None
    };
    let Some(status) = status else {
        return Err((
            FindingKind::NonNumeric,
            format!("Q {q} is not an RTKLIB quality flag 0..6"),
        ));
    };
    let ns = vals[4];
    if !(ns.fract() == 0.0 && (0.0..1000.0).contains(&ns)) {
        return Err((
            FindingKind::NonNumeric,
            format!("ns {ns} is not a satellite count"),
        ));
    }
    let vel = present[8] && present[9] && present[10];
    let std_vel =
        (present[11] && present[12] && present[13]).then(|| Vector3::new(vals[11], vals[12], vals[13]));
    Ok(GnssFix {
        t,
        lat: vals[0].to_radians(),
        lon: vals[1].to_radians(),
        h: vals[2],
        std_ned: Vector3::new(vals[5], vals[6], vals[7]),
        status,
        num_sats: ns as u32,
        vel_ned: vel.then(|| Vector3::new(vals[8], vals[9], -vals[10])),
        std_vel: if vel { std_vel } else { None },
    })
}
