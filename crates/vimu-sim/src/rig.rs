//! A MuJoCo model with vimu's sensor sites, and what one physics step reports.

use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::SimError;
use crate::mjcf::{flip, imu_site};
use crate::mount::LinearMount;
use crate::scenario::{Integrator, MountModel, MountSpec, SensorSpec};

/// Pose and rate of one IMU site, in vimu frames: NED curvilinear offsets from the origin,
/// attitude sensor-axes (FRD) to NED, body rate relative to NED in sensor axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SitePose {
    pub ned: Vector3<f64>,
    pub att: UnitQuaternion<f64>,
    pub rate: Vector3<f64>,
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
    /// Physics steps per second (the model's timestep is exactly its inverse).
    fn physics_hz(&self) -> usize;
    /// The MuJoCo state, for sensors that query the scene (the LiDAR's ray casts).
    fn data_mut(&mut self) -> &mut MjData<Box<MjModel>>;
}

/// A completed vehicle model: its MJCF text, the file it came from (for messages), and the
/// brackets of the low-cost and the reference IMU that move beside MuJoCo.
#[derive(Clone, Copy, Debug)]
pub struct RigModel<'a> {
    pub xml: &'a str,
    pub file: &'a std::path::Path,
    pub mounts: [Option<MountSpec>; 2],
    /// Steps per second in place of the model's timestep.
    pub physics_hz: Option<u32>,
    /// Integrator in place of the model's.
    pub integrator: Option<Integrator>,
}

impl<'a> RigModel<'a> {
    /// `sensors` low-cost then reference: their mounts with `model = "linear"`.
    pub fn new(xml: &'a str, file: &'a std::path::Path, sensors: [&SensorSpec; 2]) -> Self {
        RigModel {
            xml,
            file,
            mounts: sensors.map(|s| s.mount.filter(|m| m.model == MountModel::Linear)),
            physics_hz: None,
            integrator: None,
        }
    }
}

/// A bracket beside MuJoCo and where its sensor is at the state MuJoCo last derived.
struct Bracket {
    mount: LinearMount,
    /// The site's body, for its angular acceleration.
    body: usize,
    /// Position (MuJoCo world), sensor-to-world rotation and sensor-axes rate.
    now: (Vector3<f64>, Matrix3<f64>, Vector3<f64>),
}

pub(crate) struct Rig {
    pub data: MjData<Box<MjModel>>,
    pub dt: f64,
    pub hz: usize,
    imu: [(usize, usize, usize); 2],
    antenna: (usize, usize),
    brackets: [Option<Bracket>; 2],
    model_file: std::path::PathBuf,
}

/// MuJoCo's integrator and, with it, whether the Euler step takes joint damping implicitly.
fn set_integrator(opt: &mut MjOption, i: Integrator) {
    let eulerdamp = MjtDisableBit::mjDSBL_EULERDAMP as i32;
    opt.disableflags &= !eulerdamp;
    opt.integrator = match i {
        Integrator::Euler => MjtIntegrator::mjINT_EULER,
        Integrator::EulerExplicit => {
            opt.disableflags |= eulerdamp;
            MjtIntegrator::mjINT_EULER
        }
        Integrator::Implicitfast => MjtIntegrator::mjINT_IMPLICITFAST,
        Integrator::Rk4 => MjtIntegrator::mjINT_RK4,
    } as i32;
}

fn mat(m: &[f64; 9]) -> Matrix3<f64> {
    Matrix3::from_row_slice(m)
}

impl Rig {
    pub fn new(rig: &RigModel) -> Result<Rig, SimError> {
        let model_file = rig.file;
        let mut model = MjModel::from_xml_string(rig.xml).map_err(|e| SimError::Model {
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
        if let Some(hz) = rig.physics_hz {
            model.opt_mut().timestep = 1.0 / f64::from(hz);
        }
        if let Some(i) = rig.integrator {
            set_integrator(model.opt_mut(), i);
        }
        let dt = model.opt().timestep;
        let hz = (1.0 / dt).round();
        if !((100.0..=10_000.0).contains(&hz) && (hz * dt - 1.0).abs() < 1e-9) {
            return Err(SimError::Model {
                file: model_file.to_path_buf(),
                what: format!(
                    "timestep {dt} s must be 1/N s for a whole N of 100 to 10000 steps per second \
                     (0.001 for 1 kHz, 0.0016666666666666668 for 600 Hz)"
                ),
            });
        }
        let brackets = std::array::from_fn(|k| {
            rig.mounts[k].map(|m| Bracket {
                mount: LinearMount::new(&m, dt),
                body: model.site_bodyid()[imu[k].0] as usize,
                now: (Vector3::zeros(), Matrix3::identity(), Vector3::zeros()),
            })
        });
        Ok(Rig {
            data: MjData::new(Box::new(model)),
            dt,
            hz: hz as usize,
            imu,
            antenna,
            brackets,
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
        self.move_brackets();
        // As from the clock after the step (not `t` above), so that the stamps keep their bits.
        Ok(self.data.time() - self.dt - settle_s)
    }

    /// Each bracket's sensor pose at the state MuJoCo derived in the last step, then the
    /// bracket's own step under the base motion of that state.
    fn move_brackets(&mut self) {
        let d = &self.data;
        let sd = d.sensordata();
        for (k, b) in self.brackets.iter_mut().enumerate() {
            let Some(b) = b else { continue };
            let (site, gyro, acc) = self.imu[k];
            let p = d.site_xpos()[site];
            let r = mat(&d.site_xmat()[site]);
            let base_rate = Vector3::new(sd[gyro], sd[gyro + 1], sd[gyro + 2]);
            let def = b.mount.deflection();
            let rot = def.rotation();
            b.now = (
                Vector3::new(p[0], p[1], p[2]) + r * def.x,
                r * rot,
                def.sensor_rate(&base_rate),
            );
            // cacc: the body's angular acceleration first, in world axes.
            let c = d.cacc()[b.body];
            let alpha = r.transpose() * Vector3::new(c[0], c[1], c[2]);
            let force = Vector3::new(sd[acc], sd[acc + 1], sd[acc + 2]);
            b.mount.advance(&force, &alpha);
        }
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
        let imu: [SitePose; 2] = std::array::from_fn(|k| {
            let (site, gyro, _) = self.imu[k];
            let (p, r, w) = match &self.brackets[k] {
                Some(b) => b.now,
                None => {
                    let p = d.site_xpos()[site];
                    (
                        Vector3::new(p[0], p[1], p[2]),
                        mat(&d.site_xmat()[site]),
                        v3(gyro),
                    )
                }
            };
            SitePose {
                ned: f * p,
                att: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(f * r * f)),
                rate: f * w,
            }
        });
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_integrator_takes_the_step_it_names() {
        // m ẍ = -k x - c ẋ on one slide, stepped by MuJoCo and by each scheme written out.
        let (m, k, c, h) = (2.0, 800.0, 30.0, 1.0 / 600.0);
        let xml = format!(
            "<mujoco><option timestep=\"{h}\" gravity=\"0 0 0\"/><worldbody><body>\
             <joint type=\"slide\" axis=\"1 0 0\" stiffness=\"{k}\" damping=\"{c}\"/>\
             <geom type=\"sphere\" size=\"0.1\" mass=\"{m}\"/></body></worldbody></mujoco>"
        );
        let acc = |x: f64, v: f64, mass: f64| (-k * x - c * v) / mass;
        let semi_implicit = |(x, v): (f64, f64), mass: f64| {
            let v1 = v + h * acc(x, v, mass);
            (x + h * v1, v1)
        };
        let rk4 = |(x, v): (f64, f64)| {
            let f = |x: f64, v: f64| (v, acc(x, v, m));
            let k1 = f(x, v);
            let k2 = f(x + h / 2.0 * k1.0, v + h / 2.0 * k1.1);
            let k3 = f(x + h / 2.0 * k2.0, v + h / 2.0 * k2.1);
            let k4 = f(x + h * k3.0, v + h * k3.1);
            (
                x + h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
                v + h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
            )
        };
        let mut ends = Vec::new();
        for i in [
            Integrator::Euler,
            Integrator::EulerExplicit,
            Integrator::Implicitfast,
            Integrator::Rk4,
        ] {
            let mut model = MjModel::from_xml_string(&xml).unwrap();
            set_integrator(model.opt_mut(), i);
            let mut data = MjData::new(Box::new(model));
            data.qpos_mut()[0] = 0.01;
            let mut want = (0.01, 0.0);
            for step in 0..300 {
                data.step();
                want = match i {
                    // Implicit damping: (m + h c) a = -k x - c v.
                    Integrator::Euler | Integrator::Implicitfast => semi_implicit(want, m + h * c),
                    Integrator::EulerExplicit => semi_implicit(want, m),
                    Integrator::Rk4 => rk4(want),
                };
                let (x, v) = (data.qpos()[0], data.qvel()[0]);
                assert!(
                    (x - want.0).abs() < 1e-12 && (v - want.1).abs() < 1e-10,
                    "{i:?}, step {step}: ({x}, {v}) against ({}, {})",
                    want.0,
                    want.1
                );
            }
            ends.push(want.0);
        }
        // The schemes differ by far more than the tolerance, so a setting that did not take
        // would fail above.
        let apart = |a: f64, b: f64| (a - b).abs() > 0.01 * a.abs();
        assert!(apart(ends[0], ends[1]) && apart(ends[0], ends[3]), "{ends:?}");
    }
}
