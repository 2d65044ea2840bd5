//! The sequence folder layout: round trips, meta, opening, streaming writers.

mod common;

use common::*;
use nalgebra::Vector3;
use proptest::prelude::*;
use vimu_core::{ImuSeries, RateSample};
use vimu_io::sequence::*;
use vimu_io::{Error, FindingKind};

fn fix(k: usize, vel: bool) -> GnssFix {
    let t = 1000.0 + k as f64 * 0.25;
    GnssFix {
        t,
        lat: (40.0966268f64 + 1e-6 * k as f64).to_radians(),
        lon: (-105.1474483f64 - 1e-6 * k as f64).to_radians(),
        h: 1601.474 + 0.001 * k as f64,
        std_ned: Vector3::new(0.0098995, 0.0098995, 0.01),
        status: [
            GnssStatus::Fixed,
            GnssStatus::Float,
            GnssStatus::Single,
            GnssStatus::None,
        ][k % 4],
        num_sats: 21 - (k % 3) as u32,
        vel_ned: vel.then(|| Vector3::new(0.01, -0.002, -0.009 * k as f64)),
        std_vel: vel.then(|| Vector3::new(0.0586899, 0.0586899, 0.0586899)),
    }
}

fn truth(k: usize) -> TruthSample {
    let t = 100.0 + k as f64 * 0.005;
    TruthSample {
        t,
        lat: (30.5 + 1e-7 * k as f64).to_radians(),
        lon: 114.25f64.to_radians() + 1e-9 * k as f64,
        h: 20.0 + (t * 0.3).sin(),
        vel_ned: Vector3::new(10.0 * (t * 0.1).cos(), 10.0 * (t * 0.1).sin(), 0.01),
        roll: 0.01 * (t * 3.0).sin(),
        pitch: -0.02 * (t * 2.0).cos(),
        yaw: (t * 0.1) % std::f64::consts::TAU - std::f64::consts::PI,
    }
}

#[test]
fn imu_rates_round_trip_bit_identical() {
    let d = TempDir::new("seq");
    let s = rates(2000);
    write_imu(d.join("imu_lowcost.csv"), &ImuSeries::Rates(s.clone())).unwrap();
    let text = std::fs::read_to_string(d.join("imu_lowcost.csv")).unwrap();
    assert!(text.starts_with(RATE_HEADER));
    assert_eq!(text.lines().count(), 2001);
    match read_imu(d.join("imu_lowcost.csv")).unwrap() {
        ImuSeries::Rates(r) => same_rates(&s, &r),
        _ => panic!("rates header must read as rates"),
    }
}

#[test]
fn imu_increments_round_trip_bit_identical() {
    let d = TempDir::new("seq");
    let s = increments(2000);
    write_imu(d.join("imu_reference.csv"), &ImuSeries::Increments(s.clone())).unwrap();
    match read_imu(d.join("imu_reference.csv")).unwrap() {
        ImuSeries::Increments(r) => same_increments(&s, &r),
        _ => panic!("increment header must read as increments"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn imu_any_finite_values_round_trip(vals in prop::collection::vec(
        (any::<f64>(), any::<f64>(), any::<f64>(), any::<f64>(), any::<f64>(), any::<f64>()), 1..40)) {
        let d = TempDir::new("prop");
        // Any finite bits at all (subnormals, 1e308), stamps increasing.
        let clean = |x: f64| if x.is_finite() { x } else { 0.5 };
        let s: Vec<RateSample> = vals.iter().enumerate().map(|(k, v)| RateSample {
            t: k as f64 * 0.01,
            gyro: Vector3::new(clean(v.0), clean(v.1), clean(v.2)),
            accel: Vector3::new(clean(v.3), clean(v.4), clean(v.5)),
        }).collect();
        let p = d.join("imu.csv");
        write_imu(&p, &ImuSeries::Rates(s.clone())).unwrap();
        // Arbitrary values trip the unit checks: read with repairs reported, no rescaling
        // is possible to check here, so compare via the lenient reader only when clean.
        let cfg = vimu_io::ValidationConfig { saturation_run: 0, accel_g_band: (f64::NAN, f64::NAN),
            gyro_deg_p95_rad_s: f64::INFINITY, gyro_deg_max_rad_s: f64::INFINITY, ..Default::default() };
        let (r, _) = read_imu_with(&p, &cfg).unwrap();
        match r { ImuSeries::Rates(r) => same_rates(&s, &r), _ => panic!() }
    }
}

#[test]
fn gnss_round_trip_with_and_without_velocity() {
    let d = TempDir::new("seq");
    for vel in [false, true] {
        let fixes: Vec<GnssFix> = (0..500).map(|k| fix(k, vel)).collect();
        let p = d.join("gnss.csv");
        write_gnss(&p, &fixes).unwrap();
        let back = read_gnss(&p).unwrap();
        assert_eq!(back.len(), fixes.len());
        for (a, b) in fixes.iter().zip(&back) {
            // Radians that came from degrees come back bit-identical.
            assert_eq!(a.lat.to_bits(), b.lat.to_bits());
            assert_eq!(a.lon.to_bits(), b.lon.to_bits());
            assert_eq!(a, b);
        }
    }
}

#[test]
fn gnss_velocity_may_be_missing_in_some_rows() {
    let d = TempDir::new("seq");
    let fixes: Vec<GnssFix> = (0..10).map(|k| fix(k, k % 2 == 0)).collect();
    write_gnss(d.join("gnss.csv"), &fixes).unwrap();
    assert_eq!(read_gnss(d.join("gnss.csv")).unwrap(), fixes);
}

#[test]
fn truth_round_trip() {
    let d = TempDir::new("seq");
    let s: Vec<TruthSample> = (0..3000).map(truth).collect();
    write_truth(d.join("truth.csv"), &s).unwrap();
    let back = read_truth(d.join("truth.csv")).unwrap();
    assert_eq!(back.len(), s.len());
    let mut exact = 0;
    for (a, b) in s.iter().zip(&back) {
        assert_eq!(a.t.to_bits(), b.t.to_bits());
        assert_eq!(a.h.to_bits(), b.h.to_bits());
        assert_eq!(bits(&a.vel_ned), bits(&b.vel_ned));
        // Radian values computed in radians: at most one ulp off where no f64 of degrees
        // converts to them, and a second round trip is then bit-identical.
        for (x, y) in [
            (a.lat, b.lat),
            (a.lon, b.lon),
            (a.roll, b.roll),
            (a.pitch, b.pitch),
            (a.yaw, b.yaw),
        ] {
            assert!(ulps(x, y) <= 1, "{x} {y}");
            exact += (x == y) as usize;
        }
    }
    assert!(exact > 5 * s.len() * 9 / 10, "{exact}");
    write_truth(d.join("truth2.csv"), &back).unwrap();
    assert_eq!(read_truth(d.join("truth2.csv")).unwrap(), back);
}

fn full_meta() -> SequenceMeta {
    let mut m = SequenceMeta::new(
        "campus-01",
        Generator::Program {
            program: "vimu-sim".into(),
            version: "0.1.0".into(),
        },
        200.0,
    );
    m.seed = Some(42);
    let mut lc = ImuEntry::new("imu_lowcost.csv", ImuRole::Lowcost);
    lc.profile = Some("adis16465".into());
    lc.mounting_rpy_deg = [0.5, -1.0, 90.0];
    lc.lever_arm_m = [0.1, -0.2, 0.3];
    lc.time_offset_s = -0.125;
    let mut rf = ImuEntry::new("imu_reference.csv", ImuRole::Reference);
    let mut noise = toml::Table::new();
    noise.insert("gyro_arw_deg_sqrt_h".into(), toml::Value::Float(0.003));
    rf.noise = Some(noise);
    m.imu = vec![lc, rf, ImuEntry::new("imu_ideal.csv", ImuRole::Ideal)];
    m.gnss = Some(GnssEntry {
        file: "gnss.csv".into(),
        antenna_lever_arm_m: [0.0, -0.05, -0.65],
    });
    m.truth = Some(TruthEntry {
        file: "truth.csv".into(),
        point: "reference_imu".into(),
    });
    m.extra
        .insert("scenario".into(), toml::Value::String("campus".into()));
    m
}

#[test]
fn meta_round_trips_through_toml() {
    let m = full_meta();
    let text = m.to_toml();
    assert_eq!(SequenceMeta::from_toml(&text).unwrap(), m);
    let mut real = m.clone();
    real.generator = Generator::Real;
    real.seed = None;
    let text = real.to_toml();
    assert!(text.contains("generator = \"real\""), "{text}");
    assert_eq!(SequenceMeta::from_toml(&text).unwrap(), real);
}

#[test]
fn meta_minimal_file_gets_defaults() {
    let m = SequenceMeta::from_toml(
        "name = \"s\"\ngenerator = \"real\"\nrate_hz = 100.0\n[[imu]]\nfile = \"a.csv\"\nrole = \"lowcost\"\n",
    )
    .unwrap();
    assert_eq!(m.time_scale, TimeScale::Relative);
    assert_eq!(m.imu[0].lever_arm_m, [0.0; 3]);
    assert_eq!(m.imu[0].time_offset_s, 0.0);
    assert!(SequenceMeta::from_toml("name = \"s\"\ngenerator = \"sim\"\nrate_hz = 1.0\n").is_err());
}

#[test]
fn whole_sequence_writes_and_opens() {
    let d = TempDir::new("seq");
    let dir = d.join("seq-0001");
    let m = full_meta();
    Sequence::write_meta(&dir, &m).unwrap();
    // Missing files are all named in one error.
    let e = Sequence::open(&dir).unwrap_err();
    let msg = e.to_string();
    for f in [
        "imu_lowcost.csv",
        "imu_reference.csv",
        "imu_ideal.csv",
        "gnss.csv",
        "truth.csv",
    ] {
        assert!(msg.contains(f), "{msg}");
    }
    assert!(matches!(e, Error::Sequence { .. }));
    let r = rates(400);
    for f in ["imu_lowcost.csv", "imu_reference.csv", "imu_ideal.csv"] {
        write_imu(dir.join(f), &ImuSeries::Rates(r.clone())).unwrap();
    }
    write_gnss(
        dir.join("gnss.csv"),
        &(0..8).map(|k| fix(k, true)).collect::<Vec<_>>(),
    )
    .unwrap();
    write_truth(dir.join("truth.csv"), &(0..400).map(truth).collect::<Vec<_>>()).unwrap();
    let s = Sequence::open(&dir).unwrap();
    assert_eq!(s.meta, m);
    assert_eq!(s.read_imu(ImuRole::Lowcost).unwrap().unwrap().len(), 400);
    assert!(s.read_imu(ImuRole::Virtual).unwrap().is_none());
    assert_eq!(s.read_gnss().unwrap().unwrap().len(), 8);
    assert_eq!(s.read_truth().unwrap().unwrap().len(), 400);
    let seqs = open_dataset(d.path()).unwrap();
    assert_eq!(seqs.len(), 1);
    assert_eq!(seqs[0].meta.name, "campus-01");
}

#[test]
fn bad_meta_is_reported_clearly() {
    let d = TempDir::new("seq");
    let e = Sequence::open(d.path()).unwrap_err().to_string();
    assert!(e.contains("meta.toml"), "{e}");
    d.write("meta.toml", "name = \"x\"\ngenerator = \"real\"\nrate_hz = -5\n[[imu]]\nfile = \"../a.csv\"\nrole = \"lowcost\"\n[[imu]]\nfile = \"b.csv\"\nrole = \"lowcost\"\n");
    let e = Sequence::open(d.path()).unwrap_err().to_string();
    assert!(e.contains("rate_hz -5"), "{e}");
    assert!(e.contains("2 IMUs have role Lowcost"), "{e}");
    assert!(e.contains("plain path"), "{e}");
    d.write("meta.toml", "name = \"x\"\nrate_hz = 5\n");
    let e = Sequence::open(d.path()).unwrap_err().to_string();
    assert!(e.contains("generator"), "{e}");
}

#[test]
fn imu_writer_is_atomic() {
    let d = TempDir::new("seq");
    let p = d.join("imu_lowcost.csv");
    let mut w = ImuWriter::create(&p, ImuKind::Rates).unwrap();
    for s in rates(50_000) {
        w.push_rate(&s).unwrap();
    }
    // Mid-write: data exist only under a temporary name.
    assert!(!p.exists());
    let names: Vec<String> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 1);
    assert!(names[0].starts_with(".imu_lowcost.csv.partial"), "{names:?}");
    assert_eq!(w.count(), 50_000);
    assert_eq!(w.finish().unwrap(), p);
    assert_eq!(read_imu(&p).unwrap().len(), 50_000);
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);

    // Dropped without finish: nothing is left, the old file under the name is untouched.
    let mut w = ImuWriter::create(&p, ImuKind::Rates).unwrap();
    w.push_rate(&rates(1)[0]).unwrap();
    drop(w);
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    assert_eq!(read_imu(&p).unwrap().len(), 50_000);
}

#[test]
fn imu_writer_refuses_bad_samples() {
    let d = TempDir::new("seq");
    let mut w = ImuWriter::create(d.join("a.csv"), ImuKind::Rates).unwrap();
    let mut s = rates(2);
    w.push_rate(&s[1]).unwrap();
    assert!(matches!(w.push_rate(&s[0]), Err(Error::Write { index: 1, .. })));
    s[1].t += 1.0;
    s[1].gyro.y = f64::NAN;
    assert!(w.push_rate(&s[1]).unwrap_err().to_string().contains("non-finite"));
    assert!(w.push_increment(&increments(1)[0]).is_err());
}

#[test]
fn imu_header_decides_kind_and_wrong_header_is_an_error() {
    let d = TempDir::new("seq");
    let p = d.write("x.csv", "t,gx,gy,gz,ax,ay,az\n0,0,0,0,0,0,9.8\n");
    let e = read_imu(&p).unwrap_err();
    assert!(matches!(e, Error::Parse { line: 1, .. }), "{e}");
    let p = d.write("y.csv", &format!("{RATE_HEADER}\n"));
    assert!(matches!(
        read_imu(&p),
        Err(Error::Invalid {
            kind: FindingKind::EmptyFile,
            ..
        })
    ));
}
