//! Monte Carlo consistency of the EKF and of the GTSAM smoother's marginals: with simulated
//! sensors whose error processes are the ones the estimator models, the averaged normalized
//! estimation error squared (NEES) of position, velocity and attitude must lie inside the
//! chi-square bounds.

use nalgebra::Vector3;
use vimu_allan::SensorProfile;
use vimu_core::IncrementSample;
use vimu_nav::sim::{SimConfig, SimData, corrupt, draw_gnss, nav_error, perturbed_initial, simulate_drive};
use vimu_nav::{
    BiasMapping, EkfConfig, ImuStochastic, InitialState, PyGtsam, SmootherConfig, SolveMode,
    metrics::interpolate, run_ekf, run_smoother,
};

/// A sensor whose errors are exactly of the EKF's model class (the file says which terms).
const PROFILE: &str = include_str!("profiles/gm-test.toml");

/// Wilson-Hilferty quantile of chi-square with `k` degrees of freedom at normal quantile `z`.
fn chi2_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// Sums of `e_a² / P_aa` per axis (δr N E D, δv N E D, φ N E D) after the first 10 s, and
/// their count: which part of a NEES is cautious or overconfident.
#[derive(Default)]
struct PerAxis {
    sums: [f64; 9],
    count: usize,
}

impl PerAxis {
    fn add(&mut self, t: f64, e: &nalgebra::SVector<f64, 9>, p: &nalgebra::SMatrix<f64, 9, 9>) {
        if t >= 10.0 {
            for a in 0..9 {
                self.sums[a] += e[a] * e[a] / p[(a, a)];
            }
            self.count += 1;
        }
    }

    fn values(&self) -> [f64; 9] {
        self.sums.map(|s| s / self.count as f64)
    }

    fn means(&self) -> String {
        let m: Vec<String> = self.values().iter().map(|v| format!("{v:.2}")).collect();
        format!(
            "pos {} / vel {} / att {}",
            m[..3].join(" "),
            m[3..6].join(" "),
            m[6..].join(" ")
        )
    }
}

/// Run `r`'s initial state, drawn around the truth with the filter's prior.
fn ekf_initial(d: &SimData, r: u64) -> InitialState {
    perturbed_initial(
        &d.states[0],
        Vector3::repeat(0.3),
        Vector3::repeat(0.05),
        Vector3::new(0.1, 0.1, 0.5).map(f64::to_radians),
        2000 + r,
    )
    .unwrap()
}

/// Mean NEES (9 dof) per recorded time over `runs` Monte Carlo runs; the fraction of times
/// inside the two-sided 95 % interval and the grand mean.
fn nees(
    d: &SimData,
    profile: &SensorProfile,
    filter_model: ImuStochastic,
    runs: u64,
    sim: &SimConfig,
    outages: &[(f64, f64)],
) -> (f64, f64) {
    let mut sums: Vec<f64> = Vec::new();
    let mut times: Vec<f64> = Vec::new();
    let mut axes = PerAxis::default();
    for r in 0..runs {
        let imu: Vec<IncrementSample> = corrupt(&d.ideal, profile, 1000 + r).unwrap();
        let init = ekf_initial(d, r);
        let mut cfg = EkfConfig::new(filter_model, sim.lever_arm);
        cfg.record_cov_every_s = Some(1.0);
        cfg.outages = outages.to_vec();
        // Each run its own GNSS noise: with one realization for all runs the run mean at an
        // epoch follows that realization instead of averaging it.
        let gnss = draw_gnss(&d.states, sim, 5000 + r).unwrap();
        let out = run_ekf(&imu, &gnss, &init, &cfg).unwrap();
        if sums.is_empty() {
            sums = vec![0.0; out.covariances.len()];
            times = out.covariances.iter().map(|c| c.0).collect();
        }
        for (k, (t, p)) in out.covariances.iter().enumerate() {
            let est = interpolate(&out.samples, *t).unwrap().state();
            let i = ((t - d.states[0].t) * 100.0).round() as usize;
            let e = nav_error(&est, &d.states[i]);
            let pinv = p.try_inverse().unwrap();
            sums[k] += (e.transpose() * pinv * e)[0];
            axes.add(*t, &e, p);
        }
    }
    let m = runs as f64;
    let (lo, hi) = (
        chi2_quantile(9.0 * m, -1.96) / m,
        chi2_quantile(9.0 * m, 1.96) / m,
    );
    let avg: Vec<f64> = sums.iter().map(|s| s / m).collect();
    // Skip the first 10 s, where the initial transient is still being resolved.
    let kept: Vec<f64> = avg
        .iter()
        .zip(&times)
        .filter(|(_, t)| **t >= 10.0)
        .map(|(a, _)| *a)
        .collect();
    let share = |f: &dyn Fn(f64) -> bool| kept.iter().filter(|a| f(**a)).count() as f64 / kept.len() as f64;
    let inside = share(&|a| a >= lo && a <= hi);
    let mean = kept.iter().sum::<f64>() / kept.len() as f64;
    println!(
        "runs {runs}: 95% band [{lo:.2}, {hi:.2}], inside {:.1} % (below {:.1} %, above {:.1} %), mean NEES {mean:.2}; per axis {}",
        100.0 * inside,
        100.0 * share(&|a| a < lo),
        100.0 * share(&|a| a > hi),
        axes.means()
    );
    (inside, mean)
}

fn drive(seconds: f64) -> (SimConfig, SimData) {
    let cfg = SimConfig {
        duration_s: seconds,
        imu_rate_hz: 100.0,
        seed: 3,
        ..SimConfig::default()
    };
    let d = simulate_drive(&cfg).unwrap();
    (cfg, d)
}

/// `outage`: GNSS withheld for `(length)` s at the end of every `(every)` s; `min_inside`: the
/// least fraction of epochs whose run-mean NEES lies inside the per-epoch 95 % band.
fn check(seconds: f64, runs: u64, outage: Option<(f64, f64)>, min_inside: f64) {
    let (cfg, d) = drive(seconds);
    let profile = SensorProfile::from_toml_str(PROFILE).unwrap();
    let model = ImuStochastic::from_profile_with(&profile, BiasMapping::Lumped);
    let outages = match outage {
        Some((every, len)) => {
            vimu_nav::outage_windows(d.states[0].t, d.states[d.states.len() - 1].t, every, len).unwrap()
        }
        None => Vec::new(),
    };
    let (inside, mean) = nees(&d, &profile, model, runs, &cfg, &outages);
    // Times are correlated, so a 95 % band per time is not met at exactly 95 % (and 8 runs
    // are few): the tests ask for 70 % (fast) or the 90 % (50 runs of 600 s) of the
    // times and the grand mean within 20 % of the 9 degrees of freedom.
    assert!(
        inside >= min_inside,
        "only {:.1} % of times inside the band",
        100.0 * inside
    );
    assert!((mean - 9.0).abs() < 1.8, "mean NEES {mean}");

    // The same check must fail for a filter that believes its sensor is 10 times better.
    let mut over = model;
    over.gyro.white /= 10.0;
    over.accel.white /= 10.0;
    over.gyro.bias_q /= 100.0;
    over.accel.bias_q /= 100.0;
    over.gyro.bias_init_std /= 10.0;
    over.accel.bias_init_std /= 10.0;
    let (inside_over, mean_over) = nees(&d, &profile, over, runs.min(4), &cfg, &outages);
    assert!(
        inside_over < 0.5 && mean_over > 20.0,
        "overconfident filter passed: {inside_over} {mean_over}"
    );
}

#[test]
fn ekf_nees_within_chi_square_bounds_fast() {
    check(120.0, 8, None, 0.7);
}

#[test]
#[ignore = "long Monte Carlo (about 10 min): cargo test -p vimu-nav --release -- --ignored"]
fn ekf_nees_within_chi_square_bounds_long() {
    check(600.0, 50, None, 0.9);
}

/// The Monte Carlo: 50 runs of 600 s with GNSS outages of 30 s every 120 s.
#[test]
#[ignore = "long Monte Carlo (about 10 min): cargo test -p vimu-nav --release -- --ignored outages"]
fn ekf_nees_within_chi_square_bounds_with_outages_long() {
    check(600.0, 50, Some((120.0, 30.0)), 0.9);
}

/// Base seeds of a Monte Carlo's IMU noise, initial state and GNSS noise (run `r` adds `r`).
type Seeds = [u64; 3];
/// The smoother tests' draws; `EKF_SEEDS` are the EKF tests' IMU and GNSS draws (their initial
/// states are drawn with another prior, so `2000 + r` here gives other initial errors).
const SMOOTHER_SEEDS: Seeds = [3000, 4000, 6000];
const EKF_SEEDS: Seeds = [1000, 2000, 5000];

/// A sensor of the smoother's model class (no scale factors).
const SMOOTHER_PROFILE: &str = include_str!("profiles/gm-test-no-scale.toml");

/// What the smoother's Monte Carlo runs give: per epoch time the NEES summed over runs (of
/// the covariances as reported and scaled by `1 / 100`, deviations 10 times too small), and
/// over every IMU-rate sample of every run the count of position errors (per axis) within 3
/// of the solution's own deviation columns (and of a tenth of them).
#[derive(Default)]
struct SmootherRuns {
    times: Vec<f64>,
    nees: Vec<f64>,
    nees_small: Vec<f64>,
    within_3sigma: usize,
    within_3sigma_small: usize,
    axes: usize,
    per_axis: PerAxis,
}

fn smoother_runs(
    d: &SimData,
    sim: &SimConfig,
    profile: &SensorProfile,
    runs: u64,
    mode: SolveMode,
    seeds: Seeds,
) -> SmootherRuns {
    let model = ImuStochastic::from_profile_with(profile, BiasMapping::Lumped);
    let mut out = SmootherRuns::default();
    for r in 0..runs {
        let imu = corrupt(&d.ideal, profile, seeds[0] + r).unwrap();
        // The smoother's prior is isotropic per block (its largest deviation), so the
        // initial state is drawn that way.
        let init: InitialState = perturbed_initial(
            &d.states[0],
            Vector3::repeat(0.3),
            Vector3::repeat(0.05),
            Vector3::repeat(0.2f64.to_radians()),
            seeds[1] + r,
        )
        .unwrap();
        let mut cfg = SmootherConfig::new(model, Vector3::new(0.5, -0.3, -1.2));
        cfg.mode = mode;
        let gnss = draw_gnss(&d.states, sim, seeds[2] + r).unwrap();
        let o = run_smoother(&imu, &gnss, &init, &cfg, &PyGtsam).unwrap();
        if out.times.is_empty() {
            out.times = o.covariances.iter().map(|c| c.0).collect();
            out.nees = vec![0.0; out.times.len()];
            out.nees_small = vec![0.0; out.times.len()];
        }
        for (k, ((t, p), s)) in o.covariances.iter().zip(&o.epochs).enumerate() {
            let i = ((t - d.states[0].t) * 100.0).round() as usize;
            let e = nav_error(&s.state(), &d.states[i]);
            let q = (e.transpose() * p.try_inverse().unwrap() * e)[0];
            out.nees[k] += q;
            out.nees_small[k] += 100.0 * q;
            out.per_axis.add(*t, &e, p);
        }
        for (s, truth) in o.samples.iter().zip(&d.states) {
            let e = nav_error(&s.state(), truth);
            let sd = s.std.unwrap().pos_ned;
            out.within_3sigma += (0..3).filter(|&a| e[a].abs() <= 3.0 * sd[a]).count();
            out.within_3sigma_small += (0..3).filter(|&a| e[a].abs() <= 0.3 * sd[a]).count();
            out.axes += 3;
        }
    }
    out
}

/// The fraction of epoch times (after the first 10 s) whose run-averaged NEES lies inside the
/// two-sided 95 % band of 9 degrees of freedom, and the grand mean, as for the EKF.
fn band(times: &[f64], sums: &[f64], runs: u64) -> (f64, f64) {
    let m = runs as f64;
    let (lo, hi) = (
        chi2_quantile(9.0 * m, -1.96) / m,
        chi2_quantile(9.0 * m, 1.96) / m,
    );
    let kept: Vec<f64> = sums
        .iter()
        .zip(times)
        .filter(|(_, t)| **t >= 10.0)
        .map(|(s, _)| s / m)
        .collect();
    let inside = kept.iter().filter(|a| **a >= lo && **a <= hi).count() as f64 / kept.len() as f64;
    (inside, kept.iter().sum::<f64>() / kept.len() as f64)
}

/// `min_inside`: the least fraction of epochs inside the per-epoch band, where it is asked.
fn check_smoother(seconds: f64, runs: u64, mode: SolveMode, min_inside: Option<f64>, seeds: Seeds) {
    let (sim, d) = drive(seconds);
    let profile = SensorProfile::from_toml_str(SMOOTHER_PROFILE).unwrap();
    let r = smoother_runs(&d, &sim, &profile, runs, mode, seeds);
    let (inside, mean) = band(&r.times, &r.nees, runs);
    let (inside_small, mean_small) = band(&r.times, &r.nees_small, runs);
    // The run-mean NEES over tenths of the drive: how it follows the manoeuvres.
    let mut tenths = [(0.0, 0usize); 10];
    for (t, x) in r.times.iter().zip(&r.nees) {
        let k = ((t / seconds) * 10.0).floor().clamp(0.0, 9.0) as usize;
        tenths[k].0 += x / runs as f64;
        tenths[k].1 += 1;
    }
    let tenths: Vec<String> = tenths
        .iter()
        .map(|(s, n)| format!("{:.2}", s / *n as f64))
        .collect();
    println!(
        "{mode:?}: mean NEES over each tenth of the drive {}",
        tenths.join(" ")
    );
    let frac = r.within_3sigma as f64 / r.axes as f64;
    let frac_small = r.within_3sigma_small as f64 / r.axes as f64;
    println!(
        "{mode:?}, {runs} runs of {seconds} s: NEES inside the 95 % band at {:.1} % of epochs, mean \
         {mean:.2}; deviations 10x too small: inside {:.1} %, mean {mean_small:.1}; position \
         errors within 3 sigma of the solution's columns: {:.2} % of {} axis-samples ({:.1} % \
         with deviations 10x too small); per axis {}",
        100.0 * inside,
        100.0 * inside_small,
        100.0 * frac,
        r.axes,
        100.0 * frac_small,
        r.per_axis.means()
    );
    // The EKF's bounds (correlated times, so not 95 %).
    if let Some(min) = min_inside {
        assert!(
            inside >= min,
            "only {:.1} % of epochs inside the band",
            100.0 * inside
        );
    }
    assert!((mean - 9.0).abs() < 1.8, "mean NEES {mean}");
    assert!(frac >= 0.97, "only {:.2} % within 3 sigma", 100.0 * frac);
    assert!(
        inside_small < 0.5 && mean_small > 20.0 && frac_small < 0.97,
        "deviations 10x too small passed: {inside_small} {mean_small} {frac_small}"
    );
}

#[test]
fn smoother_marginals_nees_within_chi_square_bounds_fast() {
    check_smoother(120.0, 8, SolveMode::Batch, Some(0.7), SMOOTHER_SEEDS);
}

#[test]
fn isam2_marginals_nees_within_chi_square_bounds_fast() {
    check_smoother(120.0, 8, SolveMode::Incremental, Some(0.7), SMOOTHER_SEEDS);
}

#[test]
#[ignore = "long Monte Carlo (about 3 min): cargo test -p vimu-nav --test consistency -- --ignored smoother"]
fn smoother_marginals_nees_within_chi_square_bounds_long() {
    // Two independent Monte Carlos: 88.3 % of the epochs inside the band (±1.2 about 9) with
    // the smoother's seeds, 91.2 % with the EKF's. Each run's slow yaw error is nearly one
    // draw, so 50 runs pin the share only to a few per cent (docs/nav.md): 85 % is asked of each.
    check_smoother(600.0, 50, SolveMode::Batch, Some(0.85), SMOOTHER_SEEDS);
    check_smoother(600.0, 50, SolveMode::Batch, Some(0.85), EKF_SEEDS);
}

/// A gyro whose one bias is a constant turn-on bias: the model's walk is zero, which the
/// smoother floors to 1e-10 rad/s/√s, so the bias chain is 10⁵ times stiffer than its prior.
/// Levenberg-Marquardt factoring by Cholesky stopped short there (position errors twice and
/// velocity errors four times the marginals' deviations, which were right) and ISAM2 refused
/// the system as indeterminate; both factor by QR now.
const TURN_ON_PROFILE: &str = include_str!("profiles/turn-on-only.toml");

#[test]
fn a_constant_gyro_bias_is_smoothed_to_its_marginals() {
    let (sim, d) = drive(120.0);
    let profile = SensorProfile::from_toml_str(TURN_ON_PROFILE).unwrap();
    for mode in [SolveMode::Batch, SolveMode::Incremental] {
        let r = smoother_runs(&d, &sim, &profile, 8, mode, SMOOTHER_SEEDS);
        println!("{mode:?}, constant gyro bias: per axis {}", r.per_axis.means());
        // Cholesky's stalled solution: 4.0-4.9 for position, 10-17 for velocity.
        for (a, v) in r.per_axis.values()[..6].iter().enumerate() {
            assert!((0.5..=1.6).contains(v), "{mode:?}: axis {a}: mean e²/σ² {v}");
        }
    }
}

/// The RTS pass (`ekf-rts`): its solution carries deviations, not the joint covariance, so
/// per axis the mean of `e²/σ²` (1 when consistent) of position and velocity (N E D) and yaw
/// (φ's down component against the yaw deviation; the drive's pitch stays within a few
/// degrees), every second after the first 10 s, and the share of position and velocity errors
/// within 3σ.
fn rts_check(seconds: f64, runs: u64) -> ([f64; 7], f64) {
    let (sim, d) = drive(seconds);
    let profile = SensorProfile::from_toml_str(PROFILE).unwrap();
    let model = ImuStochastic::from_profile_with(&profile, BiasMapping::Lumped);
    let (mut sums, mut n, mut within, mut axes) = ([0.0; 7], 0usize, 0usize, 0usize);
    for r in 0..runs {
        let imu: Vec<IncrementSample> = corrupt(&d.ideal, &profile, 1000 + r).unwrap();
        let init = ekf_initial(&d, r);
        let mut cfg = EkfConfig::new(model, sim.lever_arm);
        cfg.smooth = true;
        let gnss = draw_gnss(&d.states, &sim, 5000 + r).unwrap();
        let out = run_ekf(&imu, &gnss, &init, &cfg).unwrap();
        for (s, truth) in out.samples.iter().zip(&d.states).step_by(100) {
            if s.t - d.states[0].t < 10.0 {
                continue;
            }
            let e = nav_error(&s.state(), truth);
            let sd = s.std.unwrap();
            let sig = [sd.pos_ned, sd.vel_ned];
            for (k, v) in sig.iter().enumerate() {
                for a in 0..3 {
                    let x = e[3 * k + a] / v[a];
                    sums[3 * k + a] += x * x;
                    within += usize::from(x.abs() <= 3.0);
                    axes += 1;
                }
            }
            sums[6] += (e[8] / sd.rpy.z).powi(2);
            n += 1;
        }
    }
    (sums.map(|s| s / n as f64), within as f64 / axes as f64)
}

/// Runs [`rts_check`], prints its figures and asserts `e²/σ²` of position and velocity within
/// `range` and at least `min_within` of the errors within 3σ.
fn rts_assert(seconds: f64, runs: u64, range: std::ops::RangeInclusive<f64>, min_within: f64) {
    let (m, within) = rts_check(seconds, runs);
    let f: Vec<String> = m.iter().map(|x| format!("{x:.2}")).collect();
    println!(
        "RTS, {runs} runs of {seconds} s: e²/σ² pos {} / vel {} / yaw {}; {:.2} % within 3 sigma",
        f[..3].join(" "),
        f[3..6].join(" "),
        f[6],
        100.0 * within
    );
    for (a, x) in m[..6].iter().enumerate() {
        assert!(range.contains(x), "axis {a}: e²/σ² {x}");
    }
    assert!(within >= min_within, "{within}");
}

#[test]
fn rts_deviations_match_the_errors_fast() {
    rts_assert(120.0, 8, 0.5..=1.5, 0.97);
}

#[test]
#[ignore = "long Monte Carlo (about a minute): cargo test -p vimu-nav --release --test consistency -- --ignored rts"]
fn rts_deviations_match_the_errors_long() {
    rts_assert(600.0, 50, 0.8..=1.2, 0.99);
}
