//! The factor-graph backend on the real GTSAM 4.3: its official Python bindings in an
//! interpreter embedded with pyo3 (the `gtsam` feature).

use nalgebra::{Matrix3, SMatrix, UnitQuaternion, Vector3};
use pyo3::prelude::*;
use std::ffi::CString;

use crate::graph::*;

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
        let c = &e.vehicle;
        let pr_ok = |p: &PointRate| p.point.iter().chain(p.rate.iter()).all(|x| x.is_finite());
        let pos = |s: f64| s.is_finite() && s > 0.0;
        if c.nhc
            .is_some_and(|(p, s)| !(pr_ok(&p) && s.iter().all(|x| pos(*x))))
            || c.zupt.is_some_and(|s| !pos(s))
            || c.zaru
                .is_some_and(|(b, s)| !(b.iter().all(|x| x.is_finite()) && pos(s)))
            || c.odometer
                .is_some_and(|(p, u, s)| !(pr_ok(&p) && u.is_finite() && pos(s)))
        {
            return Err(bad(
                "vehicle constraint not finite or standard deviation not positive",
            ));
        }
        if c.odometer.is_some() && problem.odometer_scale_sigma.is_none_or(|s| !pos(s)) {
            return Err(bad(
                "odometer factor without a positive odometer scale-factor prior",
            ));
        }
    }
    Ok(())
}

/// A covariance in GTSAM's tangent coordinates of (Pose3, velocity) at attitude `att` as a
/// [`NavCovariance`]. GTSAM moves a Pose3 by `ξ = [ξ_r, ξ_t]` as `(R Exp(ξ_r), t + R ξ_t)` to first
/// order (its translation tangent is in the body frame) and a velocity by adding `ξ_v`; the true
/// state is the solution moved by `ξ`, so `δr = -R ξ_t`, `δv = -ξ_v`, `φ = R ξ_r`.
fn nav_covariance(tangent: &SMatrix<f64, 9, 9>, att: &UnitQuaternion<f64>) -> NavCovariance {
    let r = att.to_rotation_matrix().into_inner();
    let mut t = SMatrix::<f64, 9, 9>::zeros();
    t.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-r));
    t.fixed_view_mut::<3, 3>(3, 6).copy_from(&(-Matrix3::identity()));
    t.fixed_view_mut::<3, 3>(6, 0).copy_from(&r);
    let c = t * tangent * t.transpose();
    (c + c.transpose()) * 0.5
}

/// The backend's flat row-major 9x9 tangent-coordinate covariances (one per state) as
/// [`NavCovariance`]s; a covariance that is not finite or has a negative variance is an error,
/// not a row of NaN in the solution.
pub(crate) fn covariances_from_backend(
    flat: &[f64],
    states: &[GraphState],
) -> Result<Vec<NavCovariance>, GraphError> {
    if flat.len() != 81 * states.len() {
        return Err(GraphError::Backend(format!(
            "backend returned {} covariance values for {} states",
            flat.len(),
            states.len()
        )));
    }
    flat.chunks_exact(81)
        .zip(states)
        .enumerate()
        .map(|(k, (c, s))| {
            let m = SMatrix::<f64, 9, 9>::from_row_slice(c);
            if !m.iter().all(|x| x.is_finite()) || (0..9).any(|i| m[(i, i)] < 0.0) {
                return Err(GraphError::Backend(format!(
                    "marginal covariance of state {k} (t = {} s) is not a covariance",
                    s.t
                )));
            }
            Ok(nav_covariance(&m, &s.att))
        })
        .collect()
}

/// The backend's Python module, loaded into the embedded interpreter.
pub(crate) fn backend_module(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    let sys = py.import("sys")?;
    let path = sys.getattr("path")?;
    if !path.contains(PY_SITE)? {
        path.call_method1("insert", (0, PY_SITE))?;
    }
    let code = CString::new(BACKEND_PY).expect("backend source has no NUL");
    PyModule::from_code(py, &code, c"vimu_gtsam_backend.py", c"vimu_gtsam_backend")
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
        let Flattened {
            imu,
            imu_start,
            gnss,
            nhc,
            zupt,
            zaru,
            odo,
        } = Flattened::of(p);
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

        type Flat = (Vec<f64>, Vec<f64>, f64, Option<f64>);
        let (flat, cov, error, odometer_scale): Flat = Python::attach(|py| -> PyResult<Flat> {
            let kw = pyo3::types::PyDict::new(py);
            kw.set_item("nhc", nhc)?;
            kw.set_item("zupt", zupt)?;
            kw.set_item("zaru", zaru)?;
            kw.set_item("odometer", odo)?;
            kw.set_item("scale_sigma", p.odometer_scale_sigma.unwrap_or(0.0))?;
            backend_module(py)?
                .getattr("solve")?
                .call(
                    (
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
                    ),
                    Some(&kw),
                )?
                .extract()
        })
        .map_err(py_err)?;

        let states = states_from_backend(p, &flat)?;
        let covariances = covariances_from_backend(&cov, &states)?;
        Ok(GraphSolution {
            states,
            covariances,
            error,
            odometer_scale,
        })
    }
}

/// The problem's epochs as the flat arrays the Python backend takes.
struct Flattened {
    /// Per IMU sample [dt, accel(3), gyro(3)]; `imu_start[k]` is epoch k's first sample.
    imu: Vec<f64>,
    imu_start: Vec<usize>,
    /// Per epoch [valid, pos(3), σ(3)].
    gnss: Vec<f64>,
    /// Per epoch: NHC [valid, w(3), l(3), σ_lat, σ_vert]; ZUPT [valid, σ]; ZARU [valid,
    /// bias(3), σ]; odometer [valid, u, w(3), l(3), σ].
    nhc: Vec<f64>,
    zupt: Vec<f64>,
    zaru: Vec<f64>,
    odo: Vec<f64>,
}

impl Flattened {
    fn of(p: &GraphProblem) -> Self {
        let mut imu = Vec::new();
        let mut imu_start = vec![0usize];
        let mut gnss = Vec::with_capacity(7 * p.epochs.len());
        let (mut nhc, mut zupt, mut odo, mut zaru) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for e in &p.epochs {
            let c = &e.vehicle;
            let pr = |p: &PointRate| p.rate.iter().chain(p.point.iter()).copied().collect::<Vec<f64>>();
            match &c.nhc {
                Some((p, s)) => {
                    nhc.push(1.0);
                    nhc.extend(pr(p));
                    nhc.extend(s);
                }
                None => nhc.extend([0.0; 9]),
            }
            zupt.extend(match c.zupt {
                Some(s) => [1.0, s],
                None => [0.0, 1.0],
            });
            zaru.extend(match c.zaru {
                Some((b, s)) => [1.0, b.x, b.y, b.z, s],
                None => [0.0, 0.0, 0.0, 0.0, 1.0],
            });
            match &c.odometer {
                Some((p, u, s)) => {
                    odo.extend([1.0, *u]);
                    odo.extend(pr(p));
                    odo.push(*s);
                }
                None => odo.extend([0.0; 9]),
            }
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
        Flattened {
            imu,
            imu_start,
            gnss,
            nhc,
            zupt,
            zaru,
            odo,
        }
    }
}

/// The backend's 16 values per epoch (position, velocity, attitude quaternion, biases).
fn states_from_backend(p: &GraphProblem, flat: &[f64]) -> Result<Vec<GraphState>, GraphError> {
    if flat.len() != 16 * p.epochs.len() {
        return Err(GraphError::Backend(format!(
            "backend returned {} values for {} epochs",
            flat.len(),
            p.epochs.len()
        )));
    }
    Ok(p.epochs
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
        .collect())
}

#[cfg(test)]
pub(crate) mod tests {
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
                        vehicle: EpochConstraints::default(),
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
                odometer_scale_sigma: None,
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

    /// A graph with the smoother's variables (Pose3 X(k), velocity V(k)) whose factors are
    /// all linear in the navigation-frame error state, built at its exact solution (zero
    /// residual): isotropic pose priors (isotropic, so that their meaning does not depend on
    /// GTSAM's tangent convention), GPS fixes with a lever arm and anisotropic sigmas, a velocity
    /// prior and velocity differences, and a custom factor tying each position to the
    /// previous one through the velocity (`t_k - t_{k-1} - v_{k-1} dt`).
    const LINEAR_GRAPH_PY: &str = r#"
import numpy as np
import gtsam
from gtsam.symbol_shorthand import X, V

def run(backend, quats, pos, vel, lever, s_rot, s_pos, s_gps, s_vel0, s_dv, s_link, dt):
    n = len(pos)
    lever = np.array(lever)
    pos = [np.array(p) for p in pos]
    vel = [np.array(v) for v in vel]
    rot = [gtsam.Rot3.Quaternion(*q) for q in quats]
    graph = gtsam.NonlinearFactorGraph()
    values = gtsam.Values()
    for k in range(n):
        values.insert(X(k), gtsam.Pose3(rot[k], pos[k]))
        values.insert(V(k), vel[k])
        graph.add(gtsam.PriorFactorPose3(X(k), values.atPose3(X(k)),
                  gtsam.noiseModel.Diagonal.Sigmas(np.array([s_rot] * 3 + [s_pos] * 3))))
        graph.add(gtsam.GPSFactorArm(X(k), pos[k] + rot[k].matrix() @ lever, lever,
                  gtsam.noiseModel.Diagonal.Sigmas(np.array(s_gps))))
    graph.add(gtsam.PriorFactorVector(V(0), vel[0], gtsam.noiseModel.Isotropic.Sigma(3, s_vel0)))

    def link(offset):
        def error(this, v, H):
            a, b = v.atPose3(this.keys()[0]), v.atPose3(this.keys()[1])
            va = v.atVector(this.keys()[2])
            if H is not None:
                # d translation / d tangent = [0, R] in GTSAM's body-frame translation tangent.
                H[0] = np.hstack([np.zeros((3, 3)), -a.rotation().matrix()])
                H[1] = np.hstack([np.zeros((3, 3)), b.rotation().matrix()])
                H[2] = -dt * np.eye(3)
            return b.translation() - a.translation() - va * dt - offset
        return error

    for k in range(1, n):
        graph.add(gtsam.BetweenFactorVector(V(k - 1), V(k), vel[k] - vel[k - 1],
                  gtsam.noiseModel.Diagonal.Sigmas(np.array(s_dv))))
        graph.add(gtsam.CustomFactor(gtsam.noiseModel.Isotropic.Sigma(3, s_link), [X(k - 1), X(k), V(k - 1)],
                  link(pos[k] - pos[k - 1] - vel[k - 1] * dt)))
    result = gtsam.LevenbergMarquardtOptimizer(graph, values).optimize()
    batch = backend.epoch_covariances(backend.joint_marginals(graph, result), n)
    isam = gtsam.ISAM2()
    isam.update(graph, values)
    incremental = backend.epoch_covariances(backend.joint_marginals(None, None, isam), n)
    qr = backend.epoch_covariances(backend.qr_marginals(graph, result), n)
    return batch, incremental, qr, graph.error(result)
"#;

    fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
        Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
    }

    /// The linear graph's data: states at the solution, lever arm, sigmas.
    pub(crate) struct LinearGraph {
        pub(crate) states: Vec<GraphState>,
        dt: f64,
        lever: Vector3<f64>,
        s_rot: f64,
        s_pos: f64,
        s_gps: Vector3<f64>,
        s_vel0: f64,
        s_dv: Vector3<f64>,
        s_link: f64,
    }

    /// A factor's rows: (first column, 3x3 block) pairs, and the sigma of each row.
    type Rows = (Vec<(usize, Matrix3<f64>)>, Vector3<f64>);

    impl LinearGraph {
        pub(crate) fn new() -> Self {
            let dt = 1.0;
            let rpy_deg: [(f64, f64, f64); 4] = [
                (5.0, 0.0, 30.0),
                (-3.0, 0.0, 120.0),
                (2.0, 4.0, -150.0),
                (0.0, 0.0, -60.0),
            ];
            let states = rpy_deg
                .iter()
                .enumerate()
                .map(|(k, &(r, p, y))| {
                    let kf = k as f64;
                    GraphState {
                        t: kf * dt,
                        pos: Vector3::new(10.0 * kf, 3.0 * kf, -0.5 * kf),
                        vel: Vector3::new(10.0, 3.0 + 0.1 * kf, -0.5),
                        att: UnitQuaternion::from_euler_angles(
                            r.to_radians(),
                            p.to_radians(),
                            y.to_radians(),
                        ),
                        gyro_bias: Vector3::zeros(),
                        accel_bias: Vector3::zeros(),
                    }
                })
                .collect();
            LinearGraph {
                states,
                dt,
                lever: Vector3::new(0.5, -0.3, -1.2),
                s_rot: 0.02,
                s_pos: 0.5,
                s_gps: Vector3::new(0.02, 0.03, 0.05),
                s_vel0: 0.1,
                s_dv: Vector3::new(0.01, 0.02, 0.03),
                s_link: 0.05,
            }
        }

        /// GTSAM's batch, ISAM2 and QR covariances through the backend's extraction, and the
        /// graph's error at the batch result.
        pub(crate) fn gtsam(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>, f64) {
            let v3 = |v: &Vector3<f64>| v.as_slice().to_vec();
            let quats: Vec<Vec<f64>> = self
                .states
                .iter()
                .map(|s| {
                    let q = s.att.quaternion();
                    vec![q.w, q.i, q.j, q.k]
                })
                .collect();
            Python::attach(|py| {
                // First: loading the backend puts gtsam and numpy on the path.
                let backend = backend_module(py)?;
                let code = CString::new(LINEAR_GRAPH_PY).unwrap();
                let test = PyModule::from_code(py, &code, c"linear_graph.py", c"linear_graph")?;
                test.getattr("run")?
                    .call1((
                        backend,
                        quats,
                        self.states.iter().map(|s| v3(&s.pos)).collect::<Vec<_>>(),
                        self.states.iter().map(|s| v3(&s.vel)).collect::<Vec<_>>(),
                        v3(&self.lever),
                        self.s_rot,
                        self.s_pos,
                        v3(&self.s_gps),
                        self.s_vel0,
                        v3(&self.s_dv),
                        self.s_link,
                        self.dt,
                    ))?
                    .extract()
            })
            .unwrap()
        }

        /// The same factors by hand in the EKF's error state [δr, δv, φ] of every epoch (true =
        /// estimate - δr, estimate - δv, exp(φ×) R̂): `(JᵀΣ⁻¹J)⁻¹`.
        pub(crate) fn covariance(&self) -> nalgebra::DMatrix<f64> {
            let n = self.states.len();
            let i3 = Matrix3::identity();
            let col = |k: usize, block: usize| 9 * k + 3 * block;
            let mut rows: Vec<Rows> = Vec::new();
            for (k, s) in self.states.iter().enumerate() {
                let r = s.att.to_rotation_matrix().into_inner();
                // Pose prior: rotation tangent R̂ᵀφ, translation tangent -R̂ᵀδr.
                rows.push((vec![(col(k, 2), r.transpose())], Vector3::repeat(self.s_rot)));
                rows.push((vec![(col(k, 0), -r.transpose())], Vector3::repeat(self.s_pos)));
                // Antenna r + R l: -δr + φ × (R̂ l).
                rows.push((
                    vec![(col(k, 0), -i3), (col(k, 2), -skew(&(r * self.lever)))],
                    self.s_gps,
                ));
            }
            rows.push((vec![(col(0, 1), -i3)], Vector3::repeat(self.s_vel0)));
            for k in 1..n {
                rows.push((vec![(col(k, 1), -i3), (col(k - 1, 1), i3)], self.s_dv));
                let link = vec![
                    (col(k, 0), -i3),
                    (col(k - 1, 0), i3),
                    (col(k - 1, 1), i3 * self.dt),
                ];
                rows.push((link, Vector3::repeat(self.s_link)));
            }
            let mut j = nalgebra::DMatrix::<f64>::zeros(3 * rows.len(), 9 * n);
            for (i, (blocks, sigma)) in rows.iter().enumerate() {
                for (c, m) in blocks {
                    for a in 0..3 {
                        for b in 0..3 {
                            j[(3 * i + a, c + b)] += m[(a, b)] / sigma[a];
                        }
                    }
                }
            }
            (j.transpose() * &j).cholesky().unwrap().inverse()
        }
    }

    #[test]
    fn marginals_match_the_hand_solved_covariance_of_a_linear_graph() {
        let g = LinearGraph::new();
        let (batch, incremental, qr, error) = g.gtsam();
        assert!(error < 1e-20, "the graph is not at its solution: error {error}");
        let expected = g.covariance();
        for (name, flat) in [("batch", &batch), ("ISAM2", &incremental), ("QR", &qr)] {
            let got = covariances_from_backend(flat, &g.states).unwrap();
            for (k, c) in got.iter().enumerate() {
                let e = expected.view((9 * k, 9 * k), (9, 9));
                for a in 0..9 {
                    for b in 0..9 {
                        let rel = (c[(a, b)] - e[(a, b)]).abs() / (e[(a, a)] * e[(b, b)]).sqrt();
                        assert!(
                            rel < 1e-9,
                            "{name} epoch {k} ({a}, {b}): {} against {} (relative {rel:e})",
                            c[(a, b)],
                            e[(a, b)]
                        );
                    }
                }
            }
        }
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
