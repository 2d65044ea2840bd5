//! Strapdown mechanization in the local NED frame at the IMU rate.
//!
//! The algorithm is the two-sample one of KF-GINS `insmech.cpp` (Niu et al.) and PSINS, written
//! from the equations (Savage 1998; Shin 2001), with two refinements noted below:
//!
//! 1. **Velocity.** The body velocity increment gets the rotation term `½ Δθ_k × Δv_k` and the
//!    sculling term `(Δθ_{k-1} × Δv_k + Δv_{k-1} × Δθ_k) / 12`; it is projected with the attitude
//!    at `k-1` and the navigation-frame rotation over half the interval,
//!    `(I - [ζ/2 ×]) C_b^n(k-1)` with `ζ = (ω_ie + ω_en) Δt`. Gravity and Coriolis are taken at
//!    the mid-epoch: first a prediction of the mid-epoch velocity and position from the `k-1`
//!    quantities, then gravity, Earth rate and transport rate there.
//!
//!    *Refinement 1 (second-order rotation terms).* KF-GINS stops at first order in the
//!    rotation. The neglected body term `⅙ Δθ × (Δθ × Δv)` rectifies: with roll/pitch motion of
//!    a few deg at 0.2-0.5 Hz it is a steady vertical error of ~4e-8 m/s² at 200 Hz, which over
//!    the 600 s round-trip test gave 8.3 mm and 3.0e-5 m/s of (mostly vertical) error. With it,
//!    and with the matching navigation-frame terms `⅙ ζ × (ζ × C Δv) - (1/12) ζ × C (Δθ × Δv)`
//!    (which make the sum cancel exactly at rest), the same test ends at 3.5 µm and 1.7e-8 m/s
//!    and halving Δt cuts the residual 7.6× instead of 4×. [`MechConfig`] switches them off to
//!    compare with KF-GINS itself.
//!
//!    *Refinement 2.* KF-GINS extrapolates the horizontal mid-position with the `k-1` velocity;
//!    here the mean velocity of the first half interval is used, one order more accurate at no
//!    cost.
//! 2. **Position.** Height, then latitude, then longitude with the mean of the old and new
//!    velocity, the radii at the mid latitude and the mid height (trapezoidal in velocity).
//!    KF-GINS integrates the ECEF-to-NED quaternion instead; both are second order.
//! 3. **Attitude.** `q_bn(k) = q_nn * q_bn(k-1) * q_bb` with the body rotation vector
//!    `Δθ_k + Δθ_{k-1} × Δθ_k / 12` (two-sample coning) and the navigation-frame rotation
//!    `-(ω_ie + ω_en) Δt` at the mid-epoch position and velocity.
//!
//! Inputs are increments as an integrating sensor delivers them, `Δθ = ∫ω_ib^b dt` and
//! `Δv = ∫f^b dt` over each interval. The mechanizer keeps the previous increment for the coning
//! and sculling terms; at the first step, without one, it uses the current increment again, so
//! that both terms vanish (as KF-GINS does).

use crate::attitude::quat_from_rotvec;
use crate::earth::{Geodetic, earth_rate_ned, gravity_ned, radii, transport_rate_ned};
use crate::imu::IncrementSample;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Position, velocity and attitude at one time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NavState {
    /// Time, s.
    pub t: f64,
    /// Geodetic position (lat rad, lon rad, h m).
    pub pos: Geodetic,
    /// Velocity of the body with respect to the Earth, NED components, m/s.
    pub vel_ned: Vector3<f64>,
    /// Attitude, body to NED.
    pub att: UnitQuaternion<f64>,
}

impl NavState {
    /// Attitude as yaw-pitch-roll (ZYX, body to NED).
    pub fn euler(&self) -> crate::attitude::Euler {
        crate::attitude::Euler::from_quat(&self.att)
    }

    /// Body-to-NED direction cosine matrix C_b^n.
    pub fn dcm(&self) -> nalgebra::Matrix3<f64> {
        self.att.to_rotation_matrix().into_inner()
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MechError {
    #[error("increment at t = {t} s: interval {dt} s is not a positive finite number")]
    BadInterval { t: f64, dt: f64 },
    #[error("increment at t = {t} s holds a value that is not finite")]
    NonFiniteIncrement { t: f64 },
    #[error("navigation state at t = {t} s holds a value that is not finite")]
    NonFiniteState { t: f64 },
    #[error("latitude {lat_deg} deg is within 0.01 deg of a pole, where the NED mechanization is singular")]
    NearPole { lat_deg: f64 },
}

/// Latitude limit of the NED mechanization (the transport rate has tan(lat)).
const MAX_ABS_LAT: f64 = (90.0 - 0.01) * std::f64::consts::PI / 180.0;

/// Advances position from `pos` over `dt` with mean NED velocity `v`, midpoint rule in the radii.
fn advance_position(pos: &Geodetic, v: &Vector3<f64>, dt: f64) -> Geodetic {
    let h = pos.h - v.z * dt;
    let h_mid = 0.5 * (pos.h + h);
    // One predictor pass gives the mid latitude for the meridian radius to O(dt²), far inside
    // the O(dt³) of the step itself.
    let lat_pred = pos.lat + 0.5 * dt * v.x / (radii(pos.lat).meridian + h_mid);
    let lat = pos.lat + dt * v.x / (radii(lat_pred).meridian + h_mid);
    let lat_mid = 0.5 * (pos.lat + lat);
    let lon = pos.lon + dt * v.y / ((radii(lat_mid).prime_vertical + h_mid) * lat_mid.cos());
    Geodetic {
        lat,
        lon: crate::attitude::wrap_pi(lon),
        h,
    }
}

/// Algorithm choices of the mechanization.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MechConfig {
    /// Keep the second-order rotation terms of the velocity update (refinement 1 in the module
    /// docs). `false` reproduces KF-GINS's first-order velocity update, for comparison with it.
    pub second_order_velocity: bool,
}

impl Default for MechConfig {
    fn default() -> Self {
        Self {
            second_order_velocity: true,
        }
    }
}

/// One mechanization step from `pre` with the previous increment `prev` and the current one
/// `cur` (covering `(pre.t, cur.t]`). Pure function, for filters that manage their own state.
pub fn mechanize_step(
    pre: &NavState,
    prev: &IncrementSample,
    cur: &IncrementSample,
) -> Result<NavState, MechError> {
    mechanize_step_with(pre, prev, cur, &MechConfig::default())
}

/// [`mechanize_step`] with explicit algorithm choices.
pub fn mechanize_step_with(
    pre: &NavState,
    prev: &IncrementSample,
    cur: &IncrementSample,
    config: &MechConfig,
) -> Result<NavState, MechError> {
    let dt = cur.dt;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(MechError::BadInterval { t: cur.t, dt });
    }
    let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
    if !(finite(&cur.dtheta) && finite(&cur.dvel) && finite(&prev.dtheta) && finite(&prev.dvel)) {
        return Err(MechError::NonFiniteIncrement { t: cur.t });
    }
    let state_finite = [pre.pos.lat, pre.pos.lon, pre.pos.h]
        .iter()
        .all(|x| x.is_finite())
        && finite(&pre.vel_ned)
        && pre.att.coords.iter().all(|x| x.is_finite());
    if !state_finite {
        return Err(MechError::NonFiniteState { t: pre.t });
    }
    if pre.pos.lat.abs() > MAX_ABS_LAT {
        return Err(MechError::NearPole {
            lat_deg: pre.pos.lat.to_degrees(),
        });
    }

    // --- velocity ---
    let rot = cur.dtheta.cross(&cur.dvel);
    // Second-order terms switched as one: body and navigation-frame parts only cancel together.
    let k2 = if config.second_order_velocity { 1.0 } else { 0.0 };
    let d_vfb = cur.dvel
        + rot * 0.5
        + cur.dtheta.cross(&rot) * (k2 / 6.0)
        + (prev.dtheta.cross(&cur.dvel) + prev.dvel.cross(&cur.dtheta)) / 12.0;
    let cbn = pre.att.to_rotation_matrix().into_inner();
    let cbn_dvfb = cbn * d_vfb;
    let (cbn_dv, cbn_rot) = (cbn * cur.dvel, cbn * rot);
    // Resolve in n(k): first order -½ ζ × (as KF-GINS), then the second-order terms of the
    // navigation-frame rotation and its cross term with the body rotation, so that the whole
    // update is second-order consistent (at rest the body and navigation terms cancel exactly).
    let project = |w_in: &Vector3<f64>| {
        let z = w_in * dt;
        cbn_dvfb - z.cross(&cbn_dvfb) * 0.5
            + (z.cross(&z.cross(&cbn_dv)) / 6.0 - z.cross(&cbn_rot) / 12.0) * k2
    };
    let wie = earth_rate_ned(pre.pos.lat);
    let wen = transport_rate_ned(&pre.pos, &pre.vel_ned);
    let d_vfn0 = project(&(wie + wen));
    let d_vgn0 = (gravity_ned(&pre.pos) - (2.0 * wie + wen).cross(&pre.vel_ned)) * dt;
    let vel_mid = pre.vel_ned + (d_vfn0 + d_vgn0) * 0.5;
    let pos_mid = advance_position(&pre.pos, &((pre.vel_ned + vel_mid) * 0.5), 0.5 * dt);

    let wie = earth_rate_ned(pos_mid.lat);
    let wen = transport_rate_ned(&pos_mid, &vel_mid);
    let d_vfn = project(&(wie + wen));
    let d_vgn = (gravity_ned(&pos_mid) - (2.0 * wie + wen).cross(&vel_mid)) * dt;
    let vel = pre.vel_ned + d_vfn + d_vgn;

    // --- position ---
    let vel_mean = (pre.vel_ned + vel) * 0.5;
    let pos = advance_position(&pre.pos, &vel_mean, dt);

    // --- attitude ---
    let pos_mid = Geodetic {
        lat: 0.5 * (pre.pos.lat + pos.lat),
        lon: pre.pos.lon,
        h: 0.5 * (pre.pos.h + pos.h),
    };
    let w_in = earth_rate_ned(pos_mid.lat) + transport_rate_ned(&pos_mid, &vel_mean);
    let qnn = quat_from_rotvec(&(-w_in * dt));
    let qbb = quat_from_rotvec(&(cur.dtheta + prev.dtheta.cross(&cur.dtheta) / 12.0));
    let att = UnitQuaternion::new_normalize((qnn * pre.att * qbb).into_inner());

    Ok(NavState {
        t: cur.t,
        pos,
        vel_ned: vel,
        att,
    })
}

/// A mechanizer that owns the navigation state and remembers the previous increment.
#[derive(Clone, Debug)]
pub struct Mechanizer {
    state: NavState,
    prev: Option<IncrementSample>,
    config: MechConfig,
}

impl Mechanizer {
    /// Starts at `state`; the first step has no previous increment (coning and sculling off).
    pub fn new(state: NavState) -> Self {
        Self {
            state,
            prev: None,
            config: MechConfig::default(),
        }
    }

    /// Starts at `state` with the increment that ended at `state.t`, so that the first step
    /// already gets full coning and sculling compensation.
    pub fn with_previous_increment(state: NavState, prev: IncrementSample) -> Self {
        Self {
            state,
            prev: Some(prev),
            config: MechConfig::default(),
        }
    }

    /// Replaces the algorithm choices (builder style).
    pub fn with_config(mut self, config: MechConfig) -> Self {
        self.config = config;
        self
    }

    pub fn config(&self) -> &MechConfig {
        &self.config
    }

    pub fn state(&self) -> &NavState {
        &self.state
    }

    /// Replaces the state (for example after a filter correction); keeps the previous increment.
    pub fn set_state(&mut self, state: NavState) {
        self.state = state;
    }

    pub fn previous_increment(&self) -> Option<&IncrementSample> {
        self.prev.as_ref()
    }

    /// Advances by one increment; on error the state is left as it was.
    pub fn update(&mut self, cur: &IncrementSample) -> Result<&NavState, MechError> {
        let prev = self.prev.unwrap_or(*cur);
        self.state = mechanize_step_with(&self.state, &prev, cur, &self.config)?;
        self.prev = Some(*cur);
        Ok(&self.state)
    }

    /// Runs over a series of increments, returning the state after each.
    pub fn run(&mut self, incs: &[IncrementSample]) -> Result<Vec<NavState>, MechError> {
        incs.iter().map(|s| self.update(s).copied()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attitude::Euler;
    use crate::earth::{geodetic_to_ecef, normal_gravity};

    fn start(lat_deg: f64) -> NavState {
        NavState {
            t: 0.0,
            pos: Geodetic::from_degrees(lat_deg, 114.0, 30.0),
            vel_ned: Vector3::zeros(),
            att: Euler::from_degrees(1.0, -2.0, 40.0).to_quat(),
        }
    }

    fn static_increment(s: &NavState, t: f64, dt: f64) -> IncrementSample {
        let cnb = s.att.inverse();
        IncrementSample {
            t,
            dt,
            dtheta: cnb * earth_rate_ned(s.pos.lat) * dt,
            dvel: cnb * Vector3::new(0.0, 0.0, -normal_gravity(s.pos.lat, s.pos.h)) * dt,
        }
    }

    #[test]
    fn nav_state_views_agree_with_the_attitude() {
        let s = start(30.0);
        let e = s.euler();
        let truth = Euler::from_degrees(1.0, -2.0, 40.0);
        assert!((e.roll - truth.roll).abs() < 1e-14 && (e.pitch - truth.pitch).abs() < 1e-14);
        assert!((e.yaw - truth.yaw).abs() < 1e-14);
        assert!((s.dcm() - truth.to_dcm()).norm() < 1e-15);
    }

    #[test]
    fn static_one_hour_stays_put() {
        let s0 = start(30.0);
        let dt = 0.005;
        let mut m = Mechanizer::new(s0);
        let n = (3600.0 / dt) as usize;
        for k in 1..=n {
            m.update(&static_increment(&s0, k as f64 * dt, dt)).unwrap();
        }
        let s = m.state();
        let drift = (geodetic_to_ecef(&s.pos) - geodetic_to_ecef(&s0.pos)).norm();
        assert!(drift < 1e-3, "drift {drift} m");
        assert!(s.vel_ned.norm() < 1e-6, "vel {}", s.vel_ned);
        assert!(s.att.angle_to(&s0.att) < 1e-10);
        assert!((s.t - 3600.0).abs() < 1e-9);
    }

    #[test]
    fn bad_input_is_an_error_and_keeps_state() {
        let s0 = start(30.0);
        let mut m = Mechanizer::new(s0);
        let mut inc = static_increment(&s0, 0.005, 0.005);
        inc.dvel.x = f64::NAN;
        assert_eq!(m.update(&inc), Err(MechError::NonFiniteIncrement { t: 0.005 }));
        assert_eq!(*m.state(), s0);
        let inc = IncrementSample {
            dt: 0.0,
            ..static_increment(&s0, 0.005, 0.005)
        };
        assert!(matches!(m.update(&inc), Err(MechError::BadInterval { .. })));
        let mut bad = start(30.0);
        bad.pos.h = f64::NAN;
        assert_eq!(
            Mechanizer::new(bad).update(&static_increment(&s0, 0.005, 0.005)),
            Err(MechError::NonFiniteState { t: 0.0 })
        );
        let mut polar = Mechanizer::new(start(89.999));
        assert!(matches!(
            polar.update(&static_increment(&s0, 0.005, 0.005)),
            Err(MechError::NearPole { .. })
        ));
    }

    #[test]
    fn free_fall_without_earth_terms_matches_closed_form_height() {
        // Zero specific force: the body falls under normal gravity. Over 2 s the height loss is
        // ½ γ t² to within the (tiny) gravity gradient and Coriolis terms: |Δ| < 1 mm.
        let s0 = start(45.0);
        let dt = 0.01;
        let mut m = Mechanizer::new(s0);
        for k in 1..=200 {
            let dtheta = s0.att.inverse() * earth_rate_ned(s0.pos.lat) * dt;
            m.update(&IncrementSample {
                t: k as f64 * dt,
                dt,
                dtheta,
                dvel: Vector3::zeros(),
            })
            .unwrap();
        }
        let g = normal_gravity(s0.pos.lat, s0.pos.h);
        let drop = s0.pos.h - m.state().pos.h;
        assert!((drop - 0.5 * g * 4.0).abs() < 1e-3, "drop {drop}");
        assert!((m.state().vel_ned.z - 2.0 * g).abs() < 1e-3);
    }
}
