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

/// One axis of Table III: RMSE of raw and virtual data against the reference, SI. `raw` and
/// `virtual_` compare in the model's geometry; the raw data are also given against the
/// reference moved into the low-cost axes and site (`raw_sensor_only`, the sensor's own error)
/// and against the reference as recorded (`raw_as_recorded`, geometry included, as the
/// paper's Table III compares).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuRmse {
    pub raw: f64,
    pub virtual_: f64,
    pub raw_sensor_only: f64,
    pub raw_as_recorded: f64,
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
                    raw_sensor_only: get("raw_sensor_only")?,
                    raw_as_recorded: get("raw_as_recorded")?,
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
        "raw, sensor only (ours)",
        "raw, as recorded (ours)",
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
            format!("{:.4}", r.raw_sensor_only * scale),
            format!("{:.4}", r.raw_as_recorded * scale),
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

/// How far each virtual run went from raw data under the low-cost model toward the error-free
/// low-cost IMU under the virtual run's own model, per statistic, on the position and attitude
/// norms: `gap_closed/<solver>/<model>` → (raw key, bound key, [rms, max, cep95] × [position,
/// attitude]). Only where all three runs exist.
pub fn gap_closed(t: &Table4) -> BTreeMap<String, GapClosed> {
    let mut out = BTreeMap::new();
    for key in t.keys() {
        let mut parts = key.split('/');
        let (Some("virtual"), Some(solver), Some(model)) = (parts.next(), parts.next(), parts.next()) else {
            continue;
        };
        let raw = format!("lowcost/{solver}/lowcost");
        let bound = format!("ideal-lowcost/{solver}/{model}");
        let (Some(r), Some(v), Some(b)) = (t.get(&raw), t.get(key), t.get(&bound)) else {
            continue;
        };
        let g = |f: fn(&Stats) -> &[f64; 6]| {
            [
                vimu_nav::gap_closed(&f(r)[..3], &f(v)[..3], &f(b)[..3]),
                vimu_nav::gap_closed(&f(r)[3..], &f(v)[3..], &f(b)[3..]),
            ]
        };
        out.insert(
            format!("gap_closed/{solver}/{model}"),
            GapClosed {
                raw,
                virtual_: key.clone(),
                bound,
                rms: g(|s| &s.rms),
                max: g(|s| &s.max),
                cep95: g(|s| &s.cep95),
            },
        );
    }
    out
}

/// One gap-closed entry: fractions (1 = the bound reached), `[position, attitude]`.
#[derive(Clone, Debug, PartialEq)]
pub struct GapClosed {
    pub raw: String,
    pub virtual_: String,
    pub bound: String,
    pub rms: [f64; 2],
    pub max: [f64; 2],
    pub cep95: [f64; 2],
}

impl GapClosed {
    fn to_json(&self) -> Value {
        let pa = |x: &[f64; 2]| json!({"position": finite_or_null(x[0]), "attitude": finite_or_null(x[1])});
        json!({
            "raw": self.raw,
            "virtual": self.virtual_,
            "bound": self.bound,
            "rms": pa(&self.rms),
            "max": pa(&self.max),
            "cep95": pa(&self.cep95),
        })
    }
}

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// Table IV's runs under their keys, and the gap-closed figures under `gap_closed/...`.
pub fn table4_json(t: &Table4) -> Value {
    let mut m: serde_json::Map<String, Value> = t.iter().map(|(k, s)| (k.clone(), s.to_json())).collect();
    for (k, g) in gap_closed(t) {
        m.insert(k, g.to_json());
    }
    Value::Object(m)
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.1}%", 100.0 * x)
    } else {
        "n/a".into()
    }
}

/// For each solver, the paper's layout: raw data under the low-cost model first (the
/// baseline of every improvement), then every other run with that solver.
pub fn table4_markdown(t: &Table4) -> String {
    // Each solver once, in the order its runs first appear (the keys alternate between solvers).
    let mut solvers: Vec<&str> = Vec::new();
    for s in t.keys().filter_map(|k| k.split('/').nth(1)) {
        if !solvers.contains(&s) {
            solvers.push(s);
        }
    }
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
        let gaps: Vec<GapClosed> = gap_closed(t)
            .into_values()
            .filter(|g| g.virtual_.split('/').nth(1) == Some(solver))
            .collect();
        if !gaps.is_empty() {
            let mut g = Table::new([
                "Gap closed",
                "toward",
                "RMS position",
                "RMS attitude",
                "MAX position",
                "MAX attitude",
                "CEP95 position",
                "CEP95 attitude",
            ]);
            for x in &gaps {
                g.push([
                    format!("`{}`", x.virtual_),
                    format!("`{}`", x.bound),
                    pct(x.rms[0]),
                    pct(x.rms[1]),
                    pct(x.max[0]),
                    pct(x.max[1]),
                    pct(x.cep95[0]),
                    pct(x.cep95[1]),
                ]);
            }
            out += &format!(
                "\nGap closed: (|raw| − |virtual|) / (|raw| − |bound|) on the three-axis norms, raw = `{base}`, \
                 bound = the error-free low-cost IMU under the virtual run's model (100 % = a perfect virtual IMU, \
                 0 % = no better than raw, negative = worse).\n\n{}",
                g.to_markdown()
            );
        }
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
                    json!({
                        "raw": r.raw,
                        "virtual": r.virtual_,
                        "improvement_pct": r.improvement_pct(),
                        "raw_sensor_only": r.raw_sensor_only,
                        "raw_as_recorded": r.raw_as_recorded,
                    }),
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
            v[a] = json!({
                "raw": 2.0 + i as f64,
                "virtual": 1.0,
                "improvement_pct": 0.0,
                "raw_sensor_only": 2.0 + i as f64,
                "raw_as_recorded": 3.0 + i as f64,
            });
        }
        let rows = table3_from_json(&v).unwrap();
        assert_eq!(rows[0].0, "acc_x");
        assert!((rows[0].1.improvement_pct() - 50.0).abs() < 1e-12);
        let md = table3_markdown(&rows);
        // gyro_x raw 5 rad/s is 286.4789 deg/s, as recorded 6 rad/s 343.7747 deg/s.
        assert!(
            md.contains("| gyro_x [deg/s] | 286.4789 | 57.2958 | 80.0% | 286.4789 | 343.7747 | 0.1367 |"),
            "{md}"
        );
        assert_eq!(table3_json(&rows)["gyro_x"]["raw_as_recorded"], json!(6.0));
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
        // No bound run: no gap-closed figure.
        assert!(gap_closed(&t).is_empty());
        // Keys of two solvers alternate in sorted order; each solver's table appears once.
        t.insert("lowcost/smoother/lowcost".into(), paper_stats(false));
        t.insert("reference/ekf/reference".into(), paper_stats(true));
        t.insert("reference/smoother/reference".into(), paper_stats(true));
        let md = table4_markdown(&t);
        assert_eq!(md.matches("**ekf**").count(), 1, "{md}");
        assert_eq!(md.matches("**smoother**").count(), 1, "{md}");
    }

    #[test]
    fn gap_closed_is_one_at_the_bound_and_the_improvement_toward_zero_error() {
        let mut t = Table4::new();
        t.insert("lowcost/ekf/lowcost".into(), paper_stats(false));
        t.insert("virtual/ekf/reference".into(), paper_stats(true));
        t.insert("ideal-lowcost/ekf/reference".into(), paper_stats(true));
        let g = &gap_closed(&t)["gap_closed/ekf/reference"];
        assert_eq!(
            (g.raw.as_str(), g.bound.as_str()),
            ("lowcost/ekf/lowcost", "ideal-lowcost/ekf/reference")
        );
        for x in [g.rms, g.max, g.cep95].iter().flatten() {
            assert!((x - 1.0).abs() < 1e-12, "{x}");
        }
        // An error-free bound: the gap closed is the paper's improvement, 61.7 % and 82.0 %.
        t.insert("ideal-lowcost/ekf/reference".into(), Stats::default());
        let g = &gap_closed(&t)["gap_closed/ekf/reference"];
        assert!(
            (g.rms[0] - 0.617).abs() < 5e-4 && (g.rms[1] - 0.820).abs() < 5e-4,
            "{g:?}"
        );
        let j = table4_json(&t);
        assert!(
            (j["gap_closed/ekf/reference"]["rms"]["position"].as_f64().unwrap() - g.rms[0]).abs() < 1e-15
        );
        let md = table4_markdown(&t);
        assert!(
            md.contains("| `virtual/ekf/reference` | `ideal-lowcost/ekf/reference` | 61.7% | 82.0% |"),
            "{md}"
        );
        // Where raw and bound have the same norm there is no gap: n/a, JSON null.
        t.insert("ideal-lowcost/ekf/reference".into(), paper_stats(false));
        assert!(table4_json(&t)["gap_closed/ekf/reference"]["rms"]["position"].is_null());
    }
}
