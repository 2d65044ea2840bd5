//! vimu-survey: what an IMU does to a LiDAR map.
//!
//! A sequence with a LiDAR (`lidar.csv`, `planes.csv`, the sensor's lever arm and boresight in
//! `meta.toml`) is georeferenced with the navigation solution of one IMU stream ([`georef`]);
//! the cloud's thickness on each known plane ([`thickness`]) measures how consistent the map
//! is; the clouds go out as PLY ([`ply`]) and as figures ([`figures`]).

pub mod error;
pub mod figures;
pub mod georef;
pub mod ply;
pub mod streams;
pub mod thickness;

use std::path::Path;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use vimu_core::{Curvilinear, Geodetic};
use vimu_io::Sequence;
use vimu_io::lidar::{LidarReturn, Plane, read_lidar, read_planes};

pub use error::SurveyError;
pub use georef::{CloudPoint, LidarMount, Pose, PoseTrack, georeference};
pub use thickness::{GroupStats, PlaneKind, PlaneStats};

/// A sequence's LiDAR returns, its scene's planes and the sensor geometry.
#[derive(Clone, Debug)]
pub struct SurveyData {
    pub returns: Vec<LidarReturn>,
    pub planes: Vec<Plane>,
    pub mount: LidarMount,
    pub frame: Curvilinear,
    pub range_noise_m: f64,
}

impl SurveyData {
    pub fn open(seq: &Sequence) -> Result<SurveyData, SurveyError> {
        let dir = seq.dir.display();
        let l = seq
            .meta
            .lidar
            .as_ref()
            .ok_or_else(|| SurveyError::Input(format!("sequence {dir} has no [lidar] in meta.toml")))?;
        let planes_file = l
            .planes_file
            .as_ref()
            .ok_or_else(|| SurveyError::Input(format!("sequence {dir}: [lidar] names no planes_file")))?;
        let [lat, lon, h] = l.planes_origin.ok_or_else(|| {
            SurveyError::Input(format!(
                "sequence {dir}: [lidar] gives no planes_origin (the local frame of {planes_file})"
            ))
        })?;
        let returns = read_lidar(seq.path_of(&l.file))?;
        let planes = read_planes(seq.path_of(planes_file))?;
        Ok(SurveyData {
            returns,
            planes,
            mount: LidarMount::from_entry(l),
            frame: Curvilinear::new(Geodetic::from_degrees(lat, lon, h)),
            range_noise_m: l.range_noise_m,
        })
    }
}

/// One IMU stream's cloud and its thickness.
#[derive(Clone, Debug)]
pub struct StreamResult {
    pub name: String,
    pub cloud: Vec<CloudPoint>,
    /// Returns outside the solution's time span (not in the cloud).
    pub outside: usize,
    pub planes: Vec<PlaneStats>,
    pub fits: Vec<(i32, thickness::Fit)>,
    pub groups: Vec<GroupStats>,
}

/// Planes with fewer points are left out of the thickness table.
pub const MIN_POINTS: usize = 50;

/// Georeferences the returns with one stream's poses and measures every known plane's thickness.
pub fn evaluate(data: &SurveyData, name: &str, track: &PoseTrack) -> Result<StreamResult, SurveyError> {
    let (cloud, outside) = georeference(&data.returns, track, &data.mount, &data.frame)?;
    let (planes, fits) = thickness::plane_stats(&cloud, &data.planes, MIN_POINTS);
    let groups = thickness::groups(&planes);
    Ok(StreamResult {
        name: name.into(),
        cloud,
        outside,
        planes,
        fits,
        groups,
    })
}

/// What `thickness.json` holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ThicknessReport {
    pub stream: String,
    pub points: usize,
    pub outside_solution: usize,
    pub range_noise_m: f64,
    pub groups: Vec<GroupStats>,
    pub planes: Vec<PlaneStats>,
}

impl StreamResult {
    /// Each point's distance to its plane's fit (0 for points on no known plane).
    pub fn residual(&self, p: &CloudPoint) -> f64 {
        self.fits
            .iter()
            .find(|(id, _)| *id == p.target)
            .map_or(0.0, |(_, f)| f.distance(&p.ned))
    }

    pub fn group(&self, name: &str) -> Option<&GroupStats> {
        self.groups.iter().find(|g| g.group == name)
    }

    pub fn report(&self, data: &SurveyData) -> ThicknessReport {
        ThicknessReport {
            stream: self.name.clone(),
            points: self.cloud.len(),
            outside_solution: self.outside,
            range_noise_m: data.range_noise_m,
            groups: self.groups.clone(),
            planes: self.planes.clone(),
        }
    }

    /// Writes `cloud.ply` and `thickness.json` into `dir`.
    pub fn write(&self, data: &SurveyData, dir: &Path) -> Result<(), SurveyError> {
        std::fs::create_dir_all(dir).map_err(|e| SurveyError::io(dir, e))?;
        let pts: Vec<ply::PlyPoint> = self
            .cloud
            .iter()
            .map(|p| ply::PlyPoint {
                enu: [p.ned.y as f32, p.ned.x as f32, -p.ned.z as f32],
                target: p.target,
                residual: self.residual(p) as f32,
            })
            .collect();
        ply::write_ply(
            &dir.join("cloud.ply"),
            &data.frame.origin,
            &pts,
            &format!("vimu-survey cloud georeferenced with the {} solution", self.name),
        )?;
        let json = serde_json::to_string_pretty(&self.report(data))
            .map_err(|e| SurveyError::Input(e.to_string()))?;
        let p = dir.join("thickness.json");
        std::fs::write(&p, json + "\n").map_err(|e| SurveyError::io(&p, e))
    }
}

/// East, north, up of a local NED point.
pub fn enu(ned: &Vector3<f64>) -> [f64; 3] {
    [ned.y, ned.x, -ned.z]
}
