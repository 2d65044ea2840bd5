//! vimu-real: the paper's experiment on real low-cost / reference IMU pairs.
//!
//! A handful of real recordings cannot be split into a training and a test set once: every
//! number here comes from leave-one-recording-out folds ([`study`]), with the classical
//! corrections a navigation engineer would try first ([`methods`]: an offset, a static
//! calibration, an affine calibration, least-squares FIRs) and the bound of a perfect
//! per-power-on calibration beside the learned models, each fitted on the training
//! recordings only. What they are scored on ([`metrics`]): the paper's Table III (RMSE per
//! axis against the aligned reference) and what an INS feels in an outage, the open-loop
//! strapdown error over windows of 1 to 30 s.

pub mod error;
pub mod layout;
pub mod methods;
pub mod metrics;
pub mod options;
pub mod report;
pub mod study;

pub use error::RealError;
pub use study::{FoldResult, Pooled, StudyOptions, pool, run};
