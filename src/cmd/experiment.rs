//! `vimu experiment airborne`: the paper's Fig. 7 (`vimu_paper::airborne`).

use anyhow::Result;
use std::path::PathBuf;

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
    }
}
