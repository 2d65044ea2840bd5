//! Scenario files (TOML): what to drive or fly, where on the Earth, with which sensors.
//!
//! Units are SI unless the key names another (`speed_kmh`, `lat_deg`). A scenario names a
//! vehicle model (MJCF), an origin on WGS84 with the initial heading, a route (a list of
//! segments, each with its scene), the sensors (profile, lever arm, mounting, time offset,
//! bandwidth, bracket compliance), the GNSS receiver and a seed. See `docs/simulator.md` for
//! the full key list and `scenarios/*.toml` for examples.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::SimError;

pub use crate::gnss::Scene;

/// Which platform the scenario moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Platform {
    /// Ground vehicle driven over the route by pure pursuit + PI speed control.
    Car,
    /// Multirotor flying the route's waypoints (survey lines) at the given height.
    Multirotor,
}

/// Start of the route on the Earth.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Origin {
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// Ellipsoidal height of the road surface (car) or ground (multirotor) at the start, m.
    pub h_m: f64,
    /// Initial heading, deg from north toward east.
    #[serde(default)]
    pub heading_deg: f64,
}

/// One piece of the route.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Segment {
    /// Parked with the engine off (alignment, static calibration).
    Static { duration_s: f64 },
    /// A stop with the engine idling (traffic light, junction).
    Stop { duration_s: f64 },
    /// A straight stretch.
    Straight {
        length_m: f64,
        speed_kmh: f64,
        #[serde(default)]
        grade_pct: f64,
        #[serde(default = "default_scene")]
        scene: Scene,
    },
    /// A circular turn: positive angles turn right (clockwise seen from above).
    Turn {
        angle_deg: f64,
        radius_m: f64,
        speed_kmh: f64,
        #[serde(default)]
        grade_pct: f64,
        #[serde(default = "default_scene")]
        scene: Scene,
    },
}

fn default_scene() -> Scene {
    Scene::OpenSky
}

/// A compliant IMU bracket: the sensor body hangs on three sliding and three hinge joints
/// with springs and dampers, as a MEMS board on a sheet-metal bracket or on isolators.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MountSpec {
    /// Translational resonances along the sensor's x, y, z axes, Hz.
    pub freq_hz: [f64; 3],
    /// Rotational resonances about x, y, z, Hz (default 1.3 x the translational ones).
    #[serde(default)]
    pub rot_freq_hz: Option<[f64; 3]>,
    /// Damping ratio of every mode.
    pub damping_ratio: f64,
    /// Mass of the sensor with its board, kg.
    #[serde(default = "default_mount_mass")]
    pub mass_kg: f64,
    /// From the sensing point (where the joints act) to the mass centre of sensor and board,
    /// in the sensor's axes (FRD), m. A cantilevered bracket carries its load off its elastic
    /// centre, so base translation also rocks it: lateral vibration then turns the sensor
    /// about its vertical axis. Zero (the default): translation and rotation uncoupled.
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub com_offset_m: [f64; 3],
    /// How the bracket moves: `linear` (the default) solves it exactly beside MuJoCo from the
    /// base's motion (`vimu_sim::mount`); `mujoco` puts its six joints into the MuJoCo model,
    /// as every data set was simulated before the linear mount existed: slower, and with the
    /// sensor's reaction on the vehicle.
    #[serde(default, skip_serializing_if = "MountModel::is_linear")]
    pub model: MountModel,
}

/// Where a compliant bracket is integrated (see [`MountSpec::model`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MountModel {
    #[default]
    Linear,
    Mujoco,
}

/// MuJoCo's integrator for a scenario, in place of the model's own (docs/simulator.md,
/// "Physics rate": the car's statistics move at first order in the step under the Euler
/// family, much less under `rk4`, which costs 3.2-4 times as much per step).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// Semi-implicit Euler, joint damping implicit (MuJoCo's `Euler`).
    Euler,
    /// Semi-implicit Euler with every joint damper explicit (`Euler`, `eulerdamp` disabled).
    EulerExplicit,
    /// Semi-implicit Euler, damping and actuator velocity terms implicit (the car's own).
    Implicitfast,
    /// Classical fourth-order Runge-Kutta.
    Rk4,
}

vimu_core::choices!(Integrator {
    Euler => "euler",
    EulerExplicit => "euler-explicit",
    Implicitfast => "implicitfast",
    Rk4 => "rk4",
});

impl MountModel {
    fn is_linear(&self) -> bool {
        *self == MountModel::Linear
    }
}

fn default_mount_mass() -> f64 {
    0.2
}

fn is_zero3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| *x == 0.0)
}

/// The role of a simulated IMU in the sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorRole {
    Lowcost,
    Reference,
}

/// Output style of an IMU file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputKind {
    /// Angle and velocity increments (what both Table I sensors deliver).
    #[default]
    Increments,
    /// Angular rate and specific force (increments / dt).
    Rates,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    pub role: SensorRole,
    /// Profile name (a file `<name>.toml` in `scenarios/profiles/`) or a path to a `.toml`
    /// file, relative to the scenario file.
    pub profile: String,
    /// From the vehicle reference point to the sensor, vehicle body frame (FRD), m.
    #[serde(default)]
    pub lever_arm_m: [f64; 3],
    /// The sensor's attitude in the vehicle body frame: roll, pitch, yaw, deg (read in any
    /// form of `vimu_io::mounting`: a rotation, a preset or a chain).
    #[serde(default, deserialize_with = "vimu_io::mounting::rpy_deg")]
    pub mounting_rpy_deg: [f64; 3],
    /// The sensor's stamps are late by this much: a sample stamped t covers the interval
    /// ending at true time t + time_offset_s. Recorded in meta.toml. At most 0.05 s.
    #[serde(default)]
    pub time_offset_s: f64,
    /// Output bandwidth of the sensor (2nd-order Butterworth on the true signal), Hz;
    /// overrides the profile's.
    #[serde(default)]
    pub bandwidth_hz: Option<f64>,
    /// Compliant bracket; absent: bolted rigidly to the chassis.
    #[serde(default)]
    pub mount: Option<MountSpec>,
    #[serde(default)]
    pub output: OutputKind,
    /// Seed of the physical unit: its scale factors, misalignments and g-sensitivity. Sequences
    /// that share it are recorded by the same unit (a suite gives each sensor role one unit);
    /// turn-on biases and noise are drawn per sequence. Absent: from the scenario seed.
    #[serde(default)]
    pub unit_seed: Option<u64>,
    /// Multiplies the profile's thermal error coefficients (0: a unit with no thermal error
    /// that still reports its temperature); absent: 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thermal_scale: Option<f64>,
    /// Also write this sensor's stream once per error source with that source removed
    /// exactly (`imu_<role>_no_<source>.csv`, sources as in `vimu_allan::ErrorSources`): the
    /// oracle study's inputs.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub oracle: bool,
}

/// GNSS receiver and antenna.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GnssSpec {
    #[serde(default = "default_gnss_rate")]
    pub rate_hz: f64,
    /// From the vehicle reference point to the antenna phase centre, body FRD, m.
    #[serde(default)]
    pub antenna_lever_arm_m: [f64; 3],
    /// Write Doppler velocity columns.
    #[serde(default = "yes")]
    pub velocity: bool,
    /// Scene quality overrides (see [`crate::gnss::SceneQuality`]); absent scenes keep the
    /// built-in figures.
    #[serde(default)]
    pub scenes: std::collections::BTreeMap<Scene, crate::gnss::SceneQuality>,
}

fn default_gnss_rate() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}

impl Default for GnssSpec {
    fn default() -> Self {
        GnssSpec {
            rate_hz: 1.0,
            antenna_lever_arm_m: [0.0; 3],
            velocity: true,
            scenes: Default::default(),
        }
    }
}

/// Engine vibration: a shaking force and roll torque on the engine mount at the engine's
/// second order (four-cylinder), growing with rpm² and with throttle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineSpec {
    pub idle_rpm: f64,
    /// Vertical shaking force amplitude at 3000 rpm and full throttle, N.
    pub force_n: f64,
    /// Roll torque amplitude at 3000 rpm and full throttle, N m.
    pub torque_nm: f64,
    /// Engine rpm per m/s of road speed in the gear in use (one fixed ratio per gear band).
    pub rpm_per_mps: [f64; 5],
    /// Gear upshift speeds, m/s.
    pub shift_mps: [f64; 4],
}

impl Default for EngineSpec {
    fn default() -> Self {
        EngineSpec {
            idle_rpm: 800.0,
            force_n: 220.0,
            torque_nm: 60.0,
            rpm_per_mps: [420.0, 240.0, 160.0, 120.0, 95.0],
            shift_mps: [4.5, 9.0, 14.0, 20.0],
        }
    }
}

/// Multirotor flight settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightSpec {
    /// Survey height above the take-off point, m.
    pub height_m: f64,
    /// Rotor speed at hover, rev/s (sets the rotor vibration frequency).
    #[serde(default = "default_rotor_hz")]
    pub rotor_hz: f64,
    /// Rotor imbalance force amplitude at hover speed, N.
    #[serde(default = "default_rotor_force")]
    pub rotor_force_n: f64,
}

fn default_rotor_hz() -> f64 {
    90.0
}
fn default_rotor_force() -> f64 {
    0.6
}

/// A scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub seed: u64,
    #[serde(default = "default_platform")]
    pub platform: Platform,
    /// MJCF model, relative to the scenario file; default `vehicles/car.xml` or
    /// `vehicles/quadrotor.xml` in the scenarios folder.
    #[serde(default)]
    pub model: Option<String>,
    /// Physics steps per second, in place of the model's own timestep (the car's is 600 Hz;
    /// 1000 gives data sets as simulated before it moved there). Every sensor rate must
    /// divide it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub physics_hz: Option<u32>,
    /// MuJoCo's integrator in place of the model's own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integrator: Option<Integrator>,
    /// Seconds to simulate; default: the route's nominal time plus 10 s.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// IMU output rate, Hz.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// ISO 8608 road class A (smooth) to E (very rough); car only.
    #[serde(default = "default_road_class")]
    pub road_class: char,
    pub origin: Origin,
    pub route: Vec<Segment>,
    pub sensor: Vec<SensorSpec>,
    #[serde(default)]
    pub gnss: GnssSpec,
    #[serde(default)]
    pub engine: EngineSpec,
    #[serde(default)]
    pub flight: Option<FlightSpec>,
    /// A scanning LiDAR on the vehicle (written to `lidar.csv`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lidar: Option<crate::lidar::LidarSpec>,
    /// Buildings on the ground, seen by the LiDAR; their faces are the known planes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub structure: Vec<crate::scene::Structure>,
    /// A wheel-speed sensor on the rear axle (car only), written to `odometer.csv`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub odometer: Option<OdometerSpec>,
}

/// A wheel-speed sensor: the mean spin of the rear wheels times the nominal tyre radius (the
/// tyre's real rolling radius under load differs: that is the unit's own scale factor), times
/// `1 + k` with `k` drawn per sequence, plus white noise, rounded to the resolution.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OdometerSpec {
    #[serde(default = "default_odometer_rate")]
    pub rate_hz: f64,
    /// 1σ of the scale factor `k` (tyre wear and pressure against the nominal radius).
    #[serde(default = "default_odometer_scale_sd")]
    pub scale_factor_sd: f64,
    /// White noise 1σ of a sample, m/s.
    #[serde(default = "default_odometer_noise")]
    pub noise_m_s: f64,
    /// Output resolution, m/s (0: none).
    #[serde(default = "default_odometer_resolution")]
    pub resolution_m_s: f64,
}

fn default_odometer_rate() -> f64 {
    50.0
}
fn default_odometer_scale_sd() -> f64 {
    0.005
}
fn default_odometer_noise() -> f64 {
    0.02
}
fn default_odometer_resolution() -> f64 {
    0.01
}

impl Default for OdometerSpec {
    fn default() -> Self {
        OdometerSpec {
            rate_hz: default_odometer_rate(),
            scale_factor_sd: default_odometer_scale_sd(),
            noise_m_s: default_odometer_noise(),
            resolution_m_s: default_odometer_resolution(),
        }
    }
}

fn default_platform() -> Platform {
    Platform::Car
}
fn default_rate() -> f64 {
    200.0
}
fn default_road_class() -> char {
    'B'
}

impl Scenario {
    /// The command line's sensor overrides: every IMU's thermal scale, and the oracle files
    /// of the low-cost IMU.
    pub fn override_sensors(&mut self, thermal_scale: Option<f64>, oracle: bool) {
        for s in &mut self.sensor {
            if let Some(f) = thermal_scale {
                s.thermal_scale = Some(f);
            }
            if oracle && s.role == SensorRole::Lowcost {
                s.oracle = true;
            }
        }
    }

    /// Parses and checks a scenario; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &Path) -> Result<Self, SimError> {
        let sc: Scenario = toml::from_str(text).map_err(|e| SimError::Scenario {
            file: file.to_path_buf(),
            what: e.to_string(),
        })?;
        sc.check().map_err(|what| SimError::Scenario {
            file: file.to_path_buf(),
            what,
        })?;
        Ok(sc)
    }

    pub fn load(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Scenario {
            file: path.to_path_buf(),
            what: format!("cannot read: {e}"),
        })?;
        Self::from_toml_str(&text, path)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a scenario always serializes")
    }

    /// Every problem, joined; `Ok` when the scenario can be simulated.
    pub fn check(&self) -> Result<(), String> {
        let mut bad = Vec::new();
        self.check_general(&mut bad);
        self.check_route(&mut bad);
        self.check_sensors(&mut bad);
        self.check_gnss_and_extras(&mut bad);
        if bad.is_empty() {
            Ok(())
        } else {
            Err(bad.join("; "))
        }
    }

    /// Name, origin, rates, duration, road class.
    fn check_general(&self, bad: &mut Vec<String>) {
        let fin = |x: f64| x.is_finite();
        if self.name.trim().is_empty() {
            bad.push("name is empty".to_string());
        }
        let o = &self.origin;
        if !(fin(o.lat_deg) && o.lat_deg.abs() <= 85.0) {
            bad.push(format!("origin.lat_deg {} must be within ±85", o.lat_deg));
        }
        if !(fin(o.lon_deg) && o.lon_deg.abs() <= 180.0) {
            bad.push(format!("origin.lon_deg {} must be within ±180", o.lon_deg));
        }
        if !(fin(o.h_m) && o.h_m.abs() < 1e4 && fin(o.heading_deg)) {
            bad.push("origin.h_m and origin.heading_deg must be finite (|h| < 10 km)".into());
        }
        if let Some(hz) = self.physics_hz
            && !(100..=10_000).contains(&hz)
        {
            bad.push(format!("physics_hz {hz} must be within 100..10000"));
        }
        // Whether it divides the model's physics rate is checked with the model.
        if !(fin(self.rate_hz) && (10.0..=1000.0).contains(&self.rate_hz)) {
            bad.push(format!("rate_hz {} must be within 10..1000", self.rate_hz));
        }
        if let Some(d) = self.duration_s
            && !(fin(d) && d > 0.0 && d < 1e7)
        {
            bad.push(format!("duration_s {d} must be positive"));
        }
        if !('A'..='E').contains(&self.road_class) {
            bad.push(format!("road_class {:?} must be one of A..E", self.road_class));
        }
    }

    /// The route's segments.
    fn check_route(&self, bad: &mut Vec<String>) {
        let fin = |x: f64| x.is_finite();
        if self.route.is_empty() {
            bad.push("route has no segments".into());
        }
        for (i, s) in self.route.iter().enumerate() {
            let n = i + 1;
            match *s {
                Segment::Static { duration_s } | Segment::Stop { duration_s } => {
                    if !(fin(duration_s) && duration_s >= 0.0) {
                        bad.push(format!("route segment {n}: duration_s {duration_s} must be >= 0"));
                    }
                }
                Segment::Straight {
                    length_m,
                    speed_kmh,
                    grade_pct,
                    ..
                } => {
                    if !(fin(length_m) && length_m > 0.0) {
                        bad.push(format!("route segment {n}: length_m {length_m} must be > 0"));
                    }
                    check_speed_grade(n, speed_kmh, grade_pct, bad);
                }
                Segment::Turn {
                    angle_deg,
                    radius_m,
                    speed_kmh,
                    grade_pct,
                    ..
                } => {
                    if !(fin(angle_deg) && angle_deg != 0.0 && angle_deg.abs() <= 720.0) {
                        bad.push(format!(
                            "route segment {n}: angle_deg {angle_deg} must be non-zero, |angle| <= 720"
                        ));
                    }
                    let rmin = if self.platform == Platform::Car { 6.0 } else { 2.0 };
                    if !(fin(radius_m) && radius_m >= rmin) {
                        bad.push(format!(
                            "route segment {n}: radius_m {radius_m} must be >= {rmin}"
                        ));
                    }
                    check_speed_grade(n, speed_kmh, grade_pct, bad);
                }
            }
        }
    }

    /// The IMU pair: roles, lever arms, offsets, mounts.
    fn check_sensors(&self, bad: &mut Vec<String>) {
        let fin = |x: f64| x.is_finite();
        let count = |r: SensorRole| self.sensor.iter().filter(|s| s.role == r).count();
        if count(SensorRole::Lowcost) != 1 || count(SensorRole::Reference) != 1 {
            bad.push("sensor: exactly one lowcost and one reference sensor are needed".into());
        }
        for (i, s) in self.sensor.iter().enumerate() {
            let n = i + 1;
            if s.lever_arm_m.iter().chain(&s.mounting_rpy_deg).any(|x| !fin(*x))
                || s.lever_arm_m.iter().any(|x| x.abs() > 5.0)
            {
                bad.push(format!(
                    "sensor {n}: lever_arm_m and mounting_rpy_deg must be finite, |lever arm| <= 5 m"
                ));
            }
            if !(fin(s.time_offset_s) && s.time_offset_s.abs() <= 0.05) {
                bad.push(format!(
                    "sensor {n}: |time_offset_s| {} must be <= 0.05",
                    s.time_offset_s
                ));
            }
            if let Some(b) = s.bandwidth_hz
                && !(fin(b) && b > 0.0)
            {
                bad.push(format!("sensor {n}: bandwidth_hz {b} must be > 0"));
            }
            if let Some(f) = s.thermal_scale
                && !(fin(f) && (0.0..=100.0).contains(&f))
            {
                bad.push(format!("sensor {n}: thermal_scale {f} must be within [0, 100]"));
            }
            if let Some(m) = s.mount {
                let rot = m.rot_freq_hz.unwrap_or(m.freq_hz.map(|f| 1.3 * f));
                let ok = |f: &f64| fin(*f) && (1.0..=150.0).contains(f);
                if !(m.freq_hz.iter().all(ok) && rot.iter().all(ok)) {
                    bad.push(format!(
                        "sensor {n}: mount frequencies must be within 1..150 Hz (below the physics' Nyquist rate)"
                    ));
                }
                if !(fin(m.damping_ratio) && m.damping_ratio > 0.0 && m.damping_ratio <= 2.0) {
                    bad.push(format!("sensor {n}: mount damping_ratio must be within (0, 2]"));
                }
                if !(fin(m.mass_kg) && m.mass_kg >= 0.01 && m.mass_kg <= 50.0) {
                    bad.push(format!("sensor {n}: mount mass_kg must be within 0.01..50"));
                }
                let e = m.com_offset_m;
                if !(e.iter().all(|x| fin(*x)) && e.iter().map(|x| x * x).sum::<f64>() <= 0.1 * 0.1) {
                    bad.push(format!(
                        "sensor {n}: mount com_offset_m {e:?} must be finite with a length <= 0.1 m"
                    ));
                }
            }
        }
    }

    /// GNSS, LiDAR, odometer, structures, flight and engine.
    fn check_gnss_and_extras(&self, bad: &mut Vec<String>) {
        let fin = |x: f64| x.is_finite();
        let g = &self.gnss;
        if !(fin(g.rate_hz) && g.rate_hz > 0.0 && g.rate_hz <= 20.0) {
            bad.push(format!("gnss.rate_hz {} must be within (0, 20]", g.rate_hz));
        }
        if g.antenna_lever_arm_m.iter().any(|x| !(fin(*x) && x.abs() <= 5.0)) {
            bad.push("gnss.antenna_lever_arm_m must be finite, <= 5 m".into());
        }
        for (scene, q) in &g.scenes {
            if let Err(e) = q.check() {
                bad.push(format!("gnss.scenes.{}: {e}", scene.name()));
            }
        }
        if let Some(l) = &self.lidar
            && let Err(e) = l.check()
        {
            bad.push(e);
        }
        if let Some(o) = &self.odometer {
            if self.platform != Platform::Car {
                bad.push("odometer: only a car has wheels".into());
            }
            let ok = [o.rate_hz, o.scale_factor_sd, o.noise_m_s, o.resolution_m_s]
                .iter()
                .all(|x| fin(*x) && *x >= 0.0);
            if !(ok && o.rate_hz > 0.0 && o.rate_hz <= 1000.0) {
                bad.push("odometer: rate_hz must be within (0, 1000] and its deviations ≥ 0".into());
            }
        }
        for (i, st) in self.structure.iter().enumerate() {
            if let Err(e) = st.check(i + 1) {
                bad.push(e);
            }
            if self.structure[..i].iter().any(|o| o.name == st.name) {
                bad.push(format!("structure {}: name {:?} is used twice", i + 1, st.name));
            }
        }
        match (self.platform, &self.flight) {
            (Platform::Multirotor, None) => bad.push("platform multirotor needs a [flight] table".into()),
            (Platform::Multirotor, Some(f)) => {
                if !(fin(f.height_m) && (2.0..=500.0).contains(&f.height_m)) {
                    bad.push(format!("flight.height_m {} must be within 2..500", f.height_m));
                }
                if !(fin(f.rotor_hz) && f.rotor_hz > 0.0 && fin(f.rotor_force_n) && f.rotor_force_n >= 0.0) {
                    bad.push("flight.rotor_hz must be > 0 and rotor_force_n >= 0".into());
                }
            }
            _ => {}
        }
        let e = &self.engine;
        if !(fin(e.idle_rpm) && e.idle_rpm > 0.0 && fin(e.force_n) && fin(e.torque_nm))
            || e.rpm_per_mps
                .iter()
                .chain(&e.shift_mps)
                .any(|x| !fin(*x) || *x <= 0.0)
        {
            bad.push("engine: idle_rpm, rpm_per_mps and shift_mps must be positive".into());
        }
    }

    /// The MJCF file: explicit `model` (relative to `base`, the scenario's folder) or the
    /// platform's default in `scenarios_root/vehicles/`.
    pub fn model_path(&self, base: &Path, scenarios_root: &Path) -> PathBuf {
        match &self.model {
            Some(m) => base.join(m),
            None => scenarios_root.join(match self.platform {
                Platform::Car => "vehicles/car.xml",
                Platform::Multirotor => "vehicles/quadrotor.xml",
            }),
        }
    }

    pub fn sensor(&self, role: SensorRole) -> &SensorSpec {
        self.sensor
            .iter()
            .find(|s| s.role == role)
            .expect("check() guarantees one sensor per role")
    }
}

fn check_speed_grade(n: usize, speed_kmh: f64, grade_pct: f64, bad: &mut Vec<String>) {
    if !(speed_kmh.is_finite() && speed_kmh > 0.0 && speed_kmh <= 150.0) {
        bad.push(format!(
            "route segment {n}: speed_kmh {speed_kmh} must be within (0, 150]"
        ));
    }
    if !(grade_pct.is_finite() && grade_pct.abs() <= 12.0) {
        bad.push(format!(
            "route segment {n}: |grade_pct| {grade_pct} must be <= 12"
        ));
    }
}

/// The scenarios folder that holds `profiles/`: `start` or the nearest ancestor that has one.
pub fn find_scenarios_root(start: &Path) -> Option<PathBuf> {
    let mut d = Some(start);
    while let Some(dir) = d {
        if dir.join("profiles").is_dir() {
            return Some(dir.to_path_buf());
        }
        d = dir.parent();
    }
    None
}

/// Resolves a sensor's profile name to a file.
pub fn profile_path(profile: &str, base: &Path, scenarios_root: &Path) -> PathBuf {
    if profile.ends_with(".toml") {
        base.join(profile)
    } else {
        scenarios_root.join("profiles").join(format!("{profile}.toml"))
    }
}
