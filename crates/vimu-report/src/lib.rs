//! Figures and tables for vimu's reports.
//!
//! Every figure is written twice, as PNG (for the report page and quick looks) and as SVG (for
//! papers), from one description. Text is drawn with the DejaVu Sans font of the system
//! (Debian's `fonts-dejavu-core`, which `scripts/setup.sh` installs where it is missing), so
//! plotting needs no font service.

pub mod error;
pub mod figure;
pub mod table;

pub use error::ReportError;
pub use figure::{Figure, Panel, Series, Thinning, cdf, cdf_points, cdf_ranks, cdf_thinned};
pub use table::Table;
