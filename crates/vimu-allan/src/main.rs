use clap::Parser;

/// Allan deviation, noise-term fit and sensor-profile export for a static recording: the
/// `vimu allan` command in a process of its own.
#[derive(Parser)]
#[command(name = "vimu-allan", version)]
struct Cli {
    #[command(flatten)]
    args: vimu_allan::cli::Args,
}

fn main() -> anyhow::Result<()> {
    vimu_core::exit_quietly_on_closed_pipe();
    vimu_allan::cli::run(Cli::parse().args)
}
