//! Allan deviations equal allantools' on the real ADIS16405 recordings.
//!
//! Reference values: `tests/fixtures/allantools_adis16405.csv`, made by
//! `experiments/allan/make_fixture.py` (the exact command is at the top of the file) with
//! allantools 2024.06 `oadev` / `adev`, `data_type="freq"`, rate 100 Hz, `taus="octave"`.

use std::collections::HashMap;
use std::path::PathBuf;

use vimu_allan::ci::{ONE_SIGMA, confidence_interval, edf_overlapping};
use vimu_allan::{AllanOptions, CsvLayout, Estimator, allan_deviation_many, read_imu_csv};

const CHANNELS: [&str; 6] = ["gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"];

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/real/adis16405-static")
}

/// (file, part, estimator, channel) → [(tau, n, dev)]
type DevTable = HashMap<(String, String, String, String), Vec<(f64, usize, f64)>>;

fn fixture() -> (DevTable, Vec<Vec<f64>>) {
    let text = include_str!("fixtures/allantools_adis16405.csv");
    let mut devs: DevTable = HashMap::new();
    let mut edf = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = line.split(',').collect();
        if f[0] == "edf" {
            edf.push(f[1..].iter().map(|v| v.parse().unwrap()).collect());
        } else {
            let key = (
                f[0].to_string(),
                f[1].to_string(),
                f[2].to_string(),
                f[3].to_string(),
            );
            devs.entry(key).or_default().push((
                f[4].parse().unwrap(),
                f[5].parse().unwrap(),
                f[6].parse().unwrap(),
            ));
        }
    }
    (devs, edf)
}

/// Compare every channel of `file`/`part`, returning the largest relative difference.
fn compare(
    devs: &DevTable,
    file: &str,
    part: &str,
    rows: Option<usize>,
    estimators: &[(&str, Estimator)],
) -> f64 {
    let layout = CsvLayout {
        max_rows: rows,
        ..CsvLayout::default()
    };
    let table = read_imu_csv(data_dir().join(format!("{file}.csv.gz")), &layout).unwrap();
    assert!((table.rate_hz - 100.0).abs() < 1e-9);
    let mut worst: f64 = 0.0;
    for &(name, estimator) in estimators {
        let opts = AllanOptions {
            estimator,
            ..AllanOptions::default()
        };
        let curves = allan_deviation_many(&table.channels(), table.rate_hz, &opts).unwrap();
        for (ch, curve) in CHANNELS.iter().zip(&curves) {
            let key = (
                file.to_string(),
                part.to_string(),
                name.to_string(),
                ch.to_string(),
            );
            let want = &devs[&key];
            assert_eq!(curve.points.len(), want.len(), "{key:?}: number of taus");
            for (p, &(tau, n, dev)) in curve.points.iter().zip(want) {
                assert!(
                    (p.tau - tau).abs() <= 1e-12 * tau,
                    "{key:?}: tau {} vs {tau}",
                    p.tau
                );
                assert_eq!(p.clusters, n, "{key:?} tau {tau}: n");
                let rel = (p.adev - dev).abs() / dev;
                assert!(
                    rel <= 1e-6,
                    "{key:?} tau {tau}: {} vs allantools {dev} (rel {rel:e})",
                    p.adev
                );
                worst = worst.max(rel);
            }
        }
    }
    worst
}

#[test]
fn first_200k_samples_match_allantools_oadev_and_adev() {
    let (devs, _) = fixture();
    let est = [
        ("oadev", Estimator::Overlapping),
        ("adev", Estimator::NonOverlapping),
    ];
    for file in ["imu2", "imu3", "imu4"] {
        let worst = compare(&devs, file, "head200k", Some(200_000), &est);
        println!("{file} first 200k: largest relative difference to allantools {worst:e}");
    }
}

#[test]
fn whole_recordings_match_allantools_oadev() {
    // 3 × 1,000,000 samples; a few seconds in a debug build.
    let (devs, _) = fixture();
    for file in ["imu2", "imu3", "imu4"] {
        let worst = compare(&devs, file, "full", None, &[("oadev", Estimator::Overlapping)]);
        println!("{file} whole file: largest relative difference to allantools {worst:e}");
    }
}

#[test]
fn edf_and_intervals_match_allantools_ci() {
    let (_, edf) = fixture();
    assert!(edf.len() >= 20);
    for row in edf {
        let (n_phase, m, alpha) = (row[0] as usize, row[1] as usize, row[2] as i32);
        let got = edf_overlapping(alpha, n_phase, m);
        assert!(
            (got - row[3]).abs() <= 1e-12 * row[3],
            "edf N={n_phase} m={m} a={alpha}: {got} vs {}",
            row[3]
        );
        let (lo, hi) = confidence_interval(1.0, got, ONE_SIGMA);
        assert!(
            (lo - row[4]).abs() <= 1e-9 && (hi - row[5]).abs() <= 1e-9,
            "ci N={n_phase} m={m} a={alpha}: ({lo}, {hi}) vs ({}, {})",
            row[4],
            row[5]
        );
    }
}
