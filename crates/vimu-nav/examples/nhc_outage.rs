//! Where the horizontal error after a 60 s outage on a straight drive comes from, with and
//! without NHC: the test drive of `tests/constraints.rs` (north at 12 m/s ± 5 m/s, outage from
//! 180 s to the end), the EKF under the i300's lumped model, the low-cost sensor simulated with
//! all its error terms or with one group of them only. Mean over the draws of |δN| (along
//! track), |δE| (cross track) and the horizontal error at the outage's last second.
//!
//! `cargo run --release -p vimu-nav --example nhc_outage -- [draws] [nhc_std_m_s] [lumped |
//! datasheet] [speed_m_s]` (defaults 30, 0.1, lumped as the test, 12: the mean speed, its
//! swing scaled with it).

use nalgebra::Vector3;
use vimu_allan::profile::SensorProfile;
use vimu_core::traj::AnalyticTrajectory;
use vimu_nav::metrics::interpolate;
use vimu_nav::sim::{SimConfig, SimData, corrupt, given_initial, nav_error, simulate};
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

/// Mean |along| and |cross| error at the outage's end, without and with NHC.
fn run(
    d: &SimData,
    sensor: &SensorProfile,
    model: &ImuStochastic,
    draws: u64,
    nhc_std: f64,
) -> [[f64; 3]; 2] {
    let t0 = d.states[0].t;
    let end = d
        .states
        .iter()
        .find(|s| s.t - t0 >= 239.0)
        .expect("the drive lasts 240 s");
    let mut mean = [[0.0; 3]; 2];
    for seed in 0..draws {
        let imu = corrupt(&d.ideal, sensor, 100 + seed).expect("the i300 profile is valid");
        for (k, m) in mean.iter_mut().enumerate() {
            let mut c = EkfConfig::new(*model, Vector3::new(0.0, 0.0, -1.0));
            c.outages = vec![(t0 + 180.0, t0 + 241.0)];
            c.constraints = Constraints {
                nhc: (k == 1).then_some(Nhc {
                    point: Vector3::zeros(),
                    std: [nhc_std; 2],
                }),
                ..Constraints::default()
            };
            let o = run_ekf(&imu, &d.gnss, &given_initial(&d.states[0]), &c).expect("EKF run");
            let e = nav_error(
                &interpolate(&o.samples, end.t).expect("in the solution").state(),
                end,
            );
            m[0] += e[0].abs() / draws as f64;
            m[1] += e[1].abs() / draws as f64;
            m[2] += e[0].hypot(e[1]) / draws as f64;
        }
    }
    mean
}

fn main() {
    let mut args = std::env::args().skip(1);
    let draws: u64 = args.next().map_or(30, |s| s.parse().expect("draws: an integer"));
    let nhc_std: f64 = args.next().map_or(0.1, |s| s.parse().expect("NHC 1σ: a number"));
    let mapping: BiasMapping = args.next().map_or(BiasMapping::Lumped, |s| {
        s.parse().expect("mapping: lumped or datasheet")
    });
    let speed: f64 = args.next().map_or(12.0, |s| s.parse().expect("mean speed: m/s"));
    let profiles = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/profiles");
    let base = vimu_nav::pipeline::load_profile("hguide-i300", &profiles).expect("the i300 profile");
    let model = ImuStochastic::from_profile_with(&base, mapping);
    // The test's drive, its speed and its ±5 m/s swing scaled together.
    let mut drive = AnalyticTrajectory::straight_drive(241.0);
    let k = speed / drive.north.poly[1];
    drive.north.poly[1] *= k;
    drive.north.sines.iter_mut().for_each(|s| s.0 *= k);
    let d = simulate(
        &drive,
        &SimConfig {
            duration_s: 240.0,
            imu_rate_hz: 100.0,
            lever_arm: Vector3::new(0.0, 0.0, -1.0),
            ..SimConfig::default()
        },
    )
    .expect("the drive simulates");
    println!(
        "{draws} draws, NHC 1σ {nhc_std} m/s, {mapping:?} bias model, {speed} m/s; mean |error| at the end of the 60 s outage, m"
    );
    println!("| terms simulated | along | cross | horizontal | NHC: along | cross | horizontal |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    let only = |f: fn(&mut Terms)| {
        let mut t = Terms::NONE;
        f(&mut t);
        t
    };
    for (name, terms) in [
        ("all", Terms::ALL),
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
        let [n, c] = run(&d, &terms.apply(&base), &model, draws, nhc_std);
        println!(
            "| {name} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            n[0], n[1], n[2], c[0], c[1], c[2]
        );
    }
}
