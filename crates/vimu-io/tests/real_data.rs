//! The shared real recordings read without error, with the counts, rates and units their
//! README states.

mod common;

use common::real_data;
use vimu_core::ImuSeries;
use vimu_io::convert::{ImuFormat, read_any};
use vimu_io::formats::{
    TextImuSpec, WID_MRU_RATE_HZ, read_text_imu, read_wid_mru, read_wid_mru_gnss, read_xsens_dot,
};
use vimu_io::validate::{Action, G0};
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

/// The values of trial02's second DOT data row (line 4; packet 1), as the file writes them.
const DOT_ROW_1: [f64; 7] = [
    848_112_901.0,
    0.7283525466918945,
    -0.8696855902671814,
    9.682496070861816,
    -0.8017897009849548,
    -0.5814303755760193,
    0.10217519104480743,
];

#[test]
fn wid_dot_trial02_keeps_16178_of_16179_rows_every_8333_us() {
    let path = real_data("wid-car/trial02_dot.csv.gz");
    let (s, rep) = read_xsens_dot(&path, &ValidationConfig::strict()).unwrap();
    let r = rates(s);
    assert_eq!(
        (rep.rows_read, rep.samples_kept, r.len()),
        (16_179, 16_178, 16_178)
    );
    // The all-zero first row (line 3, after `sep=,` and the header) is the one finding.
    assert_eq!(rep.counts.len(), 1, "{:?}", rep.counts);
    let f = &rep.findings[0];
    assert_eq!(
        (f.kind, f.line, f.action),
        (FindingKind::PlaceholderRow, Some(3), Action::Dropped)
    );
    // Stamps: SampleTimeFine µs / 1e6, every interval exactly 8333 µs.
    assert_eq!(r[0].t, DOT_ROW_1[0] / 1e6);
    assert_eq!(r[r.len() - 1].t, 982_915_842.0 / 1e6);
    for w in r.windows(2) {
        assert_eq!(
            (w[1].t * 1e6).round() - (w[0].t * 1e6).round(),
            8333.0,
            "at {}",
            w[0].t
        );
        assert!((w[1].t - w[0].t - 8333e-6).abs() < 1e-12);
        // The f64 nearest the count (count * 1e-6 misses it by an ulp on a third of the rows).
        assert_eq!(w[1].t, (w[1].t * 1e6).round() / 1e6);
    }
    assert!((rep.rate_hz - 1e6 / 8333.0).abs() < 1e-6, "{}", rep.rate_hz);
    // First kept sample: packet 1, accelerometer as is, gyro deg/s to rad/s as the generic
    // reader converts (v * π/180, which is what f64::to_radians computes).
    let v = DOT_ROW_1;
    assert_eq!([r[0].accel.x, r[0].accel.y, r[0].accel.z], [v[1], v[2], v[3]]);
    assert_eq!(
        [r[0].gyro.x, r[0].gyro.y, r[0].gyro.z],
        [v[4].to_radians(), v[5].to_radians(), v[6].to_radians()]
    );
    assert_eq!(r[0].gyro.x, -0.8017897009849548 * (std::f64::consts::PI / 180.0));
    // By name, as `vimu convert --from xsens_dot` and `[imu] format` read it.
    let (b, _) = read_any(
        &path,
        &ImuFormat::by_name("xsens_dot", None).unwrap(),
        &ValidationConfig::strict(),
    )
    .unwrap();
    assert_eq!(rates(b), r);
}

#[test]
fn wid_mru_trial02_has_13372_rows_at_the_nominal_100_hz() {
    let path = real_data("wid-car/trial02_mru.csv.gz");
    let (s, rep) = read_wid_mru(&path, WID_MRU_RATE_HZ, &ValidationConfig::strict()).unwrap();
    let r = rates(s);
    assert_eq!((rep.rows_read, r.len()), (13_372, 13_372));
    assert!(rep.is_clean(), "{:?}", rep.counts);
    // The file's Timestamp (0.1 s per row) is ignored: row k is at k / 100 s.
    for (k, x) in r.iter().enumerate() {
        assert_eq!(x.t, k as f64 / 100.0);
    }
    assert!((rep.rate_hz - 100.0).abs() < 1e-9, "{}", rep.rate_hz);
    // Row 0: -0.07,0.01225,1.0055 g and 0.06,-0.38,0.06 deg/s.
    assert_eq!(
        [r[0].accel.x, r[0].accel.y, r[0].accel.z],
        [-0.07 * G0, 0.01225 * G0, 1.0055 * G0]
    );
    assert_eq!(
        [r[0].gyro.x, r[0].gyro.y, r[0].gyro.z],
        [
            0.06f64.to_radians(),
            (-0.38f64).to_radians(),
            0.06f64.to_radians()
        ]
    );
    let (b, _) = read_any(
        &path,
        &ImuFormat::by_name("wid_mru", None).unwrap(),
        &ValidationConfig::strict(),
    )
    .unwrap();
    assert_eq!(rates(b), r);
}

#[test]
fn wid_mru_trial02_gnss_is_one_fix_per_change_of_position() {
    let path = real_data("wid-car/trial02_mru.csv.gz");
    // Independent count: the position fields as text, compared with the previous row's.
    let text = vimu_io::text::read_text(&path).unwrap();
    let mut want = Vec::new();
    let mut prev = None;
    for (k, line) in text.lines().skip(1).enumerate() {
        let pos: Vec<&str> = line.split(',').skip(1).take(3).collect();
        let no_fix = pos[0].parse::<f64>() == Ok(0.0) && pos[1].parse::<f64>() == Ok(0.0);
        if prev.as_ref() != Some(&pos) && !no_fix {
            want.push(k);
        }
        prev = Some(pos);
    }
    // 633 changes of latitude, longitude or height (587 of latitude alone), plus row 0.
    assert_eq!(want.len(), 634);
    let (fixes, rep) = read_wid_mru_gnss(&path, WID_MRU_RATE_HZ, 3.0, &ValidationConfig::strict()).unwrap();
    assert_eq!(
        fixes.iter().map(|f| f.t).collect::<Vec<_>>(),
        want.iter().map(|&k| k as f64 / 100.0).collect::<Vec<_>>()
    );
    assert_eq!((rep.rows_read, rep.samples_kept), (13_372, 634));
    // About 5 Hz; the intervals of 40 rows and more (stationary at the file's resolution) are gaps.
    assert!((rep.rate_hz - 5.0).abs() < 1e-9, "{}", rep.rate_hz);
    assert_eq!(rep.counts.keys().copied().collect::<Vec<_>>(), [FindingKind::Gap]);
    let f = &fixes[0];
    assert_eq!(
        (f.t, f.lat, f.lon, f.h),
        (
            0.0,
            32.7655346f64.to_radians(),
            35.0136362f64.to_radians(),
            457.79
        )
    );
    assert_eq!((f.std_ned.x, f.std_ned.y, f.std_ned.z), (3.0, 3.0, 3.0));
    assert_eq!(
        (f.status, f.num_sats, f.vel_ned, f.std_vel),
        (GnssStatus::Fixed, 0, None, None)
    );
    // The second fix: row 4, the first whose position differs.
    assert_eq!(fixes[1].t, 0.04);
}

#[test]
fn every_wid_trial_reads_strictly() {
    for trial in ["02", "03", "04", "06", "07", "08"] {
        let dot = real_data(&format!("wid-car/trial{trial}_dot.csv.gz"));
        let (s, rep) = read_xsens_dot(&dot, &ValidationConfig::strict()).unwrap();
        assert_eq!(s.len() + 1, rep.rows_read, "{trial}");
        assert_eq!(rep.count(FindingKind::PlaceholderRow), 1, "{trial}");
        let mru = real_data(&format!("wid-car/trial{trial}_mru.csv.gz"));
        let (s, rep) = read_wid_mru(&mru, WID_MRU_RATE_HZ, &ValidationConfig::strict()).unwrap();
        assert_eq!(s.len(), rep.rows_read, "{trial}");
        let (f, _) = read_wid_mru_gnss(&mru, WID_MRU_RATE_HZ, 3.0, &ValidationConfig::strict()).unwrap();
        assert!(f.len() > 400, "{trial}: {} fixes", f.len());
    }
}
