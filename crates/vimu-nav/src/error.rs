//! The one error type of the crate, wrapping the errors of the crates it calls.

use std::path::PathBuf;

use crate::graph::GraphError;

/// Errors of the navigation crate.
#[derive(Debug, thiserror::Error)]
pub enum NavError {
    /// Input data that cannot be used as they are.
    #[error("navigation input: {0}")]
    Input(String),
    #[error("numerical failure: {0}")]
    Numerical(String),
    #[error(transparent)]
    Graph(#[from] GraphError),
    /// A data file or sequence folder that vimu-io refused.
    #[error(transparent)]
    Data(#[from] vimu_io::Error),
    /// A sensor profile that vimu-allan refused.
    #[error(transparent)]
    Profile(#[from] vimu_allan::AllanError),
    #[error("mechanization: {0}")]
    Mech(#[from] vimu_core::MechError),
    #[error("Earth model: {0}")]
    Earth(#[from] vimu_core::EarthError),
    #[error(transparent)]
    Figure(#[from] vimu_report::ReportError),
    #[error("{}: {what}", path.display())]
    Io { path: PathBuf, what: String },
    #[error("{}:{line}: {what}", path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        what: String,
    },
}
