//! End to end: `vimu experiment airborne` with a tiny model and a short survey writes every
//! cloud, table and figure, with finite numbers; `vimu survey` names what is wrong with its
//! inputs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn vimu(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vimu"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A 20 m line at 10 m over one gabled house, a 2° VLP-16 scan.
const SURVEY: &str = r#"name = "tiny-survey"
seed = 9
platform = "multirotor"
duration_s = 16.0
[origin]
lat_deg = 30.52
lon_deg = 114.36
h_m = 30.0
[flight]
height_m = 10.0
[[route]]
kind = "static"
duration_s = 1.0
[[route]]
kind = "straight"
length_m = 30.0
speed_kmh = 18.0
[[sensor]]
role = "lowcost"
profile = "hguide-i300"
lever_arm_m = [0.05, 0.03, -0.06]
[[sensor]]
role = "reference"
profile = "novatel-isa-100c"
lever_arm_m = [0.0, 0.0, 0.09]
[gnss]
antenna_lever_arm_m = [0.0, 0.0, -0.12]
[lidar]
lever_arm_m = [0.0, 0.0, 0.2]
range_noise_m = 0.02
[[structure]]
name = "house"
kind = "gable"
center_ne_m = [12.0, 6.0]
size_m = [10.0, 7.0, 3.0]
yaw_deg = 15.0
roof_pitch_deg = 35.0
"#;

const TINY_MODEL: &str = "[net]\nchannels = 4\nheads = 2\nkernel = 3\n[schedule]\nsteps = 50\nbeta_min = 2e-3\nbeta_max = 0.4\n\
[data]\nwindow = 64\nstride = 32\n[train]\nepochs = 1\nbatch = 8\n[sample]\nsteps = 5\noverlap = 16\n";

fn finite(v: &serde_json::Value) -> usize {
    match v {
        serde_json::Value::Number(n) => {
            assert!(n.as_f64().unwrap().is_finite());
            1
        }
        serde_json::Value::Object(m) => m.values().map(finite).sum(),
        serde_json::Value::Array(a) => a.iter().map(finite).sum(),
        serde_json::Value::Null => panic!("null in a table"),
        _ => 0,
    }
}

#[test]
fn the_airborne_experiment_writes_clouds_tables_and_figures() {
    let dir: PathBuf = std::env::temp_dir().join(format!("vimu-airborne-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // A model trained on one tiny ground-vehicle sequence.
    let data = dir.join("data");
    ok(&vimu(&[
        "simulate",
        "--suite",
        "smartpnt-like",
        "--scale",
        "0.005",
        "--shard",
        "8/9",
        "--out",
        s(&data),
    ]));
    let cfg = dir.join("model.toml");
    std::fs::write(&cfg, TINY_MODEL).unwrap();
    let model = dir.join("model");
    ok(&vimu(&[
        "train",
        "--data",
        s(&data),
        "--config",
        s(&cfg),
        "--out",
        s(&model),
        "--quiet",
    ]));
    let scenario = dir.join("survey.toml");
    std::fs::write(&scenario, SURVEY).unwrap();
    let run = dir.join("run");
    let stdout = ok(&vimu(&[
        "experiment",
        "airborne",
        "--model",
        s(&model),
        "--scenario",
        s(&scenario),
        "--out",
        s(&run),
    ]));
    assert!(
        stdout.contains("| stream |") && stdout.contains("buildings RMS"),
        "{stdout}"
    );

    let table: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("airborne.json")).unwrap()).unwrap();
    let streams = [
        "truth",
        "raw",
        "virtual",
        "virtual-hg",
        "ideal-lowcost",
        "reference",
    ];
    for k in streams {
        assert!(table.get(k).is_some(), "{k} missing from airborne.json");
    }
    assert!(finite(&table) > 6 * 5 * 4);
    // With the truth the building planes are as thin as the 2 cm range noise allows.
    let truth_rms = table["truth"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["group"] == "buildings")
        .unwrap()["rms_m"]
        .as_f64()
        .unwrap();
    assert!(truth_rms > 0.002 && truth_rms < 0.02, "{truth_rms}");
    for k in streams {
        let d = run.join("survey").join(k);
        let ply = std::fs::read(d.join("cloud.ply")).unwrap();
        assert!(ply.starts_with(b"ply\nformat binary_little_endian 1.0\n"));
        assert!(ply.len() > 20 * 1000, "{k}: {} bytes", ply.len());
        assert!(d.join("thickness.json").is_file());
    }
    for f in [
        "airborne.md",
        "airborne.csv",
        "report.md",
        "manifest.toml",
        "survey/thickness.md",
        "survey/cross_section.png",
        "survey/cross_section.svg",
        "survey/clouds.png",
        "survey/clouds.svg",
    ] {
        assert!(run.join(f).is_file(), "{f}");
    }

    // `vimu survey` refuses what it cannot use and says why.
    let seq = run.join("data").join("tiny-survey");
    let bad = vimu(&[
        "survey",
        "--sequence",
        s(&seq),
        "--stream",
        "truth",
        "--out",
        s(&dir.join("x")),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("NAME=SOLUTION"));
    let no_lidar = data.join("train").join("Data08");
    let bad = vimu(&[
        "survey",
        "--sequence",
        s(&no_lidar),
        "--stream",
        "t=truth",
        "--out",
        s(&dir.join("x")),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("has no [lidar]"));
    let bad = vimu(&[
        "experiment",
        "airborne",
        "--model",
        s(&model),
        "--keep-lowcost=-1",
        "--out",
        s(&dir.join("y")),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--keep-lowcost -1"));
    // The built-in scenario is found from any working directory (here the run folder).
    let elsewhere = Command::new(env!("CARGO_BIN_EXE_vimu"))
        .current_dir(&dir)
        .args(["experiment", "airborne", "--model", "no-such-model", "--out", "z"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&elsewhere.stderr);
    assert!(err.contains("no-such-model: not a trained model folder"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
