//! Allan deviation of rate data ("frequency" data in time-and-frequency terms).
//!
//! The series y_k (rate, sampled at τ₀ = 1/rate) is integrated once into phase
//! x_0 = 0, x_{i+1} = x_i + (y_i − ȳ)·τ₀ (the mean is removed first, as allantools does,
//! which leaves σ² unchanged and keeps the sums small). For averaging factor m, τ = m·τ₀:
//!
//! ```text
//! σ²(τ) = Σ_i (x_{i+2m} − 2x_{i+m} + x_i)² / (2 n τ²)
//! ```
//!
//! with i = 0, 1, 2, … (overlapping) or i = 0, m, 2m, … (non-overlapping), n the number of
//! terms. This is allantools `oadev` / `adev` with `data_type="freq"`. Memory: one phase
//! array (N + 1 values); time: O(N) per τ.

use crate::ci::{self, ONE_SIGMA};
use crate::error::{AllanError, Result};

/// Which Allan estimator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Estimator {
    /// Fully overlapping (allantools `oadev`).
    #[default]
    Overlapping,
    /// Non-overlapping (allantools `adev`).
    NonOverlapping,
}

/// Which averaging factors m.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum TauGrid {
    /// m = 1, 2, 4, 8, … (allantools "octave").
    #[default]
    Octave,
    /// About `per_decade` log-spaced m per decade (rounded, duplicates removed).
    LogSpaced {
        /// Points per decade.
        per_decade: u32,
    },
    /// Given averaging factors.
    Factors(Vec<usize>),
}

/// Options of [`allan_deviation`].
#[derive(Clone, Debug, PartialEq)]
pub struct AllanOptions {
    /// Estimator.
    pub estimator: Estimator,
    /// τ grid.
    pub grid: TauGrid,
    /// Confidence of the intervals (default one sigma, 0.6827).
    pub confidence: f64,
}

impl Default for AllanOptions {
    fn default() -> Self {
        AllanOptions {
            estimator: Estimator::Overlapping,
            grid: TauGrid::Octave,
            confidence: ONE_SIGMA,
        }
    }
}

/// One point of an Allan curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AllanPoint {
    /// Averaging factor.
    pub m: usize,
    /// τ = m / rate (s).
    pub tau: f64,
    /// Number of second differences summed (allantools `n`).
    pub clusters: usize,
    /// Allan variance σ² (unit²).
    pub avar: f64,
    /// Allan deviation σ (unit).
    pub adev: f64,
    /// Power-law noise type α assumed for the EDF.
    pub alpha: i32,
    /// Equivalent degrees of freedom.
    pub edf: f64,
    /// Lower confidence bound of σ.
    pub adev_lo: f64,
    /// Upper confidence bound of σ.
    pub adev_hi: f64,
}

/// An Allan deviation curve of one channel.
#[derive(Clone, Debug, PartialEq)]
pub struct AllanCurve {
    /// Sample rate (Hz).
    pub rate_hz: f64,
    /// Number of samples.
    pub samples: usize,
    /// Estimator used.
    pub estimator: Estimator,
    /// Confidence of the intervals.
    pub confidence: f64,
    /// Points, τ ascending.
    pub points: Vec<AllanPoint>,
}

/// The averaging factors of `grid` for `samples` samples under `estimator`: those with at
/// least two terms in the sum (allantools drops n ≤ 1 likewise).
pub fn averaging_factors(grid: &TauGrid, samples: usize, estimator: Estimator) -> Vec<usize> {
    let n_phase = samples + 1;
    let mut ms: Vec<usize> = match grid {
        TauGrid::Octave => (0..usize::BITS)
            .map(|k| 1usize << k)
            .take_while(|&m| m < n_phase)
            .collect(),
        TauGrid::LogSpaced { per_decade } => {
            let per = (*per_decade).max(1) as f64;
            let top = (n_phase as f64).log10();
            let count = (top * per).ceil() as usize + 1;
            (0..count)
                .map(|i| 10f64.powf(i as f64 / per).round() as usize)
                .collect()
        }
        TauGrid::Factors(v) => v.clone(),
    };
    ms.sort_unstable();
    ms.dedup();
    ms.retain(|&m| m > 0 && m < n_phase && term_count(n_phase, m, estimator) >= 2);
    ms
}

fn term_count(n_phase: usize, m: usize, estimator: Estimator) -> usize {
    if n_phase <= 2 * m {
        return 0;
    }
    let span = n_phase - 2 * m;
    match estimator {
        Estimator::Overlapping => span,
        Estimator::NonOverlapping => span.div_ceil(m),
    }
}

/// Phase (integrated, mean-removed) in units of samples: c_0 = 0, c_{i+1} = c_i + (y_i − ȳ).
/// Multiply by τ₀ for physical phase; σ² uses c directly with m instead of τ.
fn phase_counts(y: &[f64]) -> Vec<f64> {
    let mean = pairwise_sum(y) / y.len() as f64;
    let mut c = Vec::with_capacity(y.len() + 1);
    let mut acc = 0.0;
    c.push(0.0);
    for &v in y {
        acc += v - mean;
        c.push(acc);
    }
    c
}

fn pairwise_sum(y: &[f64]) -> f64 {
    if y.len() <= 256 {
        let mut s = [0.0; 4];
        let mut it = y.chunks_exact(4);
        for ch in &mut it {
            for k in 0..4 {
                s[k] += ch[k];
            }
        }
        return (s[0] + s[1]) + (s[2] + s[3]) + it.remainder().iter().sum::<f64>();
    }
    let h = y.len() / 2;
    pairwise_sum(&y[..h]) + pairwise_sum(&y[h..])
}

const BLOCK: usize = 4096;

/// Σ_{i in [start, end)} (c[i+2m] − 2c[i+m] + c[i])², eight lanes so the loop vectorizes.
#[inline]
fn block_sum(c: &[f64], m: usize, start: usize, end: usize) -> f64 {
    let (aa, bb, dd) = (
        &c[start..end],
        &c[start + m..end + m],
        &c[start + 2 * m..end + 2 * m],
    );
    let mut acc = [0.0f64; 8];
    let (ca, cb, cd) = (aa.chunks_exact(8), bb.chunks_exact(8), dd.chunks_exact(8));
    let (ra, rb, rd) = (ca.remainder(), cb.remainder(), cd.remainder());
    for ((xa, xb), xd) in ca.zip(cb).zip(cd) {
        for (k, slot) in acc.iter_mut().enumerate() {
            let v = xd[k] - 2.0 * xb[k] + xa[k];
            *slot += v * v;
        }
    }
    let mut s = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
    for ((xa, xb), xd) in ra.iter().zip(rb).zip(rd) {
        let v = xd - 2.0 * xb + xa;
        s += v * v;
    }
    s
}

/// Overlapping sums Σ_{i<n_m} (c[i+2m] − 2c[i+m] + c[i])², n_m = len(c) − 2m, for every m,
/// in one sweep over blocks of i so that c[i..] is read from cache for all m (the far
/// streams c[i+m..], c[i+2m..] are the only memory traffic). Block partial sums (4096
/// terms each) are added in order, which keeps rounding error low on long series.
fn overlapping_sums(c: &[f64], ms: &[usize]) -> Vec<f64> {
    let n_of = |m: usize| c.len().saturating_sub(2 * m);
    let n_max = ms.iter().map(|&m| n_of(m)).max().unwrap_or(0);
    let mut totals = vec![0.0; ms.len()];
    let mut start = 0;
    while start < n_max {
        for (total, &m) in totals.iter_mut().zip(ms) {
            let n = n_of(m);
            if start < n {
                *total += block_sum(c, m, start, (start + BLOCK).min(n));
            }
        }
        start += BLOCK;
    }
    totals
}

/// Non-overlapping sum over i = 0, m, 2m, … with n terms.
fn strided_sum(c: &[f64], m: usize, n: usize) -> f64 {
    (0..n)
        .map(|j| {
            let i = j * m;
            let v = c[i + 2 * m] - 2.0 * c[i + m] + c[i];
            v * v
        })
        .sum()
}

fn check_series(y: &[f64], rate_hz: f64) -> Result<()> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(AllanError::param(
            "rate_hz",
            format!("must be > 0, got {rate_hz}"),
        ));
    }
    if y.len() < 3 {
        return Err(AllanError::TooShort {
            len: y.len(),
            need: 3,
        });
    }
    if let Some((index, &value)) = y.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(AllanError::NonFinite { index, value });
    }
    Ok(())
}

/// Allan deviation of one channel of rate samples `y` at `rate_hz`.
///
/// Confidence intervals: simple EDF ([`ci::edf_overlapping`]) with the noise type taken
/// from the local log-log slope of the measured curve ([`AllanCurve::set_noise_types`]
/// recomputes them with other noise types, e.g. from a fitted model).
pub fn allan_deviation(y: &[f64], rate_hz: f64, opts: &AllanOptions) -> Result<AllanCurve> {
    check_series(y, rate_hz)?;
    if !(opts.confidence > 0.0 && opts.confidence < 1.0) {
        return Err(AllanError::param(
            "confidence",
            format!("must be in (0, 1), got {}", opts.confidence),
        ));
    }
    let ms = averaging_factors(&opts.grid, y.len(), opts.estimator);
    if ms.is_empty() {
        return Err(AllanError::TooShort {
            len: y.len(),
            need: 3,
        });
    }
    let c = phase_counts(y);
    let n_phase = c.len();
    let sums = match opts.estimator {
        Estimator::Overlapping => overlapping_sums(&c, &ms),
        Estimator::NonOverlapping => ms
            .iter()
            .map(|&m| strided_sum(&c, m, term_count(n_phase, m, opts.estimator)))
            .collect(),
    };
    let points = ms
        .iter()
        .zip(sums)
        .map(|(&m, s)| {
            let n = term_count(n_phase, m, opts.estimator);
            let avar = s / (2.0 * n as f64 * (m as f64) * (m as f64));
            AllanPoint {
                m,
                tau: m as f64 / rate_hz,
                clusters: n,
                avar,
                adev: avar.sqrt(),
                alpha: 0,
                edf: 0.0,
                adev_lo: 0.0,
                adev_hi: 0.0,
            }
        })
        .collect();
    let mut curve = AllanCurve {
        rate_hz,
        samples: y.len(),
        estimator: opts.estimator,
        confidence: opts.confidence,
        points,
    };
    let alphas = curve.measured_noise_types();
    curve.set_noise_types(&alphas);
    Ok(curve)
}

/// Allan deviations of several channels of equal length, in parallel threads.
pub fn allan_deviation_many(
    channels: &[&[f64]],
    rate_hz: f64,
    opts: &AllanOptions,
) -> Result<Vec<AllanCurve>> {
    let lens: Vec<usize> = channels.iter().map(|c| c.len()).collect();
    if lens.windows(2).any(|w| w[0] != w[1]) {
        return Err(AllanError::LengthMismatch(lens));
    }
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(channels.len())
        .max(1);
    let mut out: Vec<Option<Result<AllanCurve>>> = (0..channels.len()).map(|_| None).collect();
    std::thread::scope(|s| {
        let chunk = channels.len().div_ceil(threads);
        for (slots, chans) in out.chunks_mut(chunk).zip(channels.chunks(chunk)) {
            s.spawn(move || {
                for (slot, ch) in slots.iter_mut().zip(chans) {
                    *slot = Some(allan_deviation(ch, rate_hz, opts));
                }
            });
        }
    });
    out.into_iter()
        .map(|r| r.unwrap_or_else(|| Err(AllanError::param("threads", "worker did not finish"))))
        .collect()
}

impl AllanCurve {
    /// τ values (s).
    pub fn taus(&self) -> Vec<f64> {
        self.points.iter().map(|p| p.tau).collect()
    }

    /// Allan deviations.
    pub fn adevs(&self) -> Vec<f64> {
        self.points.iter().map(|p| p.adev).collect()
    }

    /// Noise type α at each point from the local slope of ln σ² against ln τ over the
    /// neighbouring points (one-sided at the ends). Where fewer than 30 independent clusters
    /// (N/m) remain the slope is itself noisy, so the more conservative (smaller EDF) of the
    /// local type and the last reliably identified one is used there.
    pub fn measured_noise_types(&self) -> Vec<i32> {
        let p = &self.points;
        let n_phase = self.samples + 1;
        let mut last_reliable = 0;
        (0..p.len())
            .map(|i| {
                if p.len() < 2 {
                    return 0;
                }
                let (a, b) = (i.saturating_sub(1), (i + 1).min(p.len() - 1));
                let (va, vb) = (p[a].avar.max(f64::MIN_POSITIVE), p[b].avar.max(f64::MIN_POSITIVE));
                let mu = (vb.ln() - va.ln()) / (p[b].tau.ln() - p[a].tau.ln());
                let local = ci::alpha_from_avar_slope(mu);
                if self.samples / p[i].m >= 30 {
                    last_reliable = local;
                    local
                } else if ci::edf_overlapping(last_reliable, n_phase, p[i].m)
                    < ci::edf_overlapping(local, n_phase, p[i].m)
                {
                    last_reliable
                } else {
                    local
                }
            })
            .collect()
    }

    /// Set the noise type of each point and recompute EDF and confidence bounds.
    /// `alphas` must have one entry per point (extra entries are ignored, missing ones keep
    /// the current type).
    pub fn set_noise_types(&mut self, alphas: &[i32]) {
        let n_phase = self.samples + 1;
        for (p, &alpha) in self.points.iter_mut().zip(alphas) {
            p.alpha = alpha;
            p.edf = match self.estimator {
                Estimator::Overlapping => ci::edf_overlapping(alpha, n_phase, p.m),
                Estimator::NonOverlapping => ci::edf_non_overlapping(p.clusters),
            };
            let (lo, hi) = ci::confidence_interval(p.adev, p.edf, self.confidence);
            p.adev_lo = lo;
            p.adev_hi = hi;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct evaluation of the textbook definition on cluster averages.
    fn naive_overlapping(y: &[f64], m: usize) -> f64 {
        let n = y.len();
        let avg = |i: usize| y[i..i + m].iter().sum::<f64>() / m as f64;
        let terms = n + 1 - 2 * m;
        let s: f64 = (0..terms).map(|i| (avg(i + m) - avg(i)).powi(2)).sum();
        s / (2.0 * terms as f64)
    }

    fn naive_non_overlapping(y: &[f64], m: usize) -> f64 {
        let k = y.len() / m;
        let avg: Vec<f64> = (0..k)
            .map(|j| y[j * m..(j + 1) * m].iter().sum::<f64>() / m as f64)
            .collect();
        let s: f64 = avg.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum();
        s / (2.0 * (k - 1) as f64)
    }

    fn lcg_series(n: usize) -> Vec<f64> {
        let mut s = 12345u64;
        (0..n)
            .map(|i| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64 + 3.0 + 1e-4 * i as f64
            })
            .collect()
    }

    #[test]
    fn matches_definition_on_cluster_averages() {
        let y = lcg_series(1000);
        let ov = allan_deviation(&y, 10.0, &AllanOptions::default()).unwrap();
        for p in &ov.points {
            let want = naive_overlapping(&y, p.m);
            assert!(
                (p.avar - want).abs() <= 1e-11 * want,
                "m={} {} vs {}",
                p.m,
                p.avar,
                want
            );
            assert_eq!(p.clusters, 1001 - 2 * p.m);
            assert!((p.tau - p.m as f64 / 10.0).abs() < 1e-15);
        }
        let opts = AllanOptions {
            estimator: Estimator::NonOverlapping,
            ..AllanOptions::default()
        };
        let no = allan_deviation(&y, 10.0, &opts).unwrap();
        for p in &no.points {
            // The non-overlapping estimator with phase stride m uses floor(N/m) clusters
            // whenever N is a multiple of m; otherwise allantools' slicing keeps one more
            // difference than complete clusters allow, so compare only exact multiples.
            if 1000 % p.m == 0 {
                let want = naive_non_overlapping(&y, p.m);
                assert!((p.avar - want).abs() <= 1e-11 * want, "m={}", p.m);
            }
        }
    }

    #[test]
    fn octave_grid_matches_allantools_rule() {
        // allantools: m = 2^k < N+1 with N+1-2m >= 2.
        assert_eq!(
            averaging_factors(&TauGrid::Octave, 1000, Estimator::Overlapping),
            vec![1, 2, 4, 8, 16, 32, 64, 128, 256]
        );
        assert_eq!(
            averaging_factors(&TauGrid::Octave, 1023, Estimator::Overlapping).last(),
            Some(&256)
        );
        assert_eq!(
            averaging_factors(&TauGrid::Octave, 1025, Estimator::Overlapping).last(),
            Some(&512)
        );
        let dense = averaging_factors(
            &TauGrid::LogSpaced { per_decade: 10 },
            100_000,
            Estimator::Overlapping,
        );
        assert_eq!(dense[..5], [1, 2, 3, 4, 5]);
        assert!(dense.len() > 40 && dense.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(
            allan_deviation(&[1.0, 2.0], 1.0, &AllanOptions::default()),
            Err(AllanError::TooShort { .. })
        ));
        assert!(matches!(
            allan_deviation(&[1.0, f64::NAN, 2.0, 3.0], 1.0, &AllanOptions::default()),
            Err(AllanError::NonFinite { index: 1, .. })
        ));
        assert!(allan_deviation(&[1.0, 2.0, 3.0], 0.0, &AllanOptions::default()).is_err());
        let a = [1.0, 2.0, 3.0];
        let b = [1.0, 2.0];
        assert!(allan_deviation_many(&[&a, &b], 1.0, &AllanOptions::default()).is_err());
    }
}
