//! Where the recordings of a study come from: a folder of paired sequences (as `vimu pair`
//! writes them), a folder of pair configurations, or one of the two real data sets' own
//! layouts, recognised by their file names.

use std::path::{Path, PathBuf};

use vimu_pair::PairConfig;

use crate::error::RealError;

/// The data sets whose layout is known.
const FUSIONPORTABLE: (&str, &str) = ("_icm20948.txt.gz", "_stim300.txt.gz");
const WID: (&str, &str) = ("_dot.csv.gz", "_mru.csv.gz");

/// The pair configuration (TOML) of a recording of a known layout.
fn config_text(kind: (&str, &str), lowcost: &Path, reference: &Path, name: &str) -> String {
    let text = "format = \"text\"\n[{t}.text]\ncolumns = \"t,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\"\n\
                delimiter = \"whitespace\"\nheader = \"absent\"\n";
    let q = |p: &Path| toml::Value::String(p.display().to_string()).to_string();
    if kind == FUSIONPORTABLE {
        format!(
            "# FusionPortableV2 {name}: ICM-20948 beside STIM300, one host clock.\nname = \"{name}\"\n\
             [lowcost]\nfile = {}\n{}[reference]\nfile = {}\n{}[align]\nclock = \"shared\"\n",
            q(lowcost),
            text.replace("{t}", "lowcost"),
            q(reference),
            text.replace("{t}", "reference"),
        )
    } else {
        format!(
            "# WID car {name}: Xsens DOT beside MRU-P (with its RTK fixes), separate clocks.\n\
             name = \"{name}\"\n[lowcost]\nfile = {}\nformat = \"xsens_dot\"\n[reference]\nfile = {}\n\
             format = \"wid_mru\"\n[gnss]\nfile = {}\nformat = \"wid_mru\"\nclock = \"reference\"\n\
             [align]\nclock = \"separate\"\n",
            q(lowcost),
            q(reference),
            q(reference)
        )
    }
}

/// What a `--data` folder holds.
pub enum Source {
    /// Sequence folders, paired already.
    Sequences(Vec<PathBuf>),
    /// Pair configurations (made from a known layout, or the user's own) and where each
    /// pair goes.
    Configs(Vec<(PairConfig, PathBuf)>),
}

/// Reads `data`; configurations made from a known layout are written to `pairs/` beside the
/// pairs they make, so that a study can be rerun from them.
pub fn source(data: &Path, pairs: &Path) -> Result<Source, RealError> {
    let seqs = vimu_io::sequence::list_sequences(data).unwrap_or_default();
    if !seqs.is_empty() {
        return Ok(Source::Sequences(seqs));
    }
    let entries =
        std::fs::read_dir(data).map_err(|e| RealError::Input(format!("{}: {e}", data.display())))?;
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .collect();
    names.sort();
    let mut configs = Vec::new();
    for kind in [FUSIONPORTABLE, WID] {
        for n in &names {
            let Some(stem) = n.strip_suffix(kind.0) else {
                continue;
            };
            let other = format!("{stem}{}", kind.1);
            if !names.contains(&other) {
                continue;
            }
            std::fs::create_dir_all(pairs)
                .map_err(|e| RealError::Input(format!("{}: {e}", pairs.display())))?;
            let cfg_path = pairs.join(format!("{stem}.toml"));
            let abs = |f: &str| std::path::absolute(data.join(f)).unwrap_or_else(|_| data.join(f));
            let text = config_text(kind, &abs(n), &abs(&other), stem);
            vimu_io::text::write_atomic(&cfg_path, text.as_bytes())?;
            configs.push((PairConfig::load(&cfg_path)?, pairs.join(stem)));
        }
    }
    if configs.is_empty() {
        for n in names.iter().filter(|n| n.ends_with(".toml")) {
            let p = data.join(n);
            let stem = n.trim_end_matches(".toml");
            configs.push((PairConfig::load(&p)?, pairs.join(stem)));
        }
    }
    if configs.is_empty() {
        return Err(RealError::Input(format!(
            "{}: neither sequence folders (meta.toml), nor vimu pair configurations (*.toml), nor \
             recordings of a known layout (NAME{} with NAME{}, or NAME{} with NAME{})",
            data.display(),
            FUSIONPORTABLE.0,
            FUSIONPORTABLE.1,
            WID.0,
            WID.1
        )));
    }
    Ok(Source::Configs(configs))
}
