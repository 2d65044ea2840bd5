//! The quadrotor survey scenario: it parks, climbs to the survey height, flies its lines,
//! and its ideal IMU mechanizes back to its truth like the car's.

mod common;
use common::*;

use vimu_core::{Euler, Geodetic, Mechanizer, NavState, earth::geodetic_to_ecef};
use vimu_io::{ImuRole, Sequence};

#[test]
fn quadrotor_takes_off_flies_the_line_and_round_trips() {
    let sc = vimu_sim::Scenario::load(&scenarios().join("drone_survey.toml")).unwrap();
    let out = tmp("drone");
    vimu_sim::simulate_sequence(&sc, &ctx(), &out, 95.0, &mut |_| {}).unwrap();
    let seq = Sequence::open(&out).unwrap();
    let truth = seq.read_truth().unwrap().unwrap();
    let h0 = truth[0].h;
    let at = |t: f64| truth[(t * 200.0).round() as usize];
    // Parked for the static segment, then up to ~40 m and flying north at ~8 m/s.
    assert!((at(15.0).h - h0).abs() < 0.01 && at(15.0).vel_ned.norm() < 0.01);
    let top = at(68.0);
    eprintln!("t 68: dh {:.2} m, v {:.2?}", top.h - h0, top.vel_ned);
    assert!((top.h - h0 - 40.0).abs() < 1.5, "height {}", top.h - h0);
    assert!(
        (top.vel_ned.x - 8.0).abs() < 1.0 && top.vel_ned.yzx().xy().norm() < 1.0,
        "{:?}",
        top.vel_ned
    );
    // Pure mechanization of the ideal IMU from the first truth sample.
    let incs = seq
        .read_imu(ImuRole::Ideal)
        .unwrap()
        .unwrap()
        .to_increments(0.005)
        .unwrap();
    let nav = |t: &vimu_io::TruthSample| NavState {
        t: t.t,
        pos: Geodetic::new(t.lat, t.lon, t.h),
        vel_ned: t.vel_ned,
        att: Euler::new(t.roll, t.pitch, t.yaw).to_quat(),
    };
    let mut m = Mechanizer::new(nav(&truth[0]));
    let (mut ep, mut ev) = (0.0f64, 0.0f64);
    for (k, inc) in incs.iter().enumerate() {
        let s = *m.update(inc).unwrap();
        let tr = nav(&truth[k + 1]);
        ep = ep.max((geodetic_to_ecef(&s.pos) - geodetic_to_ecef(&tr.pos)).norm());
        ev = ev.max((s.vel_ned - tr.vel_ned).norm());
    }
    eprintln!("quadrotor round trip 95 s: {ep:.3e} m, {ev:.3e} m/s");
    assert!(ep < 0.05 && ev < 1e-3, "{ep} m, {ev} m/s");
    std::fs::remove_dir_all(&out).ok();
}
