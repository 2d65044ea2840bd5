//! The car's wheel-speed sensor: its own file and seed stream, and speeds that follow the truth.

mod common;
use common::*;

use vimu_io::Sequence;

const ROUTE: &str = r#"
[[route]]
kind = "static"
duration_s = 8.0
[[route]]
kind = "straight"
length_m = 400.0
speed_kmh = 40.0
"#;

#[test]
fn odometer_adds_its_file_leaves_the_other_files_unchanged_and_reads_the_axle_speed() {
    let plain = car_scenario("odo", 5, ROUTE);
    let with = car_scenario_with("odo", 5, ROUTE, LOWCOST_MOUNT, "[odometer]\n");
    let (a, b) = (tmp("odo-a"), tmp("odo-b"));
    vimu_sim::simulate_sequence(&plain, &ctx(), &a, 25.0, &mut |_| {}).unwrap();
    vimu_sim::simulate_sequence(&with, &ctx(), &b, 25.0, &mut |_| {}).unwrap();
    for f in [
        "imu_lowcost.csv",
        "imu_reference.csv",
        "imu_ideal.csv",
        "gnss.csv",
        "truth.csv",
    ] {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} changed with the odometer"
        );
    }
    assert!(!a.join("odometer.csv").exists());
    let seq = Sequence::open(&b).unwrap();
    let entry = seq.meta.odometer.clone().unwrap();
    assert_eq!(entry.lever_arm_m, vimu_sim::car::REAR_AXLE_FRD);
    let k = seq.meta.extra["odometer_scale_factor"].as_float().unwrap();
    assert!(k.abs() < 0.025, "drawn scale factor {k} is beyond 5 sigma");
    let odo = seq.read_odometer().unwrap().unwrap();
    // 50 Hz over [0, 25] s.
    assert_eq!(odo.len(), 1251);
    assert!((odo[1].t - odo[0].t - 0.02).abs() < 1e-9);
    let truth = seq.read_truth().unwrap().unwrap();
    let forward = |t: f64| {
        let i = truth.partition_point(|x| x.t < t).min(truth.len() - 1);
        let s = &truth[i];
        let c = vimu_core::Euler::new(s.roll, s.pitch, s.yaw).to_quat();
        (c.inverse() * s.vel_ned).x
    };
    // Parked: zero within the sensor's noise and resolution.
    let rest: Vec<f64> = odo
        .iter()
        .filter(|s| s.t > 1.0 && s.t < 7.0)
        .map(|s| s.speed)
        .collect();
    let rms = (rest.iter().map(|x| x * x).sum::<f64>() / rest.len() as f64).sqrt();
    assert!(rms < 0.04, "parked: RMS {rms} m/s");
    // Driving straight above 5 m/s: the ratio to the truth's forward speed is 1 + k and the
    // tyre's loaded radius (under 2 %), the scatter that of the wheels (docs/simulator.md).
    let mut ratios: Vec<f64> = odo
        .iter()
        .filter(|s| forward(s.t) > 5.0)
        .map(|s| s.speed / forward(s.t))
        .collect();
    assert!(ratios.len() > 100, "{} samples above 5 m/s", ratios.len());
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    println!("scale factor drawn {k:.5}, median ratio {median:.5}");
    assert!(
        (median - 1.0 - k).abs() < 0.02,
        "median ratio {median} against 1 + {k}"
    );
    for d in [a, b] {
        std::fs::remove_dir_all(d).ok();
    }
}
