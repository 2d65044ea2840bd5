//! Synthesize 10 h of static data from a profile, fit it, and recover the terms:
//! N and K within 10 %, B within 20 %, for several seeds (one test each).
//!
//! 10 h at 10 Hz (360,000 samples a channel) keeps a debug build fast; the Allan terms are
//! rate-independent densities, so the rate does not change what is being tested.

use vimu_allan::{
    AllanOptions, BiasInstabilityModel, FitOptions, GyroNoise, SensorProfile, allan_deviation, fit_noise,
    synthesize_static,
};

const RATE: f64 = 10.0;
const HOURS: f64 = 10.0;

fn profile() -> SensorProfile {
    let text = r#"
name = "recovery test"
sample_rate_hz = 10.0
[gyro.noise]
arw_deg_sqrt_h = [0.022, 0.033, 0.055]
bias_instability_deg_h = [2.0, 3.0, 5.0]
rrw_deg_h_sqrt_h = [36.0, 53.0, 89.0]
[gyro.bias_instability_model]
kind = "gauss_markov_sum"
tau_min_s = 0.1
tau_max_s = 3000.0
[accel.noise]
vrw_m_s_sqrt_h = [0.0078, 0.0117, 0.0195]
bias_instability_ug = [20.0, 30.0, 50.0]
rrw_m_s_h_sqrt_h = [12.6, 18.9, 31.4]
[accel.bias_instability_model]
kind = "gauss_markov_sum"
tau_min_s = 0.1
tau_max_s = 3000.0
"#;
    SensorProfile::from_toml_str(text).unwrap()
}

/// Largest relative errors (N, B, K) over the six channels for one seed.
fn recover(seed: u64) -> [f64; 3] {
    let p = profile();
    let n = (HOURS * 3600.0 * RATE) as usize;
    let s = synthesize_static(&p, RATE, seed, n, [0.0; 3], [0.0; 3]).unwrap();
    let truths = [p.gyro.noise.si(), p.accel.noise.si()];
    let mut worst = [0.0f64; 3];
    for (t, chans) in [&s.gyro, &s.accel].iter().enumerate() {
        for (axis, y) in chans.iter().enumerate() {
            let curve = allan_deviation(y, RATE, &AllanOptions::default()).unwrap();
            let fit = fit_noise(&curve, &FitOptions::default()).unwrap();
            let truth = [truths[t].n[axis], truths[t].b[axis], truths[t].k[axis]];
            let got = [fit.terms[1].value, fit.terms[2].value, fit.terms[3].value];
            for j in 0..3 {
                let rel = got[j] / truth[j] - 1.0;
                println!(
                    "seed {seed} triad {t} axis {axis} {}: fit {:.4e} truth {:.4e} rel {rel:+.3} sig {:?} R {:?}",
                    ["N", "B", "K"][j],
                    got[j],
                    truth[j],
                    fit.terms[j + 1].sigma.map(|s| s / truth[j]),
                    fit.terms[4]
                );
                worst[j] = worst[j].max(rel.abs());
            }
        }
    }
    println!(
        "seed {seed}: worst |rel| N {:.3} B {:.3} K {:.3}",
        worst[0], worst[1], worst[2]
    );
    worst
}

fn check(seed: u64) {
    let [n, b, k] = recover(seed);
    assert!(n < 0.10, "seed {seed}: N off by {n:.3}");
    assert!(k < 0.10, "seed {seed}: K off by {k:.3}");
    assert!(b < 0.20, "seed {seed}: B off by {b:.3}");
}

#[test]
fn seed_1() {
    check(1);
}
#[test]
fn seed_2() {
    check(2);
}
#[test]
fn seed_3() {
    check(3);
}
#[test]
fn seed_4() {
    check(4);
}
#[test]
fn seed_5() {
    check(5);
}
#[test]
fn seed_6() {
    check(6);
}
#[test]
fn seed_7() {
    check(7);
}
#[test]
fn seed_8() {
    check(8);
}

#[test]
fn people_units_of_the_test_profile() {
    // Guard the test's own truth: the profile parses to the intended SI values.
    let g = GyroNoise::from_si(&profile().gyro.noise.si());
    assert!((g.arw_deg_sqrt_h[1] - 0.033).abs() < 1e-12);
    assert!(matches!(
        profile().gyro.bias_instability_model,
        BiasInstabilityModel::GaussMarkovSum { .. }
    ));
}
