//! `vimu paper`: the paper's experiment from one configuration (`vimu_paper::run`).

use anyhow::{Context, Result};
use std::path::PathBuf;
use vimu_paper::config::PaperConfig;
use vimu_paper::stages::RunOptions;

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

pub fn run(a: Args) -> Result<()> {
    let cfg = load_config(&a)?;
    if a.print_config {
        print!("{}", cfg.to_toml());
        return Ok(());
    }
    if a.print_model_config {
        print!("{}", cfg.model.to_toml());
        return Ok(());
    }
    let opts = options(a.out, a.resume);
    vimu_paper::run::run(&cfg, &opts)?;
    println!("{}", std::fs::read_to_string(opts.out.join("table3.md"))?);
    println!("{}", std::fs::read_to_string(opts.out.join("table4.md"))?);
    println!("Report: {}", opts.out.join("report.md").display());
    Ok(())
}

/// A run into `out` with this program's command line and resources.
pub(crate) fn options(out: PathBuf, resume: bool) -> RunOptions {
    RunOptions {
        out,
        resume,
        scenarios: super::builtin(std::path::Path::new("scenarios")),
        command: std::env::args().collect::<Vec<_>>().join(" "),
    }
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
