//! Run configuration (TOML): network, schedule, losses, data, training and sampling.
//!
//! Every key has a default that works, so an empty file is a valid configuration. The
//! resolved configuration is stored in every checkpoint.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{ModelError, Result};

/// What a run trains and what `generate` then does.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The conditional DDPM of the paper.
    #[default]
    Diffusion,
    /// The same backbone trained to output the reference directly (x_t = 0, t = 0).
    Deterministic,
    /// Per-axis centred moving average whose width minimizes the training RMSE.
    Lowpass,
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "diffusion" => Ok(Method::Diffusion),
            "deterministic" => Ok(Method::Deterministic),
            "lowpass" => Ok(Method::Lowpass),
            _ => Err(format!("method {s:?}: use diffusion, deterministic or lowpass")),
        }
    }
}

/// What the diffusion network outputs at step t.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Prediction {
    /// The noise ε (the paper's Eq. 7, L_simple = ‖ε − ε̂‖²).
    Eps,
    /// The clean window x₀ (L_simple = ‖x₀ − x̂₀‖²); ε̂ follows from x_t and x̂₀. At high t
    /// the network then learns E[x₀ | c], the deterministic regressor, so a sample cannot be
    /// worse than it for lack of precision at low t, where ε̂ must otherwise be exact to
    /// 1/√(1 − ᾱ_t) (≈ 30 at t = 0) times x₀'s tolerance.
    #[default]
    X0,
}

/// The network (Section III-C-1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NetConfig {
    /// What the diffusion network outputs.
    pub predicts: Prediction,
    /// Base width C: encoder widths C, 2C, 2C; step embedding C then 2C.
    pub channels: i64,
    /// Attention heads of the bottleneck (must divide 2C).
    pub heads: i64,
    /// Transformer blocks in the bottleneck.
    pub depth: i64,
    /// Kernel of the convolutions (odd).
    pub kernel: i64,
}

impl Default for NetConfig {
    fn default() -> Self {
        NetConfig {
            predicts: Prediction::X0,
            channels: 32,
            heads: 4,
            depth: 1,
            kernel: 5,
        }
    }
}

/// Which forward-process schedule.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScheduleKind {
    /// β linear from β_min to β_max (Ho et al.).
    #[default]
    Linear,
    /// Cosine ᾱ (Nichol & Dhariwal).
    Cosine,
    /// The paper's Eq. (8)-(9), per axis, as written.
    Allan,
    /// The per-axis variant: the linear schedule's log-SNR shifted by each axis's noise level
    /// relative to its signal (see docs/model.md).
    AllanScaled,
}

/// The noise schedule (Section III-C-2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScheduleConfig {
    pub kind: ScheduleKind,
    /// Diffusion steps T.
    pub steps: usize,
    pub beta_min: f64,
    pub beta_max: f64,
    /// Sensor profile (vimu-allan TOML) of the low-cost IMU: σ_white and σ_rw per axis for
    /// `allan` / `allan_scaled`. Relative paths are taken from the working folder.
    pub profile: Option<PathBuf>,
    /// Effective time range of Eq. (8).
    pub t_range: [f64; 2],
    /// `allan_scaled`: largest factor by which an axis's noise level may move its SNR.
    pub max_ratio: f64,
}

impl Default for ScheduleConfig {
    fn default() -> Self {
        ScheduleConfig {
            kind: ScheduleKind::Linear,
            steps: 1000,
            beta_min: 1e-4,
            beta_max: 0.02,
            profile: None,
            t_range: [0.1, 10.0],
            max_ratio: 10.0,
        }
    }
}

/// Physics losses (Eq. 11-14).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LossConfig {
    /// λ1 of the bias smoothness loss (physical units: rad/s and m/s² per sample).
    pub lambda_smooth: f64,
    /// λ2 of the gyro integral consistency loss (rad).
    pub lambda_integral: f64,
    /// Physics losses are on for epochs > this (epochs count from 1).
    pub warmup_epochs: usize,
    /// Weight of the low-frequency error term: the squared mean of x̂₀ − x₀ over blocks of
    /// `lowfreq_block` samples, times the block length, so that for a white error it equals
    /// the MSE. L_simple weighs each frequency alike, and the band a navigation filter
    /// integrates holds few of a window's frequencies; this term weighs it as much as all of
    /// them together. On from the first epoch (its minimizer is the MSE's). 0 switches it off.
    pub lambda_lowfreq: f64,
    /// Block length of the low-frequency term, samples.
    pub lowfreq_block: usize,
    /// Divide each physics term by its value on the training data (L_smooth by that of the
    /// true low-cost error, L_integral by that of the raw low-cost signal), so that λ = 1
    /// weighs it like L_simple whatever the sensor's units and noise level. Off: the terms in
    /// physical units (rad/s, m/s², rad) as Eq. (12)-(13) write them.
    pub normalize: bool,
}

impl Default for LossConfig {
    fn default() -> Self {
        LossConfig {
            lambda_smooth: 1.0,
            lambda_integral: 1.0,
            warmup_epochs: 10,
            lambda_lowfreq: 0.0,
            lowfreq_block: 50,
            normalize: false,
        }
    }
}

/// What the network generates (x₀ of the diffusion, the output of the deterministic baseline).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    /// The residual reference − low-cost, normalized by its own statistics; the virtual IMU is
    /// the low-cost signal plus the generated residual. The same model p(reference | c)
    /// reparameterized: x₀ is then sensor error, not motion, so generation errors are on the
    /// scale of that error instead of the scale of the motion.
    #[default]
    Residual,
    /// The reference signal itself, normalized by its statistics (the paper's literal x₀).
    Reference,
}

/// Where the target IMU is seen from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Geometry {
    /// The reference moved into the low-cost IMU's axes and site (rigid body), so the pair
    /// differs by sensor error only and the virtual IMU drops into a filter configured for the
    /// raw file.
    #[default]
    Lowcost,
    /// The reference as recorded, in its own axes and at its own site (the paper's x₀): the
    /// model must also learn the fixed rotation and lever-arm terms between the two IMUs, and
    /// the virtual IMU is navigated with the reference's mounting and lever arm.
    AsRecorded,
}

impl std::str::FromStr for Geometry {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "lowcost" => Ok(Geometry::Lowcost),
            "as_recorded" | "as-recorded" => Ok(Geometry::AsRecorded),
            _ => Err(format!("geometry {s:?}: use lowcost or as_recorded")),
        }
    }
}

/// Windows and augmentation (Section IV-A).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DataConfig {
    /// What x₀ is.
    pub target: Target,
    /// Where the target is seen from.
    pub geometry: Geometry,
    /// Window length L (samples).
    pub window: usize,
    /// Training stride (samples).
    pub stride: usize,
    /// Add the random initial bias offset b0 to the condition.
    pub bias_offset: bool,
}

impl Default for DataConfig {
    fn default() -> Self {
        DataConfig {
            target: Target::Residual,
            geometry: Geometry::Lowcost,
            window: 200,
            stride: 50,
            bias_offset: true,
        }
    }
}

/// Optimization.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    pub epochs: usize,
    pub batch: usize,
    /// Peak learning rate of AdamW.
    pub lr: f64,
    pub weight_decay: f64,
    /// Linear warm-up, optimizer steps; cosine decay to `lr_min_frac`·lr afterwards.
    pub warmup_steps: usize,
    pub lr_min_frac: f64,
    /// Global gradient-norm clip.
    pub grad_clip: f64,
    /// EMA decay of the weights (ramped up as min(decay, (1+n)/(10+n))).
    pub ema_decay: f64,
    pub seed: u64,
    /// Intra-op CPU threads of libtorch.
    pub threads: i32,
    /// Optional cap on windows per epoch (random subset each epoch); 0 = all.
    pub max_windows_per_epoch: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            epochs: 30,
            batch: 32,
            lr: 2e-3,
            weight_decay: 1e-4,
            warmup_steps: 100,
            lr_min_frac: 0.05,
            grad_clip: 1.0,
            ema_decay: 0.999,
            seed: 0,
            threads: 2,
            max_windows_per_epoch: 0,
        }
    }
}

/// Which reverse process.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampler {
    /// Ancestral sampling over all T steps.
    Ddpm,
    /// Deterministic DDIM (η = 0) on `steps` evenly spaced steps.
    #[default]
    Ddim,
}

impl std::str::FromStr for Sampler {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "ddpm" => Ok(Sampler::Ddpm),
            "ddim" => Ok(Sampler::Ddim),
            _ => Err(format!("sampler {s:?}: use ddpm or ddim")),
        }
    }
}

/// Generation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SampleConfig {
    pub sampler: Sampler,
    /// DDIM steps.
    pub steps: usize,
    /// Samples S averaged per window.
    pub samples: usize,
    /// Overlap of consecutive windows (samples); raised-cosine cross-fade over it.
    pub overlap: usize,
    /// Windows per forward pass.
    pub batch: usize,
    pub seed: u64,
    /// Use the EMA weights.
    pub use_ema: bool,
    /// Clamp of x̂₀ during sampling, normalized units (the data have unit variance).
    pub clip: f64,
    /// Keep the low-cost signal's own averages over this many seconds: the generated
    /// correction (virtual − low-cost) loses its centred moving average of this width. A model
    /// that sees one window cannot know offsets that last much longer than the window, and the
    /// small ones it makes up anyway are what a navigation filter integrates. 0 = off.
    pub keep_lowcost_s: f64,
    /// Apply the run's slow-error model where it has one.
    pub slow: bool,
    /// Apply the fast correction (the diffusion model, or the baseline the run trained);
    /// off: the virtual IMU is the low-cost one minus the slow estimate only.
    pub fast: bool,
}

impl Default for SampleConfig {
    fn default() -> Self {
        SampleConfig {
            sampler: Sampler::Ddim,
            steps: 50,
            samples: 1,
            overlap: 100,
            batch: 64,
            seed: 0,
            use_ema: true,
            clip: 6.0,
            keep_lowcost_s: 0.0,
            slow: true,
            fast: true,
        }
    }
}

/// A whole run configuration.
/// The sequence-level slow-error model (the `slow` module): block means of the low-cost IMU,
/// its temperature and the temperature's rate in, the slow error (low-cost minus reference,
/// block means) out, over minutes of context.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SlowConfig {
    /// `vimu train` trains it first (the diffusion model then learns what is left of the
    /// corrected low-cost signal) and `vimu generate` applies it.
    pub enabled: bool,
    /// Block length, s.
    pub block_s: f64,
    /// Width of the temporal convolution network.
    pub hidden: i64,
    /// Dilated layers (dilations 1, 2, 4, ...): with kernel 3 the context is
    /// 2^(layers+1) − 1 blocks.
    pub layers: usize,
    /// Causal (real time: each block sees only the past, the correction applied from the end
    /// of its block) instead of bidirectional (post-processing).
    pub causal: bool,
    /// The unit's temperature and its rate are inputs (needs `temp_c` in the low-cost file).
    pub temperature: bool,
    /// Training crops, blocks.
    pub crop_blocks: usize,
    pub batch: usize,
    pub steps: usize,
    pub lr: f64,
    /// Weight of the integration term: the error's means over `integral_blocks` (the
    /// attitude and velocity increments over that span, divided by it).
    pub lambda_integral: f64,
    pub integral_blocks: usize,
    /// Per crop, a random constant offset (per channel, this many times the spread of the
    /// training sequences' mean errors) added to the low-cost means and to the error: new
    /// power-ons of the unit, as the b₀ offset of the diffusion model. Off by default: the
    /// spread of the sequences' means also holds their thermal differences, and on the
    /// synthetic power-ons of `tests/slow.rs` the offsets raised the held-out residual from
    /// 6-15 % to 10-25 % per channel.
    pub offset_augment: f64,
    /// Every this many-th training sequence (the 5th, 10th, ...) is held out, and the weights
    /// kept are those of the step with the lowest loss on them: a power-on's temperature
    /// history is a fingerprint, and past that step the network learns the training
    /// power-ons' own random wander. 0: no hold-out, the last step's weights.
    pub val_every: usize,
    pub seed: u64,
}

impl Default for SlowConfig {
    fn default() -> Self {
        SlowConfig {
            enabled: false,
            block_s: 1.0,
            hidden: 32,
            layers: 7,
            causal: false,
            temperature: true,
            crop_blocks: 600,
            batch: 8,
            steps: 1500,
            lr: 2e-3,
            lambda_integral: 1.0,
            integral_blocks: 10,
            offset_augment: 0.0,
            val_every: 5,
            seed: 0,
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    pub method: Method,
    pub net: NetConfig,
    pub schedule: ScheduleConfig,
    pub loss: LossConfig,
    pub data: DataConfig,
    pub train: TrainConfig,
    pub sample: SampleConfig,
    pub slow: SlowConfig,
}

impl Config {
    pub fn from_toml(text: &str) -> Result<Self> {
        let c: Config = toml::from_str(text).map_err(|e| ModelError::Config(e.to_string()))?;
        c.validate()?;
        Ok(c)
    }

    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::file(path, e))?;
        Config::from_toml(&text).map_err(|e| ModelError::file(path, e))
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_default()
    }

    /// Every problem, at once.
    pub fn validate(&self) -> Result<()> {
        let mut bad = Vec::new();
        let n = &self.net;
        if n.channels < 2 || n.channels % 2 != 0 {
            bad.push(format!("net.channels {} must be even and >= 2", n.channels));
        }
        if n.heads < 1 || (2 * n.channels) % n.heads.max(1) != 0 {
            bad.push(format!(
                "net.heads {} must divide 2*channels = {}",
                n.heads,
                2 * n.channels
            ));
        }
        if n.depth < 0 {
            bad.push("net.depth must be >= 0".into());
        }
        if n.kernel < 1 || n.kernel % 2 == 0 {
            bad.push(format!("net.kernel {} must be odd", n.kernel));
        }
        let s = &self.schedule;
        if s.steps < 2 {
            bad.push("schedule.steps must be >= 2".into());
        }
        if !(s.beta_min > 0.0 && s.beta_min < s.beta_max && s.beta_max < 1.0) {
            bad.push(format!(
                "schedule: need 0 < beta_min ({}) < beta_max ({}) < 1",
                s.beta_min, s.beta_max
            ));
        }
        if !(s.t_range[0].is_finite() && s.t_range[0] < s.t_range[1] && s.t_range[1].is_finite()) {
            bad.push("schedule.t_range must be increasing".into());
        }
        if s.max_ratio.is_nan() || s.max_ratio < 1.0 {
            bad.push("schedule.max_ratio must be >= 1".into());
        }
        let l = &self.loss;
        if l.lowfreq_block == 0 {
            bad.push("loss.lowfreq_block must be >= 1".into());
        }
        if !(l.lambda_smooth >= 0.0 && l.lambda_integral >= 0.0 && l.lambda_lowfreq >= 0.0) {
            bad.push("loss lambdas must be >= 0".into());
        }
        let d = &self.data;
        if d.window < 8 {
            bad.push("data.window must be >= 8".into());
        }
        if d.stride == 0 {
            bad.push("data.stride must be >= 1".into());
        }
        let t = &self.train;
        if t.batch == 0 {
            bad.push("train.batch must be >= 1".into());
        }
        if !(t.lr > 0.0 && t.lr.is_finite()) {
            bad.push("train.lr must be > 0".into());
        }
        if !(0.0..1.0).contains(&t.ema_decay) {
            bad.push("train.ema_decay must be in [0, 1)".into());
        }
        if t.grad_clip.is_nan() || t.grad_clip <= 0.0 {
            bad.push("train.grad_clip must be > 0".into());
        }
        if !(0.0..=1.0).contains(&t.lr_min_frac) {
            bad.push("train.lr_min_frac must be in [0, 1]".into());
        }
        if t.threads < 1 {
            bad.push("train.threads must be >= 1".into());
        }
        let p = &self.sample;
        if p.samples == 0 || p.batch == 0 {
            bad.push("sample.samples and sample.batch must be >= 1".into());
        }
        if p.steps == 0 || p.steps > s.steps {
            bad.push(format!("sample.steps must be in 1..={}", s.steps));
        }
        if !(p.keep_lowcost_s >= 0.0 && p.keep_lowcost_s.is_finite()) {
            bad.push("sample.keep_lowcost_s must be >= 0".into());
        }
        if p.clip.is_nan() || p.clip <= 0.0 {
            bad.push("sample.clip must be > 0".into());
        }
        if p.overlap >= d.window {
            bad.push("sample.overlap must be smaller than data.window".into());
        }
        let w = &self.slow;
        if !(w.block_s.is_finite() && w.block_s > 0.0) {
            bad.push("slow.block_s must be > 0".into());
        }
        if w.hidden < 1 || w.layers == 0 || w.layers > 12 {
            bad.push("slow.hidden must be >= 1 and slow.layers in 1..=12".into());
        }
        if w.crop_blocks < 8 || w.batch == 0 || w.steps == 0 || w.integral_blocks == 0 {
            bad.push("slow: crop_blocks >= 8, batch, steps and integral_blocks >= 1".into());
        }
        if !(w.lr > 0.0 && w.lr.is_finite() && w.lambda_integral >= 0.0 && w.offset_augment >= 0.0) {
            bad.push("slow: lr > 0, lambda_integral >= 0, offset_augment >= 0".into());
        }
        if bad.is_empty() {
            Ok(())
        } else {
            Err(ModelError::Config(bad.join("; ")))
        }
    }
}

#[cfg(feature = "torch")]
/// `cpu`, `cuda` (an error where no CUDA device is usable) or `auto` (CUDA where available).
/// `cuda` and `auto` first load libtorch's CUDA backend ([`crate::cuda::load`]).
pub fn parse_device(s: &str) -> Result<tch::Device> {
    match s {
        "cpu" => Ok(tch::Device::Cpu),
        "auto" => {
            let _ = crate::cuda::load();
            Ok(tch::Device::cuda_if_available())
        }
        "cuda" => {
            crate::cuda::load().map_err(|why| {
                ModelError::Config(format!(
                    "--device cuda: libtorch's CUDA backend is not usable: {why} (see README, On a GPU machine)"
                ))
            })?;
            if tch::Cuda::is_available() {
                Ok(tch::Device::Cuda(0))
            } else {
                Err(ModelError::Config(
                    "--device cuda: libtorch's CUDA backend loaded but sees no CUDA device (driver, or CUDA_VISIBLE_DEVICES)"
                        .into(),
                ))
            }
        }
        _ => Err(ModelError::Config(format!("device {s:?}: use cpu, cuda or auto"))),
    }
}
