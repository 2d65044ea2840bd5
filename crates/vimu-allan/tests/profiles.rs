//! The shipped profiles in `scenarios/profiles/` load, validate and carry the paper's Table I.

use std::path::PathBuf;

use vimu_allan::{ErrorModel, SensorProfile};

fn profiles_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/profiles")
}

#[test]
fn table_one_values() {
    // Paper Table I; SI values computed by hand: 1 deg/h = 4.8481368e-6 rad/s,
    // 1 deg/sqrt(h) = 2.9088821e-4 rad/sqrt(s), 1 mg = 9.80665e-3 m/s^2.
    let cases = [
        (
            "hguide-i300.toml",
            3.0 * 4.848_136_8e-6,
            0.15 * 2.908_882_1e-4,
            0.1 * 9.80665e-3,
        ),
        (
            "novatel-isa-100c.toml",
            0.05 * 4.848_136_8e-6,
            0.005 * 2.908_882_1e-4,
            0.02 * 9.80665e-3,
        ),
    ];
    for (file, gb, arw, ab) in cases {
        let p = SensorProfile::load(profiles_dir().join(file)).unwrap();
        assert_eq!(p.sample_rate_hz, 200.0, "{file}");
        let g = p.gyro.noise.si();
        let a = p.accel.noise.si();
        for i in 0..3 {
            assert!((g.b[i] / gb - 1.0).abs() < 1e-7, "{file}");
            assert!((g.n[i] / arw - 1.0).abs() < 1e-7, "{file}");
            assert!((a.b[i] / ab - 1.0).abs() < 1e-9, "{file}");
        }
        assert!(!p.sources.is_empty());
        assert!(ErrorModel::new(&p, 200.0, 0).is_ok());
    }
}

#[test]
fn every_shipped_profile_loads() {
    let mut n = 0;
    for entry in std::fs::read_dir(profiles_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let p = SensorProfile::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(!p.name.is_empty());
            n += 1;
        }
    }
    assert!(n >= 2);
}
