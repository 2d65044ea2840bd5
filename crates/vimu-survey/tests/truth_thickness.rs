//! The thickness measure is sound: a simulated survey georeferenced with its own truth gives
//! clouds that lie on the true planes (no range noise) and are exactly as thick as the range
//! noise makes them, `σ |cos θ|` along each plane's normal for a beam at incidence θ.

use std::path::{Path, PathBuf};
use vimu_io::Sequence;
use vimu_sim::{Scenario, SimContext, simulate_sequence};
use vimu_survey::{PoseTrack, StreamResult, SurveyData, evaluate};

fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

/// A 12 m survey line over a flat-roofed box and a gabled house; the LiDAR scans across the
/// track as in scenarios/airborne_survey.toml.
fn survey(noise: f64, rotor_force: f64) -> String {
    format!(
        r#"
name = "survey-test"
seed = 5
platform = "multirotor"
[origin]
lat_deg = 30.52
lon_deg = 114.36
h_m = 30.0
[flight]
height_m = 12.0
rotor_force_n = {rotor_force}
[[route]]
kind = "static"
duration_s = 2.0
[[route]]
kind = "straight"
length_m = 70.0
speed_kmh = 18.0
[[sensor]]
role = "lowcost"
profile = "hguide-i300"
lever_arm_m = [0.05, 0.03, -0.06]
[[sensor]]
role = "reference"
profile = "novatel-isa-100c"
lever_arm_m = [0.0, 0.0, 0.09]
mounting_rpy_deg = [0.0, 0.0, 0.0]
[gnss]
antenna_lever_arm_m = [0.0, 0.0, -0.12]
[lidar]
lever_arm_m = [0.02, -0.01, 0.2]
mounting_rpy_deg = [90.0, 0.0, 90.0]
azimuth_step_deg = 1.0
range_noise_m = {noise}
max_range_m = 60.0
[[structure]]
name = "block"
kind = "box"
center_ne_m = [25.0, 4.0]
size_m = [12.0, 8.0, 4.0]
yaw_deg = 10.0
[[structure]]
name = "house"
kind = "gable"
center_ne_m = [45.0, -5.0]
size_m = [10.0, 7.0, 3.0]
yaw_deg = -20.0
roof_pitch_deg = 35.0
"#
    )
}

fn run(name: &str, noise: f64, rotor_force: f64) -> (SurveyData, StreamResult) {
    let sc = Scenario::from_toml_str(&survey(noise, rotor_force), Path::new("test.toml")).unwrap();
    let out = std::env::temp_dir().join(format!("vimu-survey-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let ctx = SimContext {
        base: scenarios(),
        scenarios_root: scenarios(),
    };
    simulate_sequence(&sc, &ctx, &out, 32.0, &mut |_| {}).unwrap();
    let seq = Sequence::open(&out).unwrap();
    let data = SurveyData::open(&seq).unwrap();
    let track = PoseTrack::from_sequence_truth(&seq).unwrap();
    let r = evaluate(&data, "truth", &track).unwrap();
    std::fs::remove_dir_all(&out).ok();
    (data, r)
}

#[test]
fn with_truth_navigation_the_cloud_lies_on_the_planes_and_is_as_thick_as_the_range_noise() {
    // No range noise, no rotor vibration: every point on its true plane. What is left is the
    // interpolation of the 200 Hz truth and the curvilinear frame's metre (1 + h/R).
    let (data, exact) = run("exact", 0.0, 0.0);
    let on: Vec<_> = exact.planes.iter().filter(|p| p.points >= 100).collect();
    let roofs = on.iter().filter(|p| p.name.contains("roof")).count();
    eprintln!(
        "{} returns; {} planes with 100 points or more ({roofs} roofs)",
        data.returns.len(),
        on.len()
    );
    assert!(on.len() >= 6 && roofs >= 3, "{:?}", exact.planes);
    for p in &exact.planes {
        assert!(
            p.truth_rms_m < 1e-3,
            "{}: {:.2e} m from the true plane",
            p.name,
            p.truth_rms_m
        );
        assert!(p.rms_m < 1e-3, "{}: thickness {:.2e} m", p.name, p.rms_m);
    }
    // The beams that miss every structure land on the ground, and only the ground is plane 0.
    assert!(exact.cloud.iter().filter(|c| c.target == 0).count() > 10_000);
    assert!(
        exact.cloud.iter().all(|c| c.target >= 0),
        "a return on no known plane"
    );

    // 2 cm range noise with the rotors shaking the airframe: each plane is as thick as the
    // noise along its normal, σ √(mean cos² θ) over its points.
    let sigma = 0.02;
    let (data, noisy) = run("noisy", sigma, 0.6);
    let mut checked = 0;
    for p in noisy.planes.iter().filter(|p| p.points >= 400) {
        let plane = data.planes.iter().find(|q| q.id == p.id).unwrap();
        let cos2: Vec<f64> = noisy
            .cloud
            .iter()
            .filter(|c| c.target == p.id)
            .map(|c| {
                let d = (c.ned - c.origin).normalize();
                d.dot(&plane.normal).powi(2)
            })
            .collect();
        let expect = sigma * (cos2.iter().sum::<f64>() / cos2.len() as f64).sqrt();
        let ratio = p.rms_m / expect;
        eprintln!(
            "{:<18} {:>6} points: RMS {:.2} cm, σ√(mean cos²θ) {:.2} cm, ratio {ratio:.3}; P95 {:.2} cm",
            p.name,
            p.points,
            100.0 * p.rms_m,
            100.0 * expect,
            100.0 * p.p95_m
        );
        // 400 Gaussian points estimate a standard deviation to ±3.5 % (1σ).
        let tol = 4.0 / (2.0 * p.points as f64).sqrt() + 0.01;
        assert!(
            (ratio - 1.0).abs() < tol,
            "{}: ratio {ratio} (tolerance {tol})",
            p.name
        );
        checked += 1;
    }
    assert!(checked >= 5, "{checked} planes checked");
}
