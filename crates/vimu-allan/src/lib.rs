//! Allan variance, noise-term fitting, sensor profiles and IMU error-process synthesis.
//!
//! SI inside (rad, rad/s, m/s², s); people's units only in profile keys and reports.
//!
//! - [`profile`]: [`SensorProfile`] TOML types (`scenarios/profiles/*.toml`).
//! - [`synth`]: [`ErrorModel`] (`new(&profile, rate_hz, seed)`, `apply(gyro, accel)`), [`synthesize_static`].
//! - [`thermal`]: the unit's temperature over a power-on and its thermal errors.
//! - [`avar`]: [`allan_deviation`] (overlapping = allantools `oadev`, non-overlapping = `adev`),
//!   octave or log-spaced τ grids; [`ci`]: EDF and χ² confidence intervals.
//! - [`fit`]: [`fit_noise`] (weighted NNLS of Q, N, B, K, R with uncertainties), [`slope_reading`].
//! - [`csvio`]: [`read_imu_csv`]; [`analysis`]: [`analyze`] and the exports (`allan.csv`,
//!   `noise.toml`, Kalibr `imu.yaml`, the plot through vimu-report); [`cli`]: the `vimu allan` command.

pub mod analysis;
pub mod avar;
pub mod ci;
pub mod cli;
pub mod csvio;
pub mod error;
mod export;
pub mod fit;
mod plot;
pub mod profile;
pub mod synth;
pub mod thermal;
pub mod units;

pub use analysis::{Analysis, CHANNELS, ChannelResult, analyze};
pub use avar::{
    AllanCurve, AllanOptions, AllanPoint, Estimator, TauGrid, allan_deviation, allan_deviation_many,
};
pub use csvio::{CsvLayout, ImuTable, TemperatureSummary, read_imu_csv};
pub use error::{AllanError, Result};
pub use fit::{FitOptions, NoiseFit, SlopeReading, TermFit, fit_noise, slope_reading};
pub use profile::{
    AccelNoise, AccelSpec, BiasInstabilityModel, GyroNoise, GyroSpec, NoiseTerms, SensorProfile,
};
pub use synth::{ErrorModel, ErrorSources, Realization, StaticSeries, synthesize_static, theoretical_avar};
pub use thermal::{AccelThermal, GyroThermal, PowerOn, ThermalEnvironment, ThermalUnit};
