//! A recording that is not a sequence folder (`vimu nav --config`): IMU, GNSS and optionally a
//! reference solution in any format vimu-io reads, with one configuration file for the
//! formats, the geometry and the noise. `vimu nav --print-config` prints the schema
//! ([`SCHEMA`]); docs/nav.md explains it.

use std::path::Path;

use nalgebra::Vector3;
use serde::Deserialize;
use vimu_io::convert::{ImuFormat, read_any};
use vimu_io::formats::{
    TextImuOptions, TextTableSpec, read_ie_truth, read_kfgins_gnss, read_kfgins_truth, read_rtklib_pos,
    read_text_gnss, read_text_truth,
};
use vimu_io::{GnssFix, TruthSample, ValidationConfig};

use crate::input::{InputConfig, mounting_dcm, prepare, to_vehicle_frame};
use crate::pipeline::{Scenario, WheelSpeeds, io};
use crate::{ImuStochastic, NavError};

/// An annotated configuration with every key (`vimu nav --print-config`); it parses as it is.
pub const SCHEMA: &str = include_str!("recording_schema.toml");

/// A recording's configuration: formats, mounting, lever arms, time offset, the reference
/// solution's format and point, and optionally the noise its author states.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordingConfig {
    pub imu: ImuConfig,
    pub gnss: GnssConfig,
    #[serde(default)]
    pub truth: TruthConfig,
    /// The filter's IMU model for this recording: a sensor profile (`noise = "NAME"` or a
    /// path, relative to this file's folder; or an inline `[noise]` profile table, the schema of
    /// `scenarios/profiles/`), or the densities shorthand ([`NoiseConfig`]).
    #[serde(default)]
    pub noise: Option<NoiseSetting>,
    #[serde(default = "default_min_speed")]
    pub align_min_speed_m_s: f64,
    #[serde(default)]
    pub vehicle: VehicleConfig,
    #[serde(default)]
    pub odometer: Option<OdometerConfig>,
    /// The folder of the file this was read from (relative profile paths).
    #[serde(skip)]
    pub dir: std::path::PathBuf,
    /// The folder of named profiles (`noise = "NAME"`): set by the program, which knows
    /// where its resources are.
    #[serde(skip)]
    pub profiles: std::path::PathBuf,
}

/// `noise`: a sensor profile by name or path, an inline profile, or the densities shorthand.
#[derive(Clone, Debug, PartialEq)]
pub enum NoiseSetting {
    Profile(String),
    Inline(Box<vimu_allan::SensorProfile>),
    Densities(NoiseConfig),
}

/// Keys of the densities shorthand; a `[noise]` table with any of them is read as one.
const DENSITY_KEYS: [&str; 6] = [
    "gyro_deg_s_sqrt_hz",
    "accel_ug_sqrt_hz",
    "gyro_bias_deg_h",
    "accel_bias_mg",
    "bias_corr_time_s",
    "scale_factor_ppm",
];

impl<'de> Deserialize<'de> for NoiseSetting {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match toml::Value::deserialize(d)? {
            toml::Value::String(s) => Ok(NoiseSetting::Profile(s)),
            toml::Value::Table(t) if t.keys().any(|k| DENSITY_KEYS.contains(&k.as_str())) => {
                toml::Value::Table(t)
                    .try_into()
                    .map(NoiseSetting::Densities)
                    .map_err(|e| D::Error::custom(format!("[noise] as densities: {}", e.message())))
            }
            toml::Value::Table(mut t) => {
                // An inline profile needs no name or rate of its own.
                t.entry("name")
                    .or_insert_with(|| "[noise] of the recording configuration".into());
                t.entry("sample_rate_hz").or_insert(toml::Value::Float(100.0));
                let why = |e: String| {
                    D::Error::custom(format!(
                        "[noise] as a sensor profile (or give the densities {}): {e}",
                        DENSITY_KEYS.join(", ")
                    ))
                };
                let p: vimu_allan::SensorProfile = toml::Value::Table(t)
                    .try_into()
                    .map_err(|e: toml::de::Error| why(e.message().to_string()))?;
                p.validate().map_err(|e| why(e.to_string()))?;
                Ok(NoiseSetting::Inline(Box::new(p)))
            }
            _ => Err(D::Error::custom(
                "noise: a profile name or path (\"hguide-i300\", \"imu.toml\"), or a [noise] table",
            )),
        }
    }
}

fn default_min_speed() -> f64 {
    3.0
}

/// The 1-based line of a TOML error's position in `text` (0 when it has none).
fn toml_line(text: &str, e: &toml::de::Error) -> usize {
    e.span()
        .map_or(0, |r| text[..r.start.min(text.len())].matches('\n').count() + 1)
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuConfig {
    /// vimu, text, kf-gins, imr, npy, xsens_dot, wid_mru (as `vimu convert --from`) or
    /// rtklib_car_csv.
    pub format: String,
    /// The column map and units of `format = "text"`.
    #[serde(default)]
    pub text: Option<TextImuOptions>,
    /// The IMU's attitude in the vehicle frame, deg: roll-pitch-yaw (ZYX) angles that turn the
    /// vehicle axes onto the IMU axes (so `C(r, p, y)` takes IMU-axis vectors into the vehicle
    /// frame); one `[r, p, y]` (as in a sequence's `meta.toml`), a preset name
    /// ([`vimu_io::mounting::PRESETS`]) or a chain of them, applied to IMU vectors in order.
    #[serde(deserialize_with = "vimu_io::mounting::chain")]
    pub mounting_rpy_deg: Vec<[f64; 3]>,
    /// IMU relative to the vehicle reference point, vehicle body frame, m.
    #[serde(default)]
    pub lever_arm_m: [f64; 3],
    /// Added to the IMU stamps, s.
    #[serde(default)]
    pub time_offset_s: f64,
    /// Nominal rate (for the first sample's interval), Hz.
    pub rate_hz: f64,
    /// How far the IMU's forward axis (after the mounting) points right of the direction of
    /// travel, deg, or `"estimate"` (from the side slip of a first EKF pass over straight
    /// driving, `heading`). Default 0.
    #[serde(default)]
    pub heading_offset_deg: HeadingOffsetSetting,
}

/// `heading_offset_deg`: a number of degrees or `"estimate"`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HeadingOffsetSetting {
    Given(f64),
    Estimate,
}

impl Default for HeadingOffsetSetting {
    fn default() -> Self {
        HeadingOffsetSetting::Given(0.0)
    }
}

impl<'de> Deserialize<'de> for HeadingOffsetSetting {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Deg(f64),
            Word(String),
        }
        match Raw::deserialize(d) {
            Ok(Raw::Deg(x)) if x.is_finite() => Ok(HeadingOffsetSetting::Given(x)),
            Ok(Raw::Word(w)) if w == "estimate" => Ok(HeadingOffsetSetting::Estimate),
            _ => Err(serde::de::Error::custom(
                "heading_offset_deg: a number of degrees or \"estimate\"",
            )),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GnssConfig {
    /// rtklib_pos, vimu (a sequence gnss.csv), kf-gins or text.
    pub format: String,
    /// The column map of `format = "text"`.
    #[serde(default)]
    pub text: Option<TextTableSpec>,
    /// Antenna relative to the vehicle reference point, vehicle body frame, m.
    pub antenna_lever_arm_m: [f64; 3],
    /// Keep only fixes of RTKLIB quality Q at most this (1 fixed, 2 float, 5 single).
    #[serde(default = "default_q")]
    pub max_rtklib_q: u32,
}

fn default_q() -> u32 {
    2
}

/// The reference solution given with `--truth FILE`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthConfig {
    /// vimu (a sequence truth.csv), solution (a vimu solution.csv), kf-gins, ie (Inertial
    /// Explorer export) or text.
    #[serde(default = "default_truth_format")]
    pub format: String,
    #[serde(default)]
    pub text: Option<TextTableSpec>,
    /// The point the solution describes relative to the vehicle reference point, vehicle
    /// body frame, m; its attitude is that of the vehicle frame.
    #[serde(default)]
    pub lever_arm_m: [f64; 3],
}

impl Default for TruthConfig {
    fn default() -> Self {
        TruthConfig {
            format: default_truth_format(),
            text: None,
            lever_arm_m: [0.0; 3],
        }
    }
}

/// `[vehicle]`: the geometry the vehicle constraints need.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    /// The point without lateral or vertical velocity, from the reference point, body, m.
    #[serde(default)]
    pub nhc_point_m: Option<[f64; 3]>,
}

/// `[odometer]`: a wheel-speed file (`t_s,speed_m_s`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OdometerConfig {
    /// Relative to the configuration file's folder.
    pub file: std::path::PathBuf,
    #[serde(default)]
    pub lever_arm_m: [f64; 3],
    #[serde(default)]
    pub std_m_s: Option<f64>,
    #[serde(default)]
    pub time_offset_s: f64,
}

fn default_truth_format() -> String {
    "vimu".into()
}

/// The densities shorthand of `[noise]`: white noise, one Gauss-Markov bias per triad, scale
/// factor (the filter model only; a sensor profile also drives the simulator).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    pub gyro_deg_s_sqrt_hz: f64,
    pub accel_ug_sqrt_hz: f64,
    pub gyro_bias_deg_h: f64,
    pub accel_bias_mg: f64,
    pub bias_corr_time_s: f64,
    pub scale_factor_ppm: f64,
}

impl RecordingConfig {
    pub fn load(path: &Path) -> Result<Self, NavError> {
        let mut c = Self::parse(&read_file(path)?, path)?;
        c.dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(c)
    }

    /// The filter model the configuration's `noise` gives, if it gives one.
    pub fn noise_model(&self) -> Result<Option<ImuStochastic>, NavError> {
        Ok(match &self.noise {
            None => None,
            Some(NoiseSetting::Profile(name)) => {
                let here = self.dir.join(name);
                let p = if here.is_file() {
                    crate::pipeline::load_profile(&here.to_string_lossy(), &self.profiles)?
                } else {
                    crate::pipeline::load_profile(name, &self.profiles)?
                };
                Some(ImuStochastic::from_profile(&p))
            }
            Some(NoiseSetting::Inline(p)) => Some(ImuStochastic::from_profile(p)),
            Some(NoiseSetting::Densities(n)) => Some(ImuStochastic::simple(
                n.gyro_deg_s_sqrt_hz.to_radians(),
                n.accel_ug_sqrt_hz * 1e-6 * vimu_io::validate::G0,
                (n.gyro_bias_deg_h / 3600.0).to_radians(),
                n.accel_bias_mg * 1e-3 * vimu_io::validate::G0,
                n.bias_corr_time_s,
                n.scale_factor_ppm * 1e-6,
            )),
        })
    }

    /// Parses `text`; errors name `path` and the line.
    pub fn parse(text: &str, path: &Path) -> Result<Self, NavError> {
        parse_toml(text, path)
    }
}

fn read_file(path: &Path) -> Result<String, NavError> {
    std::fs::read_to_string(path).map_err(|e| NavError::Io {
        path: path.to_path_buf(),
        what: e.to_string(),
    })
}

/// `text` (read from `path`) as a `T`; an error names `path` and the line.
fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T, NavError> {
    toml::from_str(text).map_err(|e| NavError::Parse {
        path: path.to_path_buf(),
        line: toml_line(text, &e),
        what: e.message().to_string(),
    })
}

/// The `[truth]` table alone of a TOML file (a `vimu nav --config` file, or one holding only
/// that table): for `vimu simulate --trajectory`.
pub fn load_truth_config(path: &Path) -> Result<TruthConfig, NavError> {
    #[derive(Deserialize)]
    struct Only {
        #[serde(default)]
        truth: TruthConfig,
    }
    Ok(parse_toml::<Only>(&read_file(path)?, path)?.truth)
}

fn needs_text<T: Clone>(table: &str, text: &Option<T>) -> Result<T, NavError> {
    text.clone().ok_or_else(|| {
        NavError::Input(format!(
            "format \"text\" needs a [{table}.text] table (columns, units)"
        ))
    })
}

fn no_text<T>(table: &str, format: &str, text: &Option<T>) -> Result<(), NavError> {
    match text {
        Some(_) => Err(NavError::Input(format!(
            "[{table}.text] goes with format \"text\", not {format:?}"
        ))),
        None => Ok(()),
    }
}

/// The IMU file format of an `[imu]` table.
pub fn imu_format(c: &ImuConfig) -> Result<ImuFormat, NavError> {
    ImuFormat::configured(&c.format, c.text.as_ref(), "imu").map_err(NavError::Input)
}

/// GNSS fixes in the format of a `[gnss]` table.
pub fn read_gnss_as(path: &Path, c: &GnssConfig) -> Result<Vec<GnssFix>, NavError> {
    let strict = ValidationConfig::strict();
    if c.format != "text" {
        no_text("gnss", &c.format, &c.text)?;
    }
    let fixes = match c.format.as_str() {
        "rtklib_pos" => read_rtklib_pos(path, &strict).map_err(io)?.0,
        "vimu" => vimu_io::read_gnss(path).map_err(io)?,
        "kf-gins" => read_kfgins_gnss(path, &strict).map_err(io)?.0,
        "text" => {
            read_text_gnss(path, &needs_text("gnss", &c.text)?, &strict)
                .map_err(io)?
                .0
        }
        f => {
            return Err(NavError::Input(format!(
                "GNSS format {f:?}: one of rtklib_pos, vimu, kf-gins, text"
            )));
        }
    };
    Ok(fixes)
}

/// A reference solution in the format of a `[truth]` table.
pub fn read_truth_as(path: &Path, c: &TruthConfig) -> Result<Vec<TruthSample>, NavError> {
    let strict = ValidationConfig::strict();
    if c.format != "text" {
        no_text("truth", &c.format, &c.text)?;
    }
    Ok(match c.format.as_str() {
        "vimu" => vimu_io::read_truth(path).map_err(io)?,
        "solution" => crate::metrics::as_truth(&crate::solution::read_solution(path)?),
        "kf-gins" => read_kfgins_truth(path, &strict).map_err(io)?.0,
        "ie" => read_ie_truth(path, &strict).map_err(io)?.0,
        "text" => {
            read_text_truth(path, &needs_text("truth", &c.text)?, &strict)
                .map_err(io)?
                .0
        }
        f => {
            return Err(NavError::Input(format!(
                "truth format {f:?}: one of vimu, solution, kf-gins, ie, text"
            )));
        }
    })
}

/// A recording as a scenario: IMU and GNSS files, optionally a reference solution (`truth`)
/// that the run is scored against and can start from.
pub fn scenario_from_files(
    imu_path: &Path,
    gnss_path: &Path,
    truth_path: Option<&Path>,
    cfg: &RecordingConfig,
    input: &InputConfig,
) -> Result<Scenario, NavError> {
    let series = read_any(imu_path, &imu_format(&cfg.imu)?, &ValidationConfig::strict())
        .map_err(io)?
        .0;
    let incs = series
        .to_increments(1.0 / cfg.imu.rate_hz)
        .map_err(|e| NavError::Input(format!("{}: {e}", imu_path.display())))?;
    let mut chain = cfg.imu.mounting_rpy_deg.clone();
    if let HeadingOffsetSetting::Given(d) = cfg.imu.heading_offset_deg
        && d != 0.0
    {
        chain.push([0.0, 0.0, d]);
    }
    let imu = to_vehicle_frame(&incs, &mounting_dcm(&chain), cfg.imu.time_offset_s);
    let mut gnss = read_gnss_as(gnss_path, &cfg.gnss)?;
    let n0 = gnss.len();
    let qmax = cfg.gnss.max_rtklib_q;
    // RTKLIB's Q: 1 fixed ... 6 PPP; a status the file does not give is kept.
    let q_of = |st: vimu_io::GnssStatus| (1..=6).find(|&q| vimu_io::GnssStatus::from_rtklib_q(q) == Some(st));
    gnss.retain(|f| f.status == vimu_io::GnssStatus::Unknown || q_of(f.status).is_some_and(|q| q <= qmax));
    let mut p = prepare(imu, gnss, input)?;
    if p.gnss.len() < n0 {
        p.repairs.insert(
            0,
            format!(
                "{} GNSS fixes above quality Q = {qmax} left out",
                n0 - p.gnss.len()
            ),
        );
    }
    let truth = match truth_path {
        Some(t) => Some(read_truth_as(t, &cfg.truth)?),
        None => None,
    };
    let imu_lever = Vector3::from(cfg.imu.lever_arm_m);
    let point = if truth.is_some() {
        Vector3::from(cfg.truth.lever_arm_m)
    } else {
        Vector3::zeros()
    };
    let model = cfg.noise_model()?;
    let (axle_point, odometer) = vehicle_geometry(cfg, &imu_lever)?;
    Ok(Scenario {
        imu: p.imu,
        gnss: p.gnss,
        lever_arm: Vector3::from(cfg.gnss.antenna_lever_arm_m) - imu_lever,
        output_point: point - imu_lever,
        truth,
        true_geometry: None,
        repairs: p.repairs,
        model,
        align_min_speed: cfg.align_min_speed_m_s,
        axle_point,
        odometer,
    })
}

/// The NHC point relative to the IMU and the odometer (samples moved onto the GNSS time
/// scale) from `[vehicle]` and `[odometer]`.
fn vehicle_geometry(
    cfg: &RecordingConfig,
    imu_lever: &Vector3<f64>,
) -> Result<(Vector3<f64>, Option<WheelSpeeds>), NavError> {
    let odometer = match &cfg.odometer {
        Some(o) => {
            let path = cfg.dir.join(&o.file);
            let mut s = vimu_io::sequence::read_odometer(&path).map_err(io)?;
            for x in &mut s {
                x.t += o.time_offset_s;
            }
            if o.std_m_s.is_some_and(|x| !(x.is_finite() && x > 0.0)) {
                return Err(NavError::Input(format!(
                    "[odometer] std_m_s {:?} must be positive",
                    o.std_m_s
                )));
            }
            Some(WheelSpeeds {
                samples: s,
                point: Vector3::from(o.lever_arm_m) - imu_lever,
                std: o.std_m_s,
            })
        }
        None => None,
    };
    let point = match (cfg.vehicle.nhc_point_m, &cfg.odometer) {
        (Some(p), _) => Vector3::from(p),
        (None, Some(o)) => Vector3::from(o.lever_arm_m),
        (None, None) => Vector3::zeros(),
    };
    Ok((point - imu_lever, odometer))
}

#[cfg(test)]
mod tests {
    use super::*;

    const PROFILES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/profiles");

    const CONFIG: &str = "[imu]\nformat = \"vimu\"\nmounting_rpy_deg = MOUNT\nrate_hz = 100.0\n[gnss]\nformat = \"vimu\"\nantenna_lever_arm_m = [0.0, 0.0, 0.0]\n";

    fn load(mount: &str) -> Result<RecordingConfig, NavError> {
        RecordingConfig::parse(&CONFIG.replace("MOUNT", mount), Path::new("rec.toml"))
    }

    #[test]
    fn a_mounting_is_one_rotation_or_a_chain_and_errors_give_the_real_line() {
        let one = load("[0.0, -6.79, 5.35]").unwrap();
        let chain = load("[[0.0, -6.79, 5.35]]").unwrap();
        assert_eq!(one, chain);
        assert_eq!(one.imu.mounting_rpy_deg, vec![[0.0, -6.79, 5.35]]);
        let two = load("[[180.0, 0.0, 180.0], [0.0, -6.79, 5.35]]").unwrap();
        assert_eq!(two.imu.mounting_rpy_deg.len(), 2);
        let preset = load("[\"right-forward-up\", [0.0, 1.0, 0.0]]").unwrap();
        assert_eq!(
            preset.imu.mounting_rpy_deg,
            vec![[180.0, 0.0, 90.0], [0.0, 1.0, 0.0]]
        );
        let e = load("\"right-forward-down\"").unwrap_err().to_string();
        assert!(
            e.contains("right-forward-up") && e.contains("rec.toml:3: "),
            "{e}"
        );
        // The mounting is on line 3 of the file.
        let err = load("[1.0, 2.0]").unwrap_err().to_string();
        assert!(
            err.contains("rec.toml:3: ") && err.contains("mounting_rpy_deg"),
            "{err}"
        );
    }

    /// The presets turn what a level IMU of that convention measures into the vehicle's
    /// forward-right-down axes: specific force at rest (up in the IMU), a right turn.
    #[test]
    fn each_mounting_preset_maps_its_axes_onto_forward_right_down() {
        let up_and_yaw_right = |preset: &str| match preset {
            "forward-right-down" => (Vector3::new(0.0, 0.0, -9.8), Vector3::new(0.0, 0.0, 0.1)),
            "right-forward-up" => (Vector3::new(0.0, 0.0, 9.8), Vector3::new(0.0, 0.0, -0.1)),
            _ => (Vector3::new(0.0, 0.0, 9.8), Vector3::new(0.0, 0.0, -0.1)),
        };
        let presets = vimu_io::mounting::PRESETS;
        for (name, rpy) in presets {
            let c = mounting_dcm(&[rpy]);
            let (f, w) = up_and_yaw_right(name);
            assert!((c * f - Vector3::new(0.0, 0.0, -9.8)).norm() < 1e-12, "{name}");
            assert!((c * w - Vector3::new(0.0, 0.0, 0.1)).norm() < 1e-12, "{name}");
        }
        // Forward is x of forward-* and y of right-forward-up.
        let rfu = mounting_dcm(&[presets[1].1]);
        assert!((rfu * Vector3::new(0.0, 1.0, 0.0) - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        let flu = mounting_dcm(&[presets[2].1]);
        assert!((flu * Vector3::new(0.0, 1.0, 0.0) - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn the_printed_schema_parses_and_names_every_format() {
        let c = RecordingConfig::parse(SCHEMA, Path::new("schema.toml")).unwrap();
        assert_eq!(c.imu.format, "text");
        assert!(imu_format(&c.imu).is_ok());
        assert_eq!(c.truth.format, "text");
        assert_eq!(c.vehicle.nhc_point_m, Some([-1.35, 0.0, 0.25]));
        let o = c.odometer.as_ref().unwrap();
        assert_eq!((o.lever_arm_m, o.std_m_s), ([-1.35, 0.0, 0.25], Some(0.1)));
        for f in ImuFormat::NAMES {
            assert!(SCHEMA.contains(f), "the schema does not name IMU format {f}");
        }
        for f in ["rtklib_pos", "kf-gins", "solution", "ie", "yaw_ccw_east", "vu"] {
            assert!(SCHEMA.contains(f), "the schema does not name {f}");
        }
        let docs = include_str!("../../../docs/nav.md");
        assert!(
            docs.contains(SCHEMA),
            "docs/nav.md's copy of the schema differs from --print-config"
        );
    }

    /// The three forms of `noise` give the filter model of their profile or densities, and a
    /// wrong key says which keys each form takes.
    #[test]
    fn noise_is_a_profile_by_name_file_or_inline_or_the_densities_shorthand() {
        let base = CONFIG.replace("MOUNT", "[0.0, 0.0, 0.0]");
        // A top-level key goes before the first table.
        let cfg = |noise: &str| {
            let text = if noise.starts_with("noise =") {
                format!("{noise}{base}")
            } else {
                format!("{base}{noise}")
            };
            RecordingConfig::parse(&text, Path::new("r.toml")).map(|mut c| {
                c.profiles = Path::new(PROFILES).to_path_buf();
                c
            })
        };
        let lowcost = ImuStochastic::from_profile(
            &crate::pipeline::load_profile("lowcost", Path::new(PROFILES)).unwrap(),
        );
        let by_name = cfg("noise = \"hguide-i300\"\n").unwrap();
        assert_eq!(by_name.noise_model().unwrap(), Some(lowcost));
        let file = format!("{PROFILES}/hguide-i300.toml");
        let by_file = cfg(&format!("noise = {file:?}\n")).unwrap();
        assert_eq!(by_file.noise_model().unwrap(), Some(lowcost));
        let inline = cfg("[noise.gyro.noise]\narw_deg_sqrt_h = [0.6, 0.6, 0.6]\n").unwrap();
        let m = inline.noise_model().unwrap().unwrap();
        assert!(
            (m.gyro.white.x - 0.01f64.to_radians()).abs() < 1e-15,
            "0.6 deg/sqrt(h) = 0.01 deg/sqrt(s)"
        );
        let dens = cfg("[noise]\ngyro_deg_s_sqrt_hz = 0.01\naccel_ug_sqrt_hz = 100.0\ngyro_bias_deg_h = 10.0\naccel_bias_mg = 1.0\nbias_corr_time_s = 300.0\nscale_factor_ppm = 100.0\n").unwrap();
        let m = dens.noise_model().unwrap().unwrap();
        assert!((m.gyro.white.x - 0.01f64.to_radians()).abs() < 1e-15 && m.gyro.bias_tau.x == 300.0);
        let e = cfg("[noise]\ngyro_deg_s_sqrt_hz = 0.01\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("densities") && e.contains("accel_ug_sqrt_hz"), "{e}");
        let e = cfg("[noise.gyro]\nturn_on_bias = [1.0, 1.0, 1.0]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sensor profile")
                && e.contains("turn_on_bias_deg_h")
                && e.contains("gyro_deg_s_sqrt_hz"),
            "{e}"
        );
        let e = cfg("noise = \"no-such-imu\"\n")
            .unwrap()
            .noise_model()
            .unwrap_err()
            .to_string();
        assert!(e.contains("no-such-imu"), "{e}");
    }

    #[test]
    fn wrong_formats_and_keys_get_errors_that_name_them() {
        let bad = CONFIG
            .replace("MOUNT", "[0.0, 0.0, 0.0]")
            .replace("format = \"vimu\"\nmount", "format = \"csvx\"\nmount");
        let c = RecordingConfig::parse(&bad, Path::new("r.toml")).unwrap();
        let e = imu_format(&c.imu).unwrap_err().to_string();
        assert!(
            e.contains("\"csvx\"") && e.contains("kf-gins") && e.contains("rtklib_car_csv"),
            "{e}"
        );
        let text = CONFIG
            .replace("MOUNT", "[0.0, 0.0, 0.0]")
            .replace("format = \"vimu\"\nmount", "format = \"text\"\nmount");
        let c = RecordingConfig::parse(&text, Path::new("r.toml")).unwrap();
        let e = imu_format(&c.imu).unwrap_err().to_string();
        assert!(e.contains("[imu.text]"), "{e}");
        let gnss = CONFIG
            .replace("MOUNT", "[0.0, 0.0, 0.0]")
            .replace("format = \"vimu\"\nantenna", "format = \"nmea\"\nantenna");
        let c = RecordingConfig::parse(&gnss, Path::new("r.toml")).unwrap();
        let e = read_gnss_as(Path::new("g.txt"), &c.gnss).unwrap_err().to_string();
        assert!(
            e.contains("GNSS format \"nmea\": one of rtklib_pos, vimu, kf-gins, text"),
            "{e}"
        );
        let e = read_truth_as(
            Path::new("t.txt"),
            &TruthConfig {
                format: "sbet".into(),
                ..TruthConfig::default()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("truth format \"sbet\": one of vimu, solution, kf-gins, ie, text"),
            "{e}"
        );
        let typo = format!(
            "{}[truth]\nformat = \"text\"\n[truth.text]\ncolumns = \"t,lat\"\nangle_units = \"deg\"\n",
            CONFIG.replace("MOUNT", "[0.0, 0.0, 0.0]")
        );
        let e = RecordingConfig::parse(&typo, Path::new("r.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("r.toml:12: ") && e.contains("angle_units") && e.contains("angle_unit"),
            "{e}"
        );
    }
}
