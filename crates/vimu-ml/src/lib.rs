//! Training and generation without the rest of vimu: the `train` and `generate` commands
//! (the same code `vimu train` and `vimu generate` run), a throughput benchmark and a report of
//! the libtorch and CUDA device a process sees. Its binary, `vimu-ml`, links libtorch alone
//! (no MuJoCo, no Python/GTSAM), so that it can also be built against the libtorch of a GPU
//! node's PyTorch (the separate workspace in `gpu/`, README "On a GPU machine").

pub mod bench;
pub mod generate;
pub mod info;
pub mod train;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "vimu-ml",
    version,
    about = "vimu's training and generation alone (for GPU nodes): train, generate, bench, info"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Train the diffusion model (or a baseline) on paired sequences (= `vimu train`).
    Train(train::Args),
    /// Write the virtual IMU of a sequence with a trained model (= `vimu generate`).
    Generate(generate::Args),
    /// Training windows/s and generation speed on synthetic pairs, per network width.
    Bench(bench::Args),
    /// The libtorch this process runs with and the CUDA device it sees.
    Info(info::Args),
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Train(a) => train::run(a),
        Command::Generate(a) => generate::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Info(a) => info::run(a),
    }
}
