//! The airborne platform: a MuJoCo quadrotor flying the route as survey lines.
//!
//! * Reference: a carrot on the route at arc length `s_ref`, advanced at the speed plan with
//!   a 1.5 m/s² acceleration limit, at the flight height above the take-off point plus the
//!   route's elevation profile; heading along the route.
//! * Phases: parked on its skids with the motors off during static segments (landing first
//!   when airborne), a 1.5 m/s climb to the flight height, the route, hovering at stops and
//!   after the route's end.
//! * Control: PD position loop to a desired specific force, geometric attitude control
//!   (Lee et al. 2010) on SO(3) to body torques, a fixed mixer to four rotor thrusts.
//! * Vibration: each rotor's imbalance force, rotating in the rotor plane at the rotor's
//!   speed (rotor_hz at hover, ∝ √thrust), amplitude ∝ speed², applied at the rotor.

use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::SimError;
use crate::car::SETTLE_S;
use crate::mjcf::flip;
use crate::rig::{Platform, Rig, RigModel, StepRecord};
use crate::route::Route;
use crate::scenario::FlightSpec;

const YAW_PER_N: f64 = 0.016;
const CLIMB: f64 = 1.5;
const ACC: f64 = 1.5;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Parked { until: f64 },
    Descend { then_park: f64 },
    Climb,
    Fly,
    Hover { until: f64 },
}

pub struct Multirotor {
    rig: Rig,
    route: Route,
    flight: FlightSpec,
    chassis: usize,
    rotors: [usize; 4],
    rotor_pos: [Vector3<f64>; 4],
    mix_inv: Matrix4<f64>,
    mass: f64,
    inertia: Vector3<f64>,
    phase: Phase,
    next_stop: usize,
    s_ref: f64,
    v_ref: f64,
    z_ref: f64,
    rotor_phase: [f64; 4],
    thrust: [f64; 4],
    hover_thrust: f64,
}

impl Multirotor {
    pub fn new(
        model: &RigModel,
        route: Route,
        flight: FlightSpec,
        heading0: f64,
        seed: u64,
    ) -> Result<Multirotor, SimError> {
        let model_file = model.file;
        let mut rig = Rig::new(model)?;
        let chassis = rig.id(MjtObjBase::mjOBJ_BODY, "chassis", model_file)?;
        let mut rotors = [0; 4];
        let mut rotor_pos = [Vector3::zeros(); 4];
        for i in 0..4 {
            rotors[i] = rig.id(MjtObjBase::mjOBJ_ACTUATOR, &format!("rotor_{i}"), model_file)?;
            let site = rig.id(MjtObjBase::mjOBJ_SITE, &format!("rotor_{i}"), model_file)?;
            let p = rig.model().site_pos()[site];
            rotor_pos[i] = Vector3::new(p[0], p[1], p[2]);
        }
        // Rows: total thrust, roll, pitch and yaw torque (MuJoCo body axes, z up) per rotor
        // thrust; yaw signs alternate with the spin direction.
        let mut mix = Matrix4::zeros();
        for (i, p) in rotor_pos.iter().enumerate() {
            let yaw = if i % 2 == 0 { YAW_PER_N } else { -YAW_PER_N };
            mix.set_column(i, &Vector4::new(1.0, p.y, -p.x, yaw));
        }
        let mix_inv = mix.try_inverse().ok_or_else(|| SimError::Model {
            file: model_file.to_path_buf(),
            what: "rotor layout gives a singular mixer".into(),
        })?;
        let mass = rig.model().body_subtreemass()[chassis];
        let i = rig.model().body_inertia()[chassis];
        {
            let q = rig.data.qpos_mut();
            let half = -0.5 * heading0;
            q[3] = half.cos();
            q[6] = half.sin();
        }
        rig.data.forward();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let rotor_phase = std::array::from_fn(|_| rng.random_range(0.0..std::f64::consts::TAU));
        let hover_thrust = mass * 9.81 / 4.0;
        Ok(Multirotor {
            rig,
            route,
            flight,
            chassis,
            rotors,
            rotor_pos,
            mix_inv,
            mass,
            inertia: Vector3::new(i[0], i[1], i[2]),
            phase: Phase::Climb,
            next_stop: 0,
            s_ref: 0.0,
            v_ref: 0.0,
            z_ref: 0.0,
            rotor_phase,
            thrust: [0.0; 4],
            hover_thrust,
        })
    }

    fn control(&mut self, t: f64) {
        let dt = self.rig.dt;
        let st = self.observe();
        let motors_on = self.phase_logic(t, st.height, st.v, dt);
        let target = self.carrot(dt);
        self.attitude_control(&st, &target, motors_on);
        let (force, torque) = self.rotor_imbalance(&st, motors_on, dt);
        let data = &mut self.rig.data;
        data.xfrc_applied_mut()[self.chassis] = [force.x, force.y, force.z, torque.x, torque.y, torque.z];
        let ctrl = data.ctrl_mut();
        for i in 0..4 {
            ctrl[self.rotors[i]] = self.thrust[i];
        }
    }

    /// What the controllers read of MuJoCo's last state, in NED and FRD.
    fn observe(&self) -> Observed {
        let f = flip();
        let d = &self.rig.data;
        let xp = d.xpos()[self.chassis];
        let r_mj = Matrix3::from_row_slice(&d.xmat()[self.chassis]);
        let p = f * Vector3::new(xp[0], xp[1], xp[2]); // NED
        let qv = d.qvel();
        let com = d.xipos()[self.chassis];
        Observed {
            origin: Vector3::new(xp[0], xp[1], xp[2]),
            com: Vector3::new(com[0], com[1], com[2]),
            r_mj,
            p,
            v: f * Vector3::new(qv[0], qv[1], qv[2]),
            // Free-joint angular velocity is in the body frame.
            w_frd: f * Vector3::new(qv[3], qv[4], qv[5]),
            c_bn: f * r_mj * f, // FRD to NED
            height: -p.z,
        }
    }

    /// The flight phase (parked, climb, fly, hover, descend) and its height reference;
    /// returns whether the motors run.
    fn phase_logic(&mut self, t: f64, height: f64, v: Vector3<f64>, dt: f64) -> bool {
        let stops = self.route.stops();
        let flying_height = self.flight.height_m + self.route.elevation(self.s_ref).0;
        let mut motors_on = true;
        match self.phase {
            Phase::Parked { until } => {
                motors_on = false;
                if t >= until && t >= 0.0 {
                    self.phase = Phase::Climb;
                    self.next_stop += 1;
                }
            }
            Phase::Descend { then_park } => {
                self.z_ref = (self.z_ref - 1.0 * dt).max(-0.5);
                if height < 0.25 && v.norm() < 0.3 {
                    self.phase = Phase::Parked { until: t + then_park };
                }
            }
            Phase::Climb => {
                self.z_ref = (self.z_ref + CLIMB * dt).min(flying_height);
                if height > flying_height - 0.5 {
                    self.phase = Phase::Fly;
                }
            }
            Phase::Hover { until } => {
                if t >= until {
                    self.phase = Phase::Fly;
                    self.next_stop += 1;
                }
            }
            Phase::Fly => {
                self.z_ref = flying_height;
            }
        }
        if t < 0.0 {
            motors_on = false;
        }
        if let (Phase::Fly | Phase::Climb, Some(st)) = (self.phase, stops.get(self.next_stop))
            && (st.s - self.s_ref < 0.05 && self.v_ref < 0.05)
        {
            self.phase = if st.engine_off {
                if height < 0.25 {
                    Phase::Parked {
                        until: t + st.duration,
                    }
                } else {
                    Phase::Descend {
                        then_park: st.duration,
                    }
                }
            } else {
                Phase::Hover {
                    until: t + st.duration,
                }
            };
        }
        motors_on
    }

    /// The carrot along the route: reference position, velocity, feed-forward acceleration
    /// and heading.
    fn carrot(&mut self, dt: f64) -> Target {
        let stops = self.route.stops();
        if self.phase == Phase::Fly {
            let next = stops.get(self.next_stop).map(|s| s.s);
            let plan = self.route.planned_speed(self.s_ref, next);
            self.v_ref += (plan - self.v_ref).clamp(-ACC * dt, ACC * dt);
            self.s_ref = (self.s_ref + self.v_ref * dt).min(self.route.length());
        } else {
            self.v_ref = 0.0;
        }
        let (ne, psi) = self.route.point(self.s_ref);
        let tangent = Vector3::new(psi.cos(), psi.sin(), 0.0);
        let p_ref = Vector3::new(ne[0], ne[1], -self.z_ref);
        let climb_rate = if self.phase == Phase::Climb { -CLIMB } else { 0.0 };
        let v_ref = tangent * self.v_ref + Vector3::new(0.0, 0.0, climb_rate);
        let a_ff = Vector3::new(-psi.sin(), psi.cos(), 0.0)
            * (self.route.curvature(self.s_ref) * self.v_ref.powi(2));

        Target {
            p_ref,
            v_ref,
            a_ff,
            psi,
        }
    }

    /// Position loop (desired acceleration, the specific force the rotors must make, tilt
    /// under 30°) and attitude loop: the four rotor thrusts.
    fn attitude_control(&mut self, st: &Observed, target: &Target, motors_on: bool) {
        let f = flip();
        let (p, v, w_frd, c_bn) = (st.p, st.v, st.w_frd, st.c_bn);
        let Target {
            p_ref,
            v_ref,
            a_ff,
            psi,
        } = *target;
        let e_p = (p_ref - p).map(|x| x.clamp(-8.0, 8.0));
        let a_des = e_p.component_mul(&Vector3::new(1.2, 1.2, 2.0)) + (v_ref - v) * 2.2 + a_ff;
        let g = Vector3::new(0.0, 0.0, 9.81);
        let mut f_des = (a_des - g) * self.mass; // thrust force, NED (points up: negative z)
        // Keep the tilt under 30°.
        let vert = -f_des.z;
        let horiz = f_des.xy().norm();
        let max_h = vert.max(0.1) * 30f64.to_radians().tan();
        if horiz > max_h {
            let k = max_h / horiz;
            f_des.x *= k;
            f_des.y *= k;
        }
        let b3 = -f_des.normalize(); // desired body down axis
        let b1c = Vector3::new(psi.cos(), psi.sin(), 0.0);
        let b2 = b3.cross(&b1c).normalize();
        let b1 = b2.cross(&b3);
        let r_des = Matrix3::from_columns(&[b1, b2, b3]);
        let e_r_m = r_des.transpose() * c_bn - c_bn.transpose() * r_des;
        let e_r = 0.5 * Vector3::new(e_r_m[(2, 1)], e_r_m[(0, 2)], e_r_m[(1, 0)]);
        let wn = 10.0;
        let k_r = self.inertia * wn * wn;
        let k_w = self.inertia * (2.0 * 0.8 * wn);
        let tau_frd = -k_r.component_mul(&e_r) - k_w.component_mul(&w_frd);
        let thrust_total = (-f_des.dot(&(c_bn * Vector3::z()))).max(0.0);
        let tau_mj = f * tau_frd;
        let u = self.mix_inv * Vector4::new(thrust_total, tau_mj.x, tau_mj.y, tau_mj.z);
        for i in 0..4 {
            self.thrust[i] = if motors_on { u[i].clamp(0.0, 20.0) } else { 0.0 };
        }
    }

    /// Rotor imbalance at each rotor's speed: world-frame force and torque at the COM.
    fn rotor_imbalance(&mut self, st: &Observed, motors_on: bool, dt: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (r_mj, com, origin) = (st.r_mj, st.com, st.origin);
        let mut force = Vector3::zeros();
        let mut torque = Vector3::zeros();
        for i in 0..4 {
            if !motors_on {
                continue;
            }
            let ratio = (self.thrust[i] / self.hover_thrust).max(0.0).sqrt();
            let hz = self.flight.rotor_hz * ratio;
            let dir = if i % 2 == 0 { 1.0 } else { -1.0 };
            self.rotor_phase[i] =
                (self.rotor_phase[i] + dir * std::f64::consts::TAU * hz * dt) % std::f64::consts::TAU;
            let amp = self.flight.rotor_force_n * ratio * ratio;
            let (sn, cs) = self.rotor_phase[i].sin_cos();
            let fb = Vector3::new(cs, sn, 0.0) * amp;
            let fw = r_mj * fb;
            let at = origin + r_mj * self.rotor_pos[i] - com;
            force += fw;
            torque += at.cross(&fw);
        }
        (force, torque)
    }
}

/// MuJoCo's state as the controllers read it.
struct Observed {
    origin: Vector3<f64>,
    com: Vector3<f64>,
    r_mj: Matrix3<f64>,
    p: Vector3<f64>,
    v: Vector3<f64>,
    w_frd: Vector3<f64>,
    c_bn: Matrix3<f64>,
    height: f64,
}

/// Where the controller wants the multirotor.
#[derive(Clone, Copy)]
struct Target {
    p_ref: Vector3<f64>,
    v_ref: Vector3<f64>,
    a_ff: Vector3<f64>,
    psi: f64,
}

impl Platform for Multirotor {
    fn physics_hz(&self) -> usize {
        self.rig.hz
    }

    fn data_mut(&mut self) -> &mut MjData<Box<MjModel>> {
        &mut self.rig.data
    }

    fn step(&mut self) -> Result<StepRecord, SimError> {
        let t = self.rig.step(SETTLE_S)?;
        let rec = self.rig.record(t, 0.0, self.thrust.iter().any(|&x| x > 0.0))?;
        let ne = [rec.antenna_ned.x, rec.antenna_ned.y];
        let antenna_s = self.route.project(ne, self.s_ref);
        self.control(t + self.rig.dt);
        Ok(StepRecord { antenna_s, ..rec })
    }
}
