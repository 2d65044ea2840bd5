//! The stages of a run folder: each runs unless a resumed run finds its marker
//! (`.stages/<name>`), and the manifest records its time and outcome.

use std::path::Path;

use crate::manifest::{Manifest, Versions};
use crate::{PaperError, write_atomic};

/// What a run needs from the program that starts it.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOptions {
    /// The run folder.
    pub out: std::path::PathBuf,
    /// Keep the stages an earlier run in `out` finished.
    pub resume: bool,
    /// The scenarios folder (suites, vehicles, profiles).
    pub scenarios: std::path::PathBuf,
    /// The command line, as the manifest and each navigation run record it.
    pub command: String,
}

impl RunOptions {
    /// The folder of the named sensor profiles.
    pub fn profiles(&self) -> std::path::PathBuf {
        self.scenarios.join("profiles")
    }
}

pub struct Stages<'a> {
    pub manifest: Manifest,
    pub run: &'a Path,
    pub resume: bool,
}

impl Stages<'_> {
    /// Runs one stage unless `resume` finds it done; marks it done on success.
    pub fn stage(
        &mut self,
        name: &str,
        f: impl FnOnce() -> Result<(), PaperError>,
    ) -> Result<(), PaperError> {
        let marker = self.run.join(".stages").join(name);
        if self.resume && marker.exists() {
            eprintln!("== {name}: done in an earlier run, kept");
            return self.manifest.kept(name);
        }
        eprintln!("== {name}");
        self.manifest.stage(name, f)?.map_err(|e| PaperError::Stage {
            name: name.into(),
            source: Box::new(e),
        })?;
        write_atomic(&marker, b"done\n")
    }
}

/// The versions a run manifest records.
pub fn versions() -> Versions {
    Versions {
        vimu: env!("CARGO_PKG_VERSION").into(),
        git_commit: git_commit(),
        libtorch: native_version("TORCH").into(),
        mujoco: native_version("MUJOCO").into(),
        gtsam: native_version("GTSAM").into(),
    }
}

/// A version from `native-versions.env`, the file `scripts/setup.sh` installs from, as it was
/// when this program was built.
fn native_version(key: &str) -> &'static str {
    include_str!("../../../native-versions.env")
        .lines()
        .filter_map(|l| l.split_once('='))
        .find(|(k, _)| k.trim() == key)
        .map_or("unknown", |(_, v)| v.trim())
}

fn git_commit() -> String {
    let head = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output();
    let dirty = std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output();
    match (head, dirty) {
        (Ok(h), Ok(d)) if h.status.success() => {
            let c = String::from_utf8_lossy(&h.stdout).trim().to_string();
            if d.stdout.is_empty() {
                c
            } else {
                format!("{c}+uncommitted")
            }
        }
        _ => "unknown (not run from a git checkout)".into(),
    }
}
