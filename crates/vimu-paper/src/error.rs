//! The one error type of the crate, wrapping the errors of the crates it calls.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum PaperError {
    #[error("{}: {msg}", path.display())]
    Io { path: PathBuf, msg: String },
    #[error("{0}")]
    Format(String),
    #[error(transparent)]
    Figure(#[from] vimu_report::ReportError),
    #[error(transparent)]
    Nav(#[from] vimu_nav::NavError),
    #[error(transparent)]
    Data(#[from] vimu_io::Error),
    #[error(transparent)]
    Allan(#[from] vimu_allan::AllanError),
    #[error(transparent)]
    Sim(#[from] vimu_sim::SimError),
    #[error(transparent)]
    Model(#[from] vimu_model::ModelError),
    #[error(transparent)]
    Survey(#[from] vimu_survey::SurveyError),
    /// A stage that failed, and why.
    #[error("stage {name}: {source}")]
    Stage { name: String, source: Box<PaperError> },
}

impl PaperError {
    pub fn io(path: &Path, e: impl std::fmt::Display) -> Self {
        PaperError::Io {
            path: path.to_path_buf(),
            msg: e.to_string(),
        }
    }
}
