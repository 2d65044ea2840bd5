//! The classical corrections of the low-cost IMU, each fitted on the training recordings of a
//! fold only (the static calibration and the oracle use the test recording itself, as a user
//! at rest and a perfect per-power-on calibration would).
//!
//! Rows are `[gyro x, y, z (rad/s), acc x, y, z (m/s²)]` in the low-cost axes; the target is
//! the reference moved into those axes and that site (`vimu_model::PairedSequence`).

use nalgebra::{DMatrix, DVector, Matrix3, Matrix3x4, Vector3};
use serde::Serialize;
use vimu_core::choices;
use vimu_model::data::PairedSequence;

pub type Row = [f64; 6];

/// A classical correction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Classical {
    /// The low-cost IMU as recorded.
    Raw,
    /// Less the training recordings' mean error.
    Offset,
    /// Gyros less their own mean over the test recording's stationary stretches.
    Static,
    /// Bias and 3x3 scale-and-misalignment per triad, fitted on 1 s means.
    Affine,
    /// A least-squares FIR on past samples of all six channels.
    FirCausal,
    /// The same on a window centred on the sample.
    FirCentred,
    /// Less the test recording's own mean error (a perfect per-power-on calibration: a bound).
    Oracle,
}
choices!(Classical {
    Raw => "raw",
    Offset => "offset",
    Static => "static",
    Affine => "affine",
    FirCausal => "fir_causal",
    FirCentred => "fir_centred",
    Oracle => "oracle",
});

/// The FIR lengths tried (samples); the validation recording picks one.
pub const FIR_TAPS: [usize; 4] = [1, 5, 11, 21];

/// What a fitted correction knows.
#[derive(Clone, Debug, Serialize)]
pub enum Fitted {
    Identity,
    Offset(Row),
    Affine([Matrix3x4<f64>; 2]),
    Fir(Fir),
}

/// A FIR of `taps` samples per channel, `lead` of them after the sample, with a constant.
#[derive(Clone, Debug, Serialize)]
pub struct Fir {
    pub taps: usize,
    pub lead: usize,
    /// Per output channel: 6 x taps weights, then the constant; the output is the correction
    /// added to the sample.
    pub weights: Vec<Vec<f64>>,
}

impl Fitted {
    /// The corrected rows of a recording's low-cost IMU (`cond`).
    pub fn apply(&self, cond: &[Row]) -> Vec<Row> {
        match self {
            Fitted::Identity => cond.to_vec(),
            Fitted::Offset(o) => cond
                .iter()
                .map(|r| std::array::from_fn(|c| r[c] - o[c]))
                .collect(),
            Fitted::Affine(m) => cond
                .iter()
                .map(|r| {
                    let g = m[0] * nalgebra::Vector4::new(r[0], r[1], r[2], 1.0);
                    let a = m[1] * nalgebra::Vector4::new(r[3], r[4], r[5], 1.0);
                    [g.x, g.y, g.z, a.x, a.y, a.z]
                })
                .collect(),
            Fitted::Fir(f) => f.apply(cond),
        }
    }
}

fn mean_error(seqs: &[&PairedSequence]) -> Row {
    let mut s = [0.0; 6];
    let mut n = 0.0f64;
    for q in seqs {
        for (c, t) in q.cond.iter().zip(&q.target) {
            for k in 0..6 {
                s[k] += c[k] - t[k];
            }
            n += 1.0;
        }
    }
    s.map(|v| v / n.max(1.0))
}

/// Fits `m` on the training recordings (`val` picks the FIR's length); the static
/// calibration and the oracle read `test` instead.
pub fn fit(m: Classical, train: &[&PairedSequence], val: &PairedSequence, test: &PairedSequence) -> Fitted {
    match m {
        Classical::Raw => Fitted::Identity,
        Classical::Offset => Fitted::Offset(mean_error(train)),
        Classical::Oracle => Fitted::Offset(mean_error(&[test])),
        Classical::Static => match stationary_gyro_mean(test) {
            Some(g) => Fitted::Offset([g.x, g.y, g.z, 0.0, 0.0, 0.0]),
            None => Fitted::Identity,
        },
        Classical::Affine => Fitted::Affine(affine(train)),
        Classical::FirCausal | Classical::FirCentred => {
            let centred = m == Classical::FirCentred;
            let fit_on: Vec<&PairedSequence> = train.iter().copied().filter(|s| s.name != val.name).collect();
            let fit_on = if fit_on.is_empty() { train.to_vec() } else { fit_on };
            let score = |f: &Fir| relative_mse(&f.apply(&val.cond), &val.cond, &val.target);
            let taps = FIR_TAPS
                .iter()
                .map(|&t| (t, score(&fir(&fit_on, t, centred))))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map_or(1, |(t, _)| t);
            Fitted::Fir(fir(train, taps, centred))
        }
    }
}

/// Mean over the channels of each channel's MSE against the target relative to raw's.
fn relative_mse(rows: &[Row], cond: &[Row], target: &[Row]) -> f64 {
    (0..6)
        .map(|c| {
            let e: f64 = rows.iter().zip(target).map(|(r, t)| (r[c] - t[c]).powi(2)).sum();
            let r: f64 = cond.iter().zip(target).map(|(r, t)| (r[c] - t[c]).powi(2)).sum();
            e / r.max(f64::MIN_POSITIVE)
        })
        .sum::<f64>()
        / 6.0
}

/// The gyros' mean over 1 s stretches where the low-cost IMU itself looks at rest: every axis
/// of the gyro spread under 1 deg/s, the specific-force magnitude's spread under 0.1 m/s² and
/// that magnitude within 0.3 m/s² of gravity (a steady turn has a centripetal part). What a
/// user does with a recording that starts or stops at rest; `None` where it never is.
pub fn stationary_gyro_mean(s: &PairedSequence) -> Option<Vector3<f64>> {
    let n = (1.0 / s.dt).round().max(2.0) as usize;
    let mut sum = Vector3::zeros();
    let mut cnt = 0usize;
    for block in s.cond.chunks_exact(n) {
        let g: Vec<Vector3<f64>> = block.iter().map(|r| Vector3::new(r[0], r[1], r[2])).collect();
        let a: Vec<f64> = block
            .iter()
            .map(|r| Vector3::new(r[3], r[4], r[5]).norm())
            .collect();
        let mg = g.iter().sum::<Vector3<f64>>() / n as f64;
        let sg = (g
            .iter()
            .map(|v| (v - mg).component_mul(&(v - mg)))
            .sum::<Vector3<f64>>()
            / n as f64)
            .map(f64::sqrt);
        let ma = a.iter().sum::<f64>() / n as f64;
        let sa = (a.iter().map(|v| (v - ma).powi(2)).sum::<f64>() / n as f64).sqrt();
        if sg.max() < 1f64.to_radians() && sa < 0.1 && (ma - vimu_core::G0).abs() < 0.3 {
            sum += g.iter().sum::<Vector3<f64>>();
            cnt += n;
        }
    }
    (cnt > 0).then(|| sum / cnt as f64)
}

/// Per triad, target ≈ M [x; 1] on 1 s means of the training recordings.
fn affine(train: &[&PairedSequence]) -> [Matrix3x4<f64>; 2] {
    std::array::from_fn(|tri| {
        let o = 3 * tri;
        let mut xtx = nalgebra::Matrix4::<f64>::zeros();
        let mut xty = Matrix3x4::<f64>::zeros();
        for s in train {
            let n = (1.0 / s.dt).round().max(1.0) as usize;
            for (c, t) in s.cond.chunks_exact(n).zip(s.target.chunks_exact(n)) {
                let mean = |rows: &[Row]| {
                    rows.iter()
                        .map(|r| Vector3::new(r[o], r[o + 1], r[o + 2]))
                        .sum::<Vector3<f64>>()
                        / n as f64
                };
                let (x, y) = (mean(c), mean(t));
                let xa = nalgebra::Vector4::new(x.x, x.y, x.z, 1.0);
                xtx += xa * xa.transpose();
                xty += y * xa.transpose();
            }
        }
        match xtx.try_inverse() {
            Some(inv) => xty * inv,
            None => {
                let mut m = Matrix3x4::zeros();
                m.fixed_view_mut::<3, 3>(0, 0).copy_from(&Matrix3::identity());
                m
            }
        }
    })
}

/// The least-squares FIR of `taps` samples on the training recordings.
fn fir(train: &[&PairedSequence], taps: usize, centred: bool) -> Fir {
    let lead = if centred { taps / 2 } else { 0 };
    let p = 6 * taps + 1;
    let mut xtx = DMatrix::<f64>::zeros(p, p);
    let mut xty = DMatrix::<f64>::zeros(p, 6);
    let mut x = vec![0.0; p];
    for s in train {
        for k in (taps - 1 - lead)..s.cond.len().saturating_sub(lead) {
            features(&s.cond, k, taps, lead, &mut x);
            for a in 0..p {
                if x[a] == 0.0 {
                    continue;
                }
                for b in a..p {
                    xtx[(a, b)] += x[a] * x[b];
                }
                for c in 0..6 {
                    xty[(a, c)] += x[a] * (s.target[k][c] - s.cond[k][c]);
                }
            }
        }
    }
    for a in 0..p {
        for b in 0..a {
            xtx[(a, b)] = xtx[(b, a)];
        }
    }
    // A ridge far below the data's scale keeps collinear taps solvable.
    let ridge = 1e-9 * xtx.trace() / p as f64;
    for a in 0..p {
        xtx[(a, a)] += ridge;
    }
    let sol = xtx
        .cholesky()
        .map(|c| c.solve(&xty))
        .unwrap_or_else(|| DMatrix::zeros(p, 6));
    Fir {
        taps,
        lead,
        weights: (0..6).map(|c| sol.column(c).iter().copied().collect()).collect(),
    }
}

/// Samples `k - taps + 1 + lead ..= k + lead` of every channel, then 1.
fn features(cond: &[Row], k: usize, taps: usize, lead: usize, x: &mut [f64]) {
    let first = k + lead + 1 - taps;
    for j in 0..taps {
        for c in 0..6 {
            x[c * taps + j] = cond[first + j][c];
        }
    }
    x[6 * taps] = 1.0;
}

impl Fir {
    /// Samples without a whole window (the ends) keep the correction of the nearest sample
    /// that has one.
    pub fn apply(&self, cond: &[Row]) -> Vec<Row> {
        let n = cond.len();
        let (lo, hi) = (self.taps - 1 - self.lead, n.saturating_sub(self.lead));
        if hi <= lo {
            return cond.to_vec();
        }
        let mut x = vec![0.0; 6 * self.taps + 1];
        let corr: Vec<Row> = (lo..hi)
            .map(|k| {
                features(cond, k, self.taps, self.lead, &mut x);
                std::array::from_fn(|c| {
                    DVector::from_column_slice(&self.weights[c]).dot(&DVector::from_column_slice(&x))
                })
            })
            .collect();
        (0..n)
            .map(|k| {
                let d = corr[k.clamp(lo, hi - 1) - lo];
                std::array::from_fn(|c| cond[k][c] + d[c])
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seq(name: &str, cond: Vec<Row>, target: Vec<Row>) -> PairedSequence {
        PairedSequence {
            name: name.into(),
            times: (0..cond.len()).map(|k| k as f64 * 0.01).collect(),
            cond,
            target,
            interpolated: false,
            moved: false,
            dt: 0.01,
            temp_c: None,
        }
    }

    /// Target motion and a low-cost IMU that errs by a known affine map and a one-sample
    /// delay plus a known offset.
    fn pair(name: &str, phase: f64) -> (PairedSequence, Matrix3x4<f64>) {
        let m = Matrix3x4::new(
            1.01, 0.002, -0.003, 0.01, -0.001, 0.995, 0.004, -0.02, 0.003, 0.0, 1.02, 0.005,
        );
        let target: Vec<Row> = (0..3000)
            .map(|k| {
                let t = k as f64 * 0.01 + phase;
                [
                    (0.7 * t).sin(),
                    (1.3 * t).cos(),
                    0.5 * (0.4 * t).sin(),
                    0.2 * t.sin(),
                    0.1,
                    -9.8 + 0.3 * (2.0 * t).cos(),
                ]
            })
            .collect();
        let inv = {
            let a = m.fixed_view::<3, 3>(0, 0).into_owned();
            let b = m.column(3).into_owned();
            (a.try_inverse().unwrap(), b)
        };
        let cond: Vec<Row> = target
            .iter()
            .map(|r| {
                // cond such that target = M [cond; 1] on the gyros; accelerometers offset by 0.1.
                let g = inv.0 * (Vector3::new(r[0], r[1], r[2]) - inv.1);
                [g.x, g.y, g.z, r[3] + 0.1, r[4] - 0.05, r[5] + 0.2]
            })
            .collect();
        (seq(name, cond, target), m)
    }

    #[test]
    fn affine_and_offset_recover_what_was_put_in() {
        let (a, m) = pair("a", 0.0);
        let (b, _) = pair("b", 40.0);
        let train = [&a, &b];
        let Fitted::Affine(f) = fit(Classical::Affine, &train, &b, &a) else {
            panic!()
        };
        assert!((f[0] - m).abs().max() < 1e-9, "{}", f[0]);
        let Fitted::Offset(o) = fit(Classical::Offset, &train, &b, &a) else {
            panic!()
        };
        assert!((o[3] - 0.1).abs() < 1e-12 && (o[5] - 0.2).abs() < 1e-12);
        let fixed = Fitted::Affine(f).apply(&a.cond);
        let err = fixed
            .iter()
            .zip(&a.target)
            .map(|(x, y)| (x[0] - y[0]).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-9, "{err}");
    }

    #[test]
    fn a_fir_learns_a_known_filter_and_the_centred_one_undoes_a_delay() {
        // The low-cost gyro x is the target one sample late: only a centred FIR (one look-ahead
        // tap) can undo it exactly; the causal one cannot.
        let (mut a, _) = pair("a", 0.0);
        let (mut b, _) = pair("b", 40.0);
        for s in [&mut a, &mut b] {
            // White noise on the target: sums of sines alone a causal FIR predicts exactly.
            for (k, r) in s.target.iter_mut().enumerate() {
                r[0] += 0.01 * (((k as u64).wrapping_mul(2_654_435_761) % 1000) as f64 / 1000.0 - 0.5);
            }
            let t = s.target.clone();
            let n = s.cond.len();
            s.cond[1..].copy_from_slice(&t[..n - 1]);
        }
        let train = [&a, &b];
        let centred = fit(Classical::FirCentred, &train, &b, &a);
        let causal = fit(Classical::FirCausal, &train, &b, &a);
        let rmse = |f: &Fitted| {
            let r = f.apply(&a.cond);
            (r[20..2980]
                .iter()
                .zip(&a.target[20..2980])
                .map(|(x, y)| (x[0] - y[0]).powi(2))
                .sum::<f64>()
                / 2960.0)
                .sqrt()
        };
        // The noise is 0.0029 rad/s RMS: the causal FIR cannot know the next sample's share of
        // it, the centred one reads it (to its tiny ridge).
        assert!(rmse(&centred) < 1e-4, "{}", rmse(&centred));
        assert!(
            rmse(&causal) > 10.0 * rmse(&centred),
            "{} {}",
            rmse(&causal),
            rmse(&centred)
        );
    }

    #[test]
    fn stationary_stretches_give_the_gyro_offset_and_motion_gives_none() {
        let still: Vec<Row> = (0..500)
            .map(|k| {
                [
                    0.01,
                    -0.02,
                    0.003 + 1e-4 * ((k % 7) as f64 - 3.0),
                    0.0,
                    0.0,
                    -vimu_core::G0,
                ]
            })
            .collect();
        let s = seq("s", still.clone(), still);
        let g = stationary_gyro_mean(&s).expect("at rest");
        assert!((g - Vector3::new(0.01, -0.02, 0.003)).norm() < 1e-5);
        let turning: Vec<Row> = (0..500)
            .map(|k| [0.0, 0.0, 0.3 * (k as f64 * 0.05).sin(), 2.0, 0.0, -vimu_core::G0])
            .collect();
        assert!(stationary_gyro_mean(&seq("t", turning.clone(), turning)).is_none());
    }
}
