//! Temperature-dependent errors: the unit's temperature over one power-on and what it does to
//! the biases and scale factors.
//!
//! Temperature of one power-on (t from switch-on, `load` ∈ [0, 1] the platform's heat source,
//! e.g. a car's engine):
//!
//! ```text
//! T(t) = T_amb + D·t + ΔT_w·(1 − e^{−t/τ_w}) + H(t)      H' = (S·load − H)/τ_s
//! ```
//!
//! with T_amb, D, ΔT_w and τ_w drawn per power-on ([`ThermalEnvironment`]) and S the
//! self-heating at full load. Errors per axis, with ΔT = T − T_cal:
//!
//! ```text
//! b_T = c₁·ΔT + c₂·ΔT² + h·p(T)         s_T = k₁·ΔT   (multiplies the calibrated signal)
//! ```
//!
//! c₁, c₂, k₁ and h are one unit's values (drawn from the profile's 1σ spreads by the unit
//! seed), each scaled per power-on by (1 + r·n), n ~ N(0, 1), r the profile's
//! `power_on_residual`. p ∈ [−1, 1] is a play operator (backlash) of width w: it follows a
//! rising temperature at +1 and a falling one at −1 and holds its value while the temperature
//! turns within w, so heating and cooling through the same temperature give biases 2h apart
//! (rate-independent hysteresis). The unit reports T plus white noise, rounded to its LSB.
//!
//! All draws come from streams of their own (see [`ThermalUnit::draw`] and
//! [`PowerOn::draw`]), so a profile without a `[thermal]` section gives the same output as
//! before thermal errors existed, and switching thermal terms on changes nothing else.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{AllanError, Result, check_nonneg};
use crate::units::{acc_from_mg, rate_from_deg_h};

/// The `[thermal]` section of a profile: the environment of each power-on and the unit's
/// temperature sensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThermalEnvironment {
    /// Temperature at which the thermal errors are zero (the factory calibration's), °C.
    pub calibration_c: f64,
    /// Mean ambient temperature at switch-on, °C.
    pub ambient_c: f64,
    /// 1σ of the ambient over power-ons, °C.
    pub ambient_sd_c: f64,
    /// 1σ of a linear ambient drift over a power-on (cabin heating, sun), °C/h.
    pub ambient_drift_sd_c_h: f64,
    /// Mean warm-up rise from the ambient to the operating temperature, °C (self-heating of
    /// the unit's electronics after switch-on).
    pub warmup_rise_c: f64,
    /// 1σ of the warm-up rise over power-ons, °C.
    pub warmup_rise_sd_c: f64,
    /// Mean warm-up time constant, s.
    pub warmup_tau_s: f64,
    /// 1σ of the warm-up time constant over power-ons, s.
    pub warmup_tau_sd_s: f64,
    /// Extra rise at full platform load (engine, motors), °C; 0 for none.
    pub self_heating_c: f64,
    /// Time constant of the load heating, s.
    pub self_heating_tau_s: f64,
    /// Width of the hysteresis play operator, °C.
    pub hysteresis_width_c: f64,
    /// Relative 1σ of each thermal coefficient from one power-on to the next.
    pub power_on_residual: f64,
    /// White noise of the reported temperature, °C.
    pub sensor_noise_c: f64,
    /// Resolution of the reported temperature, °C; 0 for none.
    pub sensor_lsb_c: f64,
}

impl Default for ThermalEnvironment {
    fn default() -> Self {
        ThermalEnvironment {
            calibration_c: 25.0,
            ambient_c: 20.0,
            ambient_sd_c: 0.0,
            ambient_drift_sd_c_h: 0.0,
            warmup_rise_c: 0.0,
            warmup_rise_sd_c: 0.0,
            warmup_tau_s: 600.0,
            warmup_tau_sd_s: 0.0,
            self_heating_c: 0.0,
            self_heating_tau_s: 600.0,
            hysteresis_width_c: 2.0,
            power_on_residual: 0.0,
            sensor_noise_c: 0.0,
            sensor_lsb_c: 0.0,
        }
    }
}

/// Gyro thermal terms (`[gyro.thermal]`), 1σ over units per axis.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GyroThermal {
    /// Linear bias coefficient c₁ (deg/h per °C).
    pub bias_deg_h_per_c: [f64; 3],
    /// Quadratic bias coefficient c₂ (deg/h per °C²).
    pub bias_deg_h_per_c2: [f64; 3],
    /// Scale-factor coefficient k₁ (ppm per °C).
    pub scale_factor_ppm_per_c: [f64; 3],
    /// Hysteresis half-amplitude h (deg/h).
    pub hysteresis_deg_h: [f64; 3],
}

/// Accelerometer thermal terms (`[accel.thermal]`), 1σ over units per axis.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AccelThermal {
    /// Linear bias coefficient c₁ (mg per °C).
    pub bias_mg_per_c: [f64; 3],
    /// Quadratic bias coefficient c₂ (mg per °C²).
    pub bias_mg_per_c2: [f64; 3],
    /// Scale-factor coefficient k₁ (ppm per °C).
    pub scale_factor_ppm_per_c: [f64; 3],
    /// Hysteresis half-amplitude h (mg).
    pub hysteresis_mg: [f64; 3],
}

impl ThermalEnvironment {
    pub fn validate(&self) -> Result<()> {
        for (v, what) in [
            (self.calibration_c, "thermal.calibration_c"),
            (self.ambient_c, "thermal.ambient_c"),
            (self.warmup_rise_c, "thermal.warmup_rise_c"),
            (self.self_heating_c, "thermal.self_heating_c"),
        ] {
            if !v.is_finite() {
                return Err(AllanError::param(what, format!("must be finite, got {v}")));
            }
        }
        check_nonneg(
            &[
                self.ambient_sd_c,
                self.ambient_drift_sd_c_h,
                self.warmup_rise_sd_c,
                self.warmup_tau_sd_s,
                self.power_on_residual,
                self.sensor_noise_c,
                self.sensor_lsb_c,
            ],
            "thermal spreads (…_sd_…, power_on_residual, sensor_noise_c, sensor_lsb_c)",
        )?;
        for (v, what) in [
            (self.warmup_tau_s, "thermal.warmup_tau_s"),
            (self.self_heating_tau_s, "thermal.self_heating_tau_s"),
            (self.hysteresis_width_c, "thermal.hysteresis_width_c"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(AllanError::param(what, format!("must be > 0, got {v}")));
            }
        }
        Ok(())
    }
}

impl GyroThermal {
    pub fn validate(&self) -> Result<()> {
        let all: Vec<f64> = [
            self.bias_deg_h_per_c,
            self.bias_deg_h_per_c2,
            self.scale_factor_ppm_per_c,
            self.hysteresis_deg_h,
        ]
        .concat();
        check_nonneg(&all, "gyro.thermal")
    }
}

impl AccelThermal {
    pub fn validate(&self) -> Result<()> {
        let all: Vec<f64> = [
            self.bias_mg_per_c,
            self.bias_mg_per_c2,
            self.scale_factor_ppm_per_c,
            self.hysteresis_mg,
        ]
        .concat();
        check_nonneg(&all, "accel.thermal")
    }
}

/// Thermal coefficients of one triad, SI (bias per °C in rad/s or m/s², scale factor per °C
/// dimensionless).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct TriadThermal {
    pub c1: [f64; 3],
    pub c2: [f64; 3],
    pub k1: [f64; 3],
    pub hysteresis: [f64; 3],
}

impl TriadThermal {
    fn scaled(&self, f: [[f64; 4]; 3]) -> Self {
        TriadThermal {
            c1: std::array::from_fn(|i| self.c1[i] * f[i][0]),
            c2: std::array::from_fn(|i| self.c2[i] * f[i][1]),
            k1: std::array::from_fn(|i| self.k1[i] * f[i][2]),
            hysteresis: std::array::from_fn(|i| self.hysteresis[i] * f[i][3]),
        }
    }

    /// Bias at ΔT with play-operator output p.
    pub fn bias(&self, axis: usize, dt_c: f64, p: f64) -> f64 {
        self.c1[axis] * dt_c + self.c2[axis] * dt_c * dt_c + self.hysteresis[axis] * p
    }
}

/// One unit's thermal coefficients (gyro, accelerometer).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ThermalUnit {
    pub gyro: TriadThermal,
    pub accel: TriadThermal,
}

/// Salts of the thermal streams (distinct from every other use of the seeds).
const SALT_UNIT: u64 = 0x7468_6572_6d5f_756e; // "therm_un"
const SALT_POWER_ON: u64 = 0x7468_6572_6d5f_706f; // "therm_po"

/// SplitMix64's finalizer of `seed ^ salt`: independent streams from one seed.
fn mix(seed: u64, salt: u64) -> u64 {
    let mut z = (seed ^ salt).wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

impl ThermalUnit {
    /// Draws a unit from the 1σ spreads, from its own stream of `seed` (the unit seed where
    /// recordings share a unit).
    pub fn draw(g: &GyroThermal, a: &AccelThermal, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(mix(seed, SALT_UNIT));
        let mut d = |sd: [f64; 3], unit: fn(f64) -> f64| -> [f64; 3] {
            std::array::from_fn(|i| unit(sd[i]) * normal(&mut rng))
        };
        let gyro = TriadThermal {
            c1: d(g.bias_deg_h_per_c, rate_from_deg_h),
            c2: d(g.bias_deg_h_per_c2, rate_from_deg_h),
            k1: d(g.scale_factor_ppm_per_c, |v| v * 1e-6),
            // The hysteresis amplitude's sign is a unit's property too.
            hysteresis: d(g.hysteresis_deg_h, rate_from_deg_h),
        };
        let accel = TriadThermal {
            c1: d(a.bias_mg_per_c, acc_from_mg),
            c2: d(a.bias_mg_per_c2, acc_from_mg),
            k1: d(a.scale_factor_ppm_per_c, |v| v * 1e-6),
            hysteresis: d(a.hysteresis_mg, acc_from_mg),
        };
        ThermalUnit { gyro, accel }
    }
}

/// One power-on's draws: the temperature history's parameters and the coefficients in effect.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerOn {
    pub ambient_c: f64,
    pub drift_c_s: f64,
    pub rise_c: f64,
    pub tau_s: f64,
    /// The unit's coefficients with this power-on's residuals applied.
    pub coefficients: ThermalUnit,
}

impl PowerOn {
    /// Draws a power-on from its own stream of `seed` (the sequence's seed).
    pub fn draw(env: &ThermalEnvironment, unit: &ThermalUnit, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(mix(seed, SALT_POWER_ON));
        let ambient_c = env.ambient_c + env.ambient_sd_c * normal(&mut rng);
        let drift_c_s = env.ambient_drift_sd_c_h * normal(&mut rng) / 3600.0;
        let rise_c = (env.warmup_rise_c + env.warmup_rise_sd_c * normal(&mut rng)).max(0.0);
        // A time constant below a tenth of the mean would be a different physical unit.
        let tau_s = (env.warmup_tau_s + env.warmup_tau_sd_s * normal(&mut rng)).max(0.1 * env.warmup_tau_s);
        let r = env.power_on_residual;
        let mut f = || -> [[f64; 4]; 3] {
            std::array::from_fn(|_| std::array::from_fn(|_| 1.0 + r * normal(&mut rng)))
        };
        let coefficients = ThermalUnit {
            gyro: unit.gyro.scaled(f()),
            accel: unit.accel.scaled(f()),
        };
        PowerOn {
            ambient_c,
            drift_c_s,
            rise_c,
            tau_s,
            coefficients,
        }
    }
}

/// The running thermal state of one power-on, sample by sample.
#[derive(Clone, Debug)]
pub struct ThermalState {
    env: ThermalEnvironment,
    pub power_on: PowerOn,
    heat_c: f64,
    heat_phi: f64,
    play: f64,
    true_c: f64,
    reported_c: f64,
    rng: ChaCha8Rng,
}

/// Thermal errors of one sample.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ThermalErrors {
    pub gyro_bias: [f64; 3],
    pub gyro_scale: [f64; 3],
    pub accel_bias: [f64; 3],
    pub accel_scale: [f64; 3],
}

impl ThermalState {
    /// Starts a power-on at t = 0.
    pub fn new(env: &ThermalEnvironment, unit: &ThermalUnit, seed: u64, dt: f64) -> Self {
        let power_on = PowerOn::draw(env, unit, seed);
        let mut rng = ChaCha8Rng::seed_from_u64(mix(seed, SALT_POWER_ON ^ 1));
        let true_c = power_on.ambient_c;
        let reported_c = report(env, true_c, &mut rng);
        ThermalState {
            env: env.clone(),
            power_on,
            heat_c: 0.0,
            heat_phi: (-dt / env.self_heating_tau_s).exp(),
            play: true_c,
            true_c,
            reported_c,
            rng,
        }
    }

    /// Advances to time t (s from switch-on) under `load` ∈ [0, 1] and returns the errors.
    pub fn step(&mut self, t: f64, load: f64) -> ThermalErrors {
        let p = &self.power_on;
        let target = self.env.self_heating_c * load.clamp(0.0, 1.0);
        self.heat_c = target + (self.heat_c - target) * self.heat_phi;
        self.true_c = p.ambient_c + p.drift_c_s * t + p.rise_c * (1.0 - (-t / p.tau_s).exp()) + self.heat_c;
        let half = 0.5 * self.env.hysteresis_width_c;
        self.play = self.play.clamp(self.true_c - half, self.true_c + half);
        let pos = (self.true_c - self.play) / half;
        self.reported_c = report(&self.env, self.true_c, &mut self.rng);
        let d = self.true_c - self.env.calibration_c;
        let (g, a) = (&p.coefficients.gyro, &p.coefficients.accel);
        ThermalErrors {
            gyro_bias: std::array::from_fn(|i| g.bias(i, d, pos)),
            gyro_scale: std::array::from_fn(|i| g.k1[i] * d),
            accel_bias: std::array::from_fn(|i| a.bias(i, d, pos)),
            accel_scale: std::array::from_fn(|i| a.k1[i] * d),
        }
    }

    /// The environment this state was started with.
    pub fn env(&self) -> &ThermalEnvironment {
        &self.env
    }

    /// The unit's true temperature at the last step, °C.
    pub fn true_c(&self) -> f64 {
        self.true_c
    }

    /// The temperature the unit reports at the last step, °C.
    pub fn reported_c(&self) -> f64 {
        self.reported_c
    }
}

fn report(env: &ThermalEnvironment, t: f64, rng: &mut ChaCha8Rng) -> f64 {
    let mut v = t;
    if env.sensor_noise_c > 0.0 {
        v += env.sensor_noise_c * normal(rng);
    }
    if env.sensor_lsb_c > 0.0 {
        v = (v / env.sensor_lsb_c).round() * env.sensor_lsb_c;
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env() -> ThermalEnvironment {
        ThermalEnvironment {
            ambient_c: 10.0,
            warmup_rise_c: 20.0,
            warmup_tau_s: 100.0,
            hysteresis_width_c: 2.0,
            ..ThermalEnvironment::default()
        }
    }

    #[test]
    fn warm_up_follows_the_exponential_and_load_heats() {
        let mut e = env();
        e.self_heating_c = 4.0;
        e.self_heating_tau_s = 50.0;
        let unit = ThermalUnit::default();
        let dt = 0.01;
        let mut s = ThermalState::new(&e, &unit, 7, dt);
        let mut k = 0usize;
        let mut at = |s: &mut ThermalState, until: f64, load: f64| {
            while (k as f64) * dt < until - 1e-9 {
                k += 1;
                s.step(k as f64 * dt, load);
            }
        };
        at(&mut s, 100.0, 0.0);
        // One time constant: 1 − e^{−1} of the rise.
        let want = 10.0 + 20.0 * (1.0 - (-1.0f64).exp());
        assert!((s.true_c() - want).abs() < 1e-9, "{} vs {want}", s.true_c());
        at(&mut s, 1100.0, 1.0);
        // 1000 s = 20 load time constants: the full self-heating on top of the warm-up.
        let want = 10.0 + 20.0 * (1.0 - (-11.0f64).exp()) + 4.0;
        assert!((s.true_c() - want).abs() < 1e-6, "{} vs {want}", s.true_c());
    }

    #[test]
    fn hysteresis_separates_heating_from_cooling_by_twice_the_amplitude() {
        let e = ThermalEnvironment {
            ambient_c: 25.0,
            ..ThermalEnvironment::default()
        };
        let mut unit = ThermalUnit::default();
        unit.gyro.hysteresis = [1e-4, 0.0, 0.0];
        let mut s = ThermalState::new(&e, &unit, 1, 1.0);
        // Drive the temperature by hand: up 5 °C, back down 5 °C.
        let mut biases = Vec::new();
        for k in 0..=100 {
            let x = if k <= 50 {
                k as f64 * 0.1
            } else {
                (100 - k) as f64 * 0.1
            };
            s.power_on.ambient_c = 25.0 + x;
            biases.push(s.step(0.0, 0.0).gyro_bias[0]);
        }
        // At +2.5 °C going up the bias is +h, coming down −h.
        assert!((biases[25] - 1e-4).abs() < 1e-12, "{}", biases[25]);
        assert!((biases[75] + 1e-4).abs() < 1e-12, "{}", biases[75]);
        // Turning at the top (30 °C): within the play width the bias moves linearly from +h
        // to −h, through zero 1 °C below the top.
        assert!(biases[60].abs() < 1e-12, "{}", biases[60]);
        assert!((biases[55] - 0.5e-4).abs() < 1e-12, "{}", biases[55]);
    }

    #[test]
    fn draws_are_reproducible_and_independent_of_each_other() {
        let g = GyroThermal {
            bias_deg_h_per_c: [1.0; 3],
            ..GyroThermal::default()
        };
        let a = AccelThermal::default();
        let u1 = ThermalUnit::draw(&g, &a, 5);
        assert_eq!(u1, ThermalUnit::draw(&g, &a, 5));
        assert_ne!(u1, ThermalUnit::draw(&g, &a, 6));
        let mut e = env();
        e.power_on_residual = 0.1;
        let p1 = PowerOn::draw(&e, &u1, 9);
        let p2 = PowerOn::draw(&e, &u1, 10);
        assert_ne!(p1.coefficients, p2.coefficients);
        // Residual 10 %: every coefficient stays within 50 % of the unit's.
        for p in [p1, p2] {
            for i in 0..3 {
                let r = p.coefficients.gyro.c1[i] / u1.gyro.c1[i];
                assert!((r - 1.0).abs() < 0.5, "{r}");
            }
        }
    }
}
