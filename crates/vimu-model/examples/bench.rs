//! Throughput on this machine: training windows/s for C = 16 (quick preset), 64 (full preset)
//! and 32 (the default), and generation speed of the default model as a multiple of real time
//! (default DDIM-50 sampler, 2 threads).
//!
//! `cargo run --release -p vimu-model --example bench -- OUT`

use std::path::PathBuf;

use vimu_model::synthetic::{SynthSpec, write_dataset};
use vimu_model::{Config, Generator, TrainData, TrainOptions, generate, train};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(std::env::args().nth(1).ok_or("usage: bench OUT")?);
    let profiles = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/profiles");
    write_dataset(
        &out.join("data"),
        &SynthSpec::paper_pair(&profiles, 60.0)?,
        2,
        0,
        1,
        3,
    )?;
    let data = TrainData::load(&out.join("data"))?;
    // The quick preset's width, the default, and the full preset's (vimu-paper).
    for c in [16, 64, 32] {
        let mut cfg = Config::default();
        cfg.net.channels = c;
        cfg.train.epochs = 2;
        cfg.train.max_windows_per_epoch = 640;
        let s = train(&cfg, &data, &TrainOptions::new(out.join("run")))?;
        for h in &s.checkpoint.state.history {
            println!(
                "C = {c}, {} parameters: train epoch {}: {:.1} windows/s",
                s.checkpoint.parameters, h.epoch, h.windows_per_s
            );
        }
    }
    let cfg = Config::default();
    let g = Generator::load(&out.join("run"), tch::Device::Cpu, true)?;
    let seq = out.join("data/test/test_00");
    let r = generate(&g, &seq, &out.join("virtual.csv"), &cfg.sample, false)?;
    let secs = r.samples as f64 * g.ckpt.dt;
    println!(
        "generate DDIM-{} S={}: {} samples ({:.0} s of data) in {:.2} s = {:.2}x real time",
        cfg.sample.steps,
        cfg.sample.samples,
        r.samples,
        secs,
        r.seconds,
        secs / r.seconds
    );
    Ok(())
}
