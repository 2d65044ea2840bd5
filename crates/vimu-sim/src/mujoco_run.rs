//! Stepping a MuJoCo model and reading the IMU sensors MuJoCo computes at a site.
//!
//! MuJoCo's own `accelerometer` and `gyro` sensors give specific force and angular rate in the
//! site frame of a flat, non-rotating world. They serve as an independent check of the
//! simulator's exact Earth-frame IMU, which is computed from the site's motion instead.

use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum MujocoError {
    #[error("cannot load MuJoCo model {path}: {msg}")]
    Load { path: String, msg: String },
    #[error("model has no sensor named {0:?}")]
    NoSensor(String),
    #[error("model has no site named {0:?}")]
    NoSite(String),
    #[error("model has no actuator named {0:?}")]
    NoActuator(String),
    #[error("simulation diverged at t = {t} s (non-finite state)")]
    Diverged { t: f64 },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SiteImuSample {
    /// Time of the state the readings belong to. `mj_step` computes sensors and site poses
    /// before it integrates, so this is the simulation time before the step.
    pub t: f64,
    /// Site position in the world frame, m.
    pub pos: Vector3<f64>,
    /// Site-to-world rotation.
    pub att: UnitQuaternion<f64>,
    /// Site-frame angular rate, rad/s.
    pub gyro: Vector3<f64>,
    /// Site-frame specific force, m/s².
    pub accel: Vector3<f64>,
}

/// A MuJoCo model with an accelerometer/gyro pair, driven by constant actuator commands.
pub struct SiteImu {
    model: MjModel,
    acc_sensor: String,
    gyro_sensor: String,
    site: usize,
}

impl SiteImu {
    pub fn from_file(
        path: &Path,
        site: &str,
        acc_sensor: &str,
        gyro_sensor: &str,
    ) -> Result<Self, MujocoError> {
        let model = MjModel::from_xml(path).map_err(|e| MujocoError::Load {
            path: path.display().to_string(),
            msg: e.to_string(),
        })?;
        let site = model
            .name_to_id(MjtObjBase::mjOBJ_SITE, site)
            .ok_or_else(|| MujocoError::NoSite(site.into()))?;
        let me = SiteImu {
            model,
            acc_sensor: acc_sensor.into(),
            gyro_sensor: gyro_sensor.into(),
            site,
        };
        {
            let data = MjData::new(&me.model);
            for s in [acc_sensor, gyro_sensor] {
                data.sensor(s).ok_or_else(|| MujocoError::NoSensor(s.into()))?;
            }
        }
        Ok(me)
    }

    pub fn timestep(&self) -> f64 {
        self.model.opt().timestep
    }

    /// Steps `steps` physics steps with the named actuators held at the given commands and
    /// returns the IMU reading after every `every`-th step.
    pub fn run(
        &self,
        controls: &[(&str, f64)],
        steps: usize,
        every: usize,
    ) -> Result<Vec<SiteImuSample>, MujocoError> {
        let mut data = MjData::new(&self.model);
        let mut ids = Vec::with_capacity(controls.len());
        for (name, u) in controls {
            let id = self
                .model
                .name_to_id(MjtObjBase::mjOBJ_ACTUATOR, name)
                .ok_or_else(|| MujocoError::NoActuator((*name).into()))?;
            ids.push((id, *u));
        }
        let acc = data
            .sensor(&self.acc_sensor)
            .ok_or_else(|| MujocoError::NoSensor(self.acc_sensor.clone()))?;
        let gyro = data
            .sensor(&self.gyro_sensor)
            .ok_or_else(|| MujocoError::NoSensor(self.gyro_sensor.clone()))?;
        let mut out = Vec::with_capacity(steps / every.max(1) + 1);
        for k in 1..=steps {
            for &(id, u) in &ids {
                data.ctrl_mut()[id] = u;
            }
            data.step();
            if k % every.max(1) == 0 {
                let a = acc.view(&data).data;
                let g = gyro.view(&data).data;
                let p = data.site_xpos()[self.site];
                let m = data.site_xmat()[self.site];
                let rot = Rotation3::from_matrix_unchecked(Matrix3::from_row_slice(&m));
                let s = SiteImuSample {
                    t: data.time() - self.timestep(),
                    pos: Vector3::new(p[0], p[1], p[2]),
                    att: UnitQuaternion::from_rotation_matrix(&rot),
                    gyro: Vector3::new(g[0], g[1], g[2]),
                    accel: Vector3::new(a[0], a[1], a[2]),
                };
                if !(s.gyro.iter().chain(s.accel.iter()).all(|v| v.is_finite())) {
                    return Err(MujocoError::Diverged { t: s.t });
                }
                out.push(s);
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn smoke_car() -> SiteImu {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/vehicles/smoke_car.xml");
        SiteImu::from_file(&path, "imu", "imu_acc", "imu_gyro").unwrap()
    }

    #[test]
    fn car_at_rest_reads_gravity_as_specific_force() {
        // With no drive torque the car settles on its wheels: specific force is +g along the
        // site's up axis and the rate is zero, MuJoCo's flat-world convention.
        let car = smoke_car();
        let s = car.run(&[], 3000, 3000).unwrap();
        let last = s.last().unwrap();
        assert!((last.accel.z - 9.81).abs() < 1e-3, "{:?}", last.accel);
        assert!(last.accel.xy().norm() < 1e-3, "{:?}", last.accel);
        assert!(last.gyro.norm() < 1e-3, "{:?}", last.gyro);
    }

    #[test]
    fn drive_torque_accelerates_forward() {
        let car = smoke_car();
        let s = car
            .run(&[("drive_rl", 150.0), ("drive_rr", 150.0)], 2000, 10)
            .unwrap();
        let mean_ax: f64 = s[100..].iter().map(|x| x.accel.x).sum::<f64>() / (s.len() - 100) as f64;
        // Torque 300 N m on wheels of radius 0.32 m pushes about 940 N on about 1.28 t.
        assert!(
            mean_ax > 0.3 && mean_ax < 1.0,
            "mean forward specific force {mean_ax}"
        );
        // The site moved forward by about a t²/2 (the car starts at rest).
        let (first, last) = (s[0], s[s.len() - 1]);
        let dx = last.pos.x - first.pos.x;
        let expect = 0.5 * mean_ax * (last.t - first.t).powi(2);
        assert!(
            (dx - expect).abs() < 0.2 * expect,
            "moved {dx} m, expected about {expect} m"
        );
    }

    #[test]
    fn unknown_names_are_errors() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/vehicles/smoke_car.xml");
        assert!(matches!(
            SiteImu::from_file(&path, "imu", "nope", "imu_gyro"),
            Err(MujocoError::NoSensor(_))
        ));
        let car = smoke_car();
        assert!(matches!(
            car.run(&[("nope", 1.0)], 1, 1),
            Err(MujocoError::NoActuator(_))
        ));
        assert!(matches!(
            SiteImu::from_file(&path, "nope", "imu_acc", "imu_gyro"),
            Err(MujocoError::NoSite(_))
        ));
        assert!(matches!(
            SiteImu::from_file(Path::new("/nonexistent.xml"), "s", "a", "b"),
            Err(MujocoError::Load { .. })
        ));
    }
}
