//! Real-data check of the static alignment guards on the ADIS16405 recordings
//! (`shared/data/real/adis16405-static`, University of Calgary, 100 Hz, at rest).
//!
//! A MEMS gyro of this class has a turn-on bias near 1500 deg/h, a hundred times the Earth
//! rate, so gyrocompassing must refuse it with `NoEarthRate` rather than return a heading
//! that is noise; levelling from its accelerometers must still pass the static check.

use flate2::read::GzDecoder;
use nalgebra::Vector3;
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use vimu_core::AlignError;
use vimu_core::align::{coarse_align_static, level_from_accel};

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/real/adis16405-static")
}

/// Mean gyro (rad/s) and accelerometer (m/s²) over the first `n` samples.
fn mean_of_first(file: &str, n: usize) -> (Vector3<f64>, Vector3<f64>) {
    let path = data_dir().join(file);
    let f = std::fs::File::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = BufReader::new(GzDecoder::new(f)).lines();
    let header = lines.next().unwrap().unwrap();
    assert!(
        header.starts_with("t_s,gyro_x_rad_s"),
        "{}: header {header}",
        path.display()
    );
    let (mut w, mut a) = (Vector3::zeros(), Vector3::zeros());
    for (i, line) in lines.take(n).enumerate() {
        let line = line.unwrap();
        let v: Vec<f64> = line.split(',').map(|x| x.trim().parse().unwrap()).collect();
        assert_eq!(v.len(), 7, "{} line {}", path.display(), i + 2);
        w += Vector3::new(v[1], v[2], v[3]);
        a += Vector3::new(v[4], v[5], v[6]);
    }
    (w / n as f64, a / n as f64)
}

#[test]
fn mems_gyro_is_refused_for_gyrocompassing_but_levels() {
    // Calgary: about 51.08 N, 1100 m.
    let (lat, h) = (51.08f64.to_radians(), 1100.0);
    for file in ["imu2.csv.gz", "imu3.csv.gz", "imu4.csv.gz"] {
        let (w, f) = mean_of_first(file, 20_000);
        match coarse_align_static(&w, &f, lat, h) {
            Err(AlignError::NoEarthRate { horizontal, expected }) => {
                assert!(horizontal > 20.0 * expected, "{file}: {horizontal} vs {expected}")
            }
            other => panic!("{file}: expected NoEarthRate, got {other:?}"),
        }
        // Nearly level mounting: roll and pitch within a degree, z down (f_z ≈ -g).
        let (roll, pitch) = level_from_accel(&f);
        assert!(
            roll.to_degrees().abs() < 1.0 && pitch.to_degrees().abs() < 1.0,
            "{file}"
        );
        assert!(f.z < -9.5, "{file}: {f}");
    }
}
