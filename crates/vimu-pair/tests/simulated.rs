//! A pair made from known motion: what the pair command estimates against what was put in.
//!
//! The motion is analytic (sums of sines), so the rigid-body terms at the low-cost site are
//! exact: `w_L = C w`, `f_L = C (f + [dw/dt]x l + [w]x [w]x l)`. Tolerances follow from the
//! motion and the noise (see each test), with a margin of several standard errors.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use nalgebra::{Rotation3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use vimu_core::RateSample;
use vimu_core::attitude::skew;
use vimu_io::sequence::{ImuRole, Sequence};
use vimu_io::{ImuKind, ImuWriter};
use vimu_pair::signal::Stream;
use vimu_pair::{
    AlignOptions, ClockMode, PairConfig, PairError, RotationFrom, align, build, filter_reference,
};

/// Angular rate (rad/s) and its derivative at true time `t`, reference axes: nine sines per
/// axis at frequencies spread from 0.15 to 2.4 Hz, so that the rate magnitude repeats at no
/// lag (a few sines would make it nearly periodic). `speed` scales the frequencies and
/// `phase` shifts every term: another motion.
fn omega(t: f64, phase: f64, speed: f64) -> (Vector3<f64>, Vector3<f64>) {
    let mut w = Vector3::zeros();
    let mut dw = Vector3::zeros();
    for k in 0..9i32 {
        for ax in 0..3usize {
            let f = speed * 0.15 * 1.41f64.powi(k) * (1.0 + 0.097 * ax as f64);
            let a = 0.45 / (1.0 + 0.35 * k as f64);
            let ph = phase + 2.0 * PI * (0.618_034 * (3 * k as usize + ax) as f64).fract();
            let om = 2.0 * PI * f;
            w[ax] += a * (om * t + ph).sin();
            dw[ax] += a * om * (om * t + ph).cos();
        }
    }
    (w, dw)
}

/// Specific force at the reference site, reference axes, m/s².
fn force(t: f64) -> Vector3<f64> {
    Vector3::new(
        1.5 * (2.0 * PI * 0.31 * t).sin(),
        0.8 * (2.0 * PI * 0.53 * t + 1.0).sin(),
        -9.8 + 0.6 * (2.0 * PI * 1.1 * t).sin(),
    )
}

/// What is put into a pair.
struct Truth {
    /// Takes reference-axis vectors into the low-cost axes.
    c: Rotation3<f64>,
    /// Low-cost site from the reference's, reference axes, m.
    lever: Vector3<f64>,
    /// Low-cost stamp latency against true time, s.
    latency: f64,
    /// The reference's stamps: `s = origin + T (1 + eps)` for true time `T`.
    origin: f64,
    eps: f64,
    /// The low-cost accelerometer's offset, low-cost axes, m/s².
    accel_bias: Vector3<f64>,
}

impl Truth {
    fn standard() -> Self {
        Truth {
            c: Rotation3::from_euler_angles(2f64.to_radians(), -1f64.to_radians(), 90f64.to_radians()),
            lever: Vector3::new(0.12, -0.05, 0.08),
            latency: 0.0375,
            origin: 1000.0,
            eps: 3e-3,
            accel_bias: Vector3::zeros(),
        }
    }

    /// Low-cost stamp minus reference stamp of one motion, at low-cost stamp `t`.
    fn lag(&self, t: f64) -> f64 {
        t - (self.origin + (t - self.latency) * (1.0 + self.eps))
    }
}

fn lowcost(tr: &Truth, secs: f64, seed: u64) -> Stream {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (ng, na) = (Normal::new(0.0, 0.005).unwrap(), Normal::new(0.0, 0.05).unwrap());
    let (bg, ba) = (Vector3::new(0.01, -0.015, 0.008), tr.accel_bias);
    let mut s = Stream::default();
    for i in 0..(secs * 100.0) as usize {
        let t = i as f64 / 100.0;
        let tt = t - tr.latency;
        let (w, dw) = omega(tt, 0.0, 1.0);
        let f = force(tt) + (skew(&dw) + skew(&w) * skew(&w)) * tr.lever;
        let n = |d: &Normal<f64>, r: &mut ChaCha8Rng| Vector3::new(d.sample(r), d.sample(r), d.sample(r));
        s.t.push(t);
        s.gyro.push(tr.c * w + bg + n(&ng, &mut rng));
        s.accel.push(tr.c * f + ba + n(&na, &mut rng));
    }
    s
}

/// The reference over true times `t0..t1` at 200 Hz nominal, its stamps per `tr`; `jump`
/// adds a step of that many seconds to the stamps after the middle; `other` makes it record
/// another motion.
fn reference(tr: &Truth, t0: f64, t1: f64, jump: f64, other: bool, seed: u64) -> Stream {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (ng, na) = (Normal::new(0.0, 5e-4).unwrap(), Normal::new(0.0, 5e-3).unwrap());
    let s0 = tr.origin + t0 * (1.0 + tr.eps);
    let n = ((t1 - t0) * 200.0) as usize;
    let mut s = Stream::default();
    for j in 0..n {
        let stamp = s0 + j as f64 / 200.0;
        let tt = (stamp - tr.origin) / (1.0 + tr.eps);
        let (w, _) = if other {
            omega(tt, 1.3, 1.17)
        } else {
            omega(tt, 0.0, 1.0)
        };
        let nv = |d: &Normal<f64>, r: &mut ChaCha8Rng| Vector3::new(d.sample(r), d.sample(r), d.sample(r));
        s.t.push(stamp + if j > n / 2 { jump } else { 0.0 });
        s.gyro.push(w + nv(&ng, &mut rng));
        s.accel.push(force(tt) + nv(&na, &mut rng));
    }
    s
}

fn separate() -> AlignOptions {
    AlignOptions {
        clock: ClockMode::Separate,
        ..AlignOptions::default()
    }
}

#[test]
fn offset_rate_rotation_and_lever_arm_come_back() {
    let tr = Truth::standard();
    let lc = lowcost(&tr, 120.0, 1);
    let rf = reference(&tr, -5.0, 126.0, 0.0, false, 2);
    check_recovery(&tr, &lc, &rf, &separate());
    // An accelerometer offset: the rotation from the rates alone is unmoved by it.
    let tr = Truth {
        accel_bias: Vector3::new(0.1, -0.05, 0.2),
        ..Truth::standard()
    };
    let lc = lowcost(&tr, 120.0, 1);
    let gyro = AlignOptions {
        rotation: RotationFrom::Gyro,
        ..separate()
    };
    check_recovery(&tr, &lc, &rf, &gyro);
}

#[test]
fn with_gravity_an_accelerometer_offset_tilts_the_fit_by_less_than_offset_over_g() {
    let tr = Truth {
        accel_bias: Vector3::new(0.1, -0.05, 0.2),
        ..Truth::standard()
    };
    let lc = lowcost(&tr, 120.0, 1);
    let rf = reference(&tr, -5.0, 126.0, 0.0, false, 2);
    let al = align(&lc, &filter_reference(&lc, &rf), &separate()).expect("aligns");
    let err = (al.rotation * tr.c.inverse()).scaled_axis().norm();
    // Gravity is along the low-cost IMU's y axis (C turns the reference's z there), so the
    // offset's part across it, (0.1, 0.2) m/s², would tilt a fit to the specific forces alone
    // by |b_perp| / g = 1.3 deg. Weighted by their residual variances (the offset inflates the
    // accelerometers'), the rich rotation here outweighs them: the tilt stays a fraction of it
    // (0.11 deg when measured), and it is there.
    let across = (0.1f64.powi(2) + 0.2f64.powi(2)).sqrt() / 9.8;
    assert!(
        err > 0.02 * across && err < 0.2 * across,
        "{} deg against {} deg",
        err.to_degrees(),
        across.to_degrees()
    );
}

fn check_recovery(tr: &Truth, lc: &Stream, rf: &Stream, opt: &AlignOptions) {
    let al = align(lc, &filter_reference(lc, rf), opt).expect("aligns");
    // Offset: the Cramer-Rao scale is the gyro noise over the rate of change of the motion,
    // 0.005 rad/s / (about 2 rad/s² rms x sqrt(36,000 axis samples)) = 1.3e-5 s; 0.2 ms is
    // 15 of them and a fiftieth of a low-cost interval.
    let want_tau = tr.lag(al.t_center);
    assert!(
        (al.time_offset_s.value - want_tau).abs() < 2e-4,
        "{} vs {want_tau}",
        al.time_offset_s.value
    );
    // Rate: the offset's error over the span's lever, 1.3e-5 s x sqrt(12) / 120 s = 0.4 ppm;
    // 5 ppm against the 3000 ppm put in.
    assert!(
        (al.clock_rate_ppm.value + tr.eps * 1e6).abs() < 5.0,
        "{}",
        al.clock_rate_ppm.value
    );
    // Rotation: 0.005 rad/s / (0.35 rad/s rms x sqrt(12,000)) = 1.3e-4 rad per axis; 0.03 deg
    // is four of them.
    let err = (al.rotation * tr.c.inverse()).scaled_axis().norm().to_degrees();
    assert!(err < 0.03, "rotation off by {err} deg");
    // Lever arm: 0.05 m/s² / (about 1 rad/s² of rigid-body terms x sqrt(12,000)) = 0.5 mm;
    // 3 mm.
    for k in 0..3 {
        assert!(al.lever_arm_estimated[k], "axis {k} estimated");
        assert!(
            (al.lever_arm_m[k].value - tr.lever[k]).abs() < 3e-3,
            "{k}: {:?}",
            al.lever_arm_m[k]
        );
    }
    // The standard errors are of the size the errors are (jackknife, not white-noise theory).
    assert!(
        al.time_offset_s.std > 0.0 && al.time_offset_s.std < 1e-4,
        "{:?}",
        al.time_offset_s
    );
    assert!((al.time_offset_s.value - want_tau).abs() < 5.0 * al.time_offset_s.std.max(1e-5));
    // Gyro residual: the low-cost white noise alone.
    for k in 0..3 {
        assert!(
            (al.gyro_residual_rms[k] - 0.005).abs() < 5e-4,
            "{:?}",
            al.gyro_residual_rms
        );
    }
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vimu-pair-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(path: &Path, s: &Stream) {
    let mut w = ImuWriter::create(path, ImuKind::Rates).unwrap();
    for i in 0..s.len() {
        w.push_rate(&RateSample {
            t: s.t[i],
            gyro: s.gyro[i],
            accel: s.accel[i],
        })
        .unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn the_written_folder_holds_the_reference_at_the_lowcost_motion() {
    let tr = Truth::standard();
    let dir = tmp("folder");
    write(&dir.join("lc.csv"), &lowcost(&tr, 60.0, 3));
    write(&dir.join("rf.csv"), &reference(&tr, -3.0, 63.0, 0.0, false, 4));
    let cfg_path = dir.join("p.toml");
    std::fs::write(
        &cfg_path,
        "[lowcost]\nfile = \"lc.csv\"\nformat = \"vimu\"\n[reference]\nfile = \"rf.csv\"\nformat = \"vimu\"\n\
         mounting_rpy_deg = [0.0, 0.0, 180.0]\n[align]\nclock = \"separate\"\n",
    )
    .unwrap();
    let cfg = PairConfig::load(&cfg_path).unwrap();
    let out = dir.join("seq");
    let s = build(&cfg, &out).expect("builds");
    let seq = Sequence::open(&out).expect("a sequence folder");
    let lc = seq.read_imu(ImuRole::Lowcost).unwrap().unwrap().to_rates();
    let rf = seq.read_imu(ImuRole::Reference).unwrap().unwrap().to_rates();
    assert_eq!(lc.len(), rf.len());
    assert_eq!(lc.len(), s.samples);
    assert!(s.samples > 5900, "{}", s.samples);
    // Each written reference sample is the motion at the low-cost sample's true time, to the
    // reference's own noise after the 45 Hz filter (5e-4 x sqrt(0.45) = 3.4e-4 rad/s); a
    // stamp error of one low-cost interval would show as about 0.02 rad/s.
    let mut sq = 0.0;
    for r in &rf {
        let (w, _) = omega(r.t - tr.latency, 0.0, 1.0);
        sq += (r.gyro - w).norm_squared() / 3.0;
    }
    let rms = (sq / rf.len() as f64).sqrt();
    assert!(
        rms < 4.5e-4,
        "resampled reference off the motion by {rms} rad/s rms"
    );
    // The low-cost mounting is the reference's mounting after the estimated rotation.
    let e = &seq
        .meta
        .imu
        .iter()
        .find(|e| e.role == ImuRole::Lowcost)
        .unwrap()
        .mounting_rpy_deg;
    let want = Rotation3::from_euler_angles(0.0, 0.0, PI) * tr.c.inverse();
    let got = vimu_core::Euler::from_degrees(e[0], e[1], e[2]).to_dcm();
    let err = (Rotation3::from_matrix_unchecked(got) * want.inverse())
        .scaled_axis()
        .norm();
    assert!(
        err.to_degrees() < 0.05,
        "mounting off by {} deg",
        err.to_degrees()
    );
    for f in ["pair.toml", "report.md", "pair.png", "pair.svg", "meta.toml"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn recordings_without_common_time_are_refused() {
    let tr = Truth {
        origin: 500.0,
        ..Truth::standard()
    };
    let lc = lowcost(&tr, 60.0, 5);
    let rf = reference(&tr, 0.0, 60.0, 0.0, false, 6);
    let opt = AlignOptions::default(); // one clock: lags within 1 s
    let e = align(&lc, &filter_reference(&lc, &rf), &opt).unwrap_err();
    assert!(matches!(e, PairError::NoOverlap(_)), "{e}");
    assert!(e.to_string().contains("clock = \"separate\""), "{e}");
}

#[test]
fn recordings_of_different_motion_are_refused() {
    let tr = Truth::standard();
    let lc = lowcost(&tr, 80.0, 7);
    let rf = reference(&tr, -2.0, 82.0, 0.0, true, 8);
    let e = align(&lc, &filter_reference(&lc, &rf), &separate()).unwrap_err();
    assert!(matches!(e, PairError::Uncorrelated(_)), "{e}");
}

#[test]
fn a_clock_that_jumps_is_refused() {
    // 0.4 s half-way: no offset and rate describe both halves.
    let tr = Truth {
        eps: 0.0,
        ..Truth::standard()
    };
    let lc = lowcost(&tr, 160.0, 9);
    let rf = reference(&tr, -3.0, 163.0, 0.4, false, 10);
    let e = align(&lc, &filter_reference(&lc, &rf), &separate()).unwrap_err();
    assert!(matches!(e, PairError::RateMismatch(_)), "{e}");
}
