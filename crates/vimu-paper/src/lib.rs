//! The paper's experiment end to end: its stages ([`run`]: simulate, train, generate,
//! evaluate, navigate, each a library call with typed settings, resumable through marker
//! files), and from the files they leave in a run folder the tables (III and IV), the figures
//! (3 to 6 and the Allan curves), the report page and the run manifest; the airborne
//! experiment ([`airborne`]) on the same stages.

pub mod airborne;
pub mod config;
pub mod figures;
pub mod gather;
pub mod manifest;
pub mod paper_numbers;
pub mod report;
pub mod run;
pub mod stages;
pub mod steps;
pub mod tables;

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

/// Writes through a temporary file beside `path` and a rename, so a reader (or an interrupt)
/// never sees half a file under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), PaperError> {
    Ok(vimu_io::text::write_atomic(path, bytes)?)
}
