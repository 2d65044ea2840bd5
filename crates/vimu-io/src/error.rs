//! The one error type of this crate. Every variant names the file; those that concern one
//! line name it too (1-based, as an editor shows it).

use std::path::PathBuf;

use crate::validate::FindingKind;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A line that cannot be read as a record of the format.
    #[error("{}:{line}: {what}", path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        what: String,
    },
    /// A problem with the file as a whole (header, binary layout, encoding).
    #[error("{}: {what}", path.display())]
    Format { path: PathBuf, what: String },
    /// A validation finding that the chosen strictness makes fatal.
    #[error("{}{}: {kind}: {what}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Invalid {
        path: PathBuf,
        line: Option<usize>,
        kind: FindingKind,
        what: String,
    },
    /// A sequence folder whose `meta.toml` is missing, malformed or names missing files.
    #[error("sequence {}: {what}", dir.display())]
    Sequence { dir: PathBuf, what: String },
    /// A value that a writer refuses to put into a file (non-finite, time not increasing).
    #[error("{}: record {index}: {what}", path.display())]
    Write {
        path: PathBuf,
        index: usize,
        what: String,
    },
    /// Options that do not fit together (for example a column map without a time column).
    #[error("{0}")]
    Options(String),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn parse(path: impl Into<PathBuf>, line: usize, what: impl Into<String>) -> Self {
        Error::Parse {
            path: path.into(),
            line,
            what: what.into(),
        }
    }
    pub(crate) fn format(path: impl Into<PathBuf>, what: impl Into<String>) -> Self {
        Error::Format {
            path: path.into(),
            what: what.into(),
        }
    }
}
