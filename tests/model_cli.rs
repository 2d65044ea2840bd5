//! `vimu train`, `generate` and `eval imu` from the command line: a tiny run end to end, an
//! interrupted run resumed by the CLI reaching the uninterrupted run's weights, and the inputs
//! a user gets wrong refused with the file (and key) named.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn vimu(args: &[&str], paths: &[&Path]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vimu"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    // Each `{}` in args is replaced by the next path.
    let mut p = paths.iter();
    for a in args {
        if *a == "{}" {
            c.arg(p.next().expect("a path for every {}"));
        } else {
            c.arg(a);
        }
    }
    c.output().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vimu-cli-model-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// One shard K/9 of the suite at a tiny scale into `out`.
fn shard(out: &Path, k: &str) {
    let shard = format!("{k}/9");
    let args = [
        "simulate",
        "--suite",
        "smartpnt-like",
        "--scale",
        "0.005",
        "--shard",
        &shard,
        "--out",
        "{}",
    ];
    ok(&vimu(&args, &[out]));
}

/// A tiny data set: a training sequence (Data08) and the test sequence.
fn data(dir: &Path) -> PathBuf {
    let d = dir.join("data");
    shard(&d, "8");
    shard(&d, "9");
    d
}

const TINY: &str = "[net]\nchannels = 4\nheads = 2\nkernel = 3\n[schedule]\nsteps = 50\nbeta_min = 2e-3\nbeta_max = 0.4\n\
[data]\nwindow = 64\nstride = 32\n[train]\nepochs = 3\nbatch = 8\n[sample]\nsteps = 5\noverlap = 16\n";

#[test]
fn train_generate_eval_and_resume_through_the_cli() {
    let dir = tmp("run");
    let d = data(&dir);
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let full = dir.join("full");
    ok(&vimu(
        &[
            "train", "--data", "{}", "--config", "{}", "--out", "{}", "--device", "cpu", "--quiet",
        ],
        &[&d, &cfg, &full],
    ));
    // Interrupted after epoch 1, resumed: the same weights, byte for byte (CPU, same seed).
    let part = dir.join("part");
    let args = [
        "train", "--data", "{}", "--config", "{}", "--out", "{}", "--device", "cpu", "--quiet",
    ];
    let mut first = args.to_vec();
    first.extend(["--stop-after-epoch", "1"]);
    ok(&vimu(&first, &[&d, &cfg, &part]));
    let mut resume = args.to_vec();
    resume.push("--resume");
    ok(&vimu(&resume, &[&d, &cfg, &part]));
    for f in ["model.safetensors", "ema.safetensors", "optim.safetensors"] {
        assert_eq!(
            std::fs::read(full.join(f)).unwrap(),
            std::fs::read(part.join(f)).unwrap(),
            "{f} differs after resume"
        );
    }
    // Fine-tuning on another data set keeps the initial run's statistics, or, with
    // --refit-norm, takes those a fresh run on the new data computes.
    let d2 = dir.join("data2");
    shard(&d2, "7");
    let norm = |run: &Path| {
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run.join("checkpoint.json")).unwrap()).unwrap();
        (j["norm"].clone(), j["residual_norm"].clone())
    };
    let one = [
        "--config", "{}", "--out", "{}", "--device", "cpu", "--quiet", "--epochs", "1",
    ];
    let (keep, refit, fresh) = (dir.join("ft-keep"), dir.join("ft-refit"), dir.join("fresh2"));
    let run = |extra: &[&str], out: &Path, init: Option<&Path>| {
        let mut a = vec!["train", "--data", "{}"];
        a.extend(one);
        a.extend(extra);
        let mut p: Vec<&Path> = vec![&d2, &cfg, out];
        if let Some(i) = init {
            p.push(i);
        }
        ok(&vimu(&a, &p));
    };
    run(&["--init", "{}"], &keep, Some(&full));
    run(&["--init", "{}", "--refit-norm"], &refit, Some(&full));
    run(&[], &fresh, None);
    assert_eq!(norm(&keep), norm(&full));
    assert_eq!(norm(&refit), norm(&fresh));
    assert_ne!(norm(&refit), norm(&full));
    let test = d.join("test/Data09");
    let v = dir.join("virtual/Data09.csv");
    ok(&vimu(
        &[
            "generate",
            "--model",
            "{}",
            "--sequence",
            "{}",
            "--out",
            "{}",
            "--device",
            "cpu",
            "--quiet",
        ],
        &[&full, &test, &v],
    ));
    let ev = dir.join("eval");
    ok(&vimu(
        &[
            "eval",
            "imu",
            "--sequence",
            "{}",
            "--virtual",
            "{}",
            "--out",
            "{}",
        ],
        &[&test, &v, &ev],
    ));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ev.join("imu_rmse.json")).unwrap()).unwrap();
    for a in ["gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"] {
        for k in ["raw", "virtual", "improvement_pct", "raw_1s", "virtual_1s"] {
            assert!(
                j[a][k].as_f64().is_some_and(f64::is_finite),
                "{a}.{k}: {}",
                j[a][k]
            );
        }
    }
    assert!(
        std::fs::read_to_string(ev.join("errors_1s.csv"))
            .unwrap()
            .lines()
            .count()
            > 2
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn wrong_inputs_name_the_file_and_the_problem() {
    let dir = tmp("bad");
    // An unknown configuration key.
    let cfg = dir.join("typo.toml");
    std::fs::write(&cfg, "[net]\nchanels = 8\n").unwrap();
    let o = vimu(
        &["train", "--data", "{}", "--config", "{}", "--out", "{}"],
        &[&dir, &cfg, &dir.join("r")],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("typo.toml") && err.contains("chanels"),
        "{err}"
    );
    // A value out of range.
    std::fs::write(&cfg, "[net]\nkernel = 4\n").unwrap();
    let o = vimu(
        &["train", "--data", "{}", "--config", "{}", "--out", "{}"],
        &[&dir, &cfg, &dir.join("r")],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("typo.toml") && err.contains("kernel"),
        "{err}"
    );
    // A data folder without train/.
    let o = vimu(&["train", "--data", "{}", "--out", "{}"], &[&dir, &dir.join("r")]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("train"), "{err}");
    // A model folder without a checkpoint.
    let o = vimu(
        &["generate", "--model", "{}", "--sequence", "{}", "--out", "{}"],
        &[&dir, &dir, &dir.join("v.csv")],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("checkpoint.json"), "{err}");
    assert!(!dir.join("v.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
