//! The sequence-level slow-error model: a temporal convolution network over block means.
//!
//! The diffusion model sees 1 s windows, and navigation feels only error slower than that
//! (docs/model.md, the oracle studies). This model sees minutes: per block of `block_s` it
//! takes the low-cost IMU's means (6), the time since switch-on and, where asked, the unit's
//! temperature and its rate, and outputs the slow error, the block means of low-cost minus
//! reference (6), as the sum of two branches:
//!
//! ```text
//! state s = [temperature, rate], or [time since switch-on] without temperature (B, 2 or 1, N)
//!   → 1×1 conv → H → [h ← h + GELU(conv₃,dilation 2^l(h))] × layers → 1×1 conv H → 6
//! motion m = the six means (B, 6, N) → 1×1 conv 6 → 6 (linear, no bias)
//! ```
//!
//! The motion enters only linearly (what scale factors, misalignments and g-sensitivity do):
//! its block means are a thousand times the error, and a network free to combine them with
//! minutes of context learned the training drives by heart (on twelve synthetic power-ons
//! its held-out residual was twice the error it should have found).
//!
//! Bidirectional (post-processing: symmetric padding, each block sees ±(2^layers − 1)
//! blocks) or causal (left padding only; the estimate of a block is applied from the end of
//! that block on, so a sample's correction depends only on samples up to it). Loss: MSE of
//! the normalized block errors plus `lambda_integral` × the MSE of their means over
//! `integral_blocks` (what an attitude or velocity increment over that span feels), times
//! the span so that for a white error both terms are alike. Crops of every training
//! sequence get a random constant offset in the low-cost means and the error alike: a new
//! power-on of the same unit, so the model cannot learn one power-on's turn-on bias by heart.
//!
//! The run folder gets `slow.json` ([`SlowMeta`]) and `slow.safetensors`.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use tch::nn::{self, Module};
use tch::{Device, Kind, Tensor};

use crate::config::SlowConfig;
use crate::data::PairedSequence;
use crate::error::{ModelError, Result};
use crate::optim::{AdamW, FlatVars, lr_at, save_vars};

pub const SLOW_META: &str = "slow.json";
pub const SLOW_WEIGHTS: &str = "slow.safetensors";
const FORMAT: &str = "vimu-model slow 1";

/// Input features per block, in order: the six means, then the state branch's.
pub fn feature_names(temperature: bool) -> Vec<String> {
    let mut f: Vec<String> = crate::data::AXES.iter().map(|a| format!("{a}_mean")).collect();
    if temperature {
        f.push("temp_c".into());
        f.push("temp_rate_c_per_min".into());
    } else {
        f.push("time_min".into());
    }
    f
}

/// A sequence cut into blocks.
#[derive(Clone, Debug, PartialEq)]
pub struct Blocks {
    /// Sample index range of each block.
    pub ranges: Vec<(usize, usize)>,
    /// Features per block (F).
    pub x: Vec<Vec<f64>>,
    /// Slow error per block (low-cost minus reference means), where a reference is known.
    pub y: Option<Vec<[f64; 6]>>,
}

/// Blocks of `block` samples (the remainder joins the last block). `temp`: one temperature
/// per sample, needed when `temperature` is on.
pub fn blocks(
    cond: &[[f64; 6]],
    target: Option<&[[f64; 6]]>,
    temp: Option<&[f64]>,
    dt: f64,
    block: usize,
    temperature: bool,
    causal: bool,
) -> std::result::Result<Blocks, String> {
    let n = cond.len();
    if block == 0 || n < block {
        return Err(format!("{n} samples, fewer than one block of {block}"));
    }
    let temp = match (temperature, temp) {
        (true, None) => {
            return Err(
                "the slow model uses the temperature, and the low-cost file has no temp_c column".into(),
            );
        }
        (true, Some(t)) if t.len() != n => return Err(format!("{} temperatures for {n} samples", t.len())),
        (true, Some(t)) => Some(t),
        (false, _) => None,
    };
    let nb = n / block;
    let ranges: Vec<(usize, usize)> = (0..nb)
        .map(|j| (j * block, if j + 1 == nb { n } else { (j + 1) * block }))
        .collect();
    let mean6 = |rows: &[[f64; 6]], (a, b): (usize, usize)| -> [f64; 6] {
        let mut m = [0.0; 6];
        for r in &rows[a..b] {
            for c in 0..6 {
                m[c] += r[c];
            }
        }
        m.map(|v| v / (b - a) as f64)
    };
    let temps: Option<Vec<f64>> = temp.map(|t| {
        ranges
            .iter()
            .map(|&(a, b)| t[a..b].iter().sum::<f64>() / (b - a) as f64)
            .collect()
    });
    let block_s = block as f64 * dt;
    let x = ranges
        .iter()
        .enumerate()
        .map(|(j, &r)| {
            let mut f = mean6(cond, r).to_vec();
            if temps.is_none() {
                f.push((r.0 + r.1) as f64 * 0.5 * dt / 60.0);
            }
            if let Some(tb) = &temps {
                // Causal: a backward difference, so block j uses nothing after it.
                let (lo, hi) = if causal {
                    (j.saturating_sub(1), j)
                } else {
                    (j.saturating_sub(1), (j + 1).min(nb - 1))
                };
                let rate = if hi > lo {
                    (tb[hi] - tb[lo]) / ((hi - lo) as f64 * block_s) * 60.0
                } else {
                    0.0
                };
                f.push(tb[j]);
                f.push(rate);
            }
            f
        })
        .collect();
    let y = target.map(|t| {
        ranges
            .iter()
            .map(|&r| {
                let (a, b) = (mean6(cond, r), mean6(t, r));
                std::array::from_fn(|c| a[c] - b[c])
            })
            .collect()
    });
    Ok(Blocks { ranges, x, y })
}

/// What a trained slow model needs besides its weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlowMeta {
    pub format: String,
    pub config: SlowConfig,
    pub features: Vec<String>,
    /// Samples per block and the sample interval the model was trained at.
    pub block: usize,
    pub dt: f64,
    pub x_mean: Vec<f64>,
    pub x_std: Vec<f64>,
    pub y_mean: [f64; 6],
    pub y_std: [f64; 6],
    /// 1σ of the per-crop offsets (physical units).
    pub offset_sd: [f64; 6],
    pub parameters: i64,
    pub train_sequences: Vec<String>,
    /// Held-out power-ons that chose the step.
    pub val_sequences: Vec<String>,
    /// (step, mean loss over the preceding steps).
    pub history: Vec<(usize, f64)>,
    /// (step, loss on the held-out power-ons).
    pub val_history: Vec<(usize, f64)>,
    /// The step whose weights were kept.
    pub best_step: usize,
    pub seconds: f64,
}

/// The network.
#[derive(Debug)]
pub struct SlowNet {
    inp: nn::Conv1D,
    layers: Vec<nn::Conv1D>,
    out: nn::Conv1D,
    motion: nn::Conv1D,
    causal: bool,
}

const KERNEL: i64 = 3;

impl SlowNet {
    pub fn new(p: &nn::Path, features: i64, cfg: &SlowConfig) -> Self {
        let c = |i: usize, o: (i64, i64), k: i64, d: i64| {
            nn::conv1d(
                p / format!("c{i}"),
                o.0,
                o.1,
                k,
                nn::ConvConfig {
                    dilation: d,
                    ws_init: nn::Init::Const(0.0),
                    bs_init: nn::Init::Const(0.0),
                    ..Default::default()
                },
            )
        };
        let h = cfg.hidden;
        let motion = nn::conv1d(
            p / "motion",
            6,
            6,
            1,
            nn::ConvConfig {
                ws_init: nn::Init::Const(0.0),
                bias: false,
                ..Default::default()
            },
        );
        SlowNet {
            motion,
            inp: c(0, (features - 6, h), 1, 1),
            layers: (0..cfg.layers)
                .map(|l| c(l + 1, (h, h), KERNEL, 1i64 << l))
                .collect(),
            out: c(cfg.layers + 1, (h, 6), 1, 1),
            causal: cfg.causal,
        }
    }

    /// (B, F, N) normalized features to (B, 6, N) normalized errors.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let f = x.size()[1];
        let mut h = self.inp.forward(&x.narrow(1, 6, f - 6));
        for (l, conv) in self.layers.iter().enumerate() {
            let pad = (KERNEL - 1) << l;
            let (left, right) = if self.causal {
                (pad, 0)
            } else {
                (pad / 2, pad - pad / 2)
            };
            // Replicated ends: a zero (the training mean) beyond the last block would look
            // like a jump of temperature there.
            let hp = h.replication_pad1d([left, right]);
            h = &h + conv.forward(&hp).gelu("none");
        }
        self.out.forward(&h) + self.motion.forward(&x.narrow(1, 0, 6))
    }
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

fn stats(rows: impl Iterator<Item = Vec<f64>>, f: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut s, mut s2, mut n) = (vec![0.0; f], vec![0.0; f], 0usize);
    for r in rows {
        for k in 0..f {
            s[k] += r[k];
            s2[k] += r[k] * r[k];
        }
        n += 1;
    }
    let mean: Vec<f64> = s.iter().map(|v| v / n.max(1) as f64).collect();
    let std = (0..f)
        .map(|k| {
            let v = s2[k] / n.max(1) as f64 - mean[k] * mean[k];
            // A constant feature (a channel at rest) must not divide by zero.
            v.max(0.0).sqrt().max(1e-12)
        })
        .collect();
    (mean, std)
}

/// A whole sequence's block features, normalized: (1, F, N).
fn features_tensor(b: &Blocks, mean: &[f64], std: &[f64]) -> Tensor {
    let f = mean.len();
    let v: Vec<f32> = (0..f)
        .flat_map(|ch| b.x.iter().map(move |r| ((r[ch] - mean[ch]) / std[ch]) as f32))
        .collect();
    Tensor::from_slice(&v).view([1, f as i64, b.x.len() as i64])
}

/// Block MSE plus the `k`-block means' MSE times `k·lambda` of normalized errors `d`.
fn objective(d: &Tensor, k: i64, lambda: f64) -> Tensor {
    let pooled = d.avg_pool1d([k], [1], [0], false, true);
    d.square().mean(Kind::Float) + pooled.square().mean(Kind::Float) * (k as f64 * lambda)
}

/// A trained slow model.
pub struct SlowModel {
    pub meta: SlowMeta,
    _vs: nn::VarStore,
    net: SlowNet,
}

/// Samples per block for a sample interval.
pub fn block_len(cfg: &SlowConfig, dt: f64) -> usize {
    ((cfg.block_s / dt).round() as usize).max(1)
}

/// The blocks a slow model trains on, split into training and held-out power-ons, with
/// their normalization.
struct TrainSet {
    train: Vec<Blocks>,
    val: Vec<Blocks>,
    train_names: Vec<String>,
    val_names: Vec<String>,
    features: Vec<String>,
    block: usize,
    dt: f64,
    x_mean: Vec<f64>,
    x_std: Vec<f64>,
    y_mean: [f64; 6],
    y_std: [f64; 6],
    offset_sd: [f64; 6],
    crop: usize,
}

impl TrainSet {
    fn new(cfg: &SlowConfig, seqs: &[PairedSequence]) -> Result<Self> {
        let dt = seqs
            .first()
            .map(|s| s.dt)
            .ok_or_else(|| ModelError::Data("no training sequences for the slow model".into()))?;
        let block = block_len(cfg, dt);
        let all_blocks: Vec<Blocks> = seqs
            .iter()
            .map(|s| {
                blocks(
                    &s.cond,
                    Some(&s.target),
                    s.temp_c.as_deref(),
                    dt,
                    block,
                    cfg.temperature,
                    cfg.causal,
                )
                .map_err(|e| ModelError::Data(format!("{}: {e}", s.name)))
            })
            .collect::<Result<_>>()?;
        // Held-out power-ons choose the step (see `SlowConfig::val_every`).
        let held = |k: usize| {
            cfg.val_every > 1 && seqs.len() >= cfg.val_every && k % cfg.val_every == cfg.val_every - 1
        };
        let (mut train, mut val, mut train_names, mut val_names) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (k, b) in all_blocks.into_iter().enumerate() {
            if held(k) {
                val.push(b);
                val_names.push(seqs[k].name.clone());
            } else {
                train.push(b);
                train_names.push(seqs[k].name.clone());
            }
        }
        let features = feature_names(cfg.temperature);
        let (x_mean, x_std) = stats(train.iter().flat_map(|b| b.x.iter().cloned()), features.len());
        let ys = |b: &Blocks| b.y.clone().unwrap_or_default();
        let (ym, ysd) = stats(
            train.iter().flat_map(|b| ys(b).into_iter().map(|r| r.to_vec())),
            6,
        );
        // Spread of the sequences' mean errors: what one power-on to the next moves.
        let (_, seq_sd) = stats(
            train.iter().map(|b| {
                let y = ys(b);
                (0..6)
                    .map(|c| y.iter().map(|r| r[c]).sum::<f64>() / y.len() as f64)
                    .collect()
            }),
            6,
        );
        let many = train.len() > 1;
        let crop = train
            .iter()
            .map(|b| b.x.len())
            .min()
            .unwrap_or(0)
            .min(cfg.crop_blocks);
        if crop < 2 * cfg.integral_blocks.max(4) {
            return Err(ModelError::Data(format!(
                "the shortest training sequence has {crop} blocks of {} s: too short for the slow model",
                cfg.block_s
            )));
        }
        Ok(TrainSet {
            train,
            val,
            train_names,
            val_names,
            features,
            block,
            dt,
            x_mean,
            x_std,
            y_mean: std::array::from_fn(|c| ym[c]),
            y_std: std::array::from_fn(|c| ysd[c]),
            offset_sd: std::array::from_fn(|c| cfg.offset_augment * if many { seq_sd[c] } else { 0.0 }),
            crop,
        })
    }

    fn norm_y(&self, c: usize, v: f64) -> f32 {
        ((v - self.y_mean[c]) / self.y_std[c]) as f32
    }

    /// One batch of random crops (a sequence with probability by its length, then a crop
    /// inside it, then its offset), normalized: (B, F, crop) and (B, 6, crop).
    fn batch(&self, cfg: &SlowConfig, rng: &mut ChaCha8Rng) -> (Tensor, Tensor) {
        let (f, crop) = (self.features.len(), self.crop);
        let lens: Vec<usize> = self.train.iter().map(|b| b.x.len()).collect();
        let total: usize = lens.iter().sum();
        let (mut xb, mut yb) = (
            Vec::with_capacity(cfg.batch * f * crop),
            Vec::with_capacity(cfg.batch * 6 * crop),
        );
        for _ in 0..cfg.batch {
            let mut pick = rng.random_range(0..total);
            let si = lens
                .iter()
                .position(|&l| {
                    if pick < l {
                        true
                    } else {
                        pick -= l;
                        false
                    }
                })
                .unwrap_or(0);
            let start = rng.random_range(0..=lens[si] - crop);
            let off: [f64; 6] = std::array::from_fn(|c| self.offset_sd[c] * normal(rng));
            let b = &self.train[si];
            let y = b.y.as_ref().expect("training blocks have targets");
            for ch in 0..f {
                for j in start..start + crop {
                    let v = b.x[j][ch] + if ch < 6 { off[ch] } else { 0.0 };
                    xb.push(((v - self.x_mean[ch]) / self.x_std[ch]) as f32);
                }
            }
            for c in 0..6 {
                for j in start..start + crop {
                    yb.push(self.norm_y(c, y[j][c] + off[c]));
                }
            }
        }
        let bsz = cfg.batch as i64;
        (
            Tensor::from_slice(&xb).view([bsz, f as i64, crop as i64]),
            Tensor::from_slice(&yb).view([bsz, 6, crop as i64]),
        )
    }

    /// The held-out power-ons whole, normalized: (1, F, N) and (1, 6, N) each.
    fn held_out(&self) -> Vec<(Tensor, Tensor)> {
        self.val
            .iter()
            .map(|b| {
                let y = b.y.as_ref().expect("validation blocks have targets");
                let yv: Vec<f32> = (0..6)
                    .flat_map(|c| y.iter().map(move |r| self.norm_y(c, r[c])))
                    .collect();
                (
                    features_tensor(b, &self.x_mean, &self.x_std),
                    Tensor::from_slice(&yv).view([1, 6, y.len() as i64]),
                )
            })
            .collect()
    }
}

impl SlowModel {
    /// Trains on `seqs` (their `temp_c` where the configuration uses the temperature).
    pub fn train(cfg: &SlowConfig, seqs: &[PairedSequence], progress: bool) -> Result<Self> {
        let t0 = std::time::Instant::now();
        let set = TrainSet::new(cfg, seqs)?;
        let f = set.features.len() as i64;
        tch::manual_seed(cfg.seed as i64);
        let mut vs = nn::VarStore::new(Device::Cpu);
        let net = SlowNet::new(&vs.root(), f, cfg);
        crate::net::init_weights(&vs, cfg.seed ^ 0x510_0000);
        let flat = FlatVars::new(&vs)?;
        let mut opt = AdamW::new(&flat, 1e-4);
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x5107_5107);
        let bar = crate::progress_bar(
            progress,
            cfg.steps as u64,
            "slow model {elapsed_precise} [{bar:30}] {pos}/{len} steps {msg}",
        );
        let (mut history, mut acc, mut acc_n) = (Vec::new(), 0.0, 0usize);
        let k = cfg.integral_blocks.min(set.crop) as i64;
        let val_t = set.held_out();
        let (mut val_history, mut best) = (Vec::new(), (0usize, f64::INFINITY));
        let mut best_vs = nn::VarStore::new(Device::Cpu);
        let _best_net = SlowNet::new(&best_vs.root(), f, cfg);
        for step in 0..cfg.steps {
            let (x, y) = set.batch(cfg, &mut rng);
            let loss = objective(&(net.forward(&x) - &y), k, cfg.lambda_integral);
            flat.zero_grad();
            loss.backward();
            flat.clip_grad_norm(1.0);
            opt.step(
                &flat,
                lr_at(
                    step as u64,
                    cfg.steps as u64,
                    cfg.lr,
                    (cfg.steps / 20) as u64,
                    0.05,
                ),
            );
            let l = loss.double_value(&[]);
            if !l.is_finite() {
                return Err(ModelError::Data(format!(
                    "slow model: loss is {l} at step {step}"
                )));
            }
            acc += l;
            acc_n += 1;
            if (step + 1) % 50 == 0 || step + 1 == cfg.steps {
                history.push((step + 1, acc / acc_n as f64));
                bar.set_message(format!("loss {:.4}", acc / acc_n as f64));
                (acc, acc_n) = (0.0, 0);
                if !val_t.is_empty() {
                    let v = tch::no_grad(|| {
                        val_t
                            .iter()
                            .map(|(x, y)| {
                                objective(&(net.forward(x) - y), k, cfg.lambda_integral).double_value(&[])
                            })
                            .sum::<f64>()
                            / val_t.len() as f64
                    });
                    val_history.push((step + 1, v));
                    if v < best.1 {
                        best = (step + 1, v);
                        best_vs.copy(&vs).map_err(|e| ModelError::Data(e.to_string()))?;
                    }
                }
            }
            bar.inc(1);
        }
        bar.finish_and_clear();
        if !val_t.is_empty() {
            vs.copy(&best_vs).map_err(|e| ModelError::Data(e.to_string()))?;
        }
        let meta = SlowMeta {
            format: FORMAT.into(),
            config: cfg.clone(),
            parameters: flat.trainable_count(),
            best_step: if val_t.is_empty() { cfg.steps } else { best.0 },
            features: set.features,
            block: set.block,
            dt: set.dt,
            x_mean: set.x_mean,
            x_std: set.x_std,
            y_mean: set.y_mean,
            y_std: set.y_std,
            offset_sd: set.offset_sd,
            train_sequences: set.train_names,
            val_sequences: set.val_names,
            history,
            val_history,
            seconds: t0.elapsed().as_secs_f64(),
        };
        Ok(SlowModel { meta, _vs: vs, net })
    }

    /// Writes `slow.json` and `slow.safetensors` into a run folder.
    pub fn save(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| ModelError::file(dir, e))?;
        let w = dir.join(SLOW_WEIGHTS);
        save_vars(&self._vs, &vimu_io::text::partial_path(&w)?)?;
        vimu_io::text::commit_partial(&w)?;
        let text = serde_json::to_string_pretty(&self.meta).unwrap_or_default();
        vimu_io::text::write_atomic(&dir.join(SLOW_META), text.as_bytes())?;
        Ok(())
    }

    /// The run folder's slow model, if it has one.
    pub fn load(dir: &Path) -> Result<Option<Self>> {
        let p = dir.join(SLOW_META);
        if !p.is_file() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&p).map_err(|e| ModelError::ckpt(&p, e))?;
        let meta: SlowMeta = serde_json::from_str(&text).map_err(|e| ModelError::ckpt(&p, e))?;
        if meta.format != FORMAT {
            return Err(ModelError::ckpt(
                &p,
                format!("format {:?}, expected {FORMAT:?}", meta.format),
            ));
        }
        let mut vs = nn::VarStore::new(Device::Cpu);
        let net = SlowNet::new(&vs.root(), meta.features.len() as i64, &meta.config);
        crate::checkpoint::load_vars(&mut vs, &dir.join(SLOW_WEIGHTS))?;
        Ok(Some(SlowModel { meta, _vs: vs, net }))
    }

    /// The slow error per block of a sequence (physical units).
    pub fn predict_blocks(&self, b: &Blocks) -> Vec<[f64; 6]> {
        let m = &self.meta;
        let n = b.x.len();
        let x = features_tensor(b, &m.x_mean, &m.x_std);
        let y = tch::no_grad(|| self.net.forward(&x));
        let v: Vec<f32> = y.flatten(0, -1).try_into().unwrap_or_default();
        (0..n)
            .map(|j| std::array::from_fn(|c| v[c * n + j] as f64 * m.y_std[c] + m.y_mean[c]))
            .collect()
    }

    /// Takes the slow estimate off `rows` (rates) in place: the low-cost signal the fast
    /// correction then sees.
    pub fn correct(
        &self,
        rows: &mut [[f64; 6]],
        temp: Option<&[f64]>,
        dt: f64,
    ) -> std::result::Result<(), String> {
        let e = self.estimate(rows, temp, dt)?;
        for (r, d) in rows.iter_mut().zip(&e) {
            for c in 0..6 {
                r[c] -= d[c];
            }
        }
        Ok(())
    }

    /// The slow error at every sample of `cond` (rates), from its blocks: linear between block
    /// centres (bidirectional), or each block's estimate from the end of that block on
    /// (causal; zero before the first block ends).
    pub fn estimate(
        &self,
        cond: &[[f64; 6]],
        temp: Option<&[f64]>,
        dt: f64,
    ) -> std::result::Result<Vec<[f64; 6]>, String> {
        let m = &self.meta;
        if (dt - m.dt).abs() > 1e-3 * m.dt {
            return Err(format!(
                "sample interval {dt} s, the slow model was trained at {} s",
                m.dt
            ));
        }
        let b = blocks(
            cond,
            None,
            temp,
            dt,
            m.block,
            m.config.temperature,
            m.config.causal,
        )?;
        let e = self.predict_blocks(&b);
        Ok(spread(&b.ranges, &e, cond.len(), m.config.causal))
    }
}

/// Block values onto samples (see [`SlowModel::estimate`]).
pub fn spread(ranges: &[(usize, usize)], e: &[[f64; 6]], n: usize, causal: bool) -> Vec<[f64; 6]> {
    let mut out = vec![[0.0; 6]; n];
    if causal {
        for (j, &(_, b)) in ranges.iter().enumerate() {
            let until = ranges.get(j + 1).map_or(n, |r| r.1);
            for row in out.iter_mut().take(until).skip(b) {
                *row = e[j];
            }
        }
        return out;
    }
    let centre: Vec<f64> = ranges.iter().map(|&(a, b)| 0.5 * (a + b - 1) as f64).collect();
    let mut j = 0;
    for (k, row) in out.iter_mut().enumerate() {
        let x = k as f64;
        while j + 2 < centre.len() && centre[j + 1] <= x {
            j += 1;
        }
        *row = if centre.len() < 2 || x <= centre[0] {
            e[0]
        } else if x >= centre[centre.len() - 1] {
            e[centre.len() - 1]
        } else {
            let w = (x - centre[j]) / (centre[j + 1] - centre[j]);
            std::array::from_fn(|c| e[j][c] + w * (e[j + 1][c] - e[j][c]))
        };
    }
    out
}
