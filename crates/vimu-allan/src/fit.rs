//! Noise-term fitting of an Allan curve.
//!
//! Model (IEEE Std 952 / 1293):
//!
//! ```text
//! σ²(τ) = 3Q²/τ² + N²/τ + (2 ln2/π)·B² + K²τ/3 + R²τ²/2
//! ```
//!
//! linear in c = (Q², N², B², K², R²) ≥ 0. [`fit_noise`] solves the weighted non-negative
//! least-squares problem exactly (all subsets of the five terms, keeping the feasible one of
//! least weighted residual) with weights w_i = 1 / (σ²_model(τ_i)² · (2/edf_i + ε²)): the
//! inverse variance of a χ²-distributed Allan variance estimate, plus a relative model error
//! ε (default 2 %, [`FitOptions::model_error`]). It iterates: the first pass uses
//! the measured σ² and the noise types from the measured slope; later passes use the model's
//! σ² and the noise type of the model's local slope at each τ for the EDF.
//! Uncertainties: covariance (AᵀWA)⁻¹ of the active terms, scaled by max(1, χ²/dof) (points
//! of one curve are correlated, so treat them as lower bounds), mapped to Q, N, B, K, R by
//! σ_X = σ_c / (2X). A term the fit clamps at zero has no uncertainty.
//!
//! [`slope_reading`] is the usual log-log line reading for comparison.

// Small dense linear algebra below reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use crate::avar::AllanCurve;
use crate::ci::{self, alpha_from_avar_slope};
use crate::error::{AllanError, Result};
use crate::synth::BI_FLOOR;

/// Term names in order.
pub const TERMS: [&str; 5] = ["Q", "N", "B", "K", "R"];
/// Power of τ of each term in σ²(τ).
pub const POWERS: [i32; 5] = [-2, -1, 0, 1, 2];

/// σ²(τ) basis functions of the five terms.
pub fn basis(tau: f64) -> [f64; 5] {
    [3.0 / (tau * tau), 1.0 / tau, BI_FLOOR, tau / 3.0, tau * tau / 2.0]
}

/// One fitted term (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TermFit {
    /// Value (Q, N, B, K or R in SI).
    pub value: f64,
    /// 1σ uncertainty; `None` when the fit clamps the term at zero.
    pub sigma: Option<f64>,
}

/// Fit options.
#[derive(Clone, Debug, PartialEq)]
pub struct FitOptions {
    /// Which of Q, N, B, K, R may be non-zero.
    pub enabled: [bool; 5],
    /// Reweighting passes (≥ 1).
    pub iterations: usize,
    /// Only use points with at least this τ (s); 0 for all.
    pub tau_min: f64,
    /// Relative model error ε added to each point's relative variance: w_i =
    /// 1 / (σ²_model² · (2/edf_i + ε²)). Real sensors deviate from the five-term model by a
    /// few per cent (internal filters, non-power-law noise), far more than the statistical
    /// error of the short-τ points (edf ~ 10⁵); without ε those points dictate the fit.
    pub model_error: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            enabled: [true; 5],
            iterations: 5,
            tau_min: 0.0,
            model_error: 0.02,
        }
    }
}

/// Result of [`fit_noise`].
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseFit {
    /// Q, N, B, K, R.
    pub terms: [TermFit; 5],
    /// Fitted coefficients c = (Q², N², B², K², R²).
    pub coeffs: [f64; 5],
    /// Weighted sum of squared residuals at the solution.
    pub chi2: f64,
    /// Points used minus active terms.
    pub dof: usize,
    /// Points used.
    pub points: usize,
    /// τ range of the points used (s).
    pub tau_range: (f64, f64),
}

impl NoiseFit {
    /// Model Allan variance at τ.
    pub fn avar(&self, tau: f64) -> f64 {
        basis(tau).iter().zip(&self.coeffs).map(|(f, c)| f * c).sum()
    }
    /// Model Allan deviation at τ.
    pub fn adev(&self, tau: f64) -> f64 {
        self.avar(tau).sqrt()
    }
    /// Log-log slope d ln σ² / d ln τ of the model.
    pub fn avar_slope(&self, tau: f64) -> f64 {
        let f = basis(tau);
        let total: f64 = f.iter().zip(&self.coeffs).map(|(f, c)| f * c).sum();
        if total <= 0.0 {
            return -1.0;
        }
        f.iter()
            .zip(&self.coeffs)
            .zip(POWERS)
            .map(|((f, c), p)| f * c * p as f64)
            .sum::<f64>()
            / total
    }
    /// Noise type α of the model at τ (for EDFs).
    pub fn alpha(&self, tau: f64) -> i32 {
        alpha_from_avar_slope(self.avar_slope(tau))
    }
    /// Q, N, B, K, R values.
    pub fn values(&self) -> [f64; 5] {
        self.terms.map(|t| t.value)
    }
    /// Reduced χ².
    pub fn reduced_chi2(&self) -> f64 {
        if self.dof > 0 {
            self.chi2 / self.dof as f64
        } else {
            f64::NAN
        }
    }
}

/// Solve the small symmetric positive-definite system M x = v (Cholesky); `None` if singular.
fn cholesky_solve(m: &[[f64; 5]; 5], k: usize, v: &[f64; 5]) -> Option<([f64; 5], [[f64; 5]; 5])> {
    let mut l = [[0.0; 5]; 5];
    for i in 0..k {
        for j in 0..=i {
            let mut s = m[i][j];
            for p in 0..j {
                s -= l[i][p] * l[j][p];
            }
            if i == j {
                if s <= 1e-13 * m[i][i].abs().max(f64::MIN_POSITIVE) {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let solve = |b: &[f64; 5]| {
        let mut y = [0.0; 5];
        for i in 0..k {
            let mut s = b[i];
            for p in 0..i {
                s -= l[i][p] * y[p];
            }
            y[i] = s / l[i][i];
        }
        let mut x = [0.0; 5];
        for i in (0..k).rev() {
            let mut s = y[i];
            for p in i + 1..k {
                s -= l[p][i] * x[p];
            }
            x[i] = s / l[i][i];
        }
        x
    };
    let x = solve(v);
    let mut inv = [[0.0; 5]; 5];
    for j in 0..k {
        let mut e = [0.0; 5];
        e[j] = 1.0;
        let col = solve(&e);
        for i in 0..k {
            inv[i][j] = col[i];
        }
    }
    Some((x, inv))
}

struct Solution {
    coeffs: [f64; 5],
    cov: [[f64; 5]; 5],
    ssr: f64,
    active: usize,
}

/// Exact weighted NNLS over the enabled terms by enumerating subsets.
fn nnls(rows: &[([f64; 5], f64, f64)], enabled: &[bool; 5]) -> Option<Solution> {
    let mut best: Option<Solution> = None;
    for mask in 1u32..32 {
        let idx: Vec<usize> = (0..5).filter(|&j| mask & (1 << j) != 0).collect();
        if idx.iter().any(|&j| !enabled[j]) || idx.len() > rows.len() {
            continue;
        }
        let k = idx.len();
        // Column scaling for conditioning.
        let mut scale = [0.0; 5];
        for (a, &j) in idx.iter().enumerate() {
            scale[a] = rows.iter().map(|(f, _, w)| w * f[j] * f[j]).sum::<f64>().sqrt();
        }
        if scale[..k].iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            continue;
        }
        let mut m = [[0.0; 5]; 5];
        let mut v = [0.0; 5];
        for (f, y, w) in rows {
            for a in 0..k {
                let fa = f[idx[a]] / scale[a];
                v[a] += w * fa * y;
                for b in 0..=a {
                    m[a][b] += w * fa * f[idx[b]] / scale[b];
                }
            }
        }
        for a in 0..k {
            for b in 0..a {
                m[b][a] = m[a][b];
            }
        }
        let Some((x, inv)) = cholesky_solve(&m, k, &v) else {
            continue;
        };
        if x[..k].iter().any(|&c| c <= 0.0) {
            continue;
        }
        let mut coeffs = [0.0; 5];
        let mut cov = [[0.0; 5]; 5];
        for a in 0..k {
            coeffs[idx[a]] = x[a] / scale[a];
            for b in 0..k {
                cov[idx[a]][idx[b]] = inv[a][b] / (scale[a] * scale[b]);
            }
        }
        let ssr: f64 = rows
            .iter()
            .map(|(f, y, w)| {
                let model: f64 = f.iter().zip(&coeffs).map(|(f, c)| f * c).sum();
                w * (y - model).powi(2)
            })
            .sum();
        if best.as_ref().is_none_or(|b| ssr < b.ssr) {
            best = Some(Solution {
                coeffs,
                cov,
                ssr,
                active: k,
            });
        }
    }
    best
}

/// Fit Q, N, B, K, R to an Allan curve (see the module documentation).
pub fn fit_noise(curve: &AllanCurve, opts: &FitOptions) -> Result<NoiseFit> {
    let pts: Vec<_> = curve
        .points
        .iter()
        .filter(|p| p.tau >= opts.tau_min && p.avar > 0.0)
        .collect();
    let n_phase = curve.samples + 1;
    let mut alphas: Vec<i32> = {
        let all = curve.measured_noise_types();
        curve
            .points
            .iter()
            .zip(all)
            .filter(|(p, _)| p.tau >= opts.tau_min && p.avar > 0.0)
            .map(|(_, a)| a)
            .collect()
    };
    let mut model: Vec<f64> = pts.iter().map(|p| p.avar).collect();
    let mut last: Option<(Solution, usize)> = None;
    let eps2 = opts.model_error.max(0.0).powi(2);
    for _ in 0..opts.iterations.max(1) {
        let rows: Vec<([f64; 5], f64, f64)> = pts
            .iter()
            .zip(&alphas)
            .zip(&model)
            .filter_map(|((p, &a), &mv)| {
                let edf = match curve.estimator {
                    crate::avar::Estimator::Overlapping => ci::edf_overlapping(a, n_phase, p.m),
                    crate::avar::Estimator::NonOverlapping => ci::edf_non_overlapping(p.clusters),
                };
                (edf > 0.0 && mv > 0.0).then(|| (basis(p.tau), p.avar, 1.0 / (mv * mv * (2.0 / edf + eps2))))
            })
            .collect();
        if rows.len() < 2 {
            return Err(AllanError::FitTooFewPoints {
                got: rows.len(),
                need: 2,
            });
        }
        let n_rows = rows.len();
        let Some(sol) = nnls(&rows, &opts.enabled) else {
            return Err(AllanError::FitTooFewPoints { got: n_rows, need: 2 });
        };
        let tmp = NoiseFit {
            terms: [TermFit {
                value: 0.0,
                sigma: None,
            }; 5],
            coeffs: sol.coeffs,
            chi2: 0.0,
            dof: 0,
            points: 0,
            tau_range: (0.0, 0.0),
        };
        model = pts.iter().map(|p| tmp.avar(p.tau)).collect();
        alphas = pts.iter().map(|p| tmp.alpha(p.tau)).collect();
        last = Some((sol, n_rows));
    }
    let Some((sol, n_rows)) = last else {
        return Err(AllanError::FitTooFewPoints { got: 0, need: 2 });
    };
    let dof = n_rows.saturating_sub(sol.active);
    let birge = if dof > 0 {
        (sol.ssr / dof as f64).max(1.0)
    } else {
        1.0
    };
    let terms = std::array::from_fn(|j| {
        let c = sol.coeffs[j];
        if c > 0.0 {
            let x = c.sqrt();
            TermFit {
                value: x,
                sigma: Some((sol.cov[j][j] * birge).max(0.0).sqrt() / (2.0 * x)),
            }
        } else {
            TermFit {
                value: 0.0,
                sigma: None,
            }
        }
    });
    let taus: Vec<f64> = pts.iter().map(|p| p.tau).collect();
    Ok(NoiseFit {
        terms,
        coeffs: sol.coeffs,
        chi2: sol.ssr,
        dof,
        points: n_rows,
        tau_range: (
            taus.first().copied().unwrap_or(0.0),
            taus.last().copied().unwrap_or(0.0),
        ),
    })
}

/// The classic slope-line reading, for comparison with [`fit_noise`]. Each term is read
/// from the points whose local log-log slope of σ(τ) lies within ±0.1 of the term's slope,
/// averaging (EDF-weighted, in log) the line's value at the reading τ; `None` where no
/// point has that slope. B is the curve minimum over √(2 ln2/π) ≈ 0.664. Points below
/// τ = 10/rate are skipped (sensor-internal filters and decimation shape the first decade),
/// except for Q, which only shows there.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SlopeReading {
    /// Q: slope −1 line at τ = √3.
    pub q: Option<f64>,
    /// N: slope −½ line at τ = 1 s.
    pub n: Option<f64>,
    /// B: min σ / 0.664, with the τ of the minimum.
    pub b: Option<(f64, f64)>,
    /// K: slope +½ line at τ = 3 s.
    pub k: Option<f64>,
    /// R: slope +1 line at τ = √2.
    pub r: Option<f64>,
}

/// See [`SlopeReading`].
pub fn slope_reading(curve: &AllanCurve) -> SlopeReading {
    let p = &curve.points;
    if p.len() < 3 {
        return SlopeReading::default();
    }
    let slope = |i: usize| {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(p.len() - 1));
        (p[b].adev.ln() - p[a].adev.ln()) / (p[b].tau.ln() - p[a].tau.ln())
    };
    let skip = 10.0 / curve.rate_hz;
    let read = |target: f64, value: &dyn Fn(f64, f64) -> f64| {
        let (mut s, mut w) = (0.0, 0.0);
        for i in 0..p.len() {
            if target != -1.0 && p[i].tau < skip * (1.0 - 1e-9) {
                continue;
            }
            if (slope(i) - target).abs() <= 0.1 && p[i].adev > 0.0 {
                let wi = p[i].edf.max(1.0);
                s += wi * value(p[i].tau, p[i].adev).ln();
                w += wi;
            }
        }
        (w > 0.0).then(|| (s / w).exp())
    };
    let b = p
        .iter()
        .filter(|q| q.adev > 0.0 && q.tau >= skip * (1.0 - 1e-9))
        .min_by(|a, b| a.adev.total_cmp(&b.adev))
        .map(|q| (q.adev / BI_FLOOR.sqrt(), q.tau));
    SlopeReading {
        q: read(-1.0, &|t, s| s * t / 3f64.sqrt()),
        n: read(-0.5, &|t, s| s * t.sqrt()),
        b,
        k: read(0.5, &|t, s| s * (3.0 / t).sqrt()),
        r: read(1.0, &|t, s| s * 2f64.sqrt() / t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::avar::{AllanPoint, Estimator};

    /// A noiseless curve from known terms: the fit must return them.
    fn exact_curve(q: f64, n: f64, b: f64, k: f64, r: f64) -> AllanCurve {
        let samples = 10_000_000;
        let points = (0..22)
            .map(|i| {
                let m = 1usize << i;
                let tau = m as f64 / 100.0;
                let f = basis(tau);
                let avar = f[0] * q * q + f[1] * n * n + f[2] * b * b + f[3] * k * k + f[4] * r * r;
                AllanPoint {
                    m,
                    tau,
                    clusters: samples + 1 - 2 * m,
                    avar,
                    adev: avar.sqrt(),
                    alpha: 0,
                    edf: 0.0,
                    adev_lo: 0.0,
                    adev_hi: 0.0,
                }
            })
            .collect();
        AllanCurve {
            rate_hz: 100.0,
            samples,
            estimator: Estimator::Overlapping,
            confidence: ci::ONE_SIGMA,
            points,
        }
    }

    #[test]
    fn recovers_exact_terms() {
        let truth = [1e-5, 3e-4, 2e-5, 4e-7, 1e-9];
        let c = exact_curve(truth[0], truth[1], truth[2], truth[3], truth[4]);
        let f = fit_noise(&c, &FitOptions::default()).unwrap();
        for j in 0..5 {
            assert!(
                (f.terms[j].value / truth[j] - 1.0).abs() < 1e-8,
                "{}: {} vs {}",
                TERMS[j],
                f.terms[j].value,
                truth[j]
            );
        }
        assert!(f.chi2 < 1e-12);
        // Missing terms come back as zero, the rest exact.
        let c = exact_curve(0.0, 3e-4, 2e-5, 0.0, 0.0);
        let f = fit_noise(&c, &FitOptions::default()).unwrap();
        assert!((f.terms[1].value / 3e-4 - 1.0).abs() < 1e-8);
        assert!((f.terms[2].value / 2e-5 - 1.0).abs() < 1e-8);
        assert!(f.terms[0].value < 1e-12 && f.terms[3].value < 1e-12 && f.terms[4].value < 1e-12);
    }

    #[test]
    fn slope_reading_of_pure_terms() {
        // Pure white noise: N read exactly; pure random walk: K exactly.
        let s = slope_reading(&exact_curve(0.0, 3e-4, 0.0, 0.0, 0.0));
        assert!((s.n.unwrap() / 3e-4 - 1.0).abs() < 1e-12);
        assert!(s.k.is_none());
        let s = slope_reading(&exact_curve(0.0, 0.0, 0.0, 4e-7, 0.0));
        assert!((s.k.unwrap() / 4e-7 - 1.0).abs() < 1e-12);
        let s = slope_reading(&exact_curve(2e-6, 0.0, 0.0, 0.0, 0.0));
        assert!((s.q.unwrap() / 2e-6 - 1.0).abs() < 1e-12);
        let s = slope_reading(&exact_curve(0.0, 0.0, 0.0, 0.0, 1e-9));
        assert!((s.r.unwrap() / 1e-9 - 1.0).abs() < 1e-12);
    }
}
