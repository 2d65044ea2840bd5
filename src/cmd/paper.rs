//! `vimu paper`: the paper's experiment from one configuration. Each stage is one of vimu's
//! own subcommands, run in this process exactly as a user would type it, so the pipeline and
//! the commands cannot drift apart; what they leave in the run folder is then gathered into
//! Tables III and IV, the figures, the report page and the manifest.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use vimu_model::config::Geometry;
use vimu_paper::config::PaperConfig;
use vimu_paper::manifest::{Manifest, Versions};
use vimu_paper::write_atomic;

#[derive(clap::Args)]
pub struct Args {
    /// The quick preset (the default): minutes on two CPU cores.
    #[arg(long, conflicts_with = "full")]
    quick: bool,
    /// The paper's data volumes (Table II durations) and a wider model.
    #[arg(long)]
    full: bool,
    /// A paper configuration (TOML) replacing the preset; `--print-config` shows the format.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print the resolved configuration and stop.
    #[arg(long)]
    print_config: bool,
    /// Print the training configuration the train stage would use (`vimu train --config`'s
    /// format: the `[model]` tables) and stop.
    #[arg(long, conflicts_with = "print_config")]
    print_model_config: bool,
    /// Run folder.
    #[arg(long, default_value = "runs/paper")]
    out: PathBuf,
    /// Seed of the whole run (overrides the configuration's).
    #[arg(long)]
    seed: Option<u64>,
    /// Fine-tune the pre-trained model on this paired data set (train/ and val/ sequences).
    #[arg(long)]
    finetune: Option<PathBuf>,
    /// Keep the stages already done in --out (their marker files) instead of redoing them.
    #[arg(long)]
    resume: bool,
}

/// The IMU streams and stochastic models of Table IV, per solver: raw data under both models
/// (the baseline and the paper's Fig. 5-6 comparison), virtual data under both, the reference
/// IMU under its own model as the upper bound, and the error-free low-cost IMU under both (what
/// a perfect virtual IMU would give: the bound of the gap-closed figures). With
/// `nav.uncalibrated_lowcost`, raw data also as a user who never calibrated the low-cost IMU's
/// mounting and lever arm would navigate them (the reference's given instead).
fn nav_runs(uncalibrated: bool) -> Vec<(&'static str, &'static str)> {
    let mut v = vec![
        ("lowcost", "lowcost"),
        ("lowcost", "reference"),
        ("virtual", "lowcost"),
        ("virtual", "reference"),
        ("reference", "reference"),
        ("ideal-lowcost", "lowcost"),
        ("ideal-lowcost", "reference"),
    ];
    if uncalibrated {
        v.extend([(UNCALIBRATED, "lowcost"), (UNCALIBRATED, "reference")]);
    }
    v
}

/// The raw low-cost IMU navigated with the reference's mounting and lever arm.
const UNCALIBRATED: &str = "lowcost-uncalibrated";

pub(crate) struct Stages<'a> {
    pub manifest: Manifest,
    pub run: &'a Path,
    pub resume: bool,
}

impl Stages<'_> {
    /// Runs one stage unless `--resume` finds it done; marks it done on success.
    pub fn stage(&mut self, name: &str, f: impl FnOnce() -> Result<()>) -> Result<()> {
        let marker = self.run.join(".stages").join(name);
        if self.resume && marker.exists() {
            eprintln!("== {name}: done in an earlier run, kept");
            return Ok(self.manifest.kept(name)?);
        }
        eprintln!("== {name}");
        self.manifest
            .stage(name, f)?
            .with_context(|| format!("stage {name}"))?;
        write_atomic(&marker, b"done\n")?;
        Ok(())
    }
}

pub(crate) fn vimu(args: &[&str]) -> Result<()> {
    crate::run_cli(std::iter::once("vimu").chain(args.iter().copied()))
}

/// The `generate` and `eval-imu` stages: the virtual IMU of a sequence and its RMSE against
/// the reference.
pub(crate) fn generate_and_eval(
    st: &mut Stages,
    model: &Path,
    seq: &Path,
    virtual_imu: &Path,
    g: &vimu_paper::config::GenerateConfig,
    seed: u64,
    eval_imu: &Path,
) -> Result<Geometry> {
    let (steps, samples, seed, keep) = (
        g.steps.to_string(),
        g.samples.to_string(),
        seed.to_string(),
        g.keep_lowcost_s.to_string(),
    );
    st.stage("generate", || {
        vimu(&[
            "generate",
            "--model",
            s(model),
            "--sequence",
            s(seq),
            "--out",
            s(virtual_imu),
            "--sampler",
            &g.sampler,
            "--steps",
            &steps,
            "--samples",
            &samples,
            "--seed",
            &seed,
            "--keep-lowcost",
            &keep,
        ])
    })?;
    // The model's own geometry says in which axes and at which site its output is.
    let geometry = vimu_model::Checkpoint::read(model)?.config.data.geometry;
    st.stage("eval-imu", || {
        vimu(&[
            "eval",
            "imu",
            "--sequence",
            s(seq),
            "--virtual",
            s(virtual_imu),
            "--out",
            s(eval_imu),
            "--geometry",
            geometry_arg(geometry),
        ])
    })?;
    Ok(geometry)
}

fn geometry_arg(g: Geometry) -> &'static str {
    match g {
        Geometry::Lowcost => "lowcost",
        Geometry::AsRecorded => "as-recorded",
    }
}

/// The `--geometry` a virtual IMU of a model with geometry `g` is navigated with.
pub(crate) fn virtual_geometry(g: Geometry) -> Option<&'static str> {
    match g {
        Geometry::Lowcost => None,
        Geometry::AsRecorded => Some("reference"),
    }
}

/// One `vimu nav` run of a sequence.
pub(crate) struct NavRun<'a> {
    /// A role or a virtual IMU file.
    pub imu: &'a str,
    /// The IMU whose mounting and lever arm the filter is told (default: the processed IMU's own).
    pub geometry: Option<&'a str>,
    pub solver: &'a str,
    pub error_model: &'a str,
    pub smoother_mode: &'a str,
    /// Vehicle constraints (nhc, zupt, odometer), applied where the solver has them (not ins).
    pub constraints: &'a [String],
    /// `--bias-model`, where given.
    pub bias_model: Option<&'a str>,
}

pub(crate) fn nav(seq: &Path, r: &NavRun, out: &Path) -> Result<()> {
    let NavRun {
        imu,
        geometry,
        solver,
        error_model,
        smoother_mode,
        constraints,
        bias_model,
    } = *r;
    let mut geometry: Vec<&str> = geometry.map(|g| vec!["--geometry", g]).unwrap_or_default();
    if let Some(b) = bias_model {
        geometry.extend(["--bias-model", b]);
    }
    let flags: Vec<String> = constraints.iter().map(|c| format!("--{c}")).collect();
    if solver != "ins" {
        geometry.extend(flags.iter().map(String::as_str));
    }
    vimu(
        &[
            &[
                "nav",
                "--sequence",
                s(seq),
                "--imu",
                imu,
                "--solver",
                solver,
                "--error-model",
                error_model,
                "--smoother-mode",
                smoother_mode,
                "--out",
                s(out),
            ][..],
            &geometry,
        ]
        .concat(),
    )
}

pub(crate) fn s(p: &Path) -> &str {
    p.to_str().unwrap_or_default()
}

/// The versions a run manifest records.
pub(crate) fn versions() -> Versions {
    Versions {
        vimu: env!("CARGO_PKG_VERSION").into(),
        git_commit: git_commit(),
        libtorch: native_version("TORCH").into(),
        mujoco: native_version("MUJOCO").into(),
        gtsam: native_version("GTSAM").into(),
    }
}

/// A version from `native-versions.env`, the file `scripts/setup.sh` installs from, as it was
/// when this program was built.
fn native_version(key: &str) -> &'static str {
    include_str!("../../native-versions.env")
        .lines()
        .filter_map(|l| l.split_once('='))
        .find(|(k, _)| k.trim() == key)
        .map_or("unknown", |(_, v)| v.trim())
}

fn git_commit() -> String {
    let head = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output();
    let dirty = std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output();
    match (head, dirty) {
        (Ok(h), Ok(d)) if h.status.success() => {
            let c = String::from_utf8_lossy(&h.stdout).trim().to_string();
            if d.stdout.is_empty() {
                c
            } else {
                format!("{c}+uncommitted")
            }
        }
        _ => "unknown (not run from a git checkout)".into(),
    }
}

pub fn run(a: Args) -> Result<()> {
    let cfg = load_config(&a)?;
    if a.print_config {
        print!("{}", cfg.to_toml());
        return Ok(());
    }
    if a.print_model_config {
        print!("{}", toml::to_string_pretty(&cfg.model)?);
        return Ok(());
    }
    let run = a.out.as_path();
    std::fs::create_dir_all(run).with_context(|| format!("creating {}", run.display()))?;
    let seeds = Seeds::of(cfg.seed);
    let mut st = start(run, &cfg, &seeds, a.resume)?;
    let model_cfg = run.join("model.toml");
    write_atomic(&model_cfg, toml::to_string_pretty(&cfg.model)?.as_bytes())?;
    let data = run.join("data");
    simulate_stage(&mut st, &cfg, &data, seeds.simulate)?;
    let model = train_stages(&mut st, &cfg, &data, &model_cfg, seeds.train)?;
    let tests = vimu_io::sequence::list_sequences(data.join("test"))?;
    let test = tests
        .first()
        .context("the simulated suite has no test sequence")?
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

    let nav_runs = nav_stages(&mut st, &cfg, &test, &virtual_imu, geometry)?;
    // The report is always rebuilt: it is cheap, and a resumed run must show what is on disk.
    st.resume = false;
    st.stage("report", || {
        let files = vimu_paper::gather::RunFiles {
            run,
            test: &test,
            virtual_imu: &virtual_imu,
            eval_imu: &eval_imu,
            nav_runs: &nav_runs,
        };
        Ok(vimu_paper::gather::gather(&cfg, &files)?)
    })?;
    st.manifest.finish()?;
    println!("{}", std::fs::read_to_string(run.join("table3.md"))?);
    println!("{}", std::fs::read_to_string(run.join("table4.md"))?);
    println!("Report: {}", run.join("report.md").display());
    Ok(())
}

/// The configuration: `--config`, or the full or quick preset; with `--seed` and
/// `--finetune` applied.
fn load_config(a: &Args) -> Result<PaperConfig> {
    let mut cfg = match &a.config {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            PaperConfig::from_toml(&text, &p.display().to_string())?
        }
        None if a.full => PaperConfig::full(),
        None => PaperConfig::quick(),
    };
    if let Some(seed) = a.seed {
        cfg.seed = seed;
    }
    if let Some(d) = &a.finetune {
        let epochs = cfg.finetune.as_ref().map_or(10, |f| f.epochs);
        cfg.finetune = Some(vimu_paper::config::FinetuneConfig {
            data: d.clone(),
            epochs,
        });
    }
    Ok(cfg)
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

/// The run's manifest and stage markers, with the resolved configuration written beside.
fn start<'a>(run: &'a Path, cfg: &PaperConfig, seeds: &Seeds, resume: bool) -> Result<Stages<'a>> {
    let mut table = toml::Table::new();
    for (k, v) in [
        ("simulate", seeds.simulate),
        ("train", seeds.train),
        ("generate", seeds.generate),
    ] {
        table.insert(k.into(), toml::Value::Integer(v as i64));
    }
    let config_value = toml::Value::try_from(cfg).context("configuration")?;
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let st = Stages {
        manifest: Manifest::new(
            &run.join("manifest.toml"),
            command,
            versions(),
            config_value,
            table,
        ),
        run,
        resume,
    };
    write_atomic(&run.join("config.toml"), cfg.to_toml().as_bytes())?;
    Ok(st)
}

/// The `simulate` stage: the suite's training and test sequences.
fn simulate_stage(st: &mut Stages, cfg: &PaperConfig, data: &Path, seed: u64) -> Result<()> {
    let scale = cfg.data.scale.to_string();
    let test_scale = cfg.data.test_scale().to_string();
    let variants = cfg.data.variants.to_string();
    let seed_sim = seed.to_string();
    let thermal = cfg.data.thermal_scale.map(|f| f.to_string());
    st.stage("simulate", || {
        let mut argv = vec![
            "simulate",
            "--suite",
            &cfg.data.suite,
            "--scale",
            &scale,
            "--test-scale",
            &test_scale,
            "--variants",
            &variants,
            "--seed",
            &seed_sim,
            "--out",
            s(data),
        ];
        if let Some(f) = &thermal {
            argv.extend(["--thermal-scale", f.as_str()]);
        }
        vimu(&argv)
    })?;

    Ok(())
}

/// The `train` stage, and `finetune` where configured; returns the model to generate with.
fn train_stages(
    st: &mut Stages,
    cfg: &PaperConfig,
    data: &Path,
    model_cfg: &Path,
    seed: u64,
) -> Result<PathBuf> {
    let run = st.run;
    let pretrained = run.join("model");
    let seed_train = seed.to_string();
    st.stage("train", || {
        vimu(&[
            "train",
            "--data",
            s(data),
            "--config",
            s(model_cfg),
            "--out",
            s(&pretrained),
            "--seed",
            &seed_train,
        ])
    })?;
    let model = match &cfg.finetune {
        None => pretrained.clone(),
        Some(f) => {
            let tuned = run.join("model-finetuned");
            let epochs = f.epochs.to_string();
            st.stage("finetune", || {
                vimu(&[
                    "train",
                    "--data",
                    s(&f.data),
                    "--config",
                    s(model_cfg),
                    "--init",
                    s(&pretrained),
                    "--out",
                    s(&tuned),
                    "--epochs",
                    &epochs,
                    "--seed",
                    &seed_train,
                ])
            })?;
            tuned
        }
    };

    Ok(model)
}

/// One `nav` stage per solver and (IMU, stochastic model) pair; returns each run's key and
/// folder.
fn nav_stages(
    st: &mut Stages,
    cfg: &PaperConfig,
    test: &Path,
    virtual_imu: &Path,
    geometry: Geometry,
) -> Result<Vec<(String, PathBuf)>> {
    let nav_dir = st.run.join("nav");
    let mut nav_runs = Vec::new();
    for solver in &cfg.nav.solvers {
        for (imu, model_kind) in self::nav_runs(cfg.nav.uncalibrated_lowcost) {
            let key = format!("{imu}/{solver}/{model_kind}");
            let out = nav_dir.join(key.replace('/', "__"));
            let (imu_arg, told) = match imu {
                "virtual" => (s(virtual_imu).to_string(), virtual_geometry(geometry)),
                UNCALIBRATED => ("lowcost".to_string(), Some("reference")),
                _ => (imu.to_string(), None),
            };
            st.stage(&format!("nav {key}"), || {
                nav(
                    test,
                    &NavRun {
                        imu: &imu_arg,
                        geometry: told,
                        solver,
                        error_model: model_kind,
                        smoother_mode: &cfg.nav.smoother_mode,
                        constraints: &cfg.nav.constraints,
                        bias_model: cfg.nav.bias_model.as_deref(),
                    },
                    &out,
                )
            })?;
            nav_runs.push((key, out));
        }
    }
    Ok(nav_runs)
}
