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
use vimu_report::{Figure, Panel, Series};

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

/// What [`eval_imu`] wrote.
#[derive(Clone, Debug)]
pub struct EvalReport {
    pub table: BTreeMap<String, AxisRmse>,
    pub samples: usize,
    pub files: Vec<PathBuf>,
}

/// Compares the virtual IMU file with the sequence's low-cost and reference IMUs at the
/// low-cost stamps, the reference seen from `geometry` (the one the model was trained with);
/// writes `imu_rmse.json`, `imu_rmse.md`, `errors_1s.csv` and the `window` and `allan` figures
/// (PNG and SVG) to `out`. The raw data are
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
    let window = window_panels(&times, [&raw, &virt, &reference], dt, ws, window_length);
    let (png, svg) = Figure::grid(window, 3).save(&out.join("window"))?;
    files.extend([png, svg]);
    // Allan deviation of each axis.
    let allan = allan_panels([&raw, &virt, &reference], 1.0 / dt);
    let (png, svg) = Figure::grid(allan, 3).save(&out.join("allan"))?;
    files.extend([png, svg]);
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

/// The raw, virtual and reference streams: their names and palette slots (red, amber, green).
const STREAMS: [(&str, usize); 3] = [("raw", 0), ("virtual", 2), ("reference", 1)];

/// The six panels of Fig. 3: raw, virtual and reference over `wl` s from `ws` s.
fn window_panels(times: &[f64], rows: [&[[f64; 6]]; 3], dt: f64, ws: f64, wl: f64) -> Vec<Panel> {
    let k0 = ((ws / dt).max(0.0) as usize).min(times.len() - 1);
    let k1 = (k0 + (wl / dt).ceil().max(2.0) as usize).min(times.len());
    (0..6)
        .map(|c| {
            let unit = if c < 3 { "rad/s" } else { "m/s²" };
            let panel = Panel::new(AXES[c], "time (s)", unit);
            STREAMS
                .iter()
                .zip(rows)
                .fold(panel, |p, (&(name, colour), rows)| {
                    let pts = (k0..k1).map(|k| (times[k] - times[0], rows[k][c])).collect();
                    p.with(Series::line(name, pts).with_colour(colour))
                })
        })
        .collect()
}

/// The Allan deviation of each axis for raw, virtual and reference.
fn allan_panels(rows: [&[[f64; 6]]; 3], rate: f64) -> Vec<Panel> {
    let opts = AllanOptions::default();
    (0..6)
        .map(|c| {
            let unit = if c < 3 { "rad/s" } else { "m/s²" };
            let panel = Panel::new(format!("{} Allan deviation", AXES[c]), "τ (s)", unit).log_log();
            STREAMS
                .iter()
                .zip(rows)
                .fold(panel, |p, (&(name, colour), rows)| {
                    let y: Vec<f64> = rows.iter().map(|r| r[c]).collect();
                    match allan_deviation(&y, rate, &opts) {
                        Ok(curve) => {
                            let pts = curve.taus().into_iter().zip(curve.adevs()).collect();
                            p.with(Series::line(name, pts).with_colour(colour))
                        }
                        Err(_) => p,
                    }
                })
        })
        .collect()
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
