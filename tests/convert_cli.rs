//! End-to-end: `vimu convert` between formats, on the shared car recording, and on bad input.

use std::path::{Path, PathBuf};
use std::process::Command;

use vimu_core::ImuSeries;
use vimu_io::ValidationConfig;
use vimu_io::formats::{read_kfgins_imu, read_npy};

fn vimu() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vimu"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vimu-convert-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str], files: &[&Path]) -> std::process::Output {
    let mut c = vimu();
    c.arg("convert").args(args);
    for f in files {
        c.arg(f);
    }
    c.output().unwrap()
}

#[test]
fn car_file_to_kf_gins_and_npy() {
    let input =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/real/rtklib-car-drive/imu.csv.gz");
    let d = tmp("car");
    let kf = d.join("car_imu.txt");
    let out = run(
        &[
            "--from",
            "text",
            "--columns",
            "t,acc_x,acc_y,acc_z,gyro_x,gyro_y,gyro_z",
            "--time",
            "unix-gpst",
            "--to",
            "kf-gins",
        ],
        &[&input, &kf],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("54858 samples"));
    let (s, _) = read_kfgins_imu(&kf, &ValidationConfig::strict()).unwrap();
    assert_eq!(s.len(), 54_858);
    // First stamp: 1752003261.854 Unix-style GPST is that minus 315964800 in GPS seconds.
    assert_eq!(s.times()[0], 1_752_003_261.854 - 315_964_800.0);

    // KF-GINS back to rates in NumPy, resampled to 50 Hz.
    let npy = d.join("car.npy");
    let out = run(
        &[
            "--from",
            "kf-gins",
            "--to",
            "npy",
            "--kind",
            "rates",
            "--resample-hz",
            "50",
        ],
        &[&kf, &npy],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (r, rep) = read_npy(&npy, &ValidationConfig::strict()).unwrap();
    assert!(matches!(r, ImuSeries::Rates(_)));
    // GPS-second stamps near 1.4e9 s are resolved to 0.24 µs, so the median interval is
    // 0.02 s to within that.
    assert!((rep.rate_hz - 50.0).abs() < 1e-3, "{}", rep.rate_hz);
    // About 548.7 s at 50 Hz.
    assert!((r.len() as f64 - 548.7 * 50.0).abs() < 60.0, "{}", r.len());
}

#[test]
fn bad_row_stops_strict_and_is_dropped_with_repair() {
    let d = tmp("bad");
    let input = d.join("imu.csv");
    let mut text =
        String::from("t_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2\n");
    for k in 0..200 {
        let x = k as f64;
        text.push_str(&format!(
            "{},{},0.001,-0.002,{},0.1,-9.8\n",
            x * 0.01,
            1e-3 * x.sin(),
            0.1 * x.cos()
        ));
    }
    text = text.replacen("0.5,", "0.5,oops,", 1); // line 52 gets an extra, non-numeric field
    std::fs::write(&input, &text).unwrap();
    let out_file = d.join("out.npy");
    let out = run(&["--from", "vimu", "--to", "npy"], &[&input, &out_file]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("imu.csv:52") && err.contains("long_row"), "{err}");
    assert!(!out_file.exists());

    let report = d.join("report.toml");
    let out = vimu()
        .args(["convert", "--from", "vimu", "--to", "npy", "--repair", "--report"])
        .arg(&report)
        .arg(&input)
        .arg(&out_file)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(
        read_npy(&out_file, &ValidationConfig::strict()).unwrap().0.len(),
        199
    );
    let rep = std::fs::read_to_string(&report).unwrap();
    assert!(
        rep.contains("long_row = 1") && rep.contains("samples_kept = 199"),
        "{rep}"
    );
}

#[test]
fn unknown_format_and_missing_columns_are_clear_errors() {
    let d = tmp("opts");
    let (a, b) = (d.join("a"), d.join("b"));
    std::fs::write(&a, "x").unwrap();
    let out = run(&["--from", "excel", "--to", "npy"], &[&a, &b]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown IMU format \"excel\""));
    let out = run(&["--from", "text", "--to", "npy"], &[&a, &b]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--columns"));
}
