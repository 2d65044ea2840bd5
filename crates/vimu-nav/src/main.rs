use clap::{Parser, Subcommand};

/// GNSS/INS navigation (EKF, RTS, GTSAM smoother) of a sequence or a recording, and the
/// evaluation of solutions: `vimu nav` and `vimu eval nav` in a process without libtorch or
/// MuJoCo.
#[derive(Parser)]
#[command(name = "vimu-nav", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Navigate a sequence or a recording (`vimu nav`).
    Nav(vimu_nav::cli::Args),
    /// Solutions against a truth: Table IV (`vimu eval nav`).
    Eval(vimu_nav::cli::EvalArgs),
}

fn main() -> anyhow::Result<()> {
    vimu_core::exit_quietly_on_closed_pipe();
    match Cli::parse().command {
        // Relative to the working directory, as the checkout's folder is laid out.
        Command::Nav(a) => vimu_nav::cli::run(a, std::path::Path::new("scenarios/profiles")),
        Command::Eval(a) => vimu_nav::cli::run_eval(a),
    }
}
