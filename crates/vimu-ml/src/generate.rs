//! `vimu generate`: writes the virtual IMU of a sequence (a drop-in for its low-cost IMU file).

use std::path::PathBuf;

use anyhow::{Context, Result};
use vimu_model::config::{Sampler, parse_device};
use vimu_model::{Generator, generate};

#[derive(clap::Args)]
pub struct Args {
    /// Run folder written by `vimu train`.
    #[arg(long)]
    model: PathBuf,
    /// Sequence folder whose low-cost IMU is the input.
    #[arg(long)]
    sequence: PathBuf,
    /// Output IMU file (the input's format and stamps).
    #[arg(long)]
    out: PathBuf,
    /// ddpm (all T steps) or ddim (overrides sample.sampler).
    #[arg(long)]
    sampler: Option<Sampler>,
    /// DDIM steps.
    #[arg(long)]
    steps: Option<usize>,
    /// Samples averaged per window.
    #[arg(long)]
    samples: Option<usize>,
    /// Keep the low-cost signal's averages over this many seconds (0 = off; see docs/model.md).
    #[arg(long)]
    keep_lowcost: Option<f64>,
    /// Leave out the run's slow-error model (where it has one).
    #[arg(long)]
    no_slow: bool,
    /// Leave out the fast correction (the diffusion model): the virtual IMU is the low-cost
    /// one minus the slow model's estimate.
    #[arg(long)]
    no_fast: bool,
    /// Overlap of consecutive windows, samples.
    #[arg(long)]
    overlap: Option<usize>,
    /// Windows per forward pass.
    #[arg(long)]
    batch: Option<usize>,
    #[arg(long)]
    seed: Option<u64>,
    /// Use the raw weights instead of their EMA.
    #[arg(long)]
    raw_weights: bool,
    /// cpu, cuda or auto.
    #[arg(long, default_value = "auto")]
    device: String,
    /// CPU threads of libtorch.
    #[arg(long)]
    threads: Option<i32>,
    #[arg(long)]
    quiet: bool,
}

pub fn run(a: Args) -> Result<()> {
    let g = Generator::load(&a.model, parse_device(&a.device)?, !a.raw_weights)
        .with_context(|| format!("loading {}", a.model.display()))?;
    let mut cfg = g.ckpt.config.sample.clone();
    if let Some(s) = a.sampler {
        cfg.sampler = s;
    }
    if let Some(s) = a.steps {
        cfg.steps = s;
    }
    if let Some(s) = a.samples {
        cfg.samples = s;
    }
    if let Some(s) = a.keep_lowcost {
        cfg.keep_lowcost_s = s;
    }
    cfg.slow &= !a.no_slow;
    cfg.fast &= !a.no_fast;
    if let Some(s) = a.overlap {
        cfg.overlap = s;
    }
    if let Some(s) = a.batch {
        cfg.batch = s;
    }
    if let Some(s) = a.seed {
        cfg.seed = s;
    }
    let mut check = g.ckpt.config.clone();
    check.sample = cfg.clone();
    check.validate()?;
    vimu_model::set_threads(a.threads.unwrap_or(g.ckpt.config.train.threads));
    let s = generate(&g, &a.sequence, &a.out, &cfg, !a.quiet)
        .with_context(|| format!("generating from {}", a.sequence.display()))?;
    let dur = s.samples as f64 * g.ckpt.dt;
    println!(
        "{} samples ({} windows) in {:.1} s ({:.1}x real time); wrote {}",
        s.samples,
        s.windows,
        s.seconds,
        dur / s.seconds.max(1e-9),
        s.out.display()
    );
    Ok(())
}
