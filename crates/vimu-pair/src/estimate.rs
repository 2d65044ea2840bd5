//! How the two recordings relate: the time offset and clock rate between their stamps, the
//! rotation between their axes and the lever arm between their sites, each with a standard
//! error.
//!
//! Model. The reference sample of the event that the low-cost IMU stamps `t` carries the
//! stamp `s = t - d(t)`, `d(t) = tau + rho (t - t_c)` with `t_c` the middle of the overlap:
//! `tau` is the low-cost stamps' latency against the reference's, `rho` the rate at which
//! that latency grows (a clock-rate difference). In the low-cost axes the low-cost gyro reads
//! `C w(s) + b_g` and its accelerometer `C (f(s) + A(s) l) + b_a`, where `w`, `f` are the
//! reference's rate and specific force, `A = [dw/dt]x + [w]x [w]x` the rigid-body terms and
//! `l` the low-cost IMU's site from the reference's, in the reference axes.
//!
//! Estimation, coarse to fine: the stamp offset from the cross-correlation of the rate
//! magnitudes (which needs no rotation), over the whole recordings and then segment by
//! segment, whose lags give the clock rate; then rotation (the least-squares rotation of
//! Wahba's problem, with a constant gyro offset) and offset and rate (Gauss-Newton on the
//! rates themselves, sub-sample) in turn; then the lever arm by linear least squares on the
//! specific-force difference. Standard errors are delete-one-block jackknife over ten
//! contiguous blocks: the residuals are coloured (vibration, bias drift, scale errors), and a
//! white-noise covariance would claim far too much.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use serde::Serialize;
use vimu_core::attitude::{rotvec_from_quat, skew};

use crate::config::{AlignOptions, ClockMode, LeverArmMode, RateMode, RotationFrom};
use crate::error::PairError;
use crate::signal::{Cubic, Filtered, Stream, lowpass};

/// Jackknife blocks.
const BLOCKS: usize = 10;
/// Alternations of rotation and offset fits.
const ROUNDS: usize = 6;

/// A value with its standard error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Est {
    pub value: f64,
    pub std: f64,
}

/// One segment's lag from the correlation of the rate magnitudes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SegmentLag {
    /// Middle of the segment, low-cost stamps, s.
    pub t: f64,
    /// Low-cost stamp minus reference stamp of the same motion, s.
    pub lag_s: f64,
    /// Peak correlation of the magnitudes.
    pub correlation: f64,
    /// Whether the lag line used it (it correlated, and its lag was no outlier).
    pub used: bool,
}

/// Everything estimated about a pair.
#[derive(Clone, Debug, Serialize)]
pub struct Alignment {
    /// The overlap on the low-cost stamps, s.
    pub start: f64,
    pub end: f64,
    /// Where the offset is given, low-cost stamps, s.
    pub t_center: f64,
    /// The low-cost stamps' latency against the reference's at `t_center`, s.
    pub time_offset_s: Est,
    /// How fast that latency grows, per million (parts per million of elapsed time).
    pub clock_rate_ppm: Est,
    /// The whole-recording magnitude correlation's lag and peak.
    pub coarse_lag_s: f64,
    pub coarse_correlation: f64,
    pub segments: Vec<SegmentLag>,
    /// Takes reference-axis vectors into the low-cost axes.
    #[serde(skip)]
    pub rotation: Rotation3<f64>,
    /// The low-cost IMU's attitude in the reference axes as a mounting: roll, pitch, yaw
    /// (ZYX) of the rotation that takes low-cost vectors into the reference axes, deg.
    pub rotation_rpy_deg: [f64; 3],
    /// Standard error of the rotation about each reference axis, deg.
    pub rotation_std_deg: [f64; 3],
    /// The low-cost gyro's mean offset from the rotated reference, rad/s (low-cost axes).
    pub gyro_offset_rad_s: [f64; 3],
    /// The low-cost site from the reference's, reference axes, m.
    pub lever_arm_m: [Est; 3],
    /// Per axis: estimated (true), or held at the configured value (its standard error above
    /// the limit, or not estimated).
    pub lever_arm_estimated: [bool; 3],
    /// The low-cost accelerometer's mean offset, m/s² (low-cost axes).
    pub accel_offset_m_s2: [f64; 3],
    /// RMS of what the model leaves, low-cost axes: gyro rad/s, accelerometer m/s².
    pub gyro_residual_rms: [f64; 3],
    pub accel_residual_rms: [f64; 3],
    /// Low-cost samples in the fits.
    pub samples: usize,
}

impl Alignment {
    /// The reference stamp of the motion the low-cost IMU stamps `t`.
    pub fn reference_time(&self, t: f64) -> f64 {
        t - self.lag_at(t)
    }

    /// The low-cost stamp of the motion the reference stamps `s` (GNSS on the reference's
    /// clock): the inverse of [`Alignment::reference_time`].
    pub fn lowcost_time(&self, s: f64) -> f64 {
        let rho = self.clock_rate_ppm.value * 1e-6;
        (s + self.time_offset_s.value - rho * self.t_center) / (1.0 - rho)
    }

    fn lag_at(&self, t: f64) -> f64 {
        self.time_offset_s.value + self.clock_rate_ppm.value * 1e-6 * (t - self.t_center)
    }
}

/// The reference after its anti-aliasing filter, with the low-cost rate it was made for.
pub fn filter_reference(lowcost: &Stream, reference: &Stream) -> Filtered {
    let (fl, fr) = (1.0 / lowcost.interval(), 1.0 / reference.interval());
    let band = fl.min(fr);
    lowpass(reference, fr, 0.45 * band, band)
}

/// Estimates the relation of the pair. `reference` is the filtered reference
/// ([`filter_reference`]).
pub fn align(lowcost: &Stream, reference: &Filtered, opt: &AlignOptions) -> Result<Alignment, PairError> {
    let rf = &reference.stream;
    let (fl, fr) = (1.0 / lowcost.interval(), 1.0 / rf.interval());
    for (what, s, f) in [("low-cost", lowcost, fl), ("reference", rf, fr)] {
        if s.len() < 8 || !f.is_finite() {
            return Err(PairError::Input(format!(
                "the {what} IMU has {} samples: too few for a pair",
                s.len()
            )));
        }
        if s.end() - s.start() < opt.min_overlap_s {
            return Err(PairError::NoOverlap(format!(
                "the {what} recording spans {:.1} s, less than min_overlap_s = {} s",
                s.end() - s.start(),
                opt.min_overlap_s
            )));
        }
    }
    let (d_min, d_max) = lag_range(lowcost, rf, opt)?;
    let (coarse, coarse_r, h) = coarse_lag(lowcost, rf, d_min, d_max, opt)?;
    let hf = 1.0 / fl.min(fr);
    let mut segments = segment_lags(lowcost, reference, coarse, h, hf, opt);
    let (t_c, tau, rho) = fit_lag_line(&mut segments, hf, opt)?;

    let (va, vb) = reference.valid();
    let margin = 0.5 + opt.max_rate_ppm * 1e-6 * (lowcost.end() - lowcost.start());
    let idx: Vec<usize> = (0..lowcost.len())
        .filter(|&i| {
            let s = lowcost.t[i] - tau - rho * (lowcost.t[i] - t_c);
            s > va + margin && s < vb - margin
        })
        .collect();
    if idx.len() < 20 * BLOCKS {
        return Err(PairError::NoOverlap(format!(
            "only {} low-cost samples fall inside the reference's span at the estimated offset",
            idx.len()
        )));
    }
    let start = Params {
        tau,
        rho,
        c: Rotation3::identity(),
        b: Vector3::zeros(),
    };
    let mut fit = Fit {
        rounds: ROUNDS,
        rate: opt.clock_rate == RateMode::Estimate,
        gravity: opt.rotation == RotationFrom::GyroAndGravity,
        lever: Vector3::zeros(),
    };
    // The lever arm's terms enter the specific force the rotation fits: fit, take the lever
    // arm, fit again with it.
    let first = refine(lowcost, rf, &idx, t_c, start, &fit);
    fit.lever = lever_arm(lowcost, rf, &idx, t_c, &first, opt).l;
    let full = refine(lowcost, rf, &idx, t_c, first, &fit);
    fit.rounds = 3;
    let (tau_se, rho_se, rot_se) = jackknife(&idx, |keep| refine(lowcost, rf, keep, t_c, full, &fit), &full);

    let lever = lever_arm(lowcost, rf, &idx, t_c, &full, opt);
    let (gres, ares) = residual_rms(lowcost, rf, &idx, t_c, &full, &lever);
    // A magnitude correlation can peak at a lag where the axes do not agree at all; the
    // rotated reference must explain the low-cost gyro as well as the magnitudes correlate.
    let spread = gyro_spread(lowcost, &idx);
    let explained = 1.0 - gres.iter().map(|r| r * r).sum::<f64>() / spread;
    if explained.is_nan() || explained < opt.min_correlation * opt.min_correlation {
        return Err(PairError::Uncorrelated(format!(
            "after alignment the reference explains {:.1} % of the low-cost gyro's variance, below \
             min_correlation² = {:.1} %: the recordings do not hold the same motion (the rate \
             magnitudes correlate {coarse_r:.3} at lag {coarse:.3} s, by chance)",
            100.0 * explained,
            100.0 * opt.min_correlation * opt.min_correlation
        )));
    }
    let rpy = vimu_core::attitude::Euler::from_dcm(full.c.transpose().matrix());
    Ok(Alignment {
        start: lowcost.t[idx[0]],
        end: lowcost.t[idx[idx.len() - 1]],
        t_center: t_c,
        time_offset_s: Est {
            value: full.tau,
            std: tau_se,
        },
        clock_rate_ppm: Est {
            value: full.rho * 1e6,
            std: rho_se * 1e6,
        },
        coarse_lag_s: coarse,
        coarse_correlation: coarse_r,
        segments,
        rotation: full.c,
        rotation_rpy_deg: [
            rpy.roll.to_degrees(),
            rpy.pitch.to_degrees(),
            rpy.yaw.to_degrees(),
        ],
        rotation_std_deg: rot_se.map(f64::to_degrees),
        gyro_offset_rad_s: full.b.into(),
        lever_arm_m: std::array::from_fn(|k| Est {
            value: lever.l[k],
            std: lever.std[k],
        }),
        lever_arm_estimated: lever.free,
        accel_offset_m_s2: lever.b.into(),
        gyro_residual_rms: gres,
        accel_residual_rms: ares,
        samples: idx.len(),
    })
}

/// The lags the coarse search covers: around zero on one clock, wherever the overlap is long
/// enough on two.
fn lag_range(lc: &Stream, rf: &Stream, opt: &AlignOptions) -> Result<(f64, f64), PairError> {
    match opt.clock {
        ClockMode::Shared => {
            let overlap = lc.end().min(rf.end() + opt.max_lag_s) - lc.start().max(rf.start() - opt.max_lag_s);
            if overlap < opt.min_overlap_s {
                return Err(PairError::NoOverlap(format!(
                    "on one clock the low-cost stamps {:.3}..{:.3} s and the reference's {:.3}..{:.3} s \
                     overlap by {:.1} s even at a lag of {} s (max_lag_s), less than min_overlap_s = {} s; \
                     if the two recorders have clocks of their own, set clock = \"separate\"",
                    lc.start(),
                    lc.end(),
                    rf.start(),
                    rf.end(),
                    overlap.max(0.0),
                    opt.max_lag_s,
                    opt.min_overlap_s
                )));
            }
            Ok((-opt.max_lag_s, opt.max_lag_s))
        }
        ClockMode::Separate => Ok((
            lc.start() - rf.end() + opt.min_overlap_s,
            lc.end() - rf.start() - opt.min_overlap_s,
        )),
    }
}

fn norms(v: &[Vector3<f64>]) -> Vec<f64> {
    v.iter().map(|w| w.norm()).collect()
}

/// Pearson correlation of `x[k]` with `y[k + shift]` over the pairs where both are numbers;
/// `None` below `min_pairs` pairs or without spread.
fn pearson(x: &[f64], y: &[f64], shift: usize, min_pairs: usize) -> Option<f64> {
    let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0usize, 0.0, 0.0, 0.0, 0.0, 0.0);
    for (k, &a) in x.iter().enumerate() {
        let Some(&b) = y.get(k + shift) else { break };
        if a.is_nan() || b.is_nan() {
            continue;
        }
        n += 1;
        sx += a;
        sy += b;
        sxx += a * a;
        syy += b * b;
        sxy += a * b;
    }
    if n < min_pairs.max(3) {
        return None;
    }
    let nf = n as f64;
    let cov = sxy - sx * sy / nf;
    let vx = sxx - sx * sx / nf;
    let vy = syy - sy * sy / nf;
    (vx > 0.0 && vy > 0.0).then(|| cov / (vx * vy).sqrt())
}

/// Mean of `x` over bins of width `h` starting at `origin`; NaN for an empty bin.
fn binned(t: &[f64], x: &[f64], origin: f64, h: f64, n: usize) -> Vec<f64> {
    let mut sum = vec![0.0; n];
    let mut cnt = vec![0u32; n];
    for (&ti, &xi) in t.iter().zip(x) {
        let j = ((ti - origin) / h).floor();
        if j >= 0.0 && (j as usize) < n {
            sum[j as usize] += xi;
            cnt[j as usize] += 1;
        }
    }
    sum.iter()
        .zip(&cnt)
        .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
        .collect()
}

/// The lag of best magnitude correlation over `d_min..d_max` on a grid coarse enough to
/// search hours of recording in seconds; returns (lag, correlation, grid step).
fn coarse_lag(
    lc: &Stream,
    rf: &Stream,
    d_min: f64,
    d_max: f64,
    opt: &AlignOptions,
) -> Result<(f64, f64, f64), PairError> {
    let span = lc.end() - lc.start();
    let h = (span * (d_max - d_min) / 3e8).sqrt().max(0.05);
    let n_l = (span / h).ceil() as usize + 1;
    let m_max = ((d_max - d_min) / h).ceil() as usize;
    let xl = binned(&lc.t, &norms(&lc.gyro), lc.start(), h, n_l);
    // Reference bin j covers the lag d_min + m h at offset k - m + m_max from low-cost bin k.
    let origin = lc.start() - d_min - m_max as f64 * h;
    let xr = binned(&rf.t, &norms(&rf.gyro), origin, h, n_l + m_max);
    let min_pairs = (opt.min_overlap_s / h) as usize;
    let mut best: Option<(usize, f64)> = None;
    for m in 0..=m_max {
        if let Some(r) = pearson(&xl, &xr, m_max - m, min_pairs)
            && best.is_none_or(|(_, b)| r > b)
        {
            best = Some((m, r));
        }
    }
    let Some((m, r)) = best else {
        return Err(PairError::NoOverlap(format!(
            "no lag in {d_min:.3}..{d_max:.3} s gives the two recordings {} s of common time",
            opt.min_overlap_s
        )));
    };
    if r < opt.min_correlation {
        return Err(PairError::Uncorrelated(format!(
            "the angular-rate magnitudes of the two recordings correlate at most {r:.3} (lag {:.3} s), \
             below min_correlation = {}: they do not record the same motion, or there is too little of it",
            d_min + m as f64 * h,
            opt.min_correlation
        )));
    }
    Ok((d_min + m as f64 * h, r, h))
}

/// Segment by segment: the lag of best magnitude correlation within the coarse step and the
/// drift the largest allowed clock rate makes, sub-sample by a parabola through the peak.
fn segment_lags(
    lc: &Stream,
    rf: &Filtered,
    coarse: f64,
    h: f64,
    hf: f64,
    opt: &AlignOptions,
) -> Vec<SegmentLag> {
    let (va, vb) = rf.valid();
    let a = lc.start().max(va + coarse);
    let b = lc.end().min(vb + coarse);
    if b - a <= 0.0 {
        return Vec::new();
    }
    let drift = match opt.clock_rate {
        RateMode::Estimate => opt.max_rate_ppm * 1e-6 * (b - a),
        RateMode::None => 0.0,
    };
    let w = 2.0 * h + drift + 2.0 * hf;
    // A clock rate needs three segments' lags; a short overlap gets shorter segments.
    let least = if opt.clock_rate == RateMode::Estimate {
        3.0
    } else {
        1.0
    };
    let n_seg = ((b - a) / opt.segment_s).floor().max(least) as usize;
    let len = (b - a) / n_seg as f64;
    let ln = norms(&lc.gyro);
    let rn = norms(&rf.stream.gyro);
    let m2 = (2.0 * w / hf).ceil() as usize;
    (0..n_seg)
        .filter_map(|k| {
            let u0 = a + k as f64 * len;
            let n = (len / hf).floor() as usize;
            let xl: Vec<f64> = (0..n).map(|i| linear(&lc.t, &ln, u0 + i as f64 * hf)).collect();
            // xr[j] is the reference at u0 - coarse - w + j hf, so the shift m pairs xl[i] with
            // the reference at the lag coarse + w - m hf.
            let xr: Vec<f64> = (0..n + m2 + 1)
                .map(|j| {
                    let s = u0 - coarse - w + j as f64 * hf;
                    if s < va || s > vb {
                        f64::NAN
                    } else {
                        linear(&rf.stream.t, &rn, s)
                    }
                })
                .collect();
            let rs: Vec<Option<f64>> = (0..=m2).map(|m| pearson(&xl, &xr, m, n * 4 / 5)).collect();
            let (m, r) = rs
                .iter()
                .enumerate()
                .filter_map(|(m, r)| r.map(|r| (m, r)))
                .max_by(|x, y| x.1.total_cmp(&y.1))?;
            let mut frac = 0.0;
            if m > 0
                && let (Some(Some(r0)), Some(Some(r2))) = (rs.get(m - 1), rs.get(m + 1))
            {
                let den = r0 - 2.0 * r + r2;
                if den < 0.0 {
                    frac = (0.5 * (r0 - r2) / den).clamp(-0.5, 0.5);
                }
            }
            Some(SegmentLag {
                t: u0 + 0.5 * len,
                lag_s: coarse + w - (m as f64 + frac) * hf,
                correlation: r,
                used: r >= opt.min_correlation,
            })
        })
        .collect()
}

/// Linear interpolation of a stamped scalar, NaN outside its stamps.
fn linear(t: &[f64], x: &[f64], s: f64) -> f64 {
    let k = t.partition_point(|&v| v <= s);
    if k == 0 || k >= t.len() {
        return f64::NAN;
    }
    let w = (s - t[k - 1]) / (t[k] - t[k - 1]);
    x[k - 1] + w * (x[k] - x[k - 1])
}

/// The line through the segments' lags (or their median, without a clock rate), outliers
/// left out; returns (t_c, tau, rho).
fn fit_lag_line(seg: &mut [SegmentLag], hf: f64, opt: &AlignOptions) -> Result<(f64, f64, f64), PairError> {
    let good = seg.iter().filter(|s| s.used).count();
    let need = if opt.clock_rate == RateMode::Estimate {
        3
    } else {
        1
    };
    if good < need && good > 0 {
        // Too few segments move enough for a lag line (a car driving straight): start the
        // rate at zero and let the fit on the rates themselves find it from all the data.
        let used: Vec<&SegmentLag> = seg.iter().filter(|s| s.used).collect();
        let tc = used.iter().map(|s| s.t).sum::<f64>() / used.len() as f64;
        let mut l: Vec<f64> = used.iter().map(|s| s.lag_s).collect();
        return Ok((tc, vimu_core::stats::median(&mut l), 0.0));
    }
    if good < need {
        let best = seg.iter().map(|s| s.correlation).fold(f64::NAN, f64::max);
        return Err(PairError::Uncorrelated(format!(
            "none of {} segments of {:.0} s correlates above min_correlation = {} (best {best:.3}): \
             the recordings do not hold the same motion, or too little of it",
            seg.len(),
            opt.segment_s,
            opt.min_correlation,
        )));
    }
    let fit = |seg: &[SegmentLag]| -> (f64, f64, f64) {
        let used: Vec<&SegmentLag> = seg.iter().filter(|s| s.used).collect();
        let n = used.len() as f64;
        let tc = used.iter().map(|s| s.t).sum::<f64>() / n;
        if opt.clock_rate == RateMode::None || used.len() < 2 {
            let mut l: Vec<f64> = used.iter().map(|s| s.lag_s).collect();
            return (tc, vimu_core::stats::median(&mut l), 0.0);
        }
        let ml = used.iter().map(|s| s.lag_s).sum::<f64>() / n;
        let sxx: f64 = used.iter().map(|s| (s.t - tc).powi(2)).sum();
        let sxy: f64 = used.iter().map(|s| (s.t - tc) * (s.lag_s - ml)).sum();
        (tc, ml, if sxx > 0.0 { sxy / sxx } else { 0.0 })
    };
    let mut line = fit(seg);
    for _ in 0..3 {
        let (tc, tau, rho) = line;
        let mut res: Vec<f64> = seg
            .iter()
            .filter(|s| s.used)
            .map(|s| (s.lag_s - tau - rho * (s.t - tc)).abs())
            .collect();
        let scale = 1.4826 * vimu_core::stats::median(&mut res);
        let limit = (4.0 * scale).max(hf);
        let mut changed = false;
        for s in seg.iter_mut().filter(|s| s.used) {
            if (s.lag_s - tau - rho * (s.t - tc)).abs() > limit {
                s.used = false;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        line = fit(seg);
    }
    let used = seg.iter().filter(|s| s.used).count();
    let (tc, tau, rho) = line;
    let listing = || {
        seg.iter()
            .map(|s| {
                format!(
                    "{:.1} s: {:.4} s (r {:.2}{})",
                    s.t - seg[0].t,
                    s.lag_s,
                    s.correlation,
                    if s.used { "" } else { ", left out" }
                )
            })
            .collect::<Vec<_>>()
            .join("; ")
    };
    let rms = (seg
        .iter()
        .filter(|s| s.used)
        .map(|s| (s.lag_s - tau - rho * (s.t - tc)).powi(2))
        .sum::<f64>()
        / used.max(1) as f64)
        .sqrt();
    if rms > hf {
        return Err(PairError::RateMismatch(format!(
            "the segments' lags leave {:.1} ms RMS about their best line, more than one sample \
             interval ({:.1} ms) (lags from the first segment: {}); the clocks jump or drift unevenly",
            rms * 1e3,
            hf * 1e3,
            listing()
        )));
    }
    if used < need || 3 * used < 2 * good {
        return Err(PairError::RateMismatch(format!(
            "the segments' lags lie on no line: {} of {good} correlating segments disagree with it \
             (lags from the first segment: {}); the clocks jump or drift unevenly",
            good - used,
            listing()
        )));
    }
    if (rho * 1e6).abs() > opt.max_rate_ppm {
        return Err(PairError::RateMismatch(format!(
            "the lags grow {:.0} ppm of elapsed time, beyond max_rate_ppm = {} (lags: {})",
            rho * 1e6,
            opt.max_rate_ppm,
            listing()
        )));
    }
    Ok((tc, tau, rho))
}

#[derive(Clone, Copy, Debug)]
struct Params {
    tau: f64,
    rho: f64,
    c: Rotation3<f64>,
    b: Vector3<f64>,
}

impl Params {
    fn s(&self, t: f64, tc: f64) -> f64 {
        t - self.tau - self.rho * (t - tc)
    }
}

/// Alternates the least-squares rotation and a Gauss-Newton step on offset, rate and gyro
/// offset, on the low-cost samples `idx`. With `gravity` the rotation also fits the specific
/// forces at the low-cost site (`lever` from the reference, reference axes) as they are, their
/// mean included: gravity fixes the tilt between the axes where the rotation is mostly about
/// one axis (a car's yaw), at the price of reading an accelerometer offset `b` as a tilt of
/// `b / g`. Each vector set is weighted by its residual variance of the round before (the
/// first round fits the gyros alone).
fn refine(lc: &Stream, rf: &Stream, idx: &[usize], tc: f64, mut p: Params, fit: &Fit) -> Params {
    let mut wa = 0.0;
    for _ in 0..fit.rounds {
        let pts = aligned(lc, rf, idx, tc, &p);
        if pts.len() < 10 {
            return p;
        }
        let n = pts.len() as f64;
        let ml = pts.iter().map(|(i, ..)| lc.gyro[*i]).sum::<Vector3<f64>>() / n;
        let mr = pts.iter().map(|(_, w, ..)| *w).sum::<Vector3<f64>>() / n;
        let site: Vec<Vector3<f64>> = pts
            .iter()
            .map(|(_, w, dw, f)| f + rigid(w, dw) * fit.lever)
            .collect();
        let mut h = Matrix3::zeros();
        for (k, (i, w, ..)) in pts.iter().enumerate() {
            h += (w - mr) * (lc.gyro[*i] - ml).transpose();
            if wa > 0.0 {
                h += site[k] * lc.accel[*i].transpose() * wa;
            }
        }
        p.c = wahba(&h);
        p.b = ml - p.c * mr;
        // Gauss-Newton on (tau, rho, b).
        let np = if fit.rate { 5 } else { 4 };
        let mut jtj = DMatrix::<f64>::zeros(np, np);
        let mut jtr = DVector::<f64>::zeros(np);
        let (mut vg, mut va) = (0.0, 0.0);
        for (k, (i, w, dw, _)) in pts.iter().enumerate() {
            let r = lc.gyro[*i] - p.c * w - p.b;
            vg += r.norm_squared();
            va += (lc.accel[*i] - p.c * site[k]).norm_squared();
            let cdw = p.c * dw;
            let dt = lc.t[*i] - tc;
            for ax in 0..3 {
                let mut row = vec![cdw[ax]];
                if fit.rate {
                    row.push(cdw[ax] * dt);
                }
                row.extend((0..3).map(|k| if k == ax { -1.0 } else { 0.0 }));
                for a in 0..np {
                    jtr[a] += row[a] * r[ax];
                    for b in 0..np {
                        jtj[(a, b)] += row[a] * row[b];
                    }
                }
            }
        }
        if fit.gravity && va > 0.0 {
            // Weights relative to the gyros': the inverse residual variances.
            wa = vg / va;
        }
        let Some(step) = jtj.lu().solve(&jtr) else {
            return p;
        };
        p.tau -= step[0];
        if fit.rate {
            p.rho -= step[1];
        }
        let o = np - 3;
        p.b -= Vector3::new(step[o], step[o + 1], step[o + 2]);
    }
    p
}

/// What [`refine`] fits, and from what.
struct Fit {
    rounds: usize,
    rate: bool,
    gravity: bool,
    lever: Vector3<f64>,
}

/// The rotation `C` minimizing `sum |y - C x|^2` from `h = sum x y^T` (Kabsch).
fn wahba(h: &Matrix3<f64>) -> Rotation3<f64> {
    let svd = h.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Rotation3::identity();
    };
    let v = vt.transpose();
    let mut d = Matrix3::identity();
    if (v * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    Rotation3::from_matrix_unchecked(v * d * u.transpose())
}

/// Delete-one-block jackknife standard errors of offset, rate and rotation.
fn jackknife(idx: &[usize], fit: impl Fn(&[usize]) -> Params, full: &Params) -> (f64, f64, [f64; 3]) {
    let n = idx.len();
    let runs: Vec<Params> = (0..BLOCKS)
        .map(|k| {
            let (a, b) = (k * n / BLOCKS, (k + 1) * n / BLOCKS);
            let keep: Vec<usize> = idx[..a].iter().chain(&idx[b..]).copied().collect();
            fit(&keep)
        })
        .collect();
    let rot: Vec<Vector3<f64>> = runs
        .iter()
        .map(|p| {
            rotvec_from_quat(&nalgebra::UnitQuaternion::from_rotation_matrix(
                &(p.c * full.c.transpose()),
            ))
        })
        .collect();
    let tau = jk_se(&runs.iter().map(|p| p.tau).collect::<Vec<_>>());
    let rho = jk_se(&runs.iter().map(|p| p.rho).collect::<Vec<_>>());
    let r = std::array::from_fn(|k| jk_se(&rot.iter().map(|v| v[k]).collect::<Vec<_>>()));
    (tau, rho, r)
}

/// The jackknife standard error of leave-one-out estimates.
fn jk_se(x: &[f64]) -> f64 {
    let k = x.len() as f64;
    let m = x.iter().sum::<f64>() / k;
    ((k - 1.0) / k * x.iter().map(|v| (v - m).powi(2)).sum::<f64>()).sqrt()
}

struct Lever {
    l: Vector3<f64>,
    std: [f64; 3],
    free: [bool; 3],
    /// Accelerometer offset, low-cost axes.
    b: Vector3<f64>,
}

/// The reference's rate, its derivative and specific force at the low-cost samples' reference
/// times, with the low-cost index.
type Aligned = Vec<(usize, Vector3<f64>, Vector3<f64>, Vector3<f64>)>;

fn aligned(lc: &Stream, rf: &Stream, idx: &[usize], tc: f64, p: &Params) -> Aligned {
    let mut g = Cubic::new(&rf.t, &rf.gyro);
    let mut f = Cubic::new(&rf.t, &rf.accel);
    idx.iter()
        .filter_map(|&i| {
            let s = p.s(lc.t[i], tc);
            let (w, dw) = g.at(s)?;
            let (fr, _) = f.at(s)?;
            Some((i, w, dw, fr))
        })
        .collect()
}

fn rigid(w: &Vector3<f64>, dw: &Vector3<f64>) -> Matrix3<f64> {
    skew(dw) + skew(w) * skew(w)
}

/// Linear least squares of lever arm and accelerometer offset on the specific-force
/// difference in the reference axes; an axis whose jackknife error exceeds the limit is held
/// at the configured value and the others refitted.
fn lever_arm(lc: &Stream, rf: &Stream, idx: &[usize], tc: f64, p: &Params, opt: &AlignOptions) -> Lever {
    let prior = match opt.lever_arm {
        LeverArmMode::Given(l) => Vector3::from(l),
        _ => Vector3::zeros(),
    };
    let pts = aligned(lc, rf, idx, tc, p);
    let ct = p.c.transpose();
    let solve = |rows: &[usize], free: [bool; 3]| -> (Vector3<f64>, Vector3<f64>) {
        let cols: Vec<usize> = (0..3).filter(|&k| free[k]).collect();
        let np = cols.len() + 3;
        let mut jtj = DMatrix::<f64>::zeros(np, np);
        let mut jty = DVector::<f64>::zeros(np);
        for &k in rows {
            let (i, w, dw, fr) = &pts[k];
            let a = rigid(w, dw);
            let y = ct * lc.accel[*i] - fr - a * prior;
            for ax in 0..3 {
                let mut row: Vec<f64> = cols.iter().map(|&c| a[(ax, c)]).collect();
                row.extend((0..3).map(|k| if k == ax { 1.0 } else { 0.0 }));
                for u in 0..np {
                    jty[u] += row[u] * y[ax];
                    for v in 0..np {
                        jtj[(u, v)] += row[u] * row[v];
                    }
                }
            }
        }
        let x = jtj.lu().solve(&jty).unwrap_or_else(|| DVector::zeros(np));
        let mut l = prior;
        for (j, &c) in cols.iter().enumerate() {
            l[c] += x[j];
        }
        let o = cols.len();
        (l, p.c * Vector3::new(x[o], x[o + 1], x[o + 2]))
    };
    let all: Vec<usize> = (0..pts.len()).collect();
    let se = |free: [bool; 3]| -> [f64; 3] {
        let n = all.len();
        let runs: Vec<Vector3<f64>> = (0..BLOCKS)
            .map(|k| {
                let (a, b) = (k * n / BLOCKS, (k + 1) * n / BLOCKS);
                let keep: Vec<usize> = all[..a].iter().chain(&all[b..]).copied().collect();
                solve(&keep, free).0
            })
            .collect();
        std::array::from_fn(|k| {
            if free[k] {
                jk_se(&runs.iter().map(|v| v[k]).collect::<Vec<_>>())
            } else {
                0.0
            }
        })
    };
    let mut free = [opt.lever_arm == LeverArmMode::Estimate; 3];
    if pts.len() < 20 * BLOCKS {
        free = [false; 3];
    }
    let mut std = se(free);
    if free.iter().any(|&f| f) {
        let held: [bool; 3] = std::array::from_fn(|k| free[k] && std[k] > opt.lever_arm_max_std_m);
        if held.iter().any(|&h| h) {
            let kept = std;
            free = std::array::from_fn(|k| free[k] && !held[k]);
            std = se(free);
            // Report the error that made an axis unobservable, not zero.
            for k in 0..3 {
                if held[k] {
                    std[k] = kept[k];
                }
            }
        }
    }
    let (l, b) = solve(&all, free);
    Lever { l, std, free, b }
}

/// The low-cost gyro's variance about its mean, summed over the axes, (rad/s)².
fn gyro_spread(lc: &Stream, idx: &[usize]) -> f64 {
    let n = idx.len() as f64;
    let m = idx.iter().map(|&i| lc.gyro[i]).sum::<Vector3<f64>>() / n;
    idx.iter().map(|&i| (lc.gyro[i] - m).norm_squared()).sum::<f64>() / n
}

fn residual_rms(
    lc: &Stream,
    rf: &Stream,
    idx: &[usize],
    tc: f64,
    p: &Params,
    lever: &Lever,
) -> ([f64; 3], [f64; 3]) {
    let pts = aligned(lc, rf, idx, tc, p);
    let mut g = Vector3::zeros();
    let mut a = Vector3::zeros();
    for (i, w, dw, fr) in &pts {
        let rg = lc.gyro[*i] - p.c * w - p.b;
        let ra = lc.accel[*i] - p.c * (fr + rigid(w, dw) * lever.l) - lever.b;
        g += rg.component_mul(&rg);
        a += ra.component_mul(&ra);
    }
    let n = pts.len().max(1) as f64;
    ((g / n).map(f64::sqrt).into(), (a / n).map(f64::sqrt).into())
}
