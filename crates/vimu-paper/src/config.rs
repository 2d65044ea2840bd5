//! The paper run's configuration: one TOML file, with a quick and a full preset. Its
//! `[model]` tables are the model's own configuration (`vimu train --config`'s format).

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

use crate::PaperError;
use vimu_model::config::{Sampler, ScheduleKind};
use vimu_nav::pipeline::{Solver, VehicleConstraint};
use vimu_nav::{BiasMapping, SolveMode};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperConfig {
    /// One seed for the whole run; each stage derives its own from it (see the manifest).
    pub seed: u64,
    pub data: DataConfig,
    /// The training configuration (`vimu train --config`'s format; every key has a default).
    pub model: vimu_model::Config,
    pub generate: GenerateConfig,
    pub nav: NavConfig,
    #[serde(default)]
    pub finetune: Option<FinetuneConfig>,
    pub figures: FigureConfig,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataConfig {
    /// Suite name under scenarios/suites/ (or a path).
    pub suite: String,
    /// Every training and validation sequence shortened by this factor (1 = the paper's
    /// Table II durations).
    pub scale: f64,
    /// The test sequence shortened by this factor (default: `scale`). Both presets use 1: Table
    /// IV is scored on the whole Data09, as in the paper, however short the training set is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub test_scale: Option<f64>,
    /// Variants per suite entry (more training data).
    pub variants: usize,
    /// Multiplies the IMUs' thermal error coefficients (`vimu simulate --thermal-scale`);
    /// absent: the suite's own (0 in the shipped suite).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thermal_scale: Option<f64>,
}

impl DataConfig {
    /// The test split's scale.
    pub fn test_scale(&self) -> f64 {
        self.test_scale.unwrap_or(self.scale)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GenerateConfig {
    /// ddpm or ddim.
    pub sampler: Sampler,
    /// DDIM steps (ignored by ddpm).
    pub steps: usize,
    /// Samples averaged per window.
    pub samples: usize,
    /// `vimu generate --keep-lowcost`: keep the low-cost signal's averages over this many
    /// seconds (0 = off, the paper's model as it is).
    #[serde(default)]
    pub keep_lowcost_s: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NavConfig {
    /// Solvers of `vimu nav`: ins, ekf, ekf-rts, smoother.
    pub solvers: Vec<Solver>,
    /// batch or isam2.
    pub smoother_mode: SolveMode,
    /// Also navigate the raw low-cost IMU as a user who never calibrated its mounting and
    /// lever arm would (the filter is told the reference's): rows `lowcost-uncalibrated/...`.
    #[serde(default)]
    pub uncalibrated_lowcost: bool,
    /// Land-vehicle constraints of the solvers (`vimu nav --nhc/--zupt/--odometer`): any of
    /// nhc, zupt, odometer (not applied to the pure INS).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub constraints: Vec<VehicleConstraint>,
    /// `vimu nav --bias-model` (lumped or datasheet); absent: vimu nav's default (datasheet
    /// since the measurement in docs/nav.md; the studies of docs/paper.md before it ran lumped).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_model: Option<BiasMapping>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinetuneConfig {
    /// A second paired data set (a folder with train/ and optionally val/ sequences).
    pub data: PathBuf,
    pub epochs: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FigureConfig {
    /// Length of the Fig. 3 window, s (the paper shows 0.2 s).
    pub window_length: f64,
}

impl PaperConfig {
    /// On two CPU cores in a few minutes: every sequence at 5 % of its length, a small model.
    pub fn quick() -> Self {
        PaperConfig {
            seed: 1,
            data: DataConfig {
                suite: "smartpnt-like".into(),
                scale: 0.05,
                test_scale: Some(1.0),
                variants: 1,
                thermal_scale: None,
            },
            model: model(16, 30, 200),
            generate: GenerateConfig {
                sampler: Sampler::Ddim,
                steps: 20,
                samples: 1,
                keep_lowcost_s: 0.0,
            },
            nav: NavConfig {
                solvers: vec![Solver::Ekf, Solver::Smoother],
                smoother_mode: SolveMode::Batch,
                uncalibrated_lowcost: false,
                constraints: Vec::new(),
                bias_model: None,
            },
            finetune: None,
            figures: FigureConfig { window_length: 0.2 },
        }
    }

    /// The paper's data volumes (Table II durations) and model width.
    pub fn full() -> Self {
        PaperConfig {
            data: DataConfig {
                suite: "smartpnt-like".into(),
                scale: 1.0,
                test_scale: Some(1.0),
                variants: 1,
                thermal_scale: None,
            },
            model: model(64, 100, 200),
            generate: GenerateConfig {
                sampler: Sampler::Ddim,
                steps: 50,
                samples: 4,
                keep_lowcost_s: 0.0,
            },
            ..Self::quick()
        }
    }

    pub fn from_toml(text: &str, what: &str) -> Result<Self, PaperError> {
        let c: PaperConfig = toml::from_str(text).map_err(|e| PaperError::Format(format!("{what}: {e}")))?;
        c.check()
            .map_err(|e| PaperError::Format(format!("{what}: {e}")))?;
        Ok(c)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_default()
    }

    pub fn check(&self) -> Result<(), String> {
        if !(self.data.scale > 0.0 && self.data.scale <= 10.0) {
            return Err(format!("data.scale {} must be in (0, 10]", self.data.scale));
        }
        let ts = self.data.test_scale();
        if !(ts > 0.0 && ts <= 1.0) {
            return Err(format!("data.test_scale {ts} must be in (0, 1]"));
        }
        if self.data.variants == 0 {
            return Err("data.variants must be at least 1".into());
        }
        if let Some(f) = self.data.thermal_scale
            && !(f.is_finite() && (0.0..=100.0).contains(&f))
        {
            return Err(format!("data.thermal_scale {f} must be within [0, 100]"));
        }
        self.model.validate().map_err(|e| format!("[model]: {e}"))?;
        if !(self.generate.keep_lowcost_s >= 0.0 && self.generate.keep_lowcost_s.is_finite()) {
            return Err("generate.keep_lowcost_s must be >= 0".into());
        }
        if self.generate.steps == 0 || self.generate.samples == 0 {
            return Err("generate.steps and generate.samples must be at least 1".into());
        }
        if self.nav.solvers.is_empty() {
            return Err("nav.solvers is empty".into());
        }
        if self.figures.window_length.is_nan() || self.figures.window_length <= 0.0 {
            return Err("figures.window_length must be positive".into());
        }
        Ok(())
    }
}

/// The model configuration of the presets: the defaults with the Allan-scaled schedule,
/// windows of `window` samples every 50, and the given width and epochs.
fn model(channels: i64, epochs: usize, window: usize) -> vimu_model::Config {
    let mut m = vimu_model::Config::default();
    m.net.channels = channels;
    m.schedule.kind = ScheduleKind::AllanScaled;
    m.data.window = window;
    m.data.stride = 50;
    m.train.epochs = epochs;
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_round_trip_through_toml() {
        for c in [PaperConfig::quick(), PaperConfig::full()] {
            c.check().unwrap();
            assert_eq!(PaperConfig::from_toml(&c.to_toml(), "preset").unwrap(), c);
            // The preset's model is what its [model] tables say with every other key at its
            // default, as `vimu train --config` reads them.
            let text = format!(
                "[net]\nchannels = {}\n[schedule]\nkind = \"allan_scaled\"\n[data]\nwindow = 200\nstride = 50\n[train]\nepochs = {}\n",
                c.model.net.channels, c.model.train.epochs
            );
            assert_eq!(vimu_model::Config::from_toml(&text).unwrap(), c.model);
        }
        assert_eq!(PaperConfig::full().data.scale, 1.0);
    }

    #[test]
    fn bad_files_name_the_key() {
        let text = PaperConfig::quick()
            .to_toml()
            .replace("solvers = [\n    \"ekf\",", "solvers = [\n    \"kalman\",");
        let err = PaperConfig::from_toml(&text, "my.toml").unwrap_err().to_string();
        assert!(
            err.contains("my.toml") && err.contains("\"kalman\": use ins, ekf, ekf-rts or smoother"),
            "{err}"
        );
        let mut c = PaperConfig::quick();
        c.nav.constraints = vec![VehicleConstraint::Nhc, VehicleConstraint::Odometer];
        assert_eq!(PaperConfig::from_toml(&c.to_toml(), "ok.toml").unwrap(), c);
        let text = c.to_toml().replace("\"odometer\"", "\"wheels\"");
        let err = PaperConfig::from_toml(&text, "my.toml").unwrap_err().to_string();
        assert!(err.contains("constraints") && err.contains("wheels"), "{err}");
        let err = PaperConfig::from_toml("seed = 1\nbogus = 2\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("x.toml"), "{err}");
    }
}
