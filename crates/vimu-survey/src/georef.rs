//! Georeferencing: each LiDAR return placed on the Earth with a navigation solution, the
//! LiDAR's lever arm and its boresight, then expressed in the sequence's local frame.
//!
//! A solution gives, at its own rate, the position of one point of the vehicle (its
//! `point`, a lever arm from the vehicle reference point) and the body-to-NED attitude. At a
//! return's time `t` the pose is interpolated (position linearly, attitude along the geodesic)
//! and the return goes to
//! `x = P(t) ⊕ C_nb(t) [(ℓ_L − ℓ_P) + C_bL r u(α, ε)]`,
//! the offset taken in the NED frame at `P(t)` through ECEF (exact, no flat-Earth step).
//! The result is written in [`Curvilinear`] offsets from the sequence's local origin, the frame
//! where a simulator's flat ground and walls are exactly planes.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use vimu_core::attitude::{quat_from_rotvec, rotvec_from_quat};
use vimu_core::earth::from_ned_offset;
use vimu_core::{Curvilinear, Euler, Geodetic};
use vimu_io::lidar::{LidarEntry, LidarReturn};

use crate::SurveyError;

/// One pose of a navigation solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub t: f64,
    pub pos: Geodetic,
    /// Body to NED.
    pub att: UnitQuaternion<f64>,
}

/// A time-ordered pose sequence of one point of the vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseTrack {
    poses: Vec<Pose>,
    /// Lever arm of the point the positions refer to, body frame, m.
    point: Vector3<f64>,
}

impl PoseTrack {
    pub fn new(poses: Vec<Pose>, point: Vector3<f64>) -> Result<PoseTrack, SurveyError> {
        if poses.len() < 2 {
            return Err(SurveyError::Input(format!(
                "a pose track needs 2 poses, got {}",
                poses.len()
            )));
        }
        for (i, p) in poses.iter().enumerate() {
            let finite = [p.t, p.pos.lat, p.pos.lon, p.pos.h].iter().all(|x| x.is_finite())
                && p.att.coords.iter().all(|x| x.is_finite());
            if !finite {
                return Err(SurveyError::Input(format!(
                    "pose {i} (t = {} s) is not finite",
                    p.t
                )));
            }
            if i > 0 && p.t <= poses[i - 1].t {
                return Err(SurveyError::Input(format!(
                    "pose {i}: time {} s does not increase",
                    p.t
                )));
            }
        }
        Ok(PoseTrack { poses, point })
    }

    /// From a truth trajectory of a sensor mounted at `lever_arm` with `mounting_rpy_deg`
    /// (its attitude is sensor-to-NED; the body's is `C_ns C_bsᵀ`).
    pub fn from_sensor_truth(
        poses: Vec<Pose>,
        lever_arm: Vector3<f64>,
        mounting_rpy_deg: [f64; 3],
    ) -> Result<PoseTrack, SurveyError> {
        let [r, p, y] = mounting_rpy_deg;
        let c_bs = Euler::from_degrees(r, p, y).to_quat();
        let body = poses
            .into_iter()
            .map(|q| Pose {
                att: q.att * c_bs.inverse(),
                ..q
            })
            .collect();
        PoseTrack::new(body, lever_arm)
    }

    /// The truth of a sequence, as the body's pose at the truth point.
    pub fn from_sequence_truth(seq: &vimu_io::Sequence) -> Result<PoseTrack, SurveyError> {
        let no = || SurveyError::Input(format!("sequence {} has no truth", seq.dir.display()));
        let (arm, mounting) = seq.truth_point().ok_or_else(no)?;
        let truth = seq.read_truth()?.ok_or_else(no)?;
        let poses = truth
            .iter()
            .map(|s| Pose {
                t: s.t,
                pos: Geodetic::new(s.lat, s.lon, s.h),
                att: Euler::new(s.roll, s.pitch, s.yaw).to_quat(),
            })
            .collect();
        PoseTrack::from_sensor_truth(poses, Vector3::from(arm), mounting)
    }

    /// A navigation solution of a sequence (positions at the sequence's truth point, body
    /// attitude: what `vimu nav --sequence` writes).
    pub fn from_solution(seq: &vimu_io::Sequence, poses: Vec<Pose>) -> Result<PoseTrack, SurveyError> {
        let arm = seq.truth_point().map_or([0.0; 3], |(a, _)| a);
        PoseTrack::new(poses, Vector3::from(arm))
    }

    pub fn span(&self) -> (f64, f64) {
        (self.poses[0].t, self.poses[self.poses.len() - 1].t)
    }

    /// The pose at `t`, or `None` outside the track; `hint` carries the search position
    /// between calls with increasing times.
    pub fn at(&self, t: f64, hint: &mut usize) -> Option<(Geodetic, UnitQuaternion<f64>)> {
        let (t0, t1) = self.span();
        if !(t >= t0 && t <= t1) {
            return None;
        }
        let p = &self.poses;
        if *hint + 1 >= p.len() || p[*hint].t > t {
            *hint = p.partition_point(|x| x.t <= t).saturating_sub(1);
        }
        while *hint + 2 < p.len() && p[*hint + 1].t <= t {
            *hint += 1;
        }
        let (a, b) = (&p[*hint], &p[(*hint + 1).min(p.len() - 1)]);
        let s = if b.t > a.t { (t - a.t) / (b.t - a.t) } else { 0.0 };
        let pos = Geodetic {
            lat: a.pos.lat + s * (b.pos.lat - a.pos.lat),
            lon: a.pos.lon + s * vimu_core::attitude::wrap_pi(b.pos.lon - a.pos.lon),
            h: a.pos.h + s * (b.pos.h - a.pos.h),
        };
        let att = a.att * quat_from_rotvec(&(rotvec_from_quat(&(a.att.inverse() * b.att)) * s));
        Some((pos, att))
    }
}

/// Where the LiDAR sits on the vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LidarMount {
    /// From the vehicle reference point, body frame, m.
    pub lever_arm: Vector3<f64>,
    /// LiDAR frame to body frame.
    pub c_body_lidar: Matrix3<f64>,
}

impl LidarMount {
    pub fn from_entry(e: &LidarEntry) -> LidarMount {
        let [r, p, y] = e.mounting_rpy_deg;
        LidarMount {
            lever_arm: Vector3::from(e.lever_arm_m),
            c_body_lidar: Euler::from_degrees(r, p, y).to_dcm(),
        }
    }
}

/// One georeferenced return.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloudPoint {
    pub t: f64,
    /// Curvilinear north, east, down offsets from the local origin, m.
    pub ned: Vector3<f64>,
    /// Plane id the beam hit, or -1.
    pub target: i32,
    /// Where the beam left the LiDAR, same frame (for incidence angles and scan geometry).
    pub origin: Vector3<f64>,
}

/// The returns inside the track's time span, georeferenced; and how many fell outside it.
pub fn georeference(
    returns: &[LidarReturn],
    track: &PoseTrack,
    mount: &LidarMount,
    frame: &Curvilinear,
) -> Result<(Vec<CloudPoint>, usize), SurveyError> {
    let arm = mount.lever_arm - track.point;
    let mut out = Vec::with_capacity(returns.len());
    let mut outside = 0;
    let mut hint = 0;
    for r in returns {
        let Some((pos, att)) = track.at(r.t, &mut hint) else {
            outside += 1;
            continue;
        };
        let err = |e: vimu_core::EarthError| SurveyError::Input(format!("return at t = {} s: {e}", r.t));
        let beam = mount.c_body_lidar * (r.direction() * r.range);
        let o = from_ned_offset(&pos, &(att * arm)).map_err(err)?;
        let p = from_ned_offset(&pos, &(att * (arm + beam))).map_err(err)?;
        out.push(CloudPoint {
            t: r.t,
            ned: frame.from_geodetic(&p),
            target: r.target,
            origin: frame.from_geodetic(&o),
        });
    }
    Ok((out, outside))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_return_straight_down_lands_below_the_sensor() {
        // Level vehicle 40 m up, LiDAR 0.2 m below the reference point, beam to nadir.
        let origin = Geodetic::from_degrees(30.0, 114.0, 10.0);
        let frame = Curvilinear::new(origin);
        let at = frame.to_geodetic(&Vector3::new(12.0, -7.0, -40.0));
        let poses = vec![
            Pose {
                t: 0.0,
                pos: at,
                att: UnitQuaternion::identity(),
            },
            Pose {
                t: 1.0,
                pos: at,
                att: UnitQuaternion::identity(),
            },
        ];
        let track = PoseTrack::new(poses, Vector3::zeros()).unwrap();
        // Spin axis forward, azimuth 0 at nadir (the survey mount).
        let mount = LidarMount {
            lever_arm: Vector3::new(0.0, 0.0, 0.2),
            c_body_lidar: Euler::from_degrees(90.0, 0.0, 90.0).to_dcm(),
        };
        let r = LidarReturn {
            t: 0.5,
            laser: 0,
            azimuth: 0.0,
            elevation: 0.0,
            range: 39.8,
            target: 0,
        };
        let (pts, outside) = georeference(&[r], &track, &mount, &frame).unwrap();
        assert_eq!(outside, 0);
        let x = pts[0].ned;
        assert!((x - Vector3::new(12.0, -7.0, 0.0)).norm() < 1e-6, "{x}");
        // Azimuth 90° turns the beam to the right wing (east when heading north).
        let r90 = LidarReturn {
            azimuth: std::f64::consts::FRAC_PI_2,
            range: 10.0,
            ..r
        };
        let x = georeference(&[r90], &track, &mount, &frame).unwrap().0[0].ned;
        // Curvilinear offsets are metres at the origin's height and along its parallel: 40 m
        // up, a true metre east is 1 + 40/R of them (63 µm in 10 m), and the Earth curves 8 µm
        // below the tangent in 10 m.
        assert!((x - Vector3::new(12.0, 3.0, -39.8)).norm() < 1e-4, "{x}");
        let late = LidarReturn { t: 2.0, ..r };
        assert_eq!(georeference(&[late], &track, &mount, &frame).unwrap().1, 1);
    }

    #[test]
    fn interpolation_follows_position_and_attitude() {
        let a = Geodetic::from_degrees(30.0, 114.0, 10.0);
        let b = Geodetic::from_degrees(30.0001, 114.0002, 14.0);
        let q1 = Euler::from_degrees(0.0, 0.0, 40.0).to_quat();
        let track = PoseTrack::new(
            vec![
                Pose {
                    t: 0.0,
                    pos: a,
                    att: UnitQuaternion::identity(),
                },
                Pose {
                    t: 2.0,
                    pos: b,
                    att: q1,
                },
            ],
            Vector3::zeros(),
        )
        .unwrap();
        let mut hint = 0;
        let (p, q) = track.at(0.5, &mut hint).unwrap();
        assert!((p.h - 11.0).abs() < 1e-12);
        assert!((Euler::from_quat(&q).yaw.to_degrees() - 10.0).abs() < 1e-9);
        assert!(track.at(-0.1, &mut hint).is_none());
        let bad = PoseTrack::new(
            vec![
                Pose {
                    t: 1.0,
                    pos: a,
                    att: q1,
                };
                2
            ],
            Vector3::zeros(),
        );
        assert!(bad.unwrap_err().to_string().contains("does not increase"));
    }
}
