//! The real ADIS16405 recordings: fitted gyro random walk is consistent across the three
//! recordings and with the sensor class; the exports are self-consistent.

use std::path::PathBuf;

use vimu_allan::units::arw_to_deg_sqrt_h;
use vimu_allan::{AllanOptions, CsvLayout, FitOptions, SensorProfile, analyze, read_imu_csv};

fn data(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/real/adis16405-static")
        .join(file)
}

#[test]
fn gyro_arw_consistent_across_recordings_and_with_datasheet() {
    let mut arw = Vec::new();
    for f in ["imu2.csv.gz", "imu3.csv.gz", "imu4.csv.gz"] {
        let t = read_imu_csv(data(f), &CsvLayout::default()).unwrap();
        let a = analyze(&t, &AllanOptions::default(), &FitOptions::default()).unwrap();
        println!("{f}\n{}", a.summary());
        let n = a.gyro_terms().n.map(arw_to_deg_sqrt_h);
        // Slope-line cross-check agrees with the fit within 10 % on every gyro axis.
        for c in &a.channels[0..3] {
            let s = c.slope.n.expect("slope -1/2 region present");
            assert!(
                (s / c.fit.terms[1].value - 1.0).abs() < 0.10,
                "{f} {}: slope {s} fit {}",
                c.name,
                c.fit.terms[1].value
            );
        }
        arw.push(n);
    }
    // ADIS16405 data sheet: ARW about 2 deg/sqrt(h) (the data README quotes 2.4 at tau = 1 s).
    for n in arw.iter().flatten() {
        assert!(
            (1.5..3.5).contains(n),
            "ARW {n} deg/sqrt(h) outside the sensor class"
        );
    }
    // Same axis across recordings: within 10 % of the mean.
    for axis in 0..3 {
        let mean = arw.iter().map(|n| n[axis]).sum::<f64>() / 3.0;
        for n in &arw {
            assert!((n[axis] / mean - 1.0).abs() < 0.10, "axis {axis}: {:?}", arw);
        }
    }
}

#[test]
fn exports_are_consistent() {
    let t = read_imu_csv(
        data("imu2.csv.gz"),
        &CsvLayout {
            max_rows: Some(200_000),
            ..CsvLayout::default()
        },
    )
    .unwrap();
    let a = analyze(&t, &AllanOptions::default(), &FitOptions::default()).unwrap();
    let dir = std::env::temp_dir().join(format!("vimu-allan-export-{}", std::process::id()));
    let files = a
        .write_all(&dir, "ADIS16405 test", "imu2 first 200k", "/imu0")
        .unwrap();
    assert_eq!(files.len(), 6);
    // noise.toml is a valid profile whose terms are the fit's.
    let p = SensorProfile::load(dir.join("noise.toml")).unwrap();
    let g = p.gyro.noise.si();
    for i in 0..3 {
        assert!((g.n[i] / a.channels[i].fit.terms[1].value - 1.0).abs() < 1e-9);
    }
    // imu.yaml carries the worst axis.
    let yaml = std::fs::read_to_string(dir.join("imu.yaml")).unwrap();
    let get = |key: &str| -> f64 {
        yaml.lines()
            .find_map(|l| l.strip_prefix(&format!("{key}: ")))
            .unwrap()
            .parse()
            .unwrap()
    };
    let worst = g.n.iter().cloned().fold(0.0, f64::max);
    assert!((get("gyroscope_noise_density") / worst - 1.0).abs() < 1e-9);
    assert_eq!(get("update_rate"), 100.0);
    // allan.csv: header and 6 × points rows, every row within its interval.
    let csv = std::fs::read_to_string(dir.join("allan.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("channel,tau_s,clusters,adev,adev_lo,adev_hi"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 6 * a.channels[0].curve.points.len());
    for r in &rows {
        let (adev, lo, hi): (f64, f64, f64) = (
            r[3].parse().unwrap(),
            r[4].parse().unwrap(),
            r[5].parse().unwrap(),
        );
        assert!(lo < adev && adev < hi, "{r:?}");
    }
    let svg = std::fs::read_to_string(dir.join("allan.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>") && svg.contains("polyline"));
}
