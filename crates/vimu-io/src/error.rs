//! The one error type of this crate. Every variant names the file; those that concern one
//! line name it too (1-based, as an editor shows it).

use std::fmt;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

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

/// The kind of a validation finding; [`Error::Invalid`] names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FindingKind {
    /// No data rows at all (always an error).
    EmptyFile,
    /// A row with fewer fields than the format needs.
    ShortRow,
    /// A row with more fields than the format has.
    LongRow,
    /// A field that is not a number (or not a known status word).
    NonNumeric,
    /// NaN or infinite value.
    NonFinite,
    /// An increment interval that is not positive.
    BadInterval,
    /// A value outside its physical range (latitude beyond ±90°, negative standard deviation).
    OutOfRange,
    /// A stamp earlier than the previous one.
    TimeBackwards,
    /// A stamp equal to the previous one.
    DuplicateStamp,
    /// An interval longer than `gap_factor` nominal intervals (note).
    Gap,
    /// Interval spread larger than `jitter_tolerance` of the nominal interval (note).
    RateJitter,
    /// A long run of one value at the channel's extreme: clipping.
    Saturation,
    /// A channel that never changes (note).
    ConstantChannel,
    /// Accelerometer magnitude near 1: the data are in g, not m/s².
    AccelInG,
    /// Gyro values too large for rad/s: the data are in degrees.
    GyroInDeg,
    /// A row that a format's exporter writes where no measurement exists (the all-zero first
    /// row of a Movella DOT export): dropped, never an error, as it is part of the format.
    PlaceholderRow,
}

impl fmt::Display for FindingKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FindingKind {
    /// The snake_case name, as in serialized reports.
    pub fn name(&self) -> &'static str {
        use FindingKind::*;
        match self {
            EmptyFile => "empty_file",
            ShortRow => "short_row",
            LongRow => "long_row",
            NonNumeric => "non_numeric",
            NonFinite => "non_finite",
            BadInterval => "bad_interval",
            OutOfRange => "out_of_range",
            TimeBackwards => "time_backwards",
            DuplicateStamp => "duplicate_stamp",
            Gap => "gap",
            RateJitter => "rate_jitter",
            Saturation => "saturation",
            ConstantChannel => "constant_channel",
            AccelInG => "accel_in_g",
            GyroInDeg => "gyro_in_deg",
            PlaceholderRow => "placeholder_row",
        }
    }
}
