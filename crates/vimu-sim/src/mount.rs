//! A compliant IMU bracket as a linear system beside MuJoCo.
//!
//! The bracket is the one `mjcf` can also write into the model: a box of the sensor's mass on
//! three slides and three hinges (in that order, axes along the mount's x, y, z) with springs
//! and dampers, its mass centre `e` off the sensing point where the joints act. Its
//! deflections are micrometres and microradians while the base it sits on turns at most a few
//! rad/s, so its motion relative to the base is linear to far below rounding: with
//! q = (x, θ) the slide and hinge coordinates and u = (f, α) the base's specific force and
//! angular acceleration at the sensing point, in mount axes,
//!
//!   M (q̈ + u) + C q̇ + K q = 0,   M = [[m I, -m [e×]], [m [e×], I_o]],
//!
//! I_o the inertia about the sensing point. What is left out is the base's rate acting on the
//! deflection (Coriolis 2ω × ẋ, centripetal ω × (ω × x), gyroscopic ω × I ω): relative to the
//! spring terms these are of order ω / ω_mount, below 1e-3 for a car. Holding u over each
//! physics step, as MuJoCo holds the chassis acceleration, the step is solved exactly by the
//! matrix exponential; so a mount of any stiffness costs the same and adds no degrees of
//! freedom to MuJoCo's constraint solver. The reaction on the vehicle (the sensor's mass
//! against the chassis's) is the part given up; the mass itself stays on the chassis.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use vimu_core::attitude::skew;

use crate::scenario::MountSpec;
use crate::scene::flip;

/// Half-sizes of the box that carries the sensor's mass (MuJoCo mount axes), m.
pub fn box_half_m() -> [f64; 3] {
    let a = 0.03;
    [a, a, 0.6 * a]
}

/// Stiffness and damping of the six joints (slides x, y, z, hinges x, y, z) and the
/// mass centre offset in MuJoCo mount axes. Each hinge's stiffness is set from the box's
/// inertia about that hinge axis, parallel-axis term included, so each rotational resonance is
/// the asked one with the other joints held.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Joints {
    pub stiffness: [f64; 6],
    pub damping: [f64; 6],
    pub com: Vector3<f64>,
}

impl Joints {
    pub fn of(spec: &MountSpec) -> Joints {
        let m = spec.mass_kg;
        let e = flip() * Vector3::from(spec.com_offset_m);
        let own = box_inertia(m);
        let inertia = [
            own[0] + m * (e.y * e.y + e.z * e.z),
            own[1] + m * (e.x * e.x + e.z * e.z),
            own[2] + m * (e.x * e.x + e.y * e.y),
        ];
        let tau = std::f64::consts::TAU;
        let rot = spec.rot_freq_hz.unwrap_or(spec.freq_hz.map(|f| 1.3 * f));
        let (mut stiffness, mut damping) = ([0.0; 6], [0.0; 6]);
        for i in 0..3 {
            let w = tau * spec.freq_hz[i];
            stiffness[i] = m * w * w;
            damping[i] = 2.0 * spec.damping_ratio * m * w;
            let wr = tau * rot[i];
            stiffness[3 + i] = inertia[i] * wr * wr;
            damping[3 + i] = 2.0 * spec.damping_ratio * inertia[i] * wr;
        }
        Joints {
            stiffness,
            damping,
            com: e,
        }
    }
}

/// The box's principal inertias about its own centre, kg m².
fn box_inertia(m: f64) -> [f64; 3] {
    let h = box_half_m();
    [
        m * (h[1] * h[1] + h[2] * h[2]) / 3.0,
        m * (h[0] * h[0] + h[2] * h[2]) / 3.0,
        m * (h[0] * h[0] + h[1] * h[1]) / 3.0,
    ]
}

/// The generalized mass matrix of the bracket's six joints at zero deflection.
fn mass_matrix(spec: &MountSpec, com: &Vector3<f64>) -> SMatrix<f64, 6, 6> {
    let m = spec.mass_kg;
    let own = Matrix3::from_diagonal(&Vector3::from(box_inertia(m)));
    let about_joints = own + m * (Matrix3::identity() * com.norm_squared() - com * com.transpose());
    let ex = skew(com) * m;
    let mut mm = SMatrix::<f64, 6, 6>::zeros();
    mm.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * m));
    mm.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-ex));
    mm.fixed_view_mut::<3, 3>(3, 0).copy_from(&ex);
    mm.fixed_view_mut::<3, 3>(3, 3).copy_from(&about_joints);
    mm
}

/// Where the bracket holds the sensor relative to its base, in the base's (mount) axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deflection {
    /// Slide of the sensing point, m.
    pub x: Vector3<f64>,
    /// Hinge angles about x, then y, then z, rad.
    pub theta: Vector3<f64>,
    pub x_rate: Vector3<f64>,
    pub theta_rate: Vector3<f64>,
}

impl Deflection {
    /// Sensor axes to base axes: the three hinges in turn, as MuJoCo composes a body's joints.
    pub fn rotation(&self) -> Matrix3<f64> {
        let [rx, ry, rz] = self.hinges();
        rx * ry * rz
    }

    fn hinges(&self) -> [Matrix3<f64>; 3] {
        let t = self.theta;
        [
            *nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), t.x).matrix(),
            *nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), t.y).matrix(),
            *nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), t.z).matrix(),
        ]
    }

    /// The sensor's angular rate in its own axes, given the base's in base axes.
    pub fn sensor_rate(&self, base_rate: &Vector3<f64>) -> Vector3<f64> {
        let [rx, ry, rz] = self.hinges();
        let r = self.theta_rate;
        (rx * ry * rz).transpose() * base_rate
            + (ry * rz).transpose() * Vector3::new(r.x, 0.0, 0.0)
            + rz.transpose() * Vector3::new(0.0, r.y, 0.0)
            + Vector3::new(0.0, 0.0, r.z)
    }
}

/// One bracket's state and its exact step.
#[derive(Clone, Debug)]
pub struct LinearMount {
    /// State (q, q̇) to the next step's.
    phi: SMatrix<f64, 12, 12>,
    /// Input held over the step (f, α) to the next step's state.
    gamma: SMatrix<f64, 12, 6>,
    state: SVector<f64, 12>,
}

impl LinearMount {
    /// At rest and undeflected (as MuJoCo starts its joints), stepping by `dt` s.
    pub fn new(spec: &MountSpec, dt: f64) -> LinearMount {
        let j = Joints::of(spec);
        let mm = mass_matrix(spec, &j.com);
        let minv = mm
            .try_inverse()
            .expect("the bracket's mass matrix is positive definite (mass > 0, box of finite size)");
        let k = minv * SMatrix::<f64, 6, 6>::from_diagonal(&SVector::from(j.stiffness));
        let c = minv * SMatrix::<f64, 6, 6>::from_diagonal(&SVector::from(j.damping));
        // [ż; 0] = [[A, B], [0, 0]] [z; u] with A = [[0, I], [-M⁻¹K, -M⁻¹C]], B = [[0], [-I]];
        // its exponential over dt holds both the state transition and the held input's effect.
        let mut aug = SMatrix::<f64, 18, 18>::zeros();
        aug.fixed_view_mut::<6, 6>(0, 6)
            .copy_from(&SMatrix::<f64, 6, 6>::identity());
        aug.fixed_view_mut::<6, 6>(6, 0).copy_from(&(-k));
        aug.fixed_view_mut::<6, 6>(6, 6).copy_from(&(-c));
        aug.fixed_view_mut::<6, 6>(6, 12)
            .copy_from(&(-SMatrix::<f64, 6, 6>::identity()));
        let e = (aug * dt).exp();
        LinearMount {
            phi: e.fixed_view::<12, 12>(0, 0).into_owned(),
            gamma: e.fixed_view::<12, 6>(0, 12).into_owned(),
            state: SVector::zeros(),
        }
    }

    /// The step MuJoCo's `implicitfast` integrator takes of the same joints (springs explicit,
    /// dampers implicit, position from the new velocity): what the joint chain inside MuJoCo
    /// computes, for comparing the two.
    #[cfg(test)]
    fn mujoco_step(spec: &MountSpec, dt: f64) -> LinearMount {
        let j = Joints::of(spec);
        let mm = mass_matrix(spec, &j.com);
        let k = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::from(j.stiffness));
        let c = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::from(j.damping));
        let w = (mm + c * dt).try_inverse().unwrap();
        let i6 = SMatrix::<f64, 6, 6>::identity();
        let (vx, vv, vu) = (-(w * k) * dt, i6 - w * c * dt, -(w * mm) * dt);
        let (mut phi, mut gamma) = (SMatrix::<f64, 12, 12>::zeros(), SMatrix::<f64, 12, 6>::zeros());
        phi.fixed_view_mut::<6, 6>(0, 0).copy_from(&(i6 + vx * dt));
        phi.fixed_view_mut::<6, 6>(0, 6).copy_from(&(vv * dt));
        phi.fixed_view_mut::<6, 6>(6, 0).copy_from(&vx);
        phi.fixed_view_mut::<6, 6>(6, 6).copy_from(&vv);
        gamma.fixed_view_mut::<6, 6>(0, 0).copy_from(&(vu * dt));
        gamma.fixed_view_mut::<6, 6>(6, 0).copy_from(&vu);
        LinearMount {
            phi,
            gamma,
            state: SVector::zeros(),
        }
    }

    pub fn deflection(&self) -> Deflection {
        let s = &self.state;
        let v = |i: usize| Vector3::new(s[i], s[i + 1], s[i + 2]);
        Deflection {
            x: v(0),
            theta: v(3),
            x_rate: v(6),
            theta_rate: v(9),
        }
    }

    /// One step under the base's specific force and angular acceleration at the sensing
    /// point (mount axes), held from now to the next step.
    pub fn advance(&mut self, specific_force: &Vector3<f64>, angular_accel: &Vector3<f64>) {
        let u = SVector::<f64, 6>::from_iterator(specific_force.iter().chain(angular_accel.iter()).copied());
        self.state = self.phi * self.state + self.gamma * u;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(com_offset_m: [f64; 3]) -> MountSpec {
        MountSpec {
            freq_hz: [70.0, 34.0, 44.0],
            rot_freq_hz: Some([75.0, 52.0, 28.0]),
            damping_ratio: 0.1,
            mass_kg: 0.15,
            com_offset_m,
            model: Default::default(),
        }
    }

    /// Steps a mount under a constant input until it has settled.
    fn settle(s: &MountSpec, f: Vector3<f64>, a: Vector3<f64>) -> Deflection {
        let mut m = LinearMount::new(s, 1e-3);
        for _ in 0..4000 {
            m.advance(&f, &a);
        }
        m.deflection()
    }

    #[test]
    fn gravity_sags_each_slide_by_m_g_over_k_and_an_offset_mass_tilts_by_its_torque() {
        let g = 9.81;
        let level = settle(&spec([0.0; 3]), Vector3::new(0.0, 0.0, g), Vector3::zeros());
        let kz = 0.15 * (std::f64::consts::TAU * 44.0f64).powi(2);
        assert!((level.x.z / (-0.15 * g / kz) - 1.0).abs() < 1e-9, "{:?}", level.x);
        assert!(level.x.xy().norm() < 1e-15 && level.theta.norm() < 1e-15);
        // 1 cm ahead of the joints (FRD x = MuJoCo x): the pitch hinge carries m g e against
        // I_y ω², with I_y the box's own inertia plus m e².
        let (m, e, a) = (0.15, 0.01, 0.03);
        let iy = m * (a * a + (0.6 * a) * (0.6 * a)) / 3.0 + m * e * e;
        let expect = m * g * e / (iy * (std::f64::consts::TAU * 52.0f64).powi(2));
        let tilted = settle(&spec([e, 0.0, 0.0]), Vector3::new(0.0, 0.0, g), Vector3::zeros());
        assert!(
            (tilted.theta.y / expect - 1.0).abs() < 1e-9,
            "{} vs {expect}",
            tilted.theta.y
        );
        assert!(tilted.theta.x.abs() < 1e-15 && tilted.theta.z.abs() < 1e-15);
    }

    #[test]
    fn a_shaken_base_gives_the_analytic_frequency_response() {
        // Base specific force sin ωt along y, held over each step: the y slide is a single
        // degree of freedom (no offset) with steady amplitude 1 / |ωn² - ω² + 2jζωnω| times
        // the hold's sinc(ω dt / 2); the hold's images near 1 kHz alias onto ω and move the fit
        // by under 2e-4 up to 60 Hz (at 200 Hz, by 1.6 %).
        // The amplitude is fitted over the last second, a whole number of periods.
        let s = spec([0.0; 3]);
        let dt = 1e-3;
        let (wn, zeta) = (std::f64::consts::TAU * 34.0, 0.1);
        for hz in [5.0, 30.0, 34.0, 60.0] {
            let w = std::f64::consts::TAU * hz;
            let mut m = LinearMount::new(&s, dt);
            let (settle, fit) = (2000, 1000);
            let (mut a, mut b) = (0.0, 0.0);
            for k in 0..settle + fit {
                m.advance(
                    &Vector3::new(0.0, (w * k as f64 * dt).sin(), 0.0),
                    &Vector3::zeros(),
                );
                if k >= settle {
                    let t = (k + 1) as f64 * dt;
                    a += 2.0 / fit as f64 * m.deflection().x.y * (w * t).sin();
                    b += 2.0 / fit as f64 * m.deflection().x.y * (w * t).cos();
                }
            }
            let h = 1.0 / ((wn * wn - w * w).powi(2) + (2.0 * zeta * wn * w).powi(2)).sqrt();
            let hold = (w * dt / 2.0).sin() / (w * dt / 2.0);
            let rel = a.hypot(b) / (h * hold) - 1.0;
            assert!(rel.abs() < 1e-3, "{hz} Hz: {:e} vs {:e}", a.hypot(b), h * hold);
        }
    }

    #[test]
    fn the_exact_step_keeps_the_decay_of_a_free_oscillation() {
        // Released from a deflection, the z slide rings at ωd = ωn √(1-ζ²) with its envelope
        // exp(-ζ ωn t): checked against the closed form at every step.
        let s = spec([0.0; 3]);
        let dt = 1e-3;
        let mut m = LinearMount::new(&s, dt);
        let (wn, zeta): (f64, f64) = (std::f64::consts::TAU * 44.0, 0.1);
        let x0 = 1e-4;
        m.state[2] = x0;
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        for k in 1..500 {
            m.advance(&Vector3::zeros(), &Vector3::zeros());
            let t = k as f64 * dt;
            let x = x0 * (-zeta * wn * t).exp() * ((wd * t).cos() + zeta * wn / wd * (wd * t).sin());
            assert!((m.deflection().x.z - x).abs() < 1e-12 * x0.max(1.0), "step {k}");
        }
    }

    #[test]
    fn stepped_as_mujoco_steps_it_the_linear_bracket_is_mujocos_joint_chain() {
        // A 50 kg base on three undamped slides and three hinges (joint damping would make
        // MuJoCo's accelerometer, which reads the explicit acceleration, differ from the
        // implicit one it integrates), shaken by forces and torques at several frequencies, carries the i300 bracket (offset mass centre, so translation
        // and rotation couple) twice: as joints inside MuJoCo, and as the linear model fed
        // with the base's accelerometer and angular acceleration at the mount. With MuJoCo's
        // own step the two must agree to the terms the linear model leaves out.
        use mujoco_rs::prelude::*;
        let mut sensor = crate::scenario::SensorSpec {
            role: crate::scenario::SensorRole::Lowcost,
            profile: "hguide-i300".into(),
            lever_arm_m: [0.3, -0.2, -0.1],
            mounting_rpy_deg: [0.6, -0.9, 1.4],
            time_offset_s: 0.0,
            bandwidth_hz: None,
            mount: Some(MountSpec {
                model: crate::scenario::MountModel::Mujoco,
                ..spec([0.00015, 0.0, 0.0])
            }),
            output: Default::default(),
            unit_seed: None,
            thermal_scale: None,
            oracle: false,
        };
        let mut named = String::new();
        for (i, (kind, axis)) in ["slide", "hinge"]
            .iter()
            .flat_map(|t| ["1 0 0", "0 1 0", "0 0 1"].map(|a| (t, a)))
            .enumerate()
        {
            named.push_str(&format!(
                "<joint name=\"j{i}\" type=\"{kind}\" axis=\"{axis}\" stiffness=\"2e4\"/>"
            ));
        }
        let motors: String = (0..6).map(|i| format!("<motor joint=\"j{i}\"/>")).collect();
        let template = format!(
            "<mujoco><option timestep=\"0.001\" gravity=\"0 0 -9.81\" integrator=\"implicitfast\"/>\
             <worldbody><body name=\"base\" pos=\"0 0 1\">{named}<geom type=\"box\" size=\"0.3 0.2 0.1\" mass=\"50\"/>\
             {}<site name=\"base\" pos=\"0.3 0.2 0.1\" quat=\"{}\"/></body></worldbody>\
             <actuator>{motors}</actuator><sensor>{}<accelerometer name=\"base_acc\" site=\"base\"/>\
             <gyro name=\"base_gyro\" site=\"base\"/></sensor></mujoco>",
            crate::mjcf::MOUNTS_MARKER,
            "QUAT",
            crate::mjcf::SENSORS_MARKER
        );
        let xml = crate::mjcf::complete(&template, &[("lowcost", &sensor)], [0.0; 3], None).unwrap();
        // The base site at the bracket's own pose: the mount body's attributes.
        let mount_line = xml
            .lines()
            .find(|l| l.contains("<body name=\"mount_lowcost\""))
            .unwrap();
        let quat = mount_line
            .split("quat=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap();
        let pos = mount_line
            .split("pos=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap();
        let xml = xml.replace(
            "pos=\"0.3 0.2 0.1\" quat=\"QUAT\"",
            &format!("pos=\"{pos}\" quat=\"{quat}\""),
        );
        let model = MjModel::from_xml_string(&xml).unwrap();
        let mut data = MjData::new(&model);
        let id = |k, n: &str| model.name_to_id(k, n).unwrap();
        let (imu, base) = (
            id(MjtObjBase::mjOBJ_SITE, "imu_lowcost"),
            id(MjtObjBase::mjOBJ_SITE, "base"),
        );
        let sensor_at = |n: &str| model.sensor_adr()[id(MjtObjBase::mjOBJ_SENSOR, n)] as usize;
        let (acc, gyro, imu_gyro) = (
            sensor_at("base_acc"),
            sensor_at("base_gyro"),
            sensor_at("imu_lowcost_gyro"),
        );
        let body = model.site_bodyid()[base] as usize;
        sensor.mount.as_mut().unwrap().model = crate::scenario::MountModel::Linear;
        let mut lin = LinearMount::mujoco_step(&sensor.mount.unwrap(), 1e-3);
        let m3 = |m: &[f64; 9]| Matrix3::from_row_slice(m);
        let v3 = |s: &[f64], a: usize| Vector3::new(s[a], s[a + 1], s[a + 2]);
        let (mut pos_err, mut rate_err, mut rate_rms, mut defl_rms) = (0.0f64, 0.0f64, 0.0, 0.0);
        let (hz, n) = ([23.0, 41.0, 67.0, 7.0, 31.0, 53.0], 3000);
        for k in 0..n {
            let t = k as f64 * 1e-3;
            for (i, f) in hz.iter().enumerate() {
                let amp = if i < 3 { 100.0 } else { 2.0 };
                data.ctrl_mut()[i] = amp * (std::f64::consts::TAU * f * t).sin();
            }
            data.step();
            let sd = data.sensordata();
            let (rb, pb) = (m3(&data.site_xmat()[base]), v3(&data.site_xpos()[base], 0));
            let d = lin.deflection();
            if k > 500 {
                let p = pb + rb * d.x;
                let defl = v3(&data.site_xpos()[imu], 0) - pb;
                pos_err = pos_err.max((p - v3(&data.site_xpos()[imu], 0)).norm());
                defl_rms += defl.norm_squared() / n as f64;
                let w = d.sensor_rate(&v3(sd, gyro));
                let w_mj = v3(sd, imu_gyro);
                rate_err += (w - w_mj).norm_squared() / n as f64;
                rate_rms += (w_mj - v3(sd, gyro)).norm_squared() / n as f64;
            }
            let c = data.cacc()[body];
            lin.advance(&v3(sd, acc), &(rb.transpose() * Vector3::new(c[0], c[1], c[2])));
        }
        // Relative to the bracket's own motion (its deflection, and the rate it adds).
        let (rate_rel, defl) = ((rate_err / rate_rms).sqrt(), defl_rms.sqrt());
        assert!(defl > 1e-6, "the base must shake the bracket: {defl:e} m");
        assert!(
            pos_err < 1e-3 * defl,
            "position {pos_err:e} m against a deflection of {defl:e} m"
        );
        // The rate agrees to 1e-3 when only torques shake the base; base translation, which
        // rocks the sensor through its mass-centre offset, leaves 0.6 % (0.9 % with forces
        // alone) that the left-out terms do not account for. Not explained; over the whole
        // simulated Data09 the gyro statistics of the two agree within 0.1 % (docs/simulator.md).
        assert!(rate_rel < 1e-2, "rate {rate_rel:e} of the bracket's own");
    }

    #[test]
    fn the_joint_rates_compose_as_the_hinge_chain() {
        // ω of R(t) = Rx Ry Rz by finite differences of R against sensor_rate.
        let d = |t: f64| Deflection {
            x: Vector3::zeros(),
            theta: Vector3::new(0.3 + 0.5 * t, -0.2 + 0.7 * t, 0.1 - 0.4 * t),
            x_rate: Vector3::zeros(),
            theta_rate: Vector3::new(0.5, 0.7, -0.4),
        };
        let h = 1e-6;
        let (r0, r1) = (d(-h).rotation(), d(h).rotation());
        let w = (r0.transpose() * r1 - r1.transpose() * r0) / (4.0 * h);
        let fd = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
        let got = d(0.0).sensor_rate(&Vector3::zeros());
        assert!((fd - got).norm() < 1e-8, "{fd:?} vs {got:?}");
    }
}
