//! The WGS84 Earth model and the frames tied to it.
//!
//! * Geodetic coordinates ([`Geodetic`]): latitude and longitude in rad, height above the
//!   ellipsoid in m.
//! * ECEF: Earth-centred Earth-fixed, x through (0°, 0°), z through the north pole, m.
//! * Local NED: north-east-down, tangent to the ellipsoid at a point (the navigation frame).
//! * Local ENU: east-north-up; the same axes reordered, `enu = (n_e, n_n, -n_d)`.
//!
//! Gravity is the normal gravity of the ellipsoid (Somigliana's closed form) with the
//! second-order height correction of NIMA TR8350.2 / Groves (2013) eq. 2.139. It points along
//! the ellipsoid normal: `g_ned = (0, 0, γ)`. The small deflection of normal gravity away from
//! the normal with height (below 1e-8 m/s² per km north component) is not modelled; every part
//! of vimu (ideal-IMU generation, mechanization, alignment) uses this same model, so the model
//! choice never shows up as an error between them.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// WGS84 defining and derived constants.
pub mod wgs84 {
    /// Semi-major axis, m.
    pub const A: f64 = 6_378_137.0;
    /// Flattening.
    pub const F: f64 = 1.0 / 298.257_223_563;
    /// Semi-minor axis, m.
    pub const B: f64 = A * (1.0 - F);
    /// First eccentricity squared.
    pub const E2: f64 = F * (2.0 - F);
    /// Earth's gravitational constant (with atmosphere), m³/s².
    pub const GM: f64 = 3.986_004_418e14;
    /// Earth rotation rate with respect to inertial space, rad/s.
    pub const OMEGA_IE: f64 = 7.292_115e-5;
    /// Normal gravity at the equator, m/s².
    pub const GAMMA_E: f64 = 9.780_325_335_9;
    /// Normal gravity at the poles, m/s².
    pub const GAMMA_P: f64 = 9.832_184_937_8;
}

/// A point on or near the WGS84 ellipsoid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Geodetic {
    /// Geodetic latitude, rad, in [-π/2, π/2].
    pub lat: f64,
    /// Longitude, rad.
    pub lon: f64,
    /// Height above the ellipsoid, m.
    pub h: f64,
}

impl Geodetic {
    pub fn new(lat: f64, lon: f64, h: f64) -> Self {
        Self { lat, lon, h }
    }

    /// From latitude and longitude in degrees and height in m.
    pub fn from_degrees(lat_deg: f64, lon_deg: f64, h: f64) -> Self {
        Self::new(lat_deg.to_radians(), lon_deg.to_radians(), h)
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EarthError {
    #[error("ECEF position ({x}, {y}, {z}) m is not finite")]
    NonFiniteEcef { x: f64, y: f64, z: f64 },
    #[error(
        "ECEF position is {r} m from the Earth's centre; geodetic coordinates are defined only beyond 100 km"
    )]
    TooCloseToCentre { r: f64 },
}

/// Radii of curvature of the ellipsoid at a latitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Radii {
    /// Meridian radius of curvature R_M, m.
    pub meridian: f64,
    /// Prime-vertical (transverse) radius of curvature R_N, m.
    pub prime_vertical: f64,
}

/// Meridian and prime-vertical radii of curvature at geodetic latitude `lat` (rad).
pub fn radii(lat: f64) -> Radii {
    let s = lat.sin();
    let w2 = 1.0 - wgs84::E2 * s * s;
    let w = w2.sqrt();
    Radii {
        meridian: wgs84::A * (1.0 - wgs84::E2) / (w2 * w),
        prime_vertical: wgs84::A / w,
    }
}

/// Derivatives of the radii of curvature with respect to latitude, m/rad: (dR_M/dφ, dR_N/dφ).
/// Needed to turn a trajectory given in geodetic coordinates into NED accelerations exactly.
pub fn radii_lat_derivative(lat: f64) -> (f64, f64) {
    let (s, c) = lat.sin_cos();
    let w2 = 1.0 - wgs84::E2 * s * s;
    let w = w2.sqrt();
    let drm = 3.0 * wgs84::A * (1.0 - wgs84::E2) * wgs84::E2 * s * c / (w2 * w2 * w);
    let drn = wgs84::A * wgs84::E2 * s * c / (w2 * w);
    (drm, drn)
}

/// Magnitude of normal gravity, m/s², at geodetic latitude `lat` (rad) and height `h` (m).
///
/// Somigliana's closed form on the ellipsoid, then the height correction
/// `γ(h) = γ0 [1 - 2/a (1 + f + m - 2 f sin²φ) h + 3 h²/a²]` with `m = ω² a² b / GM`.
pub fn normal_gravity(lat: f64, h: f64) -> f64 {
    use wgs84::*;
    let s2 = lat.sin().powi(2);
    let k = (B * GAMMA_P) / (A * GAMMA_E) - 1.0;
    let g0 = GAMMA_E * (1.0 + k * s2) / (1.0 - E2 * s2).sqrt();
    let m = OMEGA_IE * OMEGA_IE * A * A * B / GM;
    g0 * (1.0 - 2.0 / A * (1.0 + F + m - 2.0 * F * s2) * h + 3.0 * h * h / (A * A))
}

/// Normal gravity vector in the local NED frame, m/s².
pub fn gravity_ned(pos: &Geodetic) -> Vector3<f64> {
    Vector3::new(0.0, 0.0, normal_gravity(pos.lat, pos.h))
}

/// Earth rotation rate ω_ie expressed in the local NED frame at latitude `lat`, rad/s.
pub fn earth_rate_ned(lat: f64) -> Vector3<f64> {
    let (s, c) = lat.sin_cos();
    Vector3::new(wgs84::OMEGA_IE * c, 0.0, -wgs84::OMEGA_IE * s)
}

/// Transport rate ω_en^n: the rotation rate of the NED frame with respect to the Earth caused by
/// moving over the curved ellipsoid with velocity `vel_ned` (m/s) at `pos`, rad/s.
pub fn transport_rate_ned(pos: &Geodetic, vel_ned: &Vector3<f64>) -> Vector3<f64> {
    let r = radii(pos.lat);
    let rn_h = r.prime_vertical + pos.h;
    let rm_h = r.meridian + pos.h;
    Vector3::new(
        vel_ned.y / rn_h,
        -vel_ned.x / rm_h,
        -vel_ned.y * pos.lat.tan() / rn_h,
    )
}

/// Time derivative of the geodetic coordinates for NED velocity `vel_ned`:
/// (dlat/dt rad/s, dlon/dt rad/s, dh/dt m/s).
pub fn geodetic_rate(pos: &Geodetic, vel_ned: &Vector3<f64>) -> Vector3<f64> {
    let r = radii(pos.lat);
    Vector3::new(
        vel_ned.x / (r.meridian + pos.h),
        vel_ned.y / ((r.prime_vertical + pos.h) * pos.lat.cos()),
        -vel_ned.z,
    )
}

/// ECEF position of a geodetic point, m.
pub fn geodetic_to_ecef(p: &Geodetic) -> Vector3<f64> {
    let rn = radii(p.lat).prime_vertical;
    let (sl, cl) = p.lat.sin_cos();
    let (so, co) = p.lon.sin_cos();
    Vector3::new(
        (rn + p.h) * cl * co,
        (rn + p.h) * cl * so,
        (rn * (1.0 - wgs84::E2) + p.h) * sl,
    )
}

/// Geodetic coordinates of an ECEF position (m); longitude in (-π, π].
///
/// Bowring's iteration on the parametric latitude, run to convergence (two or three passes
/// reach 1e-15 rad for any point from 100 km off the centre to far beyond GNSS orbits), with
/// the height formula that stays accurate at the poles.
pub fn ecef_to_geodetic(r: &Vector3<f64>) -> Result<Geodetic, EarthError> {
    use wgs84::*;
    if !(r.x.is_finite() && r.y.is_finite() && r.z.is_finite()) {
        return Err(EarthError::NonFiniteEcef {
            x: r.x,
            y: r.y,
            z: r.z,
        });
    }
    let norm = r.norm();
    if norm < 1.0e5 {
        return Err(EarthError::TooCloseToCentre { r: norm });
    }
    let p = r.x.hypot(r.y);
    let lon = r.y.atan2(r.x);
    let ep2 = E2 / (1.0 - E2);
    // Start from the parametric latitude of the geocentric direction.
    let mut beta = (r.z * A).atan2(p * B);
    let mut lat = 0.0;
    for _ in 0..8 {
        let (sb, cb) = beta.sin_cos();
        let new_lat = (r.z + ep2 * B * sb * sb * sb).atan2(p - E2 * A * cb * cb * cb);
        let new_beta = ((1.0 - F) * new_lat.sin()).atan2(new_lat.cos());
        let done = (new_lat - lat).abs() < 1e-16;
        lat = new_lat;
        beta = new_beta;
        if done {
            break;
        }
    }
    let (sl, cl) = lat.sin_cos();
    let rn = A / (1.0 - E2 * sl * sl).sqrt();
    // h = p cosφ + z sinφ - a²/R_N: well conditioned at every latitude.
    let h = p * cl + r.z * sl - A * A / rn;
    Ok(Geodetic { lat, lon, h })
}

/// Direction cosine matrix from ECEF to the local NED frame at (`lat`, `lon`): C_e^n.
pub fn dcm_ecef_to_ned(lat: f64, lon: f64) -> Matrix3<f64> {
    let (sl, cl) = lat.sin_cos();
    let (so, co) = lon.sin_cos();
    Matrix3::new(-sl * co, -sl * so, cl, -so, co, 0.0, -cl * co, -cl * so, -sl)
}

/// NED components to ENU components (the same vector).
pub fn ned_to_enu(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.y, v.x, -v.z)
}

/// ENU components to NED components (the same vector).
pub fn enu_to_ned(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.y, v.x, -v.z)
}

/// Offset of `point` from `origin` in the local NED tangent plane at `origin`, m.
pub fn ned_offset(origin: &Geodetic, point: &Geodetic) -> Vector3<f64> {
    let d = geodetic_to_ecef(point) - geodetic_to_ecef(origin);
    dcm_ecef_to_ned(origin.lat, origin.lon) * d
}

/// The point at NED offset `ned` (m) from `origin` in the tangent plane at `origin`.
pub fn from_ned_offset(origin: &Geodetic, ned: &Vector3<f64>) -> Result<Geodetic, EarthError> {
    let r = geodetic_to_ecef(origin) + dcm_ecef_to_ned(origin.lat, origin.lon).transpose() * ned;
    ecef_to_geodetic(&r)
}

/// Offset of `point` from `origin` in the local ENU tangent plane at `origin`, m.
pub fn enu_offset(origin: &Geodetic, point: &Geodetic) -> Vector3<f64> {
    ned_to_enu(&ned_offset(origin, point))
}

/// The point at ENU offset `enu` (m) from `origin` in the tangent plane at `origin`.
pub fn from_enu_offset(origin: &Geodetic, enu: &Vector3<f64>) -> Result<Geodetic, EarthError> {
    from_ned_offset(origin, &enu_to_ned(enu))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    #[test]
    fn somigliana_hits_the_defining_values() {
        // The closed form must return the defining equatorial and polar values exactly.
        assert!((normal_gravity(0.0, 0.0) - wgs84::GAMMA_E).abs() < 1e-12);
        let pole = normal_gravity(std::f64::consts::FRAC_PI_2, 0.0);
        assert!((pole - wgs84::GAMMA_P).abs() < 1e-12);
    }

    #[test]
    fn gravity_matches_the_kf_gins_polynomial() {
        // Peer formula (KF-GINS earth.h, after Groves' series): agrees to its truncation,
        // a few µm/s², over latitudes and the heights vehicles see.
        for lat_deg in [0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 89.0] {
            for h in [-100.0, 0.0, 500.0, 3000.0, 10000.0] {
                let lat = f64::to_radians(lat_deg);
                let s2 = lat.sin().powi(2);
                let peer = 9.7803267715 * (1.0 + 0.0052790414 * s2 + 0.0000232718 * s2 * s2)
                    + h * (0.0000000043977311 * s2 - 0.0000030876910891)
                    + 0.0000000000007211 * h * h;
                let g = normal_gravity(lat, h);
                assert!((g - peer).abs() < 5e-6, "lat {lat_deg} h {h}: {g} vs {peer}");
            }
        }
    }

    #[test]
    fn radii_at_equator_and_pole() {
        let eq = radii(0.0);
        assert!((eq.prime_vertical - wgs84::A).abs() < 1e-6);
        assert!((eq.meridian - wgs84::A * (1.0 - wgs84::E2)).abs() < 1e-6);
        let pole = radii(std::f64::consts::FRAC_PI_2);
        // At the pole both radii equal a²/b.
        let c = wgs84::A * wgs84::A / wgs84::B;
        assert!((pole.meridian - c).abs() < 1e-6 && (pole.prime_vertical - c).abs() < 1e-6);
    }

    #[test]
    fn radii_derivative_matches_finite_difference() {
        for lat in [-1.2, -0.3, 0.1, 0.52, 1.4] {
            let e = 1e-5;
            let (drm, drn) = radii_lat_derivative(lat);
            let fd_m = (radii(lat + e).meridian - radii(lat - e).meridian) / (2.0 * e);
            let fd_n = (radii(lat + e).prime_vertical - radii(lat - e).prime_vertical) / (2.0 * e);
            assert!((drm - fd_m).abs() < 1e-3 && (drn - fd_n).abs() < 1e-3);
        }
    }

    #[test]
    fn known_ecef_points() {
        let p = geodetic_to_ecef(&Geodetic::new(0.0, 0.0, 0.0));
        assert!((p - Vector3::new(wgs84::A, 0.0, 0.0)).norm() < 1e-9);
        let n = geodetic_to_ecef(&Geodetic::new(std::f64::consts::FRAC_PI_2, 0.3, 100.0));
        assert!((n - Vector3::new(0.0, 0.0, wgs84::B + 100.0)).norm() < 1e-8);
        let g = ecef_to_geodetic(&Vector3::new(0.0, 0.0, -wgs84::B - 5.0)).unwrap();
        assert!((g.lat + std::f64::consts::FRAC_PI_2).abs() < 1e-15 && (g.h - 5.0).abs() < 1e-8);
    }

    #[test]
    fn bad_ecef_is_an_error() {
        assert!(ecef_to_geodetic(&Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
        assert_eq!(
            ecef_to_geodetic(&Vector3::new(10.0, 0.0, 0.0)),
            Err(EarthError::TooCloseToCentre { r: 10.0 })
        );
    }

    #[test]
    fn transport_rate_of_eastward_motion_on_equator() {
        // Moving east at v on the equator turns the NED frame about north at v / (a + h).
        let w = transport_rate_ned(&Geodetic::new(0.0, 0.0, 0.0), &Vector3::new(0.0, 10.0, 0.0));
        assert!((w - Vector3::new(10.0 / wgs84::A, 0.0, 0.0)).norm() < 1e-20);
    }

    #[test]
    fn dcm_ecef_to_ned_is_a_rotation_with_down_toward_the_centre() {
        let (lat, lon) = (0.7, -2.1);
        let c = dcm_ecef_to_ned(lat, lon);
        assert!((c * c.transpose() - Matrix3::identity()).norm() < 1e-15);
        assert!((c.determinant() - 1.0).abs() < 1e-15);
        // Raising the height moves the point along -down.
        let lo = geodetic_to_ecef(&Geodetic::new(lat, lon, 0.0));
        let hi = geodetic_to_ecef(&Geodetic::new(lat, lon, 1.0));
        assert!((c * (hi - lo) - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9);
    }

    fn geodetic() -> impl Strategy<Value = Geodetic> {
        (-(PI / 2.0 - 1e-4)..(PI / 2.0 - 1e-4), -PI..PI, -1.0e4..4.0e7f64)
            .prop_map(|(lat, lon, h)| Geodetic::new(lat, lon, h))
    }

    proptest! {
        #[test]
        fn geodetic_ecef_round_trip(p in geodetic()) {
            let back = ecef_to_geodetic(&geodetic_to_ecef(&p)).unwrap();
            let scale = 1.0 + p.h.abs() / wgs84::A;
            prop_assert!((back.lat - p.lat).abs() < 1e-14 * scale);
            prop_assert!((back.lon - p.lon).abs() < 1e-14);
            prop_assert!((back.h - p.h).abs() < 1e-8 * scale, "{} vs {}", back.h, p.h);
        }

        #[test]
        fn ned_enu_round_trip(x in -1e6..1e6f64, y in -1e6..1e6f64, z in -1e6..1e6f64) {
            let v = Vector3::new(x, y, z);
            prop_assert_eq!(enu_to_ned(&ned_to_enu(&v)), v);
            let e = ned_to_enu(&v);
            prop_assert_eq!((e.x, e.y, e.z), (y, x, -z));
        }

        #[test]
        fn tangent_offset_round_trip(o in geodetic(), n in -5e4..5e4f64, e in -5e4..5e4f64, d in -5e3..5e3f64) {
            let origin = Geodetic { h: o.h.min(1e4), ..o };
            let ned = Vector3::new(n, e, d);
            let p = from_ned_offset(&origin, &ned).unwrap();
            prop_assert!((ned_offset(&origin, &p) - ned).norm() < 1e-7);
            let enu = enu_offset(&origin, &p);
            let p2 = from_enu_offset(&origin, &enu).unwrap();
            prop_assert!((geodetic_to_ecef(&p2) - geodetic_to_ecef(&p)).norm() < 1e-7);
        }
    }
}
