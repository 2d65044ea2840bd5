//! Initial alignment.
//!
//! * **Static (analytic coarse alignment).** Averaged accelerometer output gives roll and pitch
//!   (the specific force at rest is `-g` in the body frame); the averaged gyro output, levelled
//!   with that roll and pitch, gives the heading from the horizontal Earth rate, which points
//!   north: `yaw = atan2(-ω_l,y, ω_l,x)` with `ω_l = R_y(pitch) R_x(roll) ω_ib^b`. A gyro
//!   error with east component `b_E` turns the heading by
//!   exactly `-atan2(b_E, Ω cos lat)`, which the tests check: a 0.01 deg/h gyro at 30° latitude
//!   gives 0.044 deg. [`triad_align`] solves the same problem by TRIAD (gravity first, Earth rate
//!   second) and serves as an independent check.
//! * **Moving start.** Heading and pitch from the GNSS velocity: `yaw = atan2(v_E, v_N)`,
//!   `pitch = atan2(-v_D, |v_h|)`, roll zero (a land vehicle's roll and the sideslip stay
//!   unobservable until the filter sees turns).

use crate::attitude::{Euler, skew};
use crate::earth::{earth_rate_ned, normal_gravity};
use crate::imu::IncrementSample;
use nalgebra::{Matrix3, Vector3};

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AlignError {
    #[error(
        "mean specific force {norm} m/s² is not near gravity ({gravity} m/s²): not at rest or not an accelerometer in m/s²"
    )]
    NotStatic { norm: f64, gravity: f64 },
    #[error(
        "horizontal gyro rate {horizontal} rad/s is not near the Earth rate's horizontal component {expected} rad/s: the body turned, or the gyro's bias is too large for gyrocompassing"
    )]
    NoEarthRate { horizontal: f64, expected: f64 },
    #[error("latitude {lat_deg} deg is too close to a pole for gyrocompassing")]
    NearPole { lat_deg: f64 },
    #[error("speed {speed} m/s is below {min_speed} m/s, too low to take a heading from velocity")]
    TooSlow { speed: f64, min_speed: f64 },
    #[error("no samples to average, or values that are not finite")]
    NoData,
}

/// Roll and pitch (rad) from the mean specific force at rest, body frame.
pub fn level_from_accel(f_body: &Vector3<f64>) -> (f64, f64) {
    let roll = (-f_body.y).atan2(-f_body.z);
    let pitch = f_body.x.atan2(f_body.y.hypot(f_body.z));
    (roll, pitch)
}

/// The gyro output rotated into the yaw-only frame given roll and pitch: `R_y(pitch) R_x(roll) ω`.
fn levelled(roll: f64, pitch: f64, w: &Vector3<f64>) -> Vector3<f64> {
    Euler::new(roll, pitch, 0.0).to_dcm() * w
}

/// Heading (rad) from the mean gyro output at rest, given roll and pitch.
pub fn heading_from_gyro(roll: f64, pitch: f64, gyro_body: &Vector3<f64>) -> f64 {
    let wl = levelled(roll, pitch, gyro_body);
    (-wl.y).atan2(wl.x)
}

/// Checks that the mean outputs look like a body at rest at latitude `lat`, height `h`.
fn check_static(gyro: &Vector3<f64>, accel: &Vector3<f64>, lat: f64, h: f64) -> Result<(), AlignError> {
    if !(gyro.iter().chain(accel.iter()).all(|x| x.is_finite()) && lat.is_finite() && h.is_finite()) {
        return Err(AlignError::NoData);
    }
    let g = normal_gravity(lat, h);
    // 5 % of g admits tilted gravity models and accelerometer scale errors of any real sensor,
    // and rejects a body that accelerates.
    if (accel.norm() - g).abs() > 0.05 * g {
        return Err(AlignError::NotStatic {
            norm: accel.norm(),
            gravity: g,
        });
    }
    let expected = earth_rate_ned(lat).x;
    if expected < 0.05 * crate::earth::wgs84::OMEGA_IE {
        return Err(AlignError::NearPole {
            lat_deg: lat.to_degrees(),
        });
    }
    Ok(())
}

/// Analytic coarse alignment from mean gyro (rad/s) and accelerometer (m/s²) outputs at rest.
///
/// The gyro must resolve the Earth rate: its horizontal output after levelling must lie within
/// a factor of two of `Ω cos lat`, else the body was turning or the gyro is too poor, and the
/// heading would be noise.
pub fn coarse_align_static(
    mean_gyro: &Vector3<f64>,
    mean_accel: &Vector3<f64>,
    lat: f64,
    h: f64,
) -> Result<Euler, AlignError> {
    check_static(mean_gyro, mean_accel, lat, h)?;
    let (roll, pitch) = level_from_accel(mean_accel);
    let wl = levelled(roll, pitch, mean_gyro);
    let horizontal = wl.x.hypot(wl.y);
    let expected = earth_rate_ned(lat).x;
    if !(0.5 * expected..=2.0 * expected).contains(&horizontal) {
        return Err(AlignError::NoEarthRate { horizontal, expected });
    }
    Ok(Euler::new(roll, pitch, (-wl.y).atan2(wl.x)))
}

/// Mean rates of a run of increments: (`Σ Δθ / Σ Δt`, `Σ Δv / Σ Δt`).
pub fn mean_rates(incs: &[IncrementSample]) -> Result<(Vector3<f64>, Vector3<f64>), AlignError> {
    let t: f64 = incs.iter().map(|s| s.dt).sum();
    if incs.is_empty() || !(t.is_finite() && t > 0.0) {
        return Err(AlignError::NoData);
    }
    let dth: Vector3<f64> = incs.iter().map(|s| s.dtheta).sum();
    let dv: Vector3<f64> = incs.iter().map(|s| s.dvel).sum();
    Ok((dth / t, dv / t))
}

/// [`coarse_align_static`] on the mean of a run of increments recorded at rest.
pub fn coarse_align_increments(incs: &[IncrementSample], lat: f64, h: f64) -> Result<Euler, AlignError> {
    let (w, f) = mean_rates(incs)?;
    coarse_align_static(&w, &f, lat, h)
}

/// TRIAD alignment: the body-to-NED DCM that maps the measured gravity direction (`-f`) onto
/// the NED down axis exactly and the Earth-rate direction as closely as the first allows.
pub fn triad_align(
    mean_gyro: &Vector3<f64>,
    mean_accel: &Vector3<f64>,
    lat: f64,
    h: f64,
) -> Result<Matrix3<f64>, AlignError> {
    check_static(mean_gyro, mean_accel, lat, h)?;
    let triad = |g: Vector3<f64>, w: Vector3<f64>| {
        let u1 = g.normalize();
        let u2 = (skew(&g) * w).normalize();
        Matrix3::from_columns(&[u1, u2, u1.cross(&u2)])
    };
    let g_n = Vector3::new(0.0, 0.0, normal_gravity(lat, h));
    let cross = (-mean_accel).cross(mean_gyro).norm();
    let expected = earth_rate_ned(lat).x * mean_accel.norm();
    if !(0.5 * expected..=2.0 * expected).contains(&cross) {
        return Err(AlignError::NoEarthRate {
            horizontal: cross / mean_accel.norm(),
            expected: expected / mean_accel.norm(),
        });
    }
    let n = triad(g_n, earth_rate_ned(lat));
    let b = triad(-mean_accel, *mean_gyro);
    Ok(n * b.transpose())
}

/// Yaw and pitch from a GNSS velocity (NED, m/s), roll zero; needs at least `min_speed`
/// horizontal speed.
pub fn attitude_from_velocity(vel_ned: &Vector3<f64>, min_speed: f64) -> Result<Euler, AlignError> {
    if !vel_ned.iter().all(|x| x.is_finite()) {
        return Err(AlignError::NoData);
    }
    let vh = vel_ned.x.hypot(vel_ned.y);
    if !(vh >= min_speed && vh > 0.0) {
        return Err(AlignError::TooSlow { speed: vh, min_speed });
    }
    Ok(Euler::new(
        0.0,
        (-vel_ned.z).atan2(vh),
        vel_ned.y.atan2(vel_ned.x),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attitude::angle_diff;
    use crate::earth::Geodetic;
    use crate::traj::{
        AnalyticTrajectory, Quadrature, Trajectory, Turntable, ideal_increments, uniform_times,
    };
    use std::f64::consts::PI;

    fn static_incs(lat_deg: f64, e: Euler) -> Vec<IncrementSample> {
        let tr = Turntable::stationary(Geodetic::from_degrees(lat_deg, 10.0, 40.0), e, 0.0, 60.0);
        ideal_increments(
            &tr,
            &uniform_times(0.0, 0.01, 6000).unwrap(),
            Quadrature::default(),
        )
        .unwrap()
    }

    #[test]
    fn static_alignment_recovers_attitude_on_ideal_data() {
        for (r, p, y) in [
            (0.0, 0.0, 0.0),
            (3.0, -2.0, 45.0),
            (-10.0, 5.0, 135.0),
            (20.0, 30.0, -100.0),
            (1.0, -1.0, 179.9),
        ] {
            let truth = Euler::from_degrees(r, p, y);
            let incs = static_incs(30.0, truth);
            let e = coarse_align_increments(&incs, 30f64.to_radians(), 40.0).unwrap();
            let err = [
                angle_diff(e.roll, truth.roll),
                e.pitch - truth.pitch,
                angle_diff(e.yaw, truth.yaw),
            ];
            // The bar is 0.01 deg of heading; ideal data do far better.
            assert!(
                err.iter().all(|x| x.abs().to_degrees() < 1e-8),
                "{r} {p} {y}: {err:?}"
            );
            let (w, f) = mean_rates(&incs).unwrap();
            let c = triad_align(&w, &f, 30f64.to_radians(), 40.0).unwrap();
            assert!((c - truth.to_dcm()).norm() < 1e-9);
        }
    }

    #[test]
    fn gyro_bias_turns_the_heading_by_the_analytic_angle() {
        // A 0.01 deg/h bias along east: the heading error must equal
        // -atan2(b, Ω cos lat) (0.044 deg at 30°).
        let lat = 30f64.to_radians();
        let truth = Euler::from_degrees(2.0, -1.0, 60.0);
        let incs = static_incs(30.0, truth);
        let (w, f) = mean_rates(&incs).unwrap();
        let b = 0.01f64.to_radians() / 3600.0;
        // The NED east axis expressed in the body frame.
        let y_body = truth.to_dcm().transpose() * Vector3::y();
        let e = coarse_align_static(&(w + y_body * b), &f, lat, 40.0).unwrap();
        let expect = -(b.atan2(earth_rate_ned(lat).x));
        let got = angle_diff(e.yaw, truth.yaw);
        assert!((got - expect).abs() < 1e-10, "{got} vs {expect}");
        assert!((expect.to_degrees().abs() - 0.0440).abs() < 1e-4);
    }

    #[test]
    fn velocity_alignment_matches_the_drive() {
        // On the test drive without body oscillations, yaw and pitch are exactly those of the
        // velocity.
        let tr = AnalyticTrajectory {
            roll: crate::traj::Signal::constant(0.0),
            pitch_offset: crate::traj::Signal::constant(0.0),
            ..AnalyticTrajectory::test_drive()
        };
        for t in [0.0, 50.0, 222.0, 400.0] {
            let p = tr.state(t).unwrap();
            let e = attitude_from_velocity(&p.vel_ned, 1.0).unwrap();
            let truth = Euler::from_quat(&p.att);
            assert!(angle_diff(e.yaw, truth.yaw).abs() < 1e-12 && (e.pitch - truth.pitch).abs() < 1e-12);
        }
        let e = attitude_from_velocity(&Vector3::new(0.0, -10.0, -10.0), 1.0).unwrap();
        assert!((e.yaw.to_degrees() + 90.0).abs() < 1e-12 && (e.pitch.to_degrees() - 45.0).abs() < 1e-12);
    }

    proptest::proptest! {
        #[test]
        fn static_alignment_recovers_any_attitude(
            roll in -PI..PI, pitch in -1.4..1.4f64, yaw in -PI..PI, lat in -1.3..1.3f64
        ) {
            // |pitch| < 80°: at ±90° roll and yaw are not separable (the DCM still is).
            let truth = Euler::new(roll, pitch, yaw);
            let tr = Turntable::stationary(Geodetic::new(lat, 0.0, 0.0), truth, 0.0, 1.0);
            let (w, f) = tr.state(0.5).unwrap().ideal_rates();
            let e = coarse_align_static(&w, &f, lat, 0.0).unwrap();
            proptest::prop_assert!((e.to_dcm() - truth.to_dcm()).norm() < 1e-9);
            let c = triad_align(&w, &f, lat, 0.0).unwrap();
            proptest::prop_assert!((c - truth.to_dcm()).norm() < 1e-9);
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let lat = 30f64.to_radians();
        let g = normal_gravity(lat, 0.0);
        let w = earth_rate_ned(lat);
        assert!(matches!(
            coarse_align_static(&w, &Vector3::new(0.0, 0.0, -0.5 * g), lat, 0.0),
            Err(AlignError::NotStatic { .. })
        ));
        assert!(matches!(
            coarse_align_static(&(w * 50.0), &Vector3::new(0.0, 0.0, -g), lat, 0.0),
            Err(AlignError::NoEarthRate { .. })
        ));
        assert!(matches!(
            coarse_align_static(&w, &Vector3::new(0.0, 0.0, -g), 89.9f64.to_radians(), 0.0),
            Err(AlignError::NearPole { .. })
        ));
        assert_eq!(mean_rates(&[]), Err(AlignError::NoData));
        assert!(matches!(
            attitude_from_velocity(&Vector3::new(0.1, 0.0, 5.0), 1.0),
            Err(AlignError::TooSlow { .. })
        ));
        assert!(matches!(
            attitude_from_velocity(&Vector3::new(f64::NAN, 0.0, 0.0), 1.0),
            Err(AlignError::NoData)
        ));
    }
}
