//! `vimu nav --geometry`: a filter told another IMU's mounting and lever arm. At rest with an
//! error-free IMU the solution keeps the IMU's true attitude, so the attitude error against
//! a truth defined at the reference is exactly the mounting offset left out of the filter.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use vimu_core::traj::{Quadrature, Turntable, ideal_increments, uniform_times};
use vimu_core::{Euler, Geodetic, ImuSeries};
use vimu_io::sequence::{Generator, SequenceMeta};
use vimu_io::{GnssEntry, GnssFix, GnssStatus, ImuEntry, ImuRole, Sequence, TruthEntry, TruthSample};
use vimu_nav::pipeline::{ImuChoice, InitMode, RunSpec, Solver, run, scenario_from_sequence_as};
use vimu_nav::{EarthHandling, ImuStochastic, InputConfig, SolveMode};

/// The checkout's sensor profiles.
const PROFILES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/profiles");

const YAW_DEG: f64 = 30.0;
const OFFSET_DEG: f64 = 1.4;

/// A level vehicle at rest for `seconds`, the low-cost IMU yawed by [`OFFSET_DEG`] against the
/// vehicle (and the reference), both at the vehicle reference point with the antenna.
fn static_sequence(seconds: f64) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vimu-nav-geometry-{}", std::process::id()));
    let pos = Geodetic::new(30.5_f64.to_radians(), 114.35_f64.to_radians(), 25.0);
    // Same-site IMUs: only the mounting differs.
    let rate = 200.0;
    let times = uniform_times(0.0, 1.0 / rate, (seconds * rate) as usize).unwrap();
    let imu = |yaw_deg: f64| {
        let tt = Turntable::stationary(pos, Euler::from_degrees(0.0, 0.0, yaw_deg), 0.0, seconds);
        ImuSeries::Increments(ideal_increments(&tt, &times, Quadrature::default()).unwrap())
    };
    let mut meta = SequenceMeta::new(
        "static",
        Generator::Program {
            program: "test".into(),
            version: "0".into(),
        },
        rate,
    );
    let mut low = ImuEntry::new("low.csv", ImuRole::Lowcost);
    low.mounting_rpy_deg = [0.0, 0.0, OFFSET_DEG];
    meta.imu = vec![low, ImuEntry::new("ref.csv", ImuRole::Reference)];
    meta.gnss = Some(GnssEntry {
        file: "gnss.csv".into(),
        antenna_lever_arm_m: [0.0; 3],
    });
    meta.truth = Some(TruthEntry {
        file: "truth.csv".into(),
        point: "reference_imu".into(),
    });
    std::fs::create_dir_all(&dir).unwrap();
    vimu_io::write_imu(dir.join("low.csv"), &imu(YAW_DEG + OFFSET_DEG)).unwrap();
    vimu_io::write_imu(dir.join("ref.csv"), &imu(YAW_DEG)).unwrap();
    let fixes: Vec<GnssFix> = (1..seconds as usize)
        .map(|k| GnssFix {
            t: k as f64,
            lat: pos.lat,
            lon: pos.lon,
            h: pos.h,
            std_ned: Vector3::repeat(0.02),
            status: GnssStatus::Fixed,
            num_sats: 0,
            vel_ned: None,
            std_vel: None,
        })
        .collect();
    vimu_io::write_gnss(dir.join("gnss.csv"), &fixes).unwrap();
    let truth: Vec<TruthSample> = times
        .iter()
        .step_by(20)
        .map(|&t| TruthSample {
            t,
            lat: pos.lat,
            lon: pos.lon,
            h: pos.h,
            vel_ned: Vector3::zeros(),
            roll: 0.0,
            pitch: 0.0,
            yaw: YAW_DEG.to_radians(),
        })
        .collect();
    vimu_io::write_truth(dir.join("truth.csv"), &truth).unwrap();
    Sequence::write_meta(&dir, &meta).unwrap();
    dir
}

/// Yaw, pitch, roll errors (deg) at every truth epoch of a run of the low-cost IMU.
fn attitude_errors(dir: &Path, told: Option<ImuRole>, solver: Solver) -> Vec<[f64; 3]> {
    let scn = scenario_from_sequence_as(
        dir,
        &ImuChoice::Role(ImuRole::Lowcost),
        told,
        &InputConfig::default(),
    )
    .unwrap();
    let profile = vimu_nav::pipeline::load_profile("lowcost", std::path::Path::new(PROFILES)).unwrap();
    let spec = RunSpec {
        solver,
        model: ImuStochastic::from_profile(&profile),
        init: InitMode::Truth,
        outage: None,
        use_gnss_velocity: false,
        smoother_mode: SolveMode::Batch,
        earth: EarthHandling::Compensated,
        vehicle: Default::default(),
    };
    let r = run(&scn, &spec).unwrap();
    r.errors.unwrap().err.iter().map(|e| [e[3], e[4], e[5]]).collect()
}

#[test]
fn a_mounting_offset_left_out_of_the_filter_is_the_attitude_error() {
    let dir = static_sequence(20.0);
    for solver in [Solver::Ins, Solver::Ekf] {
        let told = attitude_errors(&dir, Some(ImuRole::Reference), solver);
        let own = attitude_errors(&dir, None, solver);
        assert!(told.len() > 100, "{}", told.len());
        for (k, (a, b)) in told.iter().zip(&own).enumerate() {
            // Told the reference's (zero) mounting: the yaw error is the offset.
            assert!(
                (a[0] - OFFSET_DEG).abs() < 1e-6,
                "{solver:?} epoch {k}: yaw error {}",
                a[0]
            );
            assert!(
                a[1].abs() < 1e-6 && a[2].abs() < 1e-6,
                "{solver:?} epoch {k}: {a:?}"
            );
            // Told its own mounting: no error.
            assert!(b.iter().all(|x| x.abs() < 1e-6), "{solver:?} epoch {k}: {b:?}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
