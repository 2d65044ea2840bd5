//! The files `vimu allan` writes: the analysis, its profile and its plot, each renamed into
//! place whole.

use std::path::{Path, PathBuf};

use crate::analysis::Analysis;
use crate::error::{AllanError, Result};

impl Analysis {
    /// Log-log plot: measured points with confidence bars, the fitted curve and each fitted
    /// term (dashed), one panel per triad.
    pub fn figure(&self) -> vimu_report::Figure {
        crate::plot::figure(self)
    }

    /// Write `allan.csv`, `noise.toml`, `imu.yaml`, `allan.png`, `allan.svg` and `summary.txt`
    /// into `dir` (created if needed; each file written to a temporary name, then renamed).
    pub fn write_all(
        &self,
        dir: &Path,
        profile_name: &str,
        source: &str,
        topic: &str,
    ) -> Result<Vec<PathBuf>> {
        std::fs::create_dir_all(dir).map_err(|e| AllanError::io(dir, e))?;
        let mut toml =
            String::from("# Fitted by `vimu allan`; noise_sigma holds the 1-sigma fit uncertainties.\n");
        toml.push_str(&self.profile(profile_name, source).to_toml_string());
        let files = [
            ("allan.csv", self.allan_csv()),
            ("noise.toml", toml),
            ("imu.yaml", self.kalibr_yaml(topic)),
            ("summary.txt", self.summary()),
        ];
        let mut out = Vec::new();
        for (name, text) in files {
            let p = dir.join(name);
            vimu_io::text::write_atomic(&p, text.as_bytes())?;
            out.push(p);
        }
        let (png, svg) = self.figure().save(&dir.join("allan"))?;
        out.extend([png, svg]);
        Ok(out)
    }
}
