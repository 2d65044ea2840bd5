//! The quadrotor survey scenario: it parks, climbs to the survey height, flies its lines,
//! and its ideal IMU mechanizes back to its truth like the car's.

mod common;
use common::*;

use vimu_io::Sequence;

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
    let (ep, ev, _) = round_trip(&seq);
    eprintln!("quadrotor round trip 95 s: {ep:.3e} m, {ev:.3e} m/s");
    assert!(ep < 0.05 && ev < 1e-3, "{ep} m, {ev} m/s");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
#[ignore = "the whole survey flight twice; run with --release --ignored (6 s)"]
fn quadrotor_round_trips_over_the_whole_survey() {
    // Without rotor vibration the ideal IMU meets the car's bars over the whole flight; with
    // the 90 Hz rotors (near the 100 Hz Nyquist rate of 200 Hz increments) the 200 Hz
    // mechanization's coning and sculling terms fall short, the increments themselves being
    // exact, so the bar there is looser and only says the error stays bounded.
    let mut sc = vimu_sim::Scenario::load(&scenarios().join("drone_survey.toml")).unwrap();
    let d = vimu_sim::sequence::duration_of(&sc, None);
    for (rotor_force, bars) in [(0.0, (0.05, 1e-3, 1e-4)), (0.6, (0.5, 1e-2, 1e-3))] {
        sc.flight.as_mut().unwrap().rotor_force_n = rotor_force;
        let out = tmp("drone-whole");
        vimu_sim::simulate_sequence(&sc, &ctx(), &out, d, &mut |_| {}).unwrap();
        let (ep, ev, ea) = round_trip(&Sequence::open(&out).unwrap());
        eprintln!("rotor force {rotor_force} N, round trip {d:.0} s: {ep:.3e} m, {ev:.3e} m/s, {ea:.3e} deg");
        assert!(
            ep < bars.0 && ev < bars.1 && ea < bars.2,
            "{ep} m, {ev} m/s, {ea} deg"
        );
        std::fs::remove_dir_all(&out).ok();
    }
}
