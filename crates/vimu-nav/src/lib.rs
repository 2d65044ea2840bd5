//! Navigation evaluation: the GNSS/INS filters and smoothers that the virtual IMU feeds, and
//! the paper's metrics.
//!
//! * [`cli`]: the `vimu nav` and `vimu eval nav` commands (also the `vimu-nav` binary).
//! * [`input`]: time offset and mounting, input checks and reported repairs, outage windows,
//!   moving-start alignment from GNSS velocity.
//! * [`stochastic`]: the filter's IMU error model from a vimu-allan sensor profile.
//! * [`ekf`]: the 21-state loosely coupled error-state EKF (KF-GINS class) with optional RTS
//!   smoothing, and the pure INS.
//! * [`constraints`]: NHC, ZUPT/ZARU and a wheel odometer (the EKF's 22nd state) for the EKF and
//!   the smoother.
//! * [`smoother`]: the factor-graph smoother through [`graph`]'s backend boundary, on the real
//!   GTSAM 4.3 ([`gtsam`], the `gtsam` feature: pyo3 and the embedded CPython, on by default).
//! * [`metrics`]: E/N/U and yaw/pitch/roll errors against truth, RMS / MAX / CEP95, the
//!   improvement on the norm of three per-axis values (Table IV), CDFs, outage errors.
//! * [`solution`]: the solution at the IMU rate and its `solution.csv`.
//! * [`sim`]: simulated sequences from vimu-core's analytic trajectories, exact ideal
//!   increments and vimu-allan error synthesis, for tests and benchmarks.

pub mod cli;
pub mod constraints;
pub mod ekf;
pub mod error;
pub mod graph;
#[cfg(feature = "gtsam")]
pub mod gtsam;
pub mod heading;
pub mod input;
pub mod job;
pub mod metrics;
pub mod output;
pub mod pipeline;
pub mod recording;
pub mod sim;
pub mod smoother;
pub mod solution;
mod spill;
pub mod stochastic;
pub mod stream;

pub use constraints::{Constraints, Nhc, Odometer, OdometerSample, Zupt};
pub use ekf::{EkfConfig, EkfOutput, run_ekf, run_ins};
pub use error::NavError;
pub use graph::{
    FactorGraphBackend, GraphEpoch, GraphError, GraphProblem, GraphSolution, ImuNoise, NavCovariance,
    SolveMode,
};
#[cfg(feature = "gtsam")]
pub use gtsam::PyGtsam;
pub use input::{ImuErrors, InitialState, InputConfig, Prepared, align_moving, outage_windows, prepare};
pub use metrics::{ErrorSeries, Stats, Table, compare, gap_closed, improvement};
pub use smoother::{EarthHandling, SmootherConfig, SmootherOutput, run_smoother};
pub use solution::{NavSample, SampleStd, read_solution, write_solution};
pub use stochastic::{BiasMapping, ImuStochastic};
