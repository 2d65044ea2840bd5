//! Loosely coupled GNSS/INS error-state EKF of the KF-GINS class, with an optional
//! Rauch-Tung-Striebel (forward-backward) smoother.
//!
//! **State** (21): `δr` position error (NED, m), `δv` velocity error (NED, m/s), `φ` attitude
//! error (rad, navigation frame), gyro bias, accelerometer bias, gyro scale factor,
//! accelerometer scale factor. Conventions as KF-GINS: `δr = r̂ - r`, `δv = v̂ - v`,
//! `C_b^n = exp(φ×) Ĉ_b^n`; bias and scale states are the errors of the running estimates
//! (`b = b̂ + δb`). Biases and scale factors are first-order Gauss-Markov processes whose
//! parameters come from the sensor profile ([`crate::ImuStochastic`]).
//!
//! **Propagation.** Each IMU increment is corrected with the current bias and scale estimates
//! (`Δθ = (Δθ̃ - b_g Δt) / (1 + s_g)`, likewise `Δv`) and mechanized with vimu-core's
//! two-sample [`vimu_core::mechanize_step`]. The covariance follows KF-GINS: `Φ = I + F Δt`
//! with `F` at the previous state (its psi-angle error model with Earth and transport rate
//! terms and the `2g/R` height instability), `Q_d = ½(Φ G Q_c Gᵀ Φᵀ + G Q_c Gᵀ) Δt`.
//!
//! **Updates.** A GNSS fix inside an IMU interval is used at the interval's end with the IMU
//! position moved back by `v (t_imu - t_fix)` (at most one IMU interval: 5 mm at 200 Hz and
//! 1 m/s... times the speed's change, far below RTK noise). Measurement: antenna position
//! `r̂ + Ĉ_b^n l` minus the fix, in NED metres, `H = [I, 0, (Ĉ l)×, 0...]`, `R = diag(σ²)`
//! with each fix's reported deviations. Optionally the GNSS velocity with
//! `v̂ + Ĉ (ω × l)`. Joseph-form covariance update, then closed-loop feedback and reset.
//!
//! **Smoother.** With [`EkfConfig::smooth`], the filter stores checkpoints (at every GNSS
//! epoch, used or withheld, and at least every [`EkfConfig::checkpoint_interval_s`]) with
//! `P⁻`, `P⁺`, the transition `Φ` since the previous checkpoint and the applied correction.
//! The backward RTS pass in error-state form (the filtered error is zero after each reset,
//! so `s_k = A_k (dx_{k+1} + s_{k+1})`, `A_k = P⁺_k Φᵀ (P⁻_{k+1})⁻¹`) gives the smoothed error
//! at each checkpoint; between checkpoints the error is interpolated linearly in time and
//! applied to the forward trajectory. The forward samples and the checkpoints wait for the
//! backward pass in memory or, for a long run, in hidden files of a folder
//! ([`EkfConfig::spill_dir`]); the filter reads its increments from any source and gives its
//! samples to a [`SampleSink`] as it makes them, so a streamed run holds neither its input
//! nor its solution.

use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use vimu_core::attitude::{quat_from_rotvec, skew};
use vimu_core::earth::{earth_rate_ned, normal_gravity, radii, transport_rate_ned};
use vimu_core::{Geodetic, IncrementSample, NavState, mechanize_step};
use vimu_io::GnssFix;

use crate::constraints::{Constraints, Odometer, StaticDetector, point_velocity};
use crate::input::{ImuErrors, InitialState, in_outage};
use crate::solution::{NavSample, SampleStd};
use crate::spill::Spill;
use crate::{ImuStochastic, NavError};
use std::path::{Path, PathBuf};

/// The error state of `N` components: the 21 below, and the odometer scale factor as the 22nd
/// when an odometer is used.
pub type MatN<const N: usize> = SMatrix<f64, N, N>;
pub type VecN<const N: usize> = SVector<f64, N>;
pub type Mat21 = MatN<21>;
pub type Vec21 = VecN<21>;
/// Position, velocity, attitude block of the covariance.
pub type Mat9 = SMatrix<f64, 9, 9>;

const P: usize = 0;
const V: usize = 3;
const A: usize = 6;
const BG: usize = 9;
const BA: usize = 12;
const SG: usize = 15;
const SA: usize = 18;
/// The odometer scale factor (`k = k̂ + δk`), in the 22-state filter.
const OD: usize = 21;

/// Adds the bias and scale-factor part of an error-state correction.
fn correct_imu_errors<const N: usize>(e: &mut ImuErrors, dx: &VecN<N>) {
    e.gyro_bias += dx.fixed_rows::<3>(BG);
    e.accel_bias += dx.fixed_rows::<3>(BA);
    e.gyro_scale += dx.fixed_rows::<3>(SG);
    e.accel_scale += dx.fixed_rows::<3>(SA);
}

/// Filter settings.
#[derive(Clone, Debug, PartialEq)]
pub struct EkfConfig {
    pub model: ImuStochastic,
    /// GNSS antenna relative to the IMU, body frame, m.
    pub lever_arm: Vector3<f64>,
    /// Also use the fixes' velocities (where they have them).
    pub use_gnss_velocity: bool,
    /// Windows `[start, end)` in which fixes are withheld.
    pub outages: Vec<(f64, f64)>,
    /// Run the backward (RTS) pass.
    pub smooth: bool,
    /// Longest time between smoother checkpoints, s.
    pub checkpoint_interval_s: f64,
    /// Record the position-velocity-attitude covariance at least this often (s), for
    /// consistency checks; `None`: not recorded.
    pub record_cov_every_s: Option<f64>,
    /// Land-vehicle constraints (NHC, ZUPT, odometer).
    pub constraints: Constraints,
    /// Where the smoother keeps its forward pass until the backward one (hidden files
    /// removed after it); `None`: in memory.
    pub spill_dir: Option<PathBuf>,
}

impl EkfConfig {
    pub fn new(model: ImuStochastic, lever_arm: Vector3<f64>) -> Self {
        EkfConfig {
            model,
            lever_arm,
            use_gnss_velocity: false,
            outages: Vec::new(),
            smooth: false,
            checkpoint_interval_s: 1.0,
            record_cov_every_s: None,
            constraints: Constraints::default(),
            spill_dir: None,
        }
    }
}

/// What the filter (and smoother) produced.
#[derive(Clone, Debug, PartialEq)]
pub struct EkfOutput {
    /// One sample per IMU increment from the initial time on (the initial state first).
    pub samples: Vec<NavSample>,
    /// Position and velocity updates used.
    pub updates: usize,
    /// Fixes withheld by the outage windows.
    pub withheld: usize,
    /// IMU error estimates at the end (forward filter).
    pub imu_errors: ImuErrors,
    /// Recorded `(t, covariance of δr, δv, φ)` of the forward filter after updates.
    pub covariances: Vec<(f64, Mat9)>,
    /// Normalized innovation squared of each position update (3 degrees of freedom each).
    pub nis: Vec<f64>,
    /// Updates of each constraint: NHC, ZUPT (with ZARU), odometer.
    pub constraint_updates: [usize; 3],
    /// The odometer scale factor at the end (forward filter), where an odometer was used.
    pub odometer_scale: Option<f64>,
}

struct Checkpoint<const N: usize> {
    idx: usize,
    p_minus: MatN<N>,
    p_plus: MatN<N>,
    phi: MatN<N>,
    dx: VecN<N>,
}

impl<const N: usize> Checkpoint<N> {
    const WIDTH: usize = 1 + 3 * N * N + N;

    fn store(&self, to: &mut Spill) -> Result<(), NavError> {
        let mut row = Vec::with_capacity(Self::WIDTH);
        row.push(self.idx as f64);
        for m in [&self.p_minus, &self.p_plus, &self.phi] {
            row.extend_from_slice(m.as_slice());
        }
        row.extend_from_slice(self.dx.as_slice());
        to.push(&row)
    }

    fn load(from: &mut Spill, i: usize) -> Result<Self, NavError> {
        let mut row = vec![0.0; Self::WIDTH];
        from.get(i, &mut row)?;
        let m = |k: usize| MatN::<N>::from_column_slice(&row[1 + k * N * N..1 + (k + 1) * N * N]);
        Ok(Checkpoint {
            idx: row[0] as usize,
            p_minus: m(0),
            p_plus: m(1),
            phi: m(2),
            dx: VecN::<N>::from_column_slice(&row[1 + 3 * N * N..]),
        })
    }
}

/// A forward sample as the smoother keeps it.
const SAMPLE_WIDTH: usize = 21;

fn store_sample(s: &NavSample, to: &mut Spill) -> Result<(), NavError> {
    let q = s.att.quaternion();
    let mut row = [0.0; SAMPLE_WIDTH];
    row[..11].copy_from_slice(&[
        s.t,
        s.pos.lat,
        s.pos.lon,
        s.pos.h,
        s.vel_ned.x,
        s.vel_ned.y,
        s.vel_ned.z,
        q.i,
        q.j,
        q.k,
        q.w,
    ]);
    if let Some(d) = &s.std {
        row[11] = 1.0;
        row[12..15].copy_from_slice(d.pos_ned.as_slice());
        row[15..18].copy_from_slice(d.vel_ned.as_slice());
        row[18..21].copy_from_slice(d.rpy.as_slice());
    }
    to.push(&row)
}

fn load_sample(r: &[f64]) -> NavSample {
    let v = |k: usize| Vector3::new(r[k], r[k + 1], r[k + 2]);
    NavSample {
        t: r[0],
        pos: Geodetic::new(r[1], r[2], r[3]),
        vel_ned: v(4),
        att: UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(r[10], r[7], r[8], r[9])),
        std: (r[11] == 1.0).then(|| SampleStd {
            pos_ned: v(12),
            vel_ned: v(15),
            rpy: v(18),
        }),
    }
}

fn dr_matrix(pos: &Geodetic) -> Vector3<f64> {
    let r = radii(pos.lat);
    Vector3::new(
        r.meridian + pos.h,
        (r.prime_vertical + pos.h) * pos.lat.cos(),
        -1.0,
    )
}

/// Applies a correction to the navigation state (`r = r̂ - δr` etc.).
fn correct_state<const N: usize>(s: &mut NavState, dx: &VecN<N>) {
    let d = dr_matrix(&s.pos);
    s.pos.lat -= dx[P] / d.x;
    s.pos.lon -= dx[P + 1] / d.y;
    s.pos.h -= dx[P + 2] / d.z;
    s.vel_ned -= dx.fixed_rows::<3>(V);
    let phi: Vector3<f64> = dx.fixed_rows::<3>(A).into();
    s.att = UnitQuaternion::new_normalize((quat_from_rotvec(&phi) * s.att).into_inner());
}

/// The KF-GINS continuous-time error dynamics at `s` with compensated rates `w`, `f` (body).
fn system_matrix<const N: usize>(
    s: &NavState,
    w: &Vector3<f64>,
    f: &Vector3<f64>,
    m: &ImuStochastic,
) -> MatN<N> {
    let mut fm = MatN::<N>::zeros();
    let r = radii(s.pos.lat);
    let (rmh, rnh) = (r.meridian + s.pos.h, r.prime_vertical + s.pos.h);
    let (lat, v) = (s.pos.lat, s.vel_ned);
    let (sl, cl) = lat.sin_cos();
    let tl = sl / cl;
    let we = vimu_core::earth::wgs84::OMEGA_IE;
    let g = normal_gravity(lat, s.pos.h);
    let cbn = s.att.to_rotation_matrix().into_inner();
    let wie = earth_rate_ned(lat);
    let wen = transport_rate_ned(&s.pos, &v);

    let mut t = Matrix3::zeros();
    t[(0, 0)] = -v.z / rmh;
    t[(0, 2)] = v.x / rmh;
    t[(1, 0)] = v.y * tl / rnh;
    t[(1, 1)] = -(v.z + v.x * tl) / rnh;
    t[(1, 2)] = v.y / rnh;
    fm.fixed_view_mut::<3, 3>(P, P).copy_from(&t);
    fm.fixed_view_mut::<3, 3>(P, V).copy_from(&Matrix3::identity());

    let mut t = Matrix3::zeros();
    t[(0, 0)] = -2.0 * v.y * we * cl / rmh - v.y * v.y / (rmh * rnh * cl * cl);
    t[(0, 2)] = v.x * v.z / (rmh * rmh) - v.y * v.y * tl / (rnh * rnh);
    t[(1, 0)] = 2.0 * we * (v.x * cl - v.z * sl) / rmh + v.x * v.y / (rmh * rnh * cl * cl);
    t[(1, 2)] = (v.y * v.z + v.x * v.y * tl) / (rnh * rnh);
    t[(2, 0)] = 2.0 * we * v.y * sl / rmh;
    t[(2, 2)] = -v.y * v.y / (rnh * rnh) - v.x * v.x / (rmh * rmh) + 2.0 * g / ((rmh * rnh).sqrt() + s.pos.h);
    fm.fixed_view_mut::<3, 3>(V, P).copy_from(&t);
    let mut t = Matrix3::zeros();
    t[(0, 0)] = v.z / rmh;
    t[(0, 1)] = -2.0 * (we * sl + v.y * tl / rnh);
    t[(0, 2)] = v.x / rmh;
    t[(1, 0)] = 2.0 * we * sl + v.y * tl / rnh;
    t[(1, 1)] = (v.z + v.x * tl) / rnh;
    t[(1, 2)] = 2.0 * we * cl + v.y / rnh;
    t[(2, 0)] = -2.0 * v.x / rmh;
    t[(2, 1)] = -2.0 * (we * cl + v.y / rnh);
    fm.fixed_view_mut::<3, 3>(V, V).copy_from(&t);
    fm.fixed_view_mut::<3, 3>(V, A).copy_from(&skew(&(cbn * f)));
    fm.fixed_view_mut::<3, 3>(V, BA).copy_from(&cbn);
    fm.fixed_view_mut::<3, 3>(V, SA)
        .copy_from(&(cbn * Matrix3::from_diagonal(f)));

    let mut t = Matrix3::zeros();
    t[(0, 0)] = -we * sl / rmh;
    t[(0, 2)] = v.y / (rnh * rnh);
    t[(1, 2)] = -v.x / (rmh * rmh);
    t[(2, 0)] = -we * cl / rmh - v.y / (rmh * rnh * cl * cl);
    t[(2, 2)] = -v.y * tl / (rnh * rnh);
    fm.fixed_view_mut::<3, 3>(A, P).copy_from(&t);
    let mut t = Matrix3::zeros();
    t[(0, 1)] = 1.0 / rnh;
    t[(1, 0)] = -1.0 / rmh;
    t[(2, 1)] = -tl / rnh;
    fm.fixed_view_mut::<3, 3>(A, V).copy_from(&t);
    fm.fixed_view_mut::<3, 3>(A, A).copy_from(&(-skew(&(wie + wen))));
    fm.fixed_view_mut::<3, 3>(A, BG).copy_from(&(-cbn));
    fm.fixed_view_mut::<3, 3>(A, SG)
        .copy_from(&(-cbn * Matrix3::from_diagonal(w)));

    for i in 0..3 {
        fm[(BG + i, BG + i)] = -1.0 / m.gyro.bias_tau[i];
        fm[(BA + i, BA + i)] = -1.0 / m.accel.bias_tau[i];
        fm[(SG + i, SG + i)] = -1.0 / m.gyro.scale_tau;
        fm[(SA + i, SA + i)] = -1.0 / m.accel.scale_tau;
    }
    fm
}

/// `G Q_c Gᵀ` of the KF-GINS noise model.
fn process_noise<const N: usize>(s: &NavState, m: &ImuStochastic) -> MatN<N> {
    let cbn = s.att.to_rotation_matrix().into_inner();
    let mut q = MatN::<N>::zeros();
    let vrw = Matrix3::from_diagonal(&m.accel.white.component_mul(&m.accel.white));
    let arw = Matrix3::from_diagonal(&m.gyro.white.component_mul(&m.gyro.white));
    q.fixed_view_mut::<3, 3>(V, V)
        .copy_from(&(cbn * vrw * cbn.transpose()));
    q.fixed_view_mut::<3, 3>(A, A)
        .copy_from(&(cbn * arw * cbn.transpose()));
    let (sg, sa) = (m.gyro.scale_q(), m.accel.scale_q());
    for i in 0..3 {
        q[(BG + i, BG + i)] = m.gyro.bias_q[i];
        q[(BA + i, BA + i)] = m.accel.bias_q[i];
        q[(SG + i, SG + i)] = sg[i];
        q[(SA + i, SA + i)] = sa[i];
    }
    q
}

fn initial_covariance<const N: usize>(init: &InitialState, m: &ImuStochastic) -> MatN<N> {
    let mut p = MatN::<N>::zeros();
    for i in 0..3 {
        p[(P + i, P + i)] = init.std_pos[i].powi(2);
        p[(V + i, V + i)] = init.std_vel[i].powi(2);
        p[(A + i, A + i)] = init.std_att[i].powi(2);
        p[(BG + i, BG + i)] = m.gyro.bias_init_std[i].powi(2).max(1e-30);
        p[(BA + i, BA + i)] = m.accel.bias_init_std[i].powi(2).max(1e-30);
        p[(SG + i, SG + i)] = m.gyro.scale_std[i].powi(2).max(1e-30);
        p[(SA + i, SA + i)] = m.accel.scale_std[i].powi(2).max(1e-30);
    }
    p
}

fn sample_std<const N: usize>(p: &MatN<N>, att: &UnitQuaternion<f64>) -> SampleStd {
    SampleStd::from_covariance(&p.fixed_view::<9, 9>(0, 0).into_owned(), att)
}

/// The filter proper, as KF-GINS's engine: the nominal navigation state, the running IMU error
/// estimates (and the odometer scale factor) and the error-state covariance, with the
/// prediction and the measurement update.
struct Engine<'m, const N: usize> {
    model: &'m ImuStochastic,
    state: NavState,
    errs: ImuErrors,
    /// Odometer scale factor estimate (22-state filter).
    odo_scale: f64,
    /// Its random-walk density squared, 1/s.
    odo_q: f64,
    p: MatN<N>,
}

impl<'m, const N: usize> Engine<'m, N> {
    fn new(init: &InitialState, model: &'m ImuStochastic, odometer: Option<&Odometer>) -> Self {
        let mut p = initial_covariance::<N>(init, model);
        let mut odo_q = 0.0;
        if N > OD
            && let Some(o) = odometer
        {
            p[(OD, OD)] = o.scale_std * o.scale_std;
            odo_q = o.scale_rw * o.scale_rw;
        }
        Engine {
            model,
            state: init.state,
            errs: init.imu_errors,
            odo_scale: 0.0,
            odo_q,
            p,
        }
    }

    /// Propagates over the compensated increment `cur` (its interval `cur.dt`, after the
    /// compensated increment `prev`): the covariance with `Φ = I + F Δt` and `Q_d` at the state
    /// before the step, then the nominal state by the two-sample mechanization. Returns `Φ`.
    fn predict(&mut self, prev: &IncrementSample, cur: &IncrementSample) -> Result<MatN<N>, NavError> {
        let dt = cur.dt;
        let (w, f) = (cur.dtheta / dt, cur.dvel / dt);
        let fm = system_matrix::<N>(&self.state, &w, &f, self.model);
        let phi = MatN::<N>::identity() + fm * dt;
        let mut qc = process_noise::<N>(&self.state, self.model) * dt;
        if N > OD {
            qc[(OD, OD)] = self.odo_q * dt;
        }
        let qd = (phi * qc * phi.transpose() + qc) * 0.5;
        self.p = phi * self.p * phi.transpose() + qd;
        self.state = mechanize_step(&self.state, prev, cur)?;
        Ok(phi)
    }

    /// The measurement update for `z = H δx + ν`, `ν ~ N(0, R)`, in Joseph form, then the
    /// closed-loop feedback of the correction into the state and the IMU errors (the error
    /// state resets to zero). Returns the correction and the normalized innovation squared.
    fn update<const M: usize>(
        &mut self,
        z: &SVector<f64, M>,
        h: &SMatrix<f64, M, N>,
        r: &SMatrix<f64, M, M>,
    ) -> Result<(VecN<N>, f64), NavError> {
        let s = h * self.p * h.transpose() + r;
        let s_inv = s
            .try_inverse()
            .ok_or_else(|| NavError::Numerical("innovation covariance is singular".into()))?;
        let k = self.p * h.transpose() * s_inv;
        let ikh = MatN::<N>::identity() - k * h;
        self.p = ikh * self.p * ikh.transpose() + k * r * k.transpose();
        self.p = (self.p + self.p.transpose()) * 0.5;
        let (dx, nis) = (k * z, (z.transpose() * s_inv * z)[0]);
        correct_state(&mut self.state, &dx);
        correct_imu_errors(&mut self.errs, &dx);
        if N > OD {
            self.odo_scale += dx[OD];
        }
        Ok((dx, nis))
    }
}

/// A measurement `(z, H, R)` of dimension 3.
type Measurement3<const N: usize> = (Vector3<f64>, SMatrix<f64, 3, N>, Matrix3<f64>);

/// GNSS position: the IMU position moved to the antenna and back to the fix's time, minus the
/// fix (NED m); `H = [I, 0, (Ĉ l)×, 0...]`, `R` from the fix's reported deviations.
fn position_measurement<const N: usize>(
    s: &NavState,
    fix: &GnssFix,
    lever: &Vector3<f64>,
) -> Measurement3<N> {
    let cbn = s.att.to_rotation_matrix().into_inner();
    let cl = cbn * lever;
    let lag = s.t - fix.t;
    let d = dr_matrix(&s.pos);
    let dpos = Vector3::new(
        (s.pos.lat - fix.lat) * d.x,
        (s.pos.lon - fix.lon) * d.y,
        (s.pos.h - fix.h) * d.z,
    );
    let z = dpos + cl - s.vel_ned * lag;
    let mut h = SMatrix::<f64, 3, N>::zeros();
    h.fixed_view_mut::<3, 3>(0, P).copy_from(&Matrix3::identity());
    h.fixed_view_mut::<3, 3>(0, A).copy_from(&skew(&cl));
    let r = Matrix3::from_diagonal(&fix.std_ned.component_mul(&fix.std_ned));
    (z, h, r)
}

/// GNSS velocity `vg` (deviations `sv`): the IMU velocity moved to the antenna with the body
/// rate `w`, minus the fix's; `H = [0, I, (Ĉ (ω × l))×, 0...]`.
fn velocity_measurement<const N: usize>(
    s: &NavState,
    w: &Vector3<f64>,
    lever: &Vector3<f64>,
    vg: &Vector3<f64>,
    sv: &Vector3<f64>,
) -> Measurement3<N> {
    let cbn = s.att.to_rotation_matrix().into_inner();
    let vl = cbn * w.cross(lever);
    let z = s.vel_ned + vl - vg;
    let mut h = SMatrix::<f64, 3, N>::zeros();
    h.fixed_view_mut::<3, 3>(0, V).copy_from(&Matrix3::identity());
    h.fixed_view_mut::<3, 3>(0, A).copy_from(&skew(&vl));
    let r = Matrix3::from_diagonal(&sv.component_mul(sv));
    (z, h, r)
}

/// Uses one GNSS fix unless an outage withholds it: the position update, then the velocity
/// update where configured and the fix has a velocity; adds the corrections to `dx_total`.
fn use_fix<const N: usize>(
    ekf: &mut Engine<N>,
    fix: &GnssFix,
    w: &Vector3<f64>,
    cfg: &EkfConfig,
    out: &mut EkfOutput,
    dx_total: &mut VecN<N>,
) -> Result<(), NavError> {
    if in_outage(fix.t, &cfg.outages) {
        out.withheld += 1;
        return Ok(());
    }
    let (z, h, r) = position_measurement::<N>(&ekf.state, fix, &cfg.lever_arm);
    let (dx, nis) = ekf.update(&z, &h, &r)?;
    out.nis.push(nis);
    *dx_total += dx;
    out.updates += 1;
    if cfg.use_gnss_velocity
        && let (Some(vg), Some(sv)) = (fix.vel_ned, fix.std_vel)
    {
        let (z, h, r) = velocity_measurement::<N>(&ekf.state, w, &cfg.lever_arm, &vg, &sv);
        let (dx, _) = ekf.update(&z, &h, &r)?;
        *dx_total += dx;
        out.updates += 1;
    }
    Ok(())
}

/// The body-frame velocity of the point `l` (from the IMU) and its `H` rows over the state,
/// at the compensated gyro rate `w_ib`.
fn point_rows<const N: usize>(
    s: &NavState,
    w_ib: &Vector3<f64>,
    l: &Vector3<f64>,
) -> (Vector3<f64>, SMatrix<f64, 3, N>) {
    let cbn = s.att.to_rotation_matrix().into_inner();
    let w_in = earth_rate_ned(s.pos.lat) + transport_rate_ned(&s.pos, &s.vel_ned);
    let w_nb = w_ib - cbn.transpose() * w_in;
    let pv = point_velocity(&cbn, &s.vel_ned, &w_nb, w_ib, l);
    let mut h = SMatrix::<f64, 3, N>::zeros();
    h.fixed_view_mut::<3, 3>(0, V).copy_from(&pv.d_vel);
    h.fixed_view_mut::<3, 3>(0, A).copy_from(&pv.d_att);
    h.fixed_view_mut::<3, 3>(0, BG).copy_from(&pv.d_bg);
    h.fixed_view_mut::<3, 3>(0, SG).copy_from(&pv.d_sg);
    (pv.value, h)
}

/// The vehicle constraints at one IMU step (compensated rate `w_ib`, specific force `f`):
/// the detector sees every step; updates follow at most every `interval_s`. Adds the
/// corrections to `dx_total`; returns whether an update was made.
struct ConstraintRunner<'c> {
    c: &'c Constraints,
    detector: Option<StaticDetector>,
    last_t: f64,
    last_zaru_t: f64,
}

impl<'c> ConstraintRunner<'c> {
    fn new(c: &'c Constraints, dt: f64) -> Self {
        ConstraintRunner {
            c,
            detector: c.zupt.as_ref().map(|z| StaticDetector::new(z.window_s, dt)),
            last_t: f64::NEG_INFINITY,
            last_zaru_t: f64::NEG_INFINITY,
        }
    }

    fn step<const N: usize>(
        &mut self,
        ekf: &mut Engine<N>,
        w_ib: &Vector3<f64>,
        f: &Vector3<f64>,
        out: &mut EkfOutput,
        dx_total: &mut VecN<N>,
    ) -> Result<bool, NavError> {
        if let Some(d) = &mut self.detector {
            d.push(w_ib + ekf.errs.gyro_bias, *f);
        }
        let t = ekf.state.t;
        if t - self.last_t < self.c.interval_s - 1e-9 {
            return Ok(false);
        }
        self.last_t = t;
        let odo = self
            .c
            .odometer
            .as_ref()
            .and_then(|o| o.speed_at(t).map(|u| (o, u)));
        // A stop: the IMU quiet, the estimated speed (and the odometer's) low.
        if let (Some(z), Some(d)) = (&self.c.zupt, &self.detector)
            && z.at_rest(
                d.static_rate(z, &ekf.errs.gyro_bias).is_some(),
                ekf.state.vel_ned.norm(),
                odo.map(|(_, u)| u),
            )
        {
            let mut h = SMatrix::<f64, 3, N>::zeros();
            h.fixed_view_mut::<3, 3>(0, V).copy_from(&Matrix3::identity());
            let r = Matrix3::from_diagonal_element(z.vel_std * z.vel_std);
            let v = ekf.state.vel_ned;
            let (dx, _) = ekf.update(&v, &h, &r)?;
            *dx_total += dx;
            // The zero rate once per window: windows that overlap would reuse their noise.
            if let Some(rs) = z.rate_std
                && t - self.last_zaru_t >= z.window_s - 1e-9
                && let Some(mean_w) = d.static_rate(z, &ekf.errs.gyro_bias)
            {
                self.last_zaru_t = t;
                let cnb = ekf.state.att.to_rotation_matrix().into_inner().transpose();
                let wie = earth_rate_ned(ekf.state.pos.lat);
                let zr = mean_w - cnb * wie;
                let mut h = SMatrix::<f64, 3, N>::zeros();
                h.fixed_view_mut::<3, 3>(0, BG).copy_from(&Matrix3::identity());
                h.fixed_view_mut::<3, 3>(0, A).copy_from(&(cnb * skew(&wie)));
                let (dx, _) = ekf.update(&zr, &h, &Matrix3::from_diagonal_element(rs * rs))?;
                *dx_total += dx;
            }
            out.constraint_updates[1] += 1;
            return Ok(true);
        }
        if let Some(n) = &self.c.nhc {
            let (v, h3) = point_rows::<N>(&ekf.state, w_ib, &n.point);
            let z = nalgebra::Vector2::new(v.y, v.z);
            let h: SMatrix<f64, 2, N> = h3.fixed_rows::<2>(1).into_owned();
            let r = nalgebra::Matrix2::new(n.std[0] * n.std[0], 0.0, 0.0, n.std[1] * n.std[1]);
            let (dx, _) = ekf.update(&z, &h, &r)?;
            *dx_total += dx;
            out.constraint_updates[0] += 1;
        }
        if let Some((o, u)) = odo {
            let (v, h3) = point_rows::<N>(&ekf.state, w_ib, &o.point);
            let k = if N > OD { ekf.odo_scale } else { 0.0 };
            let z = nalgebra::Vector1::new((1.0 + k) * v.x - u);
            let mut h: SMatrix<f64, 1, N> = h3.fixed_rows::<1>(0) * (1.0 + k);
            if N > OD {
                h[(0, OD)] = -v.x;
            }
            let r = nalgebra::Matrix1::new(o.std * o.std);
            let (dx, _) = ekf.update(&z, &h, &r)?;
            *dx_total += dx;
            out.constraint_updates[2] += 1;
        }
        Ok(self.c.nhc.is_some() || odo.is_some())
    }
}

/// What the forward pass keeps beside the filter: the solution and update statistics
/// ([`EkfOutput`]), the recorded covariances and the smoother's checkpoints.
struct Recorder<'c, 's, const N: usize> {
    cfg: &'c EkfConfig,
    out: EkfOutput,
    /// Where each sample goes (the smoother's after its backward pass).
    sink: &'s mut dyn SampleSink,
    /// Samples made so far.
    n: usize,
    /// The smoother's forward samples and checkpoints ([`Checkpoint`]), in memory or in
    /// [`EkfConfig::spill_dir`].
    samples: Option<Spill>,
    cps: Option<Spill>,
    last_cp_idx: usize,
    /// Transition since the last checkpoint.
    phi_acc: MatN<N>,
    last_cp_t: f64,
    last_cov_t: f64,
}

impl<'c, 's, const N: usize> Recorder<'c, 's, N> {
    /// Starts with the initial sample (and checkpoint).
    fn new(cfg: &'c EkfConfig, ekf: &Engine<N>, sink: &'s mut dyn SampleSink) -> Result<Self, NavError> {
        let first = NavSample::from_state(&ekf.state, Some(sample_std(&ekf.p, &ekf.state.att)));
        let (mut samples, mut cps) = (None, None);
        if cfg.smooth {
            let dir = cfg.spill_dir.as_deref();
            let mut s = Spill::new(dir, "rts-forward", SAMPLE_WIDTH)?;
            store_sample(&first, &mut s)?;
            let mut c = Spill::new(dir, "rts-checkpoints", Checkpoint::<N>::WIDTH)?;
            Checkpoint {
                idx: 0,
                p_minus: ekf.p,
                p_plus: ekf.p,
                phi: MatN::<N>::identity(),
                dx: VecN::<N>::zeros(),
            }
            .store(&mut c)?;
            (samples, cps) = (Some(s), Some(c));
        } else {
            sink.push(first)?;
        }
        Ok(Recorder {
            cfg,
            out: EkfOutput {
                samples: Vec::new(),
                updates: 0,
                withheld: 0,
                imu_errors: ekf.errs,
                covariances: Vec::new(),
                nis: Vec::new(),
                constraint_updates: [0; 3],
                odometer_scale: None,
            },
            sink,
            n: 1,
            samples,
            cps,
            last_cp_idx: 0,
            phi_acc: MatN::<N>::identity(),
            last_cp_t: ekf.state.t,
            last_cov_t: f64::NEG_INFINITY,
        })
    }

    /// Accumulates one prediction's transition for the smoother.
    fn transition(&mut self, phi: &MatN<N>) {
        if self.cfg.smooth {
            self.phi_acc = phi * self.phi_acc;
        }
    }

    /// Records the state after one IMU step: `p_minus` the covariance before its updates,
    /// `dx_total` their summed correction, `epoch` whether an update (or a GNSS epoch) fell in
    /// the step: the backward pass needs a checkpoint at each.
    fn step(
        &mut self,
        ekf: &Engine<N>,
        p_minus: MatN<N>,
        dx_total: VecN<N>,
        epoch: bool,
    ) -> Result<(), NavError> {
        let (state, p) = (&ekf.state, &ekf.p);
        let sample = NavSample::from_state(state, Some(sample_std(p, &state.att)));
        match &mut self.samples {
            Some(s) => store_sample(&sample, s)?,
            None => self.sink.push(sample)?,
        }
        self.n += 1;
        if let Some(every) = self.cfg.record_cov_every_s
            && (epoch || state.t - self.last_cov_t >= every - 1e-9)
        {
            self.out
                .covariances
                .push((state.t, p.fixed_view::<9, 9>(0, 0).into_owned()));
            self.last_cov_t = state.t;
        }
        if let Some(cps) = &mut self.cps
            && (epoch || state.t - self.last_cp_t >= self.cfg.checkpoint_interval_s - 1e-9)
        {
            Checkpoint {
                idx: self.n - 1,
                p_minus,
                p_plus: *p,
                phi: self.phi_acc,
                dx: dx_total,
            }
            .store(cps)?;
            self.last_cp_idx = self.n - 1;
            self.phi_acc = MatN::<N>::identity();
            self.last_cp_t = state.t;
        }
        Ok(())
    }

    /// The output: the RTS pass over the checkpoints when configured, the final IMU errors.
    fn finish(mut self, ekf: Engine<N>) -> Result<EkfOutput, NavError> {
        if let (Some(mut samples), Some(mut cps)) = (self.samples.take(), self.cps.take()) {
            let last = self.n - 1;
            if self.last_cp_idx != last {
                Checkpoint {
                    idx: last,
                    p_minus: ekf.p,
                    p_plus: ekf.p,
                    phi: self.phi_acc,
                    dx: VecN::<N>::zeros(),
                }
                .store(&mut cps)?;
            }
            let smoothed = backward::<N>(&mut samples, &mut cps, self.cfg.spill_dir.as_deref())?;
            drop(cps);
            apply_smoothed(&mut samples, smoothed, self.sink)?;
        }
        self.out.imu_errors = ekf.errs;
        self.out.odometer_scale = (N > OD).then_some(ekf.odo_scale);
        Ok(self.out)
    }
}

/// Where the solvers put each sample as they make it: a vector, or a writer that never holds
/// the whole solution ([`crate::output::RunWriter`]).
pub trait SampleSink {
    fn push(&mut self, s: NavSample) -> Result<(), NavError>;
}

impl SampleSink for Vec<NavSample> {
    fn push(&mut self, s: NavSample) -> Result<(), NavError> {
        Vec::push(self, s);
        Ok(())
    }
}

/// IMU increments one at a time, as read (a file is read a block at a time).
pub type ImuSource<'a> = &'a mut dyn Iterator<Item = Result<IncrementSample, NavError>>;

/// Runs the filter from `init` over the IMU increments after `init.state.t` (vehicle body
/// frame, sequence time scale) with the given fixes (antenna positions) and the configured
/// vehicle constraints, then the RTS pass when configured. With an odometer the filter has
/// 22 states (its scale factor), otherwise 21.
pub fn run_ekf(
    imu: &[IncrementSample],
    gnss: &[GnssFix],
    init: &InitialState,
    cfg: &EkfConfig,
) -> Result<EkfOutput, NavError> {
    let mut samples = Vec::with_capacity(imu.len() + 1);
    let mut source = imu.iter().map(|s| Ok(*s));
    let mut out = run_ekf_into(&mut source, gnss, init, cfg, &mut samples)?;
    out.samples = samples;
    Ok(out)
}

/// [`run_ekf`] on a stream of increments, each sample into `sink` as it is made (the RTS
/// pass: after the backward pass); the output's `samples` stay empty.
pub fn run_ekf_into(
    imu: ImuSource,
    gnss: &[GnssFix],
    init: &InitialState,
    cfg: &EkfConfig,
    sink: &mut dyn SampleSink,
) -> Result<EkfOutput, NavError> {
    cfg.constraints.validate()?;
    if cfg.constraints.odometer.is_some() {
        run_n::<22>(imu, gnss, init, cfg, sink)
    } else {
        run_n::<21>(imu, gnss, init, cfg, sink)
    }
}

/// The first increment after `t0` and the one before it (the first itself where there is
/// none before it), which primes the coning and sculling terms.
fn first_after(imu: ImuSource, t0: f64) -> Result<(IncrementSample, IncrementSample), NavError> {
    let mut before = None;
    for s in imu {
        let s = s?;
        if s.t > t0 {
            return Ok((before.unwrap_or(s), s));
        }
        before = Some(s);
    }
    Err(NavError::Input(format!(
        "no IMU samples after the initial time {t0} s"
    )))
}

fn run_n<const N: usize>(
    imu: ImuSource,
    gnss: &[GnssFix],
    init: &InitialState,
    cfg: &EkfConfig,
    sink: &mut dyn SampleSink,
) -> Result<EkfOutput, NavError> {
    let (before, first) = first_after(imu, init.state.t)?;
    let mut ekf = Engine::<N>::new(init, &cfg.model, cfg.constraints.odometer.as_ref());
    let mut prev = ekf.errs.compensate(&before);
    let mut rec = Recorder::new(cfg, &ekf, sink)?;
    let mut constraints = cfg
        .constraints
        .any()
        .then(|| ConstraintRunner::new(&cfg.constraints, first.dt));
    let mut gi = gnss.partition_point(|f| f.t <= init.state.t);
    for raw in std::iter::once(Ok(first)).chain(imu) {
        let cur = ekf.errs.compensate(&raw?);
        let phi = ekf.predict(&prev, &cur)?;
        rec.transition(&phi);
        let w = cur.dtheta / cur.dt;
        let f = cur.dvel / cur.dt;
        prev = cur;

        let p_minus = ekf.p;
        let mut dx_total = VecN::<N>::zeros();
        let mut epoch = false;
        while gi < gnss.len() && gnss[gi].t <= ekf.state.t {
            epoch = true;
            use_fix(&mut ekf, &gnss[gi], &w, cfg, &mut rec.out, &mut dx_total)?;
            gi += 1;
        }
        if let Some(c) = &mut constraints {
            epoch |= c.step(&mut ekf, &w, &f, &mut rec.out, &mut dx_total)?;
        }
        rec.step(&ekf, p_minus, dx_total, epoch)?;
    }
    rec.finish(ekf)
}

/// One checkpoint's smoothed error as the forward application reads it: its sample index
/// and time, the smoothed error `s` and covariance of position, velocity and attitude, and
/// `dx + s` (the error before the checkpoint's update, where the interval before it ends).
const SMOOTHED_WIDTH: usize = 2 + 9 + 81 + 9;

/// The backward pass over the checkpoints (`s_k = A_k (dx_{k+1} + s_{k+1})`, module
/// documentation): one [`SMOOTHED_WIDTH`] row per checkpoint, the last checkpoint first.
fn backward<const N: usize>(
    samples: &mut Spill,
    cps: &mut Spill,
    dir: Option<&Path>,
) -> Result<Spill, NavError> {
    let n = cps.len();
    let mut out = Spill::new(dir, "rts-smoothed", SMOOTHED_WIDTH)?;
    let mut sample = [0.0; SAMPLE_WIDTH];
    let mut put = |out: &mut Spill, cp: &Checkpoint<N>, s: &VecN<N>, ps: &MatN<N>| -> Result<(), NavError> {
        samples.get(cp.idx, &mut sample)?;
        let mut row = Vec::with_capacity(SMOOTHED_WIDTH);
        row.extend_from_slice(&[cp.idx as f64, sample[0]]);
        row.extend_from_slice(&s.as_slice()[..9]);
        row.extend_from_slice(ps.fixed_view::<9, 9>(0, 0).into_owned().as_slice());
        row.extend_from_slice(&(cp.dx + s).as_slice()[..9]);
        out.push(&row)
    };
    let mut next = Checkpoint::<N>::load(cps, n - 1)?;
    let (mut s_next, mut ps_next) = (VecN::<N>::zeros(), next.p_plus);
    put(&mut out, &next, &s_next, &ps_next)?;
    for c in (0..n - 1).rev() {
        let cur = Checkpoint::<N>::load(cps, c)?;
        // Aᵀ = (P⁻)⁻¹ Φ P⁺, P⁻ symmetric positive definite.
        let rhs = next.phi * cur.p_plus;
        let at = match next.p_minus.cholesky() {
            Some(ch) => ch.solve(&rhs),
            // Semi-definite (a state without uncertainty): the general solve, rare enough to
            // take in dynamic storage.
            None => {
                let x = nalgebra::DMatrix::from_column_slice(N, N, next.p_minus.as_slice())
                    .lu()
                    .solve(&nalgebra::DMatrix::from_column_slice(N, N, rhs.as_slice()))
                    .ok_or_else(|| {
                        NavError::Numerical("smoother: predicted covariance is singular".into())
                    })?;
                MatN::<N>::from_column_slice(x.as_slice())
            }
        };
        let a = at.transpose();
        let s_c = a * (next.dx + s_next);
        let pc = cur.p_plus + a * (ps_next - next.p_minus) * at;
        let ps_c = (pc + pc.transpose()) * 0.5;
        put(&mut out, &cur, &s_c, &ps_c)?;
        (next, s_next, ps_next) = (cur, s_c, ps_c);
    }
    Ok(out)
}

/// A checkpoint's row of [`backward`]'s output.
struct Smoothed {
    idx: usize,
    t: f64,
    s: VecN<9>,
    ps: Mat9,
    end: VecN<9>,
}

impl Smoothed {
    fn load(from: &mut Spill, k: usize) -> Result<Self, NavError> {
        let mut r = [0.0; SMOOTHED_WIDTH];
        from.get(k, &mut r)?;
        Ok(Smoothed {
            idx: r[0] as usize,
            t: r[1],
            s: VecN::<9>::from_column_slice(&r[2..11]),
            ps: Mat9::from_column_slice(&r[11..92]),
            end: VecN::<9>::from_column_slice(&r[92..101]),
        })
    }
}

/// The forward samples corrected by the smoothed errors, into `sink` in order: at each
/// checkpoint its own error; between checkpoints the error relative to the forward
/// trajectory goes linearly in time from `s_c` (after the reset at c) to `dx_{c+1} + s_{c+1}`
/// (before the update at c+1), the covariance from `P_c` to `P_{c+1}`.
fn apply_smoothed(
    samples: &mut Spill,
    mut smoothed: Spill,
    sink: &mut dyn SampleSink,
) -> Result<(), NavError> {
    let n = smoothed.len();
    // Rows are last checkpoint first.
    let mut at = |c: usize| Smoothed::load(&mut smoothed, n - 1 - c);
    let mut c = 0;
    let mut cur = at(0)?;
    let mut next = if n > 1 { Some(at(1)?) } else { None };
    let mut failed = None;
    samples.for_each(|i, row| {
        if failed.is_some() {
            return;
        }
        let sample = load_sample(row);
        let r = (|| -> Result<NavSample, NavError> {
            if next.as_ref().is_some_and(|x| x.idx == i) {
                c += 1;
                cur = next.take().expect("checked");
                next = if c + 1 < n { Some(at(c + 1)?) } else { None };
            }
            let mut st = sample.state();
            if i == cur.idx {
                correct_state(&mut st, &cur.s);
                return Ok(NavSample::from_state(&st, Some(sample_std(&cur.ps, &st.att))));
            }
            let nx = next.as_ref().ok_or_else(|| {
                NavError::Numerical(format!("smoother: sample {i} after the last checkpoint"))
            })?;
            let a = (sample.t - cur.t) / (nx.t - cur.t);
            let e = cur.s * (1.0 - a) + nx.end * a;
            let pc = cur.ps * (1.0 - a) + nx.ps * a;
            correct_state(&mut st, &e);
            Ok(NavSample::from_state(&st, Some(sample_std(&pc, &st.att))))
        })()
        .and_then(|s| sink.push(s));
        if let Err(e) = r {
            failed = Some(e);
        }
    })?;
    failed.map_or(Ok(()), Err)
}

/// Pure strapdown INS from `init` (no aiding): the drift baseline.
pub fn run_ins(imu: &[IncrementSample], init: &InitialState) -> Result<Vec<NavSample>, NavError> {
    let mut out = Vec::with_capacity(imu.len() + 1);
    run_ins_into(&mut imu.iter().map(|s| Ok(*s)), init, &mut out)?;
    Ok(out)
}

/// [`run_ins`] on a stream of increments into `sink`.
pub fn run_ins_into(imu: ImuSource, init: &InitialState, sink: &mut dyn SampleSink) -> Result<(), NavError> {
    sink.push(NavSample::from_state(&init.state, None))?;
    let mut before = None;
    let mut mech = None;
    for s in imu {
        let s = s?;
        if mech.is_none() {
            if s.t <= init.state.t {
                before = Some(s);
                continue;
            }
            mech = Some(match before {
                None => vimu_core::Mechanizer::new(init.state),
                Some(b) => vimu_core::Mechanizer::with_previous_increment(init.state, b),
            });
        }
        if let Some(m) = &mut mech {
            sink.push(NavSample::from_state(m.update(&s)?, None))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use vimu_core::Euler;
    use vimu_core::attitude::attitude_error;
    use vimu_core::earth::{geodetic_rate, gravity_ned};

    /// The error state of the estimate `est` (IMU error estimates zero) against the truth
    /// `tru` with IMU errors `errs`: the inverse of [`correct_state`] and [`ImuErrors::correct`].
    fn error_state(est: &NavState, tru: &NavState, errs: &ImuErrors) -> Vec21 {
        let d = dr_matrix(&est.pos);
        let mut e = Vec21::zeros();
        e.fixed_rows_mut::<3>(P).copy_from(&Vector3::new(
            (est.pos.lat - tru.pos.lat) * d.x,
            (est.pos.lon - tru.pos.lon) * d.y,
            (est.pos.h - tru.pos.h) * d.z,
        ));
        e.fixed_rows_mut::<3>(V).copy_from(&(est.vel_ned - tru.vel_ned));
        e.fixed_rows_mut::<3>(A)
            .copy_from(&attitude_error(&tru.att, &est.att));
        e.fixed_rows_mut::<3>(BG).copy_from(&errs.gyro_bias);
        e.fixed_rows_mut::<3>(BA).copy_from(&errs.accel_bias);
        e.fixed_rows_mut::<3>(SG).copy_from(&errs.gyro_scale);
        e.fixed_rows_mut::<3>(SA).copy_from(&errs.accel_scale);
        e
    }

    /// `s` moved by `h` (either sign) along the NED navigation equations with body rate `w`
    /// and specific force `f` held: attitude by the exact rotations `C(h) = exp(-ω_in h) C
    /// exp(ω h)`, position and velocity to first order. Its derivative at `h = 0` is the
    /// mechanization's continuous-time derivative.
    fn flow(s: &NavState, w: &Vector3<f64>, f: &Vector3<f64>, h: f64) -> NavState {
        let w_in = earth_rate_ned(s.pos.lat) + transport_rate_ned(&s.pos, &s.vel_ned);
        let coriolis = (earth_rate_ned(s.pos.lat) + w_in).cross(&s.vel_ned);
        let vdot = s.dcm() * f - coriolis + gravity_ned(&s.pos);
        let pdot = geodetic_rate(&s.pos, &s.vel_ned);
        NavState {
            t: s.t + h,
            pos: Geodetic::new(
                s.pos.lat + pdot.x * h,
                s.pos.lon + pdot.y * h,
                s.pos.h + pdot.z * h,
            ),
            vel_ned: s.vel_ned + vdot * h,
            att: quat_from_rotvec(&(-w_in * h)) * s.att * quat_from_rotvec(&(w * h)),
        }
    }

    /// Time derivative of the error state when the estimate `est` (compensated rates `w`, `f`)
    /// is wrong by `dx0`: the truth is `est` corrected by `dx0` and senses the same raw
    /// increments through its true biases and scale factors, which follow their Gauss-Markov
    /// models while the estimates stay. Central difference over ±`h`.
    fn error_rate(
        est: &NavState,
        w: &Vector3<f64>,
        f: &Vector3<f64>,
        m: &ImuStochastic,
        dx0: &Vec21,
        h: f64,
    ) -> Vec21 {
        let mut tru = *est;
        correct_state(&mut tru, dx0);
        let mut errs = ImuErrors::default();
        correct_imu_errors(&mut errs, dx0);
        let raw = IncrementSample {
            t: 0.0,
            dt: 1.0,
            dtheta: *w,
            dvel: *f,
        };
        let rates = errs.compensate(&raw);
        let at = |h: f64| {
            let decay = |x: Vector3<f64>, tau: Vector3<f64>| x.zip_map(&tau, |x, t| x * (1.0 - h / t));
            let e = ImuErrors {
                gyro_bias: decay(errs.gyro_bias, m.gyro.bias_tau),
                accel_bias: decay(errs.accel_bias, m.accel.bias_tau),
                gyro_scale: decay(errs.gyro_scale, Vector3::repeat(m.gyro.scale_tau)),
                accel_scale: decay(errs.accel_scale, Vector3::repeat(m.accel.scale_tau)),
            };
            error_state(
                &flow(est, w, f, h),
                &flow(&tru, &rates.dtheta, &rates.dvel, h),
                &e,
            )
        };
        (at(h) - at(-h)) / (2.0 * h)
    }

    #[test]
    fn system_matrix_matches_finite_differences_of_the_error_dynamics() {
        // Moving, turning and accelerating, tilted, at 37 deg latitude.
        let est = NavState {
            t: 0.0,
            pos: Geodetic::from_degrees(37.0, 114.0, 120.0),
            vel_ned: Vector3::new(12.0, -7.5, 0.8),
            att: Euler::from_degrees(8.0, -5.0, 130.0).to_quat(),
        };
        let (w, f) = (Vector3::new(0.05, -0.03, 0.2), Vector3::new(1.2, -0.6, -9.6));
        let m = ImuStochastic::simple(1e-4, 1e-3, 1e-4, 1e-3, 300.0, 1e-3);
        let fm = system_matrix::<21>(&est, &w, &f, &m);
        // Perturbation per error-state block: 100 m, 0.1 m/s, 1e-4 rad, 1e-5 rad/s, 1e-3 m/s²,
        // 1e-4, 1e-4; central differences in the perturbation and in time (h = 0.05 s).
        let eps = [100.0, 0.1, 1e-4, 1e-5, 1e-3, 1e-4, 1e-4];
        let h = 0.05;
        let mut num = Mat21::zeros();
        for j in 0..21 {
            let dx = Vec21::ith(j, eps[j / 3]);
            let col = (error_rate(&est, &w, &f, &m, &dx, h) - error_rate(&est, &w, &f, &m, &-dx, h))
                / (2.0 * eps[j / 3]);
            num.set_column(j, &col);
        }
        // Column by column, each 3×3 block against the numerical one, relative to the block (to
        // 1e-6 of the column for blocks that are zero): within 1e-3 (measured: 2.6e-4 at most),
        // the velocity-position block within 1e-2 (measured 4.3e-3), since there KF-GINS puts
        // 2g/(√(R_M R_N) + h) for the normal-gravity gradient and leaves out its latitude term.
        let names = ["dr", "dv", "phi", "bg", "ba", "sg", "sa"];
        let mut worst = 0.0f64;
        for cb in 0..7 {
            let col = num.fixed_view::<21, 3>(0, 3 * cb).norm();
            for rb in 0..7 {
                let (a, n) = (
                    fm.fixed_view::<3, 3>(3 * rb, 3 * cb),
                    num.fixed_view::<3, 3>(3 * rb, 3 * cb),
                );
                let rel = (a - n).norm() / n.norm().max(1e-6 * col);
                let tol = if (rb, cb) == (1, 0) { 1e-2 } else { 1e-3 };
                worst = worst.max(rel / tol);
                assert!(
                    rel < tol,
                    "block F[{}, {}]: relative error {rel:.2e}\nF = {a:.4e}\nnumerical = {n:.4e}",
                    names[rb],
                    names[cb]
                );
            }
        }
        eprintln!("system matrix against finite differences: worst block error {worst:.2} of its tolerance");
    }
}
