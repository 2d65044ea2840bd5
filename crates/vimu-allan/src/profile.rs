//! Sensor profiles: the TOML files in `scenarios/profiles/`.
//!
//! A profile holds, per triad (gyro, accel), the five Allan noise terms per axis under
//! `[gyro.noise]` / `[accel.noise]` in people's units (the key names the unit), the model
//! used to synthesize bias instability, and the deterministic terms a simulator needs:
//! turn-on bias, scale factor, misalignment/non-orthogonality, gyro g-sensitivity, output
//! resolution (LSB), output bandwidth and sample rate. Deterministic terms are 1σ spreads
//! over units: [`crate::ErrorModel`] draws one unit's values from its seed.
//!
//! Convert to SI with [`GyroNoise::si`] / [`AccelNoise::si`]; everything inside the crate is SI.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{AllanError, Result, check_nonneg};
use crate::thermal::{AccelThermal, GyroThermal, ThermalEnvironment};
use crate::units::*;

/// The five Allan noise terms of one triad, per axis, in SI (see [`crate::units`]).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct NoiseTerms {
    /// Quantization Q (rad or m/s).
    pub q: [f64; 3],
    /// Angle / velocity random walk N (rad/√s or m/s/√s).
    pub n: [f64; 3],
    /// Bias instability B (rad/s or m/s²); Allan floor σ = √(2 ln2/π)·B ≈ 0.664 B.
    pub b: [f64; 3],
    /// Rate random walk K (rad/s/√s or m/s²/√s).
    pub k: [f64; 3],
    /// Rate ramp R (rad/s² or m/s³).
    pub r: [f64; 3],
}

/// How bias instability is synthesized.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum BiasInstabilityModel {
    /// One first-order Gauss-Markov process whose Allan peak equals the floor 0.664 B
    /// (peak near τ = 1.89 T). The curve is a bump, not a floor.
    GaussMarkov {
        /// Correlation time T (s).
        corr_time_s: f64,
    },
    /// A sum of first-order Gauss-Markov processes with log-spaced correlation times and equal
    /// variances: a flicker-like flat Allan floor √(2 ln2/π)·B, σ² within 5 % of the floor
    /// from 4·`tau_min_s` to `tau_max_s`/2 (see `synth::bias_instability_terms`).
    GaussMarkovSum {
        /// Shortest correlation time (s).
        tau_min_s: f64,
        /// Longest correlation time (s).
        tau_max_s: f64,
        /// Terms per decade of correlation time.
        #[serde(default = "default_terms_per_decade")]
        terms_per_decade: u32,
    },
}

fn default_terms_per_decade() -> u32 {
    2
}

impl Default for BiasInstabilityModel {
    fn default() -> Self {
        BiasInstabilityModel::GaussMarkovSum {
            tau_min_s: 1.0,
            tau_max_s: 1000.0,
            terms_per_decade: 2,
        }
    }
}

/// Gyro noise terms per axis, in people's units.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GyroNoise {
    /// Angle quantization Q (µrad).
    pub quantization_urad: [f64; 3],
    /// Angle random walk N (deg/√h).
    pub arw_deg_sqrt_h: [f64; 3],
    /// Bias instability B (deg/h).
    pub bias_instability_deg_h: [f64; 3],
    /// Rate random walk K (deg/h/√h).
    pub rrw_deg_h_sqrt_h: [f64; 3],
    /// Rate ramp R (deg/h²).
    pub rate_ramp_deg_h2: [f64; 3],
}

/// Accelerometer noise terms per axis, in people's units.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AccelNoise {
    /// Velocity quantization Q (mm/s).
    pub quantization_mm_s: [f64; 3],
    /// Velocity random walk N (m/s/√h).
    pub vrw_m_s_sqrt_h: [f64; 3],
    /// Bias instability B (µg).
    pub bias_instability_ug: [f64; 3],
    /// Rate (acceleration) random walk K (m/s/h/√h).
    pub rrw_m_s_h_sqrt_h: [f64; 3],
    /// Rate ramp R (m/s/h²).
    pub rate_ramp_m_s_h2: [f64; 3],
}

fn map3(v: [f64; 3], f: impl Fn(f64) -> f64) -> [f64; 3] {
    [f(v[0]), f(v[1]), f(v[2])]
}

impl GyroNoise {
    /// SI terms.
    pub fn si(&self) -> NoiseTerms {
        NoiseTerms {
            q: map3(self.quantization_urad, |v| v * 1e-6),
            n: map3(self.arw_deg_sqrt_h, arw_from_deg_sqrt_h),
            b: map3(self.bias_instability_deg_h, rate_from_deg_h),
            k: map3(self.rrw_deg_h_sqrt_h, rrw_from_deg_h_sqrt_h),
            r: map3(self.rate_ramp_deg_h2, ramp_from_deg_h2),
        }
    }
    /// From SI terms.
    pub fn from_si(t: &NoiseTerms) -> Self {
        GyroNoise {
            quantization_urad: map3(t.q, |v| v * 1e6),
            arw_deg_sqrt_h: map3(t.n, arw_to_deg_sqrt_h),
            bias_instability_deg_h: map3(t.b, rate_to_deg_h),
            rrw_deg_h_sqrt_h: map3(t.k, rrw_to_deg_h_sqrt_h),
            rate_ramp_deg_h2: map3(t.r, ramp_to_deg_h2),
        }
    }
}

impl AccelNoise {
    /// SI terms.
    pub fn si(&self) -> NoiseTerms {
        NoiseTerms {
            q: map3(self.quantization_mm_s, |v| v * 1e-3),
            n: map3(self.vrw_m_s_sqrt_h, vrw_from_m_s_sqrt_h),
            b: map3(self.bias_instability_ug, acc_from_ug),
            k: map3(self.rrw_m_s_h_sqrt_h, acc_rrw_from_m_s_h_sqrt_h),
            r: map3(self.rate_ramp_m_s_h2, acc_ramp_from_m_s_h2),
        }
    }
    /// From SI terms.
    pub fn from_si(t: &NoiseTerms) -> Self {
        AccelNoise {
            quantization_mm_s: map3(t.q, |v| v * 1e3),
            vrw_m_s_sqrt_h: map3(t.n, vrw_to_m_s_sqrt_h),
            bias_instability_ug: map3(t.b, acc_to_ug),
            rrw_m_s_h_sqrt_h: map3(t.k, acc_rrw_to_m_s_h_sqrt_h),
            rate_ramp_m_s_h2: map3(t.r, acc_ramp_to_m_s_h2),
        }
    }
}

/// The gyro triad of a profile.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GyroSpec {
    /// Allan noise terms.
    pub noise: GyroNoise,
    /// 1σ uncertainty of each noise term where the profile comes from a fit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_sigma: Option<GyroNoise>,
    /// How bias instability is synthesized.
    pub bias_instability_model: BiasInstabilityModel,
    /// Turn-on bias (bias repeatability), 1σ per axis (deg/h).
    pub turn_on_bias_deg_h: [f64; 3],
    /// Scale-factor error, 1σ per axis (ppm).
    pub scale_factor_ppm: [f64; 3],
    /// Misalignment and non-orthogonality, 1σ of each of the six off-diagonal small angles (mrad).
    pub misalignment_mrad: f64,
    /// g-sensitivity, 1σ of each of the nine matrix elements (deg/h per g of specific force).
    pub g_sensitivity_deg_h_per_g: f64,
    /// Output resolution (deg/s); 0 for none.
    pub lsb_deg_s: f64,
    /// Temperature dependence (needs the profile's `[thermal]` section); absent: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thermal: Option<GyroThermal>,
}

/// The accelerometer triad of a profile.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AccelSpec {
    /// Allan noise terms.
    pub noise: AccelNoise,
    /// 1σ uncertainty of each noise term where the profile comes from a fit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_sigma: Option<AccelNoise>,
    /// How bias instability is synthesized.
    pub bias_instability_model: BiasInstabilityModel,
    /// Turn-on bias (bias repeatability), 1σ per axis (mg).
    pub turn_on_bias_mg: [f64; 3],
    /// Scale-factor error, 1σ per axis (ppm).
    pub scale_factor_ppm: [f64; 3],
    /// Misalignment and non-orthogonality, 1σ of each of the six off-diagonal small angles (mrad).
    pub misalignment_mrad: f64,
    /// Output resolution (mg); 0 for none.
    pub lsb_mg: f64,
    /// Temperature dependence (needs the profile's `[thermal]` section); absent: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thermal: Option<AccelThermal>,
}

/// A sensor profile (one TOML file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorProfile {
    /// Short name, e.g. "HGuide i300".
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Where each number came from.
    #[serde(default)]
    pub sources: Vec<String>,
    /// Native output rate (Hz). Synthesis may run at any rate.
    pub sample_rate_hz: f64,
    /// Output bandwidth (Hz, −3 dB of a 2nd-order Butterworth applied to the true signal);
    /// absent: no filtering.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bandwidth_hz: Option<f64>,
    /// The unit's temperature over a power-on and its temperature sensor; absent: the unit
    /// reports no temperature and has no thermal errors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thermal: Option<ThermalEnvironment>,
    /// Gyro triad.
    #[serde(default)]
    pub gyro: GyroSpec,
    /// Accelerometer triad.
    #[serde(default)]
    pub accel: AccelSpec,
}

fn check_model(m: &BiasInstabilityModel, what: &'static str) -> Result<()> {
    match *m {
        BiasInstabilityModel::GaussMarkov { corr_time_s } => {
            if !(corr_time_s.is_finite() && corr_time_s > 0.0) {
                return Err(AllanError::param(
                    what,
                    format!("corr_time_s must be > 0, got {corr_time_s}"),
                ));
            }
        }
        BiasInstabilityModel::GaussMarkovSum {
            tau_min_s,
            tau_max_s,
            terms_per_decade,
        } => {
            if !(tau_min_s.is_finite() && tau_max_s.is_finite() && tau_min_s > 0.0 && tau_max_s >= tau_min_s)
            {
                return Err(AllanError::param(
                    what,
                    format!("need 0 < tau_min_s <= tau_max_s, got {tau_min_s}, {tau_max_s}"),
                ));
            }
            if terms_per_decade == 0 || terms_per_decade > 20 {
                return Err(AllanError::param(what, "terms_per_decade must be 1..=20"));
            }
        }
    }
    Ok(())
}

fn check_terms(t: &NoiseTerms, what: &'static str) -> Result<()> {
    for (name, v) in [
        ("quantization", t.q),
        ("random walk", t.n),
        ("bias instability", t.b),
        ("rate random walk", t.k),
    ] {
        if v.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(AllanError::param(
                what,
                format!("{name} must be finite and >= 0, got {v:?}"),
            ));
        }
    }
    if t.r.iter().any(|x| !x.is_finite()) {
        return Err(AllanError::param(
            what,
            format!("rate ramp must be finite, got {:?}", t.r),
        ));
    }
    Ok(())
}

impl SensorProfile {
    /// Parse and validate a profile from TOML text.
    pub fn from_toml_str(text: &str) -> std::result::Result<Self, String> {
        let p: SensorProfile = toml::from_str(text).map_err(|e| e.to_string())?;
        p.validate().map_err(|e| e.to_string())?;
        Ok(p)
    }

    /// Read and validate a profile file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| AllanError::io(path, e))?;
        Self::from_toml_str(&text).map_err(|problem| AllanError::Profile {
            file: path.to_path_buf(),
            problem,
        })
    }

    /// This profile with its thermal error coefficients (the 1σ spreads of `[gyro.thermal]`
    /// and `[accel.thermal]`) multiplied by `f`; the temperature environment is unchanged.
    pub fn with_thermal_scale(mut self, f: f64) -> Self {
        let m = |v: &mut [f64; 3]| v.iter_mut().for_each(|x| *x *= f);
        if let Some(g) = self.gyro.thermal.as_mut() {
            m(&mut g.bias_deg_h_per_c);
            m(&mut g.bias_deg_h_per_c2);
            m(&mut g.scale_factor_ppm_per_c);
            m(&mut g.hysteresis_deg_h);
        }
        if let Some(a) = self.accel.thermal.as_mut() {
            m(&mut a.bias_mg_per_c);
            m(&mut a.bias_mg_per_c2);
            m(&mut a.scale_factor_ppm_per_c);
            m(&mut a.hysteresis_mg);
        }
        self
    }

    /// TOML text of this profile.
    pub fn to_toml_string(&self) -> String {
        // Serializing these plain structs cannot fail.
        toml::to_string(self).unwrap_or_default()
    }

    /// Check every number is usable.
    pub fn validate(&self) -> Result<()> {
        if !(self.sample_rate_hz.is_finite() && self.sample_rate_hz > 0.0) {
            return Err(AllanError::param(
                "sample_rate_hz",
                format!("must be > 0, got {}", self.sample_rate_hz),
            ));
        }
        if let Some(bw) = self.bandwidth_hz
            && !(bw.is_finite() && bw > 0.0)
        {
            return Err(AllanError::param(
                "bandwidth_hz",
                format!("must be > 0, got {bw}"),
            ));
        }
        check_terms(&self.gyro.noise.si(), "gyro.noise")?;
        check_terms(&self.accel.noise.si(), "accel.noise")?;
        check_model(&self.gyro.bias_instability_model, "gyro.bias_instability_model")?;
        check_model(&self.accel.bias_instability_model, "accel.bias_instability_model")?;
        check_nonneg(&self.gyro.turn_on_bias_deg_h, "gyro.turn_on_bias_deg_h")?;
        check_nonneg(&self.gyro.scale_factor_ppm, "gyro.scale_factor_ppm")?;
        check_nonneg(
            &[
                self.gyro.misalignment_mrad,
                self.gyro.g_sensitivity_deg_h_per_g,
                self.gyro.lsb_deg_s,
            ],
            "gyro misalignment_mrad / g_sensitivity_deg_h_per_g / lsb_deg_s",
        )?;
        check_nonneg(&self.accel.turn_on_bias_mg, "accel.turn_on_bias_mg")?;
        check_nonneg(&self.accel.scale_factor_ppm, "accel.scale_factor_ppm")?;
        check_nonneg(
            &[self.accel.misalignment_mrad, self.accel.lsb_mg],
            "accel misalignment_mrad / lsb_mg",
        )?;
        if let Some(t) = &self.thermal {
            t.validate()?;
        }
        if let Some(t) = &self.gyro.thermal {
            t.validate()?;
        }
        if let Some(t) = &self.accel.thermal {
            t.validate()?;
        }
        if self.thermal.is_none() && (self.gyro.thermal.is_some() || self.accel.thermal.is_some()) {
            return Err(AllanError::param(
                "thermal",
                "[gyro.thermal] / [accel.thermal] need a [thermal] section (the unit's temperature)",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn si_round_trip_and_toml_round_trip() {
        let mut p = SensorProfile {
            name: "t".into(),
            description: String::new(),
            sources: vec!["test".into()],
            sample_rate_hz: 200.0,
            bandwidth_hz: Some(50.0),
            thermal: None,
            gyro: GyroSpec::default(),
            accel: AccelSpec::default(),
        };
        p.gyro.noise.arw_deg_sqrt_h = [0.15, 0.2, 0.25];
        p.gyro.noise.bias_instability_deg_h = [3.0, 3.0, 3.0];
        p.accel.noise.bias_instability_ug = [100.0; 3];
        p.gyro.bias_instability_model = BiasInstabilityModel::GaussMarkov { corr_time_s: 100.0 };
        let back = SensorProfile::from_toml_str(&p.to_toml_string()).unwrap();
        assert_eq!(back, p);
        let g = GyroNoise::from_si(&p.gyro.noise.si());
        for i in 0..3 {
            assert!((g.arw_deg_sqrt_h[i] - p.gyro.noise.arw_deg_sqrt_h[i]).abs() < 1e-12);
        }
        // 100 µg = 9.80665e-4 m/s².
        assert!((p.accel.noise.si().b[0] - 9.80665e-4).abs() < 1e-15);
    }

    #[test]
    fn rejects_bad_values_and_unknown_keys() {
        let ok = "name = \"x\"\nsample_rate_hz = 100.0\n";
        assert!(SensorProfile::from_toml_str(ok).is_ok());
        assert!(SensorProfile::from_toml_str("name = \"x\"\nsample_rate_hz = 0.0\n").is_err());
        assert!(SensorProfile::from_toml_str("name = \"x\"\nsample_rate_hz = 1.0\narw = 3\n").is_err());
        let neg = "name = \"x\"\nsample_rate_hz = 1.0\n[gyro.noise]\narw_deg_sqrt_h = [-1.0, 0.0, 0.0]\n";
        assert!(SensorProfile::from_toml_str(neg).is_err());
        let typo = "name = \"x\"\nsample_rate_hz = 1.0\n[gyro.noise]\narw_deg_h = [1.0, 0.0, 0.0]\n";
        assert!(SensorProfile::from_toml_str(typo).is_err());
    }
}
