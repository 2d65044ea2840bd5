//! How much of the study to run.

use serde::{Deserialize, Serialize};

/// How much of the study to run.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct StudyOptions {
    /// Window lengths of the open-loop strapdown, s.
    pub lengths_s: Vec<f64>,
    /// A window starts every this many seconds.
    pub every_s: f64,
    /// Train the deterministic network and the diffusion model in every fold.
    pub learned: bool,
    /// Seeds of the learned models (the spread over them is reported as a spread).
    pub seeds: Vec<u64>,
    pub epochs: usize,
    pub channels: i64,
    /// Training windows per epoch at most (0: all).
    pub max_windows_per_epoch: usize,
    /// DDIM steps of the diffusion model's sampler.
    pub ddim_steps: usize,
    /// A trained run (`vimu train`, or `vimu paper`'s RUN/model) to fine-tune in every fold
    /// beside training from scratch: the paper's route, pre-trained on simulated pairs.
    pub pretrained: Option<std::path::PathBuf>,
}

impl Default for StudyOptions {
    fn default() -> Self {
        StudyOptions {
            lengths_s: vec![1.0, 5.0, 10.0, 30.0],
            every_s: 1.0,
            learned: true,
            seeds: vec![1, 2, 3],
            epochs: 30,
            channels: 32,
            max_windows_per_epoch: 0,
            ddim_steps: 20,
            pretrained: None,
        }
    }
}

impl StudyOptions {
    /// On two CPU cores in a few minutes per data set: a small network, one seed, windows
    /// every 2 s.
    pub fn quick() -> Self {
        StudyOptions {
            every_s: 2.0,
            seeds: vec![1],
            epochs: 20,
            channels: 16,
            ddim_steps: 10,
            ..Self::default()
        }
    }
}
