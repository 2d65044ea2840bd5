//! `vimu-ml bench`: training throughput (windows/s) per network width and generation speed
//! (a multiple of real time) per DDIM step count, on synthetic i300 / ISA-100C pairs made on
//! the spot, so that the same command measures a CPU and a GPU node on the same input.
//! docs/benchmarks.md records its figures.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use serde::Serialize;
use vimu_model::config::{Sampler, parse_device};
use vimu_model::synthetic::{SynthSpec, write_dataset};
use vimu_model::{Config, Generator, TrainData, TrainOptions, generate, train};

#[derive(clap::Args)]
pub struct Args {
    /// Scratch folder for the synthetic data and the runs.
    #[arg(long)]
    out: PathBuf,
    /// Folder of the sensor profiles (the checkout's `scenarios/profiles`).
    #[arg(long, default_value = "scenarios/profiles")]
    profiles: PathBuf,
    /// Network widths C to train (16: the quick preset, 32: the default, 64: the full preset).
    #[arg(long, value_delimiter = ',', default_value = "16,32,64")]
    channels: Vec<i64>,
    /// Epochs per width; each is reported (the first includes warm-up).
    #[arg(long, default_value_t = 2)]
    epochs: usize,
    /// Training windows per epoch (at most what the synthetic data hold: 474 with the default
    /// two 60 s sequences, about 8 per second of data).
    #[arg(long, default_value_t = 640)]
    windows: usize,
    /// Windows per training step (default: the configuration's).
    #[arg(long)]
    batch: Option<usize>,
    /// Synthetic training sequences, and the length of each and of the test sequence, s.
    #[arg(long, default_value_t = 2)]
    sequences: usize,
    #[arg(long, default_value_t = 60.0)]
    seconds: f64,
    /// DDIM step counts to time generation with, per width, comma-separated (empty: no
    /// generation).
    #[arg(long, default_value = "20,50", value_parser = ddim_steps)]
    ddim_steps: DdimSteps,
    /// cpu, cuda or auto.
    #[arg(long, default_value = "auto")]
    device: String,
    /// CPU threads of libtorch (default: the configuration's).
    #[arg(long)]
    threads: Option<i32>,
    /// Also write the figures as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// One value rather than clap's list, so that `--ddim-steps ""` can mean none.
#[derive(Clone, Debug, PartialEq)]
struct DdimSteps(Vec<usize>);

fn ddim_steps(s: &str) -> Result<DdimSteps, String> {
    s.split(',')
        .map(str::trim)
        .filter(|v| !v.is_empty())
        .map(|v| match v.parse::<usize>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(format!("{v:?} is not a positive step count")),
        })
        .collect::<Result<_, _>>()
        .map(DdimSteps)
}

#[derive(Serialize)]
struct TrainRow {
    channels: i64,
    parameters: i64,
    batch: usize,
    epoch: usize,
    windows: usize,
    windows_per_s: f64,
}

#[derive(Serialize)]
struct GenerateRow {
    channels: i64,
    ddim_steps: usize,
    samples: usize,
    data_seconds: f64,
    seconds: f64,
    real_time: f64,
}

#[derive(Serialize)]
struct Report {
    device: String,
    threads: i32,
    libtorch: Option<String>,
    train: Vec<TrainRow>,
    generate: Vec<GenerateRow>,
}

pub fn run(a: Args) -> Result<()> {
    if a.channels.is_empty() || a.channels.iter().any(|&c| c < 4 || c % 4 != 0) {
        bail!("--channels: each width must be a multiple of 4, at least 4");
    }
    if a.epochs == 0 || a.windows == 0 || a.sequences == 0 || a.seconds.is_nan() || a.seconds < 2.0 {
        bail!("--epochs, --windows and --sequences must be at least 1 and --seconds at least 2");
    }
    if !a.profiles.join("hguide-i300.toml").exists() {
        bail!(
            "--profiles {}: no hguide-i300.toml there (run from the checkout's root, or name its scenarios/profiles)",
            a.profiles.display()
        );
    }
    let device = parse_device(&a.device)?;
    let threads = a.threads.unwrap_or(Config::default().train.threads);
    vimu_model::set_threads(threads);
    let data_dir = a.out.join("data");
    let spec = SynthSpec::paper_pair(&a.profiles, a.seconds)?;
    write_dataset(&data_dir, &spec, a.sequences, 0, 1, 3)
        .with_context(|| format!("writing synthetic pairs to {}", data_dir.display()))?;
    let data = TrainData::load(&data_dir)?;
    let test = data_dir.join("test/test_00");
    let mut report = Report {
        device: format!("{device:?}"),
        threads,
        libtorch: vimu_model::cuda::libtorch_version(),
        train: Vec::new(),
        generate: Vec::new(),
    };
    for &c in &a.channels {
        let mut cfg = Config::default();
        cfg.net.channels = c;
        cfg.train.epochs = a.epochs;
        cfg.train.max_windows_per_epoch = a.windows;
        cfg.train.threads = threads;
        if let Some(b) = a.batch {
            cfg.train.batch = b;
        }
        cfg.validate()?;
        let run_dir = a.out.join(format!("run-c{c}"));
        let mut opts = TrainOptions::new(&run_dir);
        opts.device = device;
        let s = train(&cfg, &data, &opts)?;
        let per_epoch = s.windows / a.epochs;
        if per_epoch < a.windows {
            eprintln!(
                "note: the synthetic data hold {per_epoch} training windows, fewer than --windows {}: raise --seconds or --sequences",
                a.windows
            );
        }
        for h in &s.checkpoint.state.history {
            println!(
                "train C = {c} ({} parameters, batch {}), epoch {}: {per_epoch} windows, {:.1} windows/s",
                s.checkpoint.parameters, cfg.train.batch, h.epoch, h.windows_per_s
            );
            report.train.push(TrainRow {
                channels: c,
                parameters: s.checkpoint.parameters,
                batch: cfg.train.batch,
                epoch: h.epoch,
                windows: per_epoch,
                windows_per_s: h.windows_per_s,
            });
        }
        let g = Generator::load(&run_dir, device, true)?;
        for &steps in &a.ddim_steps.0 {
            let mut sc = cfg.sample.clone();
            sc.sampler = Sampler::Ddim;
            sc.steps = steps;
            let r = generate(&g, &test, &a.out.join("virtual.csv"), &sc, false)?;
            let secs = r.samples as f64 * g.ckpt.dt;
            let row = GenerateRow {
                channels: c,
                ddim_steps: steps,
                samples: sc.samples,
                data_seconds: secs,
                seconds: r.seconds,
                real_time: secs / r.seconds.max(1e-9),
            };
            println!(
                "generate C = {c}, DDIM-{steps}, S = {}: {:.0} s of data in {:.2} s = {:.1}x real time",
                row.samples, row.data_seconds, row.seconds, row.real_time
            );
            report.generate.push(row);
        }
    }
    if let Some(p) = &a.json {
        std::fs::write(p, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ddim_steps_parse_lists_and_none() {
        assert_eq!(ddim_steps("20,50"), Ok(DdimSteps(vec![20, 50])));
        assert_eq!(ddim_steps(" 8 "), Ok(DdimSteps(vec![8])));
        assert_eq!(ddim_steps(""), Ok(DdimSteps(vec![])));
        let e = ddim_steps("20,x").unwrap_err();
        assert!(e.contains("\"x\""), "{e}");
        assert!(ddim_steps("0").is_err());
    }
}
