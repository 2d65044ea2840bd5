//! vimu-io: the file formats of vimu and the validation pass every input goes through.
//!
//! * [`sequence`]: the data-set layout every stage reads and writes (a folder of sequences,
//!   each a folder with `meta.toml`, IMU CSV files, `gnss.csv`, `truth.csv`).
//! * [`formats`]: readers and writers for files that users bring: generic delimited text
//!   (optionally gzipped), KF-GINS text files, RTKLIB `.pos`, the SmartPNT layout (NovAtel
//!   `.imr`, Inertial Explorer truth export, `README.xml`), NumPy `.npy`, and the read-only
//!   device exports of the Movella DOT and of the WID data set's MRU-P.
//! * [`lidar`]: LiDAR returns (`lidar.csv`) and the known planes of a scene (`planes.csv`).
//! * [`validate`]: one validation pass (empty files, short rows, non-numbers, non-finite
//!   values, time order, gaps, jitter, saturation, unit mistakes) with either an error or a
//!   reported repair per finding, as the caller's [`Strictness`] says.
//! * [`convert`]: reading and writing any supported IMU format by name, and resampling.
//! * [`rows`]: numeric rows of delimited text, parsed on every core.
//! * [`mounting`]: the one way a sensor's mounting is written (a rotation, a preset, a chain).
//!
//! Inside: SI units, radians, NED navigation frame, forward-right-down body frame.

pub mod convert;
pub mod error;
pub mod formats;
pub mod lidar;
pub mod mounting;
pub mod rows;
pub mod sequence;
pub mod text;
pub mod time;
pub mod validate;

pub use error::{Error, Result};
pub use sequence::{
    GnssEntry, GnssFix, GnssStatus, GnssWriter, ImuEntry, ImuKind, ImuRole, ImuWriter, OdometerEntry,
    OdometerSample, Sequence, SequenceMeta, TruthEntry, TruthSample, TruthWriter, read_gnss, read_imu,
    read_truth, write_gnss, write_imu, write_truth,
};
pub use validate::{Finding, FindingKind, Strictness, ValidationConfig, ValidationReport};
