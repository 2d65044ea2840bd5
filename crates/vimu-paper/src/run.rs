//! `vimu paper`: the paper's experiment from one configuration. Simulate the suite, train (and
//! fine-tune), generate the test sequence's virtual IMU and score it, navigate every stream
//! of Table IV, then gather the tables, figures, report page and manifest.

use std::path::{Path, PathBuf};

use vimu_nav::pipeline::VehicleOptions;
use vimu_sim::SuiteRequest;

use crate::config::{GenerateConfig, PaperConfig};
use crate::manifest::Manifest;
use crate::stages::{RunOptions, Stages, versions};
use crate::steps::{self, FilterModel, NavKey, NavRun, Stream, Training};
use crate::{PaperError, write_atomic};

/// The IMU streams and stochastic models of Table IV, per solver: raw data under both models
/// (the baseline and the paper's Fig. 5-6 comparison), virtual data under both, the reference
/// IMU under its own model as the upper bound, and the error-free low-cost IMU under both (what
/// a perfect virtual IMU would give: the bound of the gap-closed figures). With
/// `nav.uncalibrated_lowcost`, raw data also as a user who never calibrated the low-cost IMU's
/// mounting and lever arm would navigate them (the reference's given instead).
fn nav_runs(uncalibrated: bool) -> Vec<(Stream, FilterModel)> {
    use FilterModel as M;
    let mut v = vec![
        (Stream::Lowcost, M::Lowcost),
        (Stream::Lowcost, M::Reference),
        (Stream::Virtual, M::Lowcost),
        (Stream::Virtual, M::Reference),
        (Stream::Reference, M::Reference),
        (Stream::IdealLowcost, M::Lowcost),
        (Stream::IdealLowcost, M::Reference),
    ];
    if uncalibrated {
        v.extend([
            (Stream::LowcostUncalibrated, M::Lowcost),
            (Stream::LowcostUncalibrated, M::Reference),
        ]);
    }
    v
}

/// The seeds of the simulation, training and generation stages.
struct Seeds {
    simulate: u64,
    train: u64,
    generate: u64,
}

impl Seeds {
    fn of(seed: u64) -> Self {
        Seeds {
            simulate: seed,
            train: seed.wrapping_add(1),
            generate: seed.wrapping_add(2),
        }
    }
}

/// Runs the whole experiment into `opts.out`; the tables are `table3.md` and `table4.md` there.
pub fn run(cfg: &PaperConfig, opts: &RunOptions) -> Result<(), PaperError> {
    let run = opts.out.as_path();
    std::fs::create_dir_all(run).map_err(|e| PaperError::io(run, e))?;
    let seeds = Seeds::of(cfg.seed);
    let mut st = start(run, cfg, &seeds, opts)?;
    let data = run.join("data");
    st.stage("simulate", || {
        let request = SuiteRequest {
            scale: cfg.data.scale,
            test_scale: Some(cfg.data.test_scale()),
            variants: cfg.data.variants,
            seed: Some(seeds.simulate),
            thermal_scale: cfg.data.thermal_scale,
            ..SuiteRequest::new(&cfg.data.suite, &opts.scenarios)
        };
        steps::simulate_suite(&request, &data)
    })?;
    let model = train_stages(&mut st, cfg, &data, seeds.train)?;
    let tests = vimu_io::sequence::list_sequences(data.join("test"))?;
    let test = tests
        .first()
        .ok_or_else(|| PaperError::Format("the simulated suite has no test sequence".into()))?
        .clone();
    let name = test
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("test")
        .to_string();
    let virtual_imu = run.join("virtual").join(format!("{name}.csv"));
    let eval_imu = run.join("eval_imu");
    let geometry = generate_and_eval(
        &mut st,
        &model,
        &test,
        &virtual_imu,
        &cfg.generate,
        seeds.generate,
        &eval_imu,
    )?;

    let nav_runs = nav_stages(&mut st, cfg, opts, &test, (&virtual_imu, geometry))?;
    // The report is always rebuilt: it is cheap, and a resumed run must show what is on disk.
    st.resume = false;
    st.stage("report", || {
        let files = crate::gather::RunFiles {
            run,
            test: &test,
            virtual_imu: &virtual_imu,
            eval_imu: &eval_imu,
            nav_runs: &nav_runs,
        };
        crate::gather::gather(cfg, &files)
    })?;
    st.manifest.finish()
}

/// The run's manifest and stage markers, with the resolved configuration written beside.
fn start<'a>(
    run: &'a Path,
    cfg: &PaperConfig,
    seeds: &Seeds,
    opts: &RunOptions,
) -> Result<Stages<'a>, PaperError> {
    let mut table = toml::Table::new();
    for (k, v) in [
        ("simulate", seeds.simulate),
        ("train", seeds.train),
        ("generate", seeds.generate),
    ] {
        table.insert(k.into(), toml::Value::Integer(v as i64));
    }
    let config_value =
        toml::Value::try_from(cfg).map_err(|e| PaperError::Format(format!("configuration: {e}")))?;
    let st = Stages {
        manifest: Manifest::new(
            &run.join("manifest.toml"),
            opts.command.clone(),
            versions(),
            config_value,
            table,
        ),
        run,
        resume: opts.resume,
    };
    write_atomic(&run.join("config.toml"), cfg.to_toml().as_bytes())?;
    write_atomic(&run.join("model.toml"), cfg.model.to_toml().as_bytes())?;
    Ok(st)
}

/// The `train` stage, and `finetune` where configured; returns the model to generate with.
fn train_stages(st: &mut Stages, cfg: &PaperConfig, data: &Path, seed: u64) -> Result<PathBuf, PaperError> {
    let pretrained = st.run.join("model");
    st.stage("train", || {
        steps::train(&Training {
            data,
            config: &cfg.model,
            out: &pretrained,
            seed,
            init: None,
            epochs: None,
        })
    })?;
    let Some(f) = &cfg.finetune else {
        return Ok(pretrained);
    };
    let tuned = st.run.join("model-finetuned");
    st.stage("finetune", || {
        steps::train(&Training {
            data: &f.data,
            config: &cfg.model,
            out: &tuned,
            seed,
            init: Some(&pretrained),
            epochs: Some(f.epochs),
        })
    })?;
    Ok(tuned)
}

/// The `generate` and `eval-imu` stages: the virtual IMU of a sequence and its RMSE against
/// the reference; returns the model's geometry.
pub fn generate_and_eval(
    st: &mut Stages,
    model: &Path,
    seq: &Path,
    virtual_imu: &Path,
    g: &GenerateConfig,
    seed: u64,
    eval_imu: &Path,
) -> Result<vimu_model::config::Geometry, PaperError> {
    st.stage("generate", || steps::generate(model, seq, virtual_imu, g, seed))?;
    // The model's own geometry says in which axes and at which site its output is.
    let geometry = vimu_model::Checkpoint::read(model)?.config.data.geometry;
    st.stage("eval-imu", || {
        steps::eval_imu(seq, virtual_imu, eval_imu, geometry)
    })?;
    Ok(geometry)
}

/// One `nav` stage per solver and (IMU, stochastic model) pair; returns each run's key and
/// folder.
fn nav_stages(
    st: &mut Stages,
    cfg: &PaperConfig,
    opts: &RunOptions,
    test: &Path,
    virtual_imu: (&Path, vimu_model::config::Geometry),
) -> Result<Vec<(NavKey, PathBuf)>, PaperError> {
    let nav_dir = st.run.join("nav");
    let profiles = opts.profiles();
    let mut done = Vec::new();
    for &solver in &cfg.nav.solvers {
        for (stream, model) in nav_runs(cfg.nav.uncalibrated_lowcost) {
            let key = NavKey::new(stream, solver, model);
            let out = nav_dir.join(key.dir_name());
            let r = NavRun {
                stream,
                virtual_imu: Some(virtual_imu),
                solver,
                model,
                smoother_mode: cfg.nav.smoother_mode,
                vehicle: VehicleOptions::of(&cfg.nav.constraints),
                bias_model: cfg.nav.bias_model,
            };
            st.stage(&format!("nav {key}"), || {
                steps::nav(test, &r, &out, &profiles, &opts.command)
            })?;
            done.push((key, out));
        }
    }
    Ok(done)
}
