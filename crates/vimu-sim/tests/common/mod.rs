//! Shared helpers of the vimu-sim integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use vimu_core::{Euler, Geodetic, IncrementSample, Mechanizer, NavState, earth::geodetic_to_ecef};
use vimu_io::{ImuRole, Sequence, TruthSample};
use vimu_sim::{Scenario, SimContext};

pub fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

pub fn ctx() -> SimContext {
    SimContext {
        base: scenarios(),
        scenarios_root: scenarios(),
    }
}

/// A fresh, empty folder for one test.
pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vimu-sim-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn scenario(text: &str) -> Scenario {
    Scenario::from_toml_str(text, Path::new("test.toml")).unwrap()
}

/// The suite's sensors and GNSS (scenarios/suites/smartpnt-like.toml) with a given route
/// (TOML `[[route]]` tables).
pub fn car_scenario(name: &str, seed: u64, route: &str) -> Scenario {
    car_scenario_with(name, seed, route, LOWCOST_MOUNT, "")
}

pub const LOWCOST_MOUNT: &str =
    "{ freq_hz = [70.0, 34.0, 44.0], rot_freq_hz = [75.0, 52.0, 28.0], damping_ratio = 0.1, mass_kg = 0.15 }";

pub fn car_scenario_with(name: &str, seed: u64, route: &str, mount: &str, extra: &str) -> Scenario {
    scenario(&format!(
        r#"
name = "{name}"
seed = {seed}
[origin]
lat_deg = 30.5
lon_deg = 114.3
h_m = 20.0
heading_deg = 0.0
{route}
[[sensor]]
role = "lowcost"
profile = "hguide-i300"
lever_arm_m = [0.35, -0.22, -0.45]
mounting_rpy_deg = [0.6, -0.9, 1.4]
bandwidth_hz = 60.0
mount = {mount}
[[sensor]]
role = "reference"
profile = "novatel-isa-100c"
lever_arm_m = [-0.55, 0.10, -0.50]
mount = {{ freq_hz = [80.0, 80.0, 80.0], damping_ratio = 0.3, mass_kg = 4.5 }}
[gnss]
antenna_lever_arm_m = [0.2, 0.0, -1.45]
{extra}
"#
    ))
}

fn nav_state(t: &TruthSample) -> NavState {
    NavState {
        t: t.t,
        pos: Geodetic::new(t.lat, t.lon, t.h),
        vel_ned: t.vel_ned,
        att: Euler::new(t.roll, t.pitch, t.yaw).to_quat(),
    }
}

/// Pure mechanization of the ideal IMU from the first truth sample; largest position (m),
/// velocity (m/s) and attitude (deg) errors against truth.
pub fn round_trip(seq: &Sequence) -> (f64, f64, f64) {
    let ideal = seq.read_imu(ImuRole::Ideal).unwrap().unwrap();
    let incs: Vec<IncrementSample> = ideal.to_increments(0.005).unwrap();
    let truth = seq.read_truth().unwrap().unwrap();
    assert_eq!(truth.len(), incs.len() + 1);
    let mut m = Mechanizer::new(nav_state(&truth[0]));
    let (mut ep, mut ev, mut ea) = (0.0f64, 0.0f64, 0.0f64);
    for (k, inc) in incs.iter().enumerate() {
        let s = *m.update(inc).unwrap();
        let tr = nav_state(&truth[k + 1]);
        assert!((s.t - tr.t).abs() < 1e-9);
        ep = ep.max((geodetic_to_ecef(&s.pos) - geodetic_to_ecef(&tr.pos)).norm());
        ev = ev.max((s.vel_ned - tr.vel_ned).norm());
        ea = ea.max(
            vimu_core::attitude::attitude_error(&s.att, &tr.att)
                .norm()
                .to_degrees(),
        );
    }
    (ep, ev, ea)
}
