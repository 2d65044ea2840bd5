//! The work of the stages, each a library call with typed settings: what `vimu simulate`,
//! `train`, `generate`, `eval imu` and `nav` do for a user, without a command line between.

use std::path::Path;
use std::time::Instant;

use vimu_model::config::{Geometry, parse_device};
use vimu_model::{Config, Generator, TrainData, TrainOptions};
use vimu_nav::job::{ModelChoice, NavJob, Source};
use vimu_nav::pipeline::{ImuChoice, Solver, VehicleOptions};
use vimu_nav::{BiasMapping, SolveMode};
use vimu_sim::{Scenario, SimContext, SuiteRequest, simulate_sequence};

use crate::PaperError;
use crate::config::GenerateConfig;

/// Every sequence of a suite request into `out/<split>/<name>`.
pub fn simulate_suite(request: &SuiteRequest, out: &Path) -> Result<(), PaperError> {
    let plan = request.plan()?;
    eprintln!("suite {}: {} sequences", plan.suite.name, plan.jobs.len());
    for job in &plan.jobs {
        simulate_one(
            &job.scenario,
            &plan.context,
            &out.join(&job.rel_dir),
            job.duration_s,
        )?;
    }
    Ok(())
}

/// One scenario for `duration` s into the sequence folder `out`.
pub fn simulate_one(sc: &Scenario, ctx: &SimContext, out: &Path, duration: f64) -> Result<(), PaperError> {
    let start = Instant::now();
    let sum = simulate_sequence(sc, ctx, out, duration, &mut |_| {})?;
    let wall = start.elapsed().as_secs_f64();
    eprintln!("{}", sum.line(&sc.name, wall));
    Ok(())
}

/// A training run: the data set, the configuration, where the checkpoint goes.
pub struct Training<'a> {
    pub data: &'a Path,
    pub config: &'a Config,
    pub out: &'a Path,
    pub seed: u64,
    /// Start from this run's weights (fine-tuning).
    pub init: Option<&'a Path>,
    /// Replaces the configuration's epochs.
    pub epochs: Option<usize>,
}

/// Trains a model (or fine-tunes one) into `t.out`.
pub fn train(t: &Training) -> Result<(), PaperError> {
    let mut cfg = t.config.clone();
    cfg.train.seed = t.seed;
    if let Some(e) = t.epochs {
        cfg.train.epochs = e;
    }
    cfg.validate()?;
    let data = TrainData::load_as(t.data, cfg.data.geometry)?;
    let opts = TrainOptions {
        out: t.out.to_path_buf(),
        resume: false,
        init: t.init.map(Path::to_path_buf),
        refit_norm: false,
        device: parse_device("auto")?,
        stop_after_epoch: None,
        progress: true,
    };
    let s = vimu_model::train(&cfg, &data, &opts)?;
    eprintln!(
        "{} parameters, {} windows in {:.1} s; checkpoint in {}",
        s.checkpoint.parameters,
        s.windows,
        s.seconds,
        t.out.display()
    );
    Ok(())
}

/// The virtual IMU of a sequence with the model in `model` and the paper's sampler settings.
pub fn generate(
    model: &Path,
    seq: &Path,
    out: &Path,
    g: &GenerateConfig,
    seed: u64,
) -> Result<(), PaperError> {
    let gen_ = Generator::load(model, parse_device("auto")?, true)?;
    let mut cfg = gen_.ckpt.config.sample.clone();
    cfg.sampler = g.sampler;
    cfg.steps = g.steps;
    cfg.samples = g.samples;
    cfg.keep_lowcost_s = g.keep_lowcost_s;
    cfg.seed = seed;
    let mut check = gen_.ckpt.config.clone();
    check.sample = cfg.clone();
    check.validate()?;
    vimu_model::set_threads(gen_.ckpt.config.train.threads);
    let s = vimu_model::generate(&gen_, seq, out, &cfg, true)?;
    eprintln!(
        "{} samples ({} windows) in {:.1} s; wrote {}",
        s.samples,
        s.windows,
        s.seconds,
        s.out.display()
    );
    Ok(())
}

/// Table III's RMSE of a virtual IMU against the sequence's reference, and its plots.
pub fn eval_imu(seq: &Path, virtual_imu: &Path, out: &Path, geometry: Geometry) -> Result<(), PaperError> {
    vimu_model::eval::eval_imu(seq, virtual_imu, out, geometry, None, 0.2)?;
    Ok(())
}

/// An IMU stream of a sequence navigated in a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stream {
    Lowcost,
    Virtual,
    Reference,
    IdealLowcost,
    /// The raw low-cost IMU navigated with the reference's mounting and lever arm.
    LowcostUncalibrated,
}

vimu_core::choices!(Stream {
    Lowcost => "lowcost",
    Virtual => "virtual",
    Reference => "reference",
    IdealLowcost => "ideal-lowcost",
    LowcostUncalibrated => "lowcost-uncalibrated",
});

/// Which sensor's stochastic model the filter runs with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum FilterModel {
    Lowcost,
    Reference,
}

vimu_core::choices!(FilterModel { Lowcost => "lowcost", Reference => "reference" });

/// One navigation run of a sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct NavRun<'a> {
    pub stream: Stream,
    /// The virtual IMU file (for [`Stream::Virtual`]) and the model's geometry.
    pub virtual_imu: Option<(&'a Path, Geometry)>,
    pub solver: Solver,
    pub model: FilterModel,
    pub smoother_mode: SolveMode,
    /// Applied where the solver has them (not the pure INS).
    pub vehicle: VehicleOptions,
    pub bias_model: Option<BiasMapping>,
}

/// Navigates one stream of `seq` into `out` (`vimu nav`'s outputs).
pub fn nav(seq: &Path, r: &NavRun, out: &Path, profiles: &Path, command: &str) -> Result<(), PaperError> {
    use vimu_io::ImuRole;
    let (imu, geometry) = match (r.stream, r.virtual_imu) {
        (Stream::Lowcost, _) => (ImuChoice::Role(ImuRole::Lowcost), None),
        (Stream::Reference, _) => (ImuChoice::Role(ImuRole::Reference), None),
        (Stream::IdealLowcost, _) => (ImuChoice::Role(ImuRole::IdealLowcost), None),
        (Stream::LowcostUncalibrated, _) => (ImuChoice::Role(ImuRole::Lowcost), Some(ImuRole::Reference)),
        (Stream::Virtual, Some((file, g))) => (ImuChoice::File(file.to_path_buf()), virtual_geometry(g)),
        (Stream::Virtual, None) => {
            return Err(PaperError::Format(
                "a virtual stream needs its virtual IMU file".into(),
            ));
        }
    };
    let mut job = NavJob::sequence(seq, imu, r.solver, profiles);
    if let Source::Sequence { geometry: told, .. } = &mut job.source {
        *told = geometry;
    }
    job.model = ModelChoice::Profile {
        name: r.model.name().into(),
        mapping: r.bias_model.unwrap_or(BiasMapping::DEFAULT),
    };
    job.smoother_mode = r.smoother_mode;
    if r.solver != Solver::Ins {
        job.vehicle = r.vehicle;
    }
    let done = job.run(out, command)?;
    if let Some(s) = &done.summary.stats {
        eprintln!("{}", s.rms_line());
    }
    Ok(())
}

/// The IMU entry whose mounting and lever arm a virtual IMU of a model with geometry `g` is
/// navigated with (None: the low-cost IMU's own, which the file stands in for).
pub fn virtual_geometry(g: Geometry) -> Option<vimu_io::ImuRole> {
    match g {
        Geometry::Lowcost => None,
        Geometry::AsRecorded => Some(vimu_io::ImuRole::Reference),
    }
}

/// A navigation run of Table IV by what it navigates: `<stream>/<solver>/<model>` as text
/// (Table IV's row keys), `<stream>__<solver>__<model>` as its folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NavKey {
    pub stream: Stream,
    pub solver: Solver,
    pub model: FilterModel,
}

impl NavKey {
    pub fn new(stream: Stream, solver: Solver, model: FilterModel) -> Self {
        NavKey {
            stream,
            solver,
            model,
        }
    }

    /// The run's folder name.
    pub fn dir_name(&self) -> String {
        format!("{}__{}__{}", self.stream, self.solver, self.model)
    }
}

impl std::fmt::Display for NavKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}/{}", self.stream, self.solver, self.model)
    }
}
