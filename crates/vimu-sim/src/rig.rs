//! A MuJoCo model with vimu's sensor sites, and what one physics step reports.

use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::SimError;
use crate::mjcf::{flip, imu_site};

/// Pose and rate of one IMU site, in vimu frames: NED curvilinear offsets from the origin,
/// attitude sensor-axes (FRD) to NED, body rate relative to NED in sensor axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SitePose {
    pub ned: Vector3<f64>,
    pub att: UnitQuaternion<f64>,
    pub rate: Vector3<f64>,
    /// MuJoCo's own accelerometer at the site (flat, non-rotating world), sensor axes FRD.
    pub mj_accel: Vector3<f64>,
}

/// One physics step's output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRecord {
    /// Time of the state (s from the start of the sequence; negative while settling).
    pub t: f64,
    /// Low-cost, reference.
    pub imu: [SitePose; 2],
    pub antenna_ned: Vector3<f64>,
    pub antenna_vel_ned: Vector3<f64>,
    /// Route arc length at the antenna, m (decides the scene).
    pub antenna_s: f64,
    /// Engine running (false while parked).
    pub engine_on: bool,
    /// Forward speed of the wheel-speed sensor's axle from its wheels' spin, m/s (cars).
    pub wheel_speed: Option<f64>,
}

/// A platform that MuJoCo moves along a route.
pub trait Platform {
    /// Advances one physics step and reports the state the step started from.
    fn step(&mut self) -> Result<StepRecord, SimError>;
    /// Physics step, s.
    fn dt(&self) -> f64;
    /// The MuJoCo state, for sensors that query the scene (the LiDAR's ray casts).
    fn data_mut(&mut self) -> &mut MjData<Box<MjModel>>;
}

pub(crate) struct Rig {
    pub data: MjData<Box<MjModel>>,
    pub dt: f64,
    imu: [(usize, usize, usize); 2],
    antenna: (usize, usize),
    model_file: std::path::PathBuf,
}

fn mat(m: &[f64; 9]) -> Matrix3<f64> {
    Matrix3::from_row_slice(m)
}

impl Rig {
    pub fn new(xml: &str, model_file: &std::path::Path) -> Result<Rig, SimError> {
        let model = MjModel::from_xml_string(xml).map_err(|e| SimError::Model {
            file: model_file.to_path_buf(),
            what: e.to_string(),
        })?;
        let site = |name: &str| {
            model
                .name_to_id(MjtObjBase::mjOBJ_SITE, name)
                .ok_or_else(|| SimError::Model {
                    file: model_file.to_path_buf(),
                    what: format!("no site {name:?}"),
                })
        };
        let sensor = |name: &str| {
            model
                .name_to_id(MjtObjBase::mjOBJ_SENSOR, name)
                .map(|id| model.sensor_adr()[id] as usize)
                .ok_or_else(|| SimError::Model {
                    file: model_file.to_path_buf(),
                    what: format!("no sensor {name:?}"),
                })
        };
        let mut imu = [(0, 0, 0); 2];
        for (k, role) in ["lowcost", "reference"].iter().enumerate() {
            let s = imu_site(role);
            imu[k] = (
                site(&s)?,
                sensor(&format!("{s}_gyro"))?,
                sensor(&format!("{s}_acc"))?,
            );
        }
        let antenna = (site("antenna")?, sensor("antenna_vel")?);
        let dt = model.opt().timestep;
        if (dt - 0.001).abs() > 1e-12 {
            return Err(SimError::Model {
                file: model_file.to_path_buf(),
                what: format!("timestep {dt} s: vimu-sim runs MuJoCo at 1 kHz (timestep 0.001)"),
            });
        }
        Ok(Rig {
            data: MjData::new(Box::new(model)),
            dt,
            imu,
            antenna,
            model_file: model_file.to_path_buf(),
        })
    }

    pub fn model(&self) -> &MjModel {
        self.data.model()
    }

    /// One `mj_step`; the scenario time (MuJoCo's minus the platform's settling time) of the
    /// state before the step, which MuJoCo's derived quantities now belong to. MuJoCo does not
    /// fail on a bad position, velocity or acceleration: it warns, resets the state to the
    /// model's initial one and carries on, which would splice a jump back to the start into
    /// the data. That is an error here, naming the degree of freedom.
    pub fn step(&mut self, settle_s: f64) -> Result<f64, SimError> {
        // Taken before the step too: a reset sets MuJoCo's clock back to zero.
        let t = self.data.time() - settle_s;
        self.data.step();
        let bad = [
            (MjtWarning::mjWARN_BADQPOS, "position"),
            (MjtWarning::mjWARN_BADQVEL, "velocity"),
            (MjtWarning::mjWARN_BADQACC, "acceleration"),
        ];
        for (w, quantity) in bad {
            let stat = &self.data.warning()[w as usize];
            if stat.number > 0 {
                let dof = stat.lastinfo.max(0) as usize;
                let joint = self
                    .model()
                    .dof_jntid()
                    .get(dof)
                    .and_then(|&j| {
                        self.model()
                            .id_to_name(MjtObjBase::mjOBJ_JOINT, j.max(0) as usize)
                    })
                    .unwrap_or("unnamed");
                let when = if t < 0.0 {
                    format!("while the vehicle settled, {:.3} s before the route starts", -t)
                } else {
                    format!("in the step from t = {t:.3} s")
                };
                return Err(SimError::Unstable {
                    file: self.model_file.clone(),
                    when,
                    what: format!("bad {quantity} at degree of freedom {dof}, joint {joint:?}"),
                });
            }
        }
        // As from the clock after the step (not `t` above), so that the stamps keep their bits.
        Ok(self.data.time() - self.dt - settle_s)
    }

    pub fn id(&self, kind: MjtObjBase, name: &str, file: &std::path::Path) -> Result<usize, SimError> {
        self.model()
            .name_to_id(kind, name)
            .ok_or_else(|| SimError::Model {
                file: file.to_path_buf(),
                what: format!("no {kind:?} named {name:?}"),
            })
    }

    /// The record of the state whose derived quantities MuJoCo holds now (after `mj_step`,
    /// the state before the step).
    pub fn record(&self, t: f64, antenna_s: f64, engine_on: bool) -> Result<StepRecord, SimError> {
        let f = flip();
        let d = &self.data;
        let sd = d.sensordata();
        let v3 = |a: usize| Vector3::new(sd[a], sd[a + 1], sd[a + 2]);
        let mut imu = [SitePose {
            ned: Vector3::zeros(),
            att: UnitQuaternion::identity(),
            rate: Vector3::zeros(),
            mj_accel: Vector3::zeros(),
        }; 2];
        for (k, &(site, gyro, acc)) in self.imu.iter().enumerate() {
            let p = d.site_xpos()[site];
            let r = mat(&d.site_xmat()[site]);
            let c = f * r * f;
            imu[k] = SitePose {
                ned: f * Vector3::new(p[0], p[1], p[2]),
                att: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(c)),
                rate: f * v3(gyro),
                mj_accel: f * v3(acc),
            };
        }
        let (site, vel) = self.antenna;
        let p = d.site_xpos()[site];
        let r = mat(&d.site_xmat()[site]);
        let rec = StepRecord {
            t,
            imu,
            antenna_ned: f * Vector3::new(p[0], p[1], p[2]),
            antenna_vel_ned: f * (r * v3(vel)),
            antenna_s,
            engine_on,
            wheel_speed: None,
        };
        let finite = rec.imu.iter().all(|s| {
            s.ned.iter().chain(s.rate.iter()).all(|x| x.is_finite())
                && s.att.coords.iter().all(|x| x.is_finite())
        });
        if !finite {
            return Err(SimError::Diverged { t });
        }
        Ok(rec)
    }
}
