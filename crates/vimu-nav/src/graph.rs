//! The factor-graph smoother's boundary: a problem in a locally level navigation frame, and a
//! backend that solves it.
//!
//! GTSAM's C++ headers cannot be had on the machines this project targets (no Debian package,
//! no crate, and the PyPI wheels ship the compiled library without headers), so the one
//! backend today, [`PyGtsam`], drives the real GTSAM 4.3 through its official Python bindings
//! in an interpreter embedded with pyo3. Everything GTSAM-specific sits behind
//! [`FactorGraphBackend`], so a cxx backend can replace it where the headers exist.

use nalgebra::{UnitQuaternion, Vector3};
use pyo3::prelude::*;
use std::ffi::CString;

/// Continuous-time IMU noise for preintegration, SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuNoise {
    /// Gyro white-noise density, rad/s/√Hz.
    pub gyro_sigma: f64,
    /// Accelerometer white-noise density, m/s²/√Hz.
    pub accel_sigma: f64,
    /// Gyro bias random walk, rad/s/√s.
    pub gyro_bias_rw: f64,
    /// Accelerometer bias random walk, m/s²/√s.
    pub accel_bias_rw: f64,
    /// Integration uncertainty of position from velocity, m/s/√Hz.
    pub integration_sigma: f64,
}

/// One IMU sample as preintegration consumes it: the interval and the rates held over it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuMeasurement {
    pub dt: f64,
    pub accel: Vector3<f64>,
    pub gyro: Vector3<f64>,
}

/// A GNSS antenna position in the navigation frame with its standard deviations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GnssPosition {
    pub pos: Vector3<f64>,
    pub sigma: Vector3<f64>,
}

/// A graph state: one is created at each epoch.
#[derive(Clone, Debug, PartialEq)]
pub struct GraphEpoch {
    pub t: f64,
    /// IMU samples from the previous epoch up to this one (empty for the first epoch).
    pub imu: Vec<ImuMeasurement>,
    pub gnss: Option<GnssPosition>,
}

/// The state at an epoch: pose, velocity, biases.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraphState {
    pub t: f64,
    /// Position of the IMU in the navigation frame, m.
    pub pos: Vector3<f64>,
    pub vel: Vector3<f64>,
    /// Body-to-navigation attitude.
    pub att: UnitQuaternion<f64>,
    pub gyro_bias: Vector3<f64>,
    pub accel_bias: Vector3<f64>,
}

/// Standard deviations of the prior on the first state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PriorSigmas {
    pub pos: f64,
    pub vel: f64,
    pub att: f64,
    pub gyro_bias: f64,
    pub accel_bias: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct GraphProblem {
    /// Gravity vector in the navigation frame (for NED: [0, 0, +g]), m/s².
    pub gravity: Vector3<f64>,
    /// Rotation rate of the navigation frame used for Coriolis compensation, rad/s.
    pub omega_coriolis: Vector3<f64>,
    /// GNSS antenna position in the body frame, relative to the IMU, m.
    pub lever_arm: Vector3<f64>,
    pub noise: ImuNoise,
    /// The prior on the first state; its `t` is ignored.
    pub initial: GraphState,
    pub prior: PriorSigmas,
    pub epochs: Vec<GraphEpoch>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveMode {
    /// Build the whole graph, then Levenberg-Marquardt.
    Batch,
    /// ISAM2, one update per epoch; the result is its final estimate.
    Incremental,
}

#[derive(Clone, Debug, PartialEq)]
pub struct GraphSolution {
    pub states: Vec<GraphState>,
    /// Total weighted squared error of all factors at the solution.
    pub error: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    #[error("graph problem has no epochs")]
    Empty,
    #[error("epoch {index}: {what}")]
    BadEpoch { index: usize, what: String },
    #[error("GTSAM (through Python) failed: {0}. If gtsam cannot be imported, run `make setup`")]
    Backend(String),
}

pub trait FactorGraphBackend {
    fn solve(&self, problem: &GraphProblem, mode: SolveMode) -> Result<GraphSolution, GraphError>;

    /// Like [`FactorGraphBackend::solve`], starting the optimizer from `guess` (one state per
    /// epoch) instead of states dead-reckoned from the prior: a long low-cost IMU run
    /// dead-reckoned for minutes is too far from the solution for Levenberg-Marquardt.
    fn solve_from(
        &self,
        problem: &GraphProblem,
        mode: SolveMode,
        guess: &[GraphState],
    ) -> Result<GraphSolution, GraphError>;
}

/// The real GTSAM 4.3 through its Python bindings, in an embedded interpreter.
#[derive(Clone, Copy, Debug, Default)]
pub struct PyGtsam;

const BACKEND_PY: &str = include_str!("gtsam_backend.py");
/// Where `scripts/setup.sh` installed gtsam and numpy; baked in by the build script so that
/// nobody sets PYTHONPATH.
const PY_SITE: &str = env!("VIMU_PY_SITE");

fn py_err(e: PyErr) -> GraphError {
    GraphError::Backend(e.to_string())
}

fn check(problem: &GraphProblem) -> Result<(), GraphError> {
    if problem.epochs.is_empty() {
        return Err(GraphError::Empty);
    }
    for (i, e) in problem.epochs.iter().enumerate() {
        let bad = |what: &str| GraphError::BadEpoch {
            index: i,
            what: what.into(),
        };
        if i > 0 && e.t <= problem.epochs[i - 1].t {
            return Err(bad("time does not increase"));
        }
        if i > 0 && e.imu.is_empty() {
            return Err(bad("no IMU samples since the previous epoch"));
        }
        for m in &e.imu {
            if !(m.dt > 0.0 && m.dt.is_finite() && m.accel.iter().chain(m.gyro.iter()).all(|v| v.is_finite()))
            {
                return Err(bad(
                    "IMU sample with a non-positive interval or a non-finite value",
                ));
            }
        }
        if let Some(g) = &e.gnss
            && !(g.pos.iter().all(|v| v.is_finite()) && g.sigma.iter().all(|s| *s > 0.0 && s.is_finite()))
        {
            return Err(bad("GNSS position not finite or standard deviation not positive"));
        }
    }
    Ok(())
}

fn flat_state(s: &GraphState) -> Vec<f64> {
    let q = s.att.quaternion();
    let mut v: Vec<f64> = s.pos.iter().chain(s.vel.iter()).copied().collect();
    v.extend([q.w, q.i, q.j, q.k]);
    v.extend(s.gyro_bias.iter().chain(s.accel_bias.iter()));
    v
}

impl FactorGraphBackend for PyGtsam {
    fn solve(&self, p: &GraphProblem, mode: SolveMode) -> Result<GraphSolution, GraphError> {
        self.run(p, mode, None)
    }

    fn solve_from(
        &self,
        p: &GraphProblem,
        mode: SolveMode,
        guess: &[GraphState],
    ) -> Result<GraphSolution, GraphError> {
        if guess.len() != p.epochs.len() {
            return Err(GraphError::BadEpoch {
                index: guess.len().min(p.epochs.len()),
                what: format!("{} initial guesses for {} epochs", guess.len(), p.epochs.len()),
            });
        }
        self.run(p, mode, Some(guess))
    }
}

impl PyGtsam {
    fn run(
        &self,
        p: &GraphProblem,
        mode: SolveMode,
        guess: Option<&[GraphState]>,
    ) -> Result<GraphSolution, GraphError> {
        check(p)?;
        let guess: Option<Vec<f64>> = guess.map(|g| g.iter().flat_map(flat_state).collect());
        let mut imu = Vec::new();
        let mut imu_start = vec![0usize];
        let mut gnss = Vec::with_capacity(7 * p.epochs.len());
        for e in &p.epochs {
            for m in &e.imu {
                imu.push(m.dt);
                imu.extend(m.accel.iter().chain(m.gyro.iter()));
            }
            imu_start.push(imu.len() / 7);
            match &e.gnss {
                Some(g) => {
                    gnss.push(1.0);
                    gnss.extend(g.pos.iter().chain(g.sigma.iter()));
                }
                None => gnss.extend([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0]),
            }
        }
        let init = flat_state(&p.initial);
        let pr = &p.prior;
        let init_sigma = vec![pr.pos, pr.vel, pr.att, pr.gyro_bias, pr.accel_bias];
        let n = &p.noise;
        let noise = vec![
            n.gyro_sigma,
            n.accel_sigma,
            n.gyro_bias_rw,
            n.accel_bias_rw,
            n.integration_sigma,
        ];
        let times: Vec<f64> = p.epochs.iter().map(|e| e.t).collect();
        let mode_s = match mode {
            SolveMode::Batch => "batch",
            SolveMode::Incremental => "incremental",
        };

        let (flat, error): (Vec<f64>, f64) = Python::attach(|py| -> PyResult<(Vec<f64>, f64)> {
            let sys = py.import("sys")?;
            let path = sys.getattr("path")?;
            if !path.contains(PY_SITE)? {
                path.call_method1("insert", (0, PY_SITE))?;
            }
            let code = CString::new(BACKEND_PY).expect("backend source has no NUL");
            let module = PyModule::from_code(py, &code, c"vimu_gtsam_backend.py", c"vimu_gtsam_backend")?;
            module
                .getattr("solve")?
                .call1((
                    mode_s,
                    p.gravity.as_slice().to_vec(),
                    p.omega_coriolis.as_slice().to_vec(),
                    noise,
                    p.lever_arm.as_slice().to_vec(),
                    init,
                    init_sigma,
                    times,
                    imu_start,
                    imu,
                    gnss,
                    guess,
                ))?
                .extract()
        })
        .map_err(py_err)?;

        if flat.len() != 16 * p.epochs.len() {
            return Err(GraphError::Backend(format!(
                "backend returned {} values for {} epochs",
                flat.len(),
                p.epochs.len()
            )));
        }
        let states = p
            .epochs
            .iter()
            .zip(flat.chunks_exact(16))
            .map(|(e, c)| GraphState {
                t: e.t,
                pos: Vector3::new(c[0], c[1], c[2]),
                vel: Vector3::new(c[3], c[4], c[5]),
                att: UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(c[6], c[7], c[8], c[9])),
                gyro_bias: Vector3::new(c[10], c[11], c[12]),
                accel_bias: Vector3::new(c[13], c[14], c[15]),
            })
            .collect();
        Ok(GraphSolution { states, error })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.8;

    fn noise() -> ImuNoise {
        ImuNoise {
            gyro_sigma: 1e-4,
            accel_sigma: 1e-3,
            gyro_bias_rw: 1e-6,
            accel_bias_rw: 1e-5,
            integration_sigma: 1e-6,
        }
    }

    /// A constant-speed, constant-yaw-rate turn in NED: closed-form truth for every quantity.
    /// Speed `v` along body x, yaw rate `w` about body z (down), level attitude.
    struct Turn {
        v: f64,
        w: f64,
    }

    impl Turn {
        fn pos(&self, t: f64) -> Vector3<f64> {
            let r = self.v / self.w;
            Vector3::new(r * (self.w * t).sin(), r * (1.0 - (self.w * t).cos()), 0.0)
        }
        fn att(&self, t: f64) -> UnitQuaternion<f64> {
            UnitQuaternion::from_euler_angles(0.0, 0.0, self.w * t)
        }
        fn vel(&self, t: f64) -> Vector3<f64> {
            self.att(t) * Vector3::new(self.v, 0.0, 0.0)
        }
        fn problem(&self, seconds: usize, rate: usize, lever: Vector3<f64>) -> GraphProblem {
            // Specific force in the body: centripetal acceleration to the right, minus gravity.
            let meas = ImuMeasurement {
                dt: 1.0 / rate as f64,
                accel: Vector3::new(0.0, self.w * self.v, -G),
                gyro: Vector3::new(0.0, 0.0, self.w),
            };
            let epochs = (0..=seconds)
                .map(|k| {
                    let t = k as f64;
                    GraphEpoch {
                        t,
                        imu: if k == 0 { vec![] } else { vec![meas; rate] },
                        gnss: Some(GnssPosition {
                            pos: self.pos(t) + self.att(t) * lever,
                            sigma: Vector3::repeat(0.02),
                        }),
                    }
                })
                .collect();
            GraphProblem {
                gravity: Vector3::new(0.0, 0.0, G),
                omega_coriolis: Vector3::zeros(),
                lever_arm: lever,
                noise: noise(),
                initial: GraphState {
                    t: 0.0,
                    pos: self.pos(0.0),
                    vel: self.vel(0.0),
                    att: self.att(0.0),
                    gyro_bias: Vector3::zeros(),
                    accel_bias: Vector3::zeros(),
                },
                prior: PriorSigmas {
                    pos: 0.01,
                    vel: 0.01,
                    att: 1e-3,
                    gyro_bias: 1e-3,
                    accel_bias: 1e-2,
                },
                epochs,
            }
        }
    }

    fn max_errors(turn: &Turn, sol: &GraphSolution) -> (f64, f64, f64) {
        let mut e = (0.0f64, 0.0f64, 0.0f64);
        for s in &sol.states {
            e.0 = e.0.max((s.pos - turn.pos(s.t)).norm());
            e.1 = e.1.max((s.vel - turn.vel(s.t)).norm());
            e.2 = e.2.max(s.att.angle_to(&turn.att(s.t)));
        }
        e
    }

    #[test]
    fn batch_smoother_recovers_an_analytic_turn_with_lever_arm() {
        let turn = Turn { v: 10.0, w: 0.1 };
        let p = turn.problem(20, 100, Vector3::new(0.5, -0.2, -1.0));
        let sol = PyGtsam.solve(&p, SolveMode::Batch).unwrap();
        assert_eq!(sol.states.len(), 21);
        let (ep, ev, ea) = max_errors(&turn, &sol);
        assert!(
            ep < 0.01 && ev < 0.01 && ea < 1e-3,
            "pos {ep} m, vel {ev} m/s, att {ea} rad"
        );
        assert!(sol.error.is_finite());
    }

    #[test]
    fn incremental_matches_batch() {
        let turn = Turn { v: 8.0, w: -0.05 };
        let p = turn.problem(10, 50, Vector3::zeros());
        let a = PyGtsam.solve(&p, SolveMode::Batch).unwrap();
        let b = PyGtsam.solve(&p, SolveMode::Incremental).unwrap();
        for (x, y) in a.states.iter().zip(&b.states) {
            assert!((x.pos - y.pos).norm() < 5e-3, "{} vs {}", x.pos, y.pos);
        }
        let (ep, _, _) = max_errors(&turn, &b);
        assert!(ep < 0.01, "{ep}");
    }

    #[test]
    fn malformed_problems_are_errors() {
        let turn = Turn { v: 5.0, w: 0.1 };
        let mut p = turn.problem(3, 10, Vector3::zeros());
        p.epochs[2].imu.clear();
        assert!(matches!(
            PyGtsam.solve(&p, SolveMode::Batch),
            Err(GraphError::BadEpoch { index: 2, .. })
        ));
        let mut p = turn.problem(3, 10, Vector3::zeros());
        p.epochs[1].gnss.as_mut().unwrap().sigma.x = 0.0;
        assert!(matches!(
            PyGtsam.solve(&p, SolveMode::Batch),
            Err(GraphError::BadEpoch { index: 1, .. })
        ));
        p.epochs.clear();
        assert!(matches!(
            PyGtsam.solve(&p, SolveMode::Batch),
            Err(GraphError::Empty)
        ));
    }
}
