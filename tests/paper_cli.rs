//! End-to-end: `vimu paper` at a tiny scale runs every stage, and every table and figure it
//! promises exists and holds finite numbers.

use std::path::{Path, PathBuf};
use std::process::Command;

fn vimu() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vimu"))
}

const TINY: &str = r#"seed = 3
[data]
suite = "smartpnt-like"
scale = 0.005
variants = 1
[model.net]
channels = 8
[model.data]
window = 200
stride = 100
[model.train]
epochs = 1
[generate]
sampler = "ddim"
steps = 2
samples = 1
[nav]
solvers = ["ekf", "smoother"]
smoother_mode = "batch"
[figures]
window_length = 0.2
"#;

fn all_finite(v: &serde_json::Value, path: &str) -> usize {
    match v {
        serde_json::Value::Number(n) => {
            let x = n.as_f64().unwrap();
            assert!(x.is_finite(), "{path} = {x}");
            1
        }
        serde_json::Value::Object(m) => m.iter().map(|(k, x)| all_finite(x, &format!("{path}.{k}"))).sum(),
        serde_json::Value::Array(a) => a.iter().map(|x| all_finite(x, path)).sum(),
        serde_json::Value::Null => panic!("{path} is null"),
        _ => 0,
    }
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// `vimu paper --config CFG --out RUN`, which must succeed.
fn paper(cfg: &Path, run: &Path) -> std::process::Output {
    let out = vimu()
        .args(["paper", "--config"])
        .arg(cfg)
        .arg("--out")
        .arg(run)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out
}

#[test]
fn tiny_paper_run_writes_every_table_and_figure() {
    let run = std::env::temp_dir().join(format!("vimu-paper-e2e-{}", std::process::id()));
    let cfg = run.with_extension("toml");
    std::fs::write(&cfg, TINY).unwrap();
    let out = paper(&cfg, &run);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("| Item |") && stdout.contains("| Statistics |"),
        "both tables printed: {stdout}"
    );

    let t3 = json(&run.join("table3.json"));
    assert_eq!(
        all_finite(&t3, "table3"),
        30,
        "six axes of raw, virtual, improvement, raw sensor only, raw as recorded"
    );
    // The model's geometry is the low-cost one: its raw column is the sensor-only one.
    assert_eq!(t3["gyro_z"]["raw"], t3["gyro_z"]["raw_sensor_only"]);
    let t4 = json(&run.join("table4.json"));
    let keys: Vec<&String> = t4.as_object().unwrap().keys().collect();
    assert_eq!(
        keys.len(),
        18,
        "seven runs and two gap-closed entries for each of two solvers: {keys:?}"
    );
    for k in [
        "lowcost/ekf/lowcost",
        "virtual/smoother/reference",
        "reference/ekf/reference",
        "ideal-lowcost/ekf/reference",
        "ideal-lowcost/smoother/lowcost",
        "gap_closed/smoother/reference",
    ] {
        assert!(t4.get(k).is_some(), "{k} missing from {keys:?}");
    }
    assert_eq!(all_finite(&t4, "table4"), 14 * 18 + 4 * 6);
    assert_eq!(
        t4["gap_closed/ekf/reference"]["bound"],
        "ideal-lowcost/ekf/reference"
    );
    for f in [
        "table3.md",
        "table4.md",
        "report.md",
        "manifest.toml",
        "config.toml",
    ] {
        assert!(run.join(f).is_file(), "{f}");
    }
    let figures: PathBuf = run.join("figures");
    for f in [
        "fig3_imu_traces",
        "fig4_errors",
        "fig5_trajectories",
        "fig6_cdfs",
        "allan_curves",
    ] {
        for ext in ["png", "svg"] {
            let p = figures.join(format!("{f}.{ext}"));
            assert!(
                std::fs::metadata(&p).map(|m| m.len() > 1000).unwrap_or(false),
                "{}",
                p.display()
            );
        }
    }
    let manifest: toml::Table = std::fs::read_to_string(run.join("manifest.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let stages = manifest["stages"].as_array().unwrap();
    assert!(
        stages.iter().all(|s| s["status"].as_str() == Some("done")),
        "{stages:?}"
    );
    assert!(manifest.get("finished_utc").is_some());
    // The recorded MuJoCo version is the one installed: the library the link points to.
    let mujoco = std::fs::canonicalize(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/.deps/mujoco-link/libmujoco.so"
    ))
    .unwrap();
    assert_eq!(
        mujoco.file_name().unwrap().to_string_lossy(),
        format!(
            "libmujoco.so.{}",
            manifest["versions"]["mujoco"].as_str().unwrap()
        )
    );

    // --resume keeps every stage but the report, which it rebuilds to the same tables.
    let again = vimu()
        .args(["paper", "--resume", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    assert_eq!(json(&run.join("table4.json")), t4);
    let manifest: toml::Table = std::fs::read_to_string(run.join("manifest.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let kept = manifest["stages"].as_array().unwrap();
    assert_eq!(kept.len(), stages.len());
    let (last, earlier) = kept.split_last().unwrap();
    assert!(
        earlier
            .iter()
            .all(|s| s["status"].as_str() == Some("kept from an earlier run"))
    );
    assert_eq!(last["status"].as_str(), Some("done"));
    std::fs::remove_dir_all(&run).unwrap();
    std::fs::remove_file(&cfg).unwrap();
}

/// The paper-literal switches end to end: a model trained on the reference as recorded, its
/// virtual IMU evaluated and navigated in the reference's geometry, and raw data also
/// navigated without the low-cost IMU's mounting and lever arm.
#[test]
fn paper_literal_switches_run_every_stage() {
    let run = std::env::temp_dir().join(format!("vimu-paper-literal-{}", std::process::id()));
    let cfg = run.with_extension("toml");
    let text = TINY
        .replace("[model.data]\n", "[model.data]\ngeometry = \"as_recorded\"\n")
        .replace(
            "smoother_mode = \"batch\"\n",
            "smoother_mode = \"batch\"\nuncalibrated_lowcost = true\n",
        )
        .replace("solvers = [\"ekf\", \"smoother\"]", "solvers = [\"ekf\"]")
        .replace("scale = 0.005\n", "scale = 0.005\ntest_scale = 0.01\n");
    std::fs::write(&cfg, text).unwrap();
    paper(&cfg, &run);
    let ck = json(&run.join("model").join("checkpoint.json"));
    assert_eq!(ck["config"]["data"]["geometry"], "as_recorded");
    // Table III compares the virtual IMU with the reference as recorded.
    let t3 = json(&run.join("table3.json"));
    for axis in ["acc_y", "gyro_z"] {
        assert_eq!(t3[axis]["raw"], t3[axis]["raw_as_recorded"], "{axis}");
        assert_ne!(t3[axis]["raw"], t3[axis]["raw_sensor_only"], "{axis}");
    }
    let run_json = |key: &str| json(&run.join("nav").join(key).join("run.json"));
    assert_eq!(run_json("virtual__ekf__reference")["geometry"], "reference");
    assert_eq!(
        run_json("lowcost-uncalibrated__ekf__lowcost")["geometry"],
        "reference"
    );
    assert_eq!(run_json("lowcost__ekf__lowcost")["geometry"], "own");
    // data.test_scale: the test sequence twice as long as the training set's scale makes it
    // (Data09 at 0.01 of 1783 s, 200 Hz).
    let samples = run_json("lowcost__ekf__lowcost")["samples"].as_u64().unwrap();
    assert!((3500..3600).contains(&samples), "{samples}");
    // The suite's i300 sits 1.4 deg off in yaw: left out of the filter, it is the yaw error.
    let t4 = json(&run.join("table4.json"));
    let yaw = |k: &str| t4[k]["rms"]["yaw"].as_f64().unwrap();
    assert!(yaw("lowcost/ekf/lowcost") < 0.2, "{}", yaw("lowcost/ekf/lowcost"));
    assert!(
        (yaw("lowcost-uncalibrated/ekf/lowcost") - 1.4).abs() < 0.3,
        "{}",
        yaw("lowcost-uncalibrated/ekf/lowcost")
    );
    std::fs::remove_dir_all(&run).unwrap();
    std::fs::remove_file(&cfg).unwrap();
}
