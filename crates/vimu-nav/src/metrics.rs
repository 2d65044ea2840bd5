//! Errors against truth and the statistics of the paper's Table IV.
//!
//! Position error: the solution minus the truth in the truth's local East-North-Up frame, m.
//! Attitude error: yaw, pitch and roll differences wrapped to (-180°, 180°], deg. Per axis:
//! RMS, MAX (of the absolute error) and CEP95 (the 95th percentile of the absolute error, as
//! the paper uses the term). Improvement of a solution over a baseline on one statistic:
//! `1 - |(x_e, x_n, x_u)| / |(b_e, b_n, b_u)|` on the norm of the three per-axis values (the
//! paper: 1 - |(0.412, 0.443, 0.761)| / |(0.791, 1.072, 2.162)| = 61.7 %), likewise attitude.

use nalgebra::Vector3;
use serde::Serialize;
use vimu_core::attitude::angle_diff;
use vimu_core::earth::{enu_offset, from_ned_offset};
use vimu_core::{Euler, Geodetic};
use vimu_io::TruthSample;

use crate::NavError;
use crate::solution::NavSample;

/// Axis names in the order of every 6-array here.
pub const AXES: [&str; 6] = ["e", "n", "u", "yaw", "pitch", "roll"];

/// Errors of a solution at the truth's times: E, N, U (m) and yaw, pitch, roll (deg).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ErrorSeries {
    pub t: Vec<f64>,
    pub err: Vec<[f64; 6]>,
}

/// The solution moved from its point to another point `lever` (body frame) away.
pub fn shift_point(samples: &[NavSample], lever: &Vector3<f64>) -> Vec<NavSample> {
    let mut out = samples.to_vec();
    shift_point_in_place(&mut out, lever);
    out
}

/// [`shift_point`] without a copy: a long solution is moved where it is.
pub fn shift_point_in_place(samples: &mut [NavSample], lever: &Vector3<f64>) {
    for s in samples {
        shift_sample(s, lever);
    }
}

/// One sample moved `lever` (body frame) away.
pub fn shift_sample(s: &mut NavSample, lever: &Vector3<f64>) {
    if lever.norm() != 0.0 {
        s.pos = from_ned_offset(&s.pos, &(s.att * lever)).unwrap_or(s.pos);
    }
}

/// Linear interpolation of the solution at `t` (slerp for attitude); `None` outside its span.
pub fn interpolate(samples: &[NavSample], t: f64) -> Option<NavSample> {
    let k = samples.partition_point(|s| s.t < t);
    if k == samples.len() || (k == 0 && samples[0].t > t) {
        return None;
    }
    if samples[k].t == t || k == 0 {
        return Some(samples[k]);
    }
    let (a, b) = (&samples[k - 1], &samples[k]);
    let w = (t - a.t) / (b.t - a.t);
    let mut o = *a;
    o.t = t;
    o.pos = Geodetic::new(
        a.pos.lat + w * (b.pos.lat - a.pos.lat),
        a.pos.lon + w * angle_diff(b.pos.lon, a.pos.lon),
        a.pos.h + w * (b.pos.h - a.pos.h),
    );
    o.vel_ned = a.vel_ned * (1.0 - w) + b.vel_ned * w;
    o.att = a.att.slerp(&b.att, w);
    Some(o)
}

/// A solution read as truth (for comparing solutions with each other).
pub fn as_truth(samples: &[NavSample]) -> Vec<TruthSample> {
    samples
        .iter()
        .map(|s| {
            let e = Euler::from_quat(&s.att);
            TruthSample {
                t: s.t,
                lat: s.pos.lat,
                lon: s.pos.lon,
                h: s.pos.h,
                vel_ned: s.vel_ned,
                roll: e.roll,
                pitch: e.pitch,
                yaw: e.yaw,
            }
        })
        .collect()
}

impl ErrorSeries {
    /// Errors at every truth time inside the solution's span and at or after `from_t`.
    pub fn compute(solution: &[NavSample], truth: &[TruthSample], from_t: f64) -> Result<Self, NavError> {
        let mut out = ErrorSeries::default();
        for tr in truth.iter().filter(|s| s.t >= from_t) {
            let Some(s) = interpolate(solution, tr.t) else {
                continue;
            };
            out.t.push(tr.t);
            out.err.push(error_at(&s, tr));
        }
        if out.t.is_empty() {
            return Err(no_overlap());
        }
        Ok(out)
    }

    /// Sorted absolute values of one axis (for CDFs and percentiles).
    pub fn sorted_abs(&self, axis: usize) -> Vec<f64> {
        let mut v: Vec<f64> = self.err.iter().map(|e| e[axis].abs()).collect();
        v.sort_by(f64::total_cmp);
        v
    }

    /// Sorted horizontal (E, N) error norms.
    pub fn sorted_horizontal(&self) -> Vec<f64> {
        let mut v: Vec<f64> = self.err.iter().map(|e| e[0].hypot(e[1])).collect();
        v.sort_by(f64::total_cmp);
        v
    }

    pub fn stats(&self) -> Stats {
        let mut sq = [0.0; 6];
        for (a, q) in sq.iter_mut().enumerate() {
            *q = self.err.iter().map(|e| e[a] * e[a]).sum::<f64>();
        }
        Stats::of(&sq, self.err.len(), |a, ranks| {
            let v = self.sorted_abs(a);
            Ok(ranks.iter().map(|&r| v[r]).collect())
        })
        .unwrap_or_default()
    }
}

/// The error of a solution sample `s` against the truth sample `tr` at its time.
pub fn error_at(s: &NavSample, tr: &TruthSample) -> [f64; 6] {
    let d = enu_offset(&Geodetic::new(tr.lat, tr.lon, tr.h), &s.pos);
    let e = Euler::from_quat(&s.att);
    [
        d.x,
        d.y,
        d.z,
        angle_diff(e.yaw, tr.yaw).to_degrees(),
        angle_diff(e.pitch, tr.pitch).to_degrees(),
        angle_diff(e.roll, tr.roll).to_degrees(),
    ]
}

pub(crate) fn no_overlap() -> NavError {
    NavError::Input("solution and truth do not overlap in time: no error can be computed".into())
}

/// The `q` quantile of sorted values, linear between order statistics (CEP95 as the peers
/// report it).
pub use vimu_core::stats::quantile_linear as percentile;

/// RMS, MAX and CEP95 per axis (E, N, U in m; yaw, pitch, roll in deg).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    pub rms: [f64; 6],
    pub max: [f64; 6],
    pub cep95: [f64; 6],
}

impl Stats {
    /// The statistics of `n` epochs from each axis's sum of squared errors and its absolute
    /// errors' order statistics: `at(axis, ranks)` gives the values at the ranks (0-based,
    /// ascending) of the axis's sorted absolute errors, asked for one axis at a time.
    pub fn of(
        sq_sums: &[f64; 6],
        n: usize,
        mut at: impl FnMut(usize, &[usize]) -> Result<Vec<f64>, NavError>,
    ) -> Result<Stats, NavError> {
        let mut s = Stats {
            cep95: [f64::NAN; 6],
            ..Stats::default()
        };
        for (a, q) in sq_sums.iter().enumerate() {
            s.rms[a] = (q / n as f64).sqrt();
            if n == 0 {
                continue;
            }
            let (i, f) = vimu_core::stats::quantile_position(n, 0.95);
            let mut ranks = vec![i, n - 1];
            if i + 1 < n - 1 {
                ranks.insert(1, i + 1);
            }
            ranks.dedup();
            let v = at(a, &ranks)?;
            let value = |r: usize| ranks.iter().position(|&x| x == r).map(|k| v[k]);
            s.max[a] = value(n - 1).unwrap_or(0.0);
            s.cep95[a] = vimu_core::stats::quantile_between(value(i).unwrap_or(f64::NAN), value(i + 1), f);
        }
        Ok(s)
    }

    /// The RMS row as one console line.
    pub fn rms_line(&self) -> String {
        let r = &self.rms;
        format!(
            "RMS E {:.3} N {:.3} U {:.3} m, yaw {:.3} pitch {:.3} roll {:.3} deg",
            r[0], r[1], r[2], r[3], r[4], r[5]
        )
    }

    /// `{"rms": {"e":..,"n":..,"u":..,"yaw":..,"pitch":..,"roll":..}, "max": {..}, "cep95": {..}}`.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "rms": axes_json(&self.rms),
            "max": axes_json(&self.max),
            "cep95": axes_json(&self.cep95),
        })
    }

    pub fn rows(&self) -> [(&'static str, [f64; 6]); 3] {
        [("RMS", self.rms), ("MAX", self.max), ("CEP95", self.cep95)]
    }
}

fn axes_json(v: &[f64; 6]) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    for (k, x) in AXES.iter().zip(v) {
        m.insert((*k).to_string(), serde_json::json!(x));
    }
    serde_json::Value::Object(m)
}

/// `1 - |new| / |base|` on three per-axis values (a fraction; 0.617 is 61.7 %).
pub fn improvement(base: &[f64], new: &[f64]) -> f64 {
    1.0 - norm(new) / norm(base)
}

/// How far `new` went from `base` toward `bound` on the same norms as [`improvement`]:
/// (|base| − |new|) / (|base| − |bound|); 1 reaches the bound, 0 is no better than the base,
/// negative is worse. NaN where base and bound have the same norm (no gap to close).
pub fn gap_closed(base: &[f64], new: &[f64], bound: &[f64]) -> f64 {
    let gap = norm(base) - norm(bound);
    if gap == 0.0 {
        return f64::NAN;
    }
    (norm(base) - norm(new)) / gap
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Several solutions' statistics, the first the baseline.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Table {
    pub names: Vec<String>,
    #[serde(skip)]
    pub stats: Vec<Stats>,
}

/// Statistics of each solution against one truth.
pub fn compare(
    solutions: &[(String, Vec<NavSample>)],
    truth: &[TruthSample],
    from_t: f64,
) -> Result<(Table, Vec<ErrorSeries>), NavError> {
    let mut table = Table::default();
    let mut series = Vec::new();
    for (name, sol) in solutions {
        let e = ErrorSeries::compute(sol, truth, from_t)?;
        table.names.push(name.clone());
        table.stats.push(e.stats());
        series.push(e);
    }
    Ok((table, series))
}

impl Table {
    /// The layout of the paper's Table IV: per statistic one row per solution, E N U,
    /// position improvement, yaw pitch roll, attitude improvement (each solution after the
    /// first against the first).
    pub fn markdown(&self) -> String {
        let mut s = String::from(
            "| Statistics | Solution | E(m) | N(m) | U(m) | Position Improvement | Yaw(deg) | Pitch(deg) | Roll(deg) | Attitude Improvement |\n|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for r in 0..3 {
            for (i, (name, st)) in self.names.iter().zip(&self.stats).enumerate() {
                let (label, v) = st.rows()[r];
                let base = self.stats[0].rows()[r].1;
                let (pi, ai) = if i == 0 {
                    (String::new(), String::new())
                } else {
                    (
                        format!("{:.1}%", 100.0 * improvement(&base[..3], &v[..3])),
                        format!("{:.1}%", 100.0 * improvement(&base[3..], &v[3..])),
                    )
                };
                s.push_str(&format!(
                    "| {} | {} | {:.3} | {:.3} | {:.3} | {} | {:.3} | {:.3} | {:.3} | {} |\n",
                    if i == 0 { label } else { "" },
                    name,
                    v[0],
                    v[1],
                    v[2],
                    pi,
                    v[3],
                    v[4],
                    v[5],
                    ai
                ));
            }
        }
        s
    }

    pub fn to_json(&self) -> serde_json::Value {
        let mut rows = Vec::new();
        for (i, (name, st)) in self.names.iter().zip(&self.stats).enumerate() {
            let mut o = st.to_json();
            o["name"] = serde_json::json!(name);
            if i > 0 {
                let b = &self.stats[0];
                let mut imp = serde_json::Map::new();
                for (label, v) in st.rows() {
                    let bv = b
                        .rows()
                        .iter()
                        .find(|r| r.0 == label)
                        .map(|r| r.1)
                        .unwrap_or_default();
                    imp.insert(
                        label.to_lowercase(),
                        serde_json::json!({
                            "position": improvement(&bv[..3], &v[..3]),
                            "attitude": improvement(&bv[3..], &v[3..]),
                        }),
                    );
                }
                o["improvement"] = serde_json::Value::Object(imp);
            }
            rows.push(o);
        }
        serde_json::json!({ "baseline": self.names.first(), "solutions": rows })
    }
}

/// Horizontal error of the solution (moved to the antenna by `lever`) at the end of each
/// outage, against the last withheld fix in it: `(start, end, error m)`.
pub fn outage_errors(
    solution: &[NavSample],
    gnss: &[vimu_io::GnssFix],
    outages: &[(f64, f64)],
    lever: &Vector3<f64>,
) -> Vec<(f64, f64, f64)> {
    outage_fixes(gnss, outages)
        .into_iter()
        .filter_map(|(a, b, fix)| {
            // Only the two samples the interpolation uses are moved, each as shift_point
            // moves it: the same numbers as moving the whole solution, without its copy.
            let k = solution.partition_point(|s| s.t < fix.t);
            let near = &solution[k.saturating_sub(1)..(k + 1).min(solution.len())];
            Some((a, b, horizontal_error_at(near, fix, lever)?))
        })
        .collect()
}

/// The last fix of each outage that has one: `(start, end, fix)`.
pub fn outage_fixes<'g>(
    gnss: &'g [vimu_io::GnssFix],
    outages: &[(f64, f64)],
) -> Vec<(f64, f64, &'g vimu_io::GnssFix)> {
    outages
        .iter()
        .filter_map(|&(a, b)| Some((a, b, gnss.iter().rev().find(|f| f.t >= a && f.t < b)?)))
        .collect()
}

/// The horizontal error against `fix` of the solution interpolated from `near` (the sample
/// before the fix and the first at or after it) moved by `lever`.
pub fn horizontal_error_at(near: &[NavSample], fix: &vimu_io::GnssFix, lever: &Vector3<f64>) -> Option<f64> {
    let s = interpolate(&shift_point(near, lever), fix.t)?;
    let d = enu_offset(&Geodetic::new(fix.lat, fix.lon, fix.h), &s.pos);
    Some(d.x.hypot(d.y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn improvement_reproduces_the_papers_table_iv() {
        // RMS rows of Table IV.
        let p = improvement(&[0.791, 1.072, 2.162], &[0.412, 0.443, 0.761]);
        let a = improvement(&[0.393, 0.014, 0.017], &[0.070, 0.007, 0.008]);
        assert_eq!(format!("{:.1}", 100.0 * p), "61.7");
        assert_eq!(format!("{:.1}", 100.0 * a), "82.0");
        // MAX and CEP95 rows: the paper's figures are 72.9 / 81.8 / 75.7 / 78.9 %; from the
        // rounded table values the formula gives 72.95 / 81.82 / 75.78 / 78.94 % (the paper
        // truncates, or computed from unrounded values), so within 0.1 point.
        for (base, new, paper) in [
            ([2.900, 2.010, 9.200], [1.858, 1.118, 1.549], 72.9),
            ([0.801, 0.078, 0.069], [0.143, 0.023, 0.024], 81.8),
            ([0.963, 0.677, 6.157], [0.880, 0.719, 1.007], 75.7),
            ([0.575, 0.025, 0.024], [0.120, 0.012, 0.013], 78.9),
        ] {
            let x = 100.0 * improvement(&base, &new);
            assert!((x - paper).abs() <= 0.1, "{x} vs {paper}");
        }
    }

    #[test]
    fn statistics_of_known_errors() {
        // Errors 1..=100 (scaled per axis): RMS sqrt(mean k²), MAX 100, 95th percentile 95.05.
        let mut e = ErrorSeries::default();
        for k in 1..=100 {
            let x = k as f64;
            e.t.push(x);
            e.err.push([x, -x, 2.0 * x, x, 0.0, -x]);
        }
        let s = e.stats();
        let rms = (338350.0f64 / 100.0).sqrt();
        assert!((s.rms[0] - rms).abs() < 1e-9 && (s.rms[2] - 2.0 * rms).abs() < 1e-9);
        assert_eq!(s.max[1], 100.0);
        assert!((s.cep95[5] - 95.05).abs() < 1e-9);
        assert_eq!(s.rms[4], 0.0);
        let j = s.to_json();
        assert_eq!(j["max"]["u"], 200.0);
        assert!(j["cep95"]["roll"].as_f64().is_some());
    }

    #[test]
    fn errors_are_enu_metres_and_wrapped_degrees() {
        let truth_pos = Geodetic::from_degrees(30.0, 114.0, 10.0);
        let truth = vec![TruthSample {
            t: 1.0,
            lat: truth_pos.lat,
            lon: truth_pos.lon,
            h: truth_pos.h,
            vel_ned: Vector3::zeros(),
            roll: 0.0,
            pitch: 0.0,
            yaw: 179.5f64.to_radians(),
        }];
        // 3 m east, 1 m north, 2 m up, yaw -179.5 deg: 1 deg of yaw error, not 359.
        let pos = from_ned_offset(&truth_pos, &Vector3::new(1.0, 3.0, -2.0)).unwrap();
        let s = NavSample {
            t: 0.0,
            pos,
            vel_ned: Vector3::zeros(),
            att: Euler::from_degrees(0.0, 0.0, -179.5).to_quat(),
            std: None,
        };
        let mut s2 = s;
        s2.t = 2.0;
        let e = ErrorSeries::compute(&[s, s2], &truth, 0.0).unwrap();
        let v = e.err[0];
        assert!((v[0] - 3.0).abs() < 1e-6 && (v[1] - 1.0).abs() < 1e-6 && (v[2] - 2.0).abs() < 1e-6);
        assert!((v[3] - 1.0).abs() < 1e-9, "{}", v[3]);
        assert!(ErrorSeries::compute(&[s, s2], &truth, 5.0).is_err());
    }
}
