//! Generation: DDPM ancestral sampling over all T steps or DDIM (η = 0) on fewer steps, the
//! mean of S samples per window, and a streaming stitcher that cross-fades overlapping
//! windows with raised-cosine ramps so that a whole sequence comes out continuous.
//!
//! Memory: the network sees `sample.batch` windows at a time and the stitcher holds the rows
//! of one such chunk (batch·hop + L), so the model side does not grow with the sequence; rows
//! are written as soon as no later window touches them.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::{Device, Kind, Tensor, nn::VarStore};
use vimu_core::{ImuSeries, RateSample};
use vimu_io::{ImuKind, ImuRole, ImuWriter, Sequence};

use crate::checkpoint::{self, Checkpoint};
use crate::config::{Method, Prediction, SampleConfig, Sampler};
use crate::data::{self, Normalization};
use crate::error::{ModelError, Result};
use crate::net::UNet;
use crate::schedule::Schedule;
use crate::slow::SlowModel;
use crate::train::normals;

/// A trained run, ready to generate.
pub struct Generator {
    pub ckpt: Checkpoint,
    pub schedule: Schedule,
    net: Option<(VarStore, UNet)>,
    device: Device,
    /// The run's slow-error model, where it trained one.
    pub slow: Option<SlowModel>,
}

fn axis_tensor(v: [f64; 6], device: Device) -> Tensor {
    Tensor::from_slice(&v.map(|x| x as f32))
        .view([1, 6, 1])
        .to_device(device)
}

impl Generator {
    /// Loads `run` (EMA weights when `use_ema`, else the raw ones).
    pub fn load(run: &Path, device: Device, use_ema: bool) -> Result<Self> {
        let ckpt = Checkpoint::read(run)?;
        let schedule = Schedule::from_params(&ckpt.schedule)?;
        let net = if ckpt.config.method == Method::Lowpass {
            if ckpt.lowpass_widths.is_none() {
                return Err(ModelError::ckpt(run, "a low-pass run without lowpass_widths"));
            }
            None
        } else {
            let mut vs = VarStore::new(device);
            let net = UNet::new(&vs.root(), &ckpt.config.net);
            let file = if use_ema {
                checkpoint::EMA
            } else {
                checkpoint::MODEL
            };
            checkpoint::load_vars(&mut vs, &run.join(file))?;
            Some((vs, net))
        };
        Ok(Generator {
            ckpt,
            schedule,
            net,
            device,
            slow: SlowModel::load(run)?,
        })
    }

    pub fn window(&self) -> usize {
        self.ckpt.config.data.window
    }

    pub fn norm(&self) -> &Normalization {
        &self.ckpt.norm
    }

    /// ε̂(x_t, t, c), from the network's output in its parameterization.
    fn eps(&self, net: &UNet, x: &Tensor, t: usize, cond: &Tensor) -> Tensor {
        let b = x.size()[0];
        let tt = Tensor::full([b], t as i64, (Kind::Int64, self.device));
        let out = net.forward(x, &tt, cond, false);
        match self.ckpt.config.net.predicts {
            Prediction::Eps => out,
            Prediction::X0 => {
                let ab = self.schedule.alpha_bar()[t];
                let sa = axis_tensor(ab.map(f64::sqrt), self.device);
                let s1a = axis_tensor(ab.map(|a| (1.0 - a).sqrt()), self.device);
                (x - sa * out) / s1a
            }
        }
    }

    /// One sample per window of normalized conditions `cond` (B, 6, L); x₀ in normalized
    /// units (the reference, or the residual with `residual_norm`).
    /// A low-pass run has no network and returns the condition unchanged (its filter runs on
    /// whole sequences in [`generate`]).
    pub fn sample_once(&self, cond: &Tensor, cfg: &SampleConfig, rng: &mut ChaCha8Rng) -> Tensor {
        let Some((_, net)) = self.net.as_ref() else {
            return cond.shallow_clone();
        };
        tch::no_grad(|| {
            let (b, _, l) = cond.size3().unwrap_or((0, 0, 0));
            let noise = |rng: &mut ChaCha8Rng| {
                Tensor::from_slice(&normals(rng, (b * 6 * l) as usize))
                    .view([b, 6, l])
                    .to_device(self.device)
            };
            if self.ckpt.config.method == Method::Deterministic {
                let z = cond.zeros_like();
                let t = Tensor::zeros([b], (Kind::Int64, self.device));
                return net.forward(&z, &t, cond, false);
            }
            let x = noise(rng);
            reverse(
                &self.schedule,
                cfg,
                x,
                |x, t| self.eps(net, x, t, cond),
                noise,
                rng,
            )
        })
    }

    /// The mean of `cfg.samples` samples per window.
    pub fn sample(&self, cond: &Tensor, cfg: &SampleConfig, rng: &mut ChaCha8Rng) -> Tensor {
        let s = cfg.samples.max(1) as i64;
        if s == 1 || self.ckpt.config.method == Method::Deterministic {
            return self.sample_once(cond, cfg, rng);
        }
        let (b, c, l) = cond.size3().unwrap_or((0, 0, 0));
        let rep = cond
            .unsqueeze(1)
            .expand([b, s, c, l], false)
            .reshape([b * s, c, l]);
        self.sample_once(&rep, cfg, rng)
            .view([b, s, c, l])
            .mean_dim([1].as_slice(), false, Kind::Float)
    }

    /// Rows in physical units for windows of physical rows.
    pub fn generate_windows(
        &self,
        windows: &[&[[f64; 6]]],
        cfg: &SampleConfig,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<Vec<[f64; 6]>>> {
        let norm = self.ckpt.norm;
        let ts: Vec<Tensor> = windows
            .iter()
            .map(|w| crate::windows::rows_tensor(w, &norm))
            .collect();
        let cond = Tensor::cat(&ts, 0).to_device(self.device);
        let out = self
            .sample(&cond, cfg, rng)
            .to_device(Device::Cpu)
            .to_kind(Kind::Double);
        let (b, _, l) = out.size3()?;
        let flat: Vec<f64> = Vec::try_from(out.flatten(0, -1))?;
        Ok((0..b as usize)
            .map(|w| {
                (0..l as usize)
                    .map(|k| {
                        let z = std::array::from_fn(|c| flat[(w * 6 + c) * l as usize + k]);
                        match &self.ckpt.residual_norm {
                            Some(r) => {
                                let d = r.invert(&z);
                                std::array::from_fn(|c| windows[w][k][c] + d[c])
                            }
                            None => norm.invert(&z),
                        }
                    })
                    .collect()
            })
            .collect())
    }
}

/// The reverse process from x_T = `x` with noise predictor `eps(x_t, t)`, in the x̂₀ form:
/// x̂₀ = (x_t − √(1−ᾱ_t) ε̂)/√ᾱ_t, clamped to ±`cfg.clip` (normalized units) as in DDPM's
/// `clip_denoised` (early, very noisy steps divide by √ᾱ_T ≈ 0.007, and an imperfect ε̂ there
/// would otherwise grow x from step to step), then
/// * DDPM: x_{t−1} = c₀ x̂₀ + c_t x_t + σ_t z with the posterior q(x_{t−1} | x_t, x̂₀):
///   c₀ = √ᾱ_{t−1} β_t/(1−ᾱ_t), c_t = √α_t (1−ᾱ_{t−1})/(1−ᾱ_t), σ_t² = β̃_t;
/// * DDIM (η = 0) on `cfg.steps` evenly spaced steps: x_{t'} = √ᾱ_{t'} x̂₀ + √(1−ᾱ_{t'}) ε̂,
///   with ε̂ recomputed from the clamped x̂₀.
///
/// Returns x̂₀ of the last step. Every coefficient is per axis.
pub fn reverse(
    s: &Schedule,
    cfg: &SampleConfig,
    mut x: Tensor,
    eps: impl Fn(&Tensor, usize) -> Tensor,
    noise: impl Fn(&mut ChaCha8Rng) -> Tensor,
    rng: &mut ChaCha8Rng,
) -> Tensor {
    let dev = x.device();
    let steps = s.steps();
    let at = |v: [f64; 6]| axis_tensor(v, dev);
    let x0_of = |x: &Tensor, e: &Tensor, ab: [f64; 6]| {
        let x0 = (x - at(ab.map(|a| (1.0 - a).sqrt())) * e) / at(ab.map(f64::sqrt));
        x0.clamp(-cfg.clip, cfg.clip)
    };
    match cfg.sampler {
        Sampler::Ddpm => {
            let mut x0 = x.zeros_like();
            for t in (0..steps).rev() {
                let ab = s.alpha_bar()[t];
                let abp = s.alpha_bar_prev(t);
                let beta = s.betas()[t];
                x0 = x0_of(&x, &eps(&x, t), ab);
                let c0 = at(std::array::from_fn(|i| abp[i].sqrt() * beta[i] / (1.0 - ab[i])));
                let ct = at(std::array::from_fn(|i| {
                    (1.0 - beta[i]).sqrt() * (1.0 - abp[i]) / (1.0 - ab[i])
                }));
                let mean = c0 * &x0 + ct * &x;
                x = if t > 0 {
                    mean + at(s.posterior_variance(t).map(f64::sqrt)) * noise(rng)
                } else {
                    mean
                };
            }
            x0
        }
        Sampler::Ddim => {
            let n = cfg.steps.clamp(1, steps);
            // Evenly spaced steps from T−1 down to 0.
            let ts: Vec<usize> = if n == 1 {
                vec![steps - 1]
            } else {
                (0..n)
                    .map(|k| ((k as f64) * (steps - 1) as f64 / (n - 1) as f64).round() as usize)
                    .collect()
            };
            let mut x0 = x.zeros_like();
            for k in (0..ts.len()).rev() {
                let t = ts[k];
                let ab = s.alpha_bar()[t];
                x0 = x0_of(&x, &eps(&x, t), ab);
                let e = (&x - at(ab.map(f64::sqrt)) * &x0) / at(ab.map(|a| (1.0 - a).sqrt()));
                let abp = if k == 0 {
                    [1.0; 6]
                } else {
                    s.alpha_bar()[ts[k - 1]]
                };
                x = at(abp.map(f64::sqrt)) * &x0 + at(abp.map(|a| (1.0 - a).sqrt())) * e;
            }
            x0
        }
    }
}

/// Window starts covering `n` samples with windows of `window` and hop `window − overlap`;
/// the last window is moved back to end at `n`.
pub fn window_starts(n: usize, window: usize, overlap: usize) -> Vec<usize> {
    if n < window {
        return Vec::new();
    }
    let hop = (window - overlap).max(1);
    let mut v: Vec<usize> = (0..=n - window).step_by(hop).collect();
    if v.last().is_some_and(|&s| s + window < n) {
        v.push(n - window);
    }
    v
}

/// Raised-cosine cross-fade weights: sin² ramps over `overlap` samples at both ends, 1 in the
/// middle. For two windows `window − overlap` apart the ramps sum to exactly 1 (sin² + cos²).
pub fn crossfade_weights(window: usize, overlap: usize) -> Vec<f64> {
    (0..window)
        .map(|k| {
            let ramp = |j: usize| {
                (std::f64::consts::FRAC_PI_2 * (j as f64 + 0.5) / overlap as f64)
                    .sin()
                    .powi(2)
            };
            if overlap == 0 {
                1.0
            } else if k < overlap {
                ramp(k)
            } else if k >= window - overlap {
                ramp(window - 1 - k)
            } else {
                1.0
            }
        })
        .collect()
}

/// Accumulates weighted windows and hands out finished rows in order.
pub struct Stitcher {
    weights: Vec<f64>,
    base: usize,
    acc: VecDeque<([f64; 6], f64)>,
}

impl Stitcher {
    pub fn new(window: usize, overlap: usize) -> Self {
        Stitcher {
            weights: crossfade_weights(window, overlap),
            base: 0,
            acc: VecDeque::new(),
        }
    }

    /// Adds a window starting at sample `start` (starts must not decrease and must not lie
    /// before rows already handed out).
    pub fn push(&mut self, start: usize, rows: &[[f64; 6]]) -> Result<()> {
        if start < self.base {
            return Err(ModelError::Data(format!(
                "window at {start} starts before {} already written",
                self.base
            )));
        }
        let end = start + rows.len();
        while self.base + self.acc.len() < end {
            self.acc.push_back(([0.0; 6], 0.0));
        }
        for (k, r) in rows.iter().enumerate() {
            let w = self.weights[k.min(self.weights.len() - 1)];
            let slot = &mut self.acc[start + k - self.base];
            for c in 0..6 {
                slot.0[c] += w * r[c];
            }
            slot.1 += w;
        }
        Ok(())
    }

    /// Rows before sample `until` (no later window reaches them), in order.
    pub fn drain_until(&mut self, until: usize) -> Vec<[f64; 6]> {
        let mut out = Vec::new();
        while self.base < until {
            let Some((num, den)) = self.acc.pop_front() else {
                break;
            };
            out.push(num.map(|v| v / den));
            self.base += 1;
        }
        out
    }

    pub fn finish(mut self) -> Vec<[f64; 6]> {
        let end = self.base + self.acc.len();
        self.drain_until(end)
    }

    /// Rows held (bounded by one window).
    pub fn held(&self) -> usize {
        self.acc.len()
    }
}

/// Removes from a stream of corrections (virtual − low-cost) their centred moving average over
/// 2h + 1 samples (truncated at the ends of the sequence), holding h + 1 rows: the virtual IMU
/// keeps the low-cost signal's averages over that span.
pub struct KeepLow {
    h: usize,
    win: VecDeque<[f64; 6]>,
    lo: usize,
    sum: [f64; 6],
    pending: VecDeque<[f64; 6]>,
    next: usize,
}

impl KeepLow {
    pub fn new(h: usize) -> Self {
        KeepLow {
            h,
            win: VecDeque::new(),
            lo: 0,
            sum: [0.0; 6],
            pending: VecDeque::new(),
            next: 0,
        }
    }

    /// Adds the next row's virtual value and correction; returns the rows now final.
    pub fn push(&mut self, virt: [f64; 6], corr: [f64; 6]) -> Vec<[f64; 6]> {
        self.pending.push_back(virt);
        self.win.push_back(corr);
        for c in 0..6 {
            self.sum[c] += corr[c];
        }
        let mut out = Vec::new();
        // The window of row `next` is complete once row next + h has arrived.
        while self.pending.len() > self.h {
            out.push(self.emit());
        }
        out
    }

    fn emit(&mut self) -> [f64; 6] {
        while self.lo + self.h < self.next {
            if let Some(c) = self.win.pop_front() {
                for i in 0..6 {
                    self.sum[i] -= c[i];
                }
            }
            self.lo += 1;
        }
        let n = self.win.len().max(1) as f64;
        let v = self.pending.pop_front().unwrap_or_default();
        self.next += 1;
        std::array::from_fn(|c| v[c] - self.sum[c] / n)
    }

    /// The rows still held, at the end of the sequence.
    pub fn finish(mut self) -> Vec<[f64; 6]> {
        let mut out = Vec::new();
        while !self.pending.is_empty() {
            out.push(self.emit());
        }
        out
    }
}

/// What [`generate`] did.
#[derive(Clone, Debug)]
pub struct GenerateSummary {
    pub out: PathBuf,
    pub samples: usize,
    pub windows: usize,
    pub seconds: f64,
    /// Largest number of rows the stitcher held at once.
    pub max_held: usize,
}

fn write_row(w: &mut ImuWriter, src: &ImuSeries, k: usize, r: &[f64; 6]) -> Result<()> {
    let g = nalgebra::Vector3::new(r[0], r[1], r[2]);
    let a = nalgebra::Vector3::new(r[3], r[4], r[5]);
    match src {
        ImuSeries::Rates(v) => w.push_rate(&RateSample {
            t: v[k].t,
            gyro: g,
            accel: a,
        })?,
        ImuSeries::Increments(v) => {
            let s = RateSample {
                t: v[k].t,
                gyro: g,
                accel: a,
            };
            w.push_increment(&s.to_increment(v[k].dt))?
        }
    }
    Ok(())
}

/// Reads the low-cost IMU of `sequence`, writes the virtual IMU to `out` in the same format
/// (rates or increments) and at the same stamps.
pub fn generate(
    gen_: &Generator,
    sequence: &Path,
    out: &Path,
    cfg: &SampleConfig,
    progress: bool,
) -> Result<GenerateSummary> {
    let t0 = std::time::Instant::now();
    let seq = Sequence::open(sequence)?;
    let entry = seq
        .imu_entry(ImuRole::Lowcost)
        .ok_or_else(|| ModelError::file(sequence, "the sequence has no low-cost IMU (role lowcost)"))?;
    let file = seq.read_imu_full(entry, &vimu_io::ValidationConfig::strict())?;
    let src = file.series;
    let mut rows: Vec<[f64; 6]> = src.to_rates().iter().map(data::row).collect();
    let n = rows.len();
    if let Some(slow) = gen_.slow.as_ref().filter(|_| cfg.slow) {
        slow.correct(&mut rows, file.temp_c.as_deref(), data::median_dt(&src.times()))
            .map_err(|e| ModelError::file(sequence, e))?;
    }
    let mut w = ImuWriter::create(out, ImuKind::of(&src))?;
    // Without the fast correction, or with the low-pass baseline: one row out per row in.
    let direct: Option<Vec<[f64; 6]>> = if !cfg.fast {
        Some(rows.clone())
    } else {
        gen_.ckpt.lowpass_widths.map(|widths| {
            let chans: Vec<Vec<f64>> = (0..6)
                .map(|c| {
                    crate::lowpass::moving_average(&rows.iter().map(|r| r[c]).collect::<Vec<_>>(), widths[c])
                })
                .collect();
            (0..n).map(|k| std::array::from_fn(|c| chans[c][k])).collect()
        })
    };
    if let Some(direct) = direct {
        for (k, r) in direct.iter().enumerate() {
            write_row(&mut w, &src, k, r)?;
        }
        w.finish()?;
        return Ok(GenerateSummary {
            out: out.to_path_buf(),
            samples: n,
            windows: 0,
            seconds: t0.elapsed().as_secs_f64(),
            max_held: n,
        });
    }
    let l = gen_.window();
    if n < l {
        return Err(ModelError::file(
            sequence,
            format!("the low-cost IMU has {n} samples, fewer than one window of {l}"),
        ));
    }
    let starts = window_starts(n, l, cfg.overlap);
    let mut st = Stitcher::new(l, cfg.overlap);
    let bar = crate::progress_bar(
        progress,
        starts.len() as u64,
        "{elapsed_precise} [{bar:30}] {pos}/{len} windows {msg}",
    );
    // Stitched rows go through the low-frequency keeper (when on), then to the file in order.
    let h = (cfg.keep_lowcost_s / gen_.ckpt.dt / 2.0).round() as usize;
    let mut keep = (cfg.keep_lowcost_s > 0.0).then(|| KeepLow::new(h));
    let mut stitched = 0usize;
    let mut written = 0usize;
    let mut emit = |w: &mut ImuWriter, r: [f64; 6], keep: &mut Option<KeepLow>| -> Result<()> {
        let rows_out = match keep {
            Some(k) => k.push(r, std::array::from_fn(|c| r[c] - rows[stitched][c])),
            None => vec![r],
        };
        stitched += 1;
        for o in rows_out {
            write_row(w, &src, written, &o)?;
            written += 1;
        }
        Ok(())
    };
    let mut max_held = 0usize;
    for (ci, chunk) in starts.chunks(cfg.batch).enumerate() {
        // One generator per chunk, seeded from (seed, chunk): the output does not depend on
        // how far the run had got, only on the configuration.
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ ci as u64);
        let wins: Vec<&[[f64; 6]]> = chunk.iter().map(|&s| &rows[s..s + l]).collect();
        let outs = gen_.generate_windows(&wins, cfg, &mut rng)?;
        for (s, o) in chunk.iter().zip(&outs) {
            st.push(*s, o)?;
        }
        max_held = max_held.max(st.held());
        let next = starts.get((ci + 1) * cfg.batch).copied().unwrap_or(n);
        for r in st.drain_until(next) {
            emit(&mut w, r, &mut keep)?;
        }
        bar.inc(chunk.len() as u64);
    }
    for r in st.finish() {
        emit(&mut w, r, &mut keep)?;
    }
    if let Some(k) = keep.take() {
        for o in k.finish() {
            write_row(&mut w, &src, written, &o)?;
            written += 1;
        }
    }
    bar.finish_and_clear();
    w.finish()?;
    Ok(GenerateSummary {
        out: out.to_path_buf(),
        samples: written,
        windows: starts.len(),
        seconds: t0.elapsed().as_secs_f64(),
        max_held,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn oracle(sampler: Sampler, steps: usize) -> (Tensor, Tensor) {
        // With the exact ε for a known x₀, both samplers must return that x₀.
        let s = Schedule::allan_scaled(200, 1e-3, 0.1, [1.0, 2.0, 0.5, 1.0, 3.0, 1.0], 10.0).unwrap();
        let x0 = (Tensor::arange(2 * 6 * 16, (Kind::Float, Device::Cpu)) * 0.31)
            .sin()
            .view([2, 6, 16])
            * 2.0;
        let ab: Vec<f32> = s.alpha_bar().iter().flat_map(|a| a.map(|v| v as f32)).collect();
        let ab = Tensor::from_slice(&ab).view([200, 6]);
        let eps = |x: &Tensor, t: usize| {
            let a = ab.get(t as i64).view([1, 6, 1]);
            (x - a.sqrt() * &x0) / (a.ones_like() - &a).sqrt()
        };
        let cfg = SampleConfig {
            sampler,
            steps,
            ..Default::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let noise = |r: &mut ChaCha8Rng| Tensor::from_slice(&normals(r, 2 * 6 * 16)).view([2, 6, 16]);
        let x = noise(&mut rng);
        (reverse(&s, &cfg, x, eps, noise, &mut rng), x0)
    }

    #[test]
    fn samplers_with_the_exact_noise_return_the_clean_signal() {
        for (sampler, steps) in [(Sampler::Ddpm, 200), (Sampler::Ddim, 20), (Sampler::Ddim, 1)] {
            let (out, x0) = oracle(sampler, steps);
            let err = (out - &x0).abs().max().double_value(&[]);
            // f32: x̂₀ divides by √ᾱ_T ≈ 0.01 at the first step, which amplifies rounding.
            assert!(err < 1e-3, "{sampler:?} {steps}: {err}");
        }
    }

    #[test]
    fn crossfade_ramps_of_neighbouring_windows_sum_to_one() {
        let (l, o) = (200, 100);
        let w = crossfade_weights(l, o);
        for j in 0..o {
            assert!((w[l - o + j] + w[j] - 1.0).abs() < 1e-12);
        }
        let w = crossfade_weights(64, 16);
        for j in 0..16 {
            assert!((w[48 + j] + w[j] - 1.0).abs() < 1e-12);
        }
        assert!(w[20..44].iter().all(|&v| v == 1.0));
    }

    #[test]
    fn window_starts_cover_the_sequence_and_end_at_its_end() {
        let s = window_starts(1000, 200, 100);
        assert_eq!(s[0], 0);
        assert_eq!(*s.last().unwrap(), 800);
        let s = window_starts(1050, 200, 100);
        assert_eq!(*s.last().unwrap(), 850);
        assert!(s.windows(2).all(|p| p[1] - p[0] <= 100));
        assert!(window_starts(100, 200, 50).is_empty());
    }

    #[test]
    fn keeping_the_low_frequencies_removes_the_corrections_moving_average() {
        // Correction = 0.3 + a ramp + an alternating ±1: the centred average over 2h + 1 = 21
        // samples is 0.3 + the ramp ± 1/21, so ±(1 − 1/21) is what is left inside the
        // sequence; near the ends the window is truncated.
        let n = 300;
        let corr: Vec<f64> = (0..n)
            .map(|k| 0.3 + 1e-3 * k as f64 + if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let mut kl = KeepLow::new(10);
        let mut out = Vec::new();
        for c in &corr {
            // virtual = raw + correction with raw = 5.
            out.extend(kl.push([5.0 + c; 6], [*c; 6]));
            assert!(kl.pending.len() <= 11);
        }
        out.extend(kl.finish());
        assert_eq!(out.len(), n);
        for k in 10..n - 10 {
            let alt = if k % 2 == 0 { 1.0 } else { -1.0 };
            let avg = corr[k - 10..=k + 10].iter().sum::<f64>() / 21.0;
            assert!((out[k][0] - (5.0 + corr[k] - avg)).abs() < 1e-12);
            assert!(
                (out[k][3] - 5.0 - alt * (1.0 - 1.0 / 21.0)).abs() < 1e-9,
                "{k}: {}",
                out[k][3]
            );
        }
        // At the ends the truncated window: row 0 averages rows 0..=10.
        let avg0 = corr[..=10].iter().sum::<f64>() / 11.0;
        assert!((out[0][0] - (5.0 + corr[0] - avg0)).abs() < 1e-12);
    }

    #[test]
    fn stitching_identical_windows_reproduces_the_signal_exactly() {
        let n = 1037;
        let sig: Vec<[f64; 6]> = (0..n)
            .map(|k| std::array::from_fn(|c| ((k * (c + 1)) as f64 * 0.01).sin()))
            .collect();
        let starts = window_starts(n, 64, 24);
        let mut st = Stitcher::new(64, 24);
        let mut out = Vec::new();
        for (i, &s) in starts.iter().enumerate() {
            st.push(s, &sig[s..s + 64]).unwrap();
            out.extend(st.drain_until(starts.get(i + 1).copied().unwrap_or(n)));
            assert!(st.held() <= 64);
        }
        out.extend(st.finish());
        assert_eq!(out.len(), n);
        for (a, b) in out.iter().zip(&sig) {
            for c in 0..6 {
                assert!((a[c] - b[c]).abs() < 1e-12);
            }
        }
    }
}
