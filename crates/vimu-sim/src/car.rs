//! The ground vehicle: MuJoCo car on an endless rough road, driven along the route.
//!
//! * Road: each wheel's mocap plane is put, every step, at the road height under the wheel
//!   (route elevation + the ISO 8608 profile of its track, left or right; the rear wheels
//!   run over the same profile as the front wheels a wheelbase later) and tilted to the
//!   road grade along the route heading.
//! * Engine: a vertical shaking force and a roll torque at the engine's second order
//!   (four-cylinder: 2 × rpm / 60 Hz), amplitudes ∝ (rpm / 3000)² × (0.3 + 0.7 × throttle),
//!   rpm from road speed through a five-speed gearbox, with a 1.5 % Gauss-Markov rpm wobble;
//!   idle when stopped, off when parked (static segments).
//! * Control: pure pursuit steering on the rear-axle point (look-ahead 4 m + 0.6 s × speed),
//!   PI speed control with grade feed-forward on a rate-limited speed command from the speed
//!   plan; stops hold the wheels with a parking-brake spring-damper on each wheel angle.

use mujoco_rs::prelude::*;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::SimError;
use crate::rig::{Platform, Rig, RigModel, StepRecord};
use crate::road::RoadProfile;
use crate::route::{A_DEC, Route};
use crate::scenario::EngineSpec;

const WHEELS: [&str; 4] = ["fl", "fr", "rl", "rr"];
const WHEEL_RADIUS: f64 = 0.32;
const WHEELBASE: f64 = 2.7;
const REAR_AXLE_X: f64 = -1.35;
/// The rear axle centre from the reference point, body forward-right-down, m (the wheel
/// hubs of vehicles/car.xml at rest).
pub const REAR_AXLE_FRD: [f64; 3] = [REAR_AXLE_X, 0.0, 0.25];
/// Time the car settles on its springs before t = 0, s.
pub const SETTLE_S: f64 = 2.0;
const A_ACC: f64 = 1.5;

pub struct Car {
    rig: Rig,
    route: Route,
    /// Common profile and the left and right tracks' own parts.
    roads: [RoadProfile; 3],
    engine: EngineSpec,
    rng: ChaCha8Rng,
    chassis: usize,
    wheel_body: [usize; 4],
    spin_qpos: [usize; 4],
    spin_dof: [usize; 4],
    steer_act: [usize; 2],
    torque_act: [usize; 4],
    road_mocap: [usize; 4],
    mass: f64,
    // Controller state.
    s: f64,
    v_cmd: f64,
    integ: f64,
    next_stop: usize,
    hold_until: Option<f64>,
    hold_angle: Option<[f64; 4]>,
    engine_on: bool,
    throttle: f64,
    phase: f64,
    rpm_wobble: f64,
}

impl Car {
    pub fn new(
        model: &RigModel,
        route: Route,
        road_class: char,
        engine: EngineSpec,
        heading0: f64,
        seeds: [u64; 4],
    ) -> Result<Car, SimError> {
        let model_file = model.file;
        let mut rig = Rig::new(model)?;
        let id = |rig: &Rig, k, n: &str| rig.id(k, n, model_file);
        let chassis = id(&rig, MjtObjBase::mjOBJ_BODY, "chassis")?;
        let mut wheel_body = [0; 4];
        let mut spin_qpos = [0; 4];
        let mut spin_dof = [0; 4];
        let mut torque_act = [0; 4];
        let mut road_mocap = [0; 4];
        for (i, w) in WHEELS.iter().enumerate() {
            wheel_body[i] = id(&rig, MjtObjBase::mjOBJ_BODY, &format!("wheel_{w}"))?;
            let j = id(&rig, MjtObjBase::mjOBJ_JOINT, &format!("spin_{w}"))?;
            spin_qpos[i] = rig.model().jnt_qposadr()[j] as usize;
            spin_dof[i] = rig.model().jnt_dofadr()[j] as usize;
            torque_act[i] = id(&rig, MjtObjBase::mjOBJ_ACTUATOR, &format!("torque_{w}"))?;
            let b = id(&rig, MjtObjBase::mjOBJ_BODY, &format!("road_{w}"))?;
            let m = rig.model().body_mocapid()[b];
            if m < 0 {
                return Err(SimError::Model {
                    file: model_file.to_path_buf(),
                    what: format!("body road_{w} must be a mocap body"),
                });
            }
            road_mocap[i] = m as usize;
        }
        let steer_act = [
            id(&rig, MjtObjBase::mjOBJ_ACTUATOR, "steer_fl")?,
            id(&rig, MjtObjBase::mjOBJ_ACTUATOR, "steer_fr")?,
        ];
        let mass: f64 = rig.model().body_mass().iter().sum();
        // Start pose: heading psi0 from north toward east is a rotation by -psi0 about the
        // MuJoCo world z (up) axis.
        {
            let q = rig.data.qpos_mut();
            let half = -0.5 * heading0;
            q[3] = half.cos();
            q[4] = 0.0;
            q[5] = 0.0;
            q[6] = half.sin();
        }
        rig.data.forward();
        let [common, left, right, eng] = seeds;
        Ok(Car {
            rig,
            route,
            roads: [
                RoadProfile::new(road_class, 200.0, common),
                RoadProfile::new(road_class, 3.0, left),
                RoadProfile::new(road_class, 3.0, right),
            ],
            engine,
            rng: ChaCha8Rng::seed_from_u64(eng),
            chassis,
            wheel_body,
            spin_qpos,
            spin_dof,
            steer_act,
            torque_act,
            road_mocap,
            mass,
            s: 0.0,
            v_cmd: 0.0,
            integ: 0.0,
            next_stop: 0,
            hold_until: None,
            hold_angle: None,
            engine_on: false,
            throttle: 0.0,
            phase: 0.0,
            rpm_wobble: 0.0,
        })
    }

    pub fn route(&self) -> &Route {
        &self.route
    }

    fn rpm(&self, v: f64) -> f64 {
        let e = &self.engine;
        let gear = e.shift_mps.iter().filter(|&&s| v > s).count();
        (v * e.rpm_per_mps[gear]).max(e.idle_rpm) * (1.0 + self.rpm_wobble)
    }

    /// Sets controls, road planes and engine forces from the state MuJoCo last computed.
    fn control(&mut self, t: f64) {
        let dt = self.rig.dt;
        let st = self.observe();
        self.s = self.route.project(st.ne, self.s);
        let s = self.s;
        let (hold, engine_on) = self.stops(t, s, st.v);
        let stops = self.route.stops();
        let next_stop_s = stops.get(self.next_stop).map(|st| st.s);
        let v_ref = if hold {
            0.0
        } else {
            self.route.planned_speed(s, next_stop_s)
        };
        self.v_cmd += (v_ref - self.v_cmd).clamp(-1.5 * A_DEC * dt, A_ACC * dt);
        if hold {
            self.v_cmd = 0.0;
        }

        let delta = self.steering(&st, s);
        let torque = self.wheel_torques(&st, s, hold, dt);
        self.engine_on = engine_on;
        let frc = self.engine_vibration(&st, engine_on, dt);
        let planes = self.road_planes(&st, s, dt);
        self.apply(planes, frc, delta, torque);
    }

    /// What the controllers read of MuJoCo's last state.
    fn observe(&self) -> Observed {
        let d = &self.rig.data;
        let xp = d.xpos()[self.chassis];
        let xm = d.xmat()[self.chassis];
        // Chassis forward axis in world (column 0 of the body-to-world matrix).
        let fwd = Vector3::new(xm[0], xm[3], xm[6]);
        let qv = d.qvel();
        Observed {
            xp,
            fwd,
            up: Vector3::new(xm[2], xm[5], xm[8]),
            psi: (-fwd.y).atan2(fwd.x),
            v: qv[0] * fwd.x + qv[1] * fwd.y + qv[2] * fwd.z,
            ne: [xp[0], -xp[1]],
            com: d.xipos()[self.chassis],
            wheel_pos: std::array::from_fn(|i| d.xpos()[self.wheel_body[i]]),
            wheel_angle: std::array::from_fn(|i| d.qpos()[self.spin_qpos[i]]),
            wheel_rate: std::array::from_fn(|i| d.qvel()[self.spin_dof[i]]),
        }
    }

    /// Stops: arrive, hold, release. Returns (hold the car, engine running).
    fn stops(&mut self, t: f64, s: f64, v: f64) -> (bool, bool) {
        let stops = self.route.stops();
        let mut hold = t < 0.0;
        let mut engine_on = t >= 0.0;
        if let Some(until) = self.hold_until {
            if t >= until {
                self.hold_until = None;
                self.next_stop += 1;
                self.integ = 0.0;
            } else {
                hold = true;
                engine_on = !stops[self.next_stop].engine_off;
            }
        } else if t >= 0.0
            && let Some(st) = stops.get(self.next_stop)
            && ((st.s - s < 2.5 && v.abs() < 0.3) || s > st.s + 2.5)
        {
            self.hold_until = Some(t + st.duration);
            hold = true;
            engine_on = !st.engine_off;
        }
        if t >= 0.0 && s >= self.route.length() - 3.0 && v.abs() < 0.3 && self.next_stop >= stops.len() {
            hold = true; // end of the route: wait with the engine idling
        }
        (hold, engine_on)
    }

    /// Pure pursuit from the rear axle: the steering angle.
    fn steering(&self, st: &Observed, s: f64) -> f64 {
        let (ne, psi, v) = (st.ne, st.psi, st.v);
        let rear = [ne[0] + REAR_AXLE_X * psi.cos(), ne[1] + REAR_AXLE_X * psi.sin()];
        let ld = 4.0 + 0.6 * v.abs();
        let (goal, _) = self.route.point(s + REAR_AXLE_X + ld);
        let (dn, de) = (goal[0] - rear[0], goal[1] - rear[1]);
        let alpha = de.atan2(dn) - psi;
        let dist = (dn * dn + de * de).sqrt().max(1.0);
        (2.0 * WHEELBASE * alpha.sin() / dist).atan().clamp(-0.6, 0.6)
    }

    /// Speed control: drive and brake torques per wheel, or the parking brake.
    fn wheel_torques(&mut self, st: &Observed, s: f64, hold: bool, dt: f64) -> [f64; 4] {
        let (v, wheel_angle, wheel_rate) = (st.v, st.wheel_angle, st.wheel_rate);
        let (_, grade) = self.route.elevation(s);
        let mut torque = [0.0; 4];
        let parked = hold || (self.v_cmd < 0.05 && v.abs() < 0.5);
        if parked {
            let ang = *self.hold_angle.get_or_insert(wheel_angle);
            // Parking brake: stiff enough to hold 12 % grades within 0.1 rad, damped.
            for i in 0..4 {
                torque[i] = -2500.0 * (wheel_angle[i] - ang[i]) - 300.0 * wheel_rate[i];
            }
            self.integ = 0.0;
            self.throttle = 0.0;
        } else {
            self.hold_angle = None;
            let e = self.v_cmd - v;
            self.integ = (self.integ + e * dt).clamp(-3.0, 3.0);
            let force = self.mass * (0.8 * e + 0.25 * self.integ + 9.81 * grade.atan().sin())
                + 0.012 * self.mass * 9.81;
            if force >= 0.0 {
                let tq = (force * WHEEL_RADIUS / 2.0).min(1500.0);
                torque[2] = tq;
                torque[3] = tq;
                self.throttle = (tq / 1500.0).min(1.0);
            } else {
                for (i, t) in torque.iter_mut().enumerate() {
                    *t = (force * WHEEL_RADIUS / 4.0).max(-2500.0) * wheel_rate[i].signum().max(0.0);
                }
                self.throttle = 0.0;
            }
        }
        torque
    }

    /// Engine vibration on the chassis (world-frame force and torque at the body's COM).
    fn engine_vibration(&mut self, st: &Observed, engine_on: bool, dt: f64) -> [f64; 6] {
        let (xp, fwd, v) = (st.xp, st.fwd, st.v);
        let wob: f64 = StandardNormal.sample(&mut self.rng);
        let phi = (-dt / 1.0f64).exp();
        self.rpm_wobble = phi * self.rpm_wobble + 0.015 * (1.0 - phi * phi).sqrt() * wob;
        let rpm = self.rpm(v.abs());
        let mut frc = [0.0; 6];
        if engine_on {
            self.phase = (self.phase + 2.0 * std::f64::consts::PI * 2.0 * rpm / 60.0 * dt)
                % (2.0 * std::f64::consts::PI);
            let amp = (rpm / 3000.0).powi(2) * (0.3 + 0.7 * self.throttle);
            let (sn, cs) = self.phase.sin_cos();
            let up = st.up;
            let fz = self.engine.force_n * amp * sn;
            let tx = self.engine.torque_nm * amp * cs;
            // The engine sits 1.5 m ahead of the reference point: the force there also
            // pitches the body.
            let com = st.com;
            let at = Vector3::new(xp[0], xp[1], xp[2]) + fwd * 1.5 - Vector3::new(com[0], com[1], com[2]);
            let force = up * fz;
            let tq = fwd * tx + at.cross(&force);
            frc = [force.x, force.y, force.z, tq.x, tq.y, tq.z];
        }

        frc
    }

    /// Road planes under each wheel: the route's elevation and grade plus the road profile.
    fn road_planes(&mut self, st: &Observed, s: f64, dt: f64) -> [([f64; 3], [f64; 4]); 4] {
        let (xp, fwd, v) = (st.xp, st.fwd, st.v);
        let mut planes = [([0.0; 3], [1.0, 0.0, 0.0, 0.0]); 4];
        for (i, plane) in planes.iter_mut().enumerate() {
            let wp = st.wheel_pos[i];
            let along = (wp[0] - xp[0]) * fwd.x + (wp[1] - xp[1]) * fwd.y;
            let sw = s + along + v * dt;
            let (zr, gr) = self.route.elevation(sw);
            // Half the ISO density in each part keeps each track's short-wave density at the
            // class value.
            let (zc, gc) = self.roads[0].at(sw);
            let (zo, go) = self.roads[1 + i % 2].at(sw);
            let (zq, gq) = (
                (zc + zo) * std::f64::consts::FRAC_1_SQRT_2,
                (gc + go) * std::f64::consts::FRAC_1_SQRT_2,
            );
            let slope = gr + gq;
            let (_, psi_r) = self.route.point(sw);
            // Heading direction in the world (x north, y west) and the tilted normal.
            let (dx, dy) = (psi_r.cos(), -psi_r.sin());
            let n = Vector3::new(-slope * dx, -slope * dy, 1.0).normalize();
            let q = nalgebra::Quaternion::new(1.0 + n.z, -n.y, n.x, 0.0).normalize();
            *plane = ([wp[0], wp[1], zr + zq], [q.w, q.i, q.j, q.k]);
        }

        planes
    }

    /// Writes the road planes, the engine forces and the controls into MuJoCo.
    fn apply(&mut self, planes: [([f64; 3], [f64; 4]); 4], frc: [f64; 6], delta: f64, torque: [f64; 4]) {
        let data = &mut self.rig.data;
        for (i, (p, q)) in planes.iter().enumerate() {
            data.mocap_pos_mut()[self.road_mocap[i]] = *p;
            data.mocap_quat_mut()[self.road_mocap[i]] = *q;
        }
        data.xfrc_applied_mut()[self.chassis] = frc;
        let ctrl = data.ctrl_mut();
        // A right turn (positive yaw in NED) is a negative rotation about MuJoCo's z-up axis.
        ctrl[self.steer_act[0]] = -delta;
        ctrl[self.steer_act[1]] = -delta;
        for i in 0..4 {
            ctrl[self.torque_act[i]] = torque[i];
        }
    }
}

/// MuJoCo's state as the controllers read it.
struct Observed {
    xp: [f64; 3],
    fwd: Vector3<f64>,
    up: Vector3<f64>,
    psi: f64,
    v: f64,
    ne: [f64; 2],
    com: [f64; 3],
    wheel_pos: [[f64; 3]; 4],
    wheel_angle: [f64; 4],
    wheel_rate: [f64; 4],
}

impl Platform for Car {
    fn physics_hz(&self) -> usize {
        self.rig.hz
    }

    fn data_mut(&mut self) -> &mut MjData<Box<MjModel>> {
        &mut self.rig.data
    }

    fn step(&mut self) -> Result<StepRecord, SimError> {
        // The rear axle's wheel-speed sensors (not steered), averaged: the axle centre's speed
        // at the nominal tyre radius, in the state the step starts from (as the record).
        let qv = self.rig.data.qvel();
        let wheel_speed = 0.5 * (qv[self.spin_dof[2]] + qv[self.spin_dof[3]]) * WHEEL_RADIUS;
        let t = self.rig.step(SETTLE_S)?;
        let ant = self.rig.record(t, 0.0, self.engine_on)?;
        let ne = [ant.antenna_ned.x, ant.antenna_ned.y];
        let antenna_s = self.route.project(ne, self.s);
        self.control(t + self.rig.dt);
        Ok(StepRecord {
            antenna_s,
            wheel_speed: Some(wheel_speed),
            ..ant
        })
    }
}
