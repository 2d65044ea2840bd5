//! Where the horizontal error after a 60 s outage on a straight drive comes from, with and
//! without NHC: the test drive of `tests/constraints.rs` (north at 12 m/s ± 5 m/s, outage from
//! 180 s to the end), the EKF under the i300's lumped model, the low-cost sensor simulated with
//! all its error terms, none or one group of them only, the GNSS noise drawn anew with each
//! draw. Mean over the draws of |δN| (along track), |δE| (cross track) and the horizontal
//! error at the outage's last second.
//!
//! Then the RMS error of all terms and the filter's own 1σ there, which says what NHC can do
//! for a filter whose model is the truth (`matched`).
//!
//! `cargo run --release -p vimu-nav --example nhc_outage -- [draws] [nhc_std_m_s] [lumped |
//! datasheet] [speed_m_s] [as-is | matched] [swinging | steady] [all | scale-factor |
//! misalignment | g-sensitivity | thermal]` (defaults 30, 0.1, lumped as the test, 12: the
//! mean speed, its swing scaled with it; the i300 as profiled, or with each bias the lumped
//! model's one Gauss-Markov process and no terms outside the filter's model; the speed
//! swinging ±5 m/s (scaled) or constant; which of the systematic terms the sensor has).

use nalgebra::Vector3;
use vimu_allan::profile::SensorProfile;
use vimu_core::traj::AnalyticTrajectory;
use vimu_nav::metrics::interpolate;
use vimu_nav::sim::{SimConfig, SimData, corrupt, draw_gnss, given_initial, nav_error, simulate};
use vimu_nav::{BiasMapping, Constraints, EkfConfig, ImuStochastic, Nhc, run_ekf};

/// The groups of error terms a draw can keep.
#[derive(Clone, Copy)]
struct Terms {
    white: bool,
    gyro_bias: bool,
    accel_bias: bool,
    systematic: bool,
}

impl Terms {
    const ALL: Terms = Terms {
        white: true,
        gyro_bias: true,
        accel_bias: true,
        systematic: true,
    };
    const NONE: Terms = Terms {
        white: false,
        gyro_bias: false,
        accel_bias: false,
        systematic: false,
    };

    /// The profile with the other groups' terms set to zero.
    fn apply(self, p: &SensorProfile) -> SensorProfile {
        let mut p = p.clone();
        let (g, a) = (&mut p.gyro, &mut p.accel);
        if !self.white {
            g.noise.arw_deg_sqrt_h = [0.0; 3];
            a.noise.vrw_m_s_sqrt_h = [0.0; 3];
        }
        if !self.gyro_bias {
            g.noise.bias_instability_deg_h = [0.0; 3];
            g.noise.rrw_deg_h_sqrt_h = [0.0; 3];
            g.turn_on_bias_deg_h = [0.0; 3];
        }
        if !self.accel_bias {
            a.noise.bias_instability_ug = [0.0; 3];
            a.noise.rrw_m_s_h_sqrt_h = [0.0; 3];
            a.turn_on_bias_mg = [0.0; 3];
        }
        if !self.systematic {
            g.scale_factor_ppm = [0.0; 3];
            g.misalignment_mrad = 0.0;
            g.g_sensitivity_deg_h_per_g = 0.0;
            g.thermal = None;
            a.scale_factor_ppm = [0.0; 3];
            a.misalignment_mrad = 0.0;
            a.thermal = None;
            p.thermal = None;
        }
        p
    }
}

/// At the outage's end, without and with NHC: the mean |along|, |cross| and horizontal error,
/// the RMS along and cross error, and the filter's own RMS 1σ along and cross.
struct Outcome {
    mean: [[f64; 3]; 2],
    rms: [[f64; 2]; 2],
    sigma: [[f64; 2]; 2],
}

fn run(
    d: &SimData,
    cfg: &SimConfig,
    sensor: &SensorProfile,
    model: &ImuStochastic,
    draws: u64,
    nhc_std: f64,
) -> Outcome {
    let t0 = d.states[0].t;
    let end = d
        .states
        .iter()
        .find(|s| s.t - t0 >= 239.0)
        .expect("the drive lasts 240 s");
    let n = draws as f64;
    let mut out = Outcome {
        mean: [[0.0; 3]; 2],
        rms: [[0.0; 2]; 2],
        sigma: [[0.0; 2]; 2],
    };
    for seed in 0..draws {
        let imu = corrupt(&d.ideal, sensor, 100 + seed).expect("the i300 profile is valid");
        let gnss = draw_gnss(&d.states, cfg, 1000 + seed).expect("the drive's fixes");
        for k in 0..2 {
            let mut c = EkfConfig::new(*model, Vector3::new(0.0, 0.0, -1.0));
            c.outages = vec![(t0 + 180.0, t0 + 241.0)];
            c.record_cov_every_s = Some(1.0);
            c.constraints = Constraints {
                nhc: (k == 1).then_some(Nhc {
                    point: Vector3::zeros(),
                    std: [nhc_std; 2],
                }),
                ..Constraints::default()
            };
            let o = run_ekf(&imu, &gnss, &given_initial(&d.states[0]), &c).expect("EKF run");
            let e = nav_error(
                &interpolate(&o.samples, end.t).expect("in the solution").state(),
                end,
            );
            let (_, p) = o
                .covariances
                .iter()
                .min_by(|a, b| (a.0 - end.t).abs().total_cmp(&(b.0 - end.t).abs()))
                .expect("the covariance is recorded every second");
            out.mean[k][0] += e[0].abs() / n;
            out.mean[k][1] += e[1].abs() / n;
            out.mean[k][2] += e[0].hypot(e[1]) / n;
            for i in 0..2 {
                out.rms[k][i] += e[i] * e[i] / n;
                out.sigma[k][i] += p[(i, i)] / n;
            }
        }
    }
    for v in out.rms.iter_mut().chain(out.sigma.iter_mut()).flatten() {
        *v = v.sqrt();
    }
    out
}

/// The i300 with every bias a single Gauss-Markov process equal to the lumped one (no turn-on,
/// no rate random walk, no misalignment, g-sensitivity or thermal terms): the lumped filter's
/// model is then the truth.
fn matched_profile(p: &SensorProfile) -> SensorProfile {
    use vimu_allan::BiasInstabilityModel as M;
    use vimu_allan::synth::bias_instability_terms;
    let mut p = p.clone();
    let one = |b: f64, m: &M| -> (f64, f64) {
        let t = bias_instability_terms(b, m);
        let var: f64 = t.iter().map(|(_, s)| s * s).sum();
        let tau = t.iter().map(|(t, s)| t * s * s).sum::<f64>() / var;
        let single = bias_instability_terms(b, &M::GaussMarkov { corr_time_s: tau })[0].1;
        (tau, b * var.sqrt() / single)
    };
    let (tg, bg) = one(
        p.gyro.noise.bias_instability_deg_h[0],
        &p.gyro.bias_instability_model,
    );
    let (ta, ba) = one(
        p.accel.noise.bias_instability_ug[0],
        &p.accel.bias_instability_model,
    );
    println!(
        "the matched i300: gyro bias GM {tg:.1} s, B {bg:.3} deg/h; accel bias GM {ta:.1} s, B {ba:.2} ug"
    );
    p.gyro.bias_instability_model = M::GaussMarkov { corr_time_s: tg };
    p.accel.bias_instability_model = M::GaussMarkov { corr_time_s: ta };
    p.gyro.noise.bias_instability_deg_h = [bg; 3];
    p.accel.noise.bias_instability_ug = [ba; 3];
    p.gyro.noise.rrw_deg_h_sqrt_h = [0.0; 3];
    p.accel.noise.rrw_m_s_h_sqrt_h = [0.0; 3];
    p.gyro.turn_on_bias_deg_h = [0.0; 3];
    p.accel.turn_on_bias_mg = [0.0; 3];
    // The lumped model has scale-factor states, none of the other systematic terms.
    keep_systematic(&mut p, Systematic::ScaleFactor);
    p
}

/// Which of the sensor's systematic terms the simulated truth keeps.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Systematic {
    All,
    ScaleFactor,
    Misalignment,
    GSensitivity,
    Thermal,
}

vimu_core::choices!(Systematic {
    All => "all",
    ScaleFactor => "scale-factor",
    Misalignment => "misalignment",
    GSensitivity => "g-sensitivity",
    Thermal => "thermal",
});

/// The truth the draws simulate: the i300 as profiled or [`matched_profile`].
#[derive(Clone, Copy, PartialEq, Eq)]
enum Truth {
    AsIs,
    Matched,
}

vimu_core::choices!(Truth { AsIs => "as-is", Matched => "matched" });

/// The drive's speed: swinging ±5 m/s (scaled with the mean) or constant.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Drive {
    Swinging,
    Steady,
}

vimu_core::choices!(Drive { Swinging => "swinging", Steady => "steady" });

/// Sets the profile's systematic terms other than `keep` to zero.
fn keep_systematic(p: &mut SensorProfile, keep: Systematic) {
    let drop = |term| keep != Systematic::All && keep != term;
    let (g, a) = (&mut p.gyro, &mut p.accel);
    if drop(Systematic::ScaleFactor) {
        g.scale_factor_ppm = [0.0; 3];
        a.scale_factor_ppm = [0.0; 3];
    }
    if drop(Systematic::Misalignment) {
        g.misalignment_mrad = 0.0;
        a.misalignment_mrad = 0.0;
    }
    if drop(Systematic::GSensitivity) {
        g.g_sensitivity_deg_h_per_g = 0.0;
    }
    if drop(Systematic::Thermal) {
        g.thermal = None;
        a.thermal = None;
        p.thermal = None;
    }
}

/// The next argument, or `default` where there is none; an unreadable one is an error that
/// names it.
fn arg<T: std::str::FromStr<Err: std::fmt::Display>>(
    args: &mut impl Iterator<Item = String>,
    name: &str,
    default: T,
) -> Result<T, String> {
    match args.next() {
        None => Ok(default),
        Some(s) => s.parse::<T>().map_err(|e| {
            // A choice's error already quotes what was written; a number's does not.
            let e = e.to_string();
            let quoted = format!("{s:?}");
            if e.starts_with(&quoted) {
                format!("{name}: {e}")
            } else {
                format!("{name}: {quoted}: {e}")
            }
        }),
    }
}

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let draws: u64 = arg(&mut args, "draws (an integer)", 30)?;
    let nhc_std: f64 = arg(&mut args, "NHC 1σ (m/s)", 0.1)?;
    let mapping = arg(&mut args, "bias model", BiasMapping::Lumped)?;
    let speed: f64 = arg(&mut args, "mean speed (m/s)", 12.0)?;
    let truth = arg(&mut args, "truth", Truth::AsIs)?;
    let drive_kind = arg(&mut args, "drive", Drive::Swinging)?;
    let systematic = arg(&mut args, "systematic terms", Systematic::All)?;
    let profiles = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/profiles");
    let mut base = vimu_nav::pipeline::load_profile("hguide-i300", &profiles).map_err(|e| e.to_string())?;
    if truth == Truth::Matched {
        base = matched_profile(&base);
    }
    // The filter's model is the sensor's whatever terms a run leaves out of the truth.
    let model = ImuStochastic::from_profile_with(&base, mapping);
    keep_systematic(&mut base, systematic);
    // The test's drive, its speed and its ±5 m/s swing scaled together (or no swing).
    let mut drive = AnalyticTrajectory::straight_drive(241.0);
    let k = speed / drive.north.poly[1];
    drive.north.poly[1] *= k;
    let swing = if drive_kind == Drive::Steady { 0.0 } else { k };
    drive.north.sines.iter_mut().for_each(|s| s.0 *= swing);
    let cfg = SimConfig {
        duration_s: 240.0,
        imu_rate_hz: 100.0,
        lever_arm: Vector3::new(0.0, 0.0, -1.0),
        ..SimConfig::default()
    };
    let d = simulate(&drive, &cfg).expect("the drive simulates");
    println!(
        "{draws} draws, NHC 1σ {nhc_std} m/s, {mapping} bias model, {truth} i300, {speed} m/s {drive_kind}, systematic terms: {systematic}; mean |error| at the end of the 60 s outage, m"
    );
    println!("| terms simulated | along | cross | horizontal | NHC: along | cross | horizontal |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    let only = |f: fn(&mut Terms)| {
        let mut t = Terms::NONE;
        f(&mut t);
        t
    };
    let mut all = None;
    for (name, terms) in [
        ("all", Terms::ALL),
        ("none (the GNSS noise alone)", Terms::NONE),
        ("white noise only (ARW, VRW)", only(|t| t.white = true)),
        (
            "gyro bias only (turn-on, instability, RRW)",
            only(|t| t.gyro_bias = true),
        ),
        (
            "accel bias only (turn-on, instability, RRW)",
            only(|t| t.accel_bias = true),
        ),
        (
            "scale factor, misalignment, g-sensitivity, thermal only",
            only(|t| t.systematic = true),
        ),
    ] {
        let o = run(&d, &cfg, &terms.apply(&base), &model, draws, nhc_std);
        let [n, c] = o.mean;
        println!(
            "| {name} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            n[0], n[1], n[2], c[0], c[1], c[2]
        );
        all.get_or_insert(o);
    }
    // The filter's covariance does not depend on the terms a draw keeps, only on its model:
    // it is the one-term rows' truth only for "all".
    let o = all.expect("the first row ran");
    println!("\nall terms, RMS error / the filter's own RMS 1σ at the outage's end, m:");
    println!("| | along | cross |");
    println!("| --- | --- | --- |");
    for (k, name) in ["without NHC", "with NHC"].iter().enumerate() {
        println!(
            "| {name} | {:.2} / {:.2} | {:.2} / {:.2} |",
            o.rms[k][0], o.sigma[k][0], o.rms[k][1], o.sigma[k][1]
        );
    }
    Ok(())
}
