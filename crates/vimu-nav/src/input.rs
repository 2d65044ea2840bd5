//! Getting IMU and GNSS data ready for the solvers: time offset and mounting, the checks that
//! turn bad input into an error or a reported repair, GNSS outage schedules, and the initial
//! state (given, or aligned on a moving vehicle from GNSS velocity).
//!
//! What is an error and what is repaired (each repair is a line in [`Prepared::repairs`]):
//!
//! * IMU stamps that do not increase, or a non-finite IMU value: error (the sequence readers of
//!   vimu-io already refuse such files; this guards data that come from elsewhere).
//! * An IMU gap longer than [`InputConfig::max_imu_gap_s`]: error. The mechanization would hold
//!   the rate over the gap, which is a silent wrong answer.
//! * GNSS fixes out of order: sorted; duplicated stamps: the first kept; fixes outside the IMU
//!   span: dropped; a fix with a missing (NaN, zero or negative) deviation: error, unless
//!   [`InputConfig::default_gnss_std_m`] is set, in which case that value is used. All reported.
//! * IMU and GNSS that do not overlap in time: error.

use nalgebra::{Matrix3, Vector3};
use vimu_core::align::level_from_accel;
use vimu_core::attitude::wrap_pi;
use vimu_core::earth::{from_ned_offset, ned_offset};
use vimu_core::{Euler, Geodetic, IncrementSample, NavState};
use vimu_io::GnssFix;

use crate::NavError;

/// Current IMU error estimates, SI.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuErrors {
    pub gyro_bias: Vector3<f64>,
    pub accel_bias: Vector3<f64>,
    pub gyro_scale: Vector3<f64>,
    pub accel_scale: Vector3<f64>,
}

impl ImuErrors {
    /// The increment with these errors removed.
    pub fn compensate(&self, s: &IncrementSample) -> IncrementSample {
        IncrementSample {
            t: s.t,
            dt: s.dt,
            dtheta: (s.dtheta - self.gyro_bias * s.dt).component_div(&self.gyro_scale.add_scalar(1.0)),
            dvel: (s.dvel - self.accel_bias * s.dt).component_div(&self.accel_scale.add_scalar(1.0)),
        }
    }
}

/// Input checks and repairs.
#[derive(Clone, Debug, PartialEq)]
pub struct InputConfig {
    /// Longest IMU interval accepted, s.
    pub max_imu_gap_s: f64,
    /// Deviation (m, each axis) to use for fixes that report none; `None`: such fixes are an error.
    pub default_gnss_std_m: Option<f64>,
}

impl Default for InputConfig {
    fn default() -> Self {
        InputConfig {
            max_imu_gap_s: 0.1,
            default_gnss_std_m: None,
        }
    }
}

/// Checked data and what was repaired.
#[derive(Clone, Debug, PartialEq)]
pub struct Prepared {
    pub imu: Vec<IncrementSample>,
    pub gnss: Vec<GnssFix>,
    pub repairs: Vec<String>,
}

/// The rotation from the IMU's axes to the vehicle body frame for a chain of roll-pitch-yaw
/// rotations applied to IMU vectors in order (the mounting convention of
/// [`vimu_io::mounting`]). (On the RTKLIB car drive this order leaves 1.3 deg of mean side
/// slip; the other order 9.3 deg.)
pub use vimu_io::mounting::dcm as mounting_dcm;

/// IMU increments in the vehicle body frame on the GNSS time scale: `t + time_offset_s`, axes
/// rotated by `c_imu_to_vehicle`.
pub fn to_vehicle_frame(
    imu: &[IncrementSample],
    c_imu_to_vehicle: &Matrix3<f64>,
    time_offset_s: f64,
) -> Vec<IncrementSample> {
    imu.iter()
        .map(|s| IncrementSample {
            t: s.t + time_offset_s,
            dt: s.dt,
            dtheta: c_imu_to_vehicle * s.dtheta,
            dvel: c_imu_to_vehicle * s.dvel,
        })
        .collect()
}

/// Checks the IMU and GNSS data and repairs what may be repaired (module documentation).
pub fn prepare(
    imu: Vec<IncrementSample>,
    gnss: Vec<GnssFix>,
    cfg: &InputConfig,
) -> Result<Prepared, NavError> {
    if imu.len() < 2 {
        return Err(NavError::Input(format!(
            "{} IMU samples; need at least 2",
            imu.len()
        )));
    }
    let mut check = ImuCheck::new(cfg);
    for s in &imu {
        check.sample(s)?;
    }
    let (gnss, repairs) = prepare_gnss(gnss, imu[0].t, imu[imu.len() - 1].t, cfg)?;
    Ok(Prepared { imu, gnss, repairs })
}

/// The checks of [`prepare`] on IMU samples that come one at a time.
#[derive(Clone, Debug)]
pub struct ImuCheck {
    max_gap_s: f64,
    k: usize,
    last_t: f64,
}

impl ImuCheck {
    pub fn new(cfg: &InputConfig) -> Self {
        ImuCheck {
            max_gap_s: cfg.max_imu_gap_s,
            k: 0,
            last_t: f64::NAN,
        }
    }

    /// Checks the next sample: finite, a positive interval, a stamp after the previous one
    /// and no longer after it than the accepted gap.
    pub fn sample(&mut self, s: &IncrementSample) -> Result<(), NavError> {
        let k = self.k;
        let finite = s.t.is_finite()
            && s.dt.is_finite()
            && s.dtheta.iter().chain(s.dvel.iter()).all(|v| v.is_finite());
        if !finite || s.dt <= 0.0 {
            return Err(NavError::Input(format!(
                "IMU sample {k} (t = {} s): non-finite value or non-positive interval",
                s.t
            )));
        }
        if k > 0 {
            let gap = s.t - self.last_t;
            if gap <= 0.0 {
                return Err(NavError::Input(format!(
                    "IMU sample {k}: time {} s does not increase on {} s (duplicated or unordered stamps)",
                    s.t, self.last_t
                )));
            }
            if gap > self.max_gap_s {
                return Err(NavError::Input(format!(
                    "IMU gap of {gap:.3} s after t = {} s (longer than the {} s accepted)",
                    self.last_t, self.max_gap_s
                )));
            }
        }
        self.k += 1;
        self.last_t = s.t;
        Ok(())
    }
}

/// The GNSS part of [`prepare`] for an IMU spanning `t0..=t1`: the fixes checked, sorted,
/// without repeated stamps, inside the span, with the repairs made.
pub fn prepare_gnss(
    mut gnss: Vec<GnssFix>,
    t0: f64,
    t1: f64,
    cfg: &InputConfig,
) -> Result<(Vec<GnssFix>, Vec<String>), NavError> {
    let mut repairs = Vec::new();
    if gnss.is_empty() {
        return Err(NavError::Input("no GNSS fixes".into()));
    }
    if gnss.iter().any(|f| !f.t.is_finite()) {
        return Err(NavError::Input("a GNSS fix has a non-finite time".into()));
    }
    if gnss.windows(2).any(|w| w[1].t < w[0].t) {
        gnss.sort_by(|a, b| a.t.total_cmp(&b.t));
        repairs.push("GNSS fixes were out of time order: sorted".into());
    }
    let n0 = gnss.len();
    gnss.dedup_by(|b, a| b.t == a.t);
    if gnss.len() < n0 {
        repairs.push(format!(
            "{} GNSS fixes repeated an earlier stamp: the first of each kept",
            n0 - gnss.len()
        ));
    }
    let (g0, g1) = (gnss[0].t, gnss[gnss.len() - 1].t);
    if g1 < t0 || g0 > t1 {
        return Err(NavError::Input(format!(
            "IMU [{t0}, {t1}] s and GNSS [{g0}, {g1}] s do not overlap in time (time offset or time scale wrong?)"
        )));
    }
    let n1 = gnss.len();
    gnss.retain(|f| f.t >= t0 && f.t <= t1);
    if gnss.len() < n1 {
        repairs.push(format!(
            "{} GNSS fixes outside the IMU span dropped",
            n1 - gnss.len()
        ));
    }
    let mut patched = 0;
    for f in &mut gnss {
        if !(f.lat.is_finite() && f.lon.is_finite() && f.h.is_finite()) {
            return Err(NavError::Input(format!(
                "GNSS fix at t = {} s has a non-finite position",
                f.t
            )));
        }
        if f.std_ned.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            match cfg.default_gnss_std_m {
                Some(d) => {
                    f.std_ned = f.std_ned.map(|s| if s.is_finite() && s > 0.0 { s } else { d });
                    patched += 1;
                }
                None => {
                    return Err(NavError::Input(format!(
                        "GNSS fix at t = {} s has no usable standard deviation ({:?}); give a default deviation to use one",
                        f.t,
                        f.std_ned.as_slice()
                    )));
                }
            }
        }
        if let Some(sv) = f.std_vel
            && sv.iter().any(|s| !(s.is_finite() && *s > 0.0))
        {
            f.std_vel = None;
            f.vel_ned = None;
        }
    }
    if patched > 0 {
        repairs.push(format!(
            "{patched} GNSS fixes without deviations got the default {} m",
            cfg.default_gnss_std_m.unwrap_or_default()
        ));
    }
    Ok((gnss, repairs))
}

/// GNSS outage windows `[start, end)`: `length_s` at the end of every `every_s` counted from
/// `t0` (the filter first converges, then coasts), up to `t_end`.
pub fn outage_windows(t0: f64, t_end: f64, every_s: f64, length_s: f64) -> Result<Vec<(f64, f64)>, NavError> {
    if !(every_s.is_finite() && length_s.is_finite() && every_s > 0.0 && length_s > 0.0 && length_s < every_s)
    {
        return Err(NavError::Input(format!(
            "outage every {every_s} s, length {length_s} s: need 0 < length < every"
        )));
    }
    let mut out = Vec::new();
    let mut k = 1.0;
    loop {
        let end = t0 + k * every_s;
        let start = end - length_s;
        if end > t_end {
            break;
        }
        out.push((start, end));
        k += 1.0;
    }
    Ok(out)
}

/// Whether `t` lies in one of the windows.
pub fn in_outage(t: f64, windows: &[(f64, f64)]) -> bool {
    windows.iter().any(|&(a, b)| t >= a && t < b)
}

/// The initial state of a solver and its 1σ uncertainty.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InitialState {
    /// State of the IMU.
    pub state: NavState,
    /// Position, NED, m.
    pub std_pos: Vector3<f64>,
    /// Velocity, NED, m/s.
    pub std_vel: Vector3<f64>,
    /// Attitude error angles about N, E, D, rad.
    pub std_att: Vector3<f64>,
    /// Initial IMU error estimates (a gyro bias from a static start, say); their uncertainty
    /// is the error model's.
    pub imu_errors: ImuErrors,
}

/// The fix a moving-start alignment of an IMU starting at `t0` uses: the first with
/// `min_speed` of horizontal speed more than 0.5 s after `t0`. The alignment reads the IMU up
/// to 0.5 s after it.
pub fn alignment_fix(t0: f64, gnss: &[GnssFix], min_speed: f64) -> Option<usize> {
    (0..gnss.len()).find(|&k| {
        gnss_velocity(gnss, k).is_some_and(|v| v.x.hypot(v.y) >= min_speed) && gnss[k].t > t0 + 0.5
    })
}

/// A fix's velocity, or the central difference of its neighbours' positions.
fn gnss_velocity(gnss: &[GnssFix], k: usize) -> Option<Vector3<f64>> {
    if let Some(v) = gnss[k].vel_ned {
        return Some(v);
    }
    let (a, b) = (gnss.get(k.checked_sub(1)?)?, gnss.get(k + 1)?);
    let pa = Geodetic::new(a.lat, a.lon, a.h);
    let d = ned_offset(&pa, &Geodetic::new(b.lat, b.lon, b.h));
    Some(d / (b.t - a.t))
}

/// Moving-start alignment: at the first GNSS fix with at least `min_speed` m/s of horizontal
/// speed (velocity from the fix, or from the neighbouring fixes), yaw from the GNSS course,
/// roll and pitch from levelling the mean specific force over ±0.5 s (the vehicle's own
/// acceleration is the error), position of the IMU from the antenna fix and `lever_arm`.
pub fn align_moving(
    imu: &[IncrementSample],
    gnss: &[GnssFix],
    lever_arm: &Vector3<f64>,
    min_speed: f64,
) -> Result<InitialState, NavError> {
    let vel_at = |k: usize| gnss_velocity(gnss, k);
    let k = alignment_fix(imu.first().map_or(f64::NAN, |s| s.t), gnss, min_speed).ok_or_else(|| {
        NavError::Input(format!(
            "no GNSS fix with {min_speed} m/s of horizontal speed: cannot align a moving start"
        ))
    })?;
    let fix = &gnss[k];
    let vel = vel_at(k).unwrap_or_default();
    let win: Vec<&IncrementSample> = imu.iter().filter(|s| (s.t - fix.t).abs() <= 0.5).collect();
    if win.is_empty() {
        return Err(NavError::Input("no IMU samples around the alignment fix".into()));
    }
    let (dv, dt) = win
        .iter()
        .fold((Vector3::zeros(), 0.0), |(v, t), s| (v + s.dvel, t + s.dt));
    let (roll, pitch) = level_from_accel(&(dv / dt));
    let yaw = wrap_pi(vel.y.atan2(vel.x));
    let att = Euler::new(roll, pitch, yaw).to_quat();
    let ant = Geodetic::new(fix.lat, fix.lon, fix.h);
    let pos = from_ned_offset(&ant, &(-(att * lever_arm)))
        .map_err(|e| NavError::Input(format!("alignment position: {e}")))?;
    let std_vel = fix.std_vel.unwrap_or(Vector3::repeat(0.1)).map(|s| s.max(0.05));
    // A static start (every fix slower than 0.2 m/s) gives the gyro bias: MEMS gyros of this
    // class carry hundreds of deg/h that the moving start alone would take minutes to learn.
    let mut imu_errors = ImuErrors::default();
    let moving = (0..k)
        .find(|&i| vel_at(i).is_some_and(|v| v.norm() >= 0.2))
        .unwrap_or(k);
    let t_static_end = gnss[moving].t - 1.0;
    let st: Vec<&IncrementSample> = imu.iter().take_while(|s| s.t <= t_static_end).collect();
    let static_span = st.last().map_or(0.0, |s| s.t) - imu[0].t;
    if moving > 0 && static_span >= 5.0 {
        let (dth, dt) = st
            .iter()
            .fold((Vector3::zeros(), 0.0), |(v, t), s| (v + s.dtheta, t + s.dt));
        let w_ie_body = att.inverse() * vimu_core::earth::earth_rate_ned(pos.lat);
        imu_errors.gyro_bias = dth / dt - w_ie_body;
    }
    Ok(InitialState {
        state: NavState {
            t: fix.t,
            pos,
            vel_ned: vel,
            att,
        },
        std_pos: fix.std_ned.map(|s| s.max(0.05)),
        std_vel,
        std_att: Vector3::new(1f64.to_radians(), 1f64.to_radians(), 3f64.to_radians()),
        imu_errors,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use vimu_io::GnssStatus;

    fn imu(times: &[f64]) -> Vec<IncrementSample> {
        times
            .iter()
            .map(|&t| IncrementSample {
                t,
                dt: 0.01,
                dtheta: Vector3::zeros(),
                dvel: Vector3::new(0.0, 0.0, -0.098),
            })
            .collect()
    }

    fn fix(t: f64) -> GnssFix {
        GnssFix {
            t,
            lat: 0.5,
            lon: 2.0,
            h: 10.0,
            std_ned: Vector3::repeat(0.02),
            status: GnssStatus::Fixed,
            num_sats: 10,
            vel_ned: None,
            std_vel: None,
        }
    }

    fn grid(n: usize) -> Vec<f64> {
        (0..n).map(|k| k as f64 * 0.01).collect()
    }

    #[test]
    fn bad_imu_stamps_and_gaps_are_errors() {
        let cfg = InputConfig::default();
        let mut t = grid(100);
        t[50] = t[49];
        let e = prepare(imu(&t), vec![fix(0.2)], &cfg).unwrap_err();
        assert!(e.to_string().contains("does not increase"), "{e}");
        let mut t = grid(100);
        for x in t.iter_mut().skip(60) {
            *x += 0.5;
        }
        let e = prepare(imu(&t), vec![fix(0.2)], &cfg).unwrap_err();
        assert!(e.to_string().contains("gap"), "{e}");
    }

    #[test]
    fn gnss_repairs_are_reported_and_no_overlap_is_an_error() {
        let cfg = InputConfig::default();
        let g = vec![fix(0.5), fix(0.3), fix(0.3), fix(5.0)];
        let p = prepare(imu(&grid(100)), g, &cfg).unwrap();
        assert_eq!(p.gnss.iter().map(|f| f.t).collect::<Vec<_>>(), vec![0.3, 0.5]);
        assert_eq!(p.repairs.len(), 3, "{:?}", p.repairs);
        let e = prepare(imu(&grid(100)), vec![fix(10.0), fix(11.0)], &cfg).unwrap_err();
        assert!(e.to_string().contains("do not overlap"), "{e}");
    }

    #[test]
    fn missing_deviations_error_unless_a_default_is_given() {
        let mut f = fix(0.2);
        f.std_ned.y = f64::NAN;
        let e = prepare(imu(&grid(100)), vec![f], &InputConfig::default()).unwrap_err();
        assert!(e.to_string().contains("standard deviation"), "{e}");
        let cfg = InputConfig {
            default_gnss_std_m: Some(0.5),
            ..InputConfig::default()
        };
        let p = prepare(imu(&grid(100)), vec![f], &cfg).unwrap();
        assert_eq!(p.gnss[0].std_ned, Vector3::new(0.02, 0.5, 0.02));
        assert_eq!(p.repairs.len(), 1);
    }

    #[test]
    fn outage_windows_sit_at_the_end_of_each_period() {
        let w = outage_windows(100.0, 400.0, 120.0, 30.0).unwrap();
        assert_eq!(w, vec![(190.0, 220.0), (310.0, 340.0)]);
        assert!(in_outage(200.0, &w) && !in_outage(220.0, &w) && !in_outage(150.0, &w));
        assert!(outage_windows(0.0, 10.0, 30.0, 30.0).is_err());
    }

    #[test]
    fn mounting_chain_composes_in_order() {
        // [180, 0, 180] alone: x -> -x, y -> y, z -> -z (a z-up, x-backward sensor to FRD).
        let c = mounting_dcm(&[[180.0, 0.0, 180.0]]);
        let d = c - Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0));
        assert!(d.norm() < 1e-12);
        let c2 = mounting_dcm(&[[180.0, 0.0, 180.0], [0.0, -6.79, 5.35]]);
        let want = Euler::from_degrees(0.0, -6.79, 5.35).to_dcm() * c;
        assert!((c2 - want).norm() < 1e-15);
    }
}
