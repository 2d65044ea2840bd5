//! Land-vehicle constraints for the EKF and the smoother: non-holonomic constraints (NHC),
//! zero-velocity and zero-angular-rate updates (ZUPT, ZARU) at detected stops, and a wheel
//! odometer with its scale factor (the EKF's 22nd state, one variable of the graph).
//!
//! Every constraint is a measurement of the velocity of one point on the vehicle in the body
//! frame (the vehicle frame forward-right-down: the solvers' increments are already turned by
//! the IMU's mounting), `v_p = Cᵀ v + ω_nb × l` with `l` the point from the IMU. With the EKF's
//! conventions (`C = exp(φ×) Ĉ`, `δv = v̂ - v`, `b = b̂ + δb`, `s = ŝ + δs`) the predicted minus
//! the true value is, to first order,
//!
//! `v̂_p - v_p = Ĉᵀ δv - Ĉᵀ [v̂×] φ - [l×] δb_g - [l×] diag(ω̂) δs_g`.
//!
//! * NHC: the lateral and vertical components of `v_p` at the rear axle are zero.
//! * Odometer: `u = (1 + k) v_p,x + ν`, `k` the odometer scale factor (state `δk = k - k̂`), so
//!   `û - u = (1 + k̂) (v̂_p,x - v_p,x) - v̂_p,x δk`.
//! * ZUPT: the NED velocity is zero (`H_v = I`); ZARU: the compensated gyro rate averaged
//!   over the detector window is the Earth rate, `ω̄ - Ĉᵀ ω_ie = δb_g + Ĉᵀ [ω_ie×] φ`.
//!
//! The EKF applies updates at most every [`Constraints::interval_s`] (each update step is an
//! RTS checkpoint, and vehicle-motion errors are correlated over a few samples anyway); the
//! smoother puts them at its graph epochs.

use nalgebra::{Matrix3, Vector3};
use vimu_core::attitude::skew;

use crate::NavError;

pub use vimu_io::OdometerSample;

/// Non-holonomic constraints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nhc {
    /// The point without lateral or vertical velocity (the rear axle centre), from the IMU,
    /// body frame, m.
    pub point: Vector3<f64>,
    /// 1σ of the lateral and vertical velocity, m/s (side slip, suspension, road).
    pub std: [f64; 2],
}

/// Zero-velocity and zero-rate updates at stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Zupt {
    /// Detector window, s.
    pub window_s: f64,
    /// Static when the norm of the window's mean compensated rate is below this, rad/s.
    pub gyro_threshold: f64,
    /// ... and the norm of the per-axis standard deviations of the specific force below this,
    /// m/s².
    pub accel_threshold: f64,
    /// ... and the estimated speed below this, m/s (a constant-velocity cruise on a smooth
    /// road looks static to the IMU alone); with an odometer, also its speed.
    pub max_speed: f64,
    /// 1σ of the zero velocity, m/s.
    pub vel_std: f64,
    /// 1σ of the window-mean rate around the Earth rate, rad/s; `None`: no ZARU.
    pub rate_std: Option<f64>,
}

/// A wheel odometer.
#[derive(Clone, Debug, PartialEq)]
pub struct Odometer {
    /// Samples, time increasing.
    pub samples: Vec<OdometerSample>,
    /// The point whose forward speed it measures (rear axle centre), from the IMU, body, m.
    pub point: Vector3<f64>,
    /// 1σ of a sample, m/s.
    pub std: f64,
    /// 1σ of the initial scale factor (its estimate starts at zero).
    pub scale_std: f64,
    /// Random walk of the scale factor, 1/√s.
    pub scale_rw: f64,
}

/// What the EKF applies beside GNSS.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraints {
    pub nhc: Option<Nhc>,
    pub zupt: Option<Zupt>,
    pub odometer: Option<Odometer>,
    /// Shortest time between constraint updates, s.
    pub interval_s: f64,
}

impl Default for Constraints {
    fn default() -> Self {
        Constraints {
            nhc: None,
            zupt: None,
            odometer: None,
            interval_s: 0.2,
        }
    }
}

impl Nhc {
    /// At the given point, with the default 0.1 m/s lateral and vertical.
    pub fn at(point: Vector3<f64>) -> Self {
        Nhc {
            point,
            std: [0.1, 0.1],
        }
    }
}

impl Default for Zupt {
    fn default() -> Self {
        Zupt {
            window_s: 1.0,
            gyro_threshold: 0.5f64.to_radians(),
            accel_threshold: 0.1,
            max_speed: 0.5,
            vel_std: 0.01,
            rate_std: Some(0.01f64.to_radians()),
        }
    }
}

impl Zupt {
    /// A stop: the IMU window `quiet`, the estimated speed and the odometer's (where there is
    /// one) below `max_speed`.
    pub fn at_rest(&self, quiet: bool, speed: f64, odometer_speed: Option<f64>) -> bool {
        quiet && speed < self.max_speed && odometer_speed.is_none_or(|u| u.abs() < self.max_speed)
    }
}

impl Odometer {
    /// The samples at a point, with the default 0.1 m/s (wheel-speed error of the simulated
    /// car at steady speed: slip and driveline oscillation, not the sensor's own noise),
    /// 1 % initial scale factor and a scale-factor random walk of 1e-5/√s.
    pub fn new(samples: Vec<OdometerSample>, point: Vector3<f64>) -> Self {
        Odometer {
            samples,
            point,
            std: 0.1,
            scale_std: 0.01,
            scale_rw: 1e-5,
        }
    }

    /// The speed at `t`, linear between the samples around it; `None` outside the samples or
    /// across a gap of more than 0.5 s.
    pub fn speed_at(&self, t: f64) -> Option<f64> {
        let s = &self.samples;
        let i = s.partition_point(|x| x.t < t);
        if i < s.len() && s[i].t == t {
            return Some(s[i].speed);
        }
        if i == 0 || i == s.len() {
            return None;
        }
        let (a, b) = (&s[i - 1], &s[i]);
        if b.t - a.t > 0.5 {
            return None;
        }
        let w = (t - a.t) / (b.t - a.t);
        Some(a.speed + w * (b.speed - a.speed))
    }
}

impl Constraints {
    /// Whether any constraint is on.
    pub fn any(&self) -> bool {
        self.nhc.is_some() || self.zupt.is_some() || self.odometer.is_some()
    }

    /// Checks the settings and the odometer samples.
    pub fn validate(&self) -> Result<(), NavError> {
        let bad = |what: String| Err(NavError::Input(what));
        if !(self.interval_s.is_finite() && self.interval_s >= 0.0) {
            return bad(format!(
                "constraint interval {} s is not a non-negative number",
                self.interval_s
            ));
        }
        if let Some(n) = &self.nhc
            && !(n.std.iter().all(|s| s.is_finite() && *s > 0.0) && n.point.iter().all(|x| x.is_finite()))
        {
            return bad(format!(
                "NHC deviations {:?} m/s must be positive and its point finite",
                n.std
            ));
        }
        if let Some(z) = &self.zupt {
            let ok = [
                z.window_s,
                z.gyro_threshold,
                z.accel_threshold,
                z.max_speed,
                z.vel_std,
            ]
            .iter()
            .all(|x| x.is_finite() && *x > 0.0)
                && z.rate_std.is_none_or(|r| r.is_finite() && r > 0.0);
            if !ok {
                return bad("ZUPT window, thresholds and deviations must be positive".into());
            }
        }
        if let Some(o) = &self.odometer {
            if !([o.std, o.scale_std].iter().all(|x| x.is_finite() && *x > 0.0)
                && o.scale_rw.is_finite()
                && o.scale_rw >= 0.0)
            {
                return bad("odometer deviation and scale-factor deviation must be positive".into());
            }
            if o.samples.is_empty() {
                return bad("the odometer has no samples".into());
            }
            if let Some((k, s)) = o
                .samples
                .iter()
                .enumerate()
                .find(|(_, s)| !(s.t.is_finite() && s.speed.is_finite()))
            {
                return bad(format!("odometer sample {} (t = {} s) is not finite", k + 1, s.t));
            }
            for (k, w) in o.samples.windows(2).enumerate() {
                if w[1].t <= w[0].t {
                    return bad(format!(
                        "odometer sample {} (t = {} s) does not follow the one before",
                        k + 2,
                        w[1].t
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Jacobian blocks of a body-frame point velocity `v_p = Cᵀ v + ω × l`: with respect to the
/// velocity error, the attitude error, the gyro bias and the gyro scale factor.
pub(crate) struct PointVelocity {
    /// The predicted `v̂_p`, body frame.
    pub value: Vector3<f64>,
    pub d_vel: Matrix3<f64>,
    pub d_att: Matrix3<f64>,
    pub d_bg: Matrix3<f64>,
    pub d_sg: Matrix3<f64>,
}

/// `v̂_p` and its error Jacobians for the estimated attitude `cbn`, NED velocity `v`, the
/// compensated body rate relative to the navigation frame `w_nb` and gyro rate `w_ib`.
pub(crate) fn point_velocity(
    cbn: &Matrix3<f64>,
    v: &Vector3<f64>,
    w_nb: &Vector3<f64>,
    w_ib: &Vector3<f64>,
    l: &Vector3<f64>,
) -> PointVelocity {
    let cnb = cbn.transpose();
    let lx = skew(l);
    PointVelocity {
        value: cnb * v + w_nb.cross(l),
        d_vel: cnb,
        d_att: -cnb * skew(v),
        d_bg: -lx,
        d_sg: -lx * Matrix3::from_diagonal(w_ib),
    }
}

/// The static detector over the last `window_s` of increments. It keeps the gyro rates with
/// the bias estimate of their time added back, so that the window's mean is taken in the
/// current estimate (updates at a stop move it).
pub(crate) struct StaticDetector {
    len: usize,
    rates: std::collections::VecDeque<Vector3<f64>>,
    forces: std::collections::VecDeque<Vector3<f64>>,
}

impl StaticDetector {
    pub fn new(window_s: f64, dt: f64) -> Self {
        let len = ((window_s / dt).round() as usize).max(2);
        StaticDetector {
            len,
            rates: std::collections::VecDeque::with_capacity(len + 1),
            forces: std::collections::VecDeque::with_capacity(len + 1),
        }
    }

    /// One step: the compensated rate plus the gyro bias estimate it was compensated with, and
    /// the specific force.
    pub fn push(&mut self, rate_plus_bias: Vector3<f64>, force: Vector3<f64>) {
        self.rates.push_back(rate_plus_bias);
        self.forces.push_back(force);
        if self.rates.len() > self.len {
            self.rates.pop_front();
            self.forces.pop_front();
        }
    }

    /// The window's mean rate less `bias` when the window is full and passes both thresholds.
    pub fn static_rate(&self, z: &Zupt, bias: &Vector3<f64>) -> Option<Vector3<f64>> {
        if self.rates.len() < self.len {
            return None;
        }
        let n = self.len as f64;
        let mean_w: Vector3<f64> = self.rates.iter().sum::<Vector3<f64>>() / n - bias;
        let mean_f: Vector3<f64> = self.forces.iter().sum::<Vector3<f64>>() / n;
        let var_f: Vector3<f64> = self
            .forces
            .iter()
            .map(|f| (f - mean_f).component_mul(&(f - mean_f)))
            .sum::<Vector3<f64>>()
            / (n - 1.0);
        (mean_w.norm() < z.gyro_threshold && var_f.sum().sqrt() < z.accel_threshold).then_some(mean_w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vimu_core::attitude::quat_from_rotvec;

    /// The Jacobians against central differences of the exact point velocity.
    #[test]
    fn point_velocity_jacobians_match_finite_differences() {
        let c = quat_from_rotvec(&Vector3::new(0.1, -0.2, 2.0))
            .to_rotation_matrix()
            .into_inner();
        let v = Vector3::new(8.0, -3.0, 0.4);
        let w = Vector3::new(0.02, -0.01, 0.15);
        let l = Vector3::new(-1.3, 0.2, 0.5);
        let pv = point_velocity(&c, &v, &w, &w, &l);
        // The truth for an error: v = v̂ - δv, C = exp(φ×) Ĉ, ω = ω̂ - δb - diag(ω̂) δs.
        let truth = |dv: Vector3<f64>, phi: Vector3<f64>, db: Vector3<f64>, ds: Vector3<f64>| {
            let ct = quat_from_rotvec(&phi).to_rotation_matrix().into_inner() * c;
            let wt = w - db - w.component_mul(&ds);
            ct.transpose() * (v - dv) + wt.cross(&l)
        };
        let h = 1e-6;
        for (block, which) in [(&pv.d_vel, 0), (&pv.d_att, 1), (&pv.d_bg, 2), (&pv.d_sg, 3)] {
            for j in 0..3 {
                let mut e = Vector3::zeros();
                e[j] = h;
                let args = |s: f64| {
                    let mut a = [Vector3::zeros(); 4];
                    a[which] = e * s;
                    truth(a[0], a[1], a[2], a[3])
                };
                // Predicted minus true, differentiated: -(d truth / d error).
                let col = -(args(1.0) - args(-1.0)) / (2.0 * h);
                for i in 0..3 {
                    assert!(
                        (block[(i, j)] - col[i]).abs() < 1e-6,
                        "block {which} ({i}, {j}): {} against {}",
                        block[(i, j)],
                        col[i]
                    );
                }
            }
        }
        assert!(
            (pv.value
                - truth(
                    Vector3::zeros(),
                    Vector3::zeros(),
                    Vector3::zeros(),
                    Vector3::zeros()
                ))
            .norm()
                < 1e-12
        );
    }

    #[test]
    fn odometer_speed_is_interpolated_and_gaps_give_none() {
        let o = Odometer::new(
            vec![
                OdometerSample { t: 0.0, speed: 1.0 },
                OdometerSample { t: 0.1, speed: 2.0 },
                OdometerSample { t: 1.0, speed: 3.0 },
            ],
            Vector3::zeros(),
        );
        assert_eq!(o.speed_at(0.0), Some(1.0));
        assert!((o.speed_at(0.025).unwrap() - 1.25).abs() < 1e-12);
        assert_eq!(o.speed_at(0.5), None);
        assert_eq!(o.speed_at(-0.1), None);
        assert_eq!(o.speed_at(1.0), Some(3.0));
        assert_eq!(o.speed_at(1.1), None);
    }

    #[test]
    fn detector_needs_a_full_quiet_window() {
        let z = Zupt::default();
        let mut d = StaticDetector::new(0.05, 0.01);
        let g = Vector3::new(0.0, 0.0, -9.8);
        for _ in 0..4 {
            d.push(Vector3::zeros(), g);
        }
        assert!(d.static_rate(&z, &Vector3::zeros()).is_none(), "window not full");
        d.push(Vector3::zeros(), g);
        assert!(d.static_rate(&z, &Vector3::zeros()).is_some());
        d.push(Vector3::new(0.0, 0.0, 0.1), g);
        assert!(
            d.static_rate(&z, &Vector3::zeros()).is_none(),
            "turning at 1.1 deg/s mean"
        );
        let mut d = StaticDetector::new(0.05, 0.01);
        for k in 0..5 {
            d.push(
                Vector3::zeros(),
                g + Vector3::new(0.3 * (k as f64 - 2.0), 0.0, 0.0),
            );
        }
        assert!(d.static_rate(&z, &Vector3::zeros()).is_none(), "shaking");
    }
}
