//! The curvilinear frame around a geodetic origin, in which the simulator's local metres and
//! the analytic and spline trajectories (`traj`) are exact geodetic paths.

use crate::earth::{Geodetic, radii, radii_lat_derivative};
use nalgebra::Vector3;

/// Curvilinear coordinates around an origin: `lat = lat0 + north/R_0n`,
/// `lon = lon0 + east/R_0e`, `h = h0 - down`, with `R_0n = R_M(lat0) + h0` and
/// `R_0e = (R_N(lat0) + h0) cos lat0`. Near the origin north/east/down are close to metres of
/// the local tangent plane, and every smooth path in them is an exactly known geodetic path, so
/// a simulator working in local metres (as a physics engine does) maps into it without
/// approximation. Offsets in metres also keep double-precision rounding of the position near
/// 1e-13 m, where absolute latitudes round at 0.4 nm; that matters once a path is
/// differentiated twice at 1 kHz.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Curvilinear {
    pub origin: Geodetic,
    r0n: f64,
    r0e: f64,
}

impl Curvilinear {
    pub fn new(origin: Geodetic) -> Self {
        let r0 = radii(origin.lat);
        Self {
            origin,
            r0n: r0.meridian + origin.h,
            r0e: (r0.prime_vertical + origin.h) * origin.lat.cos(),
        }
    }

    /// The geodetic point at curvilinear offsets `ned` (m).
    pub fn to_geodetic(&self, ned: &Vector3<f64>) -> Geodetic {
        Geodetic {
            lat: self.origin.lat + ned.x / self.r0n,
            lon: crate::attitude::wrap_pi(self.origin.lon + ned.y / self.r0e),
            h: self.origin.h - ned.z,
        }
    }

    /// Curvilinear offsets (m) of a geodetic point; longitude differences are wrapped.
    pub fn from_geodetic(&self, p: &Geodetic) -> Vector3<f64> {
        Vector3::new(
            (p.lat - self.origin.lat) * self.r0n,
            crate::attitude::wrap_pi(p.lon - self.origin.lon) * self.r0e,
            self.origin.h - p.h,
        )
    }

    /// Position, NED velocity and NED acceleration from the offsets and their first two time
    /// derivatives, exact (the radii's change with latitude included).
    pub fn kinematics(
        &self,
        x: &Vector3<f64>,
        xd: &Vector3<f64>,
        xdd: &Vector3<f64>,
    ) -> (Geodetic, Vector3<f64>, Vector3<f64>) {
        let pos = self.to_geodetic(x);
        let (latd, latdd) = (xd.x / self.r0n, xdd.x / self.r0n);
        let (lond, londd) = (xd.y / self.r0e, xdd.y / self.r0e);
        let hd = -xd.z;
        let r = radii(pos.lat);
        let (drm, drn) = radii_lat_derivative(pos.lat);
        let (sl, cl) = pos.lat.sin_cos();
        let (rm_h, rn_h) = (r.meridian + pos.h, r.prime_vertical + pos.h);
        let vel = Vector3::new(latd * rm_h, lond * rn_h * cl, xd.z);
        let acc = Vector3::new(
            latdd * rm_h + latd * (drm * latd + hd),
            londd * rn_h * cl + lond * ((drn * latd + hd) * cl - rn_h * sl * latd),
            xdd.z,
        );
        (pos, vel, acc)
    }
}
