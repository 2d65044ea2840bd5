//! Tables III and IV from the run's evaluation files, beside the paper's numbers.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::{Value, json};
use vimu_nav::Stats;
use vimu_nav::metrics::AXES;
use vimu_report::Table;

use crate::PaperError;
use crate::paper_numbers::{TABLE3_AXES, TABLE3_I300, TABLE3_IMPROVEMENT, TABLE3_OURS, TABLE4};

pub fn read_json(path: &Path) -> Result<Value, PaperError> {
    let text = std::fs::read_to_string(path).map_err(|e| PaperError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| PaperError::Format(format!("{}: {e}", path.display())))
}

/// One axis of Table III: RMSE of raw and virtual data against the reference, SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuRmse {
    pub raw: f64,
    pub virtual_: f64,
}

impl ImuRmse {
    pub fn improvement_pct(&self) -> f64 {
        100.0 * (1.0 - self.virtual_ / self.raw)
    }
}

/// Table III from `imu_rmse.json` (`{"gyro_x": {"raw": r, "virtual": v, ...}, ...}`), in the
/// paper's axis order.
pub fn table3_from_json(v: &Value) -> Result<Vec<(String, ImuRmse)>, PaperError> {
    TABLE3_AXES
        .iter()
        .map(|axis| {
            let get = |k: &str| {
                v[axis][k].as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                    PaperError::Format(format!(
                        "imu_rmse.json: {axis}.{k} is missing or not a finite number"
                    ))
                })
            };
            Ok((
                axis.to_string(),
                ImuRmse {
                    raw: get("raw")?,
                    virtual_: get("virtual")?,
                },
            ))
        })
        .collect()
}

/// Markdown: ours in the paper's presumed units (m/s², deg/s) beside the paper's columns.
pub fn table3_markdown(rows: &[(String, ImuRmse)]) -> String {
    let mut t = Table::new([
        "Item",
        "raw (ours)",
        "virtual (ours)",
        "improvement (ours)",
        "I300 (paper)",
        "virtual (paper)",
        "improvement (paper)",
    ]);
    for (i, (axis, r)) in rows.iter().enumerate() {
        let (scale, unit) = if axis.starts_with("gyro") {
            (180.0 / std::f64::consts::PI, "deg/s")
        } else {
            (1.0, "m/s²")
        };
        t.push([
            format!("{axis} [{unit}]"),
            format!("{:.4}", r.raw * scale),
            format!("{:.4}", r.virtual_ * scale),
            format!("{:.1}%", r.improvement_pct()),
            format!("{:.4}", TABLE3_I300[i]),
            format!("{:.4}", TABLE3_OURS[i]),
            format!("{:.1}%", TABLE3_IMPROVEMENT[i]),
        ]);
    }
    t.to_markdown()
}

/// Statistics from a `metrics.json` (`{"rms": {"e":..}, "max": {..}, "cep95": {..}}`).
pub fn stats_from_json(v: &Value, what: &str) -> Result<Stats, PaperError> {
    let mut s = Stats::default();
    for (key, dst) in [("rms", &mut s.rms), ("max", &mut s.max), ("cep95", &mut s.cep95)] {
        for (i, axis) in AXES.iter().enumerate() {
            dst[i] = v[key][axis].as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                PaperError::Format(format!("{what}: {key}.{axis} is missing or not a finite number"))
            })?;
        }
    }
    Ok(s)
}

/// The navigation runs of Table IV, keyed `<imu>/<solver>/<error-model>`.
pub type Table4 = BTreeMap<String, Stats>;

pub fn table4_json(t: &Table4) -> Value {
    Value::Object(t.iter().map(|(k, s)| (k.clone(), s.to_json())).collect())
}

/// For each solver, the paper's layout: raw data under the low-cost model first (the
/// baseline of every improvement), then every other run with that solver.
pub fn table4_markdown(t: &Table4) -> String {
    let mut solvers: Vec<&str> = t.keys().filter_map(|k| k.split('/').nth(1)).collect();
    solvers.dedup();
    let mut out = String::new();
    for solver in solvers {
        let base = format!("lowcost/{solver}/lowcost");
        let Some(b) = t.get(&base) else { continue };
        let mut table = vimu_nav::Table {
            names: vec![base.clone()],
            stats: vec![*b],
        };
        for (k, s) in t
            .iter()
            .filter(|(k, _)| k.split('/').nth(1) == Some(solver) && **k != base)
        {
            table.names.push(k.clone());
            table.stats.push(*s);
        }
        out += &format!(
            "\n**{solver}** (improvements against `{base}`)\n\n{}",
            table.markdown()
        );
    }
    let paper = vimu_nav::Table {
        names: vec!["I300 (paper)".into(), "Ours (paper)".into()],
        stats: vec![paper_stats(false), paper_stats(true)],
    };
    out += &format!("\n**paper** (Table IV)\n\n{}", paper.markdown());
    out
}

/// The paper's Table IV as statistics: the I300's, or the paper's virtual data's.
pub fn paper_stats(virtual_data: bool) -> Stats {
    let pick = |r: usize| if virtual_data { TABLE4[r].2 } else { TABLE4[r].1 };
    Stats {
        rms: pick(0),
        max: pick(1),
        cep95: pick(2),
    }
}

pub fn table3_json(rows: &[(String, ImuRmse)]) -> Value {
    Value::Object(
        rows.iter()
            .map(|(a, r)| {
                (
                    a.clone(),
                    json!({"raw": r.raw, "virtual": r.virtual_, "improvement_pct": r.improvement_pct()}),
                )
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table3_reads_the_eval_contract_and_rejects_gaps() {
        let mut v = json!({});
        for (i, a) in TABLE3_AXES.iter().enumerate() {
            v[a] = json!({"raw": 2.0 + i as f64, "virtual": 1.0, "improvement_pct": 0.0});
        }
        let rows = table3_from_json(&v).unwrap();
        assert_eq!(rows[0].0, "acc_x");
        assert!((rows[0].1.improvement_pct() - 50.0).abs() < 1e-12);
        let md = table3_markdown(&rows);
        // gyro_x raw 5 rad/s is 286.4789 deg/s.
        assert!(
            md.contains("| gyro_x [deg/s] | 286.4789 | 57.2958 | 80.0% | 0.1367 |"),
            "{md}"
        );
        v["gyro_z"]["virtual"] = json!(null);
        assert!(table3_from_json(&v).is_err());
    }

    #[test]
    fn table4_round_trips_metrics_json_and_uses_the_lowcost_baseline() {
        let s = paper_stats(false);
        let back = stats_from_json(&s.to_json(), "test").unwrap();
        assert_eq!(back, s);
        let mut t = Table4::new();
        t.insert("lowcost/ekf/lowcost".into(), paper_stats(false));
        t.insert("virtual/ekf/lowcost".into(), paper_stats(true));
        let md = table4_markdown(&t);
        // The paper's own pair reproduces its printed 61.7 % position improvement (rounded 61.7).
        assert!(
            md.contains("| virtual/ekf/lowcost | 0.412 | 0.443 | 0.761 | 61.7% |"),
            "{md}"
        );
        assert_eq!(table4_json(&t)["virtual/ekf/lowcost"]["rms"]["u"], json!(0.761));
    }
}
