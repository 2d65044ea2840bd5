//! The configuration of `vimu pair`: two IMU files, optional GNSS, and how to align them.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Deserializer};
use vimu_core::choices;
use vimu_io::convert::ImuFormat;
use vimu_io::formats::TextImuOptions;

use crate::error::PairError;

/// Every key with its unit and default, as `vimu pair --print-config` prints it.
pub const SCHEMA: &str = include_str!("pair_schema.toml");

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairConfig {
    #[serde(default)]
    pub name: Option<String>,
    pub lowcost: ImuSource,
    pub reference: ReferenceSource,
    #[serde(default)]
    pub gnss: Option<GnssSource>,
    #[serde(default)]
    pub align: AlignOptions,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuSource {
    pub file: PathBuf,
    pub format: String,
    #[serde(default)]
    pub text: Option<TextImuOptions>,
    #[serde(default)]
    pub profile: Option<String>,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSource {
    pub file: PathBuf,
    pub format: String,
    #[serde(default)]
    pub text: Option<TextImuOptions>,
    #[serde(default)]
    pub profile: Option<String>,
    #[serde(default, deserialize_with = "vimu_io::mounting::rpy_deg")]
    pub mounting_rpy_deg: [f64; 3],
    #[serde(default)]
    pub lever_arm_m: [f64; 3],
}

impl ReferenceSource {
    pub fn imu(&self) -> ImuSource {
        ImuSource {
            file: self.file.clone(),
            format: self.format.clone(),
            text: self.text.clone(),
            profile: self.profile.clone(),
        }
    }
}

/// Whose clock stamps the GNSS fixes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GnssClock {
    #[default]
    Reference,
    Lowcost,
}
choices!(GnssClock { Reference => "reference", Lowcost => "lowcost" });

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GnssSource {
    pub file: PathBuf,
    pub format: String,
    #[serde(default)]
    pub clock: GnssClock,
    #[serde(default)]
    pub antenna_lever_arm_m: [f64; 3],
    #[serde(default = "default_std")]
    pub std_m: f64,
    #[serde(default = "default_q")]
    pub max_rtklib_q: u32,
}

fn default_std() -> f64 {
    0.05
}

fn default_q() -> u32 {
    2
}

/// Whether the two recorders share one clock.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ClockMode {
    #[default]
    Shared,
    Separate,
}
choices!(ClockMode { Shared => "shared", Separate => "separate" });

/// Whether a clock-rate difference is estimated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RateMode {
    #[default]
    Estimate,
    None,
}
choices!(RateMode { Estimate => "estimate", None => "none" });

/// What the rotation between the axes is fitted to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RotationFrom {
    /// The angular rates alone (a constant gyro offset free).
    Gyro,
    /// The angular rates and the specific forces with their mean (gravity) kept.
    #[default]
    GyroAndGravity,
}
choices!(RotationFrom { Gyro => "gyro", GyroAndGravity => "gyro_and_gravity" });

/// The lever arm: estimated, zero, or given (reference axes, m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum LeverArmMode {
    #[default]
    Estimate,
    None,
    Given([f64; 3]),
}

impl<'de> Deserialize<'de> for LeverArmMode {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Repr {
            Word(String),
            Vector([f64; 3]),
        }
        match Repr::deserialize(d) {
            Ok(Repr::Word(w)) if w == "estimate" => Ok(LeverArmMode::Estimate),
            Ok(Repr::Word(w)) if w == "none" => Ok(LeverArmMode::None),
            Ok(Repr::Vector(v)) => Ok(LeverArmMode::Given(v)),
            _ => Err(serde::de::Error::custom(
                "lever_arm: \"estimate\", \"none\" or [x, y, z] in metres",
            )),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AlignOptions {
    pub clock: ClockMode,
    pub max_lag_s: f64,
    pub min_overlap_s: f64,
    pub segment_s: f64,
    pub min_correlation: f64,
    pub clock_rate: RateMode,
    pub max_rate_ppm: f64,
    pub rotation: RotationFrom,
    pub lever_arm: LeverArmMode,
    pub lever_arm_max_std_m: f64,
}

impl Default for AlignOptions {
    fn default() -> Self {
        AlignOptions {
            clock: ClockMode::Shared,
            max_lag_s: 1.0,
            min_overlap_s: 30.0,
            segment_s: 20.0,
            min_correlation: 0.6,
            clock_rate: RateMode::Estimate,
            max_rate_ppm: 20000.0,
            rotation: RotationFrom::GyroAndGravity,
            lever_arm: LeverArmMode::Estimate,
            lever_arm_max_std_m: 0.02,
        }
    }
}

impl AlignOptions {
    /// Every number in its range; the error names the key.
    pub fn check(&self) -> Result<(), String> {
        let positive = [
            ("max_lag_s", self.max_lag_s),
            ("min_overlap_s", self.min_overlap_s),
            ("segment_s", self.segment_s),
            ("max_rate_ppm", self.max_rate_ppm),
            ("lever_arm_max_std_m", self.lever_arm_max_std_m),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("[align] {k} = {v}: must be a positive number"));
            }
        }
        if !(self.min_correlation > 0.0 && self.min_correlation < 1.0) {
            return Err(format!(
                "[align] min_correlation = {}: must lie between 0 and 1",
                self.min_correlation
            ));
        }
        if let LeverArmMode::Given(l) = self.lever_arm
            && l.iter().any(|v| !v.is_finite())
        {
            return Err("[align] lever_arm: every component must be a number".into());
        }
        Ok(())
    }
}

/// The 1-based line of a TOML error's position in `text` (0 when it has none).
fn toml_line(text: &str, e: &toml::de::Error) -> usize {
    e.span()
        .map_or(0, |r| text[..r.start.min(text.len())].matches('\n').count() + 1)
}

impl PairConfig {
    /// Reads and checks a configuration file; errors name the file and the line. Relative
    /// paths in it are made relative to the file's folder.
    pub fn load(path: &Path) -> Result<Self, PairError> {
        let text = std::fs::read_to_string(path).map_err(|e| PairError::Config {
            path: path.to_path_buf(),
            line: 0,
            what: e.to_string(),
        })?;
        Self::parse(&text, path)
    }

    /// Parses `text` as the file `path`.
    pub fn parse(text: &str, path: &Path) -> Result<Self, PairError> {
        let bad = |line: usize, what: String| PairError::Config {
            path: path.to_path_buf(),
            line,
            what,
        };
        let mut c: PairConfig =
            toml::from_str(text).map_err(|e| bad(toml_line(text, &e), e.message().to_string()))?;
        c.align.check().map_err(|w| bad(0, w))?;
        let base = path.parent().unwrap_or(Path::new("."));
        c.lowcost.file = base.join(&c.lowcost.file);
        c.reference.file = base.join(&c.reference.file);
        if let Some(g) = &mut c.gnss {
            g.file = base.join(&g.file);
            if !(g.std_m.is_finite() && g.std_m > 0.0) {
                return Err(bad(
                    0,
                    format!("[gnss] std_m = {}: must be a positive number", g.std_m),
                ));
            }
        }
        for (table, src) in [("lowcost", &c.lowcost), ("reference", &c.reference.imu())] {
            src.imu_format(table)
                .map_err(|w| bad(0, format!("[{table}] {w}")))?;
        }
        if c.name.is_none() {
            c.name = path.file_stem().map(|s| s.to_string_lossy().into_owned());
        }
        Ok(c)
    }
}

impl ImuSource {
    /// The file's format; a text layout must come with `format = "text"` and only with it.
    pub fn imu_format(&self, table: &str) -> Result<ImuFormat, String> {
        ImuFormat::configured(&self.format, self.text.as_ref(), table)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_printed_schema_parses_with_its_values() {
        let c = PairConfig::parse(SCHEMA, Path::new("/data/wid/trial02.toml")).expect("schema parses");
        assert_eq!(c.name.as_deref(), Some("trial02"));
        assert_eq!(c.lowcost.file, Path::new("/data/wid/trial02_dot.csv.gz"));
        assert_eq!(c.align.clock, ClockMode::Separate);
        assert_eq!(c.gnss.as_ref().map(|g| g.clock), Some(GnssClock::Reference));
        let defaults = AlignOptions {
            clock: ClockMode::Separate,
            ..AlignOptions::default()
        };
        assert_eq!(c.align, defaults, "the schema's [align] values are the defaults");
    }

    #[test]
    fn bad_keys_and_values_name_the_file_and_line() {
        let base = "[lowcost]\nfile = \"a.csv\"\nformat = \"vimu\"\n[reference]\nfile = \"b.csv\"\nformat = \"vimu\"\n";
        let err = |extra: &str| {
            PairConfig::parse(&format!("{base}{extra}"), Path::new("p.toml"))
                .unwrap_err()
                .to_string()
        };
        let e = err("[align]\nclock = \"sharde\"\n");
        assert!(e.contains("p.toml:8") && e.contains("shared or separate"), "{e}");
        let e = err("[align]\nsegment = 3\n");
        assert!(e.contains("p.toml:8") && e.contains("segment"), "{e}");
        let e = err("[align]\nlever_arm = \"maybe\"\n");
        assert!(e.contains("p.toml:8") && e.contains("estimate"), "{e}");
        let e = err("[align]\nmin_correlation = 1.5\n");
        assert!(e.contains("min_correlation"), "{e}");
        let e = PairConfig::parse(
            &base.replace("\"vimu\"\n[ref", "\"csvx\"\n[ref"),
            Path::new("p.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("[lowcost]") && e.contains("csvx") && e.contains("kf-gins"),
            "{e}"
        );
        let e = PairConfig::parse(&base.replace("[reference]\n", ""), Path::new("p.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("p.toml"), "{e}");
    }
}
