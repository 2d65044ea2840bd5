//! `vimu experiment airborne`: the paper's Fig. 7 (`vimu_paper::airborne`); `vimu experiment
//! real`: the study on real pairs (`vimu_real`).

use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Subcommand)]
pub enum Experiment {
    /// Airborne LiDAR mapping with raw, virtual and reference IMU data (the paper's Fig. 7).
    Airborne(AirborneArgs),
    /// The paper's experiment on real low-cost / reference pairs: leave-one-recording-out
    /// folds, classical baselines, learned models, Table III and open-loop strapdown errors.
    Real(RealArgs),
}

#[derive(clap::Args)]
pub struct RealArgs {
    /// Paired sequence folders, vimu pair configurations, or the recordings of a known data
    /// set (FusionPortableV2 ICM-20948/STIM300 or WID car DOT/MRU-P files), e.g.
    /// ../shared/data/real/wid-car.
    #[arg(long)]
    data: PathBuf,
    #[arg(long, default_value = "runs/real")]
    out: PathBuf,
    /// Small models, one seed, windows every 2 s: within twenty minutes per data set on 2 cores.
    #[arg(long)]
    quick: bool,
    /// The classical methods only.
    #[arg(long)]
    no_learned: bool,
    /// Seeds of the learned models, e.g. 1,2,3 (default: the preset's).
    #[arg(long, value_delimiter = ',')]
    seeds: Option<Vec<u64>>,
    /// Training epochs of the learned models (default: the preset's).
    #[arg(long)]
    epochs: Option<usize>,
    /// A trained run to fine-tune in every fold beside training from scratch (the paper's
    /// route), e.g. `vimu paper`'s RUN/model, pre-trained on simulated pairs.
    #[arg(long, value_name = "RUN")]
    pretrained: Option<PathBuf>,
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
        Experiment::Airborne(a) => {
            let opts = super::paper::options(a.out, a.resume);
            let job = vimu_paper::airborne::Airborne {
                model: a.model,
                scenario: super::builtin(&a.scenario),
                seed: a.seed,
                keep_lowcost: a.keep_lowcost,
            };
            vimu_paper::airborne::run(&job, &opts)?;
            println!("{}", std::fs::read_to_string(opts.out.join("airborne.md"))?);
            println!("Report: {}", opts.out.join("report.md").display());
            Ok(())
        }
        Experiment::Real(a) => {
            let mut opt = if a.quick {
                vimu_real::StudyOptions::quick()
            } else {
                vimu_real::StudyOptions::default()
            };
            opt.learned = !a.no_learned;
            if let Some(s) = a.seeds {
                opt.seeds = s;
            }
            if let Some(e) = a.epochs {
                opt.epochs = e;
            }
            opt.pretrained = a.pretrained;
            vimu_real::run(&a.data, &a.out, &opt)?;
            println!("{}", std::fs::read_to_string(a.out.join("report.md"))?);
            Ok(())
        }
    }
}
