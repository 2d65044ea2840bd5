//! A spinning multi-beam LiDAR, cast with MuJoCo's ray intersection at its firing times.
//!
//! The built-in model is a Velodyne VLP-16: 16 lasers at elevations -15°..+15° in 2° steps,
//! fired one after the other 2.304 µs apart in the interleaved order of the VLP-16 manual, the
//! head spinning at `rotation_hz`. A firing cycle of all 16 lasers starts every
//! `azimuth_step_deg / (360 rotation_hz)` s: 0.2° at 10 Hz is the real sensor's 55 µs cycle
//! (~290,000 firings/s); the default 2° keeps one cycle in ten, which keeps the scan pattern
//! and its timing and makes survey files ten times smaller.
//!
//! The LiDAR frame is Velodyne's: z the spin axis, azimuth clockwise about z from y; the
//! scenario's `mounting_rpy_deg` turns it into the vehicle body frame, `lever_arm_m` places it.
//! Each return: the first static (world) geom along the beam within the range limits, its
//! range plus white Gaussian noise, and the known plane it lies on.
//!
//! Poses between physics steps are interpolated (linear position, slerp attitude) between the
//! two physics states around the firing time.

use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use vimu_core::attitude::{quat_from_rotvec, rotvec_from_quat};
use vimu_io::lidar::{LidarReturn, LidarWriter, beam_direction};

use crate::SimError;
use crate::scene::{GROUND_PLANE, Structure, flip};

/// VLP-16 laser elevations in firing order, deg.
const VLP16_ELEVATIONS: [f64; 16] = [
    -15.0, 1.0, -13.0, 3.0, -11.0, 5.0, -9.0, 7.0, -7.0, 9.0, -5.0, 11.0, -3.0, 13.0, -1.0, 15.0,
];
const VLP16_LASER_DT: f64 = 2.304e-6;

pub const LIDAR_SITE: &str = "lidar";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LidarSpec {
    /// Sensor model; `vlp16` is the one built in.
    #[serde(default = "default_model")]
    pub model: String,
    /// From the vehicle reference point to the LiDAR origin, body frame (FRD), m.
    #[serde(default)]
    pub lever_arm_m: [f64; 3],
    /// Roll, pitch, yaw of the LiDAR frame relative to the body frame, deg. `[90, 0, 90]`
    /// puts the spin axis forward and azimuth 0 at nadir: a scan plane across the track.
    #[serde(default = "default_mount", deserialize_with = "vimu_io::mounting::rpy_deg")]
    pub mounting_rpy_deg: [f64; 3],
    #[serde(default = "default_rotation")]
    pub rotation_hz: f64,
    /// Azimuth advance between firing cycles, deg (0.2 at 10 Hz is the real VLP-16).
    #[serde(default = "default_step")]
    pub azimuth_step_deg: f64,
    /// 1-σ range noise, m.
    #[serde(default = "default_noise")]
    pub range_noise_m: f64,
    #[serde(default = "default_min_range")]
    pub min_range_m: f64,
    #[serde(default = "default_max_range")]
    pub max_range_m: f64,
}

fn default_model() -> String {
    "vlp16".into()
}
fn default_mount() -> [f64; 3] {
    [90.0, 0.0, 90.0]
}
fn default_rotation() -> f64 {
    10.0
}
fn default_step() -> f64 {
    2.0
}
fn default_noise() -> f64 {
    0.02
}
fn default_min_range() -> f64 {
    1.0
}
fn default_max_range() -> f64 {
    100.0
}

impl LidarSpec {
    pub fn check(&self) -> Result<(), String> {
        let fin = |x: &f64| x.is_finite();
        if self.model != "vlp16" {
            return Err(format!(
                "lidar.model {:?}: the built-in model is \"vlp16\"",
                self.model
            ));
        }
        if !(self.lever_arm_m.iter().chain(&self.mounting_rpy_deg).all(fin)
            && self.lever_arm_m.iter().all(|x| x.abs() <= 5.0))
        {
            return Err("lidar.lever_arm_m and mounting_rpy_deg must be finite, |lever arm| <= 5 m".into());
        }
        if !(fin(&self.rotation_hz) && (1.0..=50.0).contains(&self.rotation_hz)) {
            return Err(format!(
                "lidar.rotation_hz {} must be within 1..50",
                self.rotation_hz
            ));
        }
        if !(fin(&self.azimuth_step_deg) && (0.05..=30.0).contains(&self.azimuth_step_deg)) {
            return Err(format!(
                "lidar.azimuth_step_deg {} must be within 0.05..30",
                self.azimuth_step_deg
            ));
        }
        let cycle = self.cycle_s();
        if cycle < 16.0 * VLP16_LASER_DT {
            return Err(format!(
                "lidar: a firing cycle of {:.1} µs is shorter than the 16 lasers' {:.1} µs",
                cycle * 1e6,
                16.0 * VLP16_LASER_DT * 1e6
            ));
        }
        if !(fin(&self.range_noise_m) && (0.0..=1.0).contains(&self.range_noise_m)) {
            return Err(format!(
                "lidar.range_noise_m {} must be within 0..1",
                self.range_noise_m
            ));
        }
        if !(fin(&self.min_range_m)
            && fin(&self.max_range_m)
            && self.min_range_m >= 0.0
            && self.max_range_m > self.min_range_m)
        {
            return Err("lidar: need 0 <= min_range_m < max_range_m".into());
        }
        Ok(())
    }

    /// Seconds between firing cycles.
    pub fn cycle_s(&self) -> f64 {
        self.azimuth_step_deg / (360.0 * self.rotation_hz)
    }

    /// LiDAR frame to vehicle body frame.
    pub fn c_body_lidar(&self) -> Matrix3<f64> {
        vimu_core::Mounting::new(self.mounting_rpy_deg).to_vehicle()
    }

    /// Site pose in the MuJoCo body frame (`pos`, `quat` attributes).
    pub fn site_xml(&self) -> String {
        let f = flip();
        let p = f * Vector3::from(self.lever_arm_m);
        let q = UnitQuaternion::from_matrix(&(f * self.c_body_lidar() * f));
        let q = q.quaternion();
        format!(
            "      <site name=\"{LIDAR_SITE}\" pos=\"{:.6} {:.6} {:.6}\" quat=\"{:.12} {:.12} {:.12} {:.12}\" size=\"0.03\"/>",
            p.x, p.y, p.z, q.w, q.i, q.j, q.k
        )
    }
}

/// The LiDAR's pose at one physics state, MuJoCo world frame.
#[derive(Clone, Copy, Debug)]
struct Pose {
    t: f64,
    pos: Vector3<f64>,
    /// LiDAR frame (Velodyne axes) to MuJoCo world.
    att: UnitQuaternion<f64>,
}

pub struct LidarSim {
    spec: LidarSpec,
    site: usize,
    ground: Option<usize>,
    /// Geom id to structure index.
    structure_geoms: Vec<(usize, usize)>,
    structures: Vec<Structure>,
    face_ids: Vec<Vec<i32>>,
    prev: Option<Pose>,
    next_cycle: u64,
    rng: ChaCha8Rng,
    writer: LidarWriter,
}

impl LidarSim {
    pub fn new(
        spec: LidarSpec,
        model: &MjModel,
        structures: &[Structure],
        seed: u64,
        writer: LidarWriter,
        model_file: &std::path::Path,
    ) -> Result<LidarSim, SimError> {
        let site = model
            .name_to_id(MjtObjBase::mjOBJ_SITE, LIDAR_SITE)
            .ok_or_else(|| SimError::Model {
                file: model_file.to_path_buf(),
                what: format!("no site {LIDAR_SITE:?}"),
            })?;
        let ground = model.name_to_id(MjtObjBase::mjOBJ_GEOM, "ground");
        let mut structure_geoms = Vec::new();
        for k in 0..structures.len() {
            let name = crate::scene::geom_name(k);
            let id = model
                .name_to_id(MjtObjBase::mjOBJ_GEOM, &name)
                .ok_or_else(|| SimError::Model {
                    file: model_file.to_path_buf(),
                    what: format!("no geom {name:?}"),
                })?;
            structure_geoms.push((id, k));
        }
        let (_, face_ids) = crate::scene::planes(structures);
        Ok(LidarSim {
            spec,
            site,
            ground,
            structure_geoms,
            structures: structures.to_vec(),
            face_ids,
            prev: None,
            next_cycle: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
            writer,
        })
    }

    fn pose(&self, data: &MjData<Box<MjModel>>, t: f64) -> Pose {
        let p = data.site_xpos()[self.site];
        let m = Matrix3::from_row_slice(&data.site_xmat()[self.site]);
        // The site frame is the LiDAR frame flipped (F C F in the body's MuJoCo axes), so the
        // LiDAR frame in the world is R_site F.
        let r = m * flip();
        Pose {
            t,
            pos: Vector3::new(p[0], p[1], p[2]),
            att: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
        }
    }

    /// The plane id a hit on geom `g` at local NED point `x` lies on.
    fn target(&self, g: usize, x: &Vector3<f64>) -> i32 {
        if Some(g) == self.ground {
            return GROUND_PLANE;
        }
        let Some(&(_, k)) = self.structure_geoms.iter().find(|(id, _)| *id == g) else {
            return -1;
        };
        let faces = self.structures[k].faces();
        let (best, _) = faces
            .iter()
            .enumerate()
            .map(|(i, f)| (i, (f.normal.dot(x) - f.offset).abs()))
            .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        self.face_ids[k][best]
    }

    /// Casts every firing between the previous state and this one (time `t`, after `mj_step`
    /// has computed the positions of the state at `t`).
    pub fn scan(&mut self, data: &mut MjData<Box<MjModel>>, t: f64) -> Result<(), SimError> {
        let now = self.pose(data, t);
        let Some(prev) = self.prev.replace(now) else {
            self.next_cycle = (t.max(0.0) / self.spec.cycle_s()).ceil() as u64;
            return Ok(());
        };
        if t <= 0.0 {
            return Ok(());
        }
        let f = flip();
        let cycle = self.spec.cycle_s();
        let spin = std::f64::consts::TAU * self.spec.rotation_hz;
        loop {
            let tc = self.next_cycle as f64 * cycle;
            if tc + 15.0 * VLP16_LASER_DT >= now.t {
                break;
            }
            self.next_cycle += 1;
            for (laser, el_deg) in VLP16_ELEVATIONS.iter().enumerate() {
                let tf = tc + laser as f64 * VLP16_LASER_DT;
                // A cycle that began before the previous state extrapolates by at most 35 µs.
                let s = (tf - prev.t) / (now.t - prev.t);
                let pos = prev.pos.lerp(&now.pos, s);
                let att =
                    prev.att * quat_from_rotvec(&(rotvec_from_quat(&(prev.att.inverse() * now.att)) * s));
                let az = (spin * tf).rem_euclid(std::f64::consts::TAU);
                let el = el_deg.to_radians();
                let d = att * beam_direction(az, el);
                let (geom, dist) = data.ray(&pos.into(), &d.into(), None, true, None, None);
                let Some(g) = geom else { continue };
                // Only the scene (world geoms) returns: the platform does not see itself.
                if data.model().geom_bodyid()[g] != 0
                    || dist < self.spec.min_range_m
                    || dist > self.spec.max_range_m
                {
                    continue;
                }
                let hit = f * (pos + d * dist);
                let target = self.target(g, &hit);
                let noise: f64 = StandardNormal.sample(&mut self.rng);
                self.writer.push(&LidarReturn {
                    t: tf,
                    laser: laser as u16,
                    azimuth: az,
                    elevation: el,
                    range: (dist + self.spec.range_noise_m * noise).max(1e-3),
                    target,
                })?;
            }
        }
        Ok(())
    }

    pub fn returns(&self) -> usize {
        self.writer.len()
    }

    pub fn finish(self) -> Result<(), SimError> {
        self.writer.finish()?;
        Ok(())
    }
}
