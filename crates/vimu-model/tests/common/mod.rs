#![allow(dead_code)]
// Tests index per-axis arrays by channel and build configs field by field, which reads
// closer to the configuration files than struct-update syntax.
#![allow(clippy::needless_range_loop, clippy::field_reassign_with_default)]

use std::path::{Path, PathBuf};

use vimu_model::config::{Config, NetConfig};
use vimu_model::synthetic::SynthSpec;

pub fn profiles() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/profiles")
}

/// A fresh scratch folder under the system temp dir, unique per test and process.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vimu-model-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn spec(seconds: f64) -> SynthSpec {
    SynthSpec::paper_pair(&profiles(), seconds).unwrap()
}

/// A tiny model for tests: C = 8, L = 32, T = 100.
pub fn tiny() -> Config {
    let mut c = Config::default();
    c.net = NetConfig {
        predicts: Default::default(),
        channels: 8,
        heads: 2,
        depth: 1,
        kernel: 3,
    };
    // T = 100 with the β range scaled by 1000/T, so that ᾱ_T ≈ 4.5e-5 as with the
    // paper's T = 1000 and [1e-4, 0.02].
    c.schedule.steps = 100;
    c.schedule.beta_min = 1e-3;
    c.schedule.beta_max = 0.2;
    c.data.window = 32;
    c.data.stride = 16;
    c.train.batch = 16;
    c.train.epochs = 4;
    c.train.warmup_steps = 10;
    c.train.lr = 3e-3;
    c.train.threads = 2;
    c.sample.steps = 20;
    c.sample.overlap = 16;
    c.sample.batch = 32;
    c.validate().unwrap();
    c
}

pub fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}
