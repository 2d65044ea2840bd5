//! A small model overfits a few windows to near-zero loss, and its samples then match the
//! reference windows closely.

// Tests index per-axis arrays by channel and build configs field by field, which reads
// closer to the configuration files than struct-update syntax.
#![allow(clippy::needless_range_loop, clippy::field_reassign_with_default)]

mod common;

use rand::SeedableRng;
use vimu_model::config::{Method, Sampler};
use vimu_model::data::PairedSequence;
use vimu_model::{Generator, TrainData, TrainOptions, synthetic, train};

fn overfit(method: Method, sampler: Sampler) -> (f64, f64, f64) {
    let dir = common::scratch(&format!("overfit-{method:?}-{sampler:?}"));
    // 4 windows of 32 samples.
    let mut spec = common::spec(0.64);
    spec.mount_vibration = 1.0;
    synthetic::write_sequence(&dir.join("data/train/a"), "a", &spec, 5).unwrap();
    let data = TrainData::load(&dir.join("data")).unwrap();
    let mut cfg = common::tiny();
    cfg.method = method;
    cfg.data.stride = 32;
    cfg.data.bias_offset = false;
    cfg.train.batch = 4;
    cfg.train.epochs = 500;
    cfg.train.warmup_steps = 20;
    cfg.train.weight_decay = 0.0;
    cfg.train.ema_decay = 0.99;
    cfg.loss.warmup_epochs = 10_000;
    cfg.sample.sampler = sampler;
    cfg.sample.steps = 25;
    cfg.sample.samples = 4;
    let s = train(&cfg, &data, &TrainOptions::new(dir.join("run"))).unwrap();
    let h = &s.checkpoint.state.history;
    let last: f64 = h[h.len() - 20..].iter().map(|r| r.simple).sum::<f64>() / 20.0;
    let first = h[0].simple;

    let g = Generator::load(&dir.join("run"), tch::Device::Cpu, true).unwrap();
    let p = PairedSequence::load(&dir.join("data/train/a")).unwrap();
    let wins: Vec<&[[f64; 6]]> = (0..4).map(|k| &p.cond[32 * k..32 * k + 32]).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let out = g.generate_windows(&wins, &cfg.sample, &mut rng).unwrap();
    // Error of the samples and of the raw condition against the reference, in units of
    // each channel's normalization std (so gyro and accel weigh alike).
    let (mut e_gen, mut e_raw) = (Vec::new(), Vec::new());
    for (k, o) in out.iter().enumerate() {
        for (j, r) in o.iter().enumerate() {
            let tgt = p.target[32 * k + j];
            let raw = p.cond[32 * k + j];
            for c in 0..6 {
                e_gen.push((r[c] - tgt[c]) / g.norm().std[c]);
                e_raw.push((raw[c] - tgt[c]) / g.norm().std[c]);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!(
        "{method:?} {sampler:?}: loss {first:.4} -> {last:.5}; rms gen {:.4} raw {:.4}",
        common::rms(&e_gen),
        common::rms(&e_raw)
    );
    (last / first, common::rms(&e_gen), common::rms(&e_raw))
}

#[test]
fn diffusion_overfits_a_few_windows_and_its_samples_match_the_reference() {
    let (ratio, gen_, raw) = overfit(Method::Diffusion, Sampler::Ddim);
    assert!(ratio < 0.05, "loss fell only to {ratio} of its start");
    assert!(gen_ < 0.25 * raw, "sample error {gen_} vs raw {raw}");
}

#[test]
fn deterministic_baseline_overfits_to_near_zero() {
    let (ratio, gen_, raw) = overfit(Method::Deterministic, Sampler::Ddim);
    assert!(ratio < 0.02, "loss fell only to {ratio} of its start");
    assert!(gen_ < 0.15 * raw, "output error {gen_} vs raw {raw}");
}
