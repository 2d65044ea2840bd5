//! The simulator: MuJoCo vehicle dynamics, mapped onto the rotating WGS84 Earth, give ideal
//! IMU data; sensor models turn them into low-cost and high-grade IMU pairs.

pub mod mujoco_run;

pub use mujoco_run::{MujocoError, SiteImu, SiteImuSample};
