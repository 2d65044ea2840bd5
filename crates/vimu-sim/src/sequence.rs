//! One sequence, end to end, streamed in chunks to a vimu sequence folder.
//!
//! MuJoCo runs ahead of the output by an overlap of 0.1 s (60 knots at 600 Hz). For each 10 s chunk
//! the physics-rate poses of each IMU site over the chunk and both overlaps become one spline
//! trajectory; the 200 Hz intervals whose ends fall in the chunk are integrated on it, the
//! samples older than the overlap are dropped, and the next chunk starts. A not-a-knot
//! spline's end effects decay by ~0.27 per knot, so after 60 knots two neighbouring chunks'
//! splines agree to rounding inside the chunk: no seam shows in the output.

use nalgebra::Vector3;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use vimu_allan::{ErrorModel, ErrorSources, SensorProfile};
use vimu_core::{
    Curvilinear, Geodetic, IncrementSample, LocalPoseSample, Quadrature, SplineTrajectory, Trajectory,
    integrate_rates,
};
use vimu_io::sequence::{Generator, GnssEntry, SequenceMeta, TruthEntry};
use vimu_io::{GnssWriter, ImuEntry, ImuKind, ImuRole, ImuWriter, Sequence, TruthSample, TruthWriter};

use crate::car::{Car, SETTLE_S};
use crate::gnss::Receiver;
use crate::mjcf;
use crate::rig::{Platform, RigModel, StepRecord};
use crate::route::Route;
use crate::scenario::{OutputKind, Platform as PlatformKind, Scenario, Scene, SensorRole, SensorSpec};
use crate::{SimError, derive_seed};

pub mod along;

/// Seconds of output per chunk.
const CHUNK_S: f64 = 10.0;
/// Seconds of physics of overlap on each side of a chunk.
const OVERLAP_S: f64 = 0.1;

pub const LOWCOST_FILE: &str = "imu_lowcost.csv";
pub const REFERENCE_FILE: &str = "imu_reference.csv";
pub const IDEAL_FILE: &str = "imu_ideal.csv";
pub const IDEAL_LOWCOST_FILE: &str = "imu_ideal_lowcost.csv";
pub const GNSS_FILE: &str = "gnss.csv";
pub const TRUTH_FILE: &str = "truth.csv";
pub const SCENARIO_FILE: &str = "scenario.toml";
pub const LIDAR_FILE: &str = "lidar.csv";
pub const PLANES_FILE: &str = "planes.csv";
pub const ODOMETER_FILE: &str = "odometer.csv";

/// Seed streams.
const STREAM_ROAD_LEFT: u64 = 1;
const STREAM_ROAD_RIGHT: u64 = 2;
const STREAM_ENGINE: u64 = 3;
const STREAM_LOWCOST: u64 = 4;
const STREAM_REFERENCE: u64 = 5;
const STREAM_GNSS: u64 = 6;
const STREAM_ROAD_COMMON: u64 = 7;
const STREAM_LIDAR: u64 = 8;
const STREAM_ODOMETER: u64 = 9;

/// Where the scenario's relative paths point.
#[derive(Clone, Debug)]
pub struct SimContext {
    /// Folder of the scenario file (relative `model` and profile paths).
    pub base: PathBuf,
    /// The scenarios folder (holds `profiles/` and `vehicles/`).
    pub scenarios_root: PathBuf,
}

/// What a finished sequence holds.
#[derive(Clone, Debug, PartialEq)]
pub struct SequenceSummary {
    pub dir: PathBuf,
    pub imu_samples: usize,
    pub gnss_fixes: usize,
    /// Scene spans as (t_start, t_end, scene) of the antenna.
    pub scene_times: Vec<(f64, f64, Scene)>,
    pub duration_s: f64,
}

impl SequenceSummary {
    /// One line for the console: what scenario `name` gave in `wall_s` seconds.
    pub fn line(&self, name: &str, wall_s: f64) -> String {
        format!(
            "{name}: {:.0} s simulated in {wall_s:.1} s ({:.0}x real time), {} IMU samples, {} GNSS fixes -> {}",
            self.duration_s,
            self.duration_s / wall_s.max(1e-9),
            self.imu_samples,
            self.gnss_fixes,
            self.dir.display()
        )
    }
}

struct SensorChain {
    spec: SensorSpec,
    profile_name: String,
    model: ErrorModel,
    writer: ImuWriter,
    /// The oracle streams: the same model with one error source off, and its file.
    oracle: Vec<(ErrorModel, ImuWriter)>,
}

impl SensorChain {
    fn new(
        spec: &SensorSpec,
        (profile, profile_name): (SensorProfile, String),
        rate: f64,
        seed: u64,
        out: &Path,
        file: &str,
        ctx: &SimContext,
    ) -> Result<Self, SimError> {
        let perr = |e: vimu_allan::AllanError| SimError::Profile {
            file: ctx.base.join(&spec.profile),
            what: e.to_string(),
        };
        let model = ErrorModel::for_unit(&profile, rate, spec.unit_seed, seed).map_err(perr)?;
        let open = |path: PathBuf| -> Result<ImuWriter, SimError> {
            Ok(if model.temperature_c().is_some() {
                ImuWriter::with_temperature(path, imu_kind(spec.output))?
            } else {
                ImuWriter::create(path, imu_kind(spec.output))?
            })
        };
        let mut oracle = Vec::new();
        if spec.oracle {
            for name in ErrorSources::NAMES {
                let m = model
                    .clone()
                    .with_sources(ErrorSources::without(name).map_err(perr)?);
                let stem = file.trim_end_matches(".csv");
                oracle.push((m, open(out.join(format!("{stem}_no_{name}.csv")))?));
            }
        }
        Ok(SensorChain {
            writer: open(out.join(file))?,
            model,
            spec: spec.clone(),
            profile_name,
            oracle,
        })
    }

    /// Applies the error model(s) to one interval's exact increments and writes the samples.
    fn push(
        &mut self,
        t1: f64,
        dt: f64,
        (dth, dv): (Vector3<f64>, Vector3<f64>),
        load: f64,
    ) -> Result<(), SimError> {
        let models = std::iter::once((&mut self.model, &mut self.writer))
            .chain(self.oracle.iter_mut().map(|(m, w)| (m, w)));
        for (model, writer) in models {
            let (g, a) = model.apply_loaded((dth / dt).into(), (dv / dt).into(), load);
            let inc = IncrementSample {
                t: t1,
                dt,
                dtheta: Vector3::from(g) * dt,
                dvel: Vector3::from(a) * dt,
            };
            push(writer, &inc, model.temperature_c())?;
        }
        Ok(())
    }

    fn finish(self) -> Result<(), SimError> {
        self.writer.finish()?;
        for (_, w) in self.oracle {
            w.finish()?;
        }
        Ok(())
    }
}

/// The IMU side of a sequence being written: the low-cost and reference error chains, the
/// two error-free streams and the truth (at the reference IMU).
struct ImuOutputs {
    chains: [SensorChain; 2],
    ideal: ImuWriter,
    ideal_low: ImuWriter,
    truth: TruthWriter,
}

impl ImuOutputs {
    fn create(sc: &Scenario, ctx: &SimContext, out: &Path) -> Result<Self, SimError> {
        let (low, refr) = (sc.sensor(SensorRole::Lowcost), sc.sensor(SensorRole::Reference));
        let chain = |spec: &SensorSpec, stream, file| {
            SensorChain::new(
                spec,
                load_profile(spec, ctx)?,
                sc.rate_hz,
                derive_seed(sc.seed, stream),
                out,
                file,
                ctx,
            )
        };
        Ok(ImuOutputs {
            chains: [
                chain(low, STREAM_LOWCOST, LOWCOST_FILE)?,
                chain(refr, STREAM_REFERENCE, REFERENCE_FILE)?,
            ],
            ideal: ImuWriter::create(out.join(IDEAL_FILE), imu_kind(refr.output))?,
            ideal_low: ImuWriter::create(out.join(IDEAL_LOWCOST_FILE), imu_kind(low.output))?,
            truth: TruthWriter::create(out.join(TRUTH_FILE))?,
        })
    }

    /// The interval (t0, t1] on the low-cost and reference sites' `splines`: each site's
    /// error-free increments on the true time grid, the error models applied to the interval
    /// each sensor's clock covers (`load`: the heat load of self-heating), the truth at t1.
    fn interval(
        &mut self,
        splines: &[SplineTrajectory],
        t0: f64,
        t1: f64,
        load: f64,
    ) -> Result<(), SimError> {
        let quad = Quadrature { substeps: 1 };
        let exact = [
            integrate_rates(&splines[0], t0, t1, quad)?,
            integrate_rates(&splines[1], t0, t1, quad)?,
        ];
        for (w, (dth, dv)) in [&mut self.ideal_low, &mut self.ideal].into_iter().zip(exact) {
            let inc = IncrementSample {
                t: t1,
                dt: t1 - t0,
                dtheta: dth,
                dvel: dv,
            };
            push(w, &inc, None)?;
        }
        self.truth.push(&truth_sample(&splines[1], t1)?)?;
        for (j, ch) in self.chains.iter_mut().enumerate() {
            let off = ch.spec.time_offset_s;
            let inc = if off == 0.0 {
                exact[j]
            } else {
                integrate_rates(&splines[j], t0 + off, t1 + off, quad)?
            };
            ch.push(t1, t1 - t0, inc, load)?;
        }
        Ok(())
    }

    /// Closes every file; the two sensors' profile names.
    fn finish(self) -> Result<[String; 2], SimError> {
        let [a, b] = self.chains;
        let names = [a.profile_name.clone(), b.profile_name.clone()];
        a.finish()?;
        b.finish()?;
        self.ideal.finish()?;
        self.ideal_low.finish()?;
        self.truth.finish()?;
        Ok(names)
    }
}

fn load_profile(spec: &SensorSpec, ctx: &SimContext) -> Result<(SensorProfile, String), SimError> {
    let path = crate::scenario::profile_path(&spec.profile, &ctx.base, &ctx.scenarios_root);
    let mut p = SensorProfile::load(&path).map_err(|e| SimError::Profile {
        file: path.clone(),
        what: e.to_string(),
    })?;
    if let Some(bw) = spec.bandwidth_hz {
        p.bandwidth_hz = Some(bw);
    }
    if let Some(f) = spec.thermal_scale {
        p = p.with_thermal_scale(f);
    }
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| spec.profile.clone());
    Ok((p, name))
}

fn imu_kind(o: OutputKind) -> ImuKind {
    match o {
        OutputKind::Increments => ImuKind::Increments,
        OutputKind::Rates => ImuKind::Rates,
    }
}

fn push(w: &mut ImuWriter, inc: &IncrementSample, temp_c: Option<f64>) -> Result<(), SimError> {
    match w.kind() {
        ImuKind::Increments => w.push_increment_at(inc, temp_c)?,
        ImuKind::Rates => w.push_rate_at(&inc.to_rate(), temp_c)?,
    }
    Ok(())
}

/// Duration actually simulated: the scenario's, or the route's nominal time + 10 s;
/// `override_s` replaces both.
pub fn duration_of(sc: &Scenario, override_s: Option<f64>) -> f64 {
    override_s
        .or(sc.duration_s)
        .unwrap_or_else(|| Route::new(&sc.route, sc.origin.heading_deg.to_radians()).nominal_time() + 10.0)
}

/// Simulates `sc` for `duration` s into `out` (created; files are replaced atomically,
/// `meta.toml` last). `progress` gets the simulated time now and then.
pub fn simulate_sequence(
    sc: &Scenario,
    ctx: &SimContext,
    out: &Path,
    duration: f64,
    progress: &mut dyn FnMut(f64),
) -> Result<SequenceSummary, SimError> {
    sc.check().map_err(|what| SimError::Scenario {
        file: ctx.base.join(format!("{}.toml", sc.name)),
        what,
    })?;
    if !(duration.is_finite() && duration >= 1.0) {
        return Err(SimError::Invalid(format!(
            "duration {duration} s must be at least 1 s"
        )));
    }
    let (mut platform, route, model_file) = build_platform(sc, ctx)?;
    // Before anything is written: a rate the physics cannot serve leaves no folder behind.
    let plan = Plan::new(sc, duration, platform.physics_hz()).map_err(|what| SimError::Model {
        file: model_file.clone(),
        what,
    })?;
    std::fs::create_dir_all(out).map_err(|source| SimError::File {
        path: out.to_path_buf(),
        source,
    })?;
    let mut w = Writers::create(sc, ctx, out, &mut *platform, &model_file)?;
    let mut run = Run::new(&route);
    for i in 0..plan.total_steps {
        let mut rec: StepRecord = platform.step()?;
        rec.t = plan.t_of(i);
        if let Some(l) = w.lidar.as_mut()
            && rec.t <= duration + 1e-9
        {
            l.scan(platform.data_mut(), rec.t)?;
        }
        run.buffer(&rec);
        if i >= plan.settle_steps && rec.t <= duration + 1e-9 {
            run.sense(i - plan.settle_steps, &rec, &plan, &mut w, sc)?;
        }
        if run.chunk_due(i, &plan) {
            run.flush(&plan, &mut w, progress)?;
            if run.done_out >= plan.n_out {
                break;
            }
        }
    }
    finish(sc, out, &plan, w, run)
}

/// The MJCF model completed with the scenario's sensors and structures, the route, and the
/// vehicle that drives or flies it.
fn build_platform(sc: &Scenario, ctx: &SimContext) -> Result<(Box<dyn Platform>, Route, PathBuf), SimError> {
    let model_file = sc.model_path(&ctx.base, &ctx.scenarios_root);
    let template = std::fs::read_to_string(&model_file).map_err(|e| SimError::Model {
        file: model_file.clone(),
        what: format!("cannot read: {e}"),
    })?;
    let low = sc.sensor(SensorRole::Lowcost).clone();
    let refr = sc.sensor(SensorRole::Reference).clone();
    let xml = mjcf::complete(
        &template,
        &[("lowcost", &low), ("reference", &refr)],
        sc.gnss.antenna_lever_arm_m,
        sc.lidar.as_ref(),
    )
    .and_then(|x| crate::scene::insert(&x, &sc.structure))
    .map_err(|what| SimError::Model {
        file: model_file.clone(),
        what,
    })?;
    let heading0 = sc.origin.heading_deg.to_radians();
    let route = Route::new(&sc.route, heading0);
    let model = RigModel {
        physics_hz: sc.physics_hz,
        integrator: sc.integrator,
        ..RigModel::new(&xml, &model_file, [&low, &refr])
    };
    let platform: Box<dyn Platform> = match sc.platform {
        PlatformKind::Car => Box::new(Car::new(
            &model,
            route.clone(),
            sc.road_class,
            sc.engine,
            heading0,
            [
                derive_seed(sc.seed, STREAM_ROAD_COMMON),
                derive_seed(sc.seed, STREAM_ROAD_LEFT),
                derive_seed(sc.seed, STREAM_ROAD_RIGHT),
                derive_seed(sc.seed, STREAM_ENGINE),
            ],
        )?),
        PlatformKind::Multirotor => Box::new(crate::multirotor::Multirotor::new(
            &model,
            route.clone(),
            sc.flight.expect("check() requires [flight]"),
            heading0,
            derive_seed(sc.seed, STREAM_ENGINE),
        )?),
    };
    Ok((platform, route, model_file))
}

/// Every sensor's writer, and the simulated receivers behind GNSS, LiDAR and the odometer.
struct Writers {
    imu: ImuOutputs,
    gnss: GnssWriter,
    receiver: Receiver,
    frame: Curvilinear,
    lidar: Option<crate::lidar::LidarSim>,
    odometer: Option<crate::odometer::OdometerSim>,
}

impl Writers {
    fn create(
        sc: &Scenario,
        ctx: &SimContext,
        out: &Path,
        platform: &mut dyn Platform,
        model_file: &Path,
    ) -> Result<Self, SimError> {
        let imu = ImuOutputs::create(sc, ctx, out)?;
        let gnss = GnssWriter::create(out.join(GNSS_FILE), sc.gnss.velocity)?;
        let receiver = Receiver::new(
            sc.gnss.rate_hz,
            derive_seed(sc.seed, STREAM_GNSS),
            sc.gnss.scenes.clone(),
        );
        let origin = Geodetic::from_degrees(sc.origin.lat_deg, sc.origin.lon_deg, sc.origin.h_m);
        let lidar = match &sc.lidar {
            Some(spec) => {
                vimu_io::lidar::write_planes(out.join(PLANES_FILE), &crate::scene::planes(&sc.structure).0)?;
                Some(crate::lidar::LidarSim::new(
                    spec.clone(),
                    platform.data_mut().model(),
                    &sc.structure,
                    derive_seed(sc.seed, STREAM_LIDAR),
                    vimu_io::lidar::LidarWriter::create(out.join(LIDAR_FILE))?,
                    model_file,
                )?)
            }
            None => None,
        };
        let odometer = sc
            .odometer
            .map(|o| {
                crate::odometer::OdometerSim::new(
                    o,
                    derive_seed(sc.seed, STREAM_ODOMETER),
                    &out.join(ODOMETER_FILE),
                )
            })
            .transpose()?;
        Ok(Writers {
            imu,
            gnss,
            receiver,
            frame: Curvilinear::new(origin),
            lidar,
            odometer,
        })
    }
}

/// The run's step counts: settling, output intervals, sensor and chunk periods.
struct Plan {
    duration: f64,
    dt_out: f64,
    physics_hz: usize,
    overlap_steps: usize,
    steps_per_out: usize,
    steps_per_odometer: usize,
    steps_per_gnss: usize,
    settle_steps: usize,
    n_out: usize,
    total_steps: usize,
    chunk_out: usize,
}

impl Plan {
    /// `Err` when a sensor's rate does not divide the model's physics rate.
    fn new(sc: &Scenario, duration: f64, physics_hz: usize) -> Result<Self, String> {
        let hz = physics_hz as f64;
        let steps = |what: &str, rate: f64| {
            let n = hz / rate;
            if (n - n.round()).abs() > 1e-9 || n.round() < 1.0 {
                Err(format!(
                    "{what} {rate} Hz does not divide the model's physics rate of {physics_hz} Hz \
                     (timestep 1/{physics_hz} s); choose a rate that does, or a model timestep of \
                     1/N s with N a multiple of it"
                ))
            } else {
                Ok(n.round() as usize)
            }
        };
        let rate = sc.rate_hz;
        let steps_per_out = steps("the IMU rate_hz", rate)?;
        let steps_per_gnss = steps("gnss.rate_hz", sc.gnss.rate_hz)?;
        let steps_per_odometer = match sc.odometer {
            Some(o) => steps("odometer.rate_hz", o.rate_hz)?,
            None => 1,
        };
        let settle_steps = (SETTLE_S * hz).round() as usize;
        let overlap_steps = (OVERLAP_S * hz).round() as usize;
        let n_out = (duration * rate).round() as usize;
        Ok(Plan {
            duration,
            dt_out: 1.0 / rate,
            physics_hz,
            overlap_steps,
            steps_per_out,
            steps_per_odometer,
            steps_per_gnss,
            settle_steps,
            n_out,
            total_steps: settle_steps + n_out * steps_per_out + overlap_steps + 1,
            chunk_out: (CHUNK_S * rate).round() as usize,
        })
    }

    /// The time of physics step `i` (negative while the vehicle settles).
    fn t_of(&self, i: usize) -> f64 {
        i as f64 / self.physics_hz as f64 - SETTLE_S
    }
}

/// What the loop carries between physics steps: the IMU sites' poses since the last chunk,
/// the engine state beside them, and the scenes met.
struct Run<'a> {
    route: &'a Route,
    scene_spans: Vec<(f64, f64, Scene)>,
    buf: [VecDeque<LocalPoseSample>; 2],
    // The engine (heat load of the IMUs' self-heating) per physics step, beside buf[0].
    engine: VecDeque<bool>,
    /// Output intervals written (k = 1..=done_out).
    done_out: usize,
    gnss_fixes: usize,
    scene_times: Vec<(f64, f64, Scene)>,
    span_idx: usize,
}

impl<'a> Run<'a> {
    fn new(route: &'a Route) -> Self {
        Run {
            route,
            scene_spans: route.scene_spans(),
            buf: [VecDeque::new(), VecDeque::new()],
            engine: VecDeque::new(),
            done_out: 0,
            gnss_fixes: 0,
            scene_times: Vec::new(),
            span_idx: 0,
        }
    }

    fn buffer(&mut self, rec: &StepRecord) {
        self.engine.push_back(rec.engine_on);
        for (k, b) in self.buf.iter_mut().enumerate() {
            b.push_back(LocalPoseSample {
                t: rec.t,
                ned: rec.imu[k].ned,
                att: rec.imu[k].att,
                rate_nb_body: Some(rec.imu[k].rate),
            });
        }
    }

    /// The scene at the antenna, the odometer and the GNSS receiver, at physics step `j`
    /// after settling.
    fn sense(
        &mut self,
        j: usize,
        rec: &StepRecord,
        plan: &Plan,
        w: &mut Writers,
        sc: &Scenario,
    ) -> Result<(), SimError> {
        // Scene spans in time, from the antenna's progress along the route.
        let spans = &self.scene_spans;
        while self.span_idx + 1 < spans.len() && rec.antenna_s >= spans[self.span_idx].1 {
            self.span_idx += 1;
        }
        let sc_now = if rec.antenna_s < 0.0 {
            spans[0].2
        } else {
            spans[self.span_idx].2
        };
        match self.scene_times.last_mut() {
            Some(last) if last.2 == sc_now => last.1 = rec.t,
            _ => self.scene_times.push((rec.t, rec.t, sc_now)),
        }
        if let (Some(o), Some(v)) = (w.odometer.as_mut(), rec.wheel_speed)
            && j.is_multiple_of(plan.steps_per_odometer)
        {
            o.sample(rec.t, v)?;
        }
        if j.is_multiple_of(plan.steps_per_gnss) {
            let scene = self.route.scene(rec.antenna_s);
            if let Some(fix) = w.receiver.epoch(
                rec.t,
                scene,
                rec.antenna_ned,
                rec.antenna_vel_ned,
                &w.frame,
                sc.gnss.velocity,
            ) {
                w.gnss.push(&fix)?;
                self.gnss_fixes += 1;
            }
        }
        Ok(())
    }

    /// The next output chunk is ready once the physics is the overlap past its last
    /// interval (or the physics has ended).
    fn chunk_due(&self, i: usize, plan: &Plan) -> bool {
        let last_k = (self.done_out + plan.chunk_out).min(plan.n_out);
        let need_step = plan.settle_steps + last_k * plan.steps_per_out + plan.overlap_steps;
        i == need_step || (i + 1 == plan.total_steps && self.done_out < plan.n_out)
    }

    /// Splines through the buffered poses, the chunk's exact IMU intervals written, and the
    /// buffers cut to the overlap the next chunk needs.
    fn flush(&mut self, plan: &Plan, w: &mut Writers, progress: &mut dyn FnMut(f64)) -> Result<(), SimError> {
        let k_end = (self.done_out + plan.chunk_out).min(plan.n_out);
        let splines: Vec<SplineTrajectory> = self
            .buf
            .iter_mut()
            .map(|b| SplineTrajectory::from_local(w.frame, b.make_contiguous()))
            .collect::<Result<_, _>>()?;
        if self.done_out == 0 {
            w.imu.truth.push(&truth_sample(&splines[1], 0.0)?)?;
        }
        for k in self.done_out + 1..=k_end {
            let (t0, t1) = ((k - 1) as f64 * plan.dt_out, k as f64 * plan.dt_out);
            let t_first = self.buf[0].front().map_or(t1, |s| s.t);
            let step = ((t1 - t_first) * plan.physics_hz as f64).round() as usize;
            let load = f64::from(u8::from(self.engine.get(step).copied().unwrap_or(false)));
            w.imu.interval(&splines, t0, t1, load)?;
        }
        self.done_out = k_end;
        progress(self.done_out as f64 * plan.dt_out);
        // Keep only the overlap before the next chunk's first interval.
        let keep_from = plan.t_of(plan.settle_steps + self.done_out * plan.steps_per_out)
            - plan.overlap_steps as f64 / plan.physics_hz as f64;
        while self.buf[0].front().is_some_and(|s| s.t < keep_from - 1e-9) {
            self.buf[0].pop_front();
            self.engine.pop_front();
        }
        while self.buf[1].front().is_some_and(|s| s.t < keep_from - 1e-9) {
            self.buf[1].pop_front();
        }
        Ok(())
    }
}

/// The scenario as run, every writer finished, and `meta.toml` last.
fn finish(sc: &Scenario, out: &Path, plan: &Plan, w: Writers, run: Run) -> Result<SequenceSummary, SimError> {
    let duration = plan.duration;
    // With the duration actually simulated, so that this file alone remakes the folder.
    let resolved = Scenario {
        duration_s: Some(duration),
        ..sc.clone()
    };
    write_atomic(&out.join(SCENARIO_FILE), resolved.to_toml().as_bytes())?;
    let names = w.imu.finish()?;
    w.gnss.finish()?;
    if let Some(l) = w.lidar {
        l.finish()?;
    }
    let mut meta = build_meta(sc, &names, &run.scene_times, duration, Some(plan.physics_hz));
    if let Some(o) = w.odometer {
        meta.odometer = Some(vimu_io::OdometerEntry {
            file: ODOMETER_FILE.into(),
            lever_arm_m: crate::car::REAR_AXLE_FRD,
            // The sensor's own noise is far below the wheels' slip and driveline oscillation
            // (docs/nav.md): the filter's default deviation is the measured total.
            std_m_s: None,
        });
        // The unit's drawn scale factor; the tyre's loaded radius adds its own.
        meta.extra.insert("odometer_scale_factor".into(), o.scale.into());
        o.finish()?;
    }
    Sequence::write_meta(out, &meta)?;
    Ok(SequenceSummary {
        dir: out.to_path_buf(),
        imu_samples: plan.n_out,
        gnss_fixes: run.gnss_fixes,
        scene_times: run.scene_times,
        duration_s: duration,
    })
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    Ok(vimu_io::text::write_atomic(path, bytes)?)
}

fn truth_sample(tr: &SplineTrajectory, t: f64) -> Result<TruthSample, SimError> {
    Ok(TruthSample {
        t,
        ..TruthSample::from_point(&tr.state(t)?)
    })
}

fn build_meta(
    sc: &Scenario,
    names: &[String; 2],
    scene_times: &[(f64, f64, Scene)],
    duration: f64,
    physics_hz: Option<usize>,
) -> SequenceMeta {
    let mut meta = SequenceMeta::new(
        sc.name.clone(),
        Generator::Program {
            program: "vimu-sim".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        },
        sc.rate_hz,
    );
    meta.seed = Some(sc.seed);
    let entry = |file: &str, role, spec: &SensorSpec, profile: &str, offset: f64| ImuEntry {
        profile: Some(profile.to_string()),
        mounting_rpy_deg: spec.mounting_rpy_deg,
        lever_arm_m: spec.lever_arm_m,
        time_offset_s: offset,
        ..ImuEntry::new(file, role)
    };
    let (l, ln) = (sc.sensor(SensorRole::Lowcost), &names[0]);
    let (r, rn) = (sc.sensor(SensorRole::Reference), &names[1]);
    // A stamp t of a sensor with offset d covers true time t + d: meta's time_offset_s is
    // what to add to the file's stamps.
    meta.imu
        .push(entry(LOWCOST_FILE, ImuRole::Lowcost, l, ln, l.time_offset_s));
    meta.imu
        .push(entry(REFERENCE_FILE, ImuRole::Reference, r, rn, r.time_offset_s));
    for (file, role, spec, name) in [
        (IDEAL_FILE, ImuRole::Ideal, r, rn),
        (IDEAL_LOWCOST_FILE, ImuRole::IdealLowcost, l, ln),
    ] {
        let mut ideal = entry(file, role, spec, name, 0.0);
        ideal.profile = None;
        meta.imu.push(ideal);
    }
    meta.gnss = Some(GnssEntry {
        file: GNSS_FILE.into(),
        antenna_lever_arm_m: sc.gnss.antenna_lever_arm_m,
    });
    meta.truth = Some(TruthEntry {
        file: TRUTH_FILE.into(),
        point: "reference_imu".into(),
    });
    meta.lidar = sc.lidar.as_ref().map(|l| vimu_io::lidar::LidarEntry {
        file: LIDAR_FILE.into(),
        planes_file: Some(PLANES_FILE.into()),
        model: l.model.clone(),
        lever_arm_m: l.lever_arm_m,
        mounting_rpy_deg: l.mounting_rpy_deg,
        range_noise_m: l.range_noise_m,
        planes_origin: Some([sc.origin.lat_deg, sc.origin.lon_deg, sc.origin.h_m]),
    });
    let mut x = toml::Table::new();
    x.insert("scenario".into(), sc.name.clone().into());
    x.insert("scenario_file".into(), SCENARIO_FILE.into());
    x.insert("duration_s".into(), duration.into());
    if let Some(hz) = physics_hz {
        x.insert("physics_rate_hz".into(), (hz as i64).into());
    }
    x.insert(
        "frames".into(),
        "IMU files in each sensor's own axes (FRD); truth: position, velocity (NED) and attitude \
         (sensor axes to NED) of the reference IMU; imu_ideal, imu_ideal_lowcost: error-free reference and low-cost IMUs \
         (own site, axes, true time grid); MuJoCo world \
         x north, y west, z up, mapped onto WGS84 by curvilinear offsets from the origin"
            .into(),
    );
    x.insert(
        "origin".into(),
        toml::Value::try_from(sc.origin).expect("origin serializes"),
    );
    let spans: Vec<toml::Value> = scene_times
        .iter()
        .map(|(a, b, s)| {
            let mut t = toml::Table::new();
            t.insert("t_start_s".into(), (*a).into());
            t.insert("t_end_s".into(), (*b).into());
            t.insert("scene".into(), s.name().into());
            t.into()
        })
        .collect();
    x.insert("scene_spans".into(), spans.into());
    for (spec, file) in [(l, LOWCOST_FILE), (r, REFERENCE_FILE)] {
        if spec.oracle {
            let stem = file.trim_end_matches(".csv");
            let files: Vec<toml::Value> = ErrorSources::NAMES
                .iter()
                .map(|n| format!("{stem}_no_{n}.csv").into())
                .collect();
            x.insert(
                format!("oracle_{}", stem.trim_start_matches("imu_")),
                files.into(),
            );
        }
    }
    let seeds: toml::Table = [
        ("road_common", STREAM_ROAD_COMMON),
        ("road_left", STREAM_ROAD_LEFT),
        ("road_right", STREAM_ROAD_RIGHT),
        ("engine", STREAM_ENGINE),
        ("lowcost", STREAM_LOWCOST),
        ("reference", STREAM_REFERENCE),
        ("gnss", STREAM_GNSS),
        ("lidar", STREAM_LIDAR),
    ]
    .into_iter()
    .filter(|(k, _)| *k != "lidar" || sc.lidar.is_some())
    .map(|(k, s)| {
        (
            k.to_string(),
            toml::Value::String(format!("{:#018x}", derive_seed(sc.seed, s))),
        )
    })
    .collect();
    x.insert("stream_seeds".into(), seeds.into());
    meta.extra = x;
    meta
}
