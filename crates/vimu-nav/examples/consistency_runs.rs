//! How well a Monte Carlo of `tests/consistency.rs` pins each axis's consistency, and whether
//! the smoothers are as consistent as the filter: the EKF, its RTS pass and the GTSAM smoother
//! (batch) on the same runs (the 600 s test drive, the sensor of one of the tests' profiles,
//! IMU, initial state and GNSS noise drawn per run). For each run and solver the mean of
//! `e²/σ²` every second after the first 10 s, per axis (position and velocity N E D against
//! the solution's deviation columns; attitude as roll, pitch and yaw, the error rotated into
//! the heading frame); then over the runs the mean of those run means with its standard error
//! (their spread / √runs: an error that varies slowly gives each run nearly one draw), and the
//! yaw differences of solvers paired run by run.
//!
//! `cargo run --release -p vimu-nav --example consistency_runs -- [runs] [A | B] [no-scale |
//! scale] [smoother-prior | ekf-prior]` (defaults 100, A, no-scale, smoother-prior). Seeds A
//! are the smoother test's draws (IMU 3000 + r, initial state 4000 + r, GNSS 6000 + r), B the
//! EKF tests' (1000 + r, 2000 + r, 5000 + r). `no-scale` is the smoother test's sensor, `scale`
//! the EKF test's (300 ppm scale factors, which GTSAM does not model). The initial state is
//! drawn with the smoother test's prior (0.3 m, 0.05 m/s, 0.2°: the smoother's prior is
//! isotropic per block) or the EKF test's (attitude 0.1°, 0.1°, 0.5°; the smoother takes its
//! largest).

use nalgebra::Vector3;
use vimu_allan::SensorProfile;
use vimu_nav::sim::{SimConfig, corrupt, draw_gnss, nav_error, perturbed_initial, simulate_drive};
use vimu_nav::solution::NavSample;
use vimu_nav::{BiasMapping, EkfConfig, ImuStochastic, PyGtsam, SmootherConfig, run_ekf, run_smoother};

const SOLVERS: [&str; 3] = ["ekf", "ekf-rts", "smoother"];
const AXES: [&str; 9] = [
    "pos N", "pos E", "pos D", "vel N", "vel E", "vel D", "roll", "pitch", "yaw",
];

/// Per axis the mean `e²/σ²` of one run's solution, every second after the first 10 s.
fn run_means(samples: &[NavSample], truth: &[vimu_core::NavState]) -> Result<[f64; 9], String> {
    let (mut sums, mut n) = ([0.0; 9], 0usize);
    for (s, t) in samples.iter().zip(truth).step_by(100) {
        if s.t - truth[0].t < 10.0 {
            continue;
        }
        let mut e = nav_error(&s.state(), t);
        // φ's level part in the heading frame, where the roll and pitch deviations live.
        let (sin, cos) = t.att.euler_angles().2.sin_cos();
        let (n_, e_) = (e[6], e[7]);
        e[6] = cos * n_ + sin * e_;
        e[7] = -sin * n_ + cos * e_;
        let sd = s.std.ok_or("a solution without deviations")?;
        let sig = [sd.pos_ned.as_slice(), sd.vel_ned.as_slice(), sd.rpy.as_slice()].concat();
        for a in 0..9 {
            sums[a] += (e[a] / sig[a]).powi(2);
        }
        n += 1;
    }
    Ok(sums.map(|s| s / n as f64))
}

/// Mean and standard error of the mean.
fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let runs: u64 = match args.first() {
        None => 100,
        Some(s) => s
            .parse()
            .ok()
            .filter(|&r| r >= 2)
            .ok_or(format!("runs: {s:?} is not an integer of at least 2"))?,
    };
    let seeds: [u64; 3] = match args.get(1).map(String::as_str) {
        None | Some("A") => [3000, 4000, 6000],
        Some("B") => [1000, 2000, 5000],
        Some(s) => return Err(format!("seeds: {s:?}: use A or B")),
    };
    let profile = match args.get(2).map(String::as_str) {
        None | Some("no-scale") => include_str!("../tests/profiles/gm-test-no-scale.toml"),
        Some("scale") => include_str!("../tests/profiles/gm-test.toml"),
        Some(s) => return Err(format!("profile: {s:?}: use no-scale or scale")),
    };
    let att_deg = match args.get(3).map(String::as_str) {
        None | Some("smoother-prior") => Vector3::repeat(0.2),
        Some("ekf-prior") => Vector3::new(0.1, 0.1, 0.5),
        Some(s) => return Err(format!("prior: {s:?}: use smoother-prior or ekf-prior")),
    };
    let profile = SensorProfile::from_toml_str(profile).map_err(|e| e.to_string())?;
    let model = ImuStochastic::from_profile_with(&profile, BiasMapping::Lumped);
    let sim = SimConfig {
        duration_s: 600.0,
        imu_rate_hz: 100.0,
        seed: 3,
        ..SimConfig::default()
    };
    let d = simulate_drive(&sim).map_err(|e| e.to_string())?;
    // means[solver][axis][run]
    let mut means = vec![vec![Vec::new(); 9]; SOLVERS.len()];
    for r in 0..runs {
        let imu = corrupt(&d.ideal, &profile, seeds[0] + r).map_err(|e| e.to_string())?;
        let init = perturbed_initial(
            &d.states[0],
            Vector3::repeat(0.3),
            Vector3::repeat(0.05),
            att_deg.map(f64::to_radians),
            seeds[1] + r,
        )
        .map_err(|e| e.to_string())?;
        let gnss = draw_gnss(&d.states, &sim, seeds[2] + r).map_err(|e| e.to_string())?;
        for (k, solver) in SOLVERS.iter().enumerate() {
            let samples = if *solver == "smoother" {
                let cfg = SmootherConfig::new(model, sim.lever_arm);
                run_smoother(&imu, &gnss, &init, &cfg, &PyGtsam)
                    .map_err(|e| e.to_string())?
                    .samples
            } else {
                let mut cfg = EkfConfig::new(model, sim.lever_arm);
                cfg.smooth = *solver == "ekf-rts";
                run_ekf(&imu, &gnss, &init, &cfg)
                    .map_err(|e| e.to_string())?
                    .samples
            };
            for (a, m) in run_means(&samples, &d.states)?.iter().enumerate() {
                means[k][a].push(*m);
            }
        }
        eprint!("\rrun {}/{runs}", r + 1);
    }
    eprintln!();
    println!(
        "{runs} runs of 600 s, seeds {:?} + r: mean over the runs of each run's mean e²/σ² ± its standard error",
        seeds
    );
    println!("| solver | {} |", AXES.join(" | "));
    println!("|{}", " --- |".repeat(10));
    for (k, solver) in SOLVERS.iter().enumerate() {
        let cells: Vec<String> = means[k]
            .iter()
            .map(|v| {
                let (m, se) = mean_se(v);
                format!("{m:.2} ± {se:.2}")
            })
            .collect();
        println!("| {solver} | {} |", cells.join(" | "));
    }
    for (a, b) in [(2, 1), (1, 0), (2, 0)] {
        let diff: Vec<f64> = means[a][8].iter().zip(&means[b][8]).map(|(x, y)| x - y).collect();
        let (m, se) = mean_se(&diff);
        println!(
            "yaw, {} − {} run by run: {m:+.3} ± {se:.3}",
            SOLVERS[a], SOLVERS[b]
        );
    }
    Ok(())
}
