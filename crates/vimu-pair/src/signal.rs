//! The two recordings as signals: a stream of stamped rates, the reference's anti-aliasing
//! filter, and cubic interpolation with its derivative at any time.

use nalgebra::Vector3;
use vimu_core::{ImuSeries, stats::median};

/// Stamped angular rates (rad/s) and specific forces (m/s²) in the sensor's own axes.
#[derive(Clone, Debug, Default)]
pub struct Stream {
    pub t: Vec<f64>,
    pub gyro: Vec<Vector3<f64>>,
    pub accel: Vec<Vector3<f64>>,
}

impl Stream {
    /// Rates of any series; increments become their mean rate over the interval, stamped at
    /// the interval's middle, where that mean is the rate's best estimate.
    pub fn from_series(series: &ImuSeries) -> Self {
        let mut s = Stream::default();
        match series {
            ImuSeries::Rates(v) => {
                for r in v {
                    s.t.push(r.t);
                    s.gyro.push(r.gyro);
                    s.accel.push(r.accel);
                }
            }
            ImuSeries::Increments(v) => {
                for r in v {
                    s.t.push(r.t - 0.5 * r.dt);
                    s.gyro.push(r.dtheta / r.dt);
                    s.accel.push(r.dvel / r.dt);
                }
            }
        }
        s
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The median stamp interval, s (NaN under two samples).
    pub fn interval(&self) -> f64 {
        if self.t.len() < 2 {
            return f64::NAN;
        }
        let mut d: Vec<f64> = self.t.windows(2).map(|w| w[1] - w[0]).collect();
        median(&mut d)
    }

    pub fn start(&self) -> f64 {
        self.t.first().copied().unwrap_or(f64::NAN)
    }

    pub fn end(&self) -> f64 {
        self.t.last().copied().unwrap_or(f64::NAN)
    }
}

/// A stream after a zero-phase low-pass filter; samples closer than `half` to either end saw
/// a cut kernel and are outside [`Filtered::valid`].
#[derive(Clone, Debug)]
pub struct Filtered {
    pub stream: Stream,
    pub half: usize,
}

impl Filtered {
    /// The span of stamps whose cubic interpolation uses full-kernel samples only.
    pub fn valid(&self) -> (f64, f64) {
        let n = self.stream.len();
        let (a, b) = (self.half + 1, n.saturating_sub(self.half + 2));
        if b <= a {
            return (f64::NAN, f64::NAN);
        }
        (self.stream.t[a], self.stream.t[b])
    }
}

/// Windowed-sinc (Blackman) low-pass taps for a cut-off at `cutoff` times the sample rate,
/// normalized to unit gain at DC.
pub fn lowpass_taps(cutoff: f64, half: usize) -> Vec<f64> {
    let n = 2 * half + 1;
    let mut taps: Vec<f64> = (0..n)
        .map(|k| {
            let m = k as f64 - half as f64;
            let sinc = if m == 0.0 {
                2.0 * cutoff
            } else {
                (2.0 * std::f64::consts::PI * cutoff * m).sin() / (std::f64::consts::PI * m)
            };
            let x = 2.0 * std::f64::consts::PI * k as f64 / (n - 1) as f64;
            sinc * (0.42 - 0.5 * x.cos() + 0.08 * (2.0 * x).cos())
        })
        .collect();
    let sum: f64 = taps.iter().sum();
    taps.iter_mut().for_each(|w| *w /= sum);
    taps
}

/// Filters `s` (taken as evenly sampled at `rate_hz`: a dropped sample shifts the kernel by
/// one interval, which a jittered host stamp does anyway) with a cut-off at `cutoff_hz`. The
/// kernel is long enough for a transition band of a tenth of `band_hz` (the rate the
/// filtered signal is to be read at), so the band below `0.4 band_hz` passes flat and
/// nothing above `band_hz / 2` folds back.
pub fn lowpass(s: &Stream, rate_hz: f64, cutoff_hz: f64, band_hz: f64) -> Filtered {
    // A Blackman window's transition is about 5.5 / N of the sample rate.
    let half = ((55.0 * rate_hz / band_hz) / 2.0).ceil().max(2.0) as usize;
    let taps = lowpass_taps(cutoff_hz / rate_hz, half);
    let n = s.len();
    let conv = |v: &[Vector3<f64>]| -> Vec<Vector3<f64>> {
        (0..n)
            .map(|i| {
                if i < half || i + half >= n {
                    return v[i];
                }
                let mut acc = Vector3::zeros();
                for (k, w) in taps.iter().enumerate() {
                    acc += v[i + k - half] * *w;
                }
                acc
            })
            .collect()
    };
    Filtered {
        stream: Stream {
            t: s.t.clone(),
            gyro: conv(&s.gyro),
            accel: conv(&s.accel),
        },
        half,
    }
}

/// Cubic (four-point Lagrange) interpolation of a stamped vector signal, with a cursor for
/// increasing query times.
pub struct Cubic<'a> {
    t: &'a [f64],
    v: &'a [Vector3<f64>],
    j: usize,
}

impl<'a> Cubic<'a> {
    pub fn new(t: &'a [f64], v: &'a [Vector3<f64>]) -> Self {
        Cubic { t, v, j: 1 }
    }

    /// Value and time derivative at `s`; `None` outside the stamps' interior (the four points
    /// must straddle `s`).
    pub fn at(&mut self, s: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let t = self.t;
        let n = t.len();
        if n < 4 || !(s >= t[1] && s <= t[n - 2]) {
            return None;
        }
        // Move the cursor so that t[j] <= s < t[j + 1], 1 <= j <= n - 3.
        if !(self.j >= 1 && self.j + 2 < n && t[self.j] <= s && s < t[self.j + 1]) {
            let k = t.partition_point(|&x| x <= s);
            self.j = k.saturating_sub(1).clamp(1, n - 3);
        }
        let j = self.j;
        let xs = [t[j - 1], t[j], t[j + 1], t[j + 2]];
        let mut val = Vector3::zeros();
        let mut der = Vector3::zeros();
        for a in 0..4 {
            let mut l = 1.0;
            let mut dl = 0.0;
            for b in 0..4 {
                if b == a {
                    continue;
                }
                let den = xs[a] - xs[b];
                // Product rule over the factors (s - x_b) / (x_a - x_b).
                dl = dl * (s - xs[b]) / den + l / den;
                l *= (s - xs[b]) / den;
            }
            val += self.v[j - 1 + a] * l;
            der += self.v[j - 1 + a] * dl;
        }
        Some((val, der))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_interpolation_is_exact_for_cubics_with_their_derivative() {
        let t: Vec<f64> = (0..20).map(|k| k as f64 * 0.1 + 0.003 * (k % 3) as f64).collect();
        let f = |x: f64| Vector3::new(x * x * x - 2.0 * x, 0.5 * x * x, 3.0);
        let df = |x: f64| Vector3::new(3.0 * x * x - 2.0, x, 0.0);
        let v: Vec<_> = t.iter().map(|&x| f(x)).collect();
        let mut c = Cubic::new(&t, &v);
        for k in 0..100 {
            let s = 0.11 + k as f64 * 0.0165;
            let (val, der) = c.at(s).expect("inside");
            assert!((val - f(s)).norm() < 1e-12, "{s}");
            assert!((der - df(s)).norm() < 1e-10, "{s}");
        }
        assert!(c.at(0.05).is_none() && c.at(1.9).is_none());
    }

    #[test]
    fn the_low_pass_keeps_its_pass_band_and_stops_above_half_the_band() {
        // 200 Hz samples read at 100 Hz: a 20 Hz tone passes within 0.5 %, 60 Hz is stopped.
        let rate = 200.0;
        let tone = |f: f64| -> f64 {
            let s = Stream {
                t: (0..4000).map(|k| k as f64 / rate).collect(),
                gyro: (0..4000)
                    .map(|k| Vector3::repeat((2.0 * std::f64::consts::PI * f * k as f64 / rate).sin()))
                    .collect(),
                accel: vec![Vector3::zeros(); 4000],
            };
            let out = lowpass(&s, rate, 45.0, 100.0);
            let rms = |v: &[Vector3<f64>]| (v.iter().map(|x| x.x * x.x).sum::<f64>() / v.len() as f64).sqrt();
            rms(&out.stream.gyro[1000..3000]) / rms(&s.gyro[1000..3000])
        };
        assert!((tone(20.0) - 1.0).abs() < 0.005, "{}", tone(20.0));
        assert!(tone(60.0) < 0.01, "{}", tone(60.0));
    }
}
