//! Allan variance, noise-term fitting, sensor profiles and IMU error-process synthesis.
//!
//! SI inside (rad, rad/s, m/s², s); people's units only in profile keys and reports.
//!
//! - [`profile`]: [`SensorProfile`] TOML types (`scenarios/profiles/*.toml`).
//! - [`synth`]: [`ErrorModel`] (`new(&profile, rate_hz, seed)`, `apply(gyro, accel)`), [`synthesize_static`].

pub mod avar;
pub mod ci;
pub mod error;
pub mod profile;
pub mod synth;
pub mod units;

pub use avar::{
    AllanCurve, AllanOptions, AllanPoint, Estimator, TauGrid, allan_deviation, allan_deviation_many,
};
pub use error::{AllanError, Result};
pub use profile::{
    AccelNoise, AccelSpec, BiasInstabilityModel, GyroNoise, GyroSpec, NoiseTerms, SensorProfile,
};
pub use synth::{ErrorModel, Realization, StaticSeries, synthesize_static, theoretical_avar};
