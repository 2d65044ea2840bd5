//! The filter's stochastic IMU model, derived from a vimu-allan sensor profile.
//!
//! Per axis, the EKF carries one first-order Gauss-Markov (GM) state for each bias and each
//! scale factor (KF-GINS). A profile describes more than that: a turn-on bias (constant per
//! run), bias instability synthesized as one or several GM terms, rate random walk, scale
//! factor and misalignment. The mapping, and what it leaves out:
//!
//! * white noise: ARW `N` (rad/√s) and VRW (m/s/√s) are the spectral densities of the gyro and
//!   accelerometer white noise, `q = N²`;
//! * bias: the GM terms that realize the bias instability (exactly the ones the simulator
//!   draws, [`vimu_allan::synth::bias_instability_terms`]) are lumped into one GM with the sum
//!   of their variances and their variance-weighted mean correlation time; its driving noise
//!   is `2σ²/T` plus the rate random walk `K²`. The initial bias variance is the turn-on
//!   variance plus the stationary GM variance (the turn-on bias is then modelled as part of
//!   a process that decays with `T`, which is conservative for runs shorter than `T`);
//! * scale factor: a GM of the profile's 1σ scale factor with a 4 h correlation time (the
//!   KF-GINS default), i.e. nearly a random constant;
//! * misalignment and g-sensitivity are not states (21-state filter); they show up as error.

use nalgebra::Vector3;
use vimu_allan::SensorProfile;
use vimu_allan::synth::bias_instability_terms;
use vimu_allan::units::{acc_from_mg, rate_from_deg_h};

/// Correlation time of the scale-factor states, s (KF-GINS: 4 h).
pub const SCALE_CORR_TIME_S: f64 = 4.0 * 3600.0;

/// Correlation time of the bias in the datasheet mapping, s (KF-GINS's usual 1 h).
pub const DATASHEET_CORR_TIME_S: f64 = 3600.0;

/// How a profile's bias terms become the filter's one Gauss-Markov state per axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BiasMapping {
    /// The Gauss-Markov terms that realize the bias instability lumped into one (total
    /// variance, variance-weighted correlation time), the rate random walk added to its driving
    /// noise; initial variance turn-on² + the GM variance. Exact for a one-term GM profile.
    Lumped,
    /// KF-GINS's datasheet tuning: the bias instability `B` as the GM's σ with one correlation
    /// time of [`DATASHEET_CORR_TIME_S`] (`q = 2B²/T`, no rate random walk); initial variance
    /// turn-on² + `B²`.
    Datasheet,
}

impl BiasMapping {
    /// What `--error-model PROFILE` uses (docs/nav.md, "The stochastic model from a profile").
    pub const DEFAULT: BiasMapping = BiasMapping::Datasheet;
}

vimu_core::choices!(BiasMapping { Lumped => "lumped", Datasheet => "datasheet" });

/// One triad (gyro or accelerometer) of the filter's IMU model, SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriadModel {
    /// White-noise density per axis: rad/s/√Hz (gyro) or m/s²/√Hz (accelerometer).
    pub white: Vector3<f64>,
    /// Stationary standard deviation of the bias GM process per axis.
    pub bias_std: Vector3<f64>,
    /// Correlation time of the bias GM per axis, s.
    pub bias_tau: Vector3<f64>,
    /// Driving-noise density of the bias process per axis (variance per second).
    pub bias_q: Vector3<f64>,
    /// Initial standard deviation of the bias per axis.
    pub bias_init_std: Vector3<f64>,
    /// Scale-factor standard deviation per axis (dimensionless).
    pub scale_std: Vector3<f64>,
    /// Scale-factor correlation time, s.
    pub scale_tau: f64,
}

impl TriadModel {
    /// Driving-noise density of the scale-factor GM (variance per second).
    pub fn scale_q(&self) -> Vector3<f64> {
        self.scale_std.map(|s| 2.0 * s * s / self.scale_tau)
    }

    /// Bias random-walk density a random-walk bias model (GTSAM) should use, per √s.
    pub fn bias_random_walk(&self) -> Vector3<f64> {
        self.bias_q.map(f64::sqrt)
    }
}

/// The filter's IMU error model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuStochastic {
    pub gyro: TriadModel,
    pub accel: TriadModel,
}

fn triad(
    white: [f64; 3],
    bi: [f64; 3],
    rrw: [f64; 3],
    turn_on: [f64; 3],
    scale_ppm: [f64; 3],
    model: &vimu_allan::BiasInstabilityModel,
    mapping: BiasMapping,
) -> TriadModel {
    let mut out = TriadModel {
        white: Vector3::from(white),
        bias_std: Vector3::zeros(),
        bias_tau: Vector3::repeat(SCALE_CORR_TIME_S),
        bias_q: Vector3::zeros(),
        bias_init_std: Vector3::zeros(),
        scale_std: Vector3::from(scale_ppm) * 1e-6,
        scale_tau: SCALE_CORR_TIME_S,
    };
    for i in 0..3 {
        if mapping == BiasMapping::Datasheet {
            out.bias_tau[i] = DATASHEET_CORR_TIME_S;
            out.bias_std[i] = bi[i];
            out.bias_q[i] = 2.0 * bi[i] * bi[i] / DATASHEET_CORR_TIME_S;
            out.bias_init_std[i] = (turn_on[i] * turn_on[i] + bi[i] * bi[i]).sqrt();
            continue;
        }
        let terms = bias_instability_terms(bi[i], model);
        let var: f64 = terms.iter().map(|(_, s)| s * s).sum();
        if var > 0.0 {
            out.bias_tau[i] = terms.iter().map(|(t, s)| t * s * s).sum::<f64>() / var;
        }
        out.bias_std[i] = var.sqrt();
        out.bias_q[i] = 2.0 * var / out.bias_tau[i] + rrw[i] * rrw[i];
        out.bias_init_std[i] = (turn_on[i] * turn_on[i] + var).sqrt();
    }
    out
}

impl ImuStochastic {
    /// The model a profile implies with the default bias mapping (see the module
    /// documentation).
    pub fn from_profile(p: &SensorProfile) -> Self {
        Self::from_profile_with(p, BiasMapping::DEFAULT)
    }

    /// The model a profile implies with the given bias mapping.
    pub fn from_profile_with(p: &SensorProfile, mapping: BiasMapping) -> Self {
        let (g, a) = (p.gyro.noise.si(), p.accel.noise.si());
        ImuStochastic {
            gyro: triad(
                g.n,
                g.b,
                g.k,
                p.gyro.turn_on_bias_deg_h.map(rate_from_deg_h),
                p.gyro.scale_factor_ppm,
                &p.gyro.bias_instability_model,
                mapping,
            ),
            accel: triad(
                a.n,
                a.b,
                a.k,
                p.accel.turn_on_bias_mg.map(acc_from_mg),
                p.accel.scale_factor_ppm,
                &p.accel.bias_instability_model,
                mapping,
            ),
        }
    }

    /// A model with only white noise and given GM biases: for recordings whose author states
    /// just noise densities (the RTKLIB car drive) plus a bias instability guess.
    pub fn simple(
        gyro_white: f64,
        accel_white: f64,
        gyro_bias_std: f64,
        accel_bias_std: f64,
        bias_tau: f64,
        scale_std: f64,
    ) -> Self {
        let t = |white: f64, b: f64| TriadModel {
            white: Vector3::repeat(white),
            bias_std: Vector3::repeat(b),
            bias_tau: Vector3::repeat(bias_tau),
            bias_q: Vector3::repeat(2.0 * b * b / bias_tau),
            bias_init_std: Vector3::repeat(b),
            scale_std: Vector3::repeat(scale_std),
            scale_tau: SCALE_CORR_TIME_S,
        };
        ImuStochastic {
            gyro: t(gyro_white, gyro_bias_std),
            accel: t(accel_white, accel_bias_std),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vimu_allan::BiasInstabilityModel;

    fn profile(text: &str) -> SensorProfile {
        SensorProfile::from_toml_str(text).unwrap()
    }

    #[test]
    fn single_gauss_markov_profile_maps_exactly() {
        // A one-term GM: the filter's T must be the profile's, its variance the term's.
        let p = profile(
            r#"
name = "t"
sample_rate_hz = 100.0
[gyro]
turn_on_bias_deg_h = [2.0, 2.0, 2.0]
scale_factor_ppm = [100.0, 100.0, 100.0]
[gyro.noise]
arw_deg_sqrt_h = [0.6, 0.6, 0.6]
bias_instability_deg_h = [5.0, 5.0, 5.0]
[gyro.bias_instability_model]
kind = "gauss_markov"
corr_time_s = 250.0
[accel.noise]
vrw_m_s_sqrt_h = [0.06, 0.06, 0.06]
"#,
        );
        let m = ImuStochastic::from_profile_with(&p, BiasMapping::Lumped);
        let terms = bias_instability_terms(
            rate_from_deg_h(5.0),
            &BiasInstabilityModel::GaussMarkov { corr_time_s: 250.0 },
        );
        assert_eq!(terms.len(), 1);
        assert!((m.gyro.bias_tau.x - 250.0).abs() < 1e-9);
        assert!((m.gyro.bias_std.y - terms[0].1).abs() < 1e-15);
        // ARW 0.6 deg/√h = 0.01 deg/√s.
        assert!((m.gyro.white.z - 0.01f64.to_radians()).abs() < 1e-15);
        // VRW 0.06 m/s/√h = 0.001 m/s/√s.
        assert!((m.accel.white.x - 0.001).abs() < 1e-15);
        let q = 2.0 * terms[0].1.powi(2) / 250.0;
        assert!((m.gyro.bias_q.x - q).abs() < 1e-12 * q);
        let init = (rate_from_deg_h(2.0).powi(2) + terms[0].1.powi(2)).sqrt();
        assert!((m.gyro.bias_init_std.x - init).abs() < 1e-15);
        assert!((m.gyro.scale_std.x - 1e-4).abs() < 1e-15);
        // No accelerometer bias terms: zero bias std, zero driving noise.
        assert_eq!(m.accel.bias_q, Vector3::zeros());

        // The datasheet mapping: B itself with one hour, whatever the profile's GM says.
        let d = ImuStochastic::from_profile_with(&p, BiasMapping::Datasheet);
        let b = rate_from_deg_h(5.0);
        assert_eq!(d.gyro.bias_tau.x, DATASHEET_CORR_TIME_S);
        assert!((d.gyro.bias_std.z - b).abs() < 1e-18);
        assert!((d.gyro.bias_q.y - 2.0 * b * b / 3600.0).abs() < 1e-12 * b * b);
        assert!((d.gyro.bias_init_std.x - (rate_from_deg_h(2.0).powi(2) + b * b).sqrt()).abs() < 1e-18);
        assert_eq!((d.gyro.white, d.gyro.scale_std), (m.gyro.white, m.gyro.scale_std));
        assert_eq!(
            ImuStochastic::from_profile(&p),
            d,
            "the default is the datasheet mapping"
        );
    }

    #[test]
    fn paper_profiles_order_as_the_sensors_do() {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/profiles/");
        let lo =
            ImuStochastic::from_profile(&SensorProfile::load(format!("{root}hguide-i300.toml")).unwrap());
        let hi = ImuStochastic::from_profile(
            &SensorProfile::load(format!("{root}novatel-isa-100c.toml")).unwrap(),
        );
        // Table I: ARW 0.15 vs 0.005 deg/√h, bias 3 vs 0.05 deg/h.
        assert!((lo.gyro.white.x / hi.gyro.white.x - 30.0).abs() < 1e-9);
        assert!(lo.gyro.bias_init_std.x > 20.0 * hi.gyro.bias_init_std.x);
        assert!(lo.accel.bias_init_std.x > hi.accel.bias_init_std.x);
    }
}
