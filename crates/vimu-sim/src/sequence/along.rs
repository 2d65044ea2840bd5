//! Simulation along a given trajectory (`vimu simulate --trajectory`): a recorded or
//! reference solution takes the place of MuJoCo's vehicle. Its samples (position, attitude of
//! the vehicle frame) become one spline per sensor site, moved by the scenario's lever arms and
//! turned by its mountings; the rates come from the spline (three-point estimates from the
//! attitudes at the knots, as for any sampled pose). The ideal IMUs, the Allan-modelled
//! low-cost and reference IMUs, GNSS of one scene quality and the truth are then made and
//! written exactly as `simulate_sequence` makes them: pre-training pairs on motion someone
//! really drove, or GNSS for a recording that has none.

use std::path::Path;

use nalgebra::Vector3;
use vimu_core::earth::from_ned_offset;
use vimu_core::{Curvilinear, Euler, Geodetic, LocalPoseSample, SplineTrajectory, Trajectory};
use vimu_io::sequence::TimeScale;
use vimu_io::{GnssWriter, Sequence, TruthSample};

use super::{
    GNSS_FILE, ImuOutputs, SCENARIO_FILE, STREAM_GNSS, SequenceSummary, SimContext, build_meta, truth_sample,
    write_atomic,
};
use crate::gnss::Receiver;
use crate::scenario::{Origin, Scenario, Scene, SensorRole};
use crate::{SimError, derive_seed};

/// A given trajectory: samples of the vehicle frame's pose at its reference point (the point
/// the scenario's lever arms start from), and the time scale of their stamps.
#[derive(Clone, Debug)]
pub struct GivenTrajectory<'a> {
    pub samples: &'a [TruthSample],
    pub time_scale: TimeScale,
    /// Where it came from, recorded in `meta.toml`.
    pub source: String,
}

/// The spline of one site: `lever` (vehicle frame, m) from the reference point, IMU axes
/// turned by `mounting_rpy_deg` from the vehicle frame.
fn site(
    frame: Curvilinear,
    given: &[TruthSample],
    lever: [f64; 3],
    mounting_rpy_deg: [f64; 3],
) -> Result<SplineTrajectory, SimError> {
    let mount = vimu_core::Mounting::new(mounting_rpy_deg).to_vehicle_quat();
    let samples = given
        .iter()
        .map(|g| {
            let vehicle = Euler::new(g.roll, g.pitch, g.yaw).to_quat();
            let pos = from_ned_offset(
                &Geodetic::new(g.lat, g.lon, g.h),
                &(vehicle * Vector3::from(lever)),
            )
            .map_err(|e| SimError::Invalid(format!("trajectory sample at t = {} s: {e}", g.t)))?;
            Ok(LocalPoseSample {
                t: g.t,
                ned: frame.from_geodetic(&pos),
                att: vehicle * mount,
                rate_nb_body: None,
            })
        })
        .collect::<Result<Vec<_>, SimError>>()?;
    Ok(SplineTrajectory::from_local(frame, &samples)?)
}

/// Simulates `sc`'s sensors and GNSS along `given` into `out`, GNSS of `scene` quality
/// throughout. The output starts at the first sample (plus the largest sensor time offset)
/// and runs on the scenario's rate to the last.
pub fn simulate_along(
    given: &GivenTrajectory,
    sc: &Scenario,
    scene: Scene,
    ctx: &SimContext,
    out: &Path,
) -> Result<SequenceSummary, SimError> {
    let g = given.samples;
    if g.len() < 4 {
        return Err(SimError::Invalid(format!(
            "{}: {} trajectory samples; at least 4 are needed",
            given.source,
            g.len()
        )));
    }
    let low = sc.sensor(SensorRole::Lowcost).clone();
    let refr = sc.sensor(SensorRole::Reference).clone();
    let start = Geodetic::new(g[0].lat, g[0].lon, g[0].h);
    let frame = Curvilinear::new(start);
    let splines = [
        site(frame, g, low.lever_arm_m, low.mounting_rpy_deg)?,
        site(frame, g, refr.lever_arm_m, refr.mounting_rpy_deg)?,
    ];
    let antenna = site(frame, g, sc.gnss.antenna_lever_arm_m, [0.0; 3])?;
    let margin = low.time_offset_s.abs().max(refr.time_offset_s.abs());
    let (t_begin, t_stop) = (g[0].t + margin, g[g.len() - 1].t - margin);
    let rate = sc.rate_hz;
    let n_out = ((t_stop - t_begin) * rate + 1e-9).floor() as usize;
    if n_out == 0 {
        return Err(SimError::Invalid(format!(
            "{}: the trajectory spans less than one IMU interval",
            given.source
        )));
    }
    std::fs::create_dir_all(out).map_err(|source| SimError::File {
        path: out.to_path_buf(),
        source,
    })?;
    let mut imu_out = ImuOutputs::create(sc, ctx, out)?;
    imu_out.truth.push(&truth_sample(&splines[1], t_begin)?)?;
    let dt = 1.0 / rate;
    for k in 1..=n_out {
        let (t0, t1) = (t_begin + (k - 1) as f64 * dt, t_begin + k as f64 * dt);
        // A vehicle on the move: the engine's heat load is on throughout.
        imu_out.interval(&splines, t0, t1, 1.0)?;
    }
    let mut gnss_w = GnssWriter::create(out.join(GNSS_FILE), sc.gnss.velocity)?;
    let mut receiver = Receiver::new(
        sc.gnss.rate_hz,
        derive_seed(sc.seed, STREAM_GNSS),
        sc.gnss.scenes.clone(),
    );
    let mut fixes = 0;
    let t_last = t_begin + n_out as f64 * dt;
    for e in 0.. {
        let t = t_begin + e as f64 / sc.gnss.rate_hz;
        if t > t_last + 1e-9 {
            break;
        }
        let p = antenna.state(t)?;
        if let Some(fix) = receiver.epoch(
            t,
            scene,
            frame.from_geodetic(&p.pos),
            p.vel_ned,
            &frame,
            sc.gnss.velocity,
        ) {
            gnss_w.push(&fix)?;
            fixes += 1;
        }
    }
    let duration = n_out as f64 * dt;
    let resolved = Scenario {
        duration_s: Some(duration),
        origin: Origin {
            lat_deg: start.lat.to_degrees(),
            lon_deg: start.lon.to_degrees(),
            h_m: start.h,
            heading_deg: g[0].yaw.to_degrees(),
        },
        ..sc.clone()
    };
    write_atomic(&out.join(SCENARIO_FILE), resolved.to_toml().as_bytes())?;
    let names = imu_out.finish()?;
    gnss_w.finish()?;
    let scene_times = vec![(t_begin, t_last, scene)];
    let mut meta = build_meta(&resolved, &names, &scene_times, duration, None);
    meta.time_scale = given.time_scale;
    meta.extra
        .insert("trajectory".into(), given.source.clone().into());
    meta.extra.insert(
        "frames".into(),
        "IMU files in each sensor's own axes (FRD); truth: position, velocity (NED) and attitude \
         (sensor axes to NED) of the reference IMU; imu_ideal, imu_ideal_lowcost: error-free reference \
         and low-cost IMUs (own site, axes, true time grid) along the given trajectory, whose \
         attitude is the vehicle frame's at the reference point"
            .into(),
    );
    Sequence::write_meta(out, &meta)?;
    Ok(SequenceSummary {
        dir: out.to_path_buf(),
        imu_samples: n_out,
        gnss_fixes: fixes,
        scene_times,
        duration_s: duration,
    })
}
