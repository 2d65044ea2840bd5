//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in this crate. No function panics on user input; each
/// failure comes back as one of these, naming the file and line where there is one.
#[derive(Debug, thiserror::Error)]
pub enum AllanError {
    /// The series is too short for the requested analysis.
    #[error("series too short: {len} samples, need at least {need}")]
    TooShort { len: usize, need: usize },
    /// A sample is NaN or infinite.
    #[error("sample {index} is not finite ({value})")]
    NonFinite { index: usize, value: f64 },
    /// A rate, step or other parameter is out of its valid range.
    #[error("invalid parameter {name}: {problem}")]
    InvalidParameter { name: &'static str, problem: String },
    /// Channels given together differ in length.
    #[error("channels differ in length: {0:?}")]
    LengthMismatch(Vec<usize>),
    /// A problem in an input file, at a line (1-based; 0 when it concerns the whole file).
    #[error("{}:{line}: {problem}", file.display())]
    File {
        file: PathBuf,
        line: usize,
        problem: String,
    },
    /// An I/O failure on a file.
    #[error("{}: {error}", file.display())]
    Io { file: PathBuf, error: std::io::Error },
    /// A profile file that does not parse or does not make sense.
    #[error("{}: {problem}", file.display())]
    Profile { file: PathBuf, problem: String },
    /// A file that vimu-io could not read (missing, broken gzip, not text).
    #[error(transparent)]
    Input(#[from] vimu_io::Error),
    #[error(transparent)]
    Figure(#[from] vimu_report::ReportError),
    /// The noise fit has too few usable points.
    #[error("noise fit needs at least {need} Allan points with degrees of freedom, got {got}")]
    FitTooFewPoints { got: usize, need: usize },
}

/// Result with [`AllanError`].
pub type Result<T> = std::result::Result<T, AllanError>;

impl AllanError {
    pub(crate) fn param(name: &'static str, problem: impl Into<String>) -> Self {
        AllanError::InvalidParameter {
            name,
            problem: problem.into(),
        }
    }
    pub(crate) fn io(file: impl Into<PathBuf>, source: std::io::Error) -> Self {
        AllanError::Io {
            file: file.into(),
            error: source,
        }
    }
}

/// A profile parameter that must be finite and non-negative.
pub(crate) fn check_nonneg(values: &[f64], what: &'static str) -> Result<()> {
    if values.iter().any(|x| !x.is_finite() || *x < 0.0) {
        return Err(AllanError::param(
            what,
            format!("must be finite and >= 0, got {values:?}"),
        ));
    }
    Ok(())
}
