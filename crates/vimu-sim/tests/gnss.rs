//! GNSS fixes against the antenna's true position, computed here from truth.csv (reference
//! IMU) and the lever arms in meta.toml, independently of the simulator's antenna site.

mod common;
use common::*;

use nalgebra::Vector3;
use vimu_core::{Curvilinear, Euler, Geodetic, earth::ned_offset};
use vimu_io::{GnssStatus, Sequence, TruthSample};

/// Antenna position of each truth sample at whole seconds, keyed by the second.
fn antenna_truth(seq: &Sequence) -> Vec<(f64, Geodetic)> {
    let m = &seq.meta;
    let ant = Vector3::from(m.gnss.as_ref().unwrap().antenna_lever_arm_m);
    let r = m.imu(vimu_io::ImuRole::Reference).unwrap();
    assert_eq!(
        r.mounting_rpy_deg, [0.0; 3],
        "the test assumes reference axes = body axes"
    );
    let d_body = ant - Vector3::from(r.lever_arm_m);
    let truth: Vec<TruthSample> = seq.read_truth().unwrap().unwrap();
    truth
        .iter()
        .filter(|t| (t.t - t.t.round()).abs() < 1e-9)
        .map(|t| {
            let p = Geodetic::new(t.lat, t.lon, t.h);
            let c = Euler::new(t.roll, t.pitch, t.yaw).to_dcm();
            let f = Curvilinear::new(p);
            (t.t, f.to_geodetic(&(c * d_body)))
        })
        .collect()
}

const START: &str = r#"
[[route]]
kind = "static"
duration_s = 5.0
[[route]]
kind = "straight"
length_m = 200.0
speed_kmh = 36.0
scene = "open_sky"
"#;

#[test]
fn outages_lie_exactly_over_the_tunnel() {
    let route = format!(
        "{START}
[[route]]
kind = \"straight\"
length_m = 150.0
speed_kmh = 36.0
scene = \"tunnel\"
[[route]]
kind = \"straight\"
length_m = 200.0
speed_kmh = 36.0
scene = \"open_sky\"
"
    );
    let sc = car_scenario("tunnel", 8, &route);
    let out = tmp("tunnel");
    vimu_sim::simulate_sequence(&sc, &ctx(), &out, 65.0, &mut |_| {}).unwrap();
    let seq = Sequence::open(&out).unwrap();
    let fixes = seq.read_gnss().unwrap().unwrap();
    let origin = Geodetic::from_degrees(30.5, 114.3, 20.0);
    let frame = Curvilinear::new(origin);
    let (mut inside, mut outside) = (0, 0);
    for (t, ant) in antenna_truth(&seq) {
        // The route runs due north from the origin: the antenna's arc length is its
        // curvilinear north offset.
        let north = frame.from_geodetic(&ant).x;
        let in_tunnel = (200.0..350.0).contains(&north);
        let fix = fixes.iter().find(|f| (f.t - t).abs() < 1e-9);
        assert_eq!(fix.is_none(), in_tunnel, "t {t}: antenna at {north:.3} m");
        if in_tunnel {
            inside += 1;
        } else {
            outside += 1;
        }
    }
    assert!(
        inside >= 13 && outside >= 40,
        "{inside} epochs inside, {outside} outside"
    );
    // meta.toml's scene spans name the same interval.
    let spans = seq.meta.extra["scene_spans"].as_array().unwrap();
    let tunnel = spans
        .iter()
        .find(|s| s["scene"].as_str() == Some("tunnel"))
        .expect("a tunnel span");
    let (a, b) = (
        tunnel["t_start_s"].as_float().unwrap(),
        tunnel["t_end_s"].as_float().unwrap(),
    );
    let last_before = fixes
        .iter()
        .filter(|f| f.t < a)
        .map(|f| f.t)
        .fold(f64::MIN, f64::max);
    let first_after = fixes
        .iter()
        .filter(|f| f.t > b)
        .map(|f| f.t)
        .fold(f64::MAX, f64::min);
    assert!(
        a - last_before <= 1.0 && first_after - b <= 1.0 && b - a > 12.0,
        "{a} {b}"
    );
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn urban_fixes_are_degraded_as_the_scene_asks() {
    let route = format!(
        "{START}
[[route]]
kind = \"straight\"
length_m = 1500.0
speed_kmh = 40.0
scene = \"urban\"
"
    );
    // The scenario asks for an urban canyon with short solution dwells (so that 130 s hold
    // some 30 state draws) and the built-in error levels.
    let quality = "[gnss.scenes.urban]
share_fixed_float_single = [0.1, 0.6, 0.3]
dwell_s = 4.0
dropout_prob = 0.06
error_scale = 1.5
reconverge_s = 40.0";
    let sc = car_scenario_with("urban", 9, &route, LOWCOST_MOUNT, quality);
    let out = tmp("urban");
    vimu_sim::simulate_sequence(&sc, &ctx(), &out, 170.0, &mut |_| {}).unwrap();
    let seq = Sequence::open(&out).unwrap();
    let fixes = seq.read_gnss().unwrap().unwrap();
    let frame = Curvilinear::new(Geodetic::from_degrees(30.5, 114.3, 20.0));
    let mut open = Vec::new();
    let mut urban = Vec::new();
    for (t, ant) in antenna_truth(&seq) {
        let Some(f) = fixes.iter().find(|f| (f.t - t).abs() < 1e-9) else {
            continue;
        };
        let e = ned_offset(&ant, &Geodetic::new(f.lat, f.lon, f.h));
        let north = frame.from_geodetic(&ant).x;
        if north < 195.0 {
            open.push((e, *f));
        } else if north > 260.0 {
            urban.push((e, *f));
        }
    }
    let rms_h = |v: &[(Vector3<f64>, vimu_io::GnssFix)]| {
        (v.iter().map(|(e, _)| e.xy().norm_squared()).sum::<f64>() / v.len() as f64).sqrt()
    };
    let (ho, hu) = (rms_h(&open), rms_h(&urban));
    eprintln!(
        "horizontal RMS: open sky {ho:.4} m ({} fixes), urban {hu:.3} m ({} fixes)",
        open.len(),
        urban.len()
    );
    // Open sky: every epoch fixed, centimetre errors.
    assert!(open.len() >= 24 && open.iter().all(|(_, f)| f.status == GnssStatus::Fixed));
    assert!(ho < 0.03, "open sky {ho} m");
    // Urban: mostly float/single, decimetre-to-metre errors, some epochs lost, errors
    // correlated in time (multipath), reported σ of the same order as the errors.
    eprintln!(
        "{}",
        urban
            .iter()
            .map(|(_, f)| match f.status {
                GnssStatus::Fixed => 'X',
                GnssStatus::Float => 'f',
                _ => 's',
            })
            .collect::<String>()
    );
    let not_fixed = urban
        .iter()
        .filter(|(_, f)| f.status != GnssStatus::Fixed)
        .count();
    // (About 30 state draws here: the long-run shares are checked in the unit test.)
    assert!(
        not_fixed * 100 > urban.len() * 55,
        "{not_fixed} of {} not fixed",
        urban.len()
    );
    assert!(hu > 0.2 && hu < 3.0, "urban {hu} m");
    assert!(urban.len() < 140, "no urban epoch was lost: {}", urban.len());
    let reported = (urban
        .iter()
        .map(|(_, f)| f.std_ned.xy().norm_squared())
        .sum::<f64>()
        / urban.len() as f64)
        .sqrt();
    assert!(
        reported / hu > 0.4 && reported / hu < 2.5,
        "reported {reported} vs actual {hu}"
    );
    let e: Vec<f64> = urban.iter().map(|(e, _)| e.x).collect();
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    let var: f64 = e.iter().map(|x| (x - mean).powi(2)).sum();
    let lag1: f64 = e.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum();
    assert!(lag1 / var > 0.5, "lag-1 autocorrelation {}", lag1 / var);
    std::fs::remove_dir_all(&out).ok();
}
