//! Time scales found in files, and their conversion to the one absolute scale used inside:
//! GPS seconds since the GPS epoch (1980-01-06 00:00:00 GPST), no leap seconds.

/// Seconds in one GPS week.
pub const SECONDS_PER_WEEK: f64 = 604_800.0;
/// The GPS epoch as seconds since 1970-01-01 on a scale without leap seconds.
pub const GPS_EPOCH_UNIX_S: f64 = 315_964_800.0;

/// GPS week and seconds of week to GPS seconds.
pub fn week_sow_to_gps(week: f64, sow: f64) -> f64 {
    week * SECONDS_PER_WEEK + sow
}

/// GPS seconds to GPS week and seconds of week; `week_sow_to_gps` of the result gives `t` back
/// exactly for every t ≥ 0 below 2^52 s.
pub fn gps_to_week_sow(t: f64) -> (f64, f64) {
    let week = (t / SECONDS_PER_WEEK).floor();
    let mut sow = t - week * SECONDS_PER_WEEK;
    let mut week = week;
    // floor of a rounded quotient can be one off at a week boundary.
    if sow < 0.0 {
        week -= 1.0;
        sow = t - week * SECONDS_PER_WEEK;
    } else if sow >= SECONDS_PER_WEEK {
        week += 1.0;
        sow = t - week * SECONDS_PER_WEEK;
    }
    (week, sow)
}

/// "Unix-style GPST" (seconds since 1970-01-01 counted on the GPS scale) to GPS seconds.
pub fn unix_gpst_to_gps(t: f64) -> f64 {
    t - GPS_EPOCH_UNIX_S
}

/// GPS seconds to Unix-style GPST.
pub fn gps_to_unix_gpst(t: f64) -> f64 {
    t + GPS_EPOCH_UNIX_S
}

/// Days from 1970-01-01 to the civil date (proleptic Gregorian), H. Hinnant's algorithm.
pub fn days_from_civil(y: i64, m: u32, d: u32) -> i64 {
    let y = y.clamp(-1_000_000_000, 1_000_000_000);
    let (m, d) = (m.clamp(1, 12), d.min(400));
    let y = if m <= 2 { y - 1 } else { y };
    let era = if y >= 0 { y } else { y - 399 } / 400;
    let yoe = y - era * 400;
    let m = m as i64;
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + d as i64 - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// Civil date of a day count from 1970-01-01 (inverse of [`days_from_civil`]).
pub fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = if z >= 0 { z } else { z - 146_096 } / 146_097;
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (if m <= 2 { y + 1 } else { y }, m, d)
}

/// A calendar date and time of day on the GPS scale to GPS seconds (years within ±10⁹).
pub fn gpst_calendar_to_gps(y: i64, mo: u32, d: u32, h: u32, mi: u32, s: f64) -> f64 {
    let days = days_from_civil(y, mo, d) - days_from_civil(1980, 1, 6);
    (days * 86_400 + h as i64 * 3600 + mi as i64 * 60) as f64 + s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gps_epoch_is_day_3657_after_unix_epoch() {
        assert_eq!(days_from_civil(1980, 1, 6), 3657);
        assert_eq!(days_from_civil(1980, 1, 6) as f64 * 86_400.0, GPS_EPOCH_UNIX_S);
        assert_eq!(civil_from_days(3657), (1980, 1, 6));
        for z in [-800_000i64, -1, 0, 1, 59, 60, 11_016, 20_277, 2_000_000] {
            let (y, m, d) = civil_from_days(z);
            assert_eq!(days_from_civil(y, m, d), z);
        }
    }

    #[test]
    fn calendar_matches_unix_gpst_of_car_file() {
        // 2025-07-08 19:34:18 GPST; 1752003258 s since 1970 on the GPS scale.
        let t = gpst_calendar_to_gps(2025, 7, 8, 19, 34, 18.0);
        assert_eq!(gps_to_unix_gpst(t), 1_752_003_258.0);
        // GPS week 2374 started on Sunday 2025-07-06.
        let (w, sow) = gps_to_week_sow(t);
        assert_eq!(w, 2374.0);
        assert_eq!(sow, 2.0 * 86_400.0 + 19.0 * 3600.0 + 34.0 * 60.0 + 18.0);
    }

    #[test]
    fn week_sow_round_trip_is_exact() {
        for t in [0.0, 604_799.999, 604_800.0, 1_436_038_461.854_003, 1.3e9 + 0.1] {
            let (w, s) = gps_to_week_sow(t);
            assert!((0.0..SECONDS_PER_WEEK).contains(&s));
            assert_eq!(week_sow_to_gps(w, s), t);
        }
    }
}
