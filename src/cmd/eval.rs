//! `vimu eval`: evaluation commands. `eval imu` compares virtual IMU data with the reference;
//! `eval nav` (navigation) belongs beside it in [`What`].

use std::path::PathBuf;

use anyhow::{Context, Result};

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
pub enum What {
    /// Per-axis RMSE of raw and virtual IMU against the reference (Table III), window and
    /// Allan plots.
    Imu(ImuArgs),
    /// Navigation solutions against a truth: Table IV (RMS, MAX, CEP95, improvements), error
    /// and CDF plots.
    Nav(vimu_nav::cli::EvalArgs),
}

#[derive(clap::Args)]
pub struct ImuArgs {
    /// Sequence folder with the low-cost and the reference IMU.
    #[arg(long)]
    sequence: PathBuf,
    /// Virtual IMU file written by `vimu generate`.
    #[arg(long = "virtual")]
    virtual_file: PathBuf,
    /// Output folder: imu_rmse.json, imu_rmse.md, errors_1s.csv, window and allan figures (PNG, SVG).
    #[arg(long)]
    out: PathBuf,
    /// Start of the plotted window, s from the first sample (default: the middle).
    #[arg(long)]
    window_start: Option<f64>,
    /// Length of the plotted window, s.
    #[arg(long, default_value_t = 0.2)]
    window_length: f64,
    /// Where the reference is seen from, as the model was trained (`[data] geometry`):
    /// lowcost (moved into the low-cost IMU's axes and site) or as-recorded.
    #[arg(long, default_value = "lowcost")]
    geometry: vimu_model::config::Geometry,
}

pub fn run(a: Args) -> Result<()> {
    match a.what {
        What::Imu(a) => run_imu(a),
        What::Nav(a) => vimu_nav::cli::run_eval(a),
    }
}

fn run_imu(a: ImuArgs) -> Result<()> {
    let r = vimu_model::eval::eval_imu(
        &a.sequence,
        &a.virtual_file,
        &a.out,
        a.geometry,
        a.window_start,
        a.window_length,
    )
    .with_context(|| format!("evaluating {}", a.virtual_file.display()))?;
    println!("{} samples\n{}", r.samples, vimu_model::eval::markdown(&r.table));
    println!("wrote {}", a.out.display());
    Ok(())
}
