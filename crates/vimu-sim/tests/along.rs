//! `vimu simulate --trajectory` round trip: the ideal IMU written along a given 600 s
//! trajectory, mechanized from the first truth sample, stays on that trajectory (the given
//! knots moved to the reference IMU's site); the files form a sequence folder that reads back.

use std::path::Path;

use nalgebra::Vector3;
use vimu_core::earth::from_ned_offset;
use vimu_core::{Curvilinear, Euler, Geodetic, Mechanizer, NavState};
use vimu_io::sequence::TimeScale;
use vimu_io::{ImuRole, Sequence, TruthSample};
use vimu_sim::scenario::Scene;
use vimu_sim::sequence::along::{GivenTrajectory, simulate_along};
use vimu_sim::{Scenario, SimContext};

const TAU: f64 = std::f64::consts::TAU;

/// A smooth drive: speed 7-13 m/s, heading swinging ±50 deg, gentle hills, pitch and roll of
/// a few hundredths of a radian; 10 Hz samples, positions integrated at 1 kHz.
fn given(seconds: f64) -> Vec<TruthSample> {
    let frame = Curvilinear::new(Geodetic::from_degrees(30.5, 114.35, 20.0));
    let heading = |t: f64| 0.6 * (TAU * t / 200.0).sin() + 0.3 * (TAU * t / 47.0).sin();
    let speed = |t: f64| 10.0 + 3.0 * (TAU * t / 120.0).sin();
    let vel = |t: f64| {
        Vector3::new(
            speed(t) * heading(t).cos(),
            speed(t) * heading(t).sin(),
            -0.4 * (TAU * t / 150.0).cos(),
        )
    };
    let mut out = Vec::new();
    let mut ned = Vector3::zeros();
    let h = 1e-3;
    let n = (seconds * 1000.0).round() as usize;
    for i in 0..=n {
        let t = i as f64 * h;
        if i % 100 == 0 {
            let p = frame.to_geodetic(&ned);
            out.push(TruthSample {
                t: 1000.0 + t,
                lat: p.lat,
                lon: p.lon,
                h: p.h,
                vel_ned: vel(t),
                roll: 0.03 * (TAU * t / 33.0).sin(),
                pitch: 0.02 * (TAU * t / 60.0).sin(),
                yaw: heading(t),
            });
        }
        // Simpson's rule over one step.
        ned += h / 6.0 * (vel(t) + 4.0 * vel(t + h / 2.0) + vel(t + h));
    }
    out
}

#[test]
fn the_ideal_imu_along_a_given_trajectory_mechanizes_back_onto_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let sc = Scenario::load(&root.join("city_drive.toml")).unwrap();
    let ctx = SimContext {
        base: root.clone(),
        scenarios_root: root.clone(),
    };
    let g = given(600.0);
    let out = std::env::temp_dir().join(format!("vimu-along-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let traj = GivenTrajectory {
        samples: &g,
        time_scale: TimeScale::Relative,
        source: "test drive".into(),
    };
    let sum = simulate_along(&traj, &sc, Scene::OpenSky, &ctx, &out).unwrap();
    assert_eq!(sum.imu_samples, 120_000);
    assert!(
        sum.gnss_fixes >= 590,
        "{} fixes at 1 Hz in open sky",
        sum.gnss_fixes
    );

    let seq = Sequence::open(&out).unwrap();
    let ideal = seq
        .read_imu(ImuRole::Ideal)
        .unwrap()
        .unwrap()
        .to_increments(0.005)
        .unwrap();
    let truth = seq.read_truth().unwrap().unwrap();
    assert!(seq.read_imu(ImuRole::Lowcost).unwrap().is_some() && seq.read_gnss().unwrap().is_some());
    let r = sc.sensor(vimu_sim::scenario::SensorRole::Reference);
    let site = |s: &TruthSample| {
        let q = Euler::new(s.roll, s.pitch, s.yaw).to_quat();
        let m = r.mounting_rpy_deg;
        let p = from_ned_offset(
            &Geodetic::new(s.lat, s.lon, s.h),
            &(q * Vector3::from(r.lever_arm_m)),
        )
        .unwrap();
        (p, q * Euler::from_degrees(m[0], m[1], m[2]).to_quat())
    };
    let t0 = &truth[0];
    let mut mech = Mechanizer::new(NavState {
        t: t0.t,
        pos: Geodetic::new(t0.lat, t0.lon, t0.h),
        vel_ned: t0.vel_ned,
        att: Euler::new(t0.roll, t0.pitch, t0.yaw).to_quat(),
    });
    let (mut worst_pos, mut worst_att) = (0.0f64, 0.0f64);
    let mut knot = 1;
    for inc in &ideal {
        let st = *mech.update(inc).unwrap();
        while knot < g.len() && g[knot].t < st.t - 1e-6 {
            knot += 1;
        }
        if knot < g.len() && (g[knot].t - st.t).abs() < 1e-6 {
            let (p, q) = site(&g[knot]);
            let d = vimu_core::earth::ned_offset(&p, &st.pos);
            worst_pos = worst_pos.max(d.norm());
            worst_att = worst_att.max((q.inverse() * st.att).angle().to_degrees());
        }
    }
    println!("600 s: largest position error {worst_pos:.2e} m, attitude {worst_att:.2e} deg");
    assert!(worst_pos < 0.05, "{worst_pos} m");
    assert!(worst_att < 1e-4, "{worst_att} deg");

    // The low-cost site turns with the same body: its increments are the reference's (whose
    // mounting is zero) turned into its own axes by its mounting.
    let low = seq
        .read_imu(ImuRole::IdealLowcost)
        .unwrap()
        .unwrap()
        .to_increments(0.005)
        .unwrap();
    let l = sc.sensor(vimu_sim::scenario::SensorRole::Lowcost);
    assert_eq!(r.mounting_rpy_deg, [0.0; 3]);
    let m = l.mounting_rpy_deg;
    let c = Euler::from_degrees(m[0], m[1], m[2]).to_dcm();
    let worst = low
        .iter()
        .zip(&ideal)
        .map(|(a, b)| (a.dtheta - c.transpose() * b.dtheta).norm())
        .fold(0.0f64, f64::max);
    // Not to rounding: the Earth and transport rates in the increments differ by site.
    assert!(worst < 1e-9, "{worst} rad");
    let _ = std::fs::remove_dir_all(&out);
}
