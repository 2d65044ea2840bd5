//! The Allan deviation of a simulated static segment (car parked, engine off, 1 kHz MuJoCo,
//! full pipeline) against the sensor profile it came from: the noise-term fit of vimu-allan
//! recovers the profile's terms.

mod common;
use common::*;

use vimu_allan::{AllanOptions, FitOptions, SensorProfile, allan_deviation, fit_noise, theoretical_avar};
use vimu_io::{ImuRole, Sequence};

fn static_channels(seconds: f64, seed: u64) -> (Vec<[Vec<f64>; 6]>, Vec<SensorProfile>) {
    let route = format!("[[route]]\nkind = \"static\"\nduration_s = {}\n", seconds + 10.0);
    let sc = car_scenario("static", seed, &route);
    let out = tmp(&format!("static-{seed}"));
    vimu_sim::simulate_sequence(&sc, &ctx(), &out, seconds, &mut |_| {}).unwrap();
    let seq = Sequence::open(&out).unwrap();
    let mut chans = Vec::new();
    let mut profiles = Vec::new();
    for role in [ImuRole::Lowcost, ImuRole::Reference] {
        let r = seq.read_imu(role).unwrap().unwrap().to_rates();
        chans.push(std::array::from_fn(|c| {
            r.iter()
                .map(|s| if c < 3 { s.gyro[c] } else { s.accel[c - 3] })
                .collect()
        }));
        let name = seq.imu_entry(role).unwrap().profile.clone().unwrap();
        profiles.push(SensorProfile::load(scenarios().join(format!("profiles/{name}.toml"))).unwrap());
    }
    std::fs::remove_dir_all(&out).ok();
    (chans, profiles)
}

#[test]
fn static_segment_white_noise_and_curve_match_the_profiles() {
    // 400 s: enough for the white-noise terms (N) of both sensors and for the curve up to
    // τ = 20 s against the profile's theoretical Allan deviation.
    let (chans, profiles) = static_channels(400.0, 21);
    for (s, (ch, p)) in chans.iter().zip(&profiles).enumerate() {
        let terms = [p.gyro.noise.si(), p.accel.noise.si()];
        let models = [&p.gyro.bias_instability_model, &p.accel.bias_instability_model];
        for (c, y) in ch.iter().enumerate() {
            let (triad, axis) = (c / 3, c % 3);
            let curve = allan_deviation(y, 200.0, &AllanOptions::default()).unwrap();
            let opts = FitOptions {
                enabled: [false, true, true, false, false],
                ..FitOptions::default()
            };
            let fit = fit_noise(&curve, &opts).unwrap();
            let n = fit.terms[1].value;
            let rel = n / terms[triad].n[axis] - 1.0;
            eprintln!(
                "{} ch {c}: N fit {n:.4e} profile {:.4e} ({rel:+.3})",
                p.name, terms[triad].n[axis]
            );
            assert!(rel.abs() < 0.1, "{} channel {c}: N off by {rel:+.3}", p.name);
            for pt in curve.points.iter().filter(|q| q.tau >= 0.05 && q.tau <= 20.0) {
                let th = theoretical_avar(&terms[triad], models[triad], axis, pt.tau).sqrt();
                // Within the 1σ interval widened by 3 and a 3 % model margin.
                let lo = pt.adev - 3.0 * (pt.adev - pt.adev_lo) - 0.03 * th;
                let hi = pt.adev + 3.0 * (pt.adev_hi - pt.adev) + 0.03 * th;
                assert!(
                    th > lo && th < hi,
                    "{} sensor {s} ch {c} τ {}: {} vs {th}",
                    p.name,
                    pt.tau,
                    pt.adev
                );
            }
        }
    }
}

#[test]
#[ignore = "2 h of parked car through the full pipeline: run with --release --ignored (~5 min CPU)"]
fn static_segment_recovers_bias_instability_and_random_walk() {
    let (chans, profiles) = static_channels(7200.0, 22);
    let (ch, p) = (&chans[0], &profiles[0]);
    let terms = [p.gyro.noise.si(), p.accel.noise.si()];
    for (c, y) in ch.iter().enumerate() {
        let (triad, axis) = (c / 3, c % 3);
        let curve = allan_deviation(y, 200.0, &AllanOptions::default()).unwrap();
        let fit = fit_noise(&curve, &FitOptions::default()).unwrap();
        let t = &terms[triad];
        let got = [fit.terms[1].value, fit.terms[2].value];
        let want = [t.n[axis], t.b[axis]];
        eprintln!(
            "{} ch {c}: N {:.3e}/{:.3e} B {:.3e}/{:.3e}",
            p.name, got[0], want[0], got[1], want[1]
        );
        assert!((got[0] / want[0] - 1.0).abs() < 0.1);
        assert!((got[1] / want[1] - 1.0).abs() < 0.3);
    }
}
