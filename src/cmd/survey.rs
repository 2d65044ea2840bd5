//! `vimu survey`: a sequence's LiDAR returns georeferenced with one or more navigation
//! solutions (or the truth), the point-cloud thickness on the scene's known planes, the clouds
//! as PLY, and the figures.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use vimu_io::Sequence;
use vimu_report::Table;
use vimu_survey::{Pose, PoseTrack, StreamResult, SurveyData, evaluate, figures};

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

fn solution_track(seq: &Sequence, path: &Path) -> Result<PoseTrack> {
    let sol = vimu_nav::read_solution(path)?;
    let poses = sol
        .iter()
        .map(|s| Pose {
            t: s.t,
            pos: s.pos,
            att: s.att,
        })
        .collect();
    PoseTrack::from_solution(seq, poses).with_context(|| format!("solution {}", path.display()))
}

fn cm(x: f64) -> String {
    format!("{:.2}", 100.0 * x)
}

/// The thickness table: per plane group and per plane, RMS / P95 (cm) of each stream.
pub fn thickness_table(results: &[&StreamResult]) -> Table {
    let mut head = vec!["plane".to_string(), "points".to_string()];
    for r in results {
        head.push(format!("{} RMS (cm)", r.name));
        head.push(format!("{} P95 (cm)", r.name));
    }
    let mut t = Table::new(head);
    let first = results[0];
    for g in &first.groups {
        let mut row = vec![
            format!(
                "**{}** ({} plane{})",
                g.group,
                g.planes,
                if g.planes == 1 { "" } else { "s" }
            ),
            g.points.to_string(),
        ];
        for r in results {
            match r.group(&g.group) {
                Some(x) => row.extend([cm(x.rms_m), cm(x.mean_p95_m)]),
                None => row.extend(["-".into(), "-".into()]),
            }
        }
        t.push(row);
    }
    for p in &first.planes {
        let mut row = vec![format!("{} ({})", p.name, p.kind.name()), p.points.to_string()];
        for r in results {
            match r.planes.iter().find(|q| q.id == p.id) {
                Some(x) => row.extend([cm(x.rms_m), cm(x.p95_m)]),
                None => row.extend(["-".into(), "-".into()]),
            }
        }
        t.push(row);
    }
    t
}

/// Georeferences, measures and writes every stream; returns the results in order.
pub fn survey(
    seq_dir: &Path,
    streams: &[(String, String)],
    out: &Path,
    section: Option<&str>,
) -> Result<Vec<StreamResult>> {
    let seq = Sequence::open(seq_dir)?;
    let data = SurveyData::open(&seq)?;
    eprintln!(
        "{}: {} LiDAR returns, {} known planes",
        seq_dir.display(),
        data.returns.len(),
        data.planes.len()
    );
    let mut results = Vec::new();
    for (name, src) in streams {
        let track = if src == "truth" {
            PoseTrack::from_sequence_truth(&seq)?
        } else {
            solution_track(&seq, Path::new(src))?
        };
        let r = evaluate(&data, name, &track)?;
        r.write(&data, &out.join(name))?;
        let all = r.group("buildings").map_or(f64::NAN, |g| g.rms_m);
        eprintln!(
            "  {name}: {} points ({} outside the solution), building planes RMS {:.2} cm",
            r.cloud.len(),
            r.outside,
            100.0 * all
        );
        results.push(r);
    }
    let refs: Vec<&StreamResult> = results.iter().collect();
    let table = thickness_table(&refs);
    std::fs::write(out.join("thickness.md"), table.to_markdown())?;
    std::fs::write(out.join("thickness.csv"), table.to_csv())?;
    let reports: Vec<_> = results.iter().map(|r| r.report(&data)).collect();
    std::fs::write(
        out.join("thickness.json"),
        serde_json::to_string_pretty(&reports)? + "\n",
    )?;
    let section = match section {
        Some(s) => Some(s.to_string()),
        None => data
            .planes
            .iter()
            .filter(|p| p.name.contains("/roof_"))
            .find_map(|p| p.name.split('/').next().map(str::to_string)),
    };
    if let Some(s) = section {
        figures::cross_section(&refs, &data.planes, &s, 0.5, &out.join("cross_section"))?;
    }
    figures::clouds(&refs, &out.join("clouds"))?;
    Ok(results)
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
    survey(&a.sequence, &streams, &a.out, a.section.as_deref())?;
    println!("{}", std::fs::read_to_string(a.out.join("thickness.md"))?);
    Ok(())
}
