//! Vehicle constraints of the EKF on simulated data with the low-cost profile: ZUPT at rest,
//! NHC on a straight drive through a GNSS outage, the odometer's scale factor.

use nalgebra::Vector3;
use vimu_core::traj::{AnalyticTrajectory, Signal, Turntable};
use vimu_core::{Euler, Geodetic};
use vimu_nav::metrics::interpolate;
use vimu_nav::sim::{SimConfig, SimData, corrupt, given_initial, nav_error, repo_profile, simulate};
use vimu_nav::{EkfConfig, ImuStochastic, Nhc, Odometer, OdometerSample, Zupt, run_ekf};

fn config(duration_s: f64) -> SimConfig {
    SimConfig {
        duration_s,
        imu_rate_hz: 100.0,
        lever_arm: Vector3::new(0.0, 0.0, -1.0),
        ..SimConfig::default()
    }
}

/// The estimate's error (δr, δv, φ) at each true state from `from` s on, every `every` s.
fn errors(d: &SimData, out: &vimu_nav::EkfOutput, from: f64, every: f64) -> Vec<(f64, nalgebra::SVector<f64, 9>)> {
    let t0 = d.states[0].t;
    let step = (every * 100.0).round() as usize;
    d.states
        .iter()
        .step_by(step)
        .filter(|s| s.t - t0 >= from)
        .map(|s| {
            let est = interpolate(&out.samples, s.t).unwrap().state();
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
    let profile = repo_profile("hguide-i300").unwrap();
    let imu = corrupt(&d.ideal, &profile, 7).unwrap();
    let model = ImuStochastic::from_profile(&profile);
    let t0 = d.states[0].t;
    let run = |zupt: bool| {
        let mut c = EkfConfig::new(model, config(1.0).lever_arm);
        c.outages = vec![(t0 + 60.0, t0 + 400.0)];
        if zupt {
            c.constraints.zupt = Some(Zupt::default());
        }
        let out = run_ekf(&imu, &d.gnss, &given_initial(&d.states[0]), &c).unwrap();
        let e = errors(&d, &out, 60.0, 0.5);
        let max_v = e.iter().map(|(_, x)| x.fixed_rows::<3>(3).norm()).fold(0.0, f64::max);
        let end_pos = e.last().unwrap().1.fixed_rows::<2>(0).norm();
        (out, max_v, end_pos)
    };
    let (out, max_v, end_pos) = run(true);
    let (_, free_v, free_pos) = run(false);
    println!(
        "ZUPT: {} updates, max velocity error {max_v:.5} m/s, horizontal error at the end {end_pos:.4} m; \
         without: {free_v:.3} m/s, {free_pos:.2} m",
        out.constraint_updates[1]
    );
    // Every 0.2 s after the first detector window.
    assert!(out.constraint_updates[1] >= 1790, "{} ZUPT updates", out.constraint_updates[1]);
    assert!(max_v < 0.01, "velocity error {max_v} m/s over the outage");
    assert!(end_pos < 0.1, "position drift {end_pos} m at rest with ZUPT");
    assert!(free_v > 0.1, "without ZUPT the velocity drifts ({free_v} m/s), or the test proves nothing");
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
/// holds exactly at the IMU), a 60 s outage from 180 s, five draws of the low-cost sensor.
/// NHC observes the lateral and vertical velocity: it cuts the cross-track error at the end
/// of the outage by far more than half; the along-track error (the bias instability of the
/// forward accelerometer, which NHC cannot see) stays, so the horizontal error falls by about
/// half; with the odometer as well, by far more.
#[test]
fn nhc_and_odometer_cut_the_horizontal_error_after_a_60_s_outage_on_a_straight_drive() {
    let w = std::f64::consts::TAU / 50.0;
    let tr = AnalyticTrajectory {
        origin: Geodetic::from_degrees(30.5, 114.3, 25.0),
        north: Signal {
            poly: vec![0.0, 12.0],
            sines: vec![(40.0, w, 0.0)],
        },
        east: Signal::constant(0.0),
        up: Signal::constant(0.0),
        roll: Signal::constant(0.0),
        pitch_offset: Signal::constant(0.0),
        start: 0.0,
        end: 241.0,
    };
    let d = simulate(&tr, &config(240.0)).unwrap();
    let profile = repo_profile("hguide-i300").unwrap();
    let model = ImuStochastic::from_profile(&profile);
    let t0 = d.states[0].t;
    // Mean over the draws of |δN| (along track), |δE| (cross track) and the horizontal error.
    let mut mean = [[0.0; 3]; 3];
    for seed in 0..5 {
        let imu = corrupt(&d.ideal, &profile, 100 + seed).unwrap();
        for (k, mean) in mean.iter_mut().enumerate() {
            let mut c = EkfConfig::new(model, config(1.0).lever_arm);
            c.outages = vec![(t0 + 180.0, t0 + 240.0)];
            if k >= 1 {
                c.constraints.nhc = Some(Nhc::at(Vector3::zeros()));
            }
            if k == 2 {
                c.constraints.odometer = Some(Odometer::new(odometer_from_truth(&d, 0.0, seed), Vector3::zeros()));
            }
            let out = run_ekf(&imu, &d.gnss, &given_initial(&d.states[0]), &c).unwrap();
            // The last second of the outage (the fix at 240 s is used).
            let e = errors(&d, &out, 239.0, 1.0)[0].1;
            for (m, v) in mean.iter_mut().zip([e[0].abs(), e[1].abs(), e.fixed_rows::<2>(0).norm()]) {
                *m += v / 5.0;
            }
        }
    }
    for (name, m) in ["none", "NHC", "NHC + odometer"].iter().zip(&mean) {
        println!("{name}: along {:.3} m, cross {:.3} m, horizontal {:.3} m", m[0], m[1], m[2]);
    }
    let [none, nhc, both] = mean;
    assert!(nhc[1] <= none[1] / 3.0, "cross track: NHC {} m against {} m", nhc[1], none[1]);
    assert!(nhc[2] <= 0.6 * none[2], "horizontal: NHC {} m against {} m", nhc[2], none[2]);
    assert!(both[2] <= none[2] / 5.0, "horizontal: NHC and odometer {} m against {} m", both[2], none[2]);
}

/// The 600 s test drive with an odometer at the IMU reading 2 % fast (0.05 m/s noise, 10 Hz):
/// the 22-state filter estimates the scale factor within 0.1 %.
#[test]
fn odometer_scale_factor_is_estimated_within_a_tenth_of_a_percent() {
    let mut tr = AnalyticTrajectory::test_drive();
    tr.end = 601.0;
    let d = simulate(&tr, &config(600.0)).unwrap();
    let profile = repo_profile("hguide-i300").unwrap();
    let imu = corrupt(&d.ideal, &profile, 11).unwrap();
    let model = ImuStochastic::from_profile(&profile);
    let scale = 0.02;
    let samples = odometer_from_truth(&d, scale, 5);
    let mut c = EkfConfig::new(model, config(1.0).lever_arm);
    c.constraints.odometer = Some(Odometer::new(samples, Vector3::zeros()));
    let out = run_ekf(&imu, &d.gnss, &given_initial(&d.states[0]), &c).unwrap();
    let k = out.odometer_scale.unwrap();
    println!("odometer scale factor {:.5} % (true {:.1} %), {} updates", k * 100.0, scale * 100.0, out.constraint_updates[2]);
    assert!(out.constraint_updates[2] > 2900);
    assert!((k - scale).abs() < 1e-3, "scale factor {k} against {scale}");
}
