//! The yaw offset between an IMU's forward axis and the direction a land vehicle travels.
//!
//! The moving-start alignment takes the yaw from the GNSS course, which assumes the IMU's
//! forward axis (after its configured mounting) is the direction of travel. A wheeled vehicle
//! driving straight has almost no side slip, so the mean angle of the solution's velocity in
//! the body frame over straight, fast driving measures what the mounting misses in yaw.

use nalgebra::{Rotation3, Vector3};

use crate::pipeline::Scenario;
use crate::solution::NavSample;

/// What the straight driving of a solution says about the yaw offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadingOffset {
    /// The yaw of the IMU-derived frame to the right of the direction of travel, rad: append
    /// `[0, 0, offset]` to the mounting (or [`rotate_yaw`] the scenario by it) to remove it.
    pub offset: f64,
    /// Median absolute deviation of the per-sample side slip, rad.
    pub spread: f64,
    /// Solution samples used.
    pub samples: usize,
}

/// Side slip `atan2(v_right, v_forward)` of the body-frame velocity at every sample faster
/// than `min_speed` (m/s) and turning slower than `max_yaw_rate` (rad/s); the offset is minus
/// its median. `None` without at least 100 such samples.
pub fn heading_offset(solution: &[NavSample], min_speed: f64, max_yaw_rate: f64) -> Option<HeadingOffset> {
    let mut slip = Vec::new();
    for w in solution.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let dt = b.t - a.t;
        if dt.is_nan() || dt <= 0.0 {
            continue;
        }
        let turn = (a.att.inverse() * b.att).scaled_axis();
        let v = b.att.inverse() * b.vel_ned;
        if v.x.hypot(v.y) >= min_speed && v.x > 0.0 && turn.z.abs() / dt <= max_yaw_rate {
            slip.push(v.y.atan2(v.x));
        }
    }
    if slip.len() < 100 {
        return None;
    }
    let m = vimu_core::stats::median(&mut slip);
    let mut dev: Vec<f64> = slip.iter().map(|s| (s - m).abs()).collect();
    Some(HeadingOffset {
        offset: -m,
        spread: vimu_core::stats::median(&mut dev),
        samples: slip.len(),
    })
}

/// The scenario with its IMU turned by `yaw` (rad) about the vehicle's down axis: the same as
/// appending `[0, 0, yaw]` (deg) to the mounting chain.
pub fn rotate_yaw(s: &Scenario, yaw: f64) -> Scenario {
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
    let mut out = s.clone();
    for x in &mut out.imu {
        x.dtheta = r * x.dtheta;
        x.dvel = r * x.dvel;
    }
    out
}
