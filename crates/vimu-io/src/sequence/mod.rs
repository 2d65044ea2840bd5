//! The data-set layout that every stage reads and writes.
//!
//! A data set is a folder of sequences; a sequence is a folder with `meta.toml` and the files
//! it names (IMU CSV files, `gnss.csv`, `truth.csv`). See `docs/formats.md`.

mod gnss;
pub(crate) use gnss::{check_fixes, deg_for};
mod imu;
pub(crate) use imu::{rows_temperature, rows_to_series};
mod odometer;
pub mod stream;
mod truth;
pub(crate) use truth::check_truth;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use vimu_core::ImuSeries;

use crate::error::{Error, Result};
use crate::text::write_atomic;
use crate::validate::{ValidationConfig, ValidationReport};

pub use gnss::{
    GNSS_HEADER, GNSS_VEL_HEADER, GnssFix, GnssStatus, GnssWriter, read_gnss, read_gnss_with, write_gnss,
};
pub use imu::{
    INCREMENT_HEADER, ImuFile, ImuKind, ImuWriter, RATE_HEADER, TEMPERATURE_COLUMN, read_imu, read_imu_full,
    read_imu_with, write_imu, write_imu_with_temperature,
};
pub use odometer::{
    ODOMETER_HEADER, OdometerEntry, OdometerSample, OdometerWriter, read_odometer, write_odometer,
};
pub use truth::{TRUTH_HEADER, TruthSample, TruthWriter, read_truth, read_truth_with, write_truth};

/// The metadata file of a sequence.
pub const META_FILE: &str = "meta.toml";

/// Who made the data: a program and its version, or `"real"` for a recording.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "GeneratorRepr", into = "GeneratorRepr")]
pub enum Generator {
    Real,
    Program { program: String, version: String },
}

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum GeneratorRepr {
    Name(String),
    Program { program: String, version: String },
}

impl TryFrom<GeneratorRepr> for Generator {
    type Error = String;
    fn try_from(r: GeneratorRepr) -> std::result::Result<Self, String> {
        match r {
            GeneratorRepr::Name(s) if s == "real" => Ok(Generator::Real),
            GeneratorRepr::Name(s) => Err(format!(
                "generator {s:?}: write \"real\" or {{ program = \"...\", version = \"...\" }}"
            )),
            GeneratorRepr::Program { program, version } => Ok(Generator::Program { program, version }),
        }
    }
}

impl From<Generator> for GeneratorRepr {
    fn from(g: Generator) -> Self {
        match g {
            Generator::Real => GeneratorRepr::Name("real".into()),
            Generator::Program { program, version } => GeneratorRepr::Program { program, version },
        }
    }
}

/// The time scale of every stamp in the sequence's files.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeScale {
    /// Seconds from an arbitrary origin (simulation start).
    #[default]
    Relative,
    /// GPS seconds since 1980-01-06 00:00:00 GPST.
    Gps,
    /// GPS seconds of week (`gps_week` in meta when known).
    GpsSow,
}

/// The part an IMU plays in a sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImuRole {
    /// The low-cost IMU: the model's input.
    Lowcost,
    /// The high-grade IMU: the model's target.
    Reference,
    /// The error-free reference IMU of a simulation (its site, axes and stamps).
    Ideal,
    /// The error-free low-cost IMU of a simulation: its site (bracket motion included), axes
    /// and true time grid, before the sensor's own bandwidth filter and errors.
    IdealLowcost,
    /// A virtual IMU written by the model (drop-in replacement for the low-cost file).
    Virtual,
}

pub(crate) fn zero3() -> [f64; 3] {
    [0.0; 3]
}

/// One IMU of a sequence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImuEntry {
    /// File name, relative to the sequence folder.
    pub file: String,
    pub role: ImuRole,
    /// Name of the sensor profile (scenarios/profiles), when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<String>,
    /// Inline noise terms, keys as in the profile format (units in the key names).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<toml::Table>,
    /// Mounting: the IMU's attitude in the vehicle body frame, roll, pitch, yaw in deg (read
    /// in any form of [`crate::mounting`], kept as the one rotation it amounts to).
    #[serde(default = "zero3", deserialize_with = "crate::mounting::rpy_deg")]
    pub mounting_rpy_deg: [f64; 3],
    /// Lever arm from the vehicle reference point to the IMU, body frame, m.
    #[serde(default = "zero3")]
    pub lever_arm_m: [f64; 3],
    /// Add to this file's stamps to get the sequence time scale, s.
    #[serde(default)]
    pub time_offset_s: f64,
}

impl ImuEntry {
    /// An entry at the vehicle reference point, aligned with the body frame.
    pub fn new(file: impl Into<String>, role: ImuRole) -> Self {
        ImuEntry {
            file: file.into(),
            role,
            profile: None,
            noise: None,
            mounting_rpy_deg: [0.0; 3],
            lever_arm_m: [0.0; 3],
            time_offset_s: 0.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GnssEntry {
    pub file: String,
    /// Lever arm from the vehicle reference point to the antenna, body frame, m.
    #[serde(default = "zero3")]
    pub antenna_lever_arm_m: [f64; 3],
}

/// Where on the vehicle the truth trajectory is: `"reference_imu"` (default), `"vehicle"`
/// (the reference point), `"antenna"`, or the file name of one of the IMU entries.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthEntry {
    pub file: String,
    #[serde(default = "default_point")]
    pub point: String,
}

fn default_point() -> String {
    "reference_imu".into()
}

/// `meta.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SequenceMeta {
    pub name: String,
    pub generator: Generator,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Nominal IMU rate, Hz.
    pub rate_hz: f64,
    #[serde(default)]
    pub time_scale: TimeScale,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gps_week: Option<u32>,
    #[serde(default)]
    pub imu: Vec<ImuEntry>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gnss: Option<GnssEntry>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<TruthEntry>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lidar: Option<crate::lidar::LidarEntry>,
    /// A wheel odometer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub odometer: Option<OdometerEntry>,
    /// Free-form table for anything else (scenario name, recording notes).
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub extra: toml::Table,
}

impl SequenceMeta {
    /// A meta with no files yet.
    pub fn new(name: impl Into<String>, generator: Generator, rate_hz: f64) -> Self {
        SequenceMeta {
            name: name.into(),
            generator,
            seed: None,
            rate_hz,
            time_scale: TimeScale::Relative,
            gps_week: None,
            imu: Vec::new(),
            gnss: None,
            truth: None,
            lidar: None,
            odometer: None,
            extra: toml::Table::new(),
        }
    }

    pub fn from_toml(text: &str) -> std::result::Result<Self, String> {
        toml::from_str(text).map_err(|e| e.to_string())
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("SequenceMeta always serializes")
    }

    /// The first IMU of a role.
    pub fn imu(&self, role: ImuRole) -> Option<&ImuEntry> {
        self.imu.iter().find(|e| e.role == role)
    }

    /// Consistency checks that need no files: every problem, one per line.
    pub fn check(&self) -> std::result::Result<(), String> {
        let mut bad = Vec::new();
        if self.name.trim().is_empty() {
            bad.push("name is empty".to_string());
        }
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            bad.push(format!("rate_hz {} is not a positive number", self.rate_hz));
        }
        let mut files = BTreeSet::new();
        for role in [
            ImuRole::Lowcost,
            ImuRole::Reference,
            ImuRole::Ideal,
            ImuRole::IdealLowcost,
        ] {
            let n = self.imu.iter().filter(|e| e.role == role).count();
            if n > 1 {
                bad.push(format!("{n} IMUs have role {role:?}; at most one may"));
            }
        }
        let mut all: Vec<(&str, &str)> = self.imu.iter().map(|e| (e.file.as_str(), "imu")).collect();
        all.extend(self.gnss.iter().map(|g| (g.file.as_str(), "gnss")));
        all.extend(self.truth.iter().map(|t| (t.file.as_str(), "truth")));
        if let Some(o) = &self.odometer {
            all.push((o.file.as_str(), "odometer"));
            if !(o.lever_arm_m.iter().all(|x| x.is_finite())
                && o.std_m_s.is_none_or(|s| s.is_finite() && s > 0.0))
            {
                bad.push("odometer lever arm must be finite and its std_m_s positive".into());
            }
        }
        if let Some(l) = &self.lidar {
            all.push((l.file.as_str(), "lidar"));
            all.extend(l.planes_file.iter().map(|f| (f.as_str(), "planes")));
            let v = l
                .lever_arm_m
                .iter()
                .chain(&l.mounting_rpy_deg)
                .chain([&l.range_noise_m]);
            if v.into_iter().any(|x| !x.is_finite()) || l.range_noise_m < 0.0 {
                bad.push("lidar lever arm, mounting and range noise must be finite (noise ≥ 0)".into());
            }
        }
        for (f, what) in &all {
            if !files.insert(*f) {
                bad.push(format!("file {f:?} is named twice"));
            }
            let p = Path::new(f);
            if f.is_empty()
                || p.is_absolute()
                || p.components()
                    .any(|c| matches!(c, std::path::Component::ParentDir))
            {
                bad.push(format!(
                    "{what} file {f:?} must be a plain path inside the sequence folder"
                ));
            }
        }
        for e in &self.imu {
            let v = e
                .mounting_rpy_deg
                .iter()
                .chain(&e.lever_arm_m)
                .chain([&e.time_offset_s]);
            if v.into_iter().any(|x| !x.is_finite()) {
                bad.push(format!(
                    "IMU {:?}: mounting, lever arm and time offset must be finite",
                    e.file
                ));
            }
        }
        if let Some(g) = &self.gnss
            && g.antenna_lever_arm_m.iter().any(|x| !x.is_finite())
        {
            bad.push("gnss antenna lever arm must be finite".into());
        }
        if let Some(t) = &self.truth {
            let ok = ["reference_imu", "vehicle", "antenna"].contains(&t.point.as_str())
                || self.imu.iter().any(|e| e.file == t.point);
            if !ok {
                bad.push(format!(
                    "truth point {:?} is none of reference_imu, vehicle, antenna or an IMU file",
                    t.point
                ));
            }
        }
        if bad.is_empty() {
            Ok(())
        } else {
            Err(bad.join("; "))
        }
    }
}

/// An opened sequence folder: its meta, checked, with every named file present.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    pub dir: PathBuf,
    pub meta: SequenceMeta,
}

impl Sequence {
    /// Reads and checks `meta.toml` and that every file it names exists.
    pub fn open(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref().to_path_buf();
        let err = |what: String| Error::Sequence {
            dir: dir.clone(),
            what,
        };
        let meta_path = dir.join(META_FILE);
        let text =
            std::fs::read_to_string(&meta_path).map_err(|e| err(format!("cannot read {META_FILE}: {e}")))?;
        let meta = SequenceMeta::from_toml(&text).map_err(|e| err(format!("{META_FILE}: {e}")))?;
        meta.check().map_err(|e| err(format!("{META_FILE}: {e}")))?;
        let mut names: Vec<&str> = meta.imu.iter().map(|e| e.file.as_str()).collect();
        names.extend(meta.gnss.iter().map(|g| g.file.as_str()));
        names.extend(meta.truth.iter().map(|t| t.file.as_str()));
        if let Some(l) = &meta.lidar {
            names.push(l.file.as_str());
            names.extend(l.planes_file.as_deref());
        }
        let missing: Vec<&str> = names.into_iter().filter(|f| !dir.join(f).is_file()).collect();
        if !missing.is_empty() {
            return Err(err(format!(
                "{META_FILE} names files that are not there: {}",
                missing.join(", ")
            )));
        }
        Ok(Sequence { dir, meta })
    }

    /// Writes `meta.toml` (atomically) into `dir`, creating the folder; the data files are
    /// written with the writers of this module. Checks the meta first.
    pub fn write_meta(dir: impl AsRef<Path>, meta: &SequenceMeta) -> Result<()> {
        let dir = dir.as_ref();
        meta.check().map_err(|what| Error::Sequence {
            dir: dir.to_path_buf(),
            what,
        })?;
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        write_atomic(&dir.join(META_FILE), meta.to_toml().as_bytes())
    }

    pub fn path_of(&self, file: &str) -> PathBuf {
        self.dir.join(file)
    }

    pub fn imu_entry(&self, role: ImuRole) -> Option<&ImuEntry> {
        self.meta.imu(role)
    }

    /// Reads the (first) IMU of a role, strictly; `None` when the sequence has none.
    pub fn read_imu(&self, role: ImuRole) -> Result<Option<ImuSeries>> {
        self.imu_entry(role)
            .map(|e| read_imu(self.path_of(&e.file)))
            .transpose()
    }

    /// Reads the IMU of an entry through the validation pass.
    pub fn read_imu_with(
        &self,
        entry: &ImuEntry,
        cfg: &ValidationConfig,
    ) -> Result<(ImuSeries, ValidationReport)> {
        read_imu_with(self.path_of(&entry.file), cfg)
    }

    /// As [`Sequence::read_imu_with`], keeping the file's temperature column.
    pub fn read_imu_full(&self, entry: &ImuEntry, cfg: &ValidationConfig) -> Result<ImuFile> {
        read_imu_full(self.path_of(&entry.file), cfg)
    }

    pub fn read_odometer(&self) -> Result<Option<Vec<OdometerSample>>> {
        self.meta
            .odometer
            .as_ref()
            .map(|o| read_odometer(self.path_of(&o.file)))
            .transpose()
    }

    pub fn read_gnss(&self) -> Result<Option<Vec<GnssFix>>> {
        self.meta
            .gnss
            .as_ref()
            .map(|g| read_gnss(self.path_of(&g.file)))
            .transpose()
    }

    /// Where the truth is on the vehicle: its lever arm from the reference point (body frame,
    /// m) and the mounting of the axes its attitude is given in (deg); `None` without truth.
    pub fn truth_point(&self) -> Option<([f64; 3], [f64; 3])> {
        let t = self.meta.truth.as_ref()?;
        let imu =
            |e: Option<&ImuEntry>| e.map_or(([0.0; 3], [0.0; 3]), |e| (e.lever_arm_m, e.mounting_rpy_deg));
        Some(match t.point.as_str() {
            "vehicle" => ([0.0; 3], [0.0; 3]),
            "antenna" => (
                self.meta
                    .gnss
                    .as_ref()
                    .map_or([0.0; 3], |g| g.antenna_lever_arm_m),
                [0.0; 3],
            ),
            "reference_imu" => imu(self.imu_entry(ImuRole::Reference)),
            file => imu(self.meta.imu.iter().find(|e| e.file == file)),
        })
    }

    pub fn read_truth(&self) -> Result<Option<Vec<TruthSample>>> {
        self.meta
            .truth
            .as_ref()
            .map(|t| read_truth(self.path_of(&t.file)))
            .transpose()
    }
}

/// The sequences of a data set: every sub-folder with a `meta.toml`, sorted by folder name.
pub fn list_sequences(dataset: impl AsRef<Path>) -> Result<Vec<PathBuf>> {
    let dataset = dataset.as_ref();
    let mut out = Vec::new();
    for e in std::fs::read_dir(dataset).map_err(|e| Error::io(dataset, e))? {
        let e = e.map_err(|e| Error::io(dataset, e))?;
        let p = e.path();
        if p.join(META_FILE).is_file() {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

/// Opens every sequence of a data set.
pub fn open_dataset(dataset: impl AsRef<Path>) -> Result<Vec<Sequence>> {
    list_sequences(dataset)?.into_iter().map(Sequence::open).collect()
}
