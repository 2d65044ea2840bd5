//! Synthetic paired sequences for tests and quick experiments (the MuJoCo simulator of
//! vimu-sim is the real source of simulated data): a smooth vehicle-like motion with a
//! body vibration both IMUs feel, seen by a reference IMU (its profile's errors) and by a
//! low-cost IMU on a softer mount (an extra mount resonance it alone feels, plus its
//! profile's errors). As the paper's data show, the two IMUs must differ by more than Allan
//! noise for the task to be realistic; the mount resonance provides that.
//!
//! Written through vimu-io's sequence writers, so everything downstream reads them exactly as
//! it reads simulator output or converted recordings.

use std::path::Path;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vimu_allan::{ErrorModel, SensorProfile};
use vimu_core::{ImuSeries, RateSample};
use vimu_io::sequence::{Generator as SeqGenerator, ImuEntry, SequenceMeta};
use vimu_io::{ImuRole, Sequence};

use crate::error::Result;

/// What to synthesize.
#[derive(Clone, Debug)]
pub struct SynthSpec {
    pub seconds: f64,
    pub rate_hz: f64,
    pub lowcost: SensorProfile,
    pub reference: SensorProfile,
    /// Scale of the low-cost mount resonance (1 = 0.4 m/s², 0.02 rad/s at about 30 Hz).
    pub mount_vibration: f64,
    /// Offset the reference stamps by this fraction of a sample (0 = same stamps), to
    /// exercise interpolation.
    pub reference_stamp_shift: f64,
}

impl SynthSpec {
    /// The paper's pair (HGuide i300 low-cost, ISA-100C reference) from `profiles_dir`,
    /// without thermal errors, as the data these tests were written for; the low-cost unit
    /// still reports its temperature. For thermal errors, load the profiles yourself.
    pub fn paper_pair(profiles_dir: &Path, seconds: f64) -> Result<Self> {
        Ok(SynthSpec {
            seconds,
            rate_hz: 200.0,
            lowcost: SensorProfile::load(profiles_dir.join("hguide-i300.toml"))?.with_thermal_scale(0.0),
            reference: SensorProfile::load(profiles_dir.join("novatel-isa-100c.toml"))?
                .with_thermal_scale(0.0),
            mount_vibration: 1.0,
            reference_stamp_shift: 0.0,
        })
    }
}

struct Tone {
    amp: f64,
    freq: f64,
    phase: f64,
}

fn tones(rng: &mut ChaCha8Rng, n: usize, amp: (f64, f64), freq: (f64, f64)) -> Vec<Tone> {
    (0..n)
        .map(|_| Tone {
            amp: rng.random_range(amp.0..amp.1),
            freq: rng.random_range(freq.0..freq.1),
            phase: rng.random_range(0.0..std::f64::consts::TAU),
        })
        .collect()
}

fn eval(ts: &[Tone], t: f64) -> f64 {
    ts.iter()
        .map(|x| x.amp * (std::f64::consts::TAU * x.freq * t + x.phase).sin())
        .sum()
}

/// Writes one paired sequence folder (`lowcost.csv`, `reference.csv`, `meta.toml`).
pub fn write_sequence(dir: &Path, name: &str, spec: &SynthSpec, seed: u64) -> Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Motion: slow manoeuvres (0.02 to 0.5 Hz) and a body vibration both IMUs feel (8-15 Hz).
    let gyro: Vec<Vec<Tone>> = (0..3)
        .map(|_| tones(&mut rng, 4, (0.02, 0.15), (0.02, 0.5)))
        .collect();
    let acc: Vec<Vec<Tone>> = (0..3)
        .map(|_| tones(&mut rng, 4, (0.1, 0.8), (0.02, 0.5)))
        .collect();
    let body_g: Vec<Vec<Tone>> = (0..3)
        .map(|_| tones(&mut rng, 2, (0.002, 0.01), (8.0, 15.0)))
        .collect();
    let body_a: Vec<Vec<Tone>> = (0..3)
        .map(|_| tones(&mut rng, 2, (0.05, 0.2), (8.0, 15.0)))
        .collect();
    // Mount resonance of the low-cost IMU only, amplitude-modulated by the "road" (0.1 Hz).
    let v = spec.mount_vibration;
    let mount_g: Vec<Vec<Tone>> = (0..3)
        .map(|_| tones(&mut rng, 2, (0.01 * v, 0.02 * v), (25.0, 35.0)))
        .collect();
    let mount_a: Vec<Vec<Tone>> = (0..3)
        .map(|_| tones(&mut rng, 2, (0.2 * v, 0.4 * v), (25.0, 35.0)))
        .collect();
    let modulation = tones(&mut rng, 2, (0.2, 0.5), (0.03, 0.2));
    let mut low_err = ErrorModel::new(&spec.lowcost, spec.rate_hz, rng.random())?;
    let mut ref_err = ErrorModel::new(&spec.reference, spec.rate_hz, rng.random())?;
    let n = (spec.seconds * spec.rate_hz).round() as usize;
    let dt = 1.0 / spec.rate_hz;
    let truth = |t: f64| -> ([f64; 3], [f64; 3]) {
        let g = std::array::from_fn(|i| eval(&gyro[i], t) + eval(&body_g[i], t));
        let mut a: [f64; 3] = std::array::from_fn(|i| eval(&acc[i], t) + eval(&body_a[i], t));
        a[2] -= vimu_core::G0; // forward-right-down body at rest: specific force points up (−z).
        (g, a)
    };
    let mut low = Vec::with_capacity(n);
    let mut low_temp = Vec::with_capacity(n);
    let mut refr = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * dt;
        let (g, a) = truth(t);
        let m = 0.6 + eval(&modulation, t);
        let gl: [f64; 3] = std::array::from_fn(|i| g[i] + m * eval(&mount_g[i], t));
        let al: [f64; 3] = std::array::from_fn(|i| a[i] + m * eval(&mount_a[i], t));
        let (mg, ma) = low_err.apply(gl, al);
        low_temp.extend(low_err.temperature_c());
        low.push(RateSample {
            t,
            gyro: Vector3::from(mg),
            accel: Vector3::from(ma),
        });
        let tr = t + spec.reference_stamp_shift * dt;
        let (g, a) = truth(tr);
        let (rg, ra) = ref_err.apply(g, a);
        refr.push(RateSample {
            t: tr,
            gyro: Vector3::from(rg),
            accel: Vector3::from(ra),
        });
    }
    let mut meta = SequenceMeta::new(
        name,
        SeqGenerator::Program {
            program: "vimu-model synthetic".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        },
        spec.rate_hz,
    );
    meta.seed = Some(seed);
    let mut le = ImuEntry::new("lowcost.csv", ImuRole::Lowcost);
    le.profile = Some(spec.lowcost.name.clone());
    let mut re = ImuEntry::new("reference.csv", ImuRole::Reference);
    re.profile = Some(spec.reference.name.clone());
    meta.imu = vec![le, re];
    std::fs::create_dir_all(dir).map_err(|e| crate::error::ModelError::file(dir, e))?;
    let temp = (low_temp.len() == low.len()).then_some(&low_temp[..]);
    vimu_io::sequence::write_imu_with_temperature(dir.join("lowcost.csv"), &ImuSeries::Rates(low), temp)?;
    vimu_io::write_imu(dir.join("reference.csv"), &ImuSeries::Rates(refr))?;
    Sequence::write_meta(dir, &meta)?;
    Ok(())
}

/// A data set: `dir/train/seq_XX` and `dir/val/seq_XX` (and `dir/test/seq_XX`).
pub fn write_dataset(
    dir: &Path,
    spec: &SynthSpec,
    train: usize,
    val: usize,
    test: usize,
    seed: u64,
) -> Result<()> {
    let mut k = 0u64;
    for (sub, count) in [("train", train), ("val", val), ("test", test)] {
        for i in 0..count {
            let name = format!("{sub}_{i:02}");
            write_sequence(
                &dir.join(sub).join(&name),
                &name,
                spec,
                seed.wrapping_add(1000 * k + 17),
            )?;
            k += 1;
        }
    }
    Ok(())
}
