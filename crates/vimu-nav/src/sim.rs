//! Simulated truth for the navigation tests and benchmarks, made only from the lower layers:
//! vimu-core's analytic test drive and its exact ideal increments, vimu-allan's error
//! synthesis for the sensors, and Gaussian GNSS noise at the antenna. (The full simulator,
//! vimu-sim, writes sequence folders; this module is what the navigation crate needs to test
//! itself without it.)

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use vimu_allan::{ErrorModel, SensorProfile};
use vimu_core::earth::from_ned_offset;
use vimu_core::{
    AnalyticTrajectory, IncrementSample, NavState, Quadrature, Trajectory, ideal_increments, uniform_times,
};
use vimu_io::{GnssFix, GnssStatus, TruthSample};

use crate::NavError;

/// What to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    /// Length of the drive, s (the 600 s analytic test drive, continued periodically).
    pub duration_s: f64,
    pub imu_rate_hz: f64,
    pub gnss_rate_hz: f64,
    /// GNSS noise 1σ, N E D, m (also written as each fix's deviation).
    pub gnss_std: Vector3<f64>,
    /// Antenna relative to the IMU, body frame, m.
    pub lever_arm: Vector3<f64>,
    pub seed: u64,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            duration_s: 600.0,
            imu_rate_hz: 200.0,
            gnss_rate_hz: 1.0,
            gnss_std: Vector3::new(0.02, 0.02, 0.04),
            lever_arm: Vector3::new(0.5, -0.3, -1.2),
            seed: 1,
        }
    }
}

/// A simulated run: exact ideal increments, truth at the IMU rate, GNSS fixes.
#[derive(Clone, Debug, PartialEq)]
pub struct SimData {
    pub ideal: Vec<IncrementSample>,
    /// The true state at the start and after each increment.
    pub states: Vec<NavState>,
    pub truth: Vec<TruthSample>,
    pub gnss: Vec<GnssFix>,
}

fn err(e: impl std::fmt::Display) -> NavError {
    NavError::Input(format!("simulation: {e}"))
}

/// The analytic test drive (vimu-core), sampled as `cfg` says.
pub fn simulate_drive(cfg: &SimConfig) -> Result<SimData, NavError> {
    let mut tr = AnalyticTrajectory::test_drive();
    // Every component of the test drive is periodic in 300 s, so it extends to any length
    // (benchmarks run an hour of it).
    check_duration(cfg)?;
    tr.end = tr.start + cfg.duration_s;
    simulate(&tr, cfg)
}

fn check_duration(cfg: &SimConfig) -> Result<(), NavError> {
    if !(cfg.duration_s.is_finite() && cfg.duration_s > 0.0) {
        return Err(err(format!("duration {} s is not positive", cfg.duration_s)));
    }
    Ok(())
}

/// Any trajectory from its start time, sampled as `cfg` says (`cfg.duration_s` of it).
pub fn simulate<T: Trajectory>(tr: &T, cfg: &SimConfig) -> Result<SimData, NavError> {
    check_duration(cfg)?;
    let dt = 1.0 / cfg.imu_rate_hz;
    let n = (cfg.duration_s * cfg.imu_rate_hz).round() as usize;
    let times = uniform_times(tr.start_time(), dt, n).map_err(err)?;
    let ideal = ideal_increments(tr, &times, Quadrature::default()).map_err(err)?;
    let mut states = Vec::with_capacity(times.len());
    let mut truth = Vec::with_capacity(times.len());
    for &t in &times {
        let p = tr.state(t).map_err(err)?;
        states.push(p.nav_state());
        truth.push(TruthSample {
            t,
            ..TruthSample::from_point(&p)
        });
    }
    let gnss = draw_gnss(&states, cfg, cfg.seed)?;
    Ok(SimData {
        ideal,
        states,
        truth,
        gnss,
    })
}

/// GNSS fixes at the antenna of true states sampled at the IMU rate, every
/// `imu_rate_hz / gnss_rate_hz` states, with noise drawn from `seed` (a Monte Carlo draws a
/// new realization per run).
pub fn draw_gnss(states: &[NavState], cfg: &SimConfig, seed: u64) -> Result<Vec<GnssFix>, NavError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let every = (cfg.imu_rate_hz / cfg.gnss_rate_hz).round() as usize;
    let mut gnss = Vec::new();
    for s in states.iter().step_by(every.max(1)).skip(1) {
        let noise = Vector3::from_fn(|i, _| {
            let z: f64 = StandardNormal.sample(&mut rng);
            cfg.gnss_std[i] * z
        });
        let pos = from_ned_offset(&s.pos, &(s.att * cfg.lever_arm + noise)).map_err(err)?;
        gnss.push(GnssFix {
            t: s.t,
            lat: pos.lat,
            lon: pos.lon,
            h: pos.h,
            std_ned: cfg.gnss_std,
            status: GnssStatus::Fixed,
            num_sats: 20,
            vel_ned: None,
            std_vel: None,
        });
    }
    Ok(gnss)
}

/// The increments a sensor with `profile` would give (unit drawn from `seed`): the mean rates
/// of the ideal increments through vimu-allan's [`ErrorModel`].
pub fn corrupt(
    ideal: &[IncrementSample],
    profile: &SensorProfile,
    seed: u64,
) -> Result<Vec<IncrementSample>, NavError> {
    let rate = ideal.first().map(|s| 1.0 / s.dt).unwrap_or(1.0);
    let mut m = ErrorModel::new(profile, rate, seed).map_err(err)?;
    Ok(ideal
        .iter()
        .map(|s| {
            let (g, a) = m.apply((s.dtheta / s.dt).into(), (s.dvel / s.dt).into());
            IncrementSample {
                t: s.t,
                dt: s.dt,
                dtheta: Vector3::from(g) * s.dt,
                dvel: Vector3::from(a) * s.dt,
            }
        })
        .collect())
}

/// Writes a sequence folder of a simulated run: the increments `imu` as the low-cost IMU
/// (`imu_lowcost.csv`, mounted along the vehicle axes, `imu_lever` from the vehicle reference
/// point), the fixes at the antenna `cfg.lever_arm` from the IMU, and the truth (the IMU's
/// own states) at the vehicle reference point: consistent where `imu_lever` is zero, else
/// off by it.
pub fn write_sequence(
    dir: &std::path::Path,
    data: &SimData,
    imu: &[IncrementSample],
    cfg: &SimConfig,
    imu_lever: Vector3<f64>,
) -> Result<(), NavError> {
    use vimu_io::sequence::{Generator, SequenceMeta};
    use vimu_io::{GnssEntry, ImuEntry, ImuRole, Sequence, TruthEntry};
    let io = NavError::Data;
    let mut meta = SequenceMeta::new(
        "simulated-drive",
        Generator::Program {
            program: "vimu-nav sim".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        },
        cfg.imu_rate_hz,
    );
    let mut entry = ImuEntry::new("imu_lowcost.csv", ImuRole::Lowcost);
    entry.lever_arm_m = imu_lever.into();
    meta.imu = vec![entry];
    meta.gnss = Some(GnssEntry {
        file: "gnss.csv".into(),
        antenna_lever_arm_m: (imu_lever + cfg.lever_arm).into(),
    });
    meta.truth = Some(TruthEntry {
        file: "truth.csv".into(),
        point: "vehicle".into(),
    });
    std::fs::create_dir_all(dir).map_err(|e| NavError::Io {
        path: dir.to_path_buf(),
        what: e.to_string(),
    })?;
    vimu_io::write_imu(
        dir.join("imu_lowcost.csv"),
        &vimu_core::ImuSeries::Increments(imu.to_vec()),
    )
    .map_err(io)?;
    vimu_io::write_gnss(dir.join("gnss.csv"), &data.gnss).map_err(io)?;
    vimu_io::write_truth(dir.join("truth.csv"), &data.truth).map_err(io)?;
    Sequence::write_meta(dir, &meta).map_err(io)
}

/// An initial state drawn around the true one with the given 1σ (NED position m, NED
/// velocity m/s, attitude error angles rad), as a consistent filter must be started.
pub fn perturbed_initial(
    truth: &NavState,
    std_pos: Vector3<f64>,
    std_vel: Vector3<f64>,
    std_att: Vector3<f64>,
    seed: u64,
) -> Result<crate::InitialState, NavError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draw = |s: &Vector3<f64>| {
        Vector3::from_fn(|i, _| {
            let z: f64 = StandardNormal.sample(&mut rng);
            s[i] * z
        })
    };
    let (dp, dv, da) = (draw(&std_pos), draw(&std_vel), draw(&std_att));
    let mut s = *truth;
    s.pos = from_ned_offset(&truth.pos, &dp).map_err(err)?;
    s.vel_ned += dv;
    // The filter's convention: true = exp(φ) estimate, so the estimate is exp(-φ) true.
    s.att = vimu_core::attitude::quat_from_rotvec(&(-da)) * truth.att;
    Ok(crate::InitialState {
        state: s,
        std_pos,
        std_vel,
        std_att,
        imu_errors: Default::default(),
    })
}

/// The error of an estimate in the filter's state convention: `δr` (NED m), `δv`, `φ` with
/// `true = exp(φ) estimate`.
pub fn nav_error(est: &NavState, truth: &NavState) -> nalgebra::SVector<f64, 9> {
    let dr = vimu_core::earth::ned_offset(&truth.pos, &est.pos);
    let dv = est.vel_ned - truth.vel_ned;
    let phi = vimu_core::attitude::attitude_error(&truth.att, &est.att);
    let mut e = nalgebra::SVector::<f64, 9>::zeros();
    e.fixed_rows_mut::<3>(0).copy_from(&dr);
    e.fixed_rows_mut::<3>(3).copy_from(&dv);
    e.fixed_rows_mut::<3>(6).copy_from(&phi);
    e
}

/// The given initial state (KF-GINS style) at a true state, with the small uncertainty the
/// tests and benchmarks state: 5 cm, 0.05 m/s, 0.05/0.05/0.2 deg.
pub fn given_initial(truth: &NavState) -> crate::InitialState {
    crate::InitialState {
        state: *truth,
        std_pos: Vector3::repeat(0.05),
        std_vel: Vector3::repeat(0.05),
        std_att: Vector3::new(0.05, 0.05, 0.2).map(f64::to_radians),
        imu_errors: Default::default(),
    }
}
