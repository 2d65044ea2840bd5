//! The study's tables, figure and `report.md`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};
use vimu_model::data::PairedSequence;
use vimu_report::{Figure, Panel, Series, Table};

use crate::error::RealError;
use crate::metrics::{WindowError, median_p95};
use crate::options::StudyOptions;

/// One method on one held-out recording.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FoldResult {
    pub test: String,
    pub method: String,
    pub family: String,
    pub samples: usize,
    /// Per channel: sum of squared errors against the target.
    pub sum_sq: [f64; 6],
    pub rmse: [f64; 6],
    pub windows: Vec<WindowError>,
    /// What else there is to know (no stationary stretch; the FIR length chosen; the
    /// validation loss).
    pub note: String,
}

/// Pooled over the folds: RMSE per channel, and the window errors per length.
#[derive(Clone, Debug, Serialize)]
pub struct Pooled {
    pub method: String,
    pub rmse: [f64; 6],
    /// Per window length: (length, attitude median, p95, velocity median, p95, position
    /// median, p95).
    pub windows: Vec<[f64; 7]>,
}

/// Pools the folds of each method (name with seed).
pub fn pool(results: &[FoldResult], lengths: &[f64]) -> Vec<Pooled> {
    let mut by: BTreeMap<&str, Vec<&FoldResult>> = BTreeMap::new();
    let mut order: Vec<&str> = Vec::new();
    for r in results {
        if !by.contains_key(r.method.as_str()) {
            order.push(&r.method);
        }
        by.entry(&r.method).or_default().push(r);
    }
    order
        .iter()
        .map(|m| {
            let rs = &by[m];
            let n: usize = rs.iter().map(|r| r.samples).sum();
            let rmse = std::array::from_fn(|c| {
                (rs.iter().map(|r| r.sum_sq[c]).sum::<f64>() / n.max(1) as f64).sqrt()
            });
            let windows = lengths
                .iter()
                .map(|&l| {
                    let ws: Vec<&WindowError> = rs
                        .iter()
                        .flat_map(|r| &r.windows)
                        .filter(|w| w.length_s == l)
                        .collect();
                    let (a, a95) = median_p95(&ws.iter().map(|w| w.attitude_deg).collect::<Vec<_>>());
                    let (v, v95) = median_p95(&ws.iter().map(|w| w.velocity_m_s).collect::<Vec<_>>());
                    let (p, p95) = median_p95(&ws.iter().map(|w| w.position_m).collect::<Vec<_>>());
                    [l, a, a95, v, v95, p, p95]
                })
                .collect();
            Pooled {
                method: m.to_string(),
                rmse,
                windows,
            }
        })
        .collect()
}

const AXES: [&str; 6] = ["gyro x", "gyro y", "gyro z", "acc x", "acc y", "acc z"];

/// The seeds of a learned family pooled each, then their mean and spread; a classical method
/// as it is.
struct Family {
    name: String,
    /// Mean over the seeds.
    mean: Pooled,
    /// Min and max over the seeds (equal to the mean for one seed).
    lo: Pooled,
    hi: Pooled,
    seeds: usize,
}

fn families(results: &[FoldResult], lengths: &[f64]) -> Vec<Family> {
    let pooled = pool(results, lengths);
    let family_of: BTreeMap<&str, &str> = results
        .iter()
        .map(|r| (r.method.as_str(), r.family.as_str()))
        .collect();
    let mut order: Vec<String> = Vec::new();
    let mut by: BTreeMap<String, Vec<&Pooled>> = BTreeMap::new();
    for p in &pooled {
        let f = family_of[p.method.as_str()].to_string();
        if !by.contains_key(&f) {
            order.push(f.clone());
        }
        by.entry(f).or_default().push(p);
    }
    order
        .into_iter()
        .map(|f| {
            let ps = &by[&f];
            let comb = |op: &dyn Fn(&[f64]) -> f64| Pooled {
                method: f.clone(),
                rmse: std::array::from_fn(|c| op(&ps.iter().map(|p| p.rmse[c]).collect::<Vec<_>>())),
                windows: (0..ps[0].windows.len())
                    .map(|w| {
                        std::array::from_fn(|j| op(&ps.iter().map(|p| p.windows[w][j]).collect::<Vec<_>>()))
                    })
                    .collect(),
            };
            Family {
                name: f.clone(),
                mean: comb(&|v| v.iter().sum::<f64>() / v.len() as f64),
                lo: comb(&|v| v.iter().copied().fold(f64::INFINITY, f64::min)),
                hi: comb(&|v| v.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
                seeds: ps.len(),
            }
        })
        .collect()
}

fn cell(f: &Family, get: impl Fn(&Pooled) -> f64, digits: usize) -> String {
    let m = get(&f.mean);
    if f.seeds > 1 {
        format!("{m:.digits$} ({:.digits$}–{:.digits$})", get(&f.lo), get(&f.hi))
    } else {
        format!("{m:.digits$}")
    }
}

const CLASSICAL_BASELINES: [&str; 6] = ["raw", "offset", "static", "affine", "fir_causal", "fir_centred"];
const LEARNED: [&str; 4] = [
    "deterministic",
    "diffusion",
    "deterministic_pretrained",
    "diffusion_pretrained",
];

/// Writes `table3.md`, `windows.md`, `folds.md`, `pooled.json`, `figures/` and `report.md`.
pub fn write(
    out: &Path,
    results: &[FoldResult],
    seqs: &[PairedSequence],
    opt: &StudyOptions,
) -> Result<(), RealError> {
    let fams = families(results, &opt.lengths_s);
    let mut t3 = Table::new(["method"].into_iter().chain(AXES).map(String::from));
    for f in &fams {
        let mut row = vec![f.name.clone()];
        for c in 0..6 {
            let scale = if c < 3 { 180.0 / std::f64::consts::PI } else { 1.0 };
            row.push(cell(f, |p| p.rmse[c] * scale, 4));
        }
        t3.push(row);
    }
    let mut win = Table::new(
        [
            "method",
            "window (s)",
            "attitude median (deg)",
            "attitude p95",
            "velocity median (m/s)",
            "velocity p95",
            "position median (m)",
            "position p95",
        ]
        .map(String::from),
    );
    for (wi, l) in opt.lengths_s.iter().enumerate() {
        for f in &fams {
            let mut row = vec![f.name.clone(), format!("{l}")];
            for j in 1..7 {
                row.push(cell(f, |p| p.windows[wi][j], 3));
            }
            win.push(row);
        }
    }
    let mut folds = Table::new(
        [
            "test recording",
            "method",
            "gyro RMSE x, y, z (deg/s)",
            "10 s attitude median (deg)",
            "note",
        ]
        .map(String::from),
    );
    for r in results {
        let ten: Vec<f64> = r
            .windows
            .iter()
            .filter(|w| w.length_s == 10.0)
            .map(|w| w.attitude_deg)
            .collect();
        folds.push([
            r.test.clone(),
            r.method.clone(),
            format!(
                "{:.4}, {:.4}, {:.4}",
                r.rmse[0].to_degrees(),
                r.rmse[1].to_degrees(),
                r.rmse[2].to_degrees()
            ),
            format!("{:.3}", median_p95(&ten).0),
            r.note.clone(),
        ]);
    }
    let goal = goal(&fams, &opt.lengths_s);
    vimu_io::text::write_atomic(&out.join("table3.md"), t3.to_markdown().as_bytes())?;
    vimu_io::text::write_atomic(&out.join("windows.md"), win.to_markdown().as_bytes())?;
    vimu_io::text::write_atomic(&out.join("folds.md"), folds.to_markdown().as_bytes())?;
    let json = serde_json::to_string_pretty(&pool(results, &opt.lengths_s))
        .map_err(|e| RealError::Input(e.to_string()))?;
    vimu_io::text::write_atomic(&out.join("pooled.json"), json.as_bytes())?;
    figure(out, results, &opt.lengths_s)?;

    let mut r = String::new();
    let names: Vec<&str> = seqs.iter().map(|s| s.name.as_str()).collect();
    let secs: f64 = seqs
        .iter()
        .map(|s| s.times.last().unwrap_or(&0.0) - s.times.first().unwrap_or(&0.0))
        .sum();
    let _ = writeln!(
        r,
        "# Real pairs: leave-one-recording-out study\n\n{} recordings ({}), {secs:.0} s in all; each is the \
         test of one fold, the next one that fold's validation recording. Errors are against the \
         reference moved into the low-cost IMU's axes and site. Learned models: {} seed(s), {} epochs, \
         C = {}, trained on the training recordings less the validation one{}.\n",
        seqs.len(),
        names.join(", "),
        opt.seeds.len(),
        opt.epochs,
        opt.channels,
        opt.pretrained.as_ref().map_or(String::new(), |p| format!(
            "; `_pretrained`: fine-tuned from `{}` with its network and window, statistics refitted",
            p.display()
        ))
    );
    let _ = writeln!(
        r,
        "## Table III, pooled over the folds (RMSE; gyro deg/s, accelerometer m/s²)\n\n{}",
        t3.to_markdown()
    );
    let _ = writeln!(
        r,
        "## Open-loop strapdown from one state, error at the window's end, pooled\n\nA window starts every {} s. \
         With several seeds: the mean over seeds, (min–max) over seeds.\n\n{}",
        opt.every_s,
        win.to_markdown()
    );
    let _ = writeln!(r, "## Against the goal\n\n{goal}");
    let _ = writeln!(
        r,
        "## Per fold\n\n{}\n![windows](figures/attitude_10s_cdf.png)",
        folds.to_markdown()
    );
    vimu_io::text::write_atomic(&out.join("report.md"), r.as_bytes())?;
    Ok(())
}

/// The goal, stated against the best classical baseline and the oracle.
fn goal(fams: &[Family], lengths: &[f64]) -> String {
    let get = |n: &str| fams.iter().find(|f| f.name == n);
    let mut s = String::new();
    let Some(oracle) = get("oracle") else { return s };
    let classical: Vec<&Family> = CLASSICAL_BASELINES.iter().filter_map(|n| get(n)).collect();
    let learned: Vec<&Family> = LEARNED.iter().filter_map(|n| get(n)).collect();
    if learned.is_empty() {
        let _ = writeln!(s, "No learned model was run (`--no-learned`).");
    }
    for (c, axis) in AXES.iter().enumerate().take(3) {
        let best = classical
            .iter()
            .min_by(|a, b| a.mean.rmse[c].total_cmp(&b.mean.rmse[c]));
        let bestl = learned
            .iter()
            .min_by(|a, b| a.mean.rmse[c].total_cmp(&b.mean.rmse[c]));
        if let (Some(b), Some(l)) = (best, bestl) {
            let _ = writeln!(
                s,
                "- Table III {axis}: best classical {} {:.4} deg/s, best learned {} {:.4} deg/s: {}.",
                b.name,
                b.mean.rmse[c].to_degrees(),
                l.name,
                l.mean.rmse[c].to_degrees(),
                if l.mean.rmse[c] <= b.mean.rmse[c] {
                    "met"
                } else {
                    "not met"
                }
            );
        }
    }
    for (wi, &len) in lengths.iter().enumerate() {
        if len != 10.0 && len != 30.0 {
            continue;
        }
        for (j, what) in [(1, "attitude"), (3, "velocity")] {
            let best = classical
                .iter()
                .min_by(|a, b| a.mean.windows[wi][j].total_cmp(&b.mean.windows[wi][j]));
            let bestl = learned
                .iter()
                .min_by(|a, b| a.mean.windows[wi][j].total_cmp(&b.mean.windows[wi][j]));
            let (Some(b), o) = (best, oracle.mean.windows[wi][j]) else {
                continue;
            };
            let bv = b.mean.windows[wi][j];
            let _ = write!(
                s,
                "- {len} s {what} median: best classical {} {bv:.3}, oracle {o:.3}",
                b.name
            );
            if let Some(l) = bestl {
                let lv = l.mean.windows[wi][j];
                let closed = (bv - lv) / (bv - o);
                let _ = write!(
                    s,
                    ", best learned {} {lv:.3}: {:.0} % of the gap to the oracle closed ({}).",
                    l.name,
                    100.0 * closed,
                    if closed >= 0.5 { "met" } else { "not met" }
                );
            }
            let _ = writeln!(s);
        }
    }
    s
}

/// The distribution of the 10 s attitude error per method (the first seed of a learned one).
fn figure(out: &Path, results: &[FoldResult], lengths: &[f64]) -> Result<(), RealError> {
    let Some(&len) = lengths.iter().find(|&&l| l == 10.0).or(lengths.first()) else {
        return Ok(());
    };
    let mut seen = std::collections::BTreeSet::new();
    let mut panel = Panel::new(
        format!("{len} s open-loop attitude error, all folds"),
        "deg",
        "share of windows",
    );
    let mut colour = 0;
    let mut order: Vec<&str> = Vec::new();
    for r in results {
        if !order.contains(&r.method.as_str()) {
            order.push(&r.method);
        }
    }
    for m in order {
        let fam = results
            .iter()
            .find(|r| r.method == m)
            .map(|r| r.family.clone())
            .unwrap_or_default();
        if !seen.insert(fam.clone()) {
            continue;
        }
        let v: Vec<f64> = results
            .iter()
            .filter(|r| r.method == m)
            .flat_map(|r| {
                r.windows
                    .iter()
                    .filter(|w| w.length_s == len)
                    .map(|w| w.attitude_deg)
            })
            .collect();
        panel = panel.with(Series::line(fam, vimu_report::cdf(&v)).with_colour(colour));
        colour += 1;
    }
    let dir = out.join("figures");
    std::fs::create_dir_all(&dir).map_err(|e| RealError::Input(format!("{}: {e}", dir.display())))?;
    Figure::single(panel).save(&dir.join("attitude_10s_cdf"))?;
    Ok(())
}
