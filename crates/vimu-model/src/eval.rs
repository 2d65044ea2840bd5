//! `vimu eval imu`: per-axis RMSE of raw and virtual IMU data against the reference and the
//! improvement (paper Table III), a short-window plot (Fig. 3) and Allan deviation curves of
//! raw, virtual and reference (overlapping estimator of vimu-allan), as SVG.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use vimu_allan::{AllanOptions, allan_deviation};

use crate::config::Geometry;
use crate::data::{self, AXES, PairedSequence};
use crate::error::{ModelError, Result};

/// One row of the table (rad/s or m/s²).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisRmse {
    pub raw: f64,
    #[serde(rename = "virtual")]
    pub virt: f64,
    pub improvement_pct: f64,
    /// RMS of the error's means over consecutive 1 s blocks: the part of the error a
    /// navigation filter integrates (white noise averages out of it).
    pub raw_1s: f64,
    pub virtual_1s: f64,
    /// Raw against the reference moved into the low-cost IMU's axes and site: the sensor's
    /// own error (vimu's default comparison).
    #[serde(default)]
    pub raw_sensor_only: f64,
    /// Raw against the reference as recorded, in its own axes and at its own site: the
    /// sensor error plus the fixed rotation and lever-arm terms between the two IMUs (how the
    /// paper's Table III compares).
    #[serde(default)]
    pub raw_as_recorded: f64,
}

/// RMSE of `x` against `reference`, per axis.
pub fn rmse(x: &[[f64; 6]], reference: &[[f64; 6]]) -> [f64; 6] {
    let n = x.len().min(reference.len()).max(1) as f64;
    std::array::from_fn(|c| {
        (x.iter()
            .zip(reference)
            .map(|(a, b)| (a[c] - b[c]).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    })
}

/// RMS over consecutive blocks of `block` samples of the mean error of `x` (whole blocks).
pub fn block_mean_rmse(x: &[[f64; 6]], reference: &[[f64; 6]], block: usize) -> [f64; 6] {
    let n = x.len().min(reference.len());
    let block = block.max(1);
    let means: Vec<[f64; 6]> = (0..n / block)
        .map(|b| {
            let k = b * block;
            std::array::from_fn(|c| {
                (k..k + block).map(|j| x[j][c] - reference[j][c]).sum::<f64>() / block as f64
            })
        })
        .collect();
    let m = means.len().max(1) as f64;
    std::array::from_fn(|c| (means.iter().map(|v| v[c] * v[c]).sum::<f64>() / m).sqrt())
}

/// Table III rows; `block` is the number of samples in 1 s (for the block-mean columns). The
/// two geometry columns are left NaN for [`eval_imu`] to fill.
pub fn table(
    raw: &[[f64; 6]],
    virt: &[[f64; 6]],
    reference: &[[f64; 6]],
    block: usize,
) -> BTreeMap<String, AxisRmse> {
    let r = rmse(raw, reference);
    let v = rmse(virt, reference);
    let (r1, v1) = (
        block_mean_rmse(raw, reference, block),
        block_mean_rmse(virt, reference, block),
    );
    AXES.iter()
        .enumerate()
        .map(|(c, name)| {
            (
                name.to_string(),
                AxisRmse {
                    raw: r[c],
                    virt: v[c],
                    improvement_pct: if r[c] > 0.0 {
                        100.0 * (1.0 - v[c] / r[c])
                    } else {
                        0.0
                    },
                    raw_1s: r1[c],
                    virtual_1s: v1[c],
                    raw_sensor_only: f64::NAN,
                    raw_as_recorded: f64::NAN,
                },
            )
        })
        .collect()
}

/// Markdown table in the paper's layout.
pub fn markdown(t: &BTreeMap<String, AxisRmse>) -> String {
    let mut s = String::from(
        "| Item | Raw | Virtual | Improvement | Raw, 1 s means | Virtual, 1 s means | Raw, sensor only | Raw, as recorded |\n|---|---|---|---|---|---|---|---|\n",
    );
    for name in AXES {
        if let Some(r) = t.get(name) {
            let unit = if name.starts_with("gyro") {
                "rad/s"
            } else {
                "m/s²"
            };
            let _ = writeln!(
                s,
                "| {name} ({unit}) | {:.6} | {:.6} | {:.1}% | {:.2e} | {:.2e} | {:.6} | {:.6} |",
                r.raw,
                r.virt,
                r.improvement_pct,
                r.raw_1s,
                r.virtual_1s,
                r.raw_sensor_only,
                r.raw_as_recorded
            );
        }
    }
    s
}

/// One line of a panel.
pub struct Line<'a> {
    pub name: &'a str,
    pub color: &'a str,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

pub struct Panel<'a> {
    pub title: String,
    pub lines: Vec<Line<'a>>,
    pub log: bool,
}

/// A grid of line panels (3 columns) as a standalone SVG.
pub fn svg_panels(title: &str, panels: &[Panel], xlabel: &str) -> String {
    let (pw, ph, m) = (360.0, 220.0, 48.0);
    let cols = 3usize;
    let rows = panels.len().div_ceil(cols);
    let (w, h) = (cols as f64 * pw, rows as f64 * ph + 40.0);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"{}\" y=\"20\" text-anchor=\"middle\" font-size=\"14\">{title}</text>\n",
        w / 2.0
    );
    for (i, p) in panels.iter().enumerate() {
        let (ox, oy) = ((i % cols) as f64 * pw, 40.0 + (i / cols) as f64 * ph);
        let tf = |v: f64| if p.log { v.max(1e-300).log10() } else { v };
        let pts: Vec<(f64, f64)> = p
            .lines
            .iter()
            .flat_map(|l| l.x.iter().zip(&l.y).map(|(&a, &b)| (tf(a), tf(b))))
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .collect();
        if pts.is_empty() {
            continue;
        }
        let (x0, x1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.0), a.1.max(p.0))
        });
        let (y0, y1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.1), a.1.max(p.1))
        });
        let (x1, y1) = (
            if x1 > x0 { x1 } else { x0 + 1.0 },
            if y1 > y0 { y1 } else { y0 + 1.0 },
        );
        let sx = |v: f64| ox + m + (v - x0) / (x1 - x0) * (pw - 1.5 * m);
        let sy = |v: f64| oy + ph - m + (y0 - v) / (y1 - y0) * (ph - 1.7 * m);
        let _ = writeln!(
            s,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#888\"/>",
            sx(x0),
            sy(y1),
            sx(x1) - sx(x0),
            sy(y0) - sy(y1)
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
            ox + pw / 2.0,
            oy + 14.0,
            p.title
        );
        let lab = |v: f64| {
            if p.log {
                format!("1e{v:.1}")
            } else {
                format!("{v:.3e}")
            }
        };
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" font-size=\"9\">{}</text>",
            ox + 2.0,
            sy(y1) + 4.0,
            lab(y1)
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" font-size=\"9\">{}</text>",
            ox + 2.0,
            sy(y0),
            lab(y0)
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" font-size=\"9\">{}</text>",
            sx(x0),
            sy(y0) + 14.0,
            lab(x0)
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" font-size=\"9\" text-anchor=\"end\">{} {xlabel}</text>",
            sx(x1),
            sy(y0) + 14.0,
            lab(x1)
        );
        for (j, l) in p.lines.iter().enumerate() {
            let mut d = String::new();
            for (a, b) in l.x.iter().zip(&l.y) {
                let (a, b) = (tf(*a), tf(*b));
                if a.is_finite() && b.is_finite() {
                    let _ = write!(
                        d,
                        "{}{:.1},{:.1} ",
                        if d.is_empty() { "M" } else { "L" },
                        sx(a),
                        sy(b)
                    );
                }
            }
            let _ = writeln!(
                s,
                "<path d=\"{d}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.2\"/>",
                l.color
            );
            let _ = writeln!(
                s,
                "<text x=\"{}\" y=\"{}\" fill=\"{}\" font-size=\"9\">{}</text>",
                sx(x0) + 4.0 + 60.0 * j as f64,
                sy(y1) + 11.0,
                l.color,
                l.name
            );
        }
    }
    s.push_str("</svg>\n");
    s
}

/// What [`eval_imu`] wrote.
#[derive(Clone, Debug)]
pub struct EvalReport {
    pub table: BTreeMap<String, AxisRmse>,
    pub samples: usize,
    pub files: Vec<PathBuf>,
}

/// Compares the virtual IMU file with the sequence's low-cost and reference IMUs at the
/// low-cost stamps, the reference seen from `geometry` (the one the model was trained with);
/// writes `imu_rmse.json`, `imu_rmse.md`, `window.svg`, `allan.svg` to `out`. The raw data are
/// also compared with the reference in both geometries (`raw_sensor_only`, `raw_as_recorded`).
/// The plotted window starts `window_start` s after the first stamp (default: the middle)
/// and lasts `window_length` s.
pub fn eval_imu(
    sequence: &Path,
    virtual_file: &Path,
    out: &Path,
    geometry: Geometry,
    window_start: Option<f64>,
    window_length: f64,
) -> Result<EvalReport> {
    let pair = PairedSequence::load_as(sequence, geometry)?;
    let other = PairedSequence::load_as(
        sequence,
        match geometry {
            Geometry::Lowcost => Geometry::AsRecorded,
            Geometry::AsRecorded => Geometry::Lowcost,
        },
    )?;
    let v = vimu_io::read_imu(virtual_file)?.to_rates();
    let vt: Vec<f64> = v.iter().map(|s| s.t).collect();
    let vr: Vec<[f64; 6]> = v.iter().map(data::row).collect();
    let (idx, virt) = data::interpolate(&vt, &vr, &pair.times);
    if idx.len() < 2 {
        return Err(ModelError::file(
            virtual_file,
            "shares no time span with the sequence",
        ));
    }
    let raw: Vec<[f64; 6]> = idx.iter().map(|&k| pair.cond[k]).collect();
    let reference: Vec<[f64; 6]> = idx.iter().map(|&k| pair.target[k]).collect();
    let times: Vec<f64> = idx.iter().map(|&k| pair.times[k]).collect();
    let per_second = (1.0 / data::median_dt(&times)).round().max(1.0) as usize;
    let mut t = table(&raw, &virt, &reference, per_second);
    let other_ref: Vec<[f64; 6]> = idx.iter().map(|&k| other.target[k]).collect();
    let r_other = rmse(&raw, &other_ref);
    for (c, name) in AXES.iter().enumerate() {
        if let Some(row) = t.get_mut(*name) {
            let (sensor, recorded) = match geometry {
                Geometry::Lowcost => (row.raw, r_other[c]),
                Geometry::AsRecorded => (r_other[c], row.raw),
            };
            row.raw_sensor_only = sensor;
            row.raw_as_recorded = recorded;
        }
    }
    std::fs::create_dir_all(out).map_err(|e| ModelError::file(out, e))?;
    let mut files = Vec::new();
    let mut put = |name: &str, text: String| -> Result<()> {
        let p = out.join(name);
        vimu_io::text::write_atomic(&p, text.as_bytes())?;
        files.push(p);
        Ok(())
    };
    put(
        "imu_rmse.json",
        serde_json::to_string_pretty(&t).unwrap_or_default(),
    )?;
    put(
        "imu_rmse.md",
        format!(
            "RMSE against the reference, {} samples of {}\n\n{}",
            times.len(),
            pair.name,
            markdown(&t)
        ),
    )?;
    // The 1 s means of both errors over time: where a filter's drift comes from.
    put(
        "errors_1s.csv",
        errors_1s_csv(&times, &raw, &virt, &reference, per_second),
    )?;
    // Fig. 3: a short window.
    let dt = data::median_dt(&times);
    let ws = window_start.unwrap_or((times[times.len() - 1] - times[0]) / 2.0);
    put(
        "window.svg",
        svg_panels(
            &format!("{}: raw, virtual and reference IMU", pair.name),
            &window_panels(&times, [&raw, &virt, &reference], dt, ws, window_length),
            "s",
        ),
    )?;
    // Allan deviation of each axis.
    put(
        "allan.svg",
        svg_panels(
            &format!("{}: overlapping Allan deviation", pair.name),
            &allan_panels([&raw, &virt, &reference], 1.0 / dt),
            "tau s",
        ),
    )?;
    Ok(EvalReport {
        table: t,
        samples: times.len(),
        files,
    })
}

/// `errors_1s.csv`: per second, the mean of raw − reference and of virtual − reference.
fn errors_1s_csv(
    times: &[f64],
    raw: &[[f64; 6]],
    virt: &[[f64; 6]],
    reference: &[[f64; 6]],
    per_second: usize,
) -> String {
    let mut csv = String::from("t_s");
    for who in ["raw", "virtual"] {
        for a in AXES {
            let _ = write!(csv, ",{who}_{a}");
        }
    }
    csv.push('\n');
    for b in 0..times.len() / per_second {
        let k = b * per_second;
        let _ = write!(csv, "{:.3}", times[k] - times[0]);
        for x in [raw, virt] {
            for c in 0..6 {
                let m = (k..k + per_second)
                    .map(|j| x[j][c] - reference[j][c])
                    .sum::<f64>()
                    / per_second as f64;
                let _ = write!(csv, ",{m:.6e}");
            }
        }
        csv.push('\n');
    }
    csv
}

/// The six panels of Fig. 3: raw, virtual and reference over `wl` s from `ws` s.
fn window_panels(times: &[f64], rows: [&[[f64; 6]]; 3], dt: f64, ws: f64, wl: f64) -> Vec<Panel<'static>> {
    let [raw, virt, reference] = rows;
    let k0 = ((ws / dt).max(0.0) as usize).min(times.len() - 1);
    let k1 = (k0 + (wl / dt).ceil().max(2.0) as usize).min(times.len());
    let tx: Vec<f64> = times[k0..k1].iter().map(|t| t - times[0]).collect();
    let col = |rows: &[[f64; 6]], c: usize| rows[k0..k1].iter().map(|r| r[c]).collect::<Vec<_>>();
    (0..6)
        .map(|c| Panel {
            title: format!("{} ({})", AXES[c], if c < 3 { "rad/s" } else { "m/s²" }),
            log: false,
            lines: vec![
                Line {
                    name: "raw",
                    color: "#d62728",
                    x: tx.clone(),
                    y: col(raw, c),
                },
                Line {
                    name: "virtual",
                    color: "#e6a817",
                    x: tx.clone(),
                    y: col(virt, c),
                },
                Line {
                    name: "reference",
                    color: "#2ca02c",
                    x: tx.clone(),
                    y: col(reference, c),
                },
            ],
        })
        .collect()
}

/// The Allan deviation of each axis for raw, virtual and reference.
fn allan_panels(rows: [&[[f64; 6]]; 3], rate: f64) -> Vec<Panel<'static>> {
    let [raw, virt, reference] = rows;
    let opts = AllanOptions::default();
    let mut panels = Vec::new();
    for c in 0..6 {
        let mut lines = Vec::new();
        for (name, color, rows) in [
            ("raw", "#d62728", raw),
            ("virtual", "#e6a817", virt),
            ("reference", "#2ca02c", reference),
        ] {
            let y: Vec<f64> = rows.iter().map(|r| r[c]).collect();
            if let Ok(curve) = allan_deviation(&y, rate, &opts) {
                lines.push(Line {
                    name,
                    color,
                    x: curve.taus(),
                    y: curve.adevs(),
                });
            }
        }
        panels.push(Panel {
            title: format!("{} Allan deviation", AXES[c]),
            log: true,
            lines,
        });
    }
    panels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rmse_and_improvement_of_known_errors() {
        let reference: Vec<[f64; 6]> = (0..100).map(|k| [k as f64; 6]).collect();
        let raw: Vec<[f64; 6]> = reference
            .iter()
            .enumerate()
            .map(|(k, r)| r.map(|v| v + if k % 2 == 0 { 2.0 } else { -2.0 }))
            .collect();
        let virt: Vec<[f64; 6]> = reference.iter().map(|r| r.map(|v| v + 0.5)).collect();
        let t = table(&raw, &virt, &reference, 10);
        let g = t["gyro_x"];
        assert!((g.raw - 2.0).abs() < 1e-12 && (g.virt - 0.5).abs() < 1e-12);
        // The alternating raw error averages out of 10-sample blocks; the constant one stays.
        assert!(g.raw_1s.abs() < 1e-12 && (g.virtual_1s - 0.5).abs() < 1e-12);
        assert!((g.improvement_pct - 75.0).abs() < 1e-9);
        let json = serde_json::to_value(&t).unwrap();
        assert!(json["acc_z"]["virtual"].is_number() && json["acc_z"]["improvement_pct"].is_number());
    }
}
