//! Whole-sequence generation: the virtual IMU beats the raw one on a held-out sequence, the
//! stitched output has no seams, and the output file has the input's format and stamps.

// Tests index per-axis arrays by channel and build configs field by field, which reads
// closer to the configuration files than struct-update syntax.
#![allow(clippy::needless_range_loop, clippy::field_reassign_with_default)]

mod common;

use vimu_core::ImuSeries;
use vimu_model::config::{Method, Sampler};
use vimu_model::data::PairedSequence;
use vimu_model::sample::window_starts;
use vimu_model::{Generator, TrainData, TrainOptions, eval, generate, synthetic, train};

struct Trained {
    dir: std::path::PathBuf,
    cfg: vimu_model::Config,
}

fn trained(name: &str, method: Method, seconds: f64, epochs: usize) -> Trained {
    let dir = common::scratch(name);
    let spec = common::spec(seconds);
    synthetic::write_dataset(&dir.join("data"), &spec, 2, 1, 1, 21).unwrap();
    let d = TrainData::load(&dir.join("data")).unwrap();
    let mut cfg = common::tiny();
    cfg.method = method;
    cfg.net.channels = 16;
    cfg.data.window = 64;
    cfg.data.stride = 16;
    cfg.train.epochs = epochs;
    cfg.train.batch = 32;
    cfg.loss.warmup_epochs = epochs / 2;
    cfg.sample.overlap = 32;
    cfg.sample.sampler = Sampler::Ddim;
    cfg.sample.steps = 10;
    train(&cfg, &d, &TrainOptions::new(dir.join("run"))).unwrap();
    Trained { dir, cfg }
}

fn test_seq(t: &Trained) -> std::path::PathBuf {
    t.dir.join("data/test/test_00")
}

#[test]
fn stitched_output_has_no_seams_and_keeps_format_and_stamps() {
    // The stitching is the same for every method; the deterministic network is the cheapest.
    let t = trained("gen", Method::Deterministic, 8.0, 12);
    let g = Generator::load(&t.dir.join("run"), tch::Device::Cpu, true).unwrap();
    let out = t.dir.join("virtual.csv");
    let s = generate(&g, &test_seq(&t), &out, &t.cfg.sample, false).unwrap();
    // Bounded by one chunk of windows, whatever the sequence length.
    let (l, o, b) = (t.cfg.data.window, t.cfg.sample.overlap, t.cfg.sample.batch);
    assert!(s.max_held <= b * (l - o) + l, "stitcher held {} rows", s.max_held);

    // Same format and stamps as the low-cost file.
    let p = PairedSequence::load(&test_seq(&t)).unwrap();
    let v = vimu_io::read_imu(&out).unwrap();
    assert!(matches!(v, ImuSeries::Rates(_)));
    assert_eq!(v.times(), p.times);

    let virt: Vec<[f64; 6]> = v.to_rates().iter().map(vimu_model::data::row).collect();
    let tab = eval::table(&p.cond, &virt, &p.target, 200);

    // Seams: errors (normalized per channel) within ±2 samples of each window join versus
    // everywhere else. A join is the middle of an overlap, where a hard cut would switch.
    let (l, o) = (t.cfg.data.window, t.cfg.sample.overlap);
    let starts = window_starts(p.len(), l, o);
    let mut near = vec![false; p.len()];
    for w in starts.windows(2) {
        let j = w[1] + (w[0] + l - w[1]) / 2;
        for k in j.saturating_sub(2)..(j + 3).min(p.len()) {
            near[k] = true;
        }
    }
    let (mut e_join, mut e_in) = (Vec::new(), Vec::new());
    let (mut d_join, mut d_in) = (Vec::new(), Vec::new());
    for k in 1..p.len() {
        for c in 0..6 {
            let sd = g.norm().std[c];
            let e = (virt[k][c] - p.target[k][c]) / sd;
            // Jumps: the step of the error from one sample to the next.
            let d = e - (virt[k - 1][c] - p.target[k - 1][c]) / sd;
            if near[k] {
                e_join.push(e);
                d_join.push(d);
            } else {
                e_in.push(e);
                d_in.push(d);
            }
        }
    }
    let (ej, ei) = (common::rms(&e_join), common::rms(&e_in));
    let (dj, di) = (common::rms(&d_join), common::rms(&d_in));
    eprintln!("join error {ej:.4} inside {ei:.4}; join step {dj:.4} inside {di:.4}");
    assert!(ej <= 1.1 * ei, "error at joins {ej} vs inside {ei}");
    assert!(dj <= 1.1 * di, "error steps at joins {dj} vs inside {di}");

    // eval imu writes the table, the JSON and the plots.
    let rep = eval::eval_imu(
        &test_seq(&t),
        &out,
        &t.dir.join("eval"),
        vimu_model::config::Geometry::Lowcost,
        None,
        0.2,
    )
    .unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(t.dir.join("eval/imu_rmse.json")).unwrap()).unwrap();
    for axis in vimu_model::data::AXES {
        let raw = json[axis]["raw"].as_f64().unwrap();
        assert!((raw - tab[axis].raw).abs() < 1e-12);
    }
    assert_eq!(rep.samples, p.len());
    for f in ["imu_rmse.md", "window.svg", "allan.svg"] {
        assert!(std::fs::read_to_string(t.dir.join("eval").join(f)).unwrap().len() > 100);
    }
    let _ = std::fs::remove_dir_all(&t.dir);
}

/// Table III of the virtual file `out` against the pair `p` (1 s blocks at 200 Hz).
fn table_of(p: &PairedSequence, out: &std::path::Path) -> std::collections::BTreeMap<String, eval::AxisRmse> {
    let v: Vec<[f64; 6]> = vimu_io::read_imu(out)
        .unwrap()
        .to_rates()
        .iter()
        .map(vimu_model::data::row)
        .collect();
    eval::table(&p.cond, &v, &p.target, 200)
}

/// The "Done when" check, small: four 30 s training sequences of the synthetic pair, C = 16,
/// 20 epochs (about a minute on 2 cores), then every axis of the held-out sequence must beat
/// the raw low-cost signal, for the diffusion model (DDIM, mean of 2) and the deterministic
/// baseline.
#[test]
fn virtual_imu_beats_raw_on_a_held_out_sequence() {
    for m in [Method::Deterministic, Method::Diffusion] {
        let dir = common::scratch(&format!("long-{m:?}"));
        synthetic::write_dataset(&dir.join("data"), &common::spec(30.0), 4, 0, 1, 33).unwrap();
        let d = TrainData::load(&dir.join("data")).unwrap();
        let mut cfg = vimu_model::Config::default();
        cfg.method = m;
        cfg.net.channels = 16;
        cfg.train.epochs = 20;
        cfg.loss.warmup_epochs = 10;
        cfg.sample.steps = 10;
        cfg.sample.samples = 2;
        train(&cfg, &d, &TrainOptions::new(dir.join("run"))).unwrap();
        let g = Generator::load(&dir.join("run"), tch::Device::Cpu, true).unwrap();
        let seq = dir.join("data/test/test_00");
        let out = dir.join("virtual.csv");
        generate(&g, &seq, &out, &cfg.sample, false).unwrap();
        let p = PairedSequence::load(&seq).unwrap();
        let tab = table_of(&p, &out);
        eprintln!("{m:?}\n{}", eval::markdown(&tab));
        for (axis, r) in &tab {
            assert!(
                r.virt < 0.75 * r.raw,
                "{m:?} {axis}: virtual {} raw {}",
                r.virt,
                r.raw
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn lowpass_and_deterministic_baselines_run_through_the_same_path() {
    for m in [Method::Lowpass, Method::Deterministic] {
        let t = trained(&format!("base-{m:?}"), m, 4.0, 3);
        let g = Generator::load(&t.dir.join("run"), tch::Device::Cpu, true).unwrap();
        let out = t.dir.join("virtual.csv");
        let s = generate(&g, &test_seq(&t), &out, &t.cfg.sample, false).unwrap();
        let p = PairedSequence::load(&test_seq(&t)).unwrap();
        assert_eq!(s.samples, p.len());
        let tab = table_of(&p, &out);
        if m == Method::Lowpass {
            // The fitted average never does worse than width 1 (= raw) on training data;
            // on the held-out sequence of the same kind it helps the accelerometers, whose
            // error is mostly the 25-35 Hz mount resonance.
            let w = g.ckpt.lowpass_widths.unwrap();
            assert!(w.iter().all(|&x| x % 2 == 1));
            assert!(tab["acc_x"].virt < tab["acc_x"].raw, "{tab:?}");
        }
        let _ = std::fs::remove_dir_all(&t.dir);
    }
}

#[test]
fn increment_files_come_back_as_increments_at_the_same_stamps() {
    let t = trained("incr", Method::Deterministic, 2.0, 1);
    // Rewrite the test sequence's low-cost file as increments.
    let seq = test_seq(&t);
    let s = vimu_io::Sequence::open(&seq).unwrap();
    let low = s.read_imu(vimu_io::ImuRole::Lowcost).unwrap().unwrap();
    let inc = ImuSeries::Increments(low.to_increments(0.005).unwrap());
    vimu_io::write_imu(seq.join("lowcost.csv"), &inc).unwrap();
    let g = Generator::load(&t.dir.join("run"), tch::Device::Cpu, true).unwrap();
    let out = t.dir.join("virtual.csv");
    generate(&g, &seq, &out, &t.cfg.sample, false).unwrap();
    let v = vimu_io::read_imu(&out).unwrap();
    let ImuSeries::Increments(vi) = &v else {
        panic!("not increments")
    };
    let ImuSeries::Increments(li) = &inc else {
        unreachable!()
    };
    assert_eq!(vi.len(), li.len());
    for (a, b) in vi.iter().zip(li) {
        assert_eq!((a.t, a.dt), (b.t, b.dt));
    }
    let _ = std::fs::remove_dir_all(&t.dir);
}

#[test]
fn ddpm_sampler_runs_all_steps_and_differs_from_ddim() {
    let t = trained("ddpm", Method::Diffusion, 2.0, 2);
    let g = Generator::load(&t.dir.join("run"), tch::Device::Cpu, true).unwrap();
    let p = PairedSequence::load(&test_seq(&t)).unwrap();
    let wins: Vec<&[[f64; 6]]> = vec![&p.cond[0..64]];
    use rand::SeedableRng;
    let mut cfg = t.cfg.sample.clone();
    cfg.sampler = Sampler::Ddpm;
    let a = g
        .generate_windows(&wins, &cfg, &mut rand_chacha::ChaCha8Rng::seed_from_u64(1))
        .unwrap();
    let a2 = g
        .generate_windows(&wins, &cfg, &mut rand_chacha::ChaCha8Rng::seed_from_u64(1))
        .unwrap();
    assert_eq!(a, a2, "same seed, same sample");
    cfg.sampler = Sampler::Ddim;
    let b = g
        .generate_windows(&wins, &cfg, &mut rand_chacha::ChaCha8Rng::seed_from_u64(1))
        .unwrap();
    assert!(a[0].iter().all(|r| r.iter().all(|v| v.is_finite())));
    assert_ne!(a, b);
    let _ = std::fs::remove_dir_all(&t.dir);
}
