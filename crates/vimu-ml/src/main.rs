use clap::Parser;

fn main() -> anyhow::Result<()> {
    vimu_core::exit_quietly_on_closed_pipe();
    vimu_core::keep_freed_memory();
    vimu_ml::run(vimu_ml::Cli::parse().command)
}
