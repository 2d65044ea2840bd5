//! What a stream's error costs: Table III (RMSE per axis against the aligned reference), and
//! what navigation feels in an outage: open-loop strapdown over windows, the stream and the
//! reference integrated from one state, their difference at the window's end.
//!
//! Both integrations start at rest at 45° N with the attitude levelled from the reference's
//! specific force over the window's first 0.1 s and heading 0. Neither is then the true
//! trajectory (the rig moves), but their difference is what the stream's error adds: to first
//! order it does not depend on the common starting state.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use vimu_core::align::level_from_accel;
use vimu_core::earth::ned_offset;
use vimu_core::{Euler, Geodetic, IncrementSample, Mechanizer, NavState};

use crate::methods::Row;

/// RMSE of each channel against the target.
pub fn rmse(rows: &[Row], target: &[Row]) -> [f64; 6] {
    let n = rows.len().max(1) as f64;
    std::array::from_fn(|c| {
        (rows
            .iter()
            .zip(target)
            .map(|(r, t)| (r[c] - t[c]).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    })
}

/// The error at one window's end.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowError {
    /// Window start, s (the recording's stamps).
    pub start: f64,
    pub length_s: f64,
    /// Attitude error angle, deg.
    pub attitude_deg: f64,
    /// Velocity error magnitude, m/s.
    pub velocity_m_s: f64,
    /// Position error magnitude, m.
    pub position_m: f64,
}

/// Windows of each length in `lengths` (s) starting every `every` s: each start integrates
/// once to the longest window and reads the shorter ones on the way.
pub fn window_errors(
    times: &[f64],
    rows: &[Row],
    target: &[Row],
    lengths: &[f64],
    every: f64,
) -> Vec<WindowError> {
    let n = times.len();
    let Some(&longest) = lengths.iter().max_by(|a, b| a.total_cmp(b)) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    if n < 3 {
        return out;
    }
    let mut start = times[0];
    let mut k0 = 0;
    while start + longest <= times[n - 1] {
        while k0 + 1 < n && times[k0] < start {
            k0 += 1;
        }
        let lev = target[k0..(k0 + 10).min(n)]
            .iter()
            .map(|r| Vector3::new(r[3], r[4], r[5]))
            .sum::<Vector3<f64>>();
        let (roll, pitch) = level_from_accel(&lev);
        let state = NavState {
            t: times[k0],
            pos: Geodetic::from_degrees(45.0, 0.0, 0.0),
            vel_ned: Vector3::zeros(),
            att: Euler::new(roll, pitch, 0.0).to_quat(),
        };
        let (mut ms, mut mr) = (Mechanizer::new(state), Mechanizer::new(state));
        let mut next = lengths.to_vec();
        next.sort_by(f64::total_cmp);
        let mut li = 0;
        let mut k = k0 + 1;
        while k < n && li < next.len() {
            let dt = times[k] - times[k - 1];
            let (Ok(s), Ok(r)) = (
                ms.update(&inc(times[k], dt, &rows[k])),
                mr.update(&inc(times[k], dt, &target[k])),
            ) else {
                break;
            };
            let (s, r) = (*s, *r);
            while li < next.len() && times[k] - times[k0] >= next[li] - 1e-9 {
                out.push(WindowError {
                    start: times[k0],
                    length_s: next[li],
                    attitude_deg: angle(&s.att, &r.att).to_degrees(),
                    velocity_m_s: (s.vel_ned - r.vel_ned).norm(),
                    position_m: ned_offset(&r.pos, &s.pos).norm(),
                });
                li += 1;
            }
            k += 1;
        }
        start += every;
    }
    out
}

fn inc(t: f64, dt: f64, r: &Row) -> IncrementSample {
    IncrementSample {
        t,
        dt,
        dtheta: Vector3::new(r[0], r[1], r[2]) * dt,
        dvel: Vector3::new(r[3], r[4], r[5]) * dt,
    }
}

fn angle(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    (a * b.inverse()).angle()
}

/// Median and 95th percentile (linear between order statistics).
pub fn median_p95(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    (
        vimu_core::stats::quantile_linear(&s, 0.5),
        vimu_core::stats::quantile_linear(&s, 0.95),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_gyro_offset_tilts_and_drifts_as_small_angle_theory_says() {
        // At rest, level, a 0.01 rad/s offset on gyro x: after T s the attitude is 0.01 T rad
        // off, the velocity g (0.01 T²/2) and the position g 0.01 T³/6 (small angles).
        let dt = 0.01;
        let n = 3100;
        let times: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let g = vimu_core::earth::normal_gravity(45f64.to_radians(), 0.0);
        // Specific force at rest in NED-level FRD axes is -g on z; the Earth's rate is on the
        // gyros of both streams alike, so it cancels in the difference.
        let target: Vec<Row> = vec![[0.0, 0.0, 0.0, 0.0, 0.0, -g]; n];
        let rows: Vec<Row> = vec![[0.01, 0.0, 0.0, 0.0, 0.0, -g]; n];
        let w = window_errors(&times, &rows, &target, &[1.0, 10.0, 30.0], 100.0);
        assert_eq!(w.len(), 3);
        for e in &w {
            let t = e.length_s;
            assert!(
                (e.attitude_deg - (0.01 * t).to_degrees()).abs() < 1e-3 * t,
                "{e:?}"
            );
            let v = g * 0.01 * t * t / 2.0;
            assert!((e.velocity_m_s - v).abs() < 0.02 * v + 1e-6, "{e:?} {v}");
            let p = g * 0.01 * t * t * t / 6.0;
            assert!((e.position_m - p).abs() < 0.03 * p + 1e-6, "{e:?} {p}");
        }
        // The same streams give no error at all.
        let same = window_errors(&times, &target, &target, &[10.0], 5.0);
        assert!(same.iter().all(|e| e.attitude_deg == 0.0 && e.position_m == 0.0));
        assert_eq!(same.len(), 5, "starts 0, 5, ..., 20 s fit a 10 s window in 31 s");
    }
}
