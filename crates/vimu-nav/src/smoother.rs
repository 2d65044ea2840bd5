//! The factor-graph smoother: GTSAM 4.3 (through [`crate::graph`]) with combined IMU
//! preintegration factors between GNSS epochs, GNSS position factors with the antenna lever
//! arm, priors on the first state, batch Levenberg-Marquardt or ISAM2.
//!
//! **The approximation.** GTSAM's preintegration integrates `Ṙ = R [ω×]`, `v̇ = R f + g` in a
//! Cartesian frame with one constant gravity vector. vimu's navigation frame is the local NED
//! frame of the current position on the rotating WGS84 Earth. The graph works in the NED
//! *tangent frame* `t` at the initial position, fixed to the Earth; there the exact equations
//! are `Ṙ = R [ω_ib×] - [ω_ie^t×] R` and `v̇ = R f - 2 ω_ie^t × v + g^t(r)`, with `g^t(r)`
//! normal gravity at `r` (direction and magnitude change along the route: 1.6e-4 rad and a
//! horizontal 1.5e-3 m/s² per km). Two ways to meet GTSAM's model are offered:
//!
//! * [`EarthHandling::Compensated`] (default): each IMU sample is corrected before
//!   preintegration, `ω' = ω - Rᵀ ω_ie^t` and `f' = f + Rᵀ (g^t(r) - g₀ - 2 ω_ie^t × v)`, with
//!   `R, r, v` from the forward EKF run (errors of that reference enter only through Earth-rate
//!   and Coriolis-size terms); GTSAM then runs with `g₀` and no Coriolis, and its model is
//!   exact up to that reference's error.
//! * [`EarthHandling::Coriolis`]: the raw samples, GTSAM's own `omega_coriolis = ω_ie^t`
//!   (GTSAM treats the navigation frame as rotating at that rate, which is what the Earth-fixed
//!   tangent frame does), and one gravity vector `[0, 0, γ]` with γ at the route's mean
//!   latitude and height: the gravity direction and magnitude change along the route are
//!   left out.
//!
//! The figure each costs is measured in the tests (ideal IMU of a simulated drive).
//!
//! GTSAM's IMU factor models biases as random walks: the GM driving noise of the filter's
//! model is used as the walk density. It has no scale-factor states. Output at the IMU rate:
//! from each solved epoch the vimu-core mechanization runs to the next with the epoch's
//! biases removed, and the mismatch at the next epoch is spread linearly over the interval.
//!
//! **Deviations.** Each epoch's marginal covariance (GTSAM's Marginals after Levenberg-Marquardt,
//! ISAM2's own joint marginals) arrives from [`crate::graph`] in the EKF's error state of the
//! tangent frame, is turned into the local NED frame at the epoch and into deviations by the
//! EKF's own rule ([`SampleStd::from_covariance`]). Between epochs, which are at most about
//! 1.5 s apart because gaps get states without a fix, the covariance is interpolated linearly
//! in time, as the RTS smoother does between its checkpoints.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use vimu_core::attitude::{attitude_error, quat_from_rotvec};
use vimu_core::earth::{
    dcm_ecef_to_ned, ecef_to_geodetic, from_ned_offset, geodetic_to_ecef, ned_offset, normal_gravity,
    wgs84::OMEGA_IE,
};
use vimu_core::{Geodetic, IncrementSample, Mechanizer, NavState};
use vimu_io::GnssFix;

use crate::constraints::{Constraints, StaticDetector, Zupt};
use crate::ekf::{EkfConfig, Mat9, run_ekf};
use crate::graph::{
    EpochConstraints, FactorGraphBackend, GnssPosition, GraphEpoch, GraphProblem, GraphSolution, GraphState,
    ImuMeasurement, ImuNoise, NavCovariance, PointRate, PriorSigmas, SolveMode,
};
use crate::input::ImuErrors;
use crate::input::{InitialState, in_outage};
use crate::solution::{NavSample, SampleStd};
use crate::{ImuStochastic, NavError};

/// How the Earth's rotation and gravity field meet GTSAM's fixed-gravity model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EarthHandling {
    Compensated,
    Coriolis,
}

vimu_core::choices!(EarthHandling { Compensated => "compensated", Coriolis => "coriolis" });

#[derive(Clone, Debug, PartialEq)]
pub struct SmootherConfig {
    pub model: ImuStochastic,
    /// Antenna relative to the IMU, body frame, m.
    pub lever_arm: Vector3<f64>,
    pub outages: Vec<(f64, f64)>,
    pub mode: SolveMode,
    pub earth: EarthHandling,
    /// About the longest time between graph states, s: a longer gap between fixes (and the
    /// data after the last one) gets states without a fix, so that every output sample lies
    /// between two solved states that are close in time.
    pub epoch_interval_s: f64,
    /// Land-vehicle constraints, as factors at the graph epochs and in the forward EKF that
    /// gives the initial guess.
    pub constraints: Constraints,
}

impl SmootherConfig {
    pub fn new(model: ImuStochastic, lever_arm: Vector3<f64>) -> Self {
        SmootherConfig {
            model,
            lever_arm,
            outages: Vec::new(),
            mode: SolveMode::Batch,
            earth: EarthHandling::Compensated,
            epoch_interval_s: 1.0,
            constraints: Constraints::default(),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct SmootherOutput {
    /// At the IMU rate from the initial time on.
    pub samples: Vec<NavSample>,
    /// The solved states at the graph epochs, geodetic, with their marginal deviations.
    pub epochs: Vec<NavSample>,
    /// `(t, covariance of δr, δv, φ)` at each epoch, GTSAM's marginal in the EKF's error state
    /// and local NED frame (as [`crate::EkfOutput::covariances`]).
    pub covariances: Vec<(f64, Mat9)>,
    /// Gyro and accelerometer bias at each epoch.
    pub biases: Vec<(Vector3<f64>, Vector3<f64>)>,
    pub gnss_factors: usize,
    /// Factors of NHC, ZUPT and the odometer.
    pub constraint_factors: [usize; 3],
    /// The odometer scale factor, where there is an odometer.
    pub odometer_scale: Option<f64>,
    /// GTSAM's total weighted squared error at the solution.
    pub graph_error: f64,
}

/// The Earth-fixed NED tangent frame at an origin.
struct Tangent {
    r0: Vector3<f64>,
    c_et: Matrix3<f64>,
    w_ie: Vector3<f64>,
}

impl Tangent {
    fn new(o: &Geodetic) -> Self {
        let c_et = dcm_ecef_to_ned(o.lat, o.lon);
        Tangent {
            r0: geodetic_to_ecef(o),
            c_et,
            w_ie: c_et * Vector3::new(0.0, 0.0, OMEGA_IE),
        }
    }
    fn pos(&self, g: &Geodetic) -> Vector3<f64> {
        self.c_et * (geodetic_to_ecef(g) - self.r0)
    }
    fn geodetic(&self, p: &Vector3<f64>) -> Result<Geodetic, NavError> {
        Ok(ecef_to_geodetic(&(self.r0 + self.c_et.transpose() * p))?)
    }
    /// Rotation from the local NED frame at `g` to the tangent frame.
    fn c_nt(&self, g: &Geodetic) -> Matrix3<f64> {
        self.c_et * dcm_ecef_to_ned(g.lat, g.lon).transpose()
    }
    fn rot_nt(&self, g: &Geodetic) -> UnitQuaternion<f64> {
        UnitQuaternion::from_matrix(&self.c_nt(g))
    }
    fn gravity(&self, g: &Geodetic) -> Vector3<f64> {
        self.c_nt(g) * Vector3::new(0.0, 0.0, normal_gravity(g.lat, g.h))
    }
    fn state(&self, s: &NavState) -> (Vector3<f64>, Vector3<f64>, UnitQuaternion<f64>) {
        let q = self.rot_nt(&s.pos);
        (self.pos(&s.pos), q * s.vel_ned, q * s.att)
    }
    /// A covariance of the error state in this frame as one in the local NED frame at `g`.
    fn ned_covariance(&self, c: &NavCovariance, g: &Geodetic) -> Mat9 {
        let c_tn = self.c_nt(g).transpose();
        let mut b = Mat9::zeros();
        for i in 0..3 {
            b.fixed_view_mut::<3, 3>(3 * i, 3 * i).copy_from(&c_tn);
        }
        let p = b * c * b.transpose();
        (p + p.transpose()) * 0.5
    }
    fn nav_state(&self, t: f64, g: &GraphState) -> Result<NavState, NavError> {
        let pos = self.geodetic(&g.pos)?;
        let q = self.rot_nt(&pos).inverse();
        Ok(NavState {
            t,
            pos,
            vel_ned: q * g.vel,
            att: q * g.att,
        })
    }
}

fn max3(v: &Vector3<f64>, floor: f64) -> f64 {
    v.max().max(floor)
}

/// What turning IMU increments into preintegration input needs.
struct GraphInput<'a> {
    imu: &'a [IncrementSample],
    /// First increment after the initial time.
    start: usize,
    /// The forward EKF at the IMU rate, the initial state first.
    reference: &'a [NavSample],
    tan: &'a Tangent,
    /// The gravity vector handed to GTSAM.
    gravity: Vector3<f64>,
    earth: EarthHandling,
}

impl GraphInput<'_> {
    fn incs(&self) -> &[IncrementSample] {
        &self.imu[self.start..]
    }

    /// The increment before `incs()[k]` (the first one repeated where there is none).
    fn previous(&self, k: usize) -> &IncrementSample {
        let incs = self.incs();
        if k > 0 {
            &incs[k - 1]
        } else if self.start > 0 {
            &self.imu[self.start - 1]
        } else {
            &incs[0]
        }
    }

    fn measurement(&self, k: usize) -> ImuMeasurement {
        let s = &self.incs()[k];
        // GTSAM integrates each sample with the rotation at the start of its interval; the
        // rotation (½ Δθ × Δv), sculling and coning terms of the two-sample algorithm turn the
        // increments into the rates that make that exact to second order. Without them a turn
        // at 6 deg/s rectifies into ~5e-4 m/s² of accelerometer error (a yaw offset of a few
        // hundredths of a degree on ideal data).
        let p = self.previous(k);
        let dth = s.dtheta + p.dtheta.cross(&s.dtheta) / 12.0;
        let dv = s.dvel
            + s.dtheta.cross(&s.dvel) * 0.5
            + (p.dtheta.cross(&s.dvel) + p.dvel.cross(&s.dtheta)) / 12.0;
        let (mut w, mut f) = (dth / s.dt, dv / s.dt);
        if self.earth == EarthHandling::Compensated {
            // Reference state at the middle of the interval: the mean of its two ends.
            let tan = self.tan;
            let (a, b) = (&self.reference[k], &self.reference[k + 1]);
            let (_, va, qa) = tan.state(&a.state());
            let (_, vb, qb) = tan.state(&b.state());
            let q = qa.slerp(&qb, 0.5);
            let v = (va + vb) * 0.5;
            let g = tan.gravity(&b.pos);
            let qi = q.inverse();
            w -= qi * tan.w_ie;
            f += qi * (g - self.gravity - 2.0 * tan.w_ie.cross(&v));
        }
        ImuMeasurement {
            dt: s.dt,
            accel: f,
            gyro: w,
        }
    }
}

/// Graph epochs: the initial state (index 0 into the reference), then the IMU stamp nearest
/// each fix (one epoch per stamp), as indices into the reference (`k` is the state after
/// increment `k - 1`).
fn select_epochs<'f>(
    incs: &[IncrementSample],
    gnss: &'f [GnssFix],
    t0: f64,
) -> Vec<(usize, Option<&'f GnssFix>)> {
    let mut epochs: Vec<(usize, Option<&GnssFix>)> = vec![(0, None)];
    let mut j = 0usize;
    for f in gnss.iter().filter(|f| f.t > t0) {
        while j + 1 < incs.len() && (incs[j + 1].t - f.t).abs() <= (incs[j].t - f.t).abs() {
            j += 1;
        }
        if j >= incs.len() || (incs[j].t - f.t).abs() > incs[j].dt {
            continue;
        }
        let idx = j + 1;
        if idx <= epochs.last().map_or(0, |e| e.0) {
            continue;
        }
        epochs.push((idx, Some(f)));
    }
    epochs
}

/// `epochs` with states without a fix added wherever two are more than 1.5 `interval` apart
/// (the gap cut into equal pieces of about `interval`), and from the last one to the last
/// IMU sample. Equal pieces rather than a state every `interval`: fixes that are a sample
/// more than `interval` apart must not each get a companion state one sample away.
fn add_unaided_epochs<'f>(
    epochs: &[(usize, Option<&'f GnssFix>)],
    incs: &[IncrementSample],
    t0: f64,
    interval: f64,
) -> Vec<(usize, Option<&'f GnssFix>)> {
    let time = |idx: usize| if idx == 0 { t0 } else { incs[idx - 1].t };
    let mut ends = epochs.to_vec();
    if ends.last().is_some_and(|e| e.0 < incs.len()) {
        ends.push((incs.len(), None));
    }
    let mut out = Vec::with_capacity(ends.len());
    out.push(ends[0]);
    for pair in ends.windows(2) {
        let (a, b) = (pair[0].0, pair[1].0);
        let (ta, tb) = (time(a), time(b));
        let pieces = ((tb - ta) / interval).round().max(1.0) as usize;
        for i in 1..pieces {
            let target = ta + (tb - ta) * i as f64 / pieces as f64;
            // The first state at or after the target time.
            let idx = incs.partition_point(|s| s.t < target) + 1;
            if idx > out.last().map_or(0, |e| e.0) && idx < b {
                out.push((idx, None));
            }
        }
        out.push(pair[1]);
    }
    out
}

/// The graph problem over `epochs` and the initial guess of each epoch from the reference;
/// also the number of GNSS factors.
fn build_problem(
    input: &GraphInput,
    epochs: &[(usize, Option<&GnssFix>)],
    init: &InitialState,
    cfg: &SmootherConfig,
    coriolis: Vector3<f64>,
) -> (GraphProblem, Vec<GraphState>, usize) {
    let tan = input.tan;
    let at_rest = static_epochs(input.incs(), epochs, cfg.constraints.zupt.as_ref());
    let mut graph_epochs = Vec::with_capacity(epochs.len());
    let mut guess = Vec::with_capacity(epochs.len());
    let mut gnss_factors = 0;
    let mut last_zaru = f64::NEG_INFINITY;
    for (e, &(idx, fix)) in epochs.iter().enumerate() {
        let rs = input.reference[idx];
        let (p, v, q) = tan.state(&rs.state());
        let imu_rows = if e == 0 {
            Vec::new()
        } else {
            (epochs[e - 1].0..idx).map(|k| input.measurement(k)).collect()
        };
        let gnss_pos = fix.filter(|f| !in_outage(f.t, &cfg.outages)).map(|f| {
            // The fix moved to the epoch's IMU stamp with the reference velocity.
            let pa = tan.pos(&Geodetic::new(f.lat, f.lon, f.h)) + v * (rs.t - f.t);
            GnssPosition {
                pos: pa,
                sigma: f.std_ned,
            }
        });
        gnss_factors += usize::from(gnss_pos.is_some());
        let mut vehicle = if e == 0 {
            EpochConstraints::default()
        } else {
            epoch_constraints(
                &cfg.constraints,
                &input.incs()[idx - 1],
                rs.t,
                rs.vel_ned.norm(),
                at_rest[e],
            )
        };
        // ZARU once per detector window: the mean of the rates GTSAM integrates over the
        // window is the gyro bias, less the Earth rate where they still hold it.
        if let (Some(z), true) = (&cfg.constraints.zupt, vehicle.zupt.is_some())
            && let Some(rs_sd) = z.rate_std
            && rs.t - last_zaru >= z.window_s - 1e-9
        {
            let n = ((z.window_s / input.incs()[idx - 1].dt).round() as usize).clamp(1, idx);
            let mut b = (idx - n..idx)
                .map(|k| input.measurement(k).gyro)
                .sum::<Vector3<f64>>()
                / n as f64;
            if input.earth == EarthHandling::Coriolis {
                b -= q.inverse() * tan.w_ie;
            }
            vehicle.zaru = Some((b, rs_sd));
            last_zaru = rs.t;
        }
        graph_epochs.push(GraphEpoch {
            t: rs.t,
            imu: imu_rows,
            gnss: gnss_pos,
            vehicle,
        });
        guess.push(GraphState {
            t: rs.t,
            pos: p,
            vel: v,
            att: q,
            gyro_bias: init.imu_errors.gyro_bias,
            accel_bias: init.imu_errors.accel_bias,
        });
    }
    let m = &cfg.model;
    let (p0, v0, q0) = tan.state(&init.state);
    let problem = GraphProblem {
        gravity: input.gravity,
        omega_coriolis: coriolis,
        lever_arm: cfg.lever_arm,
        noise: ImuNoise {
            gyro_sigma: max3(&m.gyro.white, 1e-7),
            accel_sigma: max3(&m.accel.white, 1e-6),
            gyro_bias_rw: max3(&m.gyro.bias_random_walk(), 1e-10),
            accel_bias_rw: max3(&m.accel.bias_random_walk(), 1e-9),
            integration_sigma: 1e-4,
        },
        initial: GraphState {
            t: init.state.t,
            pos: p0,
            vel: v0,
            att: q0,
            gyro_bias: init.imu_errors.gyro_bias,
            accel_bias: init.imu_errors.accel_bias,
        },
        prior: PriorSigmas {
            pos: max3(&init.std_pos, 1e-3),
            vel: max3(&init.std_vel, 1e-3),
            att: max3(&init.std_att, 1e-5),
            gyro_bias: max3(&m.gyro.bias_init_std, 1e-8),
            accel_bias: max3(&m.accel.bias_init_std, 1e-7),
        },
        epochs: graph_epochs,
        odometer_scale_sigma: cfg.constraints.odometer.as_ref().map(|o| o.scale_std),
    };
    (problem, guess, gnss_factors)
}

/// Whether the IMU is quiet over the ZUPT detector's window before each epoch (raw rates: the
/// thresholds are far above any bias the guess could remove).
fn static_epochs(
    incs: &[IncrementSample],
    epochs: &[(usize, Option<&GnssFix>)],
    zupt: Option<&Zupt>,
) -> Vec<bool> {
    let Some(z) = zupt else {
        return vec![false; epochs.len()];
    };
    let mut det = StaticDetector::new(z.window_s, incs.first().map_or(0.01, |s| s.dt));
    let mut out = Vec::with_capacity(epochs.len());
    let mut k = 0;
    for &(idx, _) in epochs {
        while k < idx {
            let s = &incs[k];
            det.push(s.dtheta / s.dt, s.dvel / s.dt);
            k += 1;
        }
        out.push(det.static_rate(z, &Vector3::zeros()).is_some());
    }
    out
}

/// The constraint factors of one epoch at time `t` after the increment `last`, the guess
/// moving at `speed`.
fn epoch_constraints(
    c: &Constraints,
    last: &IncrementSample,
    t: f64,
    speed: f64,
    quiet: bool,
) -> EpochConstraints {
    let rate = last.dtheta / last.dt;
    let odo = c.odometer.as_ref().and_then(|o| o.speed_at(t).map(|u| (o, u)));
    let at_rest = c
        .zupt
        .as_ref()
        .is_some_and(|z| z.at_rest(quiet, speed, odo.map(|(_, u)| u)));
    EpochConstraints {
        nhc: c
            .nhc
            .as_ref()
            .map(|n| (PointRate { point: n.point, rate }, n.std)),
        zupt: c.zupt.as_ref().filter(|_| at_rest).map(|z| z.vel_std),
        zaru: None,
        odometer: odo.map(|(o, u)| (PointRate { point: o.point, rate }, u, o.std)),
    }
}

/// IMU-rate output: the mechanization from each solved epoch with its biases, the mismatch
/// at the next epoch spread linearly over the interval.
fn imu_rate_output(
    input: &GraphInput,
    ep_idx: &[usize],
    ep_states: &[NavState],
    sol: &GraphSolution,
) -> Result<Vec<NavState>, NavError> {
    let incs = input.incs();
    let mut samples = Vec::with_capacity(incs.len() + 1);
    samples.push(ep_states[0]);
    let n_ep = ep_states.len();
    for e in 0..n_ep {
        let end = if e + 1 < n_ep { ep_idx[e + 1] } else { incs.len() };
        let errs = ImuErrors {
            gyro_bias: sol.states[e].gyro_bias,
            accel_bias: sol.states[e].accel_bias,
            ..ImuErrors::default()
        };
        let i0 = ep_idx[e];
        let mut mech = if i0 == 0 && input.start == 0 {
            Mechanizer::new(ep_states[e])
        } else {
            Mechanizer::with_previous_increment(ep_states[e], errs.compensate(input.previous(i0)))
        };
        let mut seg = Vec::with_capacity(end - i0);
        for inc in &incs[i0..end] {
            seg.push(*mech.update(&errs.compensate(inc))?);
        }
        if e + 1 < n_ep {
            let (last, target) = (seg[seg.len() - 1], ep_states[e + 1]);
            let dp = ned_offset(&last.pos, &target.pos);
            let dv = target.vel_ned - last.vel_ned;
            let dphi = attitude_error(&target.att, &last.att);
            let (t0, t1) = (ep_states[e].t, target.t);
            let nseg = seg.len();
            for (k, s) in seg.iter_mut().enumerate() {
                if k + 1 == nseg {
                    *s = target;
                    break;
                }
                let a = (s.t - t0) / (t1 - t0);
                s.pos = from_ned_offset(&s.pos, &(dp * a))?;
                s.vel_ned += dv * a;
                s.att = quat_from_rotvec(&(dphi * a)) * s.att;
            }
        }
        samples.extend(seg);
    }
    Ok(samples)
}

/// Runs the smoother from `init` over the IMU increments after `init.state.t`.
pub fn run_smoother(
    imu: &[IncrementSample],
    gnss: &[GnssFix],
    init: &InitialState,
    cfg: &SmootherConfig,
    backend: &dyn FactorGraphBackend,
) -> Result<SmootherOutput, NavError> {
    // The forward EKF gives the initial guess of every epoch and the reference for the Earth
    // compensation.
    let mut ecfg = EkfConfig::new(cfg.model, cfg.lever_arm);
    ecfg.outages = cfg.outages.clone();
    ecfg.constraints = cfg.constraints.clone();
    let ekf = run_ekf(imu, gnss, init, &ecfg)?;
    let start = imu.partition_point(|s| s.t <= init.state.t);
    let tan = Tangent::new(&init.state.pos);

    let epochs = select_epochs(&imu[start..], gnss, init.state.t);
    if epochs.len() < 2 {
        return Err(NavError::Input(
            "fewer than one GNSS epoch after the initial time".into(),
        ));
    }
    if !(cfg.epoch_interval_s.is_finite() && cfg.epoch_interval_s > 0.0) {
        return Err(NavError::Input(format!(
            "smoother epoch interval {} s is not positive",
            cfg.epoch_interval_s
        )));
    }
    let epochs = add_unaided_epochs(&epochs, &imu[start..], init.state.t, cfg.epoch_interval_s);

    let lat_mean = gnss.iter().map(|f| f.lat).sum::<f64>() / gnss.len() as f64;
    let h_mean = gnss.iter().map(|f| f.h).sum::<f64>() / gnss.len() as f64;
    let (gravity, coriolis) = match cfg.earth {
        EarthHandling::Compensated => (tan.gravity(&init.state.pos), Vector3::zeros()),
        EarthHandling::Coriolis => (Vector3::new(0.0, 0.0, normal_gravity(lat_mean, h_mean)), tan.w_ie),
    };
    let input = GraphInput {
        imu,
        start,
        reference: &ekf.samples,
        tan: &tan,
        gravity,
        earth: cfg.earth,
    };
    let (problem, guess, gnss_factors) = build_problem(&input, &epochs, init, cfg, coriolis);
    let sol = backend.solve_from(&problem, cfg.mode, &guess)?;
    if sol.states.len() != epochs.len() || sol.covariances.len() != epochs.len() {
        return Err(NavError::Numerical(format!(
            "factor-graph backend returned {} states and {} covariances for {} epochs",
            sol.states.len(),
            sol.covariances.len(),
            epochs.len()
        )));
    }

    let mut ep_states = Vec::with_capacity(sol.states.len());
    for s in &sol.states {
        ep_states.push(tan.nav_state(s.t, s)?);
    }
    let ep_cov: Vec<Mat9> = ep_states
        .iter()
        .zip(&sol.covariances)
        .map(|(s, c)| tan.ned_covariance(c, &s.pos))
        .collect();
    let ep_idx: Vec<usize> = epochs.iter().map(|e| e.0).collect();
    let states = imu_rate_output(&input, &ep_idx, &ep_states, &sol)?;
    Ok(SmootherOutput {
        samples: with_deviations(&states, &ep_states, &ep_cov),
        epochs: ep_states
            .iter()
            .zip(&ep_cov)
            .map(|(s, p)| NavSample::from_state(s, Some(SampleStd::from_covariance(p, &s.att))))
            .collect(),
        covariances: ep_states
            .iter()
            .map(|s| s.t)
            .zip(ep_cov.iter().copied())
            .collect(),
        biases: sol.states.iter().map(|s| (s.gyro_bias, s.accel_bias)).collect(),
        gnss_factors,
        constraint_factors: [
            problem.epochs.iter().filter(|e| e.vehicle.nhc.is_some()).count(),
            problem.epochs.iter().filter(|e| e.vehicle.zupt.is_some()).count(),
            problem
                .epochs
                .iter()
                .filter(|e| e.vehicle.odometer.is_some())
                .count(),
        ],
        odometer_scale: sol.odometer_scale,
        graph_error: sol.error,
    })
}

/// The IMU-rate states with deviations: at an epoch its marginal; between two epochs (at most
/// about 1.5 s apart, see [`add_unaided_epochs`]) the covariance interpolated linearly in time,
/// as the RTS smoother does between its checkpoints, then turned into deviations at the
/// sample's own attitude.
fn with_deviations(states: &[NavState], ep_states: &[NavState], ep_cov: &[Mat9]) -> Vec<NavSample> {
    // run_smoother has at least two epochs; the `min`s keep a single one from indexing past
    // the end.
    let mut e = 0;
    states
        .iter()
        .map(|s| {
            while e + 2 < ep_states.len() && ep_states[e + 1].t <= s.t {
                e += 1;
            }
            let (t0, t1) = (ep_states[e].t, ep_states[(e + 1).min(ep_states.len() - 1)].t);
            let a = if t1 > t0 {
                ((s.t - t0) / (t1 - t0)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let p = ep_cov[e] * (1.0 - a) + ep_cov[(e + 1).min(ep_cov.len() - 1)] * a;
            NavSample::from_state(s, Some(SampleStd::from_covariance(&p, &s.att)))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fix_at(t: f64) -> GnssFix {
        GnssFix {
            t,
            lat: 0.5,
            lon: 0.2,
            h: 10.0,
            std_ned: Vector3::repeat(0.02),
            status: vimu_io::GnssStatus::Fixed,
            num_sats: 20,
            vel_ned: None,
            std_vel: None,
        }
    }

    /// The hand-solved linear graph of [`crate::gtsam::tests`] through the whole path that
    /// makes the solution's deviations: GTSAM's marginals, the backend's extraction and
    /// conversion, the tangent-to-local-NED rotation, the deviations.
    #[test]
    fn solution_deviations_of_the_linear_graph_follow_its_hand_solved_covariance() {
        use crate::gtsam::covariances_from_backend;
        use crate::gtsam::tests::LinearGraph;
        use vimu_core::Euler;
        let g = LinearGraph::new();
        let (batch, ..) = g.gtsam();
        let expected = g.covariance();
        let covs = covariances_from_backend(&batch, &g.states).unwrap();
        let origin = Geodetic::from_degrees(30.5, 114.3, 30.0);
        let tan = Tangent::new(&origin);
        let mut level = 0;
        for (k, (s, c)) in g.states.iter().zip(&covs).enumerate() {
            let st = tan.nav_state(s.t, s).unwrap();
            let got = SampleStd::from_covariance(&tan.ned_covariance(c, &st.pos), &st.att);
            // Local NED at the state from the tangent frame, built from the ECEF rotations.
            let c_tn = (dcm_ecef_to_ned(origin.lat, origin.lon)
                * dcm_ecef_to_ned(st.pos.lat, st.pos.lon).transpose())
            .transpose();
            let mut b = Mat9::zeros();
            for i in 0..3 {
                b.fixed_view_mut::<3, 3>(3 * i, 3 * i).copy_from(&c_tn);
            }
            let e = b * expected.fixed_view::<9, 9>(9 * k, 9 * k) * b.transpose();
            let sd = |i: usize| e[(i, i)].sqrt();
            let want_pos = Vector3::new(sd(0), sd(1), sd(2));
            let want_vel = Vector3::new(sd(3), sd(4), sd(5));
            for (got, want) in [(got.pos_ned, want_pos), (got.vel_ned, want_vel)] {
                let rel = (got - want).component_div(&want).abs().max();
                assert!(rel < 1e-9, "epoch {k}: {got} against {want}");
            }
            // Roll, pitch, yaw: the Euler angles the solution prints, differentiated
            // numerically. The columns' convention is that Jacobian at zero pitch; the tangent
            // frame tilts the local level by up to 5e-6 rad here, hence 1e-5.
            if Euler::from_quat(&s.att).pitch.abs() > 1e-12 {
                continue;
            }
            level += 1;
            let euler = |q: &UnitQuaternion<f64>| {
                let a = Euler::from_quat(q);
                Vector3::new(a.roll, a.pitch, a.yaw)
            };
            let h = 1e-6;
            let mut jac = Matrix3::zeros();
            for i in 0..3 {
                let d = Vector3::ith(i, h);
                let diff = euler(&(quat_from_rotvec(&d) * st.att)) - euler(&(quat_from_rotvec(&-d) * st.att));
                jac.set_column(i, &(diff.map(|x| x.sin().atan2(x.cos())) / (2.0 * h)));
            }
            let p_att: Matrix3<f64> = e.fixed_view::<3, 3>(6, 6).into_owned();
            let want = (jac * p_att * jac.transpose()).diagonal().map(f64::sqrt);
            let rel = (got.rpy - want).component_div(&want).abs().max();
            assert!(rel < 1e-5, "epoch {k}: attitude {} against {want}", got.rpy);
        }
        assert_eq!(level, 3, "the attitude check must see the three level epochs");
    }

    #[test]
    fn unaided_states_cut_long_gaps_and_reach_the_last_sample() {
        let incs: Vec<IncrementSample> = (0..1050)
            .map(|k| IncrementSample {
                t: (k + 1) as f64 * 0.01,
                dt: 0.01,
                dtheta: Vector3::zeros(),
                dvel: Vector3::zeros(),
            })
            .collect();
        // Fixes at 1, 2, 3 s, a 4 s gap, then one 1.01 s later; the data run 2.49 s longer.
        let fixes: Vec<GnssFix> = [1.0, 2.0, 3.0, 7.0, 8.01].iter().map(|&t| fix_at(t)).collect();
        let chosen = select_epochs(&incs, &fixes, 0.0);
        assert_eq!(chosen.len(), 6);
        let epochs = add_unaided_epochs(&chosen, &incs, 0.0, 1.0);
        let time = |idx: usize| if idx == 0 { 0.0 } else { incs[idx - 1].t };
        let with_fix: Vec<f64> = epochs.iter().filter_map(|e| e.1.map(|f| f.t)).collect();
        assert_eq!(
            with_fix,
            vec![1.0, 2.0, 3.0, 7.0, 8.01],
            "every fix keeps its state"
        );
        assert_eq!(epochs.last().map(|e| e.0), Some(incs.len()));
        for w in epochs.windows(2) {
            let gap = time(w[1].0) - time(w[0].0);
            assert!(w[1].0 > w[0].0 && gap <= 1.5 + 1e-9, "{:?} {:?}", w[0].0, w[1].0);
        }
        // The initial state, 3 states in the 4 s gap, none beside the fix 1.01 s after the
        // previous one, one in the 2.49 s tail, and the last sample.
        let unaided: Vec<usize> = epochs.iter().filter(|e| e.1.is_none()).map(|e| e.0).collect();
        assert_eq!(unaided.len(), 1 + 3 + 1 + 1, "{unaided:?}");
    }
}
