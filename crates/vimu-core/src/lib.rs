//! The inertial core of vimu: SI units throughout (rad, rad/s, m/s², m, s).
//!
//! Frames: navigation frame NED, body frame forward-right-down, Earth frame ECEF, geodetic
//! coordinates on WGS84. Attitude is body-to-navigation (see [`attitude`] for the exact
//! quaternion and Euler conventions).
//!
//! * [`earth`]: WGS84 constants, normal gravity, radii, Earth and transport rate,
//!   geodetic/ECEF/NED/ENU conversions and local tangent-plane offsets.
//! * [`attitude`]: quaternion, DCM, yaw-pitch-roll, rotation vector, angle wrapping.
//! * [`imu`]: rate and increment samples and series.
//! * [`mech`]: the two-sample strapdown mechanization (KF-GINS class) and [`NavState`].
//! * [`align`]: static coarse alignment (levelling + gyrocompassing, TRIAD) and heading from
//!   GNSS velocity.
//! * [`traj`]: the [`Trajectory`] trait, analytic and spline (dense-sample) trajectories, and
//!   exact ideal IMU increments from them.

pub mod align;
pub mod attitude;
pub mod earth;
pub mod imu;
pub mod mech;
pub mod traj;

pub use align::{AlignError, attitude_from_velocity, coarse_align_increments, coarse_align_static};
pub use attitude::Euler;
pub use earth::{EarthError, Geodetic};
pub use imu::{ImuError, ImuSeries, IncrementSample, RateSample};
pub use mech::{MechError, Mechanizer, NavState, mechanize_step};
pub use traj::{
    AnalyticTrajectory, Curvilinear, LocalPoseSample, MeridianCruise, PoseSample, Quadrature, Signal,
    SplineTrajectory, Trajectory, TrajectoryError, TrajectoryPoint, Turntable, ideal_increments,
    integrate_rates, uniform_times,
};
