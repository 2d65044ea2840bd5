//! The factor-graph smoother's boundary: a problem in a locally level navigation frame, and a
//! backend that solves it.
//!
//! GTSAM's C++ headers cannot be had on the machines this project targets (no Debian package,
//! no crate, and the PyPI wheels ship the compiled library without headers), so the one
//! backend today, `gtsam::PyGtsam` (the `gtsam` feature, on by default), drives the real GTSAM 4.3 through its official Python bindings
//! in an interpreter embedded with pyo3. Everything GTSAM-specific sits behind
//! [`FactorGraphBackend`], so a cxx backend can replace it where the headers exist.

use nalgebra::{SMatrix, UnitQuaternion, Vector3};

/// Continuous-time IMU noise for preintegration, SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuNoise {
    /// Gyro white-noise density, rad/s/√Hz.
    pub gyro_sigma: f64,
    /// Accelerometer white-noise density, m/s²/√Hz.
    pub accel_sigma: f64,
    /// Gyro bias random walk, rad/s/√s.
    pub gyro_bias_rw: f64,
    /// Accelerometer bias random walk, m/s²/√s.
    pub accel_bias_rw: f64,
    /// Integration uncertainty of position from velocity, m/s/√Hz.
    pub integration_sigma: f64,
}

/// One IMU sample as preintegration consumes it: the interval and the rates held over it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuMeasurement {
    pub dt: f64,
    pub accel: Vector3<f64>,
    pub gyro: Vector3<f64>,
}

/// A GNSS antenna position in the navigation frame with its standard deviations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GnssPosition {
    pub pos: Vector3<f64>,
    pub sigma: Vector3<f64>,
}

/// A graph state: one is created at each epoch.
#[derive(Clone, Debug, PartialEq)]
pub struct GraphEpoch {
    pub t: f64,
    /// IMU samples from the previous epoch up to this one (empty for the first epoch).
    pub imu: Vec<ImuMeasurement>,
    pub gnss: Option<GnssPosition>,
    pub vehicle: EpochConstraints,
}

/// A point of the vehicle at an epoch: where it is from the IMU (body frame, m) and the body
/// rate there (rad/s), which moves it relative to the IMU.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointRate {
    pub point: Vector3<f64>,
    pub rate: Vector3<f64>,
}

/// Vehicle constraints at one epoch (see [`crate::constraints`]): factors on its pose and
/// velocity, `v_p = Rᵀ v + ω × l` in the body frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpochConstraints {
    /// No lateral or vertical velocity at the point, with these 1σ (m/s).
    pub nhc: Option<(PointRate, [f64; 2])>,
    /// At rest: zero velocity with this 1σ (m/s).
    pub zupt: Option<f64>,
    /// At rest: the gyro bias is this window-mean rate less the Earth rate (rad/s), 1σ (rad/s).
    pub zaru: Option<(Vector3<f64>, f64)>,
    /// The odometer's speed `u` (m/s) at the point with its 1σ: `u = (1 + k) v_p,x`, `k` the
    /// problem's one scale-factor variable.
    pub odometer: Option<(PointRate, f64, f64)>,
}

/// The state at an epoch: pose, velocity, biases.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraphState {
    pub t: f64,
    /// Position of the IMU in the navigation frame, m.
    pub pos: Vector3<f64>,
    pub vel: Vector3<f64>,
    /// Body-to-navigation attitude.
    pub att: UnitQuaternion<f64>,
    pub gyro_bias: Vector3<f64>,
    pub accel_bias: Vector3<f64>,
}

/// Standard deviations of the prior on the first state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PriorSigmas {
    pub pos: f64,
    pub vel: f64,
    pub att: f64,
    pub gyro_bias: f64,
    pub accel_bias: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct GraphProblem {
    /// Gravity vector in the navigation frame (for NED: [0, 0, +g]), m/s².
    pub gravity: Vector3<f64>,
    /// Rotation rate of the navigation frame used for Coriolis compensation, rad/s.
    pub omega_coriolis: Vector3<f64>,
    /// GNSS antenna position in the body frame, relative to the IMU, m.
    pub lever_arm: Vector3<f64>,
    pub noise: ImuNoise,
    /// The prior on the first state; its `t` is ignored.
    pub initial: GraphState,
    pub prior: PriorSigmas,
    pub epochs: Vec<GraphEpoch>,
    /// 1σ of the zero-mean prior on the odometer scale factor, where epochs have odometer
    /// factors.
    pub odometer_scale_sigma: Option<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveMode {
    /// Build the whole graph, then Levenberg-Marquardt.
    Batch,
    /// ISAM2, one update per epoch; the result is its final estimate.
    Incremental,
}

vimu_core::choices!(SolveMode { Batch => "batch", Incremental => "isam2" });

/// The marginal covariance of an epoch's position, velocity and attitude in the problem's
/// navigation frame, ordered and signed as the EKF's error state (so that both solvers' standard
/// deviations mean the same): `δr = r̂ - r` (m), `δv = v̂ - v` (m/s), `φ` with `R = exp(φ×) R̂`
/// (rad), where `r, v, R` are the true values and the hatted ones the solution.
pub type NavCovariance = SMatrix<f64, 9, 9>;

#[derive(Clone, Debug, PartialEq)]
pub struct GraphSolution {
    pub states: Vec<GraphState>,
    /// One per state: its marginal covariance at the solution.
    pub covariances: Vec<NavCovariance>,
    /// Total weighted squared error of all factors at the solution.
    pub error: f64,
    /// The odometer scale factor, where the problem has one.
    pub odometer_scale: Option<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    #[error("graph problem has no epochs")]
    Empty,
    #[error("epoch {index}: {what}")]
    BadEpoch { index: usize, what: String },
    #[error("GTSAM (through Python) failed: {0}. If gtsam cannot be imported, run `make setup`")]
    Backend(String),
}

pub trait FactorGraphBackend {
    fn solve(&self, problem: &GraphProblem, mode: SolveMode) -> Result<GraphSolution, GraphError>;

    /// Like [`FactorGraphBackend::solve`], starting the optimizer from `guess` (one state per
    /// epoch) instead of states dead-reckoned from the prior: a long low-cost IMU run
    /// dead-reckoned for minutes is too far from the solution for Levenberg-Marquardt.
    fn solve_from(
        &self,
        problem: &GraphProblem,
        mode: SolveMode,
        guess: &[GraphState],
    ) -> Result<GraphSolution, GraphError>;
}

/// The backend of a build without one (no `gtsam` feature): never constructed, every solve an
/// error.
#[cfg(not(feature = "gtsam"))]
pub struct NoBackend;

#[cfg(not(feature = "gtsam"))]
impl FactorGraphBackend for NoBackend {
    fn solve(&self, _: &GraphProblem, _: SolveMode) -> Result<GraphSolution, GraphError> {
        Err(GraphError::Backend(
            "no factor-graph backend in this build".into(),
        ))
    }

    fn solve_from(
        &self,
        _: &GraphProblem,
        _: SolveMode,
        _: &[GraphState],
    ) -> Result<GraphSolution, GraphError> {
        Err(GraphError::Backend(
            "no factor-graph backend in this build".into(),
        ))
    }
}
