//! `vimu demo`: drives a MuJoCo car, fits a libtorch conv net on its IMU samples, and smooths
//! its trajectory with GTSAM from those IMU samples plus GNSS-like fixes of the site position.

use anyhow::{Context, Result};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use std::path::PathBuf;
use vimu_nav::graph::{
    GnssPosition, GraphEpoch, GraphProblem, GraphState, ImuMeasurement, ImuNoise, PriorSigmas,
};
use vimu_nav::{FactorGraphBackend, PyGtsam, SolveMode};
use vimu_sim::{SiteImu, SiteImuSample};

#[derive(clap::Args)]
pub struct Args {
    /// MJCF model with an `imu` site and `imu_acc`/`imu_gyro` sensors.
    #[arg(long, default_value = "scenarios/vehicles/smoke_car.xml")]
    model: PathBuf,
    /// Seconds of simulated driving.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
}

/// MuJoCo's world is z-up and its site frame forward-left-up; vimu's navigation frame is NED
/// (north = world x) and its body frame forward-right-down. Both flips are this one matrix.
fn flip() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

fn to_ned(s: &SiteImuSample) -> (Vector3<f64>, UnitQuaternion<f64>, Vector3<f64>, Vector3<f64>) {
    let c = flip();
    let r = c * s.att.to_rotation_matrix().matrix() * c;
    let att = UnitQuaternion::from_matrix(&r);
    (c * s.pos, att, c * s.accel, c * s.gyro)
}

pub fn run(args: Args) -> Result<()> {
    let model = super::builtin(&args.model);
    let car = SiteImu::from_file(&model, "imu", "imu_acc", "imu_gyro")
        .with_context(|| format!("loading {}", model.display()))?;
    let dt_phys = car.timestep();
    let every = (0.005 / dt_phys).round().max(1.0) as usize; // 200 Hz IMU
    let steps = (args.seconds / dt_phys).round() as usize;
    let controls = [("drive_rl", 120.0), ("drive_rr", 120.0)];
    let samples = car.run(&controls, steps, every)?;
    let last = samples.last().context("simulation produced no samples")?;
    println!(
        "MuJoCo: {} steps of {} s, {} IMU samples at {:.0} Hz; final site position [{:.2}, {:.2}, {:.2}] m, specific force [{:.3}, {:.3}, {:.3}] m/s^2",
        steps,
        dt_phys,
        samples.len(),
        1.0 / (every as f64 * dt_phys),
        last.pos.x,
        last.pos.y,
        last.pos.z,
        last.accel.x,
        last.accel.y,
        last.accel.z
    );

    let rows: Vec<[f64; 6]> = samples
        .iter()
        .map(|s| [s.gyro.x, s.gyro.y, s.gyro.z, s.accel.x, s.accel.y, s.accel.z])
        .collect();
    let probe = vimu_model::conv_probe::fit(&rows, 100, 200, 0)?;
    println!(
        "libtorch: 1-D conv net with {} parameters, {} Adam steps of forward+backward on {} windows: loss {:.4} -> {:.6}",
        probe.parameters,
        probe.steps,
        rows.len() / 100,
        probe.loss_first,
        probe.loss_last
    );

    // Graph states at 1 Hz with a 2 cm fix of the site position each.
    let per_epoch = ((1.0 / (every as f64 * dt_phys)).round() as usize).max(1);
    let ned: Vec<_> = samples.iter().map(to_ned).collect();
    let mut epochs = Vec::new();
    let mut truth = Vec::new();
    for k in (0..ned.len()).step_by(per_epoch) {
        let imu = if k == 0 {
            vec![]
        } else {
            (k - per_epoch..k)
                .map(|j| ImuMeasurement {
                    dt: samples[j + 1].t - samples[j].t,
                    accel: ned[j].2,
                    gyro: ned[j].3,
                })
                .collect()
        };
        epochs.push(GraphEpoch {
            t: samples[k].t,
            imu,
            gnss: Some(GnssPosition {
                pos: ned[k].0,
                sigma: Vector3::repeat(0.02),
            }),
            vehicle: Default::default(),
        });
        truth.push(ned[k].0);
    }
    let (p0, q0, _, _) = ned[0];
    let v0 = (ned[1].0 - ned[0].0) / (samples[1].t - samples[0].t);
    let problem = GraphProblem {
        gravity: Vector3::new(0.0, 0.0, 9.81),
        omega_coriolis: Vector3::zeros(),
        lever_arm: Vector3::zeros(),
        noise: ImuNoise {
            gyro_sigma: 1e-3,
            accel_sigma: 1e-2,
            gyro_bias_rw: 1e-5,
            accel_bias_rw: 1e-4,
            integration_sigma: 1e-4,
        },
        initial: GraphState {
            t: samples[0].t,
            pos: p0,
            vel: v0,
            att: q0,
            gyro_bias: Vector3::zeros(),
            accel_bias: Vector3::zeros(),
        },
        prior: PriorSigmas {
            pos: 0.02,
            vel: 0.05,
            att: 0.01,
            gyro_bias: 1e-3,
            accel_bias: 1e-2,
        },
        epochs,
        odometer_scale_sigma: None,
    };
    let sol = PyGtsam.solve(&problem, SolveMode::Batch)?;
    let err = sol
        .states
        .iter()
        .zip(&truth)
        .map(|(s, p)| (s.pos - p).norm())
        .fold(0.0, f64::max);
    println!(
        "GTSAM: {} states, {} CombinedImuFactors over {} IMU samples, {} GPS factors, Levenberg-Marquardt: final error {:.3}, largest position error vs MuJoCo truth {:.3} m",
        sol.states.len(),
        sol.states.len() - 1,
        problem.epochs.iter().map(|e| e.imu.len()).sum::<usize>(),
        problem.epochs.len(),
        sol.error,
        err
    );
    Ok(())
}
