//! The paper's experiment end to end: its stages ([`run`]: simulate, train, generate,
//! evaluate, navigate, each a library call with typed settings, resumable through marker
//! files), and from the files they leave in a run folder the tables (III and IV), the figures
//! (3 to 6 and the Allan curves), the report page and the run manifest; the airborne
//! experiment ([`airborne`]) on the same stages.

pub mod airborne;
pub mod config;
pub mod error;
pub mod figures;
pub mod gather;
pub mod manifest;
pub mod paper_numbers;
pub mod report;
pub mod run;
pub mod stages;
pub mod steps;
pub mod tables;

pub use error::PaperError;

use std::path::Path;

/// Writes through a temporary file beside `path` and a rename, so a reader (or an interrupt)
/// never sees half a file under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), PaperError> {
    Ok(vimu_io::text::write_atomic(path, bytes)?)
}
