//! The GPU route's scripts, run on the CPU as their dry run: experiments/gpu/pack.py packs a
//! data set, experiments/gpu/run.sh measures and trains with this package's `vimu-ml` on the
//! `cpu` device, experiments/gpu/compare.sh regenerates the excerpt from the fetched model.
//! On one CPU with one binary and one seed the regenerated excerpt must equal run.sh's to the
//! last bit; and a request for `cuda` where libtorch sees none must stop before any work.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use vimu_model::synthetic::{SynthSpec, write_dataset};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn run(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("the command starts");
    eprintln!(
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A bundle as experiments/gpu/prepare.sh lays it out, with small models and short data.
fn bundle(dir: &Path) -> PathBuf {
    let data = dir.join("data");
    let spec = SynthSpec::paper_pair(&root().join("scenarios/profiles"), 60.0).unwrap();
    write_dataset(&data, &spec, 2, 0, 1, 5).unwrap();
    let b = dir.join("bundle");
    std::fs::create_dir_all(&b).unwrap();
    let packed = run(Command::new("python3")
        .arg(root().join("experiments/gpu/pack.py"))
        .arg(&data)
        .arg(b.join("data.tar.xz")));
    assert!(packed.status.success());
    std::fs::copy(env!("CARGO_BIN_EXE_vimu-ml"), b.join("vimu-ml")).unwrap();
    let model =
        |c: i64| format!("[net]\nchannels = {c}\n\n[train]\nepochs = 1\nmax_windows_per_epoch = 96\n");
    std::fs::write(b.join("model_quick.toml"), model(8)).unwrap();
    std::fs::write(b.join("model_full.toml"), model(16)).unwrap();
    b
}

fn run_sh(b: &Path, out: &Path, device: &str) -> Output {
    let lib = vimu_model::cuda::libtorch_dir().expect("libtorch is loaded");
    run(Command::new("bash")
        .arg(root().join("experiments/gpu/run.sh"))
        .arg(b)
        .arg(out)
        .arg(device)
        .env("TORCH_LIB", lib)
        .env(
            "BENCH_ARGS",
            "--channels 8 --epochs 1 --windows 64 --seconds 10 --ddim-steps 5 --threads 2",
        )
        .env("FULL_EPOCH_WINDOWS", "1000"))
}

#[test]
fn the_gpu_script_runs_on_the_cpu_and_its_model_regenerates_bit_for_bit() {
    let dir = std::env::temp_dir().join(format!("vimu-gpu-script-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let b = bundle(&dir);
    let out = dir.join("out");
    let r = run_sh(&b, &out, "cpu");
    assert!(r.status.success(), "run.sh failed");

    let bench: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("bench.json")).unwrap()).unwrap();
    let train = bench["train"].as_array().unwrap();
    assert_eq!(train.len(), 1, "one width, one epoch");
    assert_eq!(train[0]["channels"], 8);
    let wps = train[0]["windows_per_s"].as_f64().unwrap();
    assert!(wps.is_finite() && wps > 0.0);
    let generate = bench["generate"].as_array().unwrap();
    assert_eq!(generate.len(), 1);
    assert!((generate[0]["data_seconds"].as_f64().unwrap() - 10.0).abs() < 0.01);

    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    for row in [
        "| quick preset: 1 epochs",
        "| full preset's model: epoch 1",
        "| generation: test sequence, quick model, DDIM-20, 60 s |",
        "| generation: test sequence, quick model, DDIM-50, 60 s |",
        "| generation: 60 s excerpt",
    ] {
        assert!(table.contains(row), "table.md lacks {row:?}:\n{table}");
    }
    // 12,000 rows of 60 s at 200 Hz plus the header.
    let excerpt = std::fs::read_to_string(out.join("virtual_excerpt.csv")).unwrap();
    assert_eq!(excerpt.lines().count(), 12_001);

    let c = run(Command::new("bash")
        .arg(root().join("experiments/gpu/compare.sh"))
        .arg(&out)
        .arg(&b)
        .env("VIMU", env!("CARGO_BIN_EXE_vimu-ml")));
    assert!(c.status.success(), "compare.sh failed");
    let report = String::from_utf8_lossy(&c.stdout);
    assert!(
        report.contains("largest relative RMS difference: 0.00e+00 (12000 samples)"),
        "{report}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn asking_for_cuda_without_one_stops_before_any_work() {
    let dir = std::env::temp_dir().join(format!("vimu-gpu-nocuda-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let b = bundle(&dir);
    let out = dir.join("out");
    let r = run_sh(&b, &out, "cuda");
    if vimu_model::cuda::load().is_ok() && tch::Cuda::is_available() {
        return; // a machine with a GPU: the script's real run, not this test's subject
    }
    assert!(!r.status.success());
    let log = std::fs::read_to_string(out.join("log.txt")).unwrap();
    assert!(log.contains("--device cuda: libtorch's CUDA backend"), "{log}");
    assert!(!out.join("bench.json").exists(), "no work after the failed check");
    let _ = std::fs::remove_dir_all(&dir);
}
