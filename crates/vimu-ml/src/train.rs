//! `vimu train`: trains the diffusion model (or a baseline) on a data set of paired sequences.

use std::path::PathBuf;

use anyhow::{Context, Result};
use vimu_model::config::{Config, Method, parse_device};
use vimu_model::{TrainData, TrainOptions};

#[derive(clap::Args)]
pub struct Args {
    /// Data set folder with `train/` and optionally `val/` sequence folders.
    #[arg(long)]
    data: PathBuf,
    /// Run configuration (TOML); every key has a default.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Run folder for the checkpoint.
    #[arg(long)]
    out: PathBuf,
    /// diffusion, deterministic or lowpass (overrides the configuration).
    #[arg(long)]
    method: Option<Method>,
    /// Continue the run in --out from its last checkpoint (its stored configuration is used).
    #[arg(long)]
    resume: bool,
    /// Start from the weights of another run (fine-tuning).
    #[arg(long)]
    init: Option<PathBuf>,
    /// With --init: fit the normalization, σ_b0 and physics scales to the new data instead of
    /// keeping the initial run's (for a sensor whose errors are on another scale).
    #[arg(long, requires = "init")]
    refit_norm: bool,
    /// cpu, cuda or auto.
    #[arg(long, default_value = "auto")]
    device: String,
    /// CPU threads of libtorch (overrides train.threads).
    #[arg(long)]
    threads: Option<i32>,
    /// Epochs (overrides train.epochs).
    #[arg(long)]
    epochs: Option<usize>,
    /// Seed (overrides train.seed).
    #[arg(long)]
    seed: Option<u64>,
    /// Stop after this epoch (the run can be continued with --resume).
    #[arg(long)]
    stop_after_epoch: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

pub fn run(a: Args) -> Result<()> {
    if a.resume && a.init.is_some() {
        anyhow::bail!("--resume and --init exclude each other");
    }
    let mut cfg = match &a.config {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    };
    if let Some(m) = a.method {
        cfg.method = m;
    }
    if let Some(t) = a.threads {
        cfg.train.threads = t;
    }
    if let Some(e) = a.epochs {
        cfg.train.epochs = e;
    }
    if let Some(s) = a.seed {
        cfg.train.seed = s;
    }
    cfg.validate()?;
    // A resumed run keeps the geometry its checkpoint was trained with.
    let geometry = if a.resume {
        vimu_model::Checkpoint::read(&a.out)?.config.data.geometry
    } else {
        cfg.data.geometry
    };
    let data = TrainData::load_as(&a.data, geometry)
        .with_context(|| format!("reading data set {}", a.data.display()))?;
    if data.any_interpolated() {
        eprintln!(
            "note: reference stamps differ from the low-cost stamps in some sequences; the reference was linearly interpolated onto the low-cost stamps"
        );
    }
    if data.train.iter().chain(&data.val).any(|s| s.moved) {
        eprintln!(
            "note: the IMUs differ in mounting or lever arm; the reference was moved into the low-cost IMU's axes and site (the virtual IMU keeps the low-cost geometry)"
        );
    }
    if geometry == vimu_model::config::Geometry::AsRecorded {
        eprintln!(
            "note: [data] geometry = \"as_recorded\": the target is the reference as recorded, in its own axes and at its own site; navigate the virtual IMU with the reference's mounting and lever arm (vimu nav --geometry reference)"
        );
    }
    let n: usize = data.train.iter().map(|s| s.len()).sum();
    eprintln!(
        "{} training sequences ({n} samples), {} validation sequences",
        data.train.len(),
        data.val.len()
    );
    let opts = TrainOptions {
        out: a.out.clone(),
        resume: a.resume,
        init: a.init.clone(),
        refit_norm: a.refit_norm,
        device: parse_device(&a.device)?,
        stop_after_epoch: a.stop_after_epoch,
        progress: !a.quiet,
    };
    let s = vimu_model::train(&cfg, &data, &opts)
        .with_context(|| format!("training into {}", a.out.display()))?;
    let ck = &s.checkpoint;
    if let Some(w) = ck.lowpass_widths {
        println!("low-pass widths (samples) per axis: {w:?}");
    }
    if let Some(h) = ck.state.history.last() {
        println!(
            "epoch {}: loss {:.5} (simple {:.5}), val {}, {:.0} windows/s",
            h.epoch,
            h.loss,
            h.simple,
            h.val.map_or("-".into(), |v| format!("{v:.5}")),
            h.windows_per_s
        );
    }
    println!(
        "{} parameters, {} windows in {:.1} s; checkpoint in {}",
        ck.parameters,
        s.windows,
        s.seconds,
        a.out.display()
    );
    Ok(())
}
