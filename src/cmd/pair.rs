//! `vimu pair`: a low-cost / reference pair from two recordings, as a sequence folder.

use anyhow::{Result, bail};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The pair's configuration (`--print-config` shows every key).
    #[arg(long, required_unless_present = "print_config")]
    config: Option<PathBuf>,
    /// The sequence folder to write (meta.toml, imu_lowcost.csv, imu_reference.csv, gnss.csv,
    /// pair.toml, report.md, pair.png and pair.svg).
    #[arg(long, required_unless_present = "print_config")]
    out: Option<PathBuf>,
    /// Print the configuration format (every key, its unit and default) and exit.
    #[arg(long)]
    print_config: bool,
}

pub fn run(a: Args) -> Result<()> {
    if a.print_config {
        print!("{}", vimu_pair::SCHEMA);
        return Ok(());
    }
    let (Some(config), Some(out)) = (a.config, a.out) else {
        bail!("vimu pair needs --config FILE and --out DIR");
    };
    let cfg = vimu_pair::PairConfig::load(&config)?;
    let s = vimu_pair::build(&cfg, &out)?;
    print!("{}", std::fs::read_to_string(s.folder.join("report.md"))?);
    Ok(())
}
