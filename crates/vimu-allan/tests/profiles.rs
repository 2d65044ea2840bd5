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

#[test]
fn i300_synthesis_matches_its_profile() {
    // 10 min at the native 200 Hz, gyro and accel: every octave point up to tau = 5 s lies
    // within four standard errors (1/sqrt(2 edf), white-FM EDF) of the profile's theoretical
    // Allan deviation, and at tau = 0.005 s the deviation is N/sqrt(tau) of Table I's
    // 0.15 deg/sqrt(h) within 3 %.
    use vimu_allan::ci::edf_overlapping;
    use vimu_allan::{AllanOptions, allan_deviation, synthesize_static, theoretical_avar};
    let p = SensorProfile::load(profiles_dir().join("hguide-i300.toml")).unwrap();
    let n = 120_000;
    let s = synthesize_static(&p, 200.0, 11, n, [0.0; 3], [0.0, 0.0, -9.80665]).unwrap();
    let triads = [
        (p.gyro.noise.si(), &p.gyro.bias_instability_model, &s.gyro),
        (p.accel.noise.si(), &p.accel.bias_instability_model, &s.accel),
    ];
    for (terms, model, chans) in triads {
        for (axis, y) in chans.iter().enumerate() {
            let c = allan_deviation(y, 200.0, &AllanOptions::default()).unwrap();
            for pt in c.points.iter().filter(|pt| pt.tau <= 5.0) {
                let want = theoretical_avar(&terms, model, axis, pt.tau).sqrt();
                let tol = 4.0 / (2.0 * edf_overlapping(0, n + 1, pt.m)).sqrt();
                assert!(
                    (pt.adev / want - 1.0).abs() < tol,
                    "axis {axis} tau {}: {} vs {want}",
                    pt.tau,
                    pt.adev
                );
            }
        }
    }
    let c = allan_deviation(&s.gyro[0], 200.0, &AllanOptions::default()).unwrap();
    let arw = 0.15 * std::f64::consts::PI / 180.0 / 60.0;
    assert!((c.points[0].adev / (arw / 0.005f64.sqrt()) - 1.0).abs() < 0.03);
}
