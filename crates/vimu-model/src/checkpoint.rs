//! Run folders: `checkpoint.json` (readable: configuration, normalization, σ_b0, schedule,
//! training state with RNG state, epoch history) plus safetensors weight files:
//! `model.safetensors` (raw weights), `ema.safetensors` (EMA weights, used for generation)
//! and `optim.safetensors` (AdamW moments and step). Every file is written to a temporary
//! name and renamed; `checkpoint.json` goes last and names the optimizer step the weight
//! files belong to, so an interrupted save never leaves a mixed checkpoint that loads.

use std::path::Path;

use vimu_io::text::{commit_partial, partial_path};

use serde::{Deserialize, Serialize};
use tch::nn::VarStore;

use crate::config::Config;
use crate::data::Normalization;
use crate::error::{ModelError, Result};
use crate::optim::{AdamW, save_vars};
use crate::schedule::ScheduleParams;

pub const FORMAT: &str = "vimu-model checkpoint 2";
pub const META: &str = "checkpoint.json";
pub const MODEL: &str = "model.safetensors";
pub const EMA: &str = "ema.safetensors";
pub const OPTIM: &str = "optim.safetensors";

/// The state of a ChaCha8 generator: seed and position in its stream.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RngState {
    pub seed: u64,
    /// Word position (u128) as a decimal string: JSON numbers cannot hold it exactly.
    pub word_pos: String,
}

impl RngState {
    pub fn of(seed: u64, rng: &rand_chacha::ChaCha8Rng) -> Self {
        RngState {
            seed,
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    pub fn restore(&self) -> Result<rand_chacha::ChaCha8Rng> {
        use rand::SeedableRng;
        let wp: u128 = self
            .word_pos
            .parse()
            .map_err(|_| ModelError::Data(format!("bad RNG word position {:?}", self.word_pos)))?;
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed);
        r.set_word_pos(wp);
        Ok(r)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochRecord {
    pub epoch: usize,
    /// Mean total loss over the epoch's batches.
    pub loss: f64,
    pub simple: f64,
    pub smooth: f64,
    pub integral: f64,
    #[serde(default)]
    pub lowfreq: f64,
    pub val: Option<f64>,
    pub lr: f64,
    pub seconds: f64,
    pub windows_per_s: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Epochs completed.
    pub epoch: usize,
    /// Optimizer steps taken.
    pub step: u64,
    pub rng: RngState,
    pub history: Vec<EpochRecord>,
}

/// `checkpoint.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    pub format: String,
    pub config: Config,
    pub norm: Normalization,
    /// Statistics of reference − low-cost when x₀ is the residual (`data.target = "residual"`).
    pub residual_norm: Option<Normalization>,
    /// L_smooth of the true low-cost error and L_integral of the raw low-cost signal on the
    /// training windows (physical units): the divisors of `loss.normalize`.
    pub physics_scale: [f64; 2],
    /// σ_b0 per axis, physical units.
    pub sigma_b0: [f64; 6],
    pub schedule: ScheduleParams,
    /// Sample interval of the training data, s.
    pub dt: f64,
    /// Low-pass baseline: moving-average width per axis (samples).
    pub lowpass_widths: Option<[usize; 6]>,
    pub parameters: i64,
    pub train_sequences: Vec<String>,
    pub val_sequences: Vec<String>,
    pub state: TrainState,
}

impl Checkpoint {
    pub fn read(dir: &Path) -> Result<Self> {
        let p = dir.join(META);
        let text = std::fs::read_to_string(&p).map_err(|e| ModelError::ckpt(&p, e))?;
        let c: Checkpoint = serde_json::from_str(&text).map_err(|e| ModelError::ckpt(&p, e))?;
        if c.format != FORMAT {
            return Err(ModelError::ckpt(
                &p,
                format!("format {:?}, expected {FORMAT:?}", c.format),
            ));
        }
        c.config.validate().map_err(|e| ModelError::ckpt(&p, e))?;
        Ok(c)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Writes the weight files that are given, then `checkpoint.json`.
    pub fn write(
        &self,
        dir: &Path,
        model: Option<&VarStore>,
        ema: Option<&VarStore>,
        opt: Option<&AdamW>,
    ) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| ModelError::file(dir, e))?;
        let mut done = Vec::new();
        for (vs, name) in [(model, MODEL), (ema, EMA)] {
            if let Some(vs) = vs {
                let p = dir.join(name);
                save_vars(vs, &partial_path(&p)?)?;
                done.push(p);
            }
        }
        if let Some(o) = opt {
            let p = dir.join(OPTIM);
            o.save(&partial_path(&p)?)?;
            done.push(p);
        }
        // Renamed only when all are written, so that the three files always belong together.
        for p in &done {
            commit_partial(p)?;
        }
        vimu_io::text::write_atomic(&dir.join(META), self.to_json().as_bytes())?;
        Ok(())
    }
}

/// Loads a weight file into a var store (every variable must be present).
pub fn load_vars(vs: &mut VarStore, path: &Path) -> Result<()> {
    vs.load(path).map_err(|e| ModelError::ckpt(path, e))
}
