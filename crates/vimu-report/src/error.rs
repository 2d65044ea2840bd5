//! The one error type of the crate.

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("font {path}: {msg} (install Debian's fonts-dejavu-core, or run `make setup`)")]
    Font { path: String, msg: String },
    #[error("figure {path}: {msg}")]
    Draw { path: String, msg: String },
    /// Writing a figure's file.
    #[error(transparent)]
    Io(#[from] vimu_io::Error),
}
