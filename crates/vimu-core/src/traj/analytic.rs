//! Analytic truth trajectories with exact derivatives: [`Signal`]-driven vehicle paths on the
//! curvilinear frame ([`AnalyticTrajectory`]), a turntable and a meridian cruise.

use super::{GL5, Trajectory, TrajectoryError, TrajectoryPoint, check_span};
use crate::attitude::Euler;
use crate::curvilinear::Curvilinear;
use crate::earth::{Geodetic, radii};
use crate::traj::LocalPoseSample;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A scalar function of time, `Σ c_i t^i + Σ A_j sin(ω_j t + φ_j)`, with exact derivatives.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Signal {
    /// Polynomial coefficients, constant first.
    #[serde(default)]
    pub poly: Vec<f64>,
    /// Sinusoids as (amplitude, angular frequency rad/s, phase rad).
    #[serde(default)]
    pub sines: Vec<(f64, f64, f64)>,
}

impl Signal {
    pub fn constant(c: f64) -> Self {
        Self {
            poly: vec![c],
            sines: Vec::new(),
        }
    }

    /// Value, first and second derivative at `t`.
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let (mut v, mut d1, mut d2) = (0.0, 0.0, 0.0);
        let mut tp = 1.0; // t^i
        for &c in &self.poly {
            v += c * tp;
            tp *= t;
        }
        let mut tp = 1.0; // t^(i-1)
        for (i, &c) in self.poly.iter().enumerate().skip(1) {
            d1 += c * i as f64 * tp;
            tp *= t;
        }
        let mut tp = 1.0; // t^(i-2)
        for (i, &c) in self.poly.iter().enumerate().skip(2) {
            d2 += c * (i * (i - 1)) as f64 * tp;
            tp *= t;
        }
        for &(a, w, p) in &self.sines {
            let (s, c) = (w * t + p).sin_cos();
            v += a * s;
            d1 += a * w * c;
            d2 -= a * w * w * s;
        }
        (v, d1, d2)
    }
}

/// An analytic vehicle trajectory on curvilinear coordinates around an origin.
///
/// Position: [`Curvilinear`] offsets `(north(t), east(t), -up(t))` from `origin`; NED velocity
/// and acceleration follow exactly from their derivatives. Attitude: yaw along the horizontal
/// velocity, pitch along the flight path plus `pitch_offset(t)`, roll `roll(t)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnalyticTrajectory {
    pub origin: Geodetic,
    pub north: Signal,
    pub east: Signal,
    pub up: Signal,
    pub roll: Signal,
    pub pitch_offset: Signal,
    pub start: f64,
    pub end: f64,
}

impl AnalyticTrajectory {
    /// A 600 s land-vehicle-like test drive near Wuhan: a figure-eight of about 1 km with speed
    /// between 7 and 15 m/s (so continuous acceleration and braking), turns both ways at up to
    /// 6 deg/s, hills of ±20 m (flight-path pitch up to ±4 deg), body pitch and roll
    /// oscillations of suspension type (0.5 deg at 0.5 Hz, 1.5 deg at 0.2 Hz).
    pub fn test_drive() -> Self {
        let w = std::f64::consts::TAU / 300.0;
        let wh = std::f64::consts::TAU / 100.0;
        Self {
            origin: Geodetic::from_degrees(30.5, 114.3, 25.0),
            north: Signal {
                poly: vec![0.0],
                sines: vec![(500.0, w, 0.0)],
            },
            east: Signal {
                poly: vec![0.0],
                sines: vec![(250.0, 2.0 * w, 0.0)],
            },
            up: Signal {
                poly: vec![0.0],
                sines: vec![(20.0, wh, 0.3), (3.0, 3.0 * wh, 1.0)],
            },
            roll: Signal {
                poly: vec![0.002],
                sines: vec![(1.5f64.to_radians(), std::f64::consts::TAU * 0.2, 0.0)],
            },
            pitch_offset: Signal {
                poly: vec![],
                sines: vec![(0.5f64.to_radians(), std::f64::consts::TAU * 0.5, 0.7)],
            },
            start: 0.0,
            end: 600.0,
        }
    }

    /// A straight drive north at 12 m/s ± 5 m/s (a 50 s period of speed changes), level, no
    /// turns and no body pitch against the path, for `end` s: the constraint tests' drive.
    pub fn straight_drive(end: f64) -> Self {
        Self {
            origin: Geodetic::from_degrees(30.5, 114.3, 25.0),
            north: Signal {
                poly: vec![0.0, 12.0],
                sines: vec![(40.0, std::f64::consts::TAU / 50.0, 0.0)],
            },
            east: Signal::constant(0.0),
            up: Signal::constant(0.0),
            roll: Signal::constant(0.0),
            pitch_offset: Signal::constant(0.0),
            start: 0.0,
            end,
        }
    }
}

impl AnalyticTrajectory {
    /// The curvilinear frame the trajectory is defined in.
    pub fn frame(&self) -> Curvilinear {
        Curvilinear::new(self.origin)
    }

    /// Samples at `times` in the trajectory's curvilinear frame, as a physics engine would
    /// record them (body rates included when `with_rates`): test input for
    /// [`SplineTrajectory::from_local`](crate::traj::SplineTrajectory::from_local).
    pub fn local_samples(
        &self,
        times: &[f64],
        with_rates: bool,
    ) -> Result<Vec<LocalPoseSample>, TrajectoryError> {
        times
            .iter()
            .map(|&t| {
                let p = self.state(t)?;
                Ok(LocalPoseSample {
                    t,
                    ned: Vector3::new(self.north.eval(t).0, self.east.eval(t).0, -self.up.eval(t).0),
                    att: p.att,
                    rate_nb_body: with_rates.then_some(p.rate_nb_body),
                })
            })
            .collect()
    }
}

impl Trajectory for AnalyticTrajectory {
    fn start_time(&self) -> f64 {
        self.start
    }
    fn end_time(&self) -> f64 {
        self.end
    }

    fn state(&self, t: f64) -> Result<TrajectoryPoint, TrajectoryError> {
        check_span(self, t)?;
        let (n, nd, ndd) = self.north.eval(t);
        let (e, ed, edd) = self.east.eval(t);
        let (u, ud, udd) = self.up.eval(t);
        let (pos, vel, acc) = Curvilinear::new(self.origin).kinematics(
            &Vector3::new(n, e, -u),
            &Vector3::new(nd, ed, -ud),
            &Vector3::new(ndd, edd, -udd),
        );
        let vh2 = vel.x * vel.x + vel.y * vel.y;
        let vh = vh2.sqrt();
        if vh < 1e-3 {
            return Err(TrajectoryError::UndefinedHeading { t, speed: vh });
        }
        let yaw = vel.y.atan2(vel.x);
        let yawd = (vel.x * acc.y - vel.y * acc.x) / vh2;
        let vhd = (vel.x * acc.x + vel.y * acc.y) / vh;
        let (po, pod, _) = self.pitch_offset.eval(t);
        let pitch = (-vel.z).atan2(vh) + po;
        let pitchd = (vh * -acc.z + vel.z * vhd) / (vh2 + vel.z * vel.z) + pod;
        let (roll, rolld, _) = self.roll.eval(t);
        let eul = Euler::new(roll, pitch, yaw);
        Ok(TrajectoryPoint {
            t,
            pos,
            vel_ned: vel,
            acc_ned: acc,
            att: eul.to_quat(),
            rate_nb_body: eul.rates_to_body_rate(&Euler::new(rolld, pitchd, yawd)),
        })
    }
}

/// A turntable: fixed position, fixed roll and pitch, yaw turning at a constant rate
/// (`yaw = yaw0 + yaw_rate t`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Turntable {
    pub pos: Geodetic,
    pub roll: f64,
    pub pitch: f64,
    pub yaw0: f64,
    pub yaw_rate: f64,
    pub start: f64,
    pub end: f64,
}

impl Turntable {
    /// A body at rest with a fixed attitude: a turntable that does not turn.
    pub fn stationary(pos: Geodetic, att: Euler, start: f64, end: f64) -> Self {
        Self {
            pos,
            roll: att.roll,
            pitch: att.pitch,
            yaw0: att.yaw,
            yaw_rate: 0.0,
            start,
            end,
        }
    }
}

impl Trajectory for Turntable {
    fn start_time(&self) -> f64 {
        self.start
    }
    fn end_time(&self) -> f64 {
        self.end
    }
    fn state(&self, t: f64) -> Result<TrajectoryPoint, TrajectoryError> {
        check_span(self, t)?;
        let e = Euler::new(self.roll, self.pitch, self.yaw0 + self.yaw_rate * t);
        Ok(TrajectoryPoint {
            t,
            pos: self.pos,
            vel_ned: Vector3::zeros(),
            acc_ned: Vector3::zeros(),
            att: e.to_quat(),
            rate_nb_body: e.rates_to_body_rate(&Euler::new(0.0, 0.0, self.yaw_rate)),
        })
    }
}

/// Constant NED velocity `(speed, 0, 0)` along a meridian at constant height, level, heading
/// north. Latitude solves `∫(R_M + h) dlat = speed (t - start)` (Newton on Gauss-Legendre
/// arc lengths), so the velocity is exactly constant in NED.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeridianCruise {
    pub start_pos: Geodetic,
    pub speed: f64,
    pub start: f64,
    pub end: f64,
}

impl MeridianCruise {
    /// Arc length along the meridian at height h from `lat0` to `lat`, m.
    fn arc(&self, lat: f64) -> f64 {
        let (a, b) = (self.start_pos.lat, lat);
        let s: f64 = GL5
            .iter()
            .map(|&(x, w)| w * radii(0.5 * (a + b) + 0.5 * (b - a) * x).meridian)
            .sum();
        0.5 * (b - a) * s + self.start_pos.h * (b - a)
    }
}

impl Trajectory for MeridianCruise {
    fn start_time(&self) -> f64 {
        self.start
    }
    fn end_time(&self) -> f64 {
        self.end
    }
    fn state(&self, t: f64) -> Result<TrajectoryPoint, TrajectoryError> {
        check_span(self, t)?;
        let target = self.speed * (t - self.start);
        let mut lat = self.start_pos.lat + target / (radii(self.start_pos.lat).meridian + self.start_pos.h);
        for _ in 0..4 {
            lat -= (self.arc(lat) - target) / (radii(lat).meridian + self.start_pos.h);
        }
        Ok(TrajectoryPoint {
            t,
            pos: Geodetic {
                lat,
                ..self.start_pos
            },
            vel_ned: Vector3::new(self.speed, 0.0, 0.0),
            acc_ned: Vector3::zeros(),
            att: UnitQuaternion::identity(),
            rate_nb_body: Vector3::zeros(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attitude::rotvec_from_quat;
    use crate::earth::{normal_gravity, wgs84};
    use crate::traj::tests::rel;

    #[test]
    fn meridian_cruise_matches_closed_form() {
        let v = 20.0;
        let tr = MeridianCruise {
            start_pos: Geodetic::from_degrees(30.0, 114.0, 100.0),
            speed: v,
            start: 0.0,
            end: 600.0,
        };
        for t in [0.0, 123.4, 600.0] {
            let p = tr.state(t).unwrap();
            let (s, c) = p.pos.lat.sin_cos();
            let rm_h = radii(p.pos.lat).meridian + p.pos.h;
            let om = wgs84::OMEGA_IE;
            let w_true = Vector3::new(om * c, -v / rm_h, -om * s);
            let f_true = Vector3::new(
                0.0,
                -2.0 * om * v * s,
                v * v / rm_h - normal_gravity(p.pos.lat, p.pos.h),
            );
            let (w, f) = p.ideal_rates();
            assert!(rel(&w, &w_true) < 1e-12 && rel(&f, &f_true) < 1e-12, "t {t}");
            // The latitude really advances at v / (R_M + h).
            let d = 1e-3;
            let rate = (tr.state((t + d).min(600.0)).unwrap().pos.lat
                - tr.state((t - d).max(0.0)).unwrap().pos.lat)
                / ((t + d).min(600.0) - (t - d).max(0.0));
            assert!((rate * rm_h - v).abs() < 1e-6, "t {t}: {}", rate * rm_h);
        }
        // 600 s north at 20 m/s: 12 km of meridian arc (checked by the arc length itself).
        let end = tr.state(600.0).unwrap().pos;
        assert!((tr.arc(end.lat) - 12_000.0).abs() < 1e-6);
    }

    #[test]
    fn constant_rate_circle_on_the_equator_matches_closed_form() {
        // Level drive on a circle of radius ρ at turn rate w, heading along the velocity
        // (ψ = w t), origin on the equator where the curvilinear map is metric to ~1e-11:
        // lat = ρ sin ψ / R_M0 with R_M0 = a(1-e²), v = V (cos ψ, sin ψ, 0), V = ρ w. Then
        //   gyro = R_z(-ψ) (ω_ie(lat) + ω_en) + (0, 0, w),
        //   ω_en = (V sin ψ / a, -V cos ψ / R_M0, -V sin ψ tan(lat) / a),
        //   accel = (0, ρ w², 0) + R_z(-ψ) ((2 ω_ie + ω_en) × v) - (0, 0, γ_e),
        // the kinematic part being pure centripetal acceleration in the body frame.
        let (rho, w) = (50.0, 0.2);
        let tr = AnalyticTrajectory {
            origin: Geodetic::new(0.0, 0.3, 0.0),
            north: Signal {
                poly: vec![],
                sines: vec![(rho, w, 0.0)],
            },
            east: Signal {
                poly: vec![rho],
                sines: vec![(-rho, w, std::f64::consts::FRAC_PI_2)],
            },
            up: Signal::constant(0.0),
            roll: Signal::constant(0.0),
            pitch_offset: Signal::constant(0.0),
            start: 0.0,
            end: 100.0,
        };
        let (a, rm, om, v) = (wgs84::A, wgs84::A * (1.0 - wgs84::E2), wgs84::OMEGA_IE, rho * w);
        for t in [0.0, 3.0, 17.5, 40.0, 77.0] {
            let psi = w * t;
            let (s, c) = psi.sin_cos();
            let lat = rho * s / rm;
            let rz_t = |x: Vector3<f64>| Vector3::new(c * x.x + s * x.y, -s * x.x + c * x.y, x.z);
            let wie = Vector3::new(om * lat.cos(), 0.0, -om * lat.sin());
            let wen = Vector3::new(v * s / a, -v * c / rm, -v * s * lat.tan() / a);
            let vel = Vector3::new(v * c, v * s, 0.0);
            let gyro_true = rz_t(wie + wen) + Vector3::new(0.0, 0.0, w);
            let accel_true =
                Vector3::new(0.0, rho * w * w, -wgs84::GAMMA_E) + rz_t((2.0 * wie + wen).cross(&vel));
            let (g, f) = tr.state(t).unwrap().ideal_rates();
            assert!((g - gyro_true).norm() < 1e-9 * w, "t {t}: {g} vs {gyro_true}");
            assert!((f - accel_true).norm() < 1e-9, "t {t}: {f} vs {accel_true}");
        }
    }

    #[test]
    fn analytic_trajectory_round_trips_through_toml() {
        // Scenario files hold trajectories; what is written must read back identical.
        let tr = AnalyticTrajectory::test_drive();
        let text = toml::to_string(&tr).unwrap();
        let back: AnalyticTrajectory = toml::from_str(&text).unwrap();
        assert_eq!(back, tr);
        // Omitted polynomial or sine lists default to empty.
        let s: Signal = toml::from_str("sines = [[1.0, 2.0, 0.5]]").unwrap();
        assert_eq!(s.eval(0.0).0, 0.5f64.sin());
    }

    #[test]
    fn signal_derivatives_match_finite_differences() {
        let s = Signal {
            poly: vec![1.0, -2.0, 0.5, 0.1],
            sines: vec![(2.0, 0.7, 0.3), (0.1, 5.0, -1.0)],
        };
        let t = 1.7;
        let e = 1e-5;
        let (v, d1, d2) = s.eval(t);
        let (vp, d1p, _) = s.eval(t + e);
        let (vm, d1m, _) = s.eval(t - e);
        assert!(((vp - vm) / (2.0 * e) - d1).abs() < 1e-8);
        assert!(((d1p - d1m) / (2.0 * e) - d2).abs() < 1e-8);
        let expect = 1.0 - 2.0 * t
            + 0.5 * t * t
            + 0.1 * t * t * t
            + 2.0 * (0.7 * t + 0.3).sin()
            + 0.1 * (5.0 * t - 1.0).sin();
        assert!((v - expect).abs() < 1e-14);
    }

    #[test]
    fn analytic_trajectory_is_kinematically_consistent() {
        // Velocity must be the derivative of position, acceleration that of velocity and the
        // body rate that of attitude; check each against central differences.
        let tr = AnalyticTrajectory::test_drive();
        let d = 1e-4;
        for t in [5.0, 77.7, 150.0, 333.3, 512.0] {
            let (p, pp, pm) = (
                tr.state(t).unwrap(),
                tr.state(t + d).unwrap(),
                tr.state(t - d).unwrap(),
            );
            let ned = crate::earth::ned_offset(&pm.pos, &pp.pos) / (2.0 * d);
            assert!((ned - p.vel_ned).norm() < 1e-5, "t {t}: {ned} vs {}", p.vel_ned);
            let acc = (pp.vel_ned - pm.vel_ned) / (2.0 * d);
            assert!((acc - p.acc_ned).norm() < 1e-6, "t {t}");
            let w = rotvec_from_quat(&(pm.att.inverse() * pp.att)) / (2.0 * d);
            assert!((w - p.rate_nb_body).norm() < 1e-7, "t {t}");
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let tr = AnalyticTrajectory::test_drive();
        assert!(matches!(tr.state(601.0), Err(TrajectoryError::OutOfSpan { .. })));
        assert!(matches!(
            tr.state(f64::NAN),
            Err(TrajectoryError::OutOfSpan { .. })
        ));
        let still = AnalyticTrajectory {
            north: Signal::constant(0.0),
            east: Signal::constant(0.0),
            ..tr
        };
        assert!(matches!(
            still.state(3.0),
            Err(TrajectoryError::UndefinedHeading { .. })
        ));
    }
}
