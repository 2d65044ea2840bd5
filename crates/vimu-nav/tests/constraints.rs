//! Vehicle constraints of the EKF and of the GTSAM smoother on simulated data with the low-cost
//! profile: ZUPT at rest, NHC on a straight drive through a GNSS outage, the odometer's scale
//! factor.

use nalgebra::Vector3;
use vimu_core::IncrementSample;
use vimu_core::traj::{AnalyticTrajectory, Turntable};
use vimu_core::{Euler, Geodetic};
use vimu_io::GnssFix;
use vimu_nav::metrics::interpolate;
use vimu_nav::sim::{SimConfig, SimData, corrupt, draw_gnss, given_initial, nav_error, simulate};
use vimu_nav::{
    BiasMapping, Constraints, EkfConfig, ImuStochastic, InitialState, Nhc, Odometer, OdometerSample, PyGtsam,
    SmootherConfig, Zupt, run_ekf, run_smoother,
};

/// The checkout's sensor profiles.
const PROFILES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/profiles");

#[derive(Clone, Copy, Debug)]
enum Solver {
    Ekf,
    Smoother,
}

/// What a run gives: the solution, the updates (factors) of NHC, ZUPT and odometer, the
/// odometer scale factor, and the EKF's position-velocity-attitude covariance every second.
struct Run {
    out: Vec<vimu_nav::NavSample>,
    updates: [usize; 3],
    scale: Option<f64>,
    covariances: Vec<(f64, nalgebra::SMatrix<f64, 9, 9>)>,
}

fn solve(
    solver: Solver,
    imu: &[IncrementSample],
    gnss: &[GnssFix],
    init: &InitialState,
    constraints: Constraints,
    outages: Vec<(f64, f64)>,
) -> Run {
    // The lumped mapping: the i300's bias instability as simulated (its terms of 1 s to 3000 s
    // in one Gauss-Markov of 243 s). The default datasheet mapping (one hour) lets the forward
    // accelerometer's bias drift unmodelled: on the straight drive the along-track error after
    // the outage doubles (docs/nav.md), which is the mapping's effect, not the constraints'.
    let model = ImuStochastic::from_profile_with(
        &vimu_nav::pipeline::load_profile("hguide-i300", std::path::Path::new(PROFILES)).unwrap(),
        BiasMapping::Lumped,
    );
    let lever = config(1.0).lever_arm;
    match solver {
        Solver::Ekf => {
            let mut c = EkfConfig::new(model, lever);
            (c.outages, c.constraints) = (outages, constraints);
            c.record_cov_every_s = Some(1.0);
            let o = run_ekf(imu, gnss, init, &c).unwrap();
            Run {
                out: o.samples,
                updates: o.constraint_updates,
                scale: o.odometer_scale,
                covariances: o.covariances,
            }
        }
        Solver::Smoother => {
            let mut c = SmootherConfig::new(model, lever);
            (c.outages, c.constraints) = (outages, constraints);
            let o = run_smoother(imu, gnss, init, &c, &PyGtsam).unwrap();
            Run {
                out: o.samples,
                updates: o.constraint_factors,
                scale: o.odometer_scale,
                covariances: Vec::new(),
            }
        }
    }
}

fn config(duration_s: f64) -> SimConfig {
    SimConfig {
        duration_s,
        imu_rate_hz: 100.0,
        lever_arm: Vector3::new(0.0, 0.0, -1.0),
        ..SimConfig::default()
    }
}

/// The estimate's error (δr, δv, φ) at each true state from `from` s on, every `every` s.
fn errors(
    d: &SimData,
    out: &[vimu_nav::NavSample],
    from: f64,
    every: f64,
) -> Vec<(f64, nalgebra::SVector<f64, 9>)> {
    let t0 = d.states[0].t;
    let step = (every * 100.0).round() as usize;
    d.states
        .iter()
        .step_by(step)
        .filter(|s| s.t - t0 >= from)
        .map(|s| {
            let est = interpolate(out, s.t).unwrap().state();
            (s.t - t0, nav_error(&est, s))
        })
        .collect()
}

/// At rest for 360 s, GNSS for the first 60 s only: with ZUPT the velocity error stays below
/// the ZUPT's own 1σ (0.01 m/s) through the 300 s outage; without it the low-cost IMU drifts.
#[test]
fn zupt_holds_the_velocity_at_rest_through_a_300_s_outage() {
    let tr = Turntable::stationary(
        Geodetic::from_degrees(30.5, 114.3, 25.0),
        Euler::new(0.01, -0.02, 0.7),
        0.0,
        361.0,
    );
    let d = simulate(&tr, &config(360.0)).unwrap();
    let imu = corrupt(
        &d.ideal,
        &vimu_nav::pipeline::load_profile("hguide-i300", std::path::Path::new(PROFILES)).unwrap(),
        7,
    )
    .unwrap();
    let t0 = d.states[0].t;
    for solver in [Solver::Ekf, Solver::Smoother] {
        // `zupt`: none, ZUPT without ZARU, ZUPT with ZARU.
        let run = |zupt: usize| {
            let c = Constraints {
                zupt: (zupt > 0).then(|| Zupt {
                    rate_std: if zupt == 2 { Zupt::default().rate_std } else { None },
                    ..Zupt::default()
                }),
                ..Constraints::default()
            };
            let r = solve(
                solver,
                &imu,
                &d.gnss,
                &given_initial(&d.states[0]),
                c,
                vec![(t0 + 60.0, t0 + 400.0)],
            );
            let e = errors(&d, &r.out, 60.0, 0.5);
            let max_v = e
                .iter()
                .map(|(_, x)| x.fixed_rows::<3>(3).norm())
                .fold(0.0, f64::max);
            let end = e.last().unwrap().1;
            let end_pos = end.fixed_rows::<2>(0).norm();
            (r.updates[1], max_v, end_pos, end[8].abs().to_degrees())
        };
        let (updates, max_v, end_pos, yaw) = run(2);
        let (_, _, _, yaw_no_zaru) = run(1);
        let (_, free_v, free_pos, _) = run(0);
        println!(
            "{solver:?} ZUPT: {updates} updates, max velocity error {max_v:.5} m/s, horizontal error at the end \
             {end_pos:.4} m, yaw error {yaw:.4} deg (without ZARU {yaw_no_zaru:.4} deg); without ZUPT: {free_v:.3} m/s, \
             {free_pos:.2} m"
        );
        // Every 0.2 s (EKF) or at every graph epoch (1 s) after the first detector window.
        let least = match solver {
            Solver::Ekf => 1790,
            Solver::Smoother => 355,
        };
        assert!(updates >= least, "{solver:?}: {updates} ZUPT updates");
        // ZARU holds the heading: the gyro's z bias (3 deg/h) is seen at rest.
        assert!(
            yaw < yaw_no_zaru / 4.0,
            "{solver:?}: yaw error {yaw} deg with ZARU, {yaw_no_zaru} deg without"
        );
        assert!(
            max_v < 0.01,
            "{solver:?}: velocity error {max_v} m/s over the outage"
        );
        assert!(
            end_pos < 0.1,
            "{solver:?}: position drift {end_pos} m at rest with ZUPT"
        );
        assert!(
            free_v > 0.1,
            "{solver:?}: without ZUPT the velocity drifts ({free_v} m/s), or the test proves nothing"
        );
    }
}

/// Forward speed of the true states every 0.1 s, times `1 + scale`, with 0.05 m/s of noise.
fn odometer_from_truth(d: &SimData, scale: f64, seed: u64) -> Vec<OdometerSample> {
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
    d.states
        .iter()
        .step_by(10)
        .map(|s| {
            let forward = (s.dcm().transpose() * s.vel_ned).x;
            let z: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, &mut rng);
            OdometerSample {
                t: s.t,
                speed: (1.0 + scale) * forward + 0.05 * z,
            }
        })
        .collect()
}

/// A straight drive north with speed changes (no turns, no body pitch against the path: NHC
/// holds exactly at the IMU), a 60 s outage from 180 s, ten draws of the low-cost sensor and
/// of the GNSS noise. NHC observes the lateral and vertical velocity: it cuts the cross-track
/// error at the end of the outage by far more than half. It cannot see the along-track
/// velocity, so the along-track error (the pitch drift that tilts gravity into the forward
/// axis, and the forward accelerometer's bias) stays, and the EKF's own along-track 1σ says
/// so; the horizontal error falls to about 0.6× (`examples/nhc_outage.rs`, docs/nav.md), with
/// the odometer as well by far more.
#[test]
fn nhc_and_odometer_cut_the_horizontal_error_after_a_60_s_outage_on_a_straight_drive() {
    const DRAWS: u64 = 10;
    let tr = AnalyticTrajectory::straight_drive(241.0);
    let d = simulate(&tr, &config(240.0)).unwrap();
    let profile = vimu_nav::pipeline::load_profile("hguide-i300", std::path::Path::new(PROFILES)).unwrap();
    let t0 = d.states[0].t;
    for solver in [Solver::Ekf, Solver::Smoother] {
        // Mean over the draws of |δN| (along track), |δE| (cross track) and the horizontal error.
        let mut mean = [[0.0; 3]; 3];
        // The EKF's RMS 1σ along and cross track at the end, without and with NHC.
        let mut sigma = [[0.0; 2]; 2];
        for seed in 0..DRAWS {
            let imu = corrupt(&d.ideal, &profile, 100 + seed).unwrap();
            let gnss = draw_gnss(&d.states, &config(240.0), 1000 + seed).unwrap();
            for (k, mean) in mean.iter_mut().enumerate() {
                let c = Constraints {
                    nhc: (k >= 1).then(|| Nhc::at(Vector3::zeros())),
                    odometer: (k == 2)
                        .then(|| Odometer::new(odometer_from_truth(&d, 0.0, seed), Vector3::zeros())),
                    ..Constraints::default()
                };
                let r = solve(
                    solver,
                    &imu,
                    &gnss,
                    &given_initial(&d.states[0]),
                    c,
                    vec![(t0 + 180.0, t0 + 241.0)],
                );
                // The last second of the outage, which runs to the end of the data (a smoother
                // would otherwise bridge it from the fix at 240 s).
                let e = errors(&d, &r.out, 239.0, 1.0)[0].1;
                for (m, v) in mean
                    .iter_mut()
                    .zip([e[0].abs(), e[1].abs(), e.fixed_rows::<2>(0).norm()])
                {
                    *m += v / DRAWS as f64;
                }
                if let (Some(s), Some((_, p))) = (sigma.get_mut(k), r.covariances.last()) {
                    for (i, s) in s.iter_mut().enumerate() {
                        *s += p[(i, i)] / DRAWS as f64;
                    }
                }
            }
        }
        for (name, m) in ["none", "NHC", "NHC + odometer"].iter().zip(&mean) {
            println!(
                "{solver:?} {name}: along {:.3} m, cross {:.3} m, horizontal {:.3} m",
                m[0], m[1], m[2]
            );
        }
        let [none, nhc, both] = mean;
        assert!(
            nhc[1] <= none[1] / 3.0,
            "{solver:?} cross track: NHC {} m against {} m",
            nhc[1],
            none[1]
        );
        assert!(
            nhc[2] <= 0.7 * none[2],
            "{solver:?} horizontal: NHC {} m against {} m",
            nhc[2],
            none[2]
        );
        assert!(
            both[2] <= none[2] / 4.0,
            "{solver:?} horizontal: NHC and odometer {} m against {} m",
            both[2],
            none[2]
        );
        if let Solver::Ekf = solver {
            let [free, held] = sigma.map(|s| s.map(f64::sqrt));
            println!(
                "EKF 1σ at the end, along / cross: none {:.3} / {:.3} m, NHC {:.3} / {:.3} m",
                free[0], free[1], held[0], held[1]
            );
            // NHC's rows hold no along-track velocity for a vehicle moving along its forward
            // axis: the filter itself expects almost nothing along track.
            assert!(
                held[0] >= 0.9 * free[0],
                "EKF along-track 1σ: NHC {} m against {} m",
                held[0],
                free[0]
            );
            assert!(
                held[1] <= free[1] / 3.0,
                "EKF cross-track 1σ: NHC {} m against {} m",
                held[1],
                free[1]
            );
        }
    }
}

/// The 600 s test drive with an odometer at the IMU reading 2 % fast (0.05 m/s noise, 10 Hz):
/// the 22-state filter estimates the scale factor within 0.1 %.
#[test]
fn odometer_scale_factor_is_estimated_within_a_tenth_of_a_percent() {
    let mut tr = AnalyticTrajectory::test_drive();
    tr.end = 601.0;
    let d = simulate(&tr, &config(600.0)).unwrap();
    let imu = corrupt(
        &d.ideal,
        &vimu_nav::pipeline::load_profile("hguide-i300", std::path::Path::new(PROFILES)).unwrap(),
        11,
    )
    .unwrap();
    let scale = 0.02;
    let samples = odometer_from_truth(&d, scale, 5);
    for (solver, least) in [(Solver::Ekf, 2900), (Solver::Smoother, 590)] {
        let c = Constraints {
            odometer: Some(Odometer::new(samples.clone(), Vector3::zeros())),
            ..Constraints::default()
        };
        let r = solve(solver, &imu, &d.gnss, &given_initial(&d.states[0]), c, Vec::new());
        let k = r.scale.unwrap();
        println!(
            "{solver:?}: odometer scale factor {:.5} % (true {:.1} %), {} updates",
            k * 100.0,
            scale * 100.0,
            r.updates[2]
        );
        assert!(
            r.updates[2] > least,
            "{solver:?}: {} odometer updates",
            r.updates[2]
        );
        assert!(
            (k - scale).abs() < 1e-3,
            "{solver:?}: scale factor {k} against {scale}"
        );
    }
}
