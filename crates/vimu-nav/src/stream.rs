//! A sequence navigated without holding it: the IMU file is read a block at a time through
//! the filter (EKF, EKF-RTS) or the strapdown (INS), each sample goes to the output folder as
//! it is made ([`crate::output::RunWriter`]), and the truth is read a block at a time beside
//! it. The RTS pass keeps the forward samples and its checkpoints in hidden files of the
//! output folder. Memory does not grow with the sequence's length but for the GNSS fixes
//! (1 Hz), the odometer's samples where one is used, and one axis of errors while the
//! statistics are made (8 bytes per truth epoch).
//!
//! The smoother holds its graph, so it runs on the whole scenario in memory
//! ([`crate::pipeline::run`]). A moving-start
//! alignment (`--init gnss`) holds the IMU up to its fix (the vehicle's first motion).

use std::path::Path;
use std::time::Instant;

use vimu_core::IncrementSample;
use vimu_io::ValidationConfig;
use vimu_io::sequence::stream::{DEFAULT_BLOCK_BYTES, ImuStream, TruthStream, last_stamp};

use crate::ekf::{SampleSink, run_ekf_into, run_ins_into};
use crate::input::{ImuCheck, InputConfig, align_moving, alignment_fix, outage_windows, prepare_gnss};
use crate::metrics::shift_sample;
use crate::output::{RunWriter, TruthSource};
use crate::pipeline::VehicleOptions;
use crate::pipeline::{
    ImuChoice, InitMode, RunSpec, RunSummary, SEQUENCE_ALIGN_MIN_SPEED, SequenceParts, Solver, io,
    no_truth_to_start, truth_ends_early, truth_initial_at, write_run_json,
};
use crate::solution::NavSample;
use crate::{EkfConfig, NavError};
use vimu_io::{GnssFix, ImuRole};

/// Whether a solver runs streamed.
pub fn streams(solver: Solver) -> bool {
    matches!(solver, Solver::Ins | Solver::Ekf | Solver::EkfRts)
}

/// A sequence opened for a streamed run: its geometry, its checked fixes, and the IMU file
/// with its first blocks read (the head).
pub struct SequenceStream {
    parts: SequenceParts,
    gnss: Vec<GnssFix>,
    pub repairs: Vec<String>,
    head: Vec<IncrementSample>,
    imu: ImuStream,
    input: InputConfig,
    block_bytes: usize,
    /// The IMU's first and last stamps on the GNSS time scale.
    t0: f64,
    t1: f64,
}

impl SequenceStream {
    /// Opens the sequence `dir` for its IMU `choice`, the filter told the geometry of `told`
    /// (as [`crate::pipeline::scenario_from_sequence_as`]); `block_bytes` of text per block.
    pub fn open(
        dir: &Path,
        choice: &ImuChoice,
        told: Option<ImuRole>,
        input: &InputConfig,
        block_bytes: usize,
    ) -> Result<Self, NavError> {
        let mut parts = SequenceParts::open(dir, choice, told)?;
        let path = parts.imu_path.clone();
        let mut imu = ImuStream::open(
            &path,
            &ValidationConfig::strict(),
            1.0 / parts.rate_hz,
            block_bytes,
        )
        .map_err(io)?;
        let head: Vec<IncrementSample> = imu
            .next_block()
            .map_err(io)?
            .unwrap_or_default()
            .iter()
            .map(|s| to_vehicle(s, &parts))
            .collect();
        let t0 = head.first().map_or(f64::NAN, |s| s.t);
        let t1 = last_stamp(&path).map_err(io)? + parts.time_offset_s;
        // NaN (no first sample) fails too.
        if t1.partial_cmp(&t0) != Some(std::cmp::Ordering::Greater) {
            return Err(NavError::Input(format!(
                "{}: one IMU sample; need at least 2",
                path.display()
            )));
        }
        let (gnss, repairs) = prepare_gnss(std::mem::take(&mut parts.gnss), t0, t1, input)?;
        Ok(SequenceStream {
            parts,
            gnss,
            repairs,
            head,
            imu,
            input: input.clone(),
            block_bytes,
            t0,
            t1,
        })
    }

    /// Opens with the default block size.
    pub fn open_default(
        dir: &Path,
        choice: &ImuChoice,
        told: Option<ImuRole>,
        input: &InputConfig,
    ) -> Result<Self, NavError> {
        Self::open(dir, choice, told, input, DEFAULT_BLOCK_BYTES)
    }

    pub fn has_truth(&self) -> bool {
        self.parts.truth_path.is_some()
    }

    fn truth(&self) -> Result<Option<TruthStream>, NavError> {
        self.parts
            .truth_path
            .as_ref()
            .map(|p| TruthStream::open(p, &ValidationConfig::strict(), self.block_bytes).map_err(io))
            .transpose()
    }

    /// Reads blocks into the head until it holds a sample after `t` (or the file ends).
    fn extend_head_past(&mut self, t: f64) -> Result<(), NavError> {
        while self.head.last().is_some_and(|s| s.t <= t) {
            match self.imu.next_block().map_err(io)? {
                Some(b) => {
                    let parts = &self.parts;
                    self.head.extend(b.iter().map(|s| to_vehicle(s, parts)));
                }
                None => break,
            }
        }
        Ok(())
    }

    fn initial(&mut self, mode: InitMode) -> Result<crate::InitialState, NavError> {
        match mode {
            InitMode::Truth => {
                let mut t = self.truth()?.ok_or_else(no_truth_to_start)?;
                loop {
                    let b = t.next_block().map_err(io)?.ok_or_else(truth_ends_early)?;
                    if let Some(tr) = b.iter().find(|x| x.t >= self.t0) {
                        return truth_initial_at(
                            tr,
                            self.parts.true_geometry.as_ref(),
                            &self.parts.output_point,
                        );
                    }
                }
            }
            InitMode::Gnss => {
                // The alignment reads the IMU up to 0.5 s after its fix: the head holds that.
                if let Some(k) = alignment_fix(self.t0, &self.gnss, SEQUENCE_ALIGN_MIN_SPEED) {
                    self.extend_head_past(self.gnss[k].t + 0.5)?;
                }
                align_moving(
                    &self.head,
                    &self.gnss,
                    &self.parts.lever_arm,
                    SEQUENCE_ALIGN_MIN_SPEED,
                )
            }
        }
    }

    /// Runs `spec` (an [`streams`] solver) and writes the run's folder `out`, with `manifest`
    /// in its `run.json`.
    pub fn run(
        mut self,
        spec: &RunSpec,
        out: &Path,
        manifest: &[(&str, String)],
    ) -> Result<RunSummary, NavError> {
        if !streams(spec.solver) {
            return Err(NavError::Input(format!(
                "the {} solver does not run streamed",
                spec.solver.name()
            )));
        }
        if spec.solver == Solver::Ins && spec.vehicle != VehicleOptions::default() {
            return Err(NavError::Input(format!(
                "vehicle constraints ({}) need a filter: --solver ekf, ekf-rts or smoother",
                spec.vehicle.label()
            )));
        }
        let started = Instant::now();
        let init = self.initial(spec.init)?;
        let outages = match spec.outage {
            Some((every, len)) => outage_windows(init.state.t, self.t1, every, len)?,
            None => Vec::new(),
        };
        let truth = self.truth()?;
        let SequenceStream {
            parts,
            gnss,
            repairs,
            head,
            mut imu,
            input,
            t0,
            t1,
            ..
        } = self;
        let mut writer = RunWriter::create(
            out,
            init.state.pos,
            init.state.t,
            &gnss,
            parts.lever_arm - parts.output_point,
            &outages,
            truth.map(|t| TruthSource::File(Box::new(t))),
        )?;
        let mut sink = Shifted {
            inner: &mut writer,
            lever: parts.output_point,
        };
        let mut stream = Increments {
            current: head.into_iter(),
            imu: &mut imu,
            parts: &parts,
            check: ImuCheck::new(&input),
            failed: false,
        };
        let (mut gnss_used, mut constraint_updates, mut odometer_scale) = (0, [0; 3], None);
        match spec.solver {
            Solver::Ins => run_ins_into(&mut stream, &init, &mut sink)?,
            _ => {
                let mut c = EkfConfig::new(spec.model, parts.lever_arm);
                c.outages = outages.clone();
                c.smooth = spec.solver == Solver::EkfRts;
                // The forward pass waits for the backward one on disk, beside the outputs.
                c.spill_dir = Some(out.to_path_buf());
                c.use_gnss_velocity = spec.use_gnss_velocity;
                c.constraints =
                    spec.vehicle
                        .constraints_for(parts.axle_point, parts.odometer.as_ref(), t0, t1)?;
                let o = run_ekf_into(&mut stream, &gnss, &init, &c, &mut sink)?;
                (gnss_used, constraint_updates, odometer_scale) =
                    (o.updates, o.constraint_updates, o.odometer_scale);
            }
        }
        drop(stream);
        let seconds = started.elapsed().as_secs_f64();
        let written = writer.finish()?;
        let summary = RunSummary {
            samples: written.samples,
            init,
            outages,
            outage_errors: written.outage_errors,
            stats: written.stats,
            seconds,
            gnss_used,
            constraint_updates,
            odometer_scale,
        };
        write_run_json(out, &repairs, &summary, manifest)?;
        Ok(summary)
    }
}

fn to_vehicle(s: &IncrementSample, p: &SequenceParts) -> IncrementSample {
    IncrementSample {
        t: s.t + p.time_offset_s,
        dt: s.dt,
        dtheta: p.c * s.dtheta,
        dvel: p.c * s.dvel,
    }
}

/// The file's increments in the vehicle frame (the first block's already are), checked as
/// [`crate::input::prepare`] checks them.
struct Increments<'a> {
    current: std::vec::IntoIter<IncrementSample>,
    imu: &'a mut ImuStream,
    parts: &'a SequenceParts,
    check: ImuCheck,
    failed: bool,
}

impl Iterator for Increments<'_> {
    type Item = Result<IncrementSample, NavError>;
    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(s) = self.current.next() {
                return Some(self.check.sample(&s).map(|_| s));
            }
            if self.failed {
                return None;
            }
            match self.imu.next_block() {
                Ok(Some(b)) => {
                    let v: Vec<IncrementSample> = b.iter().map(|s| to_vehicle(s, self.parts)).collect();
                    self.current = v.into_iter();
                }
                Ok(None) => return None,
                Err(e) => {
                    self.failed = true;
                    return Some(Err(io(e)));
                }
            }
        }
    }
}

/// Samples moved from the IMU to the output point on their way to the writer.
struct Shifted<'w, 'a> {
    inner: &'w mut RunWriter<'a>,
    lever: nalgebra::Vector3<f64>,
}

impl SampleSink for Shifted<'_, '_> {
    fn push(&mut self, mut s: NavSample) -> Result<(), NavError> {
        shift_sample(&mut s, &self.lever);
        self.inner.push(s)
    }
}
