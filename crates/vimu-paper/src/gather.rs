//! The report of a run: Tables III and IV, the figures and the notes, from the files the
//! stages left (`eval imu`'s `imu_rmse.json`, each navigation run's `metrics.json` and
//! `solution.csv`, the test sequence and its virtual IMU).

use std::path::{Path, PathBuf};

use crate::config::PaperConfig;
use crate::steps::{FilterModel, NavKey, Stream};
use crate::tables::{self, ImuRmse, Table4};
use crate::{PaperError, figures, report, write_atomic};

/// The files a finished run's report is made from.
pub struct RunFiles<'a> {
    pub run: &'a Path,
    pub test: &'a Path,
    pub virtual_imu: &'a Path,
    pub eval_imu: &'a Path,
    /// Each navigation run by its key and folder.
    pub nav_runs: &'a [(NavKey, PathBuf)],
}

/// Writes `table3.*`, `table4.*`, `figures/` and `report.md` into the run folder.
pub fn gather(cfg: &PaperConfig, f: &RunFiles) -> Result<(), PaperError> {
    let Tables { t3, t3_md, t4, t4_md } = write_tables(f)?;
    write_figures(cfg, f)?;
    let figs: Vec<(String, String)> = FIGURES
        .iter()
        .map(|(f, c)| (format!("figures/{f}.png"), c.to_string()))
        .collect();
    let notes = notes(cfg, &t3, &t4);
    let (run, test) = (f.run, f.test);
    let summary = format!(
        "Run folder `{}`: suite `{}` at scale {}, seed {}, test sequence `{}`; see `manifest.toml` for the \
         resolved configuration, versions and stage timings.",
        run.display(),
        cfg.data.suite,
        cfg.data.scale,
        cfg.seed,
        test.file_name().and_then(|n| n.to_str()).unwrap_or("")
    );
    report::write(
        run,
        &report::ReportInput {
            title: "vimu: the paper's experiment",
            summary: &summary,
            table3_md: &t3_md,
            table4_md: &t4_md,
            figures: &figs,
            notes: &notes,
        },
    )?;
    Ok(())
}

/// The figures of the report: file stem and caption.
const FIGURES: [(&str, &str); 5] = [
    (
        "fig3_imu_traces",
        "Fig. 3: IMU data over a short window: raw low-cost, reference and virtual",
    ),
    (
        "fig4_errors",
        "Fig. 4: E, N, U position and yaw, pitch, roll errors",
    ),
    (
        "fig5_trajectories",
        "Fig. 5: trajectories under the two stochastic models",
    ),
    ("fig6_cdfs", "Fig. 6: error CDFs"),
    (
        "allan_curves",
        "Allan deviations of raw, reference and virtual data",
    ),
];

fn json(v: &serde_json::Value) -> Result<String, PaperError> {
    serde_json::to_string_pretty(v).map_err(|e| PaperError::Format(e.to_string()))
}

/// Tables III and IV, and their markdown.
struct Tables {
    t3: Vec<(String, ImuRmse)>,
    t3_md: String,
    t4: Table4,
    t4_md: String,
}

/// Table III from `eval imu`, Table IV from every navigation run; each as JSON and markdown.
fn write_tables(f: &RunFiles) -> Result<Tables, PaperError> {
    let (run, eval_imu, nav_runs) = (f.run, f.eval_imu, f.nav_runs);
    let t3 = tables::table3_from_json(&tables::read_json(&eval_imu.join("imu_rmse.json"))?)?;
    let t3_md = tables::table3_markdown(&t3);
    write_atomic(
        &run.join("table3.json"),
        json(&tables::table3_json(&t3))?.as_bytes(),
    )?;
    write_atomic(&run.join("table3.md"), t3_md.as_bytes())?;

    let mut t4 = tables::Table4::new();
    for (key, dir) in nav_runs {
        let m = dir.join("metrics.json");
        t4.insert(
            key.to_string(),
            tables::stats_from_json(&tables::read_json(&m)?, &m.display().to_string())?,
        );
    }
    let t4_md = tables::table4_markdown(&t4);
    write_atomic(
        &run.join("table4.json"),
        json(&tables::table4_json(&t4))?.as_bytes(),
    )?;
    write_atomic(&run.join("table4.md"), t4_md.as_bytes())?;

    Ok(Tables { t3, t3_md, t4, t4_md })
}

/// Figs. 3 to 6 and the Allan curves.
fn write_figures(cfg: &PaperConfig, f: &RunFiles) -> Result<(), PaperError> {
    let (run, test, virtual_imu, nav_runs) = (f.run, f.test, f.virtual_imu, f.nav_runs);
    let seq = vimu_io::Sequence::open(test)?;
    let rates = |role| -> Result<Vec<vimu_core::RateSample>, PaperError> {
        Ok(seq
            .read_imu(role)?
            .ok_or_else(|| PaperError::Format(format!("{} has no {role:?} IMU", test.display())))?
            .to_rates())
    };
    let raw = rates(vimu_io::ImuRole::Lowcost)?;
    let reference = rates(vimu_io::ImuRole::Reference)?;
    let virt = vimu_io::read_imu(virtual_imu)?.to_rates();
    let truth = seq
        .read_truth()?
        .ok_or_else(|| PaperError::Format(format!("{} has no truth", test.display())))?;
    let fig_dir = run.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(|e| PaperError::io(&fig_dir, e))?;
    let streams: Vec<(&str, &[vimu_core::RateSample])> = vec![
        ("raw (low-cost)", &raw),
        ("reference", &reference),
        ("virtual", &virt),
    ];
    let mid = raw.get(raw.len() / 2).map_or(0.0, |x| x.t);
    figures::imu_traces(&fig_dir, &streams, mid, cfg.figures.window_length)?;
    figures::allan_curves(&fig_dir, &streams, seq.meta.rate_hz)?;

    // Figs. 4-6 with the first solver: raw under the low-cost model, virtual under both.
    let solver = cfg.nav.solvers[0];
    let mut sols = Vec::new();
    let mut errs = Vec::new();
    for (stream, m) in [
        (Stream::Lowcost, FilterModel::Lowcost),
        (Stream::Virtual, FilterModel::Lowcost),
        (Stream::Virtual, FilterModel::Reference),
        (Stream::Reference, FilterModel::Reference),
    ] {
        let key = NavKey::new(stream, solver, m);
        if let Some((_, dir)) = nav_runs.iter().find(|(k, _)| *k == key) {
            let key = key.to_string();
            let sol = vimu_nav::read_solution(&dir.join("solution.csv"))?;
            errs.push((
                key.clone(),
                vimu_nav::ErrorSeries::compute(&sol, &truth, f64::NEG_INFINITY)?,
            ));
            sols.push((key, sol));
        }
    }
    figures::error_series(&fig_dir, &errs)?;
    figures::trajectories(&fig_dir, &truth, &sols)?;
    figures::error_cdfs(&fig_dir, &errs)?;

    Ok(())
}

/// The report's notes: the verdicts of Tables III and IV, and what the run's settings were.
fn notes(cfg: &PaperConfig, t3: &[(String, ImuRmse)], t4: &Table4) -> Vec<String> {
    let verdict_imu = {
        let better = t3.iter().filter(|(_, r)| r.virtual_ < r.raw).count();
        format!("Virtual data have a lower RMSE than raw data on {better} of 6 axes (Table III).")
    };
    let mut notes = vec![verdict_imu];
    let mut worse = false;
    for solver in &cfg.nav.solvers {
        if let (Some(b), Some(v)) = (
            t4.get(&NavKey::new(Stream::Lowcost, *solver, FilterModel::Lowcost).to_string()),
            t4.get(&NavKey::new(Stream::Virtual, *solver, FilterModel::Reference).to_string()),
        ) {
            let p = 100.0 * vimu_nav::improvement(&b.rms[..3], &v.rms[..3]);
            let at = 100.0 * vimu_nav::improvement(&b.rms[3..], &v.rms[3..]);
            worse |= p < 0.0;
            notes.push(format!(
                "{solver}: virtual data under the high-grade model against raw data under the low-cost model: \
                 RMS position improvement {p:.1} %, attitude {at:.1} % (negative: virtual is worse)."
            ));
            if let Some(bound) =
                t4.get(&NavKey::new(Stream::IdealLowcost, *solver, FilterModel::Reference).to_string())
            {
                let bp = 100.0 * vimu_nav::improvement(&b.rms[..3], &bound.rms[..3]);
                let ba = 100.0 * vimu_nav::improvement(&b.rms[3..], &bound.rms[3..]);
                let gp = 100.0 * vimu_nav::gap_closed(&b.rms[..3], &v.rms[..3], &bound.rms[..3]);
                let ga = 100.0 * vimu_nav::gap_closed(&b.rms[3..], &v.rms[3..], &bound.rms[3..]);
                notes.push(format!(
                    "{solver}: a perfect virtual IMU (the error-free low-cost IMU, same model) would improve RMS \
                     position by {bp:.1} % and attitude by {ba:.1} %; the virtual IMU closed {gp:.1} % and {ga:.1} % \
                     of that gap."
                ));
            }
        }
    }
    if worse {
        notes.push(
            "Why a lower RMSE need not help navigation: the oracle study in docs/model.md \
             (`experiments/nav/error_bands.py`) shows on this test sequence that removing the fast part \
             of the low-cost error exactly changes the EKF's errors by nothing; what a perfect correction \
             gains lies in the error's averages over a second or more, which a model seeing short windows \
             cannot observe."
                .into(),
        );
    }
    let slow_on = cfg.model.slow.enabled;
    let thermal = cfg
        .data
        .thermal_scale
        .map_or("the suite's own".to_string(), |f| format!("{f}×"));
    notes.push(format!(
        "Slow-error model ([model.slow]): {}; thermal error of the simulated IMUs: {thermal} (0 in the \
         shipped suite). The quick preset leaves the slow model off: on the suite with datasheet thermal \
         error it did not navigate better than raw (docs/model.md, the slow-error sweep).",
        if slow_on { "on" } else { "off" }
    ));
    notes.push(if cfg.nav.constraints.is_empty() {
        "Vehicle constraints ([nav] constraints): none; every solver navigates on GNSS alone.".to_string()
    } else {
        format!(
            "Vehicle constraints ([nav] constraints): {} in every row but the pure INS.",
            cfg.nav
                .constraints
                .iter()
                .map(|c| c.name())
                .collect::<Vec<_>>()
                .join(" + ")
        )
    });
    notes.push(format!(
        "Bias model of the filters' stochastic models ([nav] bias_model, vimu nav --bias-model): {} \
         (docs/nav.md, \"Stochastic model from a profile\").",
        cfg.nav.bias_model.unwrap_or(vimu_nav::BiasMapping::DEFAULT)
    ));
    notes.push(
        "Same seed, same machine: the same tables. Another machine may differ in the last digits of the \
         model's numbers (libtorch's CPU kernels and thread count change float summation order); the \
         simulated data and the navigation of raw and reference data do not depend on the machine."
            .into(),
    );
    notes
}
