//! The one error type of the crate, wrapping the errors of the crates it calls.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("scenario {file}: {what}")]
    Scenario { file: PathBuf, what: String },
    #[error("vehicle model {file}: {what}")]
    Model { file: PathBuf, what: String },
    #[error("sensor profile {file}: {what}")]
    Profile { file: PathBuf, what: String },
    #[error("simulation diverged at t = {t} s (non-finite state)")]
    Diverged { t: f64 },
    #[error(
        "vehicle model {file}: MuJoCo found the simulation unstable {when} ({what}) and reset its state, so the run stops; a stiffer mount, contact or controller than the model's timestep can integrate is the usual cause"
    )]
    Unstable {
        file: PathBuf,
        when: String,
        what: String,
    },
    #[error("truth trajectory: {0}")]
    Trajectory(#[from] vimu_core::TrajectoryError),
    #[error(transparent)]
    Io(#[from] vimu_io::Error),
    #[error("{path}: {source}")]
    File { path: PathBuf, source: std::io::Error },
    #[error("{0}")]
    Invalid(String),
}
