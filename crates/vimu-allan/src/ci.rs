//! Equivalent degrees of freedom and χ² confidence intervals for Allan deviations.
//!
//! EDF: the "simple" closed forms for the fully overlapping Allan variance used by Stable32
//! and NIST SP 1065 (Riley, *Handbook of Frequency Stability Analysis*, 2008, §5.3.3, after
//! Howe, Allan & Barnes 1981), one per power-law noise type α (S_y(f) ∝ f^α):
//! white PM (α = 2), flicker PM (1), white FM (0), flicker FM (−1), random-walk FM (−2).
//! N is the number of phase points (samples + 1), m the averaging factor. For IMU terms:
//! quantization is white PM, angle/velocity random walk white FM, bias instability flicker
//! FM, rate random walk random-walk FM; rate ramp (no power-law type) is treated as RW FM.
//! (allantools `edf_simple` agrees for α = 2, 0, −2 and flicker FM with m ≥ 2; its flicker-FM
//! m = 1 branch drops the square of SP 1065's 2(N−2)²/(2.3N−4.9).)
//!
//! Interval: σ²·edf/χ²_{1−p/2}(edf) ≤ σ² ≤ σ²·edf/χ²_{p/2}(edf), p = 1 − confidence.

/// One-sigma confidence (0.682 689 49…), the allantools and Stable32 default.
pub const ONE_SIGMA: f64 = 0.682_689_492_137_085_9;

/// Simple EDF of the overlapping Allan variance for noise type `alpha` (2, 1, 0, −1, −2;
/// anything else is treated as the nearest of these), N phase points, averaging factor m.
pub fn edf_overlapping(alpha: i32, n_phase: usize, m: usize) -> f64 {
    let n = n_phase as f64;
    let m = m as f64;
    let edf = match alpha.clamp(-2, 2) {
        2 => (n + 1.0) * (n - 2.0 * m) / (2.0 * (n - m)),
        1 => {
            let a = (n - 1.0) / (2.0 * m);
            let b = (2.0 * m + 1.0) * (n - 1.0) / 4.0;
            (a.ln() * b.ln()).max(0.0).sqrt().exp()
        }
        0 => (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n) * (4.0 * m * m) / (4.0 * m * m + 5.0),
        -1 => {
            if m < 1.5 {
                2.0 * (n - 2.0).powi(2) / (2.3 * n - 4.9)
            } else {
                5.0 * n * n / (4.0 * m * (n + 3.0 * m))
            }
        }
        _ => {
            let a = (n - 2.0) / (m * (n - 3.0).powi(2));
            a * ((n - 1.0).powi(2) - 3.0 * m * (n - 1.0) + 4.0 * m * m)
        }
    };
    if edf.is_finite() { edf.max(0.0) } else { 0.0 }
}

/// EDF of the non-overlapping Allan variance: one degree of freedom per independent
/// second difference for white FM, i.e. the number of terms n (a common approximation).
pub fn edf_non_overlapping(terms: usize) -> f64 {
    terms as f64
}

/// ln Γ(x), x > 0 (Lanczos, g = 7, n = 9; relative error below 1e-15).
pub fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularized lower incomplete gamma P(a, x).
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let lg = ln_gamma(a);
    if x < a + 1.0 {
        // Series.
        let mut sum = 1.0 / a;
        let mut term = sum;
        let mut ap = a;
        for _ in 0..10_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum.ln() - x + a * x.ln() - lg).exp().min(1.0)
    } else {
        // Continued fraction (modified Lentz) for Q.
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - (-x + a * x.ln() - lg).exp() * h).max(0.0)
    }
}

/// Quantile of the χ² distribution with `dof` degrees of freedom (dof > 0, 0 < p < 1).
pub fn chi2_quantile(p: f64, dof: f64) -> f64 {
    let a = dof / 2.0;
    let cdf = |x: f64| gamma_p(a, x / 2.0);
    let (mut lo, mut hi) = (0.0_f64, dof.max(1.0));
    while cdf(hi) < p {
        hi *= 2.0;
        if hi > 1e300 {
            break;
        }
    }
    // Bisection to full double precision (≤ 200 steps).
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Confidence interval (dev_lo, dev_hi) of a deviation `dev` with `edf` degrees of freedom.
/// With edf ≤ 0 the interval is (0, ∞).
pub fn confidence_interval(dev: f64, edf: f64, confidence: f64) -> (f64, f64) {
    if edf.is_nan() || edf <= 0.0 {
        return (0.0, f64::INFINITY);
    }
    let p = 1.0 - confidence;
    let var = dev * dev;
    let lo = var * edf / chi2_quantile(1.0 - p / 2.0, edf);
    let hi = var * edf / chi2_quantile(p / 2.0, edf);
    (lo.sqrt(), hi.sqrt())
}

/// Power-law noise type α nearest to a log-log slope μ of σ²(τ) (α = −μ − 1 for FM noise;
/// μ = −2 is white PM, taken as α = 2).
pub fn alpha_from_avar_slope(mu: f64) -> i32 {
    if mu <= -1.5 {
        2
    } else if mu <= -0.5 {
        0
    } else if mu < 0.5 {
        -1
    } else {
        -2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_gamma_known() {
        assert!((ln_gamma(1.0)).abs() < 1e-14);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
    }

    #[test]
    fn chi2_quantiles_match_tables() {
        // Standard table values (e.g. NIST/SEMATECH e-Handbook): χ²_{0.975}(10) = 20.483,
        // χ²_{0.025}(10) = 3.247, χ²_{0.95}(1) = 3.841, χ²_{0.5}(2) = 2 ln 2.
        assert!((chi2_quantile(0.975, 10.0) - 20.483_177).abs() < 1e-5);
        assert!((chi2_quantile(0.025, 10.0) - 3.246_973).abs() < 1e-5);
        assert!((chi2_quantile(0.95, 1.0) - 3.841_459).abs() < 1e-5);
        assert!((chi2_quantile(0.5, 2.0) - 2.0 * std::f64::consts::LN_2).abs() < 1e-12);
    }
}
