//! The navigation runs behind `vimu nav` and `vimu eval nav`: loading a sequence folder or a
//! recording with a TOML configuration, running a solver, and writing the solution, the
//! metrics, the outage errors and the plots.
//!
//! Points on the vehicle: the solvers estimate the state of the IMU that is processed. The
//! written solution is moved (by the body-frame lever arm) to the *output point*: the truth's
//! point where the sequence has truth (so that solutions of different IMUs compare directly),
//! otherwise the vehicle reference point.

use std::path::{Path, PathBuf};
use std::time::Instant;

use nalgebra::Vector3;
use vimu_allan::SensorProfile;
use vimu_core::{Euler, IncrementSample, NavState};
use vimu_io::{GnssFix, ImuRole, Sequence, TruthSample};

use crate::constraints::{Constraints, Nhc, Odometer, OdometerSample, Zupt};
use crate::ekf::SampleSink;
use crate::input::{
    InitialState, InputConfig, align_moving, mounting_dcm, outage_windows, prepare, to_vehicle_frame,
};
use crate::metrics::{ErrorSeries, Stats, Table, as_truth, compare, outage_errors, shift_point_in_place};
use crate::output::{RunWriter, TruthSource, write, write_error_plots};
use crate::smoother::{EarthHandling, SmootherConfig, run_smoother};
use crate::solution::NavSample;
use crate::{EkfConfig, ImuStochastic, NavError, SolveMode, run_ekf, run_ins};

/// Which solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Solver {
    /// Pure strapdown from the initial state.
    Ins,
    /// Forward EKF.
    Ekf,
    /// EKF with the RTS backward pass.
    EkfRts,
    /// GTSAM factor-graph smoother.
    Smoother,
}

vimu_core::choices!(Solver { Ins => "ins", Ekf => "ekf", EkfRts => "ekf-rts" | "rts", Smoother => "smoother" | "gtsam" });

/// How the run is started.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InitMode {
    /// From the truth at the first IMU time (KF-GINS "given initial state").
    Truth,
    /// Moving-start alignment from GNSS velocity.
    Gnss,
}

vimu_core::choices!(InitMode { Truth => "truth", Gnss => "gnss" });

/// Data ready for a solver, with the geometry that relates its points.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Increments in the vehicle body frame on the GNSS time scale.
    pub imu: Vec<IncrementSample>,
    pub gnss: Vec<GnssFix>,
    /// Antenna relative to the IMU, body frame, m.
    pub lever_arm: Vector3<f64>,
    /// Output point relative to the IMU, body frame, m.
    pub output_point: Vector3<f64>,
    /// Truth at the output point.
    pub truth: Option<Vec<TruthSample>>,
    /// Where the processed IMU really is, when the filter was told another geometry.
    pub true_geometry: Option<TrueGeometry>,
    pub repairs: Vec<String>,
    /// The filter model the data come with (recordings whose configuration gives noise).
    pub model: Option<ImuStochastic>,
    /// Minimum GNSS speed for a moving-start alignment, m/s.
    pub align_min_speed: f64,
    /// The vehicle's point without lateral or vertical velocity (rear axle centre) relative
    /// to the IMU, body frame, m: the configured NHC point, else the odometer's, else the
    /// vehicle reference point.
    pub axle_point: Vector3<f64>,
    pub odometer: Option<WheelSpeeds>,
}

/// A wheel odometer's data.
#[derive(Clone, Debug, PartialEq)]
pub struct WheelSpeeds {
    /// On the GNSS time scale.
    pub samples: Vec<OdometerSample>,
    /// The point whose forward speed they are, from the IMU, body frame, m.
    pub point: Vector3<f64>,
    /// 1σ of a sample, m/s, where known.
    pub std: Option<f64>,
}

/// One land-vehicle constraint, as a configuration names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VehicleConstraint {
    Nhc,
    Zupt,
    Odometer,
}

vimu_core::choices!(VehicleConstraint { Nhc => "nhc", Zupt => "zupt", Odometer => "odometer" });

/// The land-vehicle constraints of a run (every solver but the pure INS).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VehicleOptions {
    pub nhc: bool,
    pub zupt: bool,
    pub odometer: bool,
}

impl VehicleOptions {
    /// The constraints of a list.
    pub fn of(list: &[VehicleConstraint]) -> Self {
        VehicleOptions {
            nhc: list.contains(&VehicleConstraint::Nhc),
            zupt: list.contains(&VehicleConstraint::Zupt),
            odometer: list.contains(&VehicleConstraint::Odometer),
        }
    }

    /// `none`, or the constraints joined by `+` (`nhc+zupt+odometer`).
    pub fn label(&self) -> String {
        let on: Vec<&str> = [
            (self.nhc, "nhc"),
            (self.zupt, "zupt"),
            (self.odometer, "odometer"),
        ]
        .iter()
        .filter(|x| x.0)
        .map(|x| x.1)
        .collect();
        if on.is_empty() {
            "none".into()
        } else {
            on.join("+")
        }
    }

    /// The filter's constraints for a scenario: the odometer needs the scenario's samples.
    pub fn constraints(&self, s: &Scenario) -> Result<Constraints, NavError> {
        self.constraints_for(
            s.axle_point,
            s.odometer.as_ref(),
            s.imu[0].t,
            s.imu[s.imu.len() - 1].t,
        )
    }

    /// The same for an IMU spanning `t0..=t1` with the vehicle's `axle_point` and odometer.
    pub fn constraints_for(
        &self,
        axle_point: Vector3<f64>,
        odometer: Option<&WheelSpeeds>,
        t0: f64,
        t1: f64,
    ) -> Result<Constraints, NavError> {
        let mut c = Constraints {
            nhc: self.nhc.then(|| Nhc::at(axle_point)),
            zupt: self.zupt.then(Zupt::default),
            ..Constraints::default()
        };
        if self.odometer {
            let w = odometer.ok_or_else(|| {
                NavError::Input(
                    "--odometer needs wheel speeds: a sequence with [odometer] in meta.toml, or [odometer] file in --config"
                        .into(),
                )
            })?;
            if !w.samples.iter().any(|x| x.t >= t0 && x.t <= t1) {
                return Err(NavError::Input(format!(
                    "--odometer: no wheel-speed sample within the IMU's span {t0:.3}..{t1:.3} s (the odometer's stamps must be on the GNSS time scale; [odometer] time_offset_s shifts them)"
                )));
            }
            let mut o = Odometer::new(w.samples.clone(), w.point);
            if let Some(sd) = w.std {
                o.std = sd;
            }
            c.odometer = Some(o);
        }
        Ok(c)
    }
}

pub(crate) fn io(e: vimu_io::Error) -> NavError {
    NavError::Data(e)
}

/// The real geometry of an IMU whose filter was told another one.
#[derive(Clone, Debug, PartialEq)]
pub struct TrueGeometry {
    /// The processed frame (the IMU axes turned by the told mounting) to the vehicle body frame.
    pub to_vehicle: nalgebra::Matrix3<f64>,
    /// The IMU's real site relative to the truth point, vehicle body frame, m.
    pub imu_from_point: Vector3<f64>,
}

/// IMU of a sequence: a role, or a file standing in for the low-cost IMU (a virtual IMU).
#[derive(Clone, Debug, PartialEq)]
pub enum ImuChoice {
    Role(ImuRole),
    File(PathBuf),
}

/// A sequence folder's IMU (role or drop-in file), GNSS and truth, checked.
pub fn scenario_from_sequence(
    dir: &Path,
    choice: &ImuChoice,
    input: &InputConfig,
) -> Result<Scenario, NavError> {
    scenario_from_sequence_as(dir, choice, None, input)
}

/// The same, the filter told the mounting and lever arm of the IMU entry `told` instead of the
/// processed IMU's own (`vimu nav --geometry`):
///
/// - for a role, the IMU stays where it really is and only the filter is misinformed, as when
///   a user navigates a sensor whose mounting and lever arm were never calibrated; the truth
///   start (`--init truth`) is then the true state of that IMU, as an alignment converged on it
///   would give, and the errors that remain are those of the wrong geometry;
/// - for a file (a virtual IMU), `told` says whose axes and site the file is in, for example
///   the reference's for a model trained on the reference as recorded.
///
/// The time offset always comes from the entry whose stamps the file carries (the role's own;
/// for a file, the low-cost IMU's, which a virtual IMU keeps).
pub fn scenario_from_sequence_as(
    dir: &Path,
    choice: &ImuChoice,
    told: Option<ImuRole>,
    input: &InputConfig,
) -> Result<Scenario, NavError> {
    let parts = SequenceParts::open(dir, choice, told)?;
    let series = vimu_io::read_imu(&parts.imu_path).map_err(io)?;
    let incs = series
        .to_increments(1.0 / parts.rate_hz)
        .map_err(|e| NavError::Input(format!("{}: {e}", parts.imu_path.display())))?;
    let imu = to_vehicle_frame(&incs, &parts.c, parts.time_offset_s);
    let truth = match &parts.truth_path {
        Some(p) => Some(vimu_io::read_truth(p).map_err(io)?),
        None => None,
    };
    let p = prepare(imu, parts.gnss, input)?;
    Ok(Scenario {
        imu: p.imu,
        gnss: p.gnss,
        lever_arm: parts.lever_arm,
        output_point: parts.output_point,
        truth,
        true_geometry: parts.true_geometry,
        repairs: p.repairs,
        model: None,
        align_min_speed: SEQUENCE_ALIGN_MIN_SPEED,
        axle_point: parts.axle_point,
        odometer: parts.odometer,
    })
}

/// Minimum GNSS speed for a moving-start alignment on a sequence, m/s.
pub(crate) const SEQUENCE_ALIGN_MIN_SPEED: f64 = 3.0;

/// What a sequence folder says of a run but its IMU and truth samples: the files, the
/// geometry, the fixes as read and the odometer ([`scenario_from_sequence_as`]).
pub(crate) struct SequenceParts {
    pub imu_path: PathBuf,
    /// The told mounting: IMU axes to the vehicle body frame.
    pub c: nalgebra::Matrix3<f64>,
    pub time_offset_s: f64,
    pub rate_hz: f64,
    pub gnss: Vec<GnssFix>,
    pub lever_arm: Vector3<f64>,
    pub output_point: Vector3<f64>,
    pub true_geometry: Option<TrueGeometry>,
    pub axle_point: Vector3<f64>,
    pub odometer: Option<WheelSpeeds>,
    pub truth_path: Option<PathBuf>,
}

impl SequenceParts {
    pub(crate) fn open(dir: &Path, choice: &ImuChoice, told: Option<ImuRole>) -> Result<Self, NavError> {
        let seq = Sequence::open(dir).map_err(io)?;
        let entry_of = |r: ImuRole| {
            seq.imu_entry(r)
                .cloned()
                .ok_or_else(|| NavError::Input(format!("sequence {} has no {r:?} IMU", dir.display())))
        };
        let (stamps, path) = match choice {
            ImuChoice::Role(r) => {
                let e = entry_of(*r)?;
                let p = seq.path_of(&e.file);
                (e, p)
            }
            ImuChoice::File(f) => {
                let e = seq
                    .imu_entry(ImuRole::Lowcost)
                    .or_else(|| seq.meta.imu.first())
                    .ok_or_else(|| NavError::Input(format!("sequence {} names no IMU", dir.display())))?;
                (e.clone(), f.clone())
            }
        };
        let told_entry = match told {
            Some(r) => entry_of(r)?,
            None => stamps.clone(),
        };
        // Where the processed IMU really is: a role's own entry; a file is where it is said to be.
        let real = match choice {
            ImuChoice::Role(_) => stamps.clone(),
            ImuChoice::File(_) => told_entry.clone(),
        };
        let c = mounting_dcm(&[told_entry.mounting_rpy_deg]);
        let gnss_entry = seq
            .meta
            .gnss
            .as_ref()
            .ok_or_else(|| NavError::Input(format!("sequence {} has no GNSS", dir.display())))?;
        let gnss = seq.read_gnss().map_err(io)?.unwrap_or_default();
        let imu_lever = Vector3::from(told_entry.lever_arm_m);
        let ant = Vector3::from(gnss_entry.antenna_lever_arm_m);
        let (truth_path, point) = match (seq.truth_point(), &seq.meta.truth) {
            (Some((arm, _)), Some(t)) => (Some(seq.path_of(&t.file)), Vector3::from(arm)),
            _ => (None, Vector3::zeros()),
        };
        let misinformed = real.mounting_rpy_deg != told_entry.mounting_rpy_deg
            || real.lever_arm_m != told_entry.lever_arm_m;
        let true_geometry = misinformed.then(|| TrueGeometry {
            to_vehicle: mounting_dcm(&[real.mounting_rpy_deg]) * c.transpose(),
            imu_from_point: Vector3::from(real.lever_arm_m) - point,
        });
        let (axle_point, odometer) = match &seq.meta.odometer {
            Some(o) => {
                let point = Vector3::from(o.lever_arm_m) - imu_lever;
                let samples = seq.read_odometer().map_err(io)?.unwrap_or_default();
                (
                    point,
                    Some(WheelSpeeds {
                        samples,
                        point,
                        std: o.std_m_s,
                    }),
                )
            }
            None => (-imu_lever, None),
        };
        Ok(SequenceParts {
            imu_path: path,
            c,
            time_offset_s: stamps.time_offset_s,
            rate_hz: seq.meta.rate_hz,
            gnss,
            lever_arm: ant - imu_lever,
            output_point: point - imu_lever,
            true_geometry,
            axle_point,
            odometer,
            truth_path,
        })
    }
}

/// A sensor profile by name (`lowcost` = `hguide-i300`, `reference` = `novatel-isa-100c`, any
/// file stem in `profiles`, the folder of named profiles the program was given) or by path.
pub fn load_profile(name: &str, profiles: &Path) -> Result<SensorProfile, NavError> {
    let stem = match name {
        "lowcost" => "hguide-i300",
        "reference" => "novatel-isa-100c",
        s => s,
    };
    let candidates = [PathBuf::from(name), profiles.join(format!("{stem}.toml"))];
    let path = candidates.iter().find(|p| p.is_file()).ok_or_else(|| {
        NavError::Input(format!(
            "no sensor profile {name:?} (a file, or a name in {})",
            profiles.display()
        ))
    })?;
    Ok(SensorProfile::load(path)?)
}

/// The factor-graph backend of this build.
#[cfg(feature = "gtsam")]
fn backend() -> Result<crate::gtsam::PyGtsam, NavError> {
    Ok(crate::gtsam::PyGtsam)
}

#[cfg(not(feature = "gtsam"))]
fn backend() -> Result<crate::graph::NoBackend, NavError> {
    Err(NavError::Input(
        "the smoother needs GTSAM: this build of vimu-nav has no `gtsam` feature".into(),
    ))
}

/// Everything about a run but the data.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    pub solver: Solver,
    pub model: ImuStochastic,
    pub init: InitMode,
    /// `(every, length)` of GNSS outages, s.
    pub outage: Option<(f64, f64)>,
    pub use_gnss_velocity: bool,
    pub smoother_mode: SolveMode,
    pub earth: EarthHandling,
    pub vehicle: VehicleOptions,
}

/// A finished run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// At the output point, IMU rate.
    pub solution: Vec<NavSample>,
    pub init: InitialState,
    pub outages: Vec<(f64, f64)>,
    /// `(start, end, horizontal error m)` at the end of each outage.
    pub outage_errors: Vec<(f64, f64, f64)>,
    pub stats: Option<Stats>,
    pub errors: Option<ErrorSeries>,
    pub seconds: f64,
    pub gnss_used: usize,
    /// Updates (smoother: factors) of NHC, ZUPT and the odometer.
    pub constraint_updates: [usize; 3],
    /// The odometer scale factor estimated by the forward filter.
    pub odometer_scale: Option<f64>,
}

fn truth_initial(s: &Scenario) -> Result<InitialState, NavError> {
    let truth = s.truth.as_ref().ok_or_else(no_truth_to_start)?;
    let t0 = s.imu[0].t;
    let tr = truth.iter().find(|x| x.t >= t0).ok_or_else(truth_ends_early)?;
    truth_initial_at(tr, s.true_geometry.as_ref(), &s.output_point)
}

pub(crate) fn no_truth_to_start() -> NavError {
    NavError::Input("--init truth needs truth: a sequence with truth.csv, or --truth FILE".into())
}

pub(crate) fn truth_ends_early() -> NavError {
    NavError::Input("truth ends before the IMU starts".into())
}

/// The truth start from the truth sample `tr` at the output point `output_point` (from the
/// IMU, body frame), of an IMU at its told geometry or at `true_geometry`.
pub(crate) fn truth_initial_at(
    tr: &TruthSample,
    true_geometry: Option<&TrueGeometry>,
    output_point: &Vector3<f64>,
) -> Result<InitialState, NavError> {
    let vehicle = Euler::new(tr.roll, tr.pitch, tr.yaw).to_quat();
    // The filter starts from the true state of the IMU it processes.
    let (att, offset) = match true_geometry {
        None => (vehicle, vehicle * (-output_point)),
        Some(g) => (
            vehicle
                * nalgebra::UnitQuaternion::from_rotation_matrix(
                    &nalgebra::Rotation3::from_matrix_unchecked(g.to_vehicle),
                ),
            vehicle * g.imu_from_point,
        ),
    };
    let at_point = vimu_core::Geodetic::new(tr.lat, tr.lon, tr.h);
    let pos = vimu_core::earth::from_ned_offset(&at_point, &offset)?;
    Ok(InitialState {
        state: NavState {
            t: tr.t,
            pos,
            vel_ned: tr.vel_ned,
            att,
        },
        std_pos: Vector3::repeat(0.05),
        std_vel: Vector3::repeat(0.05),
        std_att: Vector3::new(0.05, 0.05, 0.2).map(f64::to_radians),
        imu_errors: Default::default(),
    })
}

/// Runs one solver on a scenario and evaluates it where there is truth.
pub fn run(s: &Scenario, spec: &RunSpec) -> Result<RunResult, NavError> {
    let started = Instant::now();
    let init = match spec.init {
        InitMode::Truth => truth_initial(s)?,
        InitMode::Gnss => align_moving(&s.imu, &s.gnss, &s.lever_arm, s.align_min_speed)?,
    };
    let t_end = s.imu[s.imu.len() - 1].t;
    let outages = match spec.outage {
        Some((every, len)) => outage_windows(init.state.t, t_end, every, len)?,
        None => Vec::new(),
    };
    let (mut constraint_updates, mut odometer_scale) = ([0; 3], None);
    let (mut solution, gnss_used) = match spec.solver {
        Solver::Ins if spec.vehicle != VehicleOptions::default() => {
            return Err(NavError::Input(format!(
                "vehicle constraints ({}) need a filter: --solver ekf, ekf-rts or smoother",
                spec.vehicle.label()
            )));
        }
        Solver::Ins => (run_ins(&s.imu, &init)?, 0),
        Solver::Ekf | Solver::EkfRts => {
            let mut c = EkfConfig::new(spec.model, s.lever_arm);
            c.outages = outages.clone();
            c.smooth = spec.solver == Solver::EkfRts;
            c.use_gnss_velocity = spec.use_gnss_velocity;
            c.constraints = spec.vehicle.constraints(s)?;
            let o = run_ekf(&s.imu, &s.gnss, &init, &c)?;
            (constraint_updates, odometer_scale) = (o.constraint_updates, o.odometer_scale);
            (o.samples, o.updates)
        }
        Solver::Smoother => {
            let mut c = SmootherConfig::new(spec.model, s.lever_arm);
            c.outages = outages.clone();
            c.mode = spec.smoother_mode;
            c.earth = spec.earth;
            c.constraints = spec.vehicle.constraints(s)?;
            let o = run_smoother(&s.imu, &s.gnss, &init, &c, &backend()?)?;
            (constraint_updates, odometer_scale) = (o.constraint_factors, o.odometer_scale);
            (o.samples, o.gnss_factors)
        }
    };
    let seconds = started.elapsed().as_secs_f64();
    shift_point_in_place(&mut solution, &s.output_point);
    let oe = outage_errors(&solution, &s.gnss, &outages, &(s.lever_arm - s.output_point));
    let errors = match &s.truth {
        Some(t) => Some(ErrorSeries::compute(&solution, t, init.state.t)?),
        None => None,
    };
    Ok(RunResult {
        solution,
        init,
        outages,
        outage_errors: oe,
        stats: errors.as_ref().map(ErrorSeries::stats),
        errors,
        seconds,
        gnss_used,
        constraint_updates,
        odometer_scale,
    })
}

/// What a finished run says of itself: `run.json`, the console summary and the paper's
/// tables read it.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    pub samples: usize,
    pub init: InitialState,
    pub outages: Vec<(f64, f64)>,
    /// `(start, end, horizontal error m)` at the end of each outage.
    pub outage_errors: Vec<(f64, f64, f64)>,
    pub stats: Option<Stats>,
    pub seconds: f64,
    pub gnss_used: usize,
    pub constraint_updates: [usize; 3],
    pub odometer_scale: Option<f64>,
}

/// Writes `solution.csv`, `metrics.json` (with truth), `outages.csv` (with outages), the plots
/// and `run.json` (what was run, repairs, timing) into `out`.
pub fn write_outputs(
    out: &Path,
    s: &Scenario,
    r: &RunResult,
    manifest: &[(&str, String)],
) -> Result<RunSummary, NavError> {
    let mut w = RunWriter::create(
        out,
        r.init.state.pos,
        r.init.state.t,
        &s.gnss,
        s.lever_arm - s.output_point,
        &r.outages,
        s.truth.as_deref().map(TruthSource::Samples),
    )?;
    for x in &r.solution {
        w.push(*x)?;
    }
    let written = w.finish()?;
    let summary = RunSummary {
        samples: written.samples,
        init: r.init,
        outages: r.outages.clone(),
        outage_errors: written.outage_errors,
        stats: written.stats,
        seconds: r.seconds,
        gnss_used: r.gnss_used,
        constraint_updates: r.constraint_updates,
        odometer_scale: r.odometer_scale,
    };
    write_run_json(out, &s.repairs, &summary, manifest)?;
    Ok(summary)
}

/// `run.json`: the manifest's entries, the repairs, and the run's counts and timing.
pub(crate) fn write_run_json(
    out: &Path,
    repairs: &[String],
    r: &RunSummary,
    manifest: &[(&str, String)],
) -> Result<(), NavError> {
    let mut m = serde_json::json!({});
    for (k, v) in manifest {
        m[*k] = serde_json::json!(v);
    }
    m["repairs"] = serde_json::json!(repairs);
    m["seconds"] = serde_json::json!(r.seconds);
    m["gnss_updates"] = serde_json::json!(r.gnss_used);
    let [nhc, zupt, odometer] = r.constraint_updates;
    m["constraint_updates"] = serde_json::json!({"nhc": nhc, "zupt": zupt, "odometer": odometer});
    if let Some(k) = r.odometer_scale {
        m["odometer_scale_factor"] = serde_json::json!(k);
    }
    m["samples"] = serde_json::json!(r.samples);
    m["initial_time_s"] = serde_json::json!(r.init.state.t);
    write(&out.join("run.json"), &format!("{m:#}\n"))
}

/// A note when the solutions were scored over different truth epochs (their statistics then do
/// not compare like for like), naming each one's span; `None` when all share one span.
pub fn span_note(named: &[(String, ErrorSeries)]) -> Option<String> {
    let span = |e: &ErrorSeries| (e.t.first().copied(), e.t.last().copied(), e.t.len());
    let first = span(&named.first()?.1);
    if named.iter().all(|(_, e)| span(e) == first) {
        return None;
    }
    let spans: Vec<String> = named
        .iter()
        .map(|(n, e)| match span(e) {
            (Some(a), Some(b), k) => format!("{n} {a:.3}-{b:.3} s ({k} epochs)"),
            _ => format!("{n} no epochs"),
        })
        .collect();
    Some(format!(
        "Note: the solutions cover different spans of the truth, so their statistics are not over the same epochs: {}.",
        spans.join("; ")
    ))
}

/// `vimu eval nav`: several solutions against one truth (a `truth.csv`, a sequence's truth, or
/// a reference solution), the first the baseline. Writes `table.md`, `table.json` and plots;
/// where the solutions span different truth epochs, both and the return value carry a note
/// ([`span_note`]).
pub fn eval_solutions(
    truth: &[TruthSample],
    solutions: &[(String, Vec<NavSample>)],
    from_t: f64,
    out: &Path,
) -> Result<(Table, Option<String>), NavError> {
    let (table, series) = compare(solutions, truth, from_t)?;
    std::fs::create_dir_all(out).map_err(|e| NavError::Io {
        path: out.to_path_buf(),
        what: e.to_string(),
    })?;
    let named: Vec<(String, ErrorSeries)> = table.names.iter().cloned().zip(series).collect();
    let mut md = table.markdown();
    let mut json = table.to_json();
    let note = span_note(&named);
    if let Some(n) = &note {
        md.push_str(&format!("\n{n}\n"));
        json["note"] = serde_json::Value::String(n.clone());
    }
    write(&out.join("table.md"), &md)?;
    write(&out.join("table.json"), &format!("{json:#}\n"))?;
    let t0 = named
        .iter()
        .filter_map(|(_, e)| e.t.first())
        .fold(f64::INFINITY, |a, b| a.min(*b));
    write_error_plots(out, &named, t0)?;
    Ok((table, note))
}

/// Truth for `eval nav`: a sequence folder's truth, or a file in the truth or solution layout.
pub fn load_truth(path: &Path) -> Result<Vec<TruthSample>, NavError> {
    if path.is_dir() {
        let seq = Sequence::open(path).map_err(io)?;
        return seq
            .read_truth()
            .map_err(io)?
            .ok_or_else(|| NavError::Input(format!("sequence {} has no truth", path.display())));
    }
    match vimu_io::read_truth(path) {
        Ok(t) => Ok(t),
        Err(_) => Ok(as_truth(&crate::solution::read_solution(path)?)),
    }
}
