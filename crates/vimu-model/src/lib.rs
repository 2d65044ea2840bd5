//! The conditional diffusion model of vimu (tch/libtorch): virtual high-grade IMU data from
//! low-cost IMU data (Lv, Zhu and Zhang, Section III-C).
//!
//! * [`config`]: the run configuration (TOML) and its defaults.
//! * [`schedule`]: linear, cosine, the paper's Allan schedule (Eq. 8-9, which reduces to the
//!   linear one) and the per-axis `allan_scaled` variant.
//! * [`net`]: the U-Net with the Transformer bottleneck.
//! * [`data`]: paired sequences (vimu-io layout), windows, normalization, σ_b0.
//! * [`windows`]: the training windows and the normalization as tensors.
//! * [`train`]: training (diffusion, deterministic baseline, low-pass fit), resume, fine-tune.
//! * [`optim`]: AdamW, clipping, LR schedule, EMA (checkpointable).
//! * [`checkpoint`]: the run folder format.
//! * [`sample`]: DDPM / DDIM sampling, mean of S samples, streaming cross-faded stitching.
//! * [`lowpass`]: the low-pass baseline.
//! * [`slow`]: the sequence-level slow-error model (block means over minutes of context).
//! * [`eval`]: RMSE table, window and Allan plots.
//! * [`conv_probe`]: the native-stack smoke check used by `vimu demo`.
//! * [`cuda`]: loads libtorch's CUDA backend at run time (GPU nodes).
//!
//! Everything that needs libtorch is behind the `torch` feature (on by default); without it
//! the configuration, schedules, paired data, low-pass baseline and evaluation build alone.
//!
//! See `docs/model.md`.

// Per-axis numerical loops index several arrays by the same axis; iterator chains would hide
// that they run over the same six channels.
#![allow(clippy::needless_range_loop)]

#[cfg(feature = "torch")]
pub mod checkpoint;
pub mod config;
#[cfg(feature = "torch")]
pub mod conv_probe;
#[cfg(feature = "torch")]
pub mod cuda;
pub mod data;
pub mod error;
pub mod eval;
pub mod lowpass;
#[cfg(feature = "torch")]
pub mod net;
#[cfg(feature = "torch")]
pub mod optim;
#[cfg(feature = "torch")]
pub mod sample;
pub mod schedule;
#[cfg(feature = "torch")]
pub mod slow;
pub mod synthetic;
#[cfg(feature = "torch")]
pub mod train;
#[cfg(feature = "torch")]
pub mod windows;

#[cfg(feature = "torch")]
pub use checkpoint::Checkpoint;
pub use config::{Config, Method, SampleConfig, Sampler, ScheduleKind, SlowConfig};
pub use error::{ModelError, Result};
#[cfg(feature = "torch")]
pub use sample::{GenerateSummary, Generator, generate};
pub use schedule::Schedule;
#[cfg(feature = "torch")]
pub use train::{TrainData, TrainOptions, TrainSummary, train};

/// Intra-op CPU threads of libtorch.
#[cfg(feature = "torch")]
pub fn set_threads(n: i32) {
    tch::set_num_threads(n);
}

/// A progress bar with `template`, or a hidden one when `show` is false.
#[cfg(feature = "torch")]
pub(crate) fn progress_bar(show: bool, len: u64, template: &str) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(len);
    b.set_style(
        indicatif::ProgressStyle::with_template(template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b
}
