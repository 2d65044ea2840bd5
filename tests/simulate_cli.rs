//! `vimu simulate` end to end: a scenario into one folder, a suite shard into split folders,
//! and a bad scenario refused with its file named.

use std::path::{Path, PathBuf};
use std::process::Command;

fn vimu() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vimu"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vimu-cli-sim-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

const SEQUENCE_FILES: [&str; 8] = [
    "gnss.csv",
    "imu_ideal.csv",
    "imu_ideal_lowcost.csv",
    "imu_lowcost.csv",
    "imu_reference.csv",
    "meta.toml",
    "scenario.toml",
    "truth.csv",
];

#[test]
fn scenario_writes_one_sequence_folder() {
    let out = tmp("one");
    let st = vimu()
        .args([
            "simulate",
            "--scenario",
            "scenarios/city_drive.toml",
            "--duration",
            "6",
            "--seed",
            "3",
        ])
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(files(&out), SEQUENCE_FILES);
    let meta = std::fs::read_to_string(out.join("meta.toml")).unwrap();
    assert!(
        meta.contains("name = \"city-drive\"") && meta.contains("seed = 3"),
        "{meta}"
    );
    // 6 s at 200 Hz: header + 1200 rows.
    let low = std::fs::read_to_string(out.join("imu_lowcost.csv")).unwrap();
    assert_eq!(low.lines().count(), 1201);
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn suite_shard_writes_its_sequences_only() {
    let out = tmp("suite");
    let st = vimu()
        .args([
            "simulate",
            "--suite",
            "smartpnt-like",
            "--scale",
            "0.004",
            "--shard",
            "9/9",
        ])
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    // Job 9 of 9 is the test sequence; no training sequence is in this shard.
    assert_eq!(files(&out), ["test"]);
    // The suite's car has a wheel-speed sensor.
    let mut expected: Vec<&str> = SEQUENCE_FILES.to_vec();
    expected.insert(6, "odometer.csv");
    assert_eq!(files(&out.join("test/Data09")), expected);
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn bad_scenario_is_refused_with_its_file_named() {
    let dir = tmp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.toml");
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/city_drive.toml"))
            .unwrap()
            .replace("radius_m = 15.0", "radius_m = 2.0")
            .replace(
                "com_offset_m = [0.00015, 0.0, 0.0]",
                "com_offset_m = [0.3, 0.0, 0.0]",
            );
    std::fs::write(&f, text).unwrap();
    let o = vimu()
        .args(["simulate", "--scenario"])
        .arg(&f)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("radius_m") && err.contains("com_offset_m"),
        "{err}"
    );
    assert!(!dir.join("out").exists());
    for bad in [&["--shard", "0/3"][..], &["--scale", "2"][..]] {
        let o = vimu()
            .args(["simulate", "--suite", "smartpnt-like", "--out"])
            .arg(dir.join("x"))
            .args(bad)
            .output()
            .unwrap();
        assert!(!o.status.success(), "{bad:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_unstable_vehicle_model_stops_the_run_naming_the_file_and_the_joint() {
    // Struts a hundred thousand times too stiff for the car's step: MuJoCo warns and resets its
    // state to the initial one within steps, and carries on; the simulator must stop instead
    // of writing data with the reset spliced in. Run from the temporary folder, where MuJoCo
    // also writes its MUJOCO_LOG.TXT.
    let dir = tmp("unstable");
    std::fs::create_dir_all(&dir).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let car = std::fs::read_to_string(root.join("scenarios/vehicles/car.xml")).unwrap();
    assert!(car.contains("stiffness=\"24000\""));
    std::fs::write(
        dir.join("stiff_car.xml"),
        car.replace("stiffness=\"24000\"", "stiffness=\"2.4e9\""),
    )
    .unwrap();
    let scenario = std::fs::read_to_string(root.join("scenarios/city_drive.toml")).unwrap();
    let name = "name = \"city-drive\"\n";
    assert!(scenario.contains(name));
    std::fs::write(
        dir.join("s.toml"),
        scenario.replacen(name, &format!("{name}model = \"stiff_car.xml\"\n"), 1),
    )
    .unwrap();
    let o = vimu()
        .current_dir(&dir)
        .args([
            "simulate",
            "--scenario",
            "s.toml",
            "--out",
            "out",
            "--duration",
            "5",
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("stiff_car.xml") && err.contains("unstable") && err.contains("joint \""),
        "{err}"
    );
    let out = dir.join("out");
    assert!(!out.exists() || files(&out).is_empty(), "{:?}", files(&out));
    std::fs::remove_dir_all(&dir).ok();
}
