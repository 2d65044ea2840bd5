//! The one error type of the crate.

use std::path::PathBuf;

/// Everything that can go wrong in vimu-model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("configuration: {0}")]
    Config(String),
    #[error("{path}: {what}")]
    File { path: PathBuf, what: String },
    #[error("data: {0}")]
    Data(String),
    #[error("checkpoint {path}: {what}")]
    Checkpoint { path: PathBuf, what: String },
    #[error(transparent)]
    Io(#[from] vimu_io::Error),
    #[error(transparent)]
    Allan(#[from] vimu_allan::AllanError),
    #[error(transparent)]
    Figure(#[from] vimu_report::ReportError),
    #[cfg(feature = "torch")]
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
}

impl ModelError {
    pub(crate) fn file(path: impl Into<PathBuf>, what: impl std::fmt::Display) -> Self {
        ModelError::File {
            path: path.into(),
            what: what.to_string(),
        }
    }
    #[cfg(feature = "torch")]
    pub(crate) fn ckpt(path: impl Into<PathBuf>, what: impl std::fmt::Display) -> Self {
        ModelError::Checkpoint {
            path: path.into(),
            what: what.to_string(),
        }
    }
}

pub type Result<T> = std::result::Result<T, ModelError>;
