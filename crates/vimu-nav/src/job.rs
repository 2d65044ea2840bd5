//! One navigation run from typed settings, as `vimu nav` and the paper runner both start it:
//! the scenario of a sequence or a recording, the filter's stochastic model, the heading
//! offset where the recording asks for it estimated, the run, and its output folder.

use std::path::{Path, PathBuf};

use vimu_io::ImuRole;

use crate::pipeline::{
    ImuChoice, InitMode, RunSpec, RunSummary, Scenario, Solver, VehicleOptions, load_profile,
    scenario_from_sequence_as, write_outputs,
};
use crate::recording::{HeadingOffsetSetting, RecordingConfig, scenario_from_files};
use crate::stream::SequenceStream;
use crate::{BiasMapping, EarthHandling, ImuStochastic, InputConfig, NavError, SolveMode};

/// Where the data come from.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// A sequence folder: one of its IMUs (or a drop-in file), optionally with the filter told
    /// another IMU entry's mounting and lever arm (`geometry`, see
    /// [`scenario_from_sequence_as`]).
    Sequence {
        dir: PathBuf,
        imu: ImuChoice,
        geometry: Option<ImuRole>,
    },
    /// A recording: IMU and GNSS files with their configuration (`config`, read from the file
    /// `config_path`), optionally a reference solution.
    Recording {
        imu: PathBuf,
        gnss: PathBuf,
        truth: Option<PathBuf>,
        config: Box<RecordingConfig>,
        config_path: PathBuf,
    },
}

/// The filter's stochastic IMU model.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelChoice {
    /// A sensor profile by name (`lowcost`, `reference`, a file of the profiles folder) or path.
    Profile { name: String, mapping: BiasMapping },
    /// The noise of the recording's configuration.
    Config,
    /// The recording configuration's noise where it gives one, else the `lowcost` profile
    /// with `mapping` (the default mapping where none is given; a mapping beside the
    /// configuration's noise is an error).
    Default { mapping: Option<BiasMapping> },
}

/// Everything about one run.
#[derive(Clone, Debug, PartialEq)]
pub struct NavJob {
    pub source: Source,
    pub model: ModelChoice,
    pub solver: Solver,
    /// None: from the truth where there is truth, else from GNSS.
    pub init: Option<InitMode>,
    /// `(every, length)` of GNSS outages, s.
    pub outage: Option<(f64, f64)>,
    pub gnss_velocity: bool,
    pub smoother_mode: SolveMode,
    pub earth: EarthHandling,
    pub vehicle: VehicleOptions,
    pub input: InputConfig,
    /// The folder of the named sensor profiles.
    pub profiles: PathBuf,
}

/// What a job did: the run's settings and what it found.
pub struct JobOutcome {
    pub spec: RunSpec,
    pub summary: RunSummary,
}

impl NavJob {
    /// A sequence's IMU with the defaults of `vimu nav`.
    pub fn sequence(dir: &Path, imu: ImuChoice, solver: Solver, profiles: &Path) -> Self {
        NavJob {
            source: Source::Sequence {
                dir: dir.to_path_buf(),
                imu,
                geometry: None,
            },
            model: ModelChoice::Default { mapping: None },
            solver,
            init: None,
            outage: None,
            gnss_velocity: false,
            smoother_mode: SolveMode::Batch,
            earth: EarthHandling::Compensated,
            vehicle: VehicleOptions::default(),
            input: InputConfig {
                max_imu_gap_s: 0.1,
                default_gnss_std_m: None,
            },
            profiles: profiles.to_path_buf(),
        }
    }

    /// Runs the job and writes its outputs into `out`; `command` is what `run.json` records
    /// as the command that started it. Repairs and the heading estimate are reported on
    /// standard error as they happen.
    pub fn run(&self, out: &Path, command: &str) -> Result<JobOutcome, NavError> {
        if let Source::Sequence { dir, imu, geometry } = &self.source
            && crate::stream::streams(self.solver)
        {
            // A sequence's EKF or INS never needs the whole sequence in memory.
            let seq = SequenceStream::open_default(dir, imu, *geometry, &self.input)?;
            for r in &seq.repairs {
                eprintln!("repaired: {r}");
            }
            let (model, model_name) = self.filter_model(None)?;
            let spec = self.spec(model, seq.has_truth());
            let manifest = self.manifest(command, &spec, &model_name, None);
            let summary = seq.run(&spec, out, &manifest)?;
            return Ok(JobOutcome { spec, summary });
        }
        let (mut scn, heading) = self.scenario()?;
        for r in &scn.repairs {
            eprintln!("repaired: {r}");
        }
        let (model, model_name) = self.filter_model(scn.model)?;
        let heading_note = match heading {
            HeadingOffsetSetting::Given(d) => (d != 0.0).then(|| format!("given {d} deg")),
            HeadingOffsetSetting::Estimate => {
                let note;
                (scn, note) = estimate_heading(scn, model, self.gnss_velocity)?;
                eprintln!("heading offset: {note}");
                Some(note)
            }
        };
        let spec = self.spec(model, scn.truth.is_some());
        let result = crate::pipeline::run(&scn, &spec)?;
        let manifest = self.manifest(command, &spec, &model_name, heading_note);
        let summary = write_outputs(out, &scn, &result, &manifest)?;
        Ok(JobOutcome { spec, summary })
    }

    /// The run's settings; the start from the truth where there is truth, else from GNSS,
    /// unless told.
    fn spec(&self, model: ImuStochastic, has_truth: bool) -> RunSpec {
        let init = self.init.unwrap_or(if has_truth {
            InitMode::Truth
        } else {
            InitMode::Gnss
        });
        RunSpec {
            solver: self.solver,
            model,
            init,
            outage: self.outage,
            use_gnss_velocity: self.gnss_velocity,
            smoother_mode: self.smoother_mode,
            earth: self.earth,
            vehicle: self.vehicle,
        }
    }

    /// What `run.json` records of the run's settings.
    fn manifest(
        &self,
        command: &str,
        spec: &RunSpec,
        model_name: &str,
        heading_note: Option<String>,
    ) -> Vec<(&'static str, String)> {
        let bias_model = match &self.model {
            ModelChoice::Profile { mapping, .. }
            | ModelChoice::Default {
                mapping: Some(mapping),
            } => mapping.name(),
            _ => BiasMapping::DEFAULT.name(),
        };
        let geometry = match &self.source {
            Source::Sequence {
                geometry: Some(g), ..
            } => role_name(*g),
            _ => "own",
        };
        vec![
            ("command", command.to_string()),
            ("solver", self.solver.name().into()),
            ("error_model", model_name.to_string()),
            ("bias_model", bias_model.into()),
            ("init", format!("{:?}", spec.init)),
            ("geometry", geometry.into()),
            ("heading_offset", heading_note.unwrap_or_else(|| "none".into())),
            ("outage", format!("{:?}", spec.outage)),
            ("vehicle_constraints", spec.vehicle.label()),
            ("version", env!("CARGO_PKG_VERSION").to_string()),
        ]
    }

    /// The scenario and the configuration's heading-offset setting.
    fn scenario(&self) -> Result<(Scenario, HeadingOffsetSetting), NavError> {
        match &self.source {
            Source::Sequence { dir, imu, geometry } => {
                let s = scenario_from_sequence_as(dir, imu, *geometry, &self.input)?;
                Ok((s, HeadingOffsetSetting::default()))
            }
            Source::Recording {
                imu,
                gnss,
                truth,
                config,
                ..
            } => {
                let mut rc = (**config).clone();
                rc.profiles = self.profiles.clone();
                let s = scenario_from_files(imu, gnss, truth.as_deref(), &rc, &self.input)?;
                Ok((s, rc.imu.heading_offset_deg))
            }
        }
    }

    /// The filter's model and the name `run.json` records for it.
    fn filter_model(&self, config_model: Option<ImuStochastic>) -> Result<(ImuStochastic, String), NavError> {
        let profile = |name: &str, mapping| {
            let p = load_profile(name, &self.profiles)?;
            Ok((ImuStochastic::from_profile_with(&p, mapping), name.to_string()))
        };
        match (&self.model, config_model, &self.source) {
            (ModelChoice::Profile { name, mapping }, _, _) => profile(name, *mapping),
            (ModelChoice::Default { mapping: None }, Some(m), _) => Ok((m, "config".into())),
            (ModelChoice::Default { mapping: Some(_) }, Some(_), _) => Err(NavError::Input(
                "--bias-model applies to a profile named by --error-model; the noise of --config uses the default mapping".into(),
            )),
            (ModelChoice::Default { mapping }, None, _) => {
                profile("lowcost", mapping.unwrap_or(BiasMapping::DEFAULT))
            }
            (ModelChoice::Config, Some(m), Source::Recording { .. }) => Ok((m, "config".into())),
            (ModelChoice::Config, None, Source::Recording { config_path, .. }) => Err(NavError::Input(format!(
                "the error model \"config\": {} gives no noise (noise = \"PROFILE\" or a [noise] table; see --print-config), or name a profile as the error model",
                config_path.display()
            ))),
            (ModelChoice::Config, _, Source::Sequence { .. }) => Err(NavError::Input(
                "the error model \"config\" needs a recording configuration; for a sequence name a profile (lowcost, reference, NAME or FILE)".into(),
            )),
        }
    }
}

/// The IMU entry of a sequence whose mounting and lever arm the filter is told instead of
/// the processed IMU's own (`vimu nav --geometry`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ToldGeometry {
    Lowcost,
    Reference,
    Ideal,
    IdealLowcost,
}

vimu_core::choices!(ToldGeometry {
    Lowcost => "lowcost",
    Reference => "reference",
    Ideal => "ideal",
    IdealLowcost => "ideal-lowcost",
});

impl ToldGeometry {
    pub fn role(self) -> ImuRole {
        match self {
            ToldGeometry::Lowcost => ImuRole::Lowcost,
            ToldGeometry::Reference => ImuRole::Reference,
            ToldGeometry::Ideal => ImuRole::Ideal,
            ToldGeometry::IdealLowcost => ImuRole::IdealLowcost,
        }
    }
}

/// An IMU role by its command-line name.
pub fn parse_role(name: &str) -> Option<ImuRole> {
    Some(match name {
        "lowcost" => ImuRole::Lowcost,
        "reference" => ImuRole::Reference,
        "ideal" => ImuRole::Ideal,
        "ideal-lowcost" => ImuRole::IdealLowcost,
        "virtual" => ImuRole::Virtual,
        _ => return None,
    })
}

/// The command-line name of an IMU role.
pub fn role_name(r: ImuRole) -> &'static str {
    match r {
        ImuRole::Lowcost => "lowcost",
        ImuRole::Reference => "reference",
        ImuRole::Ideal => "ideal",
        ImuRole::IdealLowcost => "ideal-lowcost",
        ImuRole::Virtual => "virtual",
    }
}

/// The first pass of `heading_offset_deg = "estimate"`: an EKF with the run's `model` from a
/// moving start over all fixes, whose straight driving gives the yaw the mounting misses; the
/// scenario turned by it.
fn estimate_heading(
    scn: Scenario,
    model: ImuStochastic,
    use_gnss_velocity: bool,
) -> Result<(Scenario, String), NavError> {
    let first = RunSpec {
        solver: Solver::Ekf,
        model,
        init: InitMode::Gnss,
        outage: None,
        use_gnss_velocity,
        smoother_mode: SolveMode::Batch,
        earth: EarthHandling::Compensated,
        vehicle: Default::default(),
    };
    let r = crate::pipeline::run(&scn, &first)?;
    let h = crate::heading::heading_offset(&r.solution, 5.0, 3f64.to_radians()).ok_or_else(|| {
        NavError::Input(
            "heading_offset_deg = \"estimate\": fewer than 100 samples of straight driving above 5 m/s"
                .into(),
        )
    })?;
    let note = format!(
        "estimated {:.2} deg (median absolute deviation {:.2} deg, {} samples of straight driving above 5 m/s)",
        h.offset.to_degrees(),
        h.spread.to_degrees(),
        h.samples
    );
    Ok((crate::heading::rotate_yaw(&scn, h.offset), note))
}
