//! The one error type of the crate, wrapping the errors of the crates it calls.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum SurveyError {
    #[error("{path}: {what}")]
    Io { path: PathBuf, what: String },
    #[error(transparent)]
    Format(#[from] vimu_io::Error),
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Figure(#[from] vimu_report::ReportError),
    /// A navigation solution that could not be read.
    #[error(transparent)]
    Nav(#[from] vimu_nav::NavError),
}

impl SurveyError {
    pub fn io(path: &Path, e: impl std::fmt::Display) -> Self {
        SurveyError::Io {
            path: path.to_path_buf(),
            what: e.to_string(),
        }
    }
}
