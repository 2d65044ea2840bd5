//! The run manifest: what was run, with which configuration, seeds and versions, at which
//! commit, and how long each stage took. It is rewritten (atomically) after every stage, so an
//! interrupted run still says how far it got.

use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use crate::PaperError;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StageRecord {
    pub name: String,
    pub seconds: f64,
    /// `done`, or `failed: <message>`.
    pub status: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Versions {
    pub vimu: String,
    pub git_commit: String,
    pub libtorch: String,
    pub mujoco: String,
    pub gtsam: String,
}

#[derive(Debug, Serialize)]
pub struct Manifest {
    pub command: String,
    pub started_utc: String,
    pub finished_utc: Option<String>,
    pub versions: Versions,
    /// Every seed the run used, by stage.
    pub seeds: toml::Table,
    /// The fully resolved configuration.
    pub config: toml::Value,
    pub stages: Vec<StageRecord>,
    #[serde(skip)]
    path: PathBuf,
}

/// `YYYY-MM-DDTHH:MM:SSZ` for a time since the Unix epoch (proleptic Gregorian, UTC).
pub fn utc_string(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil-from-days (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

impl Manifest {
    pub fn new(
        path: &Path,
        command: String,
        versions: Versions,
        config: toml::Value,
        seeds: toml::Table,
    ) -> Self {
        Manifest {
            command,
            started_utc: utc_string(SystemTime::now()),
            finished_utc: None,
            versions,
            seeds,
            config,
            stages: Vec::new(),
            path: path.to_path_buf(),
        }
    }

    /// Runs `f` as the stage `name`, records its wall time and outcome, and rewrites the file.
    pub fn stage<T, E: std::fmt::Display>(
        &mut self,
        name: &str,
        f: impl FnOnce() -> Result<T, E>,
    ) -> Result<Result<T, E>, PaperError> {
        let t0 = Instant::now();
        let r = f();
        let status = match &r {
            Ok(_) => "done".to_string(),
            Err(e) => format!("failed: {e:#}"),
        };
        self.stages.push(StageRecord {
            name: name.into(),
            seconds: t0.elapsed().as_secs_f64(),
            status,
        });
        self.write()?;
        Ok(r)
    }

    /// Records a stage that an earlier, resumed run already did.
    pub fn kept(&mut self, name: &str) -> Result<(), PaperError> {
        self.stages.push(StageRecord {
            name: name.into(),
            seconds: 0.0,
            status: "kept from an earlier run".into(),
        });
        self.write()
    }

    pub fn finish(&mut self) -> Result<(), PaperError> {
        self.finished_utc = Some(utc_string(SystemTime::now()));
        self.write()
    }

    pub fn write(&self) -> Result<(), PaperError> {
        let text = toml::to_string_pretty(self).map_err(|e| PaperError::Format(format!("manifest: {e}")))?;
        crate::write_atomic(&self.path, text.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn utc_strings_of_known_instants() {
        assert_eq!(utc_string(UNIX_EPOCH), "1970-01-01T00:00:00Z");
        // 2000-02-29 12:34:56 UTC is 951827696 s after the epoch.
        assert_eq!(
            utc_string(UNIX_EPOCH + Duration::from_secs(951_827_696)),
            "2000-02-29T12:34:56Z"
        );
        // 2026-12-13 00:00:00 UTC.
        assert_eq!(
            utc_string(UNIX_EPOCH + Duration::from_secs(1_797_120_000)),
            "2026-12-13T00:00:00Z"
        );
    }

    #[test]
    fn stages_are_recorded_even_when_they_fail() {
        let dir = std::env::temp_dir().join(format!("vimu-manifest-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("manifest.toml");
        let v = Versions {
            vimu: "0.1.0".into(),
            git_commit: "abc".into(),
            libtorch: "2.13.0".into(),
            mujoco: "3.17.0".into(),
            gtsam: "4.3.0".into(),
        };
        let mut cfg = toml::Table::new();
        cfg.insert("seed".into(), toml::Value::Integer(7));
        let mut m = Manifest::new(
            &path,
            "vimu paper".into(),
            v,
            toml::Value::Table(cfg),
            toml::Table::new(),
        );
        assert_eq!(m.stage("simulate", || Ok::<_, String>(3)).unwrap(), Ok(3));
        assert!(
            m.stage("train", || Err::<(), _>("out of data".to_string()))
                .unwrap()
                .is_err()
        );
        let back: toml::Table = std::fs::read_to_string(&path).unwrap().parse().unwrap();
        let stages = back["stages"].as_array().unwrap();
        assert_eq!(stages.len(), 2);
        assert_eq!(stages[1]["status"].as_str(), Some("failed: out of data"));
        assert_eq!(back["config"]["seed"].as_integer(), Some(7));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
