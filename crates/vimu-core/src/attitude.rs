//! Attitude: quaternion, direction cosine matrix (DCM), yaw-pitch-roll, rotation vector.
//!
//! Conventions, used everywhere in vimu:
//!
//! * Attitude is the rotation **body to navigation** (NED): `v_ned = C_b^n v_body`, and the
//!   quaternion `q_bn` acts the same way, `v_ned = q_bn * v_body` (nalgebra's `UnitQuaternion`,
//!   Hamilton product, scalar first in `Quaternion::new(w, i, j, k)`).
//! * Euler angles are the aerospace ZYX sequence: `C_b^n = R_z(yaw) R_y(pitch) R_x(roll)`,
//!   i.e. from NED turn by yaw about down, then by pitch about the new right axis, then by roll
//!   about the new forward axis. Yaw is the heading from north toward east, pitch is positive
//!   nose up, roll positive right wing down. Ranges: roll, yaw in (-π, π], pitch in [-π/2, π/2].
//! * A rotation vector `φ` (rad) stands for the rotation by `|φ|` about `φ/|φ|`.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Yaw-pitch-roll (ZYX) Euler angles, rad, body to NED.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Euler {
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
}

impl Euler {
    pub fn new(roll: f64, pitch: f64, yaw: f64) -> Self {
        Self { roll, pitch, yaw }
    }

    pub fn from_degrees(roll_deg: f64, pitch_deg: f64, yaw_deg: f64) -> Self {
        Self::new(
            roll_deg.to_radians(),
            pitch_deg.to_radians(),
            yaw_deg.to_radians(),
        )
    }

    /// C_b^n = R_z(yaw) R_y(pitch) R_x(roll).
    pub fn to_dcm(&self) -> Matrix3<f64> {
        let (sr, cr) = self.roll.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        let (sy, cy) = self.yaw.sin_cos();
        Matrix3::new(
            cp * cy,
            -cr * sy + sr * sp * cy,
            sr * sy + cr * sp * cy,
            cp * sy,
            cr * cy + sr * sp * sy,
            -sr * cy + cr * sp * sy,
            -sp,
            sr * cp,
            cr * cp,
        )
    }

    /// Euler angles of a body-to-NED DCM. At pitch ±90° roll and yaw are not separable; the
    /// formula then still returns angles that rebuild the same matrix to rounding.
    pub fn from_dcm(c: &Matrix3<f64>) -> Self {
        let pitch = (-c[(2, 0)]).atan2(c[(2, 1)].hypot(c[(2, 2)]));
        if c[(2, 1)].hypot(c[(2, 2)]) < 1e-12 {
            // Gimbal lock: put the whole rotation about down into yaw.
            let yaw = (-c[(0, 1)]).atan2(c[(1, 1)]);
            return Self::new(0.0, pitch, yaw);
        }
        let roll = c[(2, 1)].atan2(c[(2, 2)]);
        let yaw = c[(1, 0)].atan2(c[(0, 0)]);
        Self::new(roll, pitch, yaw)
    }

    pub fn to_quat(&self) -> UnitQuaternion<f64> {
        let (sr, cr) = (0.5 * self.roll).sin_cos();
        let (sp, cp) = (0.5 * self.pitch).sin_cos();
        let (sy, cy) = (0.5 * self.yaw).sin_cos();
        UnitQuaternion::new_normalize(Quaternion::new(
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ))
    }

    pub fn from_quat(q: &UnitQuaternion<f64>) -> Self {
        Self::from_dcm(&q.to_rotation_matrix().into_inner())
    }

    /// Body angular rate ω_nb^b (rad/s) from the Euler angle rates (rad/s) at these angles.
    pub fn rates_to_body_rate(&self, rates: &Euler) -> Vector3<f64> {
        let (sr, cr) = self.roll.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Vector3::new(
            rates.roll - rates.yaw * sp,
            rates.pitch * cr + rates.yaw * sr * cp,
            -rates.pitch * sr + rates.yaw * cr * cp,
        )
    }
}

/// Converts an attitude between the two common conventions: body forward-right-down to NED
/// (vimu) and body forward-left-up to ENU (ROS REP-103 and many GNSS/INS products). The map is
/// its own inverse: `C_FLU^ENU = T C_FRD^NED F` with `T` swapping north/east and flipping down,
/// `F = diag(1, -1, -1)`. In ZYX angles: ENU yaw = 90° - NED yaw, ENU pitch = -NED pitch, roll
/// unchanged.
pub fn frd_ned_to_flu_enu(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let t = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    let f = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    let c = t * q.to_rotation_matrix().into_inner() * f;
    UnitQuaternion::from_matrix(&c)
}

/// Cross-product (skew-symmetric) matrix: `skew(a) * b == a.cross(&b)`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Quaternion of a rotation vector, accurate down to zero angle (no division by a tiny norm).
pub fn quat_from_rotvec(v: &Vector3<f64>) -> UnitQuaternion<f64> {
    let a2 = v.norm_squared();
    let a = a2.sqrt();
    // sin(a/2)/a by its series where the direct quotient loses digits.
    let (w, k) = if a < 1e-4 {
        (
            1.0 - a2 / 8.0 + a2 * a2 / 384.0,
            0.5 - a2 / 48.0 + a2 * a2 / 3840.0,
        )
    } else {
        let (s, c) = (0.5 * a).sin_cos();
        (c, s / a)
    };
    UnitQuaternion::new_normalize(Quaternion::new(w, k * v.x, k * v.y, k * v.z))
}

/// Rotation vector of a quaternion, angle in [0, π].
pub fn rotvec_from_quat(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let q = q.quaternion();
    // Take the shorter of the two equivalent quaternions.
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let s = v.norm();
    if s < 1e-8 {
        // angle/sin(angle/2) = 2 (1 + s²/6 + ...) with s = sin(angle/2).
        return v * (2.0 / w) * (1.0 + s * s / 6.0);
    }
    let angle = 2.0 * s.atan2(w);
    v * (angle / s)
}

/// The small rotation taking `reference` to `estimate`, as a rotation vector in the navigation
/// frame: `estimate = exp(φ) * reference`. Its norm is the attitude error angle.
pub fn attitude_error(estimate: &UnitQuaternion<f64>, reference: &UnitQuaternion<f64>) -> Vector3<f64> {
    rotvec_from_quat(&(estimate * reference.inverse()))
}

/// Angle wrapped to (-π, π].
pub fn wrap_pi(a: f64) -> f64 {
    let w = a - TAU * ((a + PI) / TAU).floor();
    // floor puts exactly -π (and rounding near it) at the open end; move it to +π.
    if w <= -PI { w + TAU } else { w }
}

/// Angle wrapped to [0, 2π).
pub fn wrap_two_pi(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w >= TAU { 0.0 } else { w }
}

/// `a - b` wrapped to (-π, π]: the signed angle from `b` to `a`.
pub fn angle_diff(a: f64, b: f64) -> f64 {
    wrap_pi(a - b)
}

/// Right Jacobian of SO(3) at rotation vector `r`: `exp(r + δ) ≈ exp(r) exp(J_r(r) δ)`, and the
/// body rate of `exp(r(t))` is `J_r(r) ṙ`.
pub(crate) fn right_jacobian(r: &Vector3<f64>) -> Matrix3<f64> {
    let a2 = r.norm_squared();
    let a = a2.sqrt();
    let k = skew(r);
    let (c1, c2) = if a < 1e-4 {
        (0.5 - a2 / 24.0, 1.0 / 6.0 - a2 / 120.0)
    } else {
        ((1.0 - a.cos()) / a2, (a - a.sin()) / (a2 * a))
    };
    Matrix3::identity() - k * c1 + k * k * c2
}

/// Inverse of [`right_jacobian`].
pub(crate) fn right_jacobian_inv(r: &Vector3<f64>) -> Matrix3<f64> {
    let a2 = r.norm_squared();
    let a = a2.sqrt();
    let k = skew(r);
    let c = if a < 1e-4 {
        1.0 / 12.0 + a2 / 720.0
    } else {
        1.0 / a2 - (1.0 + a.cos()) / (2.0 * a * a.sin())
    };
    Matrix3::identity() + k * 0.5 + k * k * c
}

/// How a sensor (IMU, LiDAR) sits in the vehicle: the roll, pitch and yaw in degrees (ZYX)
/// of its axes relative to the vehicle body frame (forward-right-down), as `meta.toml`,
/// scenarios and `vimu nav` configurations write it. The one place that turns those angles
/// into a rotation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Mounting {
    pub rpy_deg: [f64; 3],
}

impl Mounting {
    pub fn new(rpy_deg: [f64; 3]) -> Self {
        Mounting { rpy_deg }
    }

    fn euler(&self) -> Euler {
        let [r, p, y] = self.rpy_deg;
        Euler::from_degrees(r, p, y)
    }

    /// Sensor axes to vehicle axes (a sensor vector `x` is `C x` in the vehicle frame).
    pub fn to_vehicle(&self) -> Matrix3<f64> {
        self.euler().to_dcm()
    }

    /// The same rotation as a unit quaternion.
    pub fn to_vehicle_quat(&self) -> UnitQuaternion<f64> {
        self.euler().to_quat()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn rx(a: f64) -> Matrix3<f64> {
        let (s, c) = a.sin_cos();
        Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
    }
    fn ry(a: f64) -> Matrix3<f64> {
        let (s, c) = a.sin_cos();
        Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
    }
    fn rz(a: f64) -> Matrix3<f64> {
        let (s, c) = a.sin_cos();
        Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    }

    #[test]
    fn yaw_of_90_deg_points_forward_east() {
        let c = Euler::from_degrees(0.0, 0.0, 90.0).to_dcm();
        assert!((c * Vector3::x() - Vector3::y()).norm() < 1e-15);
        // Positive pitch raises the nose: forward gets a negative down component.
        let c = Euler::from_degrees(0.0, 10.0, 0.0).to_dcm();
        assert!((c * Vector3::x()).z < 0.0);
        // Positive roll lowers the right wing: right gets a positive down component.
        let c = Euler::from_degrees(10.0, 0.0, 0.0).to_dcm();
        assert!((c * Vector3::y()).z > 0.0);
    }

    #[test]
    fn flu_enu_heading_is_measured_from_east_counter_clockwise() {
        // NED yaw 30° (north toward east) is ENU yaw 60° (east toward north). Positive rotation
        // about the left axis lowers the nose, so ENU pitch is minus NED pitch; roll keeps its
        // sign (right wing down is left wing up).
        let ned = Euler::from_degrees(5.0, 10.0, 30.0);
        let enu = frd_ned_to_flu_enu(&ned.to_quat());
        let (r, p, y) = enu.euler_angles();
        assert!((y.to_degrees() - 60.0).abs() < 1e-12, "{}", y.to_degrees());
        assert!((p.to_degrees() + 10.0).abs() < 1e-12 && (r.to_degrees() - 5.0).abs() < 1e-12);
        // Its own inverse.
        assert!(frd_ned_to_flu_enu(&enu).angle_to(&ned.to_quat()) < 1e-14);
    }

    #[test]
    fn gimbal_lock_rebuilds_the_matrix() {
        let e = Euler::new(0.3, std::f64::consts::FRAC_PI_2, -1.0);
        let c = e.to_dcm();
        assert!((Euler::from_dcm(&c).to_dcm() - c).norm() < 1e-12);
    }

    #[test]
    fn rotvec_of_tiny_and_large_angles() {
        let v = Vector3::new(1e-9, -2e-9, 3e-10);
        assert!((rotvec_from_quat(&quat_from_rotvec(&v)) - v).norm() < 1e-24);
        let v = Vector3::new(0.0, 0.0, 3.0);
        let q = quat_from_rotvec(&v);
        assert!((q.to_rotation_matrix().into_inner() - rz(3.0)).norm() < 1e-15);
    }

    #[test]
    fn wrapping_edges() {
        assert_eq!(wrap_pi(PI), PI);
        assert_eq!(wrap_pi(-PI), PI);
        assert!((wrap_pi(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-14);
        assert_eq!(wrap_two_pi(-0.0), 0.0);
        assert!((wrap_two_pi(-0.5) - (TAU - 0.5)).abs() < 1e-15);
        assert!((angle_diff(0.1, TAU - 0.1) - 0.2).abs() < 1e-14);
    }

    fn euler() -> impl Strategy<Value = Euler> {
        (-PI..PI, -1.5692..1.5692f64, -PI..PI).prop_map(|(r, p, y)| Euler::new(r, p, y))
    }

    proptest! {
        #[test]
        fn euler_dcm_matches_elementary_rotations(e in euler()) {
            let peer = rz(e.yaw) * ry(e.pitch) * rx(e.roll);
            prop_assert!((e.to_dcm() - peer).norm() < 1e-14);
            // nalgebra's own roll-pitch-yaw composition is a second, independent peer.
            let na = UnitQuaternion::from_euler_angles(e.roll, e.pitch, e.yaw);
            prop_assert!(e.to_quat().angle_to(&na) < 1e-14);
        }

        #[test]
        fn quat_dcm_euler_round_trips(e in euler()) {
            let c = e.to_dcm();
            let back = Euler::from_dcm(&c);
            prop_assert!(angle_diff(back.roll, e.roll).abs() < 1e-11);
            prop_assert!((back.pitch - e.pitch).abs() < 1e-11);
            prop_assert!(angle_diff(back.yaw, e.yaw).abs() < 1e-11);
            let q = e.to_quat();
            prop_assert!((q.to_rotation_matrix().into_inner() - c).norm() < 1e-14);
            let q2 = UnitQuaternion::from_matrix(&c);
            prop_assert!(q.angle_to(&q2) < 1e-13);
            let e2 = Euler::from_quat(&q);
            prop_assert!((e2.to_dcm() - c).norm() < 1e-13);
        }

        #[test]
        fn rotvec_round_trip(x in -3.0..3.0f64, y in -3.0..3.0f64, z in -3.0..3.0f64) {
            let v = Vector3::new(x, y, z) * (1.0f64.min(3.1 / Vector3::new(x, y, z).norm().max(1e-300)));
            let q = quat_from_rotvec(&v);
            prop_assert!((rotvec_from_quat(&q) - v).norm() < 1e-13);
            let na = UnitQuaternion::from_scaled_axis(v);
            prop_assert!(q.angle_to(&na) < 1e-14);
        }

        #[test]
        fn body_rate_from_euler_rates_matches_numeric_derivative(e in euler(), dr in -1.0..1.0f64, dp in -1.0..1.0f64, dy in -1.0..1.0f64) {
            let e = Euler { pitch: e.pitch.clamp(-1.4, 1.4), ..e };
            let h = 1e-6;
            let later = Euler::new(e.roll + dr * h, e.pitch + dp * h, e.yaw + dy * h);
            let earlier = Euler::new(e.roll - dr * h, e.pitch - dp * h, e.yaw - dy * h);
            // C(t)ᵀ C(t+h) = exp(ω h): the body rate is the rotation vector of that product.
            let rel = earlier.to_quat().inverse() * later.to_quat();
            let numeric = rotvec_from_quat(&rel) / (2.0 * h);
            let w = e.rates_to_body_rate(&Euler::new(dr, dp, dy));
            prop_assert!((numeric - w).norm() < 1e-7, "{numeric} vs {w}");
        }

        #[test]
        fn wrap_pi_is_in_range_and_congruent(a in -1e4..1e4f64) {
            let w = wrap_pi(a);
            prop_assert!(w > -PI && w <= PI);
            prop_assert!(((a - w) / TAU - ((a - w) / TAU).round()).abs() < 1e-9);
        }
    }

    #[test]
    fn right_jacobian_is_the_first_order_map_and_has_its_inverse() {
        // Series branch (below 1e-4 rad) and closed form, each against its defining property.
        for r in [
            Vector3::new(3e-5, -2e-5, 1e-5),
            Vector3::new(0.3, -0.2, 0.9),
            Vector3::new(-1.5, 1.0, 2.0),
        ] {
            let (j, ji) = (right_jacobian(&r), right_jacobian_inv(&r));
            assert!((j * ji - Matrix3::identity()).norm() < 1e-12, "{r}");
            // log(exp(-r) exp(r ± d)) = ±J_r d + O(|d|²); the central difference cancels the even orders.
            let step = |d: Vector3<f64>| {
                rotvec_from_quat(&(quat_from_rotvec(&r).inverse() * quat_from_rotvec(&(r + d))))
            };
            let e = 1e-5;
            for k in 0..3 {
                let d = Vector3::ith(k, e);
                let num = (step(d) - step(-d)) * 0.5;
                assert!(
                    (num - j * d).norm() < 1e-8 * e,
                    "{r} axis {k}: {num} vs {}",
                    j * d
                );
            }
        }
    }

    #[test]
    fn a_mounting_turns_sensor_axes_into_the_vehicle_frame() {
        // A sensor yawed 90 degrees right: its x axis points along the vehicle's right (y).
        let m = Mounting::new([0.0, 0.0, 90.0]);
        let x = m.to_vehicle() * Vector3::x();
        assert!((x - Vector3::y()).norm() < 1e-12, "{x}");
        let m = Mounting::new([3.0, -7.0, 125.0]);
        let q = m.to_vehicle_quat().to_rotation_matrix().into_inner();
        assert!((q - m.to_vehicle()).norm() < 1e-12);
    }
}
