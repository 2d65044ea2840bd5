//! `vimu experiment airborne`: the paper's Fig. 7. A model trained on ground vehicles (the
//! paper pipeline's, not re-trained) turns an airborne survey's low-cost IMU into virtual data;
//! the LiDAR cloud is georeferenced with the EKF solution of each IMU stream and with the
//! truth, and its thickness on the scene's known planes says which map is more consistent.
//! The stages are those of [`crate::run`].

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use vimu_nav::SolveMode;
use vimu_nav::pipeline::{Solver, VehicleOptions};

use crate::config::{GenerateConfig, PaperConfig};
use crate::manifest::Manifest;
use crate::run::generate_and_eval;
use crate::stages::{RunOptions, Stages, versions};
use crate::steps::{self, FilterModel, NavRun, Stream};
use crate::{PaperError, write_atomic};

/// What the experiment is asked for.
#[derive(Clone, Debug, PartialEq)]
pub struct Airborne {
    /// A trained model folder; None: run the quick paper preset into `out/paper` first and
    /// use its model.
    pub model: Option<PathBuf>,
    /// The survey scenario (a `[lidar]` and `[[structure]]`s).
    pub scenario: PathBuf,
    /// The survey's and generation's seed (default: the scenario's).
    pub seed: Option<u64>,
    /// Generation keeps the raw signal's averages over this many seconds (default: the quick
    /// preset's).
    pub keep_lowcost: Option<f64>,
}

/// EKF runs: (name, stream, filter model, description).
const STREAMS: [(&str, Stream, FilterModel, &str); 5] = [
    (
        "raw",
        Stream::Lowcost,
        FilterModel::Lowcost,
        "raw i300 data, low-cost stochastic model",
    ),
    (
        "virtual",
        Stream::Virtual,
        FilterModel::Lowcost,
        "virtual data, same filter as raw (drop-in)",
    ),
    (
        "virtual-hg",
        Stream::Virtual,
        FilterModel::Reference,
        "virtual data, high-grade stochastic model (the paper's setting)",
    ),
    (
        "ideal-lowcost",
        Stream::IdealLowcost,
        FilterModel::Reference,
        "error-free i300 (what a perfect model would give), high-grade model",
    ),
    (
        "reference",
        Stream::Reference,
        FilterModel::Reference,
        "ISA-100C, its own model (upper bound)",
    ),
];

/// Runs the experiment into `opts.out`; the summary is `airborne.md` there.
pub fn run(a: &Airborne, opts: &RunOptions) -> Result<(), PaperError> {
    let run = opts.out.as_path();
    std::fs::create_dir_all(run).map_err(|e| PaperError::io(run, e))?;
    let gen_cfg = generate_config(a)?;
    let scenario = vimu_sim::Scenario::load(&a.scenario)?;
    let seed = a.seed.unwrap_or(scenario.seed);
    let mut st = start(a, run, &gen_cfg, seed, opts)?;
    let model = model_stage(&mut st, a, opts)?;
    let seq = run.join("data").join(&scenario.name);
    st.stage("simulate", || {
        let mut sc = scenario.clone();
        sc.seed = seed;
        let base = a.scenario.parent().unwrap_or(Path::new(".")).to_path_buf();
        let ctx = vimu_sim::SimContext {
            scenarios_root: vimu_sim::scenario::find_scenarios_root(&base)
                .unwrap_or_else(|| opts.scenarios.clone()),
            base,
        };
        let duration = vimu_sim::sequence::duration_of(&sc, None);
        steps::simulate_one(&sc, &ctx, &seq, duration)
    })?;

    let virtual_imu = run.join("virtual").join(format!("{}.csv", scenario.name));
    let eval_imu = run.join("eval_imu");
    let geometry = generate_and_eval(
        &mut st,
        &model,
        &seq,
        &virtual_imu,
        &gen_cfg,
        seed.wrapping_add(2),
        &eval_imu,
    )?;

    let nav_dir = run.join("nav");
    for (name, stream, model, _) in STREAMS {
        let r = NavRun {
            stream,
            virtual_imu: Some((&virtual_imu, geometry)),
            solver: Solver::Ekf,
            model,
            smoother_mode: SolveMode::Batch,
            vehicle: VehicleOptions::default(),
            bias_model: None,
        };
        let out = nav_dir.join(name);
        st.stage(&format!("nav {name}"), || {
            steps::nav(&seq, &r, &out, &opts.profiles(), &opts.command)
        })?;
    }
    let survey_dir = run.join("survey");
    st.resume = false;
    st.stage("survey", || {
        let mut streams = vec![("truth".to_string(), "truth".to_string())];
        for (name, ..) in STREAMS {
            let sol = nav_dir.join(name).join("solution.csv");
            streams.push((name.into(), sol.display().to_string()));
        }
        std::fs::create_dir_all(&survey_dir).map_err(|e| PaperError::io(&survey_dir, e))?;
        let results = vimu_survey::streams::survey(&seq, &streams, &survey_dir, None)?;
        report(run, &a.scenario, &seq, &nav_dir, &eval_imu, &results)
    })?;
    st.manifest.finish()
}

/// The quick preset's sampler settings, with `keep_lowcost`.
fn generate_config(a: &Airborne) -> Result<GenerateConfig, PaperError> {
    let quick = PaperConfig::quick();
    let mut gen_cfg = quick.generate.clone();
    if let Some(k) = a.keep_lowcost {
        gen_cfg.keep_lowcost_s = k;
        let with = PaperConfig {
            generate: gen_cfg.clone(),
            ..quick
        };
        with.check()
            .map_err(|e| PaperError::Format(format!("--keep-lowcost {k}: {e}")))?;
    }
    Ok(gen_cfg)
}

/// The run's manifest and stage markers.
fn start<'a>(
    a: &Airborne,
    run: &'a Path,
    gen_cfg: &GenerateConfig,
    seed: u64,
    opts: &RunOptions,
) -> Result<Stages<'a>, PaperError> {
    let mut seeds = toml::Table::new();
    seeds.insert("simulate".into(), toml::Value::Integer(seed as i64));
    seeds.insert(
        "generate".into(),
        toml::Value::Integer(seed.wrapping_add(2) as i64),
    );
    let mut config = toml::Table::new();
    config.insert("scenario".into(), a.scenario.display().to_string().into());
    config.insert(
        "generate".into(),
        toml::Value::try_from(gen_cfg).map_err(|e| PaperError::Format(format!("configuration: {e}")))?,
    );
    Ok(Stages {
        manifest: Manifest::new(
            &run.join("manifest.toml"),
            opts.command.clone(),
            versions(),
            config.into(),
            seeds,
        ),
        run,
        resume: opts.resume,
    })
}

/// The model to generate with: the given one, or the quick paper run's (a stage of its own).
fn model_stage(st: &mut Stages, a: &Airborne, opts: &RunOptions) -> Result<PathBuf, PaperError> {
    let model = match &a.model {
        Some(m) => m.clone(),
        None => {
            let paper = RunOptions {
                out: st.run.join("paper"),
                ..opts.clone()
            };
            st.stage("paper (model)", || crate::run::run(&PaperConfig::quick(), &paper))?;
            paper.out.join("model")
        }
    };
    if !model.is_dir() {
        return Err(PaperError::Format(format!(
            "--model {}: not a trained model folder",
            model.display()
        )));
    }
    Ok(model)
}

fn json_error(e: serde_json::Error) -> PaperError {
    PaperError::Format(format!("airborne.json: {e}"))
}

fn nav_rms(dir: &Path) -> Result<[f64; 6], PaperError> {
    let p = dir.join("metrics.json");
    let v = crate::tables::read_json(&p)?;
    Ok(crate::tables::stats_from_json(&v, &p.display().to_string())?.rms)
}

/// The summary table (thickness by plane group beside the navigation errors that explain it)
/// and the report page.
fn report(
    run: &Path,
    scenario: &Path,
    seq: &Path,
    nav: &Path,
    eval_imu: &Path,
    results: &[vimu_survey::StreamResult],
) -> Result<(), PaperError> {
    let get = |name: &str| results.iter().find(|r| r.name == name);
    let mut t = vimu_report::Table::new([
        "stream",
        "buildings RMS (cm)",
        "buildings P95 (cm)",
        "roofs RMS (cm)",
        "walls RMS (cm)",
        "ground RMS (cm)",
        "EKF horiz. RMS (m)",
        "EKF up RMS (m)",
        "EKF roll/pitch/yaw RMS (deg)",
    ]);
    let mut json = serde_json::Map::new();
    let descr: Vec<(&str, &str)> =
        std::iter::once(("truth", "truth trajectory (the measure's floor: range noise)"))
            .chain(STREAMS.iter().map(|(n, _, _, d)| (*n, *d)))
            .collect();
    for (name, what) in &descr {
        let Some(r) = get(name) else { continue };
        let g = |k: &str| {
            r.group(k)
                .map_or("-".to_string(), |x| format!("{:.2}", 100.0 * x.rms_m))
        };
        let b = r.group("buildings");
        let (h, u, att) = if *name == "truth" {
            ("0".into(), "0".into(), "0 / 0 / 0".into())
        } else {
            let m = nav_rms(&nav.join(name))?;
            (
                format!("{:.3}", m[0].hypot(m[1])),
                format!("{:.3}", m[2]),
                format!("{:.4} / {:.4} / {:.4}", m[5], m[4], m[3]),
            )
        };
        t.push([
            format!("{name}: {what}"),
            b.map_or("-".into(), |x| format!("{:.2}", 100.0 * x.rms_m)),
            b.map_or("-".into(), |x| format!("{:.2}", 100.0 * x.mean_p95_m)),
            g("roofs"),
            g("walls"),
            g("ground"),
            h,
            u,
            att,
        ]);
        json.insert(
            (*name).into(),
            serde_json::to_value(r.groups.clone()).map_err(json_error)?,
        );
    }
    let md = t.to_markdown();
    write_atomic(&run.join("airborne.md"), md.as_bytes())?;
    write_atomic(&run.join("airborne.csv"), t.to_csv().as_bytes())?;
    write_atomic(
        &run.join("airborne.json"),
        (serde_json::to_string_pretty(&json).map_err(json_error)? + "\n").as_bytes(),
    )?;

    let building = |n: &str| get(n).and_then(|r| r.group("buildings")).map(|g| g.rms_m);
    let mut notes = String::new();
    if let (Some(raw), Some(v), Some(vh)) = (building("raw"), building("virtual"), building("virtual-hg")) {
        for (label, x) in [("virtual (drop-in)", v), ("virtual, high-grade model", vh)] {
            let change = 100.0 * (x - raw) / raw;
            let verdict = if x < raw { "thinner" } else { "not thinner" };
            let _ = writeln!(
                notes,
                "- {label}: building planes {:.2} cm against raw {:.2} cm ({change:+.1} %): the cloud is {verdict} than with raw data.",
                100.0 * x,
                100.0 * raw
            );
        }
    }
    if let (Some(raw), Some(p)) = (building("raw"), building("ideal-lowcost")) {
        let _ = writeln!(
            notes,
            "- A perfect model (the error-free i300, high-grade model) would give {:.2} cm against raw {:.2} cm: the room there is for a virtual IMU.",
            100.0 * p,
            100.0 * raw
        );
    }
    if let Some(tr) = building("truth") {
        let _ = writeln!(
            notes,
            "- Truth navigation gives {:.2} cm: the range noise seen along the planes' normals, the floor of the measure.",
            100.0 * tr
        );
    }
    let imu = std::fs::read_to_string(eval_imu.join("imu_rmse.md")).unwrap_or_default();
    let page = format!(
        "# vimu: airborne mapping (the paper's Fig. 7)\n\n\
         Scenario `{}`, sequence `{}`. The model was trained on the ground-vehicle suite only. \
         Each cloud is the same LiDAR returns georeferenced with one EKF solution (or the truth); \
         thickness is the spread of a plane's points about their own best-fit plane.\n\n\
         ## Thickness and navigation errors\n\n{md}\n{notes}\n\
         ## Per plane (survey/thickness.md)\n\n{}\n\
         ## Virtual IMU on the survey (RMSE against the reference)\n\n{imu}\n\
         ## Figures\n\n![cross-section](survey/cross_section.png)\n\n\
         Cross-section through a gabled house and the distance of its roof points to their fit.\n\n\
         ![clouds](survey/clouds.png)\n\nBuilding points coloured by their distance to their plane's fit.\n\n\
         Clouds: `survey/<stream>/cloud.ply` (x east, y north, z up from the origin; target plane; residual).\n",
        scenario.display(),
        seq.display(),
        std::fs::read_to_string(run.join("survey/thickness.md")).unwrap_or_default(),
    );
    write_atomic(&run.join("report.md"), page.as_bytes())?;
    Ok(())
}
