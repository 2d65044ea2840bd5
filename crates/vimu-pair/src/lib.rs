//! vimu-pair: a low-cost / reference IMU pair from two recordings.
//!
//! Two IMUs on one rig, each recorded to a file of its own, become one sequence folder like
//! the simulator's: the low-cost IMU as recorded, the reference resampled onto the low-cost
//! stamps (anti-aliased), GNSS on the same time base, and `meta.toml` with the mountings and
//! lever arms that [`estimate::align`] found. `train`, `generate`, `eval imu` and `nav` read
//! the folder unchanged. The report (`pair.toml`, `report.md`, `pair.png`/`.svg`) gives every
//! estimate with its standard error and the fit's residuals.

pub mod config;
pub mod error;
pub mod estimate;
pub mod signal;
mod write;

pub use config::{
    AlignOptions, ClockMode, GnssClock, LeverArmMode, PairConfig, RateMode, RotationFrom, SCHEMA,
};
pub use error::PairError;
pub use estimate::{Alignment, Est, SegmentLag, align, filter_reference};
pub use signal::Stream;
pub use write::{PairSummary, build};
