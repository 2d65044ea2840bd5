//! `vimu survey`: a sequence's LiDAR returns georeferenced with one or more navigation
//! solutions (or the truth), the point-cloud thickness on the scene's known planes, the clouds
//! as PLY, and the figures.

use anyhow::{Context, Result, bail};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Sequence folder with a LiDAR (lidar.csv, planes.csv, [lidar] in meta.toml).
    #[arg(long)]
    sequence: PathBuf,
    /// NAME=SOLUTION: a `vimu nav` solution.csv of the sequence (positions at its truth point,
    /// body attitude), or NAME=truth for the sequence's truth. Repeat for several streams.
    #[arg(long = "stream", required = true)]
    streams: Vec<String>,
    /// Output folder: one folder per stream (cloud.ply, thickness.json), the thickness table,
    /// the figures.
    #[arg(long)]
    out: PathBuf,
    /// Structure of the cross-section figure (default: the first with two roof planes).
    #[arg(long)]
    section: Option<String>,
}

pub fn run(a: Args) -> Result<()> {
    let mut streams = Vec::new();
    for s in &a.streams {
        let Some((name, src)) = s.split_once('=') else {
            bail!("--stream {s:?}: write NAME=SOLUTION.csv or NAME=truth");
        };
        if name.is_empty() || name.contains(['/', '\\']) || streams.iter().any(|(n, _)| n == name) {
            bail!("--stream {s:?}: the name must be non-empty, unique and without slashes");
        }
        streams.push((name.to_string(), src.to_string()));
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    vimu_survey::streams::survey(&a.sequence, &streams, &a.out, a.section.as_deref())?;
    println!("{}", std::fs::read_to_string(a.out.join("thickness.md"))?);
    Ok(())
}
