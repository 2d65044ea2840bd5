//! The shared real recordings read without error, with the counts, rates and units their
//! README states.

mod common;

use common::real_data;
use vimu_core::ImuSeries;
use vimu_io::formats::{TextImuSpec, read_text_imu};
use vimu_io::{FindingKind, GnssStatus, ValidationConfig};

fn rates(s: ImuSeries) -> Vec<vimu_core::RateSample> {
    match s {
        ImuSeries::Rates(r) => r,
        ImuSeries::Increments(_) => panic!("rate columns must give rates"),
    }
}

#[test]
fn adis16405_static_files_have_a_million_samples_at_100_hz() {
    for f in ["imu2.csv.gz", "imu3.csv.gz", "imu4.csv.gz"] {
        let path = real_data(&format!("adis16405-static/{f}"));
        let (s, rep) = read_text_imu(&path, &TextImuSpec::adis_csv(), &ValidationConfig::strict()).unwrap();
        let r = rates(s);
        assert_eq!(r.len(), 1_000_000, "{f}");
        assert_eq!(rep.rows_read, 1_000_000);
        assert!((rep.rate_hz - 100.0).abs() < 1e-6, "{f}: {}", rep.rate_hz);
        assert_eq!(r[0].t, 0.0);
        assert!((r[999_999].t - 9999.99).abs() < 1e-6);
        // Static: |f| near g in m/s² (not 1 as it would be in g); gyro small in rad/s.
        let n = r.len() as f64;
        let mean_f = r.iter().map(|s| s.accel.norm()).sum::<f64>() / n;
        assert!((9.6..10.1).contains(&mean_f), "{f}: {mean_f}");
        let mean_w = r.iter().map(|s| s.gyro.norm()).sum::<f64>() / n;
        assert!(mean_w < 0.05, "{f}: {mean_w}");
        // Quantization: gyro steps of 0.05 deg/s.
        let q = 0.05f64.to_radians();
        let k = r[1].gyro.x / q;
        assert!((k - k.round()).abs() < 1e-6, "{k}");
        assert_eq!(rep.count(FindingKind::Saturation), 0);
        assert_eq!(rep.count(FindingKind::Gap), 0);
    }
}

#[test]
fn rtklib_car_imu_has_54858_samples_near_100_hz() {
    let path = real_data("rtklib-car-drive/imu.csv.gz");
    let (s, rep) = read_text_imu(&path, &TextImuSpec::rtklib_car_csv(), &ValidationConfig::strict()).unwrap();
    let r = rates(s);
    assert_eq!(r.len(), 54_858);
    let span = r[r.len() - 1].t - r[0].t;
    assert!((span - 548.7).abs() < 0.05, "{span}");
    assert!((rep.rate_hz - 100.0).abs() < 2.0, "{}", rep.rate_hz);
    // GPS seconds: 1752003261.854 Unix-style GPST minus the GPS epoch 315964800.
    assert_eq!(r[0].t, 1_752_003_261.854 - 315_964_800.0);
    // Accelerometer before gyro: at rest acc_z is about +9.7 and the gyro is small.
    assert!((9.0..10.5).contains(&r[0].accel.z), "{}", r[0].accel.z);
    assert!(r[0].gyro.norm() < 0.1);
    eprintln!("car IMU findings: {:?}", rep.counts);
}

#[test]
fn rtklib_car_pos_has_2197_epochs_2189_fixed() {
    let path = real_data("rtklib-car-drive/gnss.pos");
    let (fixes, rep) = vimu_io::formats::read_rtklib_pos(&path, &ValidationConfig::strict()).unwrap();
    assert_eq!(fixes.len(), 2197);
    assert_eq!(
        fixes.iter().filter(|f| f.status == GnssStatus::Fixed).count(),
        2189
    );
    assert!((rep.rate_hz - 4.0).abs() < 1e-6, "{}", rep.rate_hz);
    let f = &fixes[0];
    assert!((f.lat.to_degrees() - 40.0966268).abs() < 1e-12);
    assert!((f.lon.to_degrees() + 105.1474483).abs() < 1e-12);
    assert_eq!(f.h, 1601.474);
    assert_eq!(f.num_sats, 21);
    assert_eq!(f.std_ned.x, 0.0098995);
    // vu = 0.009 up is vel_d = -0.009.
    let v = f.vel_ned.unwrap();
    assert_eq!((v.x, v.y, v.z), (0.01, -0.002, -0.009));
    // 2025/07/08 19:34:18.499 GPST in GPS seconds; same scale as the IMU stamps.
    let t0 = vimu_io::time::gpst_calendar_to_gps(2025, 7, 8, 19, 34, 18.499);
    assert_eq!(f.t, t0);
    let imu_t0 = 1_752_003_261.854 - 315_964_800.0;
    assert!((imu_t0 - f.t).abs() < 10.0);
}
