pub mod convert;
pub mod demo;
pub mod eval;
pub mod experiment;
pub mod pair;
pub mod paper;
pub mod simulate;
pub mod survey;

use std::path::{Path, PathBuf};

/// The checkout this program was built from; its `scenarios/` holds the built-in suites,
/// vehicles and profiles.
const CHECKOUT: &str = env!("CARGO_MANIFEST_DIR");

/// A relative path under `scenarios/` (a built-in default or a user's) that does not exist
/// from the working directory is taken from the checkout this program was built from, so
/// that the defaults work from any folder. Anything else is returned as it is.
pub(crate) fn builtin(path: &Path) -> PathBuf {
    if path.is_relative() && path.starts_with("scenarios") && !path.exists() {
        let there = Path::new(CHECKOUT).join(path);
        if there.exists() {
            return there;
        }
    }
    path.to_path_buf()
}

/// The folder of the named sensor profiles (`lowcost`, `hguide-i300`, ...): `scenarios/profiles`
/// from the working directory, else the checkout's. The one place that decides it; the
/// libraries are given it.
pub(crate) fn profiles_dir() -> PathBuf {
    builtin(Path::new("scenarios/profiles"))
}
