//! A sequence's LiDAR returns georeferenced with one or more navigation solutions (or the
//! truth), the point-cloud thickness on the scene's known planes, the clouds as PLY, and the
//! figures: what `vimu survey` and the airborne experiment write.

use std::path::Path;

use vimu_io::Sequence;
use vimu_report::Table;

use crate::{Pose, PoseTrack, StreamResult, SurveyData, SurveyError, evaluate, figures};

fn solution_track(seq: &Sequence, path: &Path) -> Result<PoseTrack, SurveyError> {
    let sol = vimu_nav::read_solution(path)?;
    let poses = sol
        .iter()
        .map(|s| Pose {
            t: s.t,
            pos: s.pos,
            att: s.att,
        })
        .collect();
    PoseTrack::from_solution(seq, poses)
        .map_err(|e| SurveyError::Input(format!("solution {}: {e}", path.display())))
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
) -> Result<Vec<StreamResult>, SurveyError> {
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
    let write = |name: &str, text: String| {
        let p = out.join(name);
        std::fs::write(&p, text).map_err(|e| SurveyError::io(&p, e))
    };
    write("thickness.md", table.to_markdown())?;
    write("thickness.csv", table.to_csv())?;
    let reports: Vec<_> = results.iter().map(|r| r.report(&data)).collect();
    let json = serde_json::to_string_pretty(&reports).map_err(|e| SurveyError::Input(e.to_string()))?;
    write("thickness.json", json + "\n")?;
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
