//! IMU samples in both output styles that sensors use.
//!
//! A *rate* sample holds angular rate (rad/s) and specific force (m/s²) at its time stamp.
//! An *increment* sample holds the integral of both over the interval that ends at its time
//! stamp: delta-theta (rad) and delta-v (m/s). Conversion between the two treats the rate as
//! constant over each interval, which is exactly invertible; it needs the interval, so the
//! first rate sample of a series needs the interval that precedes it (`dt0`).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RateSample {
    /// Time stamp, s.
    pub t: f64,
    /// Angular rate of the body with respect to inertial space, body frame, rad/s.
    pub gyro: Vector3<f64>,
    /// Specific force, body frame, m/s².
    pub accel: Vector3<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IncrementSample {
    /// Time stamp at the end of the interval, s.
    pub t: f64,
    /// Length of the interval that ends at `t`, s.
    pub dt: f64,
    /// Angle increment over the interval, body frame, rad.
    pub dtheta: Vector3<f64>,
    /// Velocity increment (integrated specific force) over the interval, body frame, m/s.
    pub dvel: Vector3<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ImuSeries {
    Rates(Vec<RateSample>),
    Increments(Vec<IncrementSample>),
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ImuError {
    #[error("sample {index}: time {t} s does not increase on the previous sample")]
    NonIncreasingTime { index: usize, t: f64 },
    #[error("sample {index}: interval {dt} s is not a positive finite number")]
    BadInterval { index: usize, dt: f64 },
}

impl IncrementSample {
    /// The mean rate over the interval.
    pub fn to_rate(&self) -> RateSample {
        RateSample {
            t: self.t,
            gyro: self.dtheta / self.dt,
            accel: self.dvel / self.dt,
        }
    }
}

impl RateSample {
    /// The increment over an interval of `dt` ending at this sample, rate held constant.
    pub fn to_increment(&self, dt: f64) -> IncrementSample {
        IncrementSample {
            t: self.t,
            dt,
            dtheta: self.gyro * dt,
            dvel: self.accel * dt,
        }
    }
}

impl ImuSeries {
    pub fn len(&self) -> usize {
        match self {
            ImuSeries::Rates(v) => v.len(),
            ImuSeries::Increments(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn times(&self) -> Vec<f64> {
        match self {
            ImuSeries::Rates(v) => v.iter().map(|s| s.t).collect(),
            ImuSeries::Increments(v) => v.iter().map(|s| s.t).collect(),
        }
    }

    /// Rates; increments become the mean rate over their interval.
    pub fn to_rates(&self) -> Vec<RateSample> {
        match self {
            ImuSeries::Rates(v) => v.clone(),
            ImuSeries::Increments(v) => v.iter().map(IncrementSample::to_rate).collect(),
        }
    }

    /// Increments; the interval of sample `k > 0` is `t[k] - t[k-1]`, that of sample 0 is `dt0`.
    pub fn to_increments(&self, dt0: f64) -> Result<Vec<IncrementSample>, ImuError> {
        match self {
            ImuSeries::Increments(v) => Ok(v.clone()),
            ImuSeries::Rates(v) => {
                let mut out = Vec::with_capacity(v.len());
                for (k, s) in v.iter().enumerate() {
                    let dt = if k == 0 { dt0 } else { s.t - v[k - 1].t };
                    if !(dt.is_finite() && dt > 0.0) {
                        return Err(if k == 0 {
                            ImuError::BadInterval { index: 0, dt }
                        } else {
                            ImuError::NonIncreasingTime { index: k, t: s.t }
                        });
                    }
                    out.push(s.to_increment(dt));
                }
                Ok(out)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn v3() -> impl Strategy<Value = Vector3<f64>> {
        (-10.0..10.0f64, -10.0..10.0f64, -10.0..10.0f64).prop_map(|(a, b, c)| Vector3::new(a, b, c))
    }

    proptest! {
        #[test]
        fn rate_increment_round_trip(gyro in v3(), accel in v3(), t in 0.0..1e6f64, dt in 1e-4..1.0f64) {
            let r = RateSample { t, gyro, accel };
            let back = r.to_increment(dt).to_rate();
            prop_assert!((back.gyro - gyro).norm() <= 1e-14 * (1.0 + gyro.norm()));
            prop_assert!((back.accel - accel).norm() <= 1e-14 * (1.0 + accel.norm()));
            prop_assert_eq!(back.t, t);
        }
    }

    #[test]
    fn series_conversion_uses_stamp_differences() {
        let rates: Vec<RateSample> = (0..5)
            .map(|k| RateSample {
                t: 0.005 * k as f64,
                gyro: Vector3::new(0.1, 0.0, -0.2),
                accel: Vector3::new(0.0, 0.0, -9.8),
            })
            .collect();
        let inc = ImuSeries::Rates(rates).to_increments(0.005).unwrap();
        assert_eq!(inc.len(), 5);
        for s in &inc {
            assert!((s.dt - 0.005).abs() < 1e-15);
            assert!((s.dvel.z + 9.8 * 0.005).abs() < 1e-15);
        }
    }

    #[test]
    fn non_increasing_time_is_an_error() {
        let s = |t| RateSample {
            t,
            gyro: Vector3::zeros(),
            accel: Vector3::zeros(),
        };
        let err = ImuSeries::Rates(vec![s(0.0), s(0.01), s(0.01)])
            .to_increments(0.01)
            .unwrap_err();
        assert_eq!(err, ImuError::NonIncreasingTime { index: 2, t: 0.01 });
    }
}
