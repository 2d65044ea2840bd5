//! Checkpoints round-trip bit for bit, and an interrupted run resumes to the same result as
//! an uninterrupted one with the same seed.

// Tests index per-axis arrays by channel and build configs field by field, which reads
// closer to the configuration files than struct-update syntax.
#![allow(clippy::needless_range_loop, clippy::field_reassign_with_default)]

mod common;

use vimu_model::checkpoint::{self, Checkpoint};
use vimu_model::optim::save_vars;
use vimu_model::train::Nets;
use vimu_model::{TrainData, TrainOptions, synthetic, train};

fn data(dir: &std::path::Path) -> TrainData {
    let spec = common::spec(1.6);
    synthetic::write_dataset(&dir.join("data"), &spec, 2, 1, 0, 11).unwrap();
    TrainData::load(&dir.join("data")).unwrap()
}

fn bytes(p: std::path::PathBuf) -> Vec<u8> {
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn interrupted_run_resumes_to_the_same_weights_and_state() {
    let dir = common::scratch("resume");
    let d = data(&dir);
    let mut cfg = common::tiny();
    cfg.train.epochs = 4;
    // Physics losses switch on in epoch 3, after the interruption.
    cfg.loss.warmup_epochs = 2;
    let whole = train(&cfg, &d, &TrainOptions::new(dir.join("whole"))).unwrap();

    let mut first = TrainOptions::new(dir.join("split"));
    first.stop_after_epoch = Some(2);
    let part = train(&cfg, &d, &first).unwrap();
    assert_eq!(part.checkpoint.state.epoch, 2);
    let mut again = TrainOptions::new(dir.join("split"));
    again.resume = true;
    let rest = train(&cfg, &d, &again).unwrap();

    for f in [checkpoint::MODEL, checkpoint::EMA, checkpoint::OPTIM] {
        assert!(
            bytes(dir.join("whole").join(f)) == bytes(dir.join("split").join(f)),
            "{f} differs between the whole and the resumed run"
        );
    }
    let (a, b) = (&whole.checkpoint.state, &rest.checkpoint.state);
    assert_eq!((a.epoch, a.step, &a.rng), (b.epoch, b.step, &b.rng));
    for (x, y) in a.history.iter().zip(&b.history) {
        assert_eq!(
            (x.loss, x.simple, x.smooth, x.integral, x.val),
            (y.loss, y.simple, y.smooth, y.integral, y.val)
        );
    }
    assert!(
        a.history[3].smooth > 0.0 && a.history[1].smooth == 0.0,
        "physics losses after warm-up only"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn checkpoint_round_trips_bit_for_bit() {
    let dir = common::scratch("roundtrip");
    let d = data(&dir);
    let mut cfg = common::tiny();
    cfg.train.epochs = 1;
    train(&cfg, &d, &TrainOptions::new(dir.join("run"))).unwrap();
    let run = dir.join("run");
    let ck = Checkpoint::read(&run).unwrap();
    // JSON: read then written again gives the same text (f64 values survive exactly).
    assert_eq!(
        ck.to_json(),
        std::fs::read_to_string(run.join(checkpoint::META)).unwrap()
    );
    // Weights: loaded into fresh networks and saved again give the same bytes.
    let mut nets = Nets::new(&ck.config, tch::Device::Cpu).unwrap();
    checkpoint::load_vars(&mut nets.vs, &run.join(checkpoint::MODEL)).unwrap();
    checkpoint::load_vars(&mut nets.ema_vs, &run.join(checkpoint::EMA)).unwrap();
    save_vars(&nets.vs, &dir.join("again.safetensors")).unwrap();
    save_vars(&nets.ema_vs, &dir.join("again_ema.safetensors")).unwrap();
    assert!(bytes(run.join(checkpoint::MODEL)) == bytes(dir.join("again.safetensors")));
    assert!(bytes(run.join(checkpoint::EMA)) == bytes(dir.join("again_ema.safetensors")));
    // And they differ from a fresh initialization (the check can fail).
    let fresh = Nets::new(&ck.config, tch::Device::Cpu).unwrap();
    save_vars(&fresh.vs, &dir.join("fresh.safetensors")).unwrap();
    assert!(bytes(run.join(checkpoint::MODEL)) != bytes(dir.join("fresh.safetensors")));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn resume_of_a_missing_run_is_an_error_not_a_panic() {
    let dir = common::scratch("noresume");
    let d = data(&dir);
    let mut o = TrainOptions::new(dir.join("nothing"));
    o.resume = true;
    assert!(train(&common::tiny(), &d, &o).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}
