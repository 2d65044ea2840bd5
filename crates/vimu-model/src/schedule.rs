//! Forward-process noise schedules, one β sequence per axis (gyro x, y, z, accel x, y, z).
//!
//! * [`Schedule::linear`], [`Schedule::cosine`]: the usual scalar schedules, same on all axes.
//! * [`Schedule::allan`]: the paper's Eq. (8)-(9). For axis i,
//!   υ_i(t) = σ_white,i² + σ_rw,i²·t with t on `t_range` (0.1 to 10), then min-max normalized
//!   onto [β_min, β_max]. Because υ_i is affine in t, the min-max normalization removes both
//!   σ's: (υ_i(t) − υ_i(t₀))/(υ_i(t_T) − υ_i(t₀)) = (t − t₀)/(t_T − t₀) whenever σ_rw,i ≠ 0,
//!   so every axis gets exactly the linear schedule. With σ_rw,i = 0 the fraction is 0/0;
//!   we take its limit σ_rw → 0⁺, which is the same linear ramp.
//! * [`Schedule::allan_scaled`]: the variant that keeps a per-axis difference. Each axis's
//!   log-SNR, ln(ᾱ/(1−ᾱ)), is the linear schedule's minus 2·ln r_i, where r_i is that axis's
//!   low-cost noise level relative to its signal (normalized units), divided by the geometric
//!   mean over the axes and clamped to [1/max_ratio, max_ratio]. Noisier axes lose their
//!   signal to noise earlier in the forward process; ᾱ at t = T stays near 0 on every axis
//!   (within a factor max_ratio² of the linear one), so sampling still starts from N(0, I).

use serde::{Deserialize, Serialize};

use crate::config::{ScheduleConfig, ScheduleKind};
use crate::error::{ModelError, Result};

/// Everything needed to rebuild a schedule exactly (stored in checkpoints).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScheduleParams {
    pub kind: ScheduleKind,
    pub steps: usize,
    pub beta_min: f64,
    pub beta_max: f64,
    pub t_range: [f64; 2],
    /// σ_white per axis (rad/s, m/s² per sample), `allan` only.
    pub sigma_white: [f64; 6],
    /// σ_rw per axis (rad/s/√s, m/s²/√s), `allan` only.
    pub sigma_rw: [f64; 6],
    /// Relative noise level r_i per axis after normalization and clamping, `allan_scaled` only.
    pub ratio: [f64; 6],
}

/// A per-axis schedule: β_t^i and ᾱ_t^i for t = 0..T−1 (step t here is step t+1 of the paper).
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    pub params: ScheduleParams,
    betas: Vec<[f64; 6]>,
    alpha_bar: Vec<[f64; 6]>,
}

fn linear_betas(steps: usize, bmin: f64, bmax: f64) -> Vec<f64> {
    (0..steps)
        .map(|k| bmin + (bmax - bmin) * k as f64 / (steps - 1) as f64)
        .collect()
}

fn cumprod(betas: &[[f64; 6]]) -> Vec<[f64; 6]> {
    let mut acc = [1.0; 6];
    betas
        .iter()
        .map(|b| {
            for i in 0..6 {
                acc[i] *= 1.0 - b[i];
            }
            acc
        })
        .collect()
}

fn check_steps(steps: usize) -> Result<()> {
    if steps < 2 {
        return Err(ModelError::Config(format!(
            "schedule needs >= 2 steps, got {steps}"
        )));
    }
    Ok(())
}

impl Schedule {
    fn from_betas(params: ScheduleParams, betas: Vec<[f64; 6]>) -> Self {
        let alpha_bar = cumprod(&betas);
        Schedule {
            params,
            betas,
            alpha_bar,
        }
    }

    fn base_params(kind: ScheduleKind, steps: usize, bmin: f64, bmax: f64) -> ScheduleParams {
        ScheduleParams {
            kind,
            steps,
            beta_min: bmin,
            beta_max: bmax,
            t_range: [0.1, 10.0],
            sigma_white: [0.0; 6],
            sigma_rw: [0.0; 6],
            ratio: [1.0; 6],
        }
    }

    /// β linear from β_min to β_max on every axis.
    pub fn linear(steps: usize, bmin: f64, bmax: f64) -> Result<Self> {
        check_steps(steps)?;
        let b = linear_betas(steps, bmin, bmax);
        let betas = b.into_iter().map(|v| [v; 6]).collect();
        Ok(Self::from_betas(
            Self::base_params(ScheduleKind::Linear, steps, bmin, bmax),
            betas,
        ))
    }

    /// Cosine ᾱ_t = f(t)/f(0), f(t) = cos²(((t/T) + s)/(1 + s)·π/2), s = 0.008, β ≤ 0.999.
    pub fn cosine(steps: usize) -> Result<Self> {
        check_steps(steps)?;
        let s = 0.008;
        let f = |t: f64| {
            (((t / steps as f64) + s) / (1.0 + s) * std::f64::consts::FRAC_PI_2)
                .cos()
                .powi(2)
        };
        let betas = (0..steps)
            .map(|k| {
                let b = (1.0 - f(k as f64 + 1.0) / f(k as f64)).clamp(0.0, 0.999);
                [b; 6]
            })
            .collect();
        Ok(Self::from_betas(
            Self::base_params(ScheduleKind::Cosine, steps, 0.0, 0.999),
            betas,
        ))
    }

    /// The paper's Eq. (8)-(9), as written, per axis.
    pub fn allan(
        steps: usize,
        bmin: f64,
        bmax: f64,
        t_range: [f64; 2],
        sigma_white: [f64; 6],
        sigma_rw: [f64; 6],
    ) -> Result<Self> {
        check_steps(steps)?;
        let ts: Vec<f64> = (0..steps)
            .map(|k| t_range[0] + (t_range[1] - t_range[0]) * k as f64 / (steps - 1) as f64)
            .collect();
        let mut betas = vec![[0.0; 6]; steps];
        for i in 0..6 {
            let v: Vec<f64> = ts
                .iter()
                .map(|t| sigma_white[i].powi(2) + sigma_rw[i].powi(2) * t)
                .collect();
            let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            for k in 0..steps {
                // 0/0 for a constant υ: its limit as σ_rw → 0⁺ is the linear ramp.
                let frac = if hi > lo {
                    (v[k] - lo) / (hi - lo)
                } else {
                    k as f64 / (steps - 1) as f64
                };
                betas[k][i] = bmin + (bmax - bmin) * frac;
            }
        }
        let mut p = Self::base_params(ScheduleKind::Allan, steps, bmin, bmax);
        p.t_range = t_range;
        p.sigma_white = sigma_white;
        p.sigma_rw = sigma_rw;
        Ok(Self::from_betas(p, betas))
    }

    /// The per-axis variant: linear-schedule log-SNR shifted by −2 ln r_i per axis. `levels`
    /// are the axes' noise levels in normalized units (any common scale); they are divided by
    /// their geometric mean and clamped to [1/max_ratio, max_ratio].
    pub fn allan_scaled(
        steps: usize,
        bmin: f64,
        bmax: f64,
        levels: [f64; 6],
        max_ratio: f64,
    ) -> Result<Self> {
        check_steps(steps)?;
        if levels.iter().any(|l| !(l.is_finite() && *l > 0.0)) {
            return Err(ModelError::Config(format!(
                "allan_scaled needs positive noise levels per axis, got {levels:?}"
            )));
        }
        let gm = (levels.iter().map(|l| l.ln()).sum::<f64>() / 6.0).exp();
        let ratio = levels.map(|l| (l / gm).clamp(1.0 / max_ratio, max_ratio));
        Self::scaled_from_ratio(steps, bmin, bmax, ratio)
    }

    /// Rebuilds a schedule from stored parameters.
    pub fn from_params(p: &ScheduleParams) -> Result<Self> {
        let mut s = match p.kind {
            ScheduleKind::Linear => Self::linear(p.steps, p.beta_min, p.beta_max)?,
            ScheduleKind::Cosine => Self::cosine(p.steps)?,
            ScheduleKind::Allan => Self::allan(
                p.steps,
                p.beta_min,
                p.beta_max,
                p.t_range,
                p.sigma_white,
                p.sigma_rw,
            )?,
            ScheduleKind::AllanScaled => {
                // The stored ratios are already normalized and clamped; clamping is idempotent
                // and their geometric mean is 1 unless clamping moved it, so rebuild from them
                // directly rather than re-normalizing.
                Self::scaled_from_ratio(p.steps, p.beta_min, p.beta_max, p.ratio)?
            }
        };
        s.params = p.clone();
        Ok(s)
    }

    fn scaled_from_ratio(steps: usize, bmin: f64, bmax: f64, ratio: [f64; 6]) -> Result<Self> {
        let base = cumprod(
            &linear_betas(steps, bmin, bmax)
                .into_iter()
                .map(|b| [b; 6])
                .collect::<Vec<_>>(),
        );
        let mut betas = vec![[0.0; 6]; steps];
        for i in 0..6 {
            let mut prev = 1.0;
            for k in 0..steps {
                let a = base[k][0];
                let logsnr = (a / (1.0 - a)).ln() - 2.0 * ratio[i].ln();
                let ab = 1.0 / (1.0 + (-logsnr).exp());
                betas[k][i] = (1.0 - ab / prev).clamp(1e-8, 0.999);
                prev *= 1.0 - betas[k][i];
            }
        }
        let mut p = Self::base_params(ScheduleKind::AllanScaled, steps, bmin, bmax);
        p.ratio = ratio;
        Ok(Self::from_betas(p, betas))
    }

    /// Builds the configured schedule. `sigmas` = (σ_white, σ_rw) per axis from a profile, when
    /// one is configured; `levels` = per-axis noise levels in normalized units (used by
    /// `allan_scaled`).
    pub fn from_config(
        cfg: &ScheduleConfig,
        sigmas: Option<([f64; 6], [f64; 6])>,
        levels: [f64; 6],
    ) -> Result<Self> {
        match cfg.kind {
            ScheduleKind::Linear => Self::linear(cfg.steps, cfg.beta_min, cfg.beta_max),
            ScheduleKind::Cosine => Self::cosine(cfg.steps),
            ScheduleKind::Allan => {
                let (w, rw) = sigmas.ok_or_else(|| {
                    ModelError::Config("schedule.kind = \"allan\" needs schedule.profile".into())
                })?;
                let mut s = Self::allan(cfg.steps, cfg.beta_min, cfg.beta_max, cfg.t_range, w, rw)?;
                s.params.t_range = cfg.t_range;
                Ok(s)
            }
            ScheduleKind::AllanScaled => {
                let mut s = Self::allan_scaled(cfg.steps, cfg.beta_min, cfg.beta_max, levels, cfg.max_ratio)?;
                if let Some((w, rw)) = sigmas {
                    s.params.sigma_white = w;
                    s.params.sigma_rw = rw;
                }
                Ok(s)
            }
        }
    }

    pub fn steps(&self) -> usize {
        self.betas.len()
    }

    pub fn betas(&self) -> &[[f64; 6]] {
        &self.betas
    }

    pub fn alpha_bar(&self) -> &[[f64; 6]] {
        &self.alpha_bar
    }

    /// ᾱ at step t−1 (1 before the first step).
    pub fn alpha_bar_prev(&self, t: usize) -> [f64; 6] {
        if t == 0 { [1.0; 6] } else { self.alpha_bar[t - 1] }
    }

    /// Variance of q(x_{t−1} | x_t, x_0): β̃_t = (1 − ᾱ_{t−1})/(1 − ᾱ_t)·β_t.
    pub fn posterior_variance(&self, t: usize) -> [f64; 6] {
        let ab = self.alpha_bar[t];
        let abp = self.alpha_bar_prev(t);
        std::array::from_fn(|i| (1.0 - abp[i]) / (1.0 - ab[i]) * self.betas[t][i])
    }
}

/// σ_white (per sample, at `rate_hz`) and σ_rw (rate random walk K) per axis from a profile:
/// gyro x, y, z then accel x, y, z, SI.
pub fn profile_sigmas(profile: &vimu_allan::SensorProfile, rate_hz: f64) -> ([f64; 6], [f64; 6]) {
    let g = profile.gyro.noise.si();
    let a = profile.accel.noise.si();
    let w = std::array::from_fn(|i| if i < 3 { g.n[i] } else { a.n[i - 3] } * rate_hz.sqrt());
    let rw = std::array::from_fn(|i| if i < 3 { g.k[i] } else { a.k[i - 3] });
    (w, rw)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq9_as_written_is_the_linear_schedule_whenever_random_walk_is_nonzero() {
        let lin = Schedule::linear(1000, 1e-4, 0.02).unwrap();
        // Very different axes: white noise from 1e-5 to 3, random walk from 1e-6 to 5. (In
        // f64 the subtraction υ(t) − min υ loses about ε·σ_white²/(σ_rw²·Δt) relative
        // accuracy, so the axes keep that ratio below 1e3 to test the algebra, not rounding.)
        let w = [1e-5, 3e-4, 0.1, 3.0, 1e-2, 0.0];
        let rw = [1e-6, 2e-5, 5.0, 0.1, 0.7, 1e-4];
        let al = Schedule::allan(1000, 1e-4, 0.02, [0.1, 10.0], w, rw).unwrap();
        for (k, (a, l)) in al.betas().iter().zip(lin.betas()).enumerate() {
            for i in 0..6 {
                assert!(
                    (a[i] - l[i]).abs() <= 1e-12 * l[i],
                    "step {k} axis {i}: {} vs {}",
                    a[i],
                    l[i]
                );
            }
        }
        // ...and hence the same ᾱ on every axis.
        let last = al.alpha_bar()[999];
        assert!(last.iter().all(|v| (v - last[0]).abs() < 1e-15));
    }

    #[test]
    fn eq9_endpoints_are_beta_min_and_beta_max_and_zero_rw_takes_the_limit() {
        let al = Schedule::allan(50, 1e-4, 0.02, [0.1, 10.0], [1.0; 6], [0.0; 6]).unwrap();
        let lin = Schedule::linear(50, 1e-4, 0.02).unwrap();
        assert_eq!(al.betas()[0], [1e-4; 6]);
        assert!((al.betas()[49][3] - 0.02).abs() < 1e-15);
        for (a, l) in al.betas().iter().zip(lin.betas()) {
            assert!((a[2] - l[2]).abs() < 1e-15);
        }
    }

    #[test]
    fn linear_alpha_bar_is_the_product_of_one_minus_beta() {
        let s = Schedule::linear(1000, 1e-4, 0.02).unwrap();
        // Closed form check: ln ᾱ_T = Σ ln(1 − β_k), β_k linear; compare with the sum done
        // independently in log space.
        let expected: f64 = (0..1000)
            .map(|k| (1.0 - (1e-4 + (0.02 - 1e-4) * k as f64 / 999.0)).ln())
            .sum();
        assert!((s.alpha_bar()[999][0].ln() - expected).abs() < 1e-9);
        // The usual DDPM value: ᾱ_T ≈ 4.0e-5.
        assert!(s.alpha_bar()[999][0] > 3e-5 && s.alpha_bar()[999][0] < 5e-5);
    }

    #[test]
    fn cosine_alpha_bar_matches_its_closed_form() {
        let s = Schedule::cosine(200).unwrap();
        let f = |t: f64| {
            ((t / 200.0 + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2)
                .cos()
                .powi(2)
        };
        for k in [0usize, 10, 100, 150] {
            let want = f(k as f64 + 1.0) / f(0.0);
            assert!((s.alpha_bar()[k][0] - want).abs() < 1e-12, "{k}");
        }
        assert!(s.betas().iter().all(|b| b[0] > 0.0 && b[0] <= 0.999));
    }

    #[test]
    fn scaled_variant_diffuses_noisier_axes_faster_and_keeps_the_terminal_prior() {
        let levels = [1.0, 1.0, 1.0, 4.0, 4.0, 0.25];
        let s = Schedule::allan_scaled(1000, 1e-4, 0.02, levels, 10.0).unwrap();
        let gm = (4.0f64 * 4.0 * 0.25).powf(1.0 / 6.0);
        assert!((s.params.ratio[3] - 4.0 / gm).abs() < 1e-12);
        let lin = Schedule::linear(1000, 1e-4, 0.02).unwrap();
        for k in [10usize, 300, 700] {
            let ab = s.alpha_bar()[k];
            assert!(ab[3] < ab[0] && ab[0] < ab[5], "step {k}: {ab:?}");
            // The log-SNR shift is exact: logit ᾱ_i = logit ᾱ_lin − 2 ln r_i.
            let logit = |a: f64| (a / (1.0 - a)).ln();
            let want = logit(lin.alpha_bar()[k][0]) - 2.0 * s.params.ratio[3].ln();
            assert!((logit(ab[3]) - want).abs() < 1e-6, "step {k}");
        }
        let last = s.alpha_bar()[999];
        assert!(last.iter().all(|&a| a < 0.05), "{last:?}");
        // Rebuilt from stored parameters: identical.
        assert_eq!(Schedule::from_params(&s.params).unwrap(), s);
    }

    #[test]
    fn posterior_variance_is_below_beta_and_zero_at_the_first_step() {
        let s = Schedule::linear(100, 1e-4, 0.02).unwrap();
        assert_eq!(s.posterior_variance(0), [0.0; 6]);
        for t in 1..100 {
            let v = s.posterior_variance(t)[0];
            assert!(v > 0.0 && v < s.betas()[t][0]);
        }
    }

    #[test]
    fn profile_sigmas_of_the_i300() {
        let p = vimu_allan::SensorProfile::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../scenarios/profiles/hguide-i300.toml"
        ))
        .unwrap();
        let (w, rw) = profile_sigmas(&p, 200.0);
        // ARW 0.15 deg/√h = 0.15·π/180/60 rad/√s; per sample at 200 Hz times √200.
        let n = 0.15 * std::f64::consts::PI / 180.0 / 60.0;
        assert!((w[0] - n * 200f64.sqrt()).abs() < 1e-12);
        assert!(rw.iter().all(|&k| k > 0.0));
    }
}
