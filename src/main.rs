//! The `vimu` command-line program: argument parsing and wiring only.

use anyhow::Result;
use clap::{Parser, Subcommand};

mod cmd;

#[derive(Parser)]
#[command(
    name = "vimu",
    version,
    about = "Virtual high-grade IMU data from low-cost MEMS IMUs"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Allan deviation, noise-term fit and sensor-profile export for a static recording.
    Allan(vimu_allan::cli::Args),
    /// Convert an IMU file between formats (vimu, text, kf-gins, imr, npy), validating it.
    Convert(cmd::convert::Args),
    /// Smoke pipeline that touches every native piece: MuJoCo, libtorch, GTSAM.
    Demo(cmd::demo::Args),
    /// A low-cost / reference IMU pair from two recordings: time offset, clock rate, rotation and lever arm estimated, a sequence folder written.
    Pair(cmd::pair::Args),
    /// Simulate sequences (MuJoCo car or multirotor, paired IMUs, GNSS, truth) from a scenario or a suite.
    Simulate(cmd::simulate::Args),
    /// Train the diffusion model (or a baseline) on paired sequences.
    Train(vimu_ml::train::Args),
    /// Write the virtual IMU of a sequence with a trained model.
    Generate(vimu_ml::generate::Args),
    /// Evaluate virtual IMU data (`eval imu`) or navigation (`eval nav`).
    Eval(cmd::eval::Args),
    /// GNSS/INS navigation (EKF, RTS, GTSAM smoother) of a sequence or a recording.
    Nav(vimu_nav::cli::Args),
    /// The paper's experiment end to end: simulate, train, generate, evaluate, report.
    Paper(cmd::paper::Args),
    /// Further experiments of the paper: `airborne` (LiDAR mapping, Fig. 7).
    #[command(subcommand)]
    Experiment(cmd::experiment::Experiment),
    /// LiDAR georeferencing with navigation solutions; point-cloud thickness on known planes.
    Survey(cmd::survey::Args),
}

fn main() -> Result<()> {
    vimu_core::exit_quietly_on_closed_pipe();
    vimu_core::keep_freed_memory();
    dispatch(Cli::parse().command)
}

fn dispatch(command: Command) -> Result<()> {
    match command {
        Command::Allan(a) => vimu_allan::cli::run(a),
        Command::Convert(a) => cmd::convert::run(a),
        Command::Demo(a) => cmd::demo::run(a),
        Command::Pair(a) => cmd::pair::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Train(a) => vimu_ml::train::run(a),
        Command::Generate(a) => vimu_ml::generate::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::Nav(a) => vimu_nav::cli::run(a, &cmd::profiles_dir()),
        Command::Paper(a) => cmd::paper::run(a),
        Command::Survey(a) => cmd::survey::run(a),
        Command::Experiment(e) => cmd::experiment::run(e),
    }
}
