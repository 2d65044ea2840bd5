//! The pair command on the real recordings of ../shared/data/real, read in place through the
//! configurations under experiments/real/pairs. No truth is recorded for these rigs; the
//! independent check is the rig itself: two recordings of one rig must give one rotation,
//! one lever arm and (where the low-cost error repeats) one gyro offset, within what the
//! estimates' own standard errors and the recordings' different motion allow.

use std::path::{Path, PathBuf};

use vimu_io::sequence::{ImuRole, Sequence};
use vimu_pair::{Alignment, PairConfig, build};

fn config(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../experiments/real/pairs")
        .join(rel)
}

fn pair(rel: &str) -> (Alignment, Sequence) {
    let cfg = PairConfig::load(&config(rel)).expect("config");
    let out = std::env::temp_dir().join(format!(
        "vimu-pair-real-{}-{}",
        rel.replace('/', "-"),
        std::process::id()
    ));
    let s = build(&cfg, &out).unwrap_or_else(|e| panic!("{rel}: {e}"));
    let seq = Sequence::open(&out).expect("a sequence folder");
    (s.alignment, seq)
}

fn angle_between(a: &Alignment, b: &Alignment) -> f64 {
    (a.rotation * b.rotation.inverse())
        .scaled_axis()
        .norm()
        .to_degrees()
}

#[test]
fn two_drives_of_the_wid_car_give_one_rig() {
    let (a, seq) = pair("wid-car/trial06.toml");
    let (b, _) = pair("wid-car/trial08.toml");
    // The DOT's own clock against the MRU-P's row count: an offset of 2299.67 s and 2600.80 s
    // (the DOT's clock had run that long), found to well under a millisecond.
    assert!(a.time_offset_s.std < 1e-3 && b.time_offset_s.std < 1e-3);
    // One rig: the DOT is turned about -94.5 deg in yaw and -1.8 deg in roll from the MRU-P.
    assert!(angle_between(&a, &b) < 0.5, "{} deg apart", angle_between(&a, &b));
    assert!(
        (a.rotation_rpy_deg[2] + 94.5).abs() < 1.5,
        "{:?}",
        a.rotation_rpy_deg
    );
    for k in 0..3 {
        let (la, lb) = (a.lever_arm_m[k].value, b.lever_arm_m[k].value);
        assert!((la - lb).abs() < 0.02, "lever arm axis {k}: {la} and {lb}");
        // The DOT's gyro offset repeats between power-ons to a few hundredths of a deg/s.
        let (ga, gb) = (
            a.gyro_offset_rad_s[k].to_degrees(),
            b.gyro_offset_rad_s[k].to_degrees(),
        );
        assert!(
            (ga - gb).abs() < 0.05,
            "gyro offset axis {k}: {ga} and {gb} deg/s"
        );
    }
    // The MRU-P rows are 100 Hz to within tens of ppm of the DOT's clock.
    assert!(a.clock_rate_ppm.value.abs() < 50.0 && b.clock_rate_ppm.value.abs() < 50.0);
    // The GNSS fixes of the MRU-P file come along on the DOT's clock, inside the pair's span.
    let gnss = seq.read_gnss().unwrap().expect("gnss.csv");
    let t = seq.read_imu(ImuRole::Lowcost).unwrap().unwrap().times();
    assert!(gnss.len() > 300, "{}", gnss.len());
    assert!(gnss[0].t >= t[0] && gnss[gnss.len() - 1].t <= t[t.len() - 1]);
}

#[test]
fn two_handheld_recordings_of_fusionportable_give_one_rig() {
    let (a, seq) = pair("fusionportable/handheld_room00.toml");
    let (b, _) = pair("fusionportable/handheld_room01.toml");
    // The ICM-20948's stamps lead the STIM300's by tens of milliseconds, differently in each
    // recording (the data set's README says so).
    for al in [&a, &b] {
        let tau = al.time_offset_s.value;
        assert!(tau < -0.01 && tau > -0.2, "{tau}");
        assert!(al.time_offset_s.std < 2e-3);
    }
    assert!((a.time_offset_s.value - b.time_offset_s.value).abs() > 3e-3);
    // The two IMUs' axes: about a degree apart, the same in both recordings.
    let tilt = a.rotation.scaled_axis().norm().to_degrees();
    assert!(tilt > 0.3 && tilt < 2.0, "{tilt}");
    assert!(angle_between(&a, &b) < 0.2, "{} deg apart", angle_between(&a, &b));
    let lc = seq.read_imu(ImuRole::Lowcost).unwrap().unwrap();
    let rf = seq.read_imu(ImuRole::Reference).unwrap().unwrap();
    assert_eq!(
        lc.times(),
        rf.times(),
        "the reference is written on the low-cost stamps"
    );
}
