//! End-to-end tests of one simulated sequence against independent truths: the inertial
//! core's mechanization (round trip), the sequence reader (valid folders), MuJoCo's own flat
//! world accelerometer, and byte comparison (determinism).

mod common;
use common::*;

use vimu_core::Euler;
use vimu_io::{ImuRole, Sequence};

/// A drive with a static start, a climb, turns both ways and a stop.
const ROUTE: &str = r#"
[[route]]
kind = "static"
duration_s = 10.0
[[route]]
kind = "straight"
length_m = 250.0
speed_kmh = 50.0
grade_pct = 4.0
[[route]]
kind = "turn"
angle_deg = 90.0
radius_m = 25.0
speed_kmh = 25.0
scene = "urban"
[[route]]
kind = "straight"
length_m = 150.0
speed_kmh = 40.0
scene = "urban"
[[route]]
kind = "stop"
duration_s = 5.0
[[route]]
kind = "turn"
angle_deg = -60.0
radius_m = 40.0
speed_kmh = 30.0
scene = "trees"
[[route]]
kind = "straight"
length_m = 1500.0
speed_kmh = 60.0
grade_pct = -2.0
scene = "open_sky"
"#;

#[test]
fn ideal_imu_mechanizes_back_to_truth_fast() {
    // 120 s with a static start, climbs, turns and a stop; the 600 s version is ignored
    // (debug-build time) and runs with --ignored.
    let sc = car_scenario("roundtrip", 3, ROUTE);
    let out = tmp("roundtrip");
    vimu_sim::simulate_sequence(&sc, &ctx(), &out, 120.0, &mut |_| {}).unwrap();
    let seq = Sequence::open(&out).unwrap();
    let (ep, ev, ea) = round_trip(&seq);
    eprintln!("round trip 120 s: {ep:.3e} m, {ev:.3e} m/s, {ea:.3e} deg");
    assert!(ep < 0.05 && ev < 1e-3 && ea < 1e-4, "{ep} m {ev} m/s {ea} deg");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
#[ignore = "600 s of simulation: about a minute in the test profile"]
fn ideal_imu_mechanizes_back_to_truth_600_s() {
    let sc = car_scenario("roundtrip600", 4, ROUTE);
    let out = tmp("roundtrip600");
    vimu_sim::simulate_sequence(&sc, &ctx(), &out, 600.0, &mut |_| {}).unwrap();
    let (ep, ev, ea) = round_trip(&Sequence::open(&out).unwrap());
    eprintln!("round trip 600 s: {ep:.3e} m, {ev:.3e} m/s, {ea:.3e} deg");
    assert!(ep < 0.05 && ev < 1e-3 && ea < 1e-4, "{ep} m {ev} m/s {ea} deg");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn same_seed_gives_byte_identical_folders_and_other_seeds_differ() {
    let sc = car_scenario("det", 42, ROUTE);
    let (a, b) = (tmp("det-a"), tmp("det-b"));
    for d in [&a, &b] {
        vimu_sim::simulate_sequence(&sc, &ctx(), d, 25.0, &mut |_| {}).unwrap();
    }
    let mut names: Vec<_> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    assert_eq!(names.len(), 8, "{names:?}");
    for n in &names {
        let (x, y) = (
            std::fs::read(a.join(n)).unwrap(),
            std::fs::read(b.join(n)).unwrap(),
        );
        assert!(x == y, "{n:?} differs between two runs with the same seed");
    }
    // The scenario.toml written beside the data remakes the folder on its own.
    let again = tmp("det-again");
    let resolved = vimu_sim::Scenario::load(&a.join("scenario.toml")).unwrap();
    let d = vimu_sim::sequence::duration_of(&resolved, None);
    vimu_sim::simulate_sequence(&resolved, &ctx(), &again, d, &mut |_| {}).unwrap();
    for n in &names {
        let (x, y) = (
            std::fs::read(a.join(n)).unwrap(),
            std::fs::read(again.join(n)).unwrap(),
        );
        assert!(x == y, "{n:?} differs when remade from scenario.toml");
    }
    std::fs::remove_dir_all(&again).ok();
    let c = tmp("det-c");
    let other = vimu_sim::Scenario { seed: 43, ..sc };
    vimu_sim::simulate_sequence(&other, &ctx(), &c, 25.0, &mut |_| {}).unwrap();
    for f in ["imu_lowcost.csv", "imu_reference.csv", "gnss.csv"] {
        assert_ne!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(c.join(f)).unwrap(),
            "{f}"
        );
    }
    for d in [a, b, c] {
        std::fs::remove_dir_all(d).ok();
    }
}

#[test]
fn folder_is_a_valid_sequence_and_ideal_matches_mujoco_accelerometer() {
    let sc = car_scenario("valid", 5, ROUTE);
    let out = tmp("valid");
    let sum = vimu_sim::simulate_sequence(&sc, &ctx(), &out, 30.0, &mut |_| {}).unwrap();
    let seq = Sequence::open(&out).unwrap();
    assert_eq!(seq.meta.rate_hz, 200.0);
    assert_eq!(seq.meta.seed, Some(5));
    for role in [ImuRole::Lowcost, ImuRole::Reference, ImuRole::Ideal] {
        let s = seq.read_imu(role).unwrap().unwrap();
        assert_eq!(s.len(), 6000, "{role:?}");
    }
    let low = seq.imu_entry(ImuRole::Lowcost).unwrap();
    assert_eq!(low.profile.as_deref(), Some("hguide-i300"));
    assert_eq!(low.lever_arm_m, [0.35, -0.22, -0.45]);
    let g = seq.read_gnss().unwrap().unwrap();
    assert_eq!(g.len(), sum.gnss_fixes);
    assert!(g.len() >= 29, "{} fixes in open sky", g.len());
    assert_eq!(seq.read_truth().unwrap().unwrap().len(), 6001);
    // At rest the ideal reference IMU reads the Earth rate and normal gravity of the origin:
    // |f| = γ(lat, h) and |ω| = Ω_ie, to the settling car's residual motion.
    let ideal = seq.read_imu(ImuRole::Ideal).unwrap().unwrap().to_rates();
    let n = 1000;
    let mean = |f: &dyn Fn(&vimu_core::RateSample) -> nalgebra::Vector3<f64>| {
        ideal[500..500 + n].iter().map(f).sum::<nalgebra::Vector3<f64>>() / n as f64
    };
    let (fa, wa) = (mean(&|s| s.accel), mean(&|s| s.gyro));
    let truth0 = seq.read_truth().unwrap().unwrap()[0];
    let gamma = vimu_core::earth::normal_gravity(truth0.lat, truth0.h);
    assert!((fa.norm() - gamma).abs() < 2e-4, "{} vs {gamma}", fa.norm());
    assert!(
        (wa.norm() - vimu_core::earth::wgs84::OMEGA_IE).abs() < 2e-6,
        "{}",
        wa.norm()
    );
    // Driving, the two IMUs differ by far more than their noise (vibration through different
    // mounts, lever arms, mounting angles, bandwidths): per axis the RMS difference exceeds
    // 10x (accel) and 2x (gyro) the i300's white-noise sigma at 200 Hz (VRW 0.03 m/s/sqrt(h):
    // 7e-3 m/s^2; ARW 0.15 deg/sqrt(h): 6e-4 rad/s); the reference stays within noise of the
    // ideal IMU.
    let lo = seq.read_imu(ImuRole::Lowcost).unwrap().unwrap().to_rates();
    let re = seq.read_imu(ImuRole::Reference).unwrap().unwrap().to_rates();
    let rms = |a: &[vimu_core::RateSample],
               b: &[vimu_core::RateSample],
               f: &dyn Fn(&vimu_core::RateSample) -> f64| {
        let d: Vec<f64> = a[3000..]
            .iter()
            .zip(&b[3000..])
            .map(|(x, y)| (f(x) - f(y)).powi(2))
            .collect();
        (d.iter().sum::<f64>() / d.len() as f64).sqrt()
    };
    for i in 0..3 {
        let da = rms(&lo, &re, &|s| s.accel[i]);
        let dg = rms(&lo, &re, &|s| s.gyro[i]);
        let dri = rms(&re, &ideal, &|s| s.accel[i]);
        eprintln!("axis {i}: lowcost-reference {da:.3} m/s², {dg:.2e} rad/s; reference-ideal {dri:.4} m/s²");
        assert!(da > 0.07 && dg > 1.2e-3, "axis {i}: {da} m/s², {dg} rad/s");
        assert!(dri < 0.01, "axis {i}: reference-ideal {dri}");
    }
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn ideal_lowcost_is_the_rigid_chassis_seen_from_the_lowcost_site() {
    // Both IMUs on the chassis itself (no brackets): one rigid body, so the error-free
    // low-cost IMU is the reference one turned into the low-cost axes and moved to its site,
    // ω' = C_lᵀ C_r ω and f' = C_lᵀ (C_r f + ω̇ × Δr + ω × (ω × Δr)) in vehicle axes.
    let mut sc = car_scenario("rigid", 6, ROUTE);
    for s in &mut sc.sensor {
        s.mount = None;
    }
    let out = tmp("rigid");
    vimu_sim::simulate_sequence(&sc, &ctx(), &out, 40.0, &mut |_| {}).unwrap();
    let seq = Sequence::open(&out).unwrap();
    let (el, er) = (
        seq.imu_entry(ImuRole::IdealLowcost).unwrap().clone(),
        seq.imu_entry(ImuRole::Ideal).unwrap().clone(),
    );
    assert_eq!(el.lever_arm_m, [0.35, -0.22, -0.45]);
    assert_eq!(el.time_offset_s, 0.0);
    let dcm = |e: &vimu_io::ImuEntry| {
        let [r, p, y] = e.mounting_rpy_deg;
        Euler::from_degrees(r, p, y).to_dcm()
    };
    let (cl, cr) = (dcm(&el), dcm(&er));
    let dr = nalgebra::Vector3::from(el.lever_arm_m) - nalgebra::Vector3::from(er.lever_arm_m);
    let lo = seq.read_imu(ImuRole::IdealLowcost).unwrap().unwrap().to_rates();
    let re = seq.read_imu(ImuRole::Ideal).unwrap().unwrap().to_rates();
    assert_eq!(lo.len(), re.len());
    let w: Vec<_> = re.iter().map(|s| cr * s.gyro).collect();
    let mut gyro_err = 0.0f64;
    // Per sample, and over 0.1 s means, where the finite-difference ω̇ of the engine's and
    // road's vibration averages out: (with lever arm, rotation only, lever-arm term).
    let (mut per_sample, mut means) = ([0.0f64; 3], [0.0f64; 3]);
    let mut acc = [nalgebra::Vector3::zeros(); 3];
    let n = re.len() - 2;
    for k in 1..=n {
        let wdot = (w[k + 1] - w[k - 1]) / (re[k + 1].t - re[k - 1].t);
        let lever = cl.transpose() * (wdot.cross(&dr) + w[k].cross(&w[k].cross(&dr)));
        let rot = cl.transpose() * (cr * re[k].accel);
        gyro_err = gyro_err.max((lo[k].gyro - cl.transpose() * w[k]).norm());
        let d = [lo[k].accel - rot - lever, lo[k].accel - rot, lever];
        for i in 0..3 {
            per_sample[i] += d[i].norm_squared() / n as f64;
            acc[i] += d[i] / 20.0;
        }
        if k % 20 == 0 {
            for i in 0..3 {
                means[i] += acc[i].norm_squared() / (n / 20) as f64;
                acc[i] = nalgebra::Vector3::zeros();
            }
        }
    }
    let [ps, ms] = [per_sample, means].map(|v| v.map(f64::sqrt));
    eprintln!(
        "gyro max {gyro_err:.2e} rad/s; accel RMS (with lever arm, rotation only, lever-arm \
         term) per sample {ps:?} m/s², 0.1 s means {ms:?} m/s²"
    );
    assert!(gyro_err < 5e-7, "{gyro_err} rad/s");
    assert!(
        ps[2] > 0.05 && ms[2] > 0.01,
        "{ps:?} {ms:?}: the test needs real rotation"
    );
    assert!(ps[0] < 0.15 * ps[1], "per sample {ps:?}");
    assert!(ms[0] < 0.05 * ms[1], "0.1 s means {ms:?}");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn the_linear_bracket_moves_its_sensor_as_mujocos_joint_chain_does() {
    // The same drive three times: brackets beside MuJoCo (the default), inside it (six joints
    // per bracket), and none. The error-free low-cost IMU less the rigid run's is the
    // bracket's own motion; the two bracket models must agree sample by sample. They differ by
    // MuJoCo's step of the joints (explicit springs, implicit dampers), which the exact
    // solution does not have: at 1 kHz a few per cent of the power near the 70-75 Hz modes,
    // so the car runs at 1 kHz here (its default 600 Hz doubles MuJoCo's error).
    let run = |tag: &str, model: Option<vimu_sim::scenario::MountModel>| {
        let mut sc = car_scenario(tag, 8, ROUTE);
        sc.physics_hz = Some(1000);
        for s in &mut sc.sensor {
            match model {
                Some(m) => s.mount.as_mut().unwrap().model = m,
                None => s.mount = None,
            }
        }
        let out = tmp(tag);
        vimu_sim::simulate_sequence(&sc, &ctx(), &out, 25.0, &mut |_| {}).unwrap();
        let seq = Sequence::open(&out).unwrap();
        let imu = seq.read_imu(ImuRole::IdealLowcost).unwrap().unwrap().to_rates();
        std::fs::remove_dir_all(&out).ok();
        imu
    };
    use vimu_sim::scenario::MountModel;
    let (lin, mj, rigid) = (
        run("linear", Some(MountModel::Linear)),
        run("mujoco", Some(MountModel::Mujoco)),
        run("none", None),
    );
    // From 12 s on: driving, well after the settling transients.
    let from = 12 * 200;
    for ch in 0..6 {
        let get = |s: &vimu_core::RateSample| if ch < 3 { s.gyro[ch] } else { s.accel[ch - 3] };
        let (mut ll, mut mm, mut lm, mut dd) = (0.0, 0.0, 0.0, 0.0);
        for k in from..rigid.len() {
            let (a, b) = (get(&lin[k]) - get(&rigid[k]), get(&mj[k]) - get(&rigid[k]));
            ll += a * a;
            mm += b * b;
            lm += a * b;
            dd += (a - b) * (a - b);
        }
        let (ratio, corr, rel) = ((ll / mm).sqrt(), lm / (ll * mm).sqrt(), (dd / mm).sqrt());
        eprintln!(
            "channel {ch}: RMS linear / MuJoCo {ratio:.4}, correlation {corr:.4}, difference {rel:.3} of MuJoCo's"
        );
        assert!((ratio - 1.0).abs() < 0.05, "channel {ch}: RMS ratio {ratio}");
        assert!(
            corr > 0.97 && rel < 0.25,
            "channel {ch}: correlation {corr}, difference {rel}"
        );
    }
}

#[test]
fn rates_that_do_not_divide_the_physics_rate_and_odd_timesteps_are_errors_naming_the_model() {
    // The car steps at 600 Hz: a 125 Hz IMU (1 kHz / 8) would need 4.8 steps per sample.
    let mut sc = car_scenario("odd-rate", 1, ROUTE);
    sc.rate_hz = 125.0;
    let out = tmp("odd-rate");
    let e = vimu_sim::simulate_sequence(&sc, &ctx(), &out, 5.0, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("car.xml") && e.contains("125 Hz") && e.contains("600 Hz"),
        "{e}"
    );
    // A timestep that is not 1/N s.
    let car = std::fs::read_to_string(scenarios().join("vehicles/car.xml")).unwrap();
    std::fs::write(
        out.join("odd.xml"),
        car.replace("timestep=\"0.0016666666666666668\"", "timestep=\"0.0013\""),
    )
    .unwrap();
    let mut sc = car_scenario("odd-step", 1, ROUTE);
    sc.model = Some(out.join("odd.xml").display().to_string());
    let e = vimu_sim::simulate_sequence(&sc, &ctx(), &out.join("seq"), 5.0, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("odd.xml") && e.contains("timestep 0.0013"), "{e}");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_scenarios_integrator_is_parsed_recorded_and_remakes_its_folder() {
    use vimu_sim::scenario::Integrator;
    let mut sc = car_scenario("rk4", 5, ROUTE);
    sc.integrator = Some(Integrator::Rk4);
    let text = sc.to_toml();
    assert!(text.contains("integrator = \"rk4\""), "{text}");
    let bad = text.replace("integrator = \"rk4\"", "integrator = \"rk5\"");
    let e = vimu_sim::Scenario::from_toml_str(&bad, std::path::Path::new("bad.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.toml") && e.contains("line") && e.contains("rk5") && e.contains("euler-explicit"),
        "{e}"
    );
    let (a, again, euler) = (tmp("rk4-a"), tmp("rk4-again"), tmp("rk4-euler"));
    vimu_sim::simulate_sequence(&sc, &ctx(), &a, 12.0, &mut |_| {}).unwrap();
    let resolved = vimu_sim::Scenario::load(&a.join("scenario.toml")).unwrap();
    assert_eq!(resolved.integrator, Some(Integrator::Rk4));
    vimu_sim::simulate_sequence(&resolved, &ctx(), &again, 12.0, &mut |_| {}).unwrap();
    let default = vimu_sim::Scenario {
        integrator: None,
        ..sc
    };
    vimu_sim::simulate_sequence(&default, &ctx(), &euler, 12.0, &mut |_| {}).unwrap();
    let file = |d: &std::path::Path| std::fs::read(d.join("imu_ideal.csv")).unwrap();
    assert!(
        file(&a) == file(&again),
        "remade from scenario.toml, the data differ"
    );
    assert!(
        file(&a) != file(&euler),
        "rk4 gave the model's own integrator's data"
    );
    for d in [a, again, euler] {
        std::fs::remove_dir_all(&d).ok();
    }
}
