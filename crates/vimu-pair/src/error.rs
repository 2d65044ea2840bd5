use std::path::PathBuf;

/// What can stop a pair from being built.
#[derive(Debug, thiserror::Error)]
pub enum PairError {
    #[error("{}{}: {what}", path.display(), at_line(*line))]
    Config {
        path: PathBuf,
        line: usize,
        what: String,
    },
    #[error(transparent)]
    Io(#[from] vimu_io::Error),
    #[error("{0}")]
    Input(String),
    /// The recordings share too little time.
    #[error("no overlap: {0}")]
    NoOverlap(String),
    /// The two do not record one motion (or too little of it).
    #[error("uncorrelated: {0}")]
    Uncorrelated(String),
    /// The stamps drift in a way no offset and rate describe.
    #[error("rate mismatch: {0}")]
    RateMismatch(String),
    #[error("{0}")]
    Report(String),
}

/// `:N` for a known line, nothing for 0.
fn at_line(line: usize) -> String {
    if line > 0 {
        format!(":{line}")
    } else {
        String::new()
    }
}
