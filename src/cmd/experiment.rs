//! `vimu experiment airborne`: the paper's Fig. 7. A model trained on ground vehicles (the
//! paper pipeline's, not re-trained) turns an airborne survey's low-cost IMU into virtual data;
//! the LiDAR cloud is georeferenced with the EKF solution of each IMU stream and with the
//! truth, and its thickness on the scene's known planes says which map is more consistent.
//! Stages are vimu subcommands run in this process, as in `vimu paper`.

use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use vimu_model::config::Geometry;
use vimu_paper::config::{GenerateConfig, PaperConfig};
use vimu_paper::manifest::Manifest;
use vimu_paper::write_atomic;

use super::paper::{Stages, generate_and_eval, nav, s, versions, vimu};

#[derive(clap::Subcommand)]
pub enum Experiment {
    /// Airborne LiDAR mapping with raw, virtual and reference IMU data (the paper's Fig. 7).
    Airborne(AirborneArgs),
}

#[derive(clap::Args)]
pub struct AirborneArgs {
    /// Trained model folder (`vimu paper`'s RUN/model); default: run `vimu paper --quick`
    /// into OUT/paper first and use its model.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Survey scenario with a [lidar] and [[structure]]s.
    #[arg(long, default_value = "scenarios/airborne_survey.toml")]
    scenario: PathBuf,
    #[arg(long, default_value = "runs/airborne")]
    out: PathBuf,
    /// Seed of the survey simulation and of generation (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Generation keeps the raw signal's averages over S seconds (`vimu generate
    /// --keep-lowcost`); default: the paper quick preset's (0, off).
    #[arg(long, value_name = "S")]
    keep_lowcost: Option<f64>,
    /// Keep the stages already done in --out.
    #[arg(long)]
    resume: bool,
}

pub fn run(e: Experiment) -> Result<()> {
    match e {
        Experiment::Airborne(a) => airborne(a),
    }
}

/// EKF runs: (stream name, `vimu nav --imu`, `--error-model`, description).
const STREAMS: [(&str, &str, &str, &str); 5] = [
    (
        "raw",
        "lowcost",
        "lowcost",
        "raw i300 data, low-cost stochastic model",
    ),
    (
        "virtual",
        "virtual",
        "lowcost",
        "virtual data, same filter as raw (drop-in)",
    ),
    (
        "virtual-hg",
        "virtual",
        "reference",
        "virtual data, high-grade stochastic model (the paper's setting)",
    ),
    (
        "ideal-lowcost",
        "ideal-lowcost",
        "reference",
        "error-free i300 (what a perfect model would give), high-grade model",
    ),
    (
        "reference",
        "reference",
        "reference",
        "ISA-100C, its own model (upper bound)",
    ),
];

fn airborne(a: AirborneArgs) -> Result<()> {
    let a = AirborneArgs {
        scenario: super::builtin(&a.scenario),
        ..a
    };
    let run = a.out.as_path();
    std::fs::create_dir_all(run).with_context(|| format!("creating {}", run.display()))?;
    let gen_cfg = generate_config(&a)?;
    let scenario = vimu_sim::Scenario::load(&a.scenario)?;
    let seed = a.seed.unwrap_or(scenario.seed);
    let mut st = start(&a, run, &gen_cfg, seed)?;
    let model = model_stage(&mut st, &a)?;
    let seq = run.join("data").join(&scenario.name);
    let seed_s = seed.to_string();
    st.stage("simulate", || {
        vimu(&[
            "simulate",
            "--scenario",
            s(&a.scenario),
            "--seed",
            &seed_s,
            "--out",
            s(&seq),
        ])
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
    nav_stages(&mut st, &seq, &virtual_imu, geometry, &nav_dir)?;
    let survey_dir = run.join("survey");
    st.resume = false;
    st.stage("survey", || {
        let mut streams = vec![("truth".to_string(), "truth".to_string())];
        for (name, ..) in STREAMS {
            streams.push((
                name.into(),
                s(&nav_dir.join(name).join("solution.csv")).to_string(),
            ));
        }
        std::fs::create_dir_all(&survey_dir)?;
        let results = super::survey::survey(&seq, &streams, &survey_dir, None)?;
        report(run, &a.scenario, &seq, &nav_dir, &eval_imu, &results)
    })?;
    st.manifest.finish()?;
    println!("{}", std::fs::read_to_string(run.join("airborne.md"))?);
    println!("Report: {}", run.join("report.md").display());
    Ok(())
}

/// The quick preset's sampler settings, with `--keep-lowcost`.
fn generate_config(a: &AirborneArgs) -> Result<GenerateConfig> {
    let quick = PaperConfig::quick();
    let mut gen_cfg = quick.generate.clone();
    if let Some(k) = a.keep_lowcost {
        gen_cfg.keep_lowcost_s = k;
        let with = PaperConfig {
            generate: gen_cfg.clone(),
            ..quick
        };
        with.check()
            .map_err(anyhow::Error::msg)
            .with_context(|| format!("--keep-lowcost {k}"))?;
    }
    Ok(gen_cfg)
}

/// The run's manifest and stage markers.
fn start<'a>(a: &AirborneArgs, run: &'a Path, gen_cfg: &GenerateConfig, seed: u64) -> Result<Stages<'a>> {
    let mut seeds = toml::Table::new();
    seeds.insert("simulate".into(), toml::Value::Integer(seed as i64));
    seeds.insert(
        "generate".into(),
        toml::Value::Integer(seed.wrapping_add(2) as i64),
    );
    let versions = versions();
    let mut config = toml::Table::new();
    config.insert("scenario".into(), a.scenario.display().to_string().into());
    config.insert("generate".into(), toml::Value::try_from(gen_cfg)?);
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    Ok(Stages {
        manifest: Manifest::new(
            &run.join("manifest.toml"),
            command,
            versions,
            config.into(),
            seeds,
        ),
        run,
        resume: a.resume,
    })
}

/// The model to generate with: `--model`, or the quick paper run's (a stage of its own).
fn model_stage(st: &mut Stages, a: &AirborneArgs) -> Result<PathBuf> {
    let run = st.run;
    let model = match &a.model {
        Some(m) => m.clone(),
        None => {
            let paper = run.join("paper");
            let resume = a.resume;
            st.stage("paper (model)", || {
                let mut args = vec!["paper", "--quick", "--out", s(&paper)];
                if resume {
                    args.push("--resume");
                }
                vimu(&args)
            })?;
            paper.join("model")
        }
    };
    if !model.is_dir() {
        anyhow::bail!("--model {}: not a trained model folder", model.display());
    }

    Ok(model)
}

/// One EKF run per stream (raw, reference, virtual under either model).
fn nav_stages(
    st: &mut Stages,
    seq: &Path,
    virtual_imu: &Path,
    geometry: Geometry,
    nav_dir: &Path,
) -> Result<()> {
    for (name, imu, model_kind, _) in STREAMS {
        let out = nav_dir.join(name);
        let (imu_arg, told) = if imu == "virtual" {
            (
                s(virtual_imu).to_string(),
                super::paper::virtual_geometry(geometry),
            )
        } else {
            (imu.to_string(), None)
        };
        st.stage(&format!("nav {name}"), || {
            let r = super::paper::NavRun {
                imu: &imu_arg,
                geometry: told,
                solver: "ekf",
                error_model: model_kind,
                smoother_mode: "batch",
                constraints: &[],
                bias_model: None,
            };
            nav(seq, &r, &out)
        })?;
    }

    Ok(())
}

fn nav_rms(dir: &Path) -> Result<[f64; 6]> {
    let p = dir.join("metrics.json");
    let v = vimu_paper::tables::read_json(&p)?;
    Ok(vimu_paper::tables::stats_from_json(&v, &p.display().to_string())?.rms)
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
) -> Result<()> {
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
        json.insert((*name).into(), serde_json::to_value(r.groups.clone())?);
    }
    let md = t.to_markdown();
    write_atomic(&run.join("airborne.md"), md.as_bytes())?;
    write_atomic(&run.join("airborne.csv"), t.to_csv().as_bytes())?;
    write_atomic(
        &run.join("airborne.json"),
        (serde_json::to_string_pretty(&json)? + "\n").as_bytes(),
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
