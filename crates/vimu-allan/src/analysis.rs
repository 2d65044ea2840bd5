//! The whole static-recording analysis: six Allan curves, fits, exports.

use crate::avar::{AllanCurve, AllanOptions, allan_deviation_many};
use crate::csvio::ImuTable;
use crate::error::Result;
use crate::fit::{FitOptions, NoiseFit, SlopeReading, TERMS, fit_noise, slope_reading};
use crate::profile::{
    AccelNoise, AccelSpec, BiasInstabilityModel, GyroNoise, GyroSpec, NoiseTerms, SensorProfile,
};
use crate::units::*;
use std::fmt::Write as _;

/// Channel names, in file order.
pub const CHANNELS: [&str; 6] = ["gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"];

/// One channel's results.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelResult {
    /// Channel name (see [`CHANNELS`]).
    pub name: &'static str,
    /// Allan curve; its confidence intervals use the fitted model's noise type at each τ.
    pub curve: AllanCurve,
    /// Weighted NNLS fit.
    pub fit: NoiseFit,
    /// Slope-line reading.
    pub slope: SlopeReading,
}

/// Results for the six channels.
#[derive(Clone, Debug, PartialEq)]
pub struct Analysis {
    /// Sample rate (Hz).
    pub rate_hz: f64,
    /// Samples per channel.
    pub samples: usize,
    /// gyro x, y, z, accel x, y, z.
    pub channels: Vec<ChannelResult>,
}

/// Compute curves (in parallel), fit each, and refresh the intervals from the fit.
pub fn analyze(table: &ImuTable, allan: &AllanOptions, fit: &FitOptions) -> Result<Analysis> {
    let curves = allan_deviation_many(&table.channels(), table.rate_hz, allan)?;
    let mut channels = Vec::with_capacity(6);
    for (name, mut curve) in CHANNELS.into_iter().zip(curves) {
        let f = fit_noise(&curve, fit)?;
        let alphas: Vec<i32> = curve.points.iter().map(|p| f.alpha(p.tau)).collect();
        curve.set_noise_types(&alphas);
        let slope = slope_reading(&curve);
        channels.push(ChannelResult {
            name,
            curve,
            fit: f,
            slope,
        });
    }
    Ok(Analysis {
        rate_hz: table.rate_hz,
        samples: table.len(),
        channels,
    })
}

fn triad_terms(chans: &[ChannelResult], sigma: bool) -> NoiseTerms {
    let get = |j: usize| -> [f64; 3] {
        std::array::from_fn(|i| {
            let t = chans[i].fit.terms[j];
            if sigma { t.sigma.unwrap_or(0.0) } else { t.value }
        })
    };
    NoiseTerms {
        q: get(0),
        n: get(1),
        b: get(2),
        k: get(3),
        r: get(4),
    }
}

/// People's-unit conversion of the five terms of a triad: (label, factor from SI).
fn people_units(gyro: bool) -> [(&'static str, f64); 5] {
    if gyro {
        [
            ("Q urad", 1e6),
            ("N deg/sqrt(h)", arw_to_deg_sqrt_h(1.0)),
            ("B deg/h", rate_to_deg_h(1.0)),
            ("K deg/h/sqrt(h)", rrw_to_deg_h_sqrt_h(1.0)),
            ("R deg/h^2", ramp_to_deg_h2(1.0)),
        ]
    } else {
        [
            ("Q mm/s", 1e3),
            ("N m/s/sqrt(h)", vrw_to_m_s_sqrt_h(1.0)),
            ("B ug", acc_to_ug(1.0)),
            ("K m/s/h/sqrt(h)", acc_rrw_to_m_s_h_sqrt_h(1.0)),
            ("R m/s/h^2", acc_ramp_to_m_s_h2(1.0)),
        ]
    }
}

impl Analysis {
    /// Fitted gyro terms (SI).
    pub fn gyro_terms(&self) -> NoiseTerms {
        triad_terms(&self.channels[0..3], false)
    }
    /// Fitted accelerometer terms (SI).
    pub fn accel_terms(&self) -> NoiseTerms {
        triad_terms(&self.channels[3..6], false)
    }

    /// A profile holding the fitted noise terms and their uncertainties (deterministic terms
    /// zero: a static recording cannot tell them). Bias instability is synthesized as a
    /// Gauss-Markov sum whose flat floor spans the recording's τ range.
    pub fn profile(&self, name: &str, source: &str) -> SensorProfile {
        let tau_min = 1.0 / self.rate_hz;
        let tau_max = (self.samples as f64 / self.rate_hz).max(tau_min * 10.0);
        let model = BiasInstabilityModel::GaussMarkovSum {
            tau_min_s: tau_min,
            tau_max_s: tau_max,
            terms_per_decade: 2,
        };
        SensorProfile {
            name: name.to_string(),
            description: format!(
                "Allan fit of {} samples at {} Hz (weighted NNLS over the overlapping Allan variance)",
                self.samples, self.rate_hz
            ),
            sources: vec![source.to_string()],
            sample_rate_hz: self.rate_hz,
            bandwidth_hz: None,
            thermal: None,
            gyro: GyroSpec {
                noise: GyroNoise::from_si(&self.gyro_terms()),
                noise_sigma: Some(GyroNoise::from_si(&triad_terms(&self.channels[0..3], true))),
                bias_instability_model: model.clone(),
                ..GyroSpec::default()
            },
            accel: AccelSpec {
                noise: AccelNoise::from_si(&self.accel_terms()),
                noise_sigma: Some(AccelNoise::from_si(&triad_terms(&self.channels[3..6], true))),
                bias_instability_model: model,
                ..AccelSpec::default()
            },
        }
    }

    /// `allan.csv`: `channel,tau_s,clusters,adev,adev_lo,adev_hi`, SI.
    pub fn allan_csv(&self) -> String {
        let mut s = String::from("channel,tau_s,clusters,adev,adev_lo,adev_hi\n");
        for c in &self.channels {
            for p in &c.curve.points {
                let _ = writeln!(
                    s,
                    "{},{},{},{:e},{:e},{:e}",
                    c.name, p.tau, p.clusters, p.adev, p.adev_lo, p.adev_hi
                );
            }
        }
        s
    }

    /// Kalibr-style `imu.yaml` as allan_variance_ros writes it: the worst (largest) axis of
    /// each triad; noise density N (rad/s/√Hz, m/s²/√Hz) and random walk K (rad/s²/√Hz,
    /// m/s³/√Hz), continuous time.
    pub fn kalibr_yaml(&self, topic: &str) -> String {
        let (g, a) = (self.gyro_terms(), self.accel_terms());
        let max = |v: [f64; 3]| v.iter().cloned().fold(0.0, f64::max);
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# Kalibr IMU noise model from vimu allan (worst axis of each triad, continuous time)."
        );
        let _ = writeln!(
            s,
            "# Per axis x, y, z: gyro N {:?} rad/s/sqrt(Hz), K {:?} rad/s^2/sqrt(Hz)",
            g.n, g.k
        );
        let _ = writeln!(
            s,
            "#                  accel N {:?} m/s^2/sqrt(Hz), K {:?} m/s^3/sqrt(Hz)",
            a.n, a.k
        );
        let _ = writeln!(s, "#Accelerometer");
        let _ = writeln!(s, "accelerometer_noise_density: {:e}", max(a.n));
        let _ = writeln!(s, "accelerometer_random_walk: {:e}", max(a.k));
        let _ = writeln!(s, "#Gyroscope");
        let _ = writeln!(s, "gyroscope_noise_density: {:e}", max(g.n));
        let _ = writeln!(s, "gyroscope_random_walk: {:e}", max(g.k));
        let _ = writeln!(s, "rostopic: '{topic}'");
        let _ = writeln!(s, "update_rate: {:?}", self.rate_hz);
        s
    }

    /// Human-readable table of the fits in people's units, with uncertainties and the
    /// slope-line cross-check.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{} samples at {} Hz ({:.1} h)",
            self.samples,
            self.rate_hz,
            self.samples as f64 / self.rate_hz / 3600.0
        );
        for (t, chans) in [(true, &self.channels[0..3]), (false, &self.channels[3..6])] {
            let units = people_units(t);
            for c in chans {
                let _ = writeln!(
                    s,
                    "{}: weighted NNLS fit over {} points, tau {:.3}..{:.0} s, chi2/dof {:.2}",
                    c.name,
                    c.fit.points,
                    c.fit.tau_range.0,
                    c.fit.tau_range.1,
                    c.fit.reduced_chi2()
                );
                let slope = [c.slope.q, c.slope.n, c.slope.b.map(|b| b.0), c.slope.k, c.slope.r];
                for j in 0..5 {
                    let (label, f) = units[j];
                    let tf = c.fit.terms[j];
                    let fitted = match tf.sigma {
                        Some(sd) => format!("{:.4e} +- {:.2e}", tf.value * f, sd * f),
                        None => "0 (clamped)".to_string(),
                    };
                    let line = slope[j].map_or("-".to_string(), |v| format!("{:.4e}", v * f));
                    let _ = writeln!(
                        s,
                        "  {} {:<17} fit {:<26} slope-line {}",
                        TERMS[j], label, fitted, line
                    );
                }
            }
        }
        s
    }
}
