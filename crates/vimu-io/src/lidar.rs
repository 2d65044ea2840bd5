//! LiDAR returns of a sequence (`lidar.csv`), the known planes of its scene (`planes.csv`)
//! and the sensor's entry in `meta.toml`.
//!
//! `lidar.csv`: `t_s,laser,azimuth_deg,elevation_deg,range_m,target`, one row per return, time
//! non-decreasing. Azimuth and elevation are the beam's direction in the LiDAR frame (Velodyne
//! convention: z the spin axis, the beam along `(cos ε sin α, cos ε cos α, sin ε)`). `target`
//! is the id of the plane in `planes.csv` the beam hit (a simulator knows it; a recording
//! writes -1 when it does not), -1 for anything else.
//!
//! `planes.csv`: `id,name,normal_n,normal_e,normal_d,offset_m`: the plane `n·x = offset` in the
//! sequence's local frame (curvilinear north, east, down metres from the origin in
//! `meta.toml`, where a simulator's flat world is flat), `n` a unit outward normal.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::text::{RowWriter, data_lines, read_text};

pub const LIDAR_HEADER: &str = "t_s,laser,azimuth_deg,elevation_deg,range_m,target";
pub const PLANES_HEADER: &str = "id,name,normal_n,normal_e,normal_d,offset_m";

/// The LiDAR of a sequence, as `meta.toml` names it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LidarEntry {
    pub file: String,
    /// Known planes of the scene, when there are any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planes_file: Option<String>,
    /// Sensor model name (for example `vlp16`).
    pub model: String,
    /// Lever arm from the vehicle reference point to the LiDAR origin, body frame, m.
    pub lever_arm_m: [f64; 3],
    /// Boresight: roll, pitch, yaw of the LiDAR frame relative to the vehicle body frame, deg
    /// (any form of [`crate::mounting`]).
    #[serde(deserialize_with = "crate::mounting::rpy_deg")]
    pub mounting_rpy_deg: [f64; 3],
    /// 1-σ range noise, m.
    pub range_noise_m: f64,
    /// Latitude (deg), longitude (deg) and height (m) of the local frame `planes_file` is in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planes_origin: Option<[f64; 3]>,
}

/// One LiDAR return.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LidarReturn {
    pub t: f64,
    pub laser: u16,
    /// rad
    pub azimuth: f64,
    /// rad
    pub elevation: f64,
    pub range: f64,
    /// Plane id, or -1.
    pub target: i32,
}

impl LidarReturn {
    /// Unit beam direction in the LiDAR frame.
    pub fn direction(&self) -> Vector3<f64> {
        beam_direction(self.azimuth, self.elevation)
    }
}

/// The beam direction at azimuth `az` and elevation `el` (rad) in the LiDAR frame.
pub fn beam_direction(az: f64, el: f64) -> Vector3<f64> {
    let (sa, ca) = az.sin_cos();
    let (se, ce) = el.sin_cos();
    Vector3::new(ce * sa, ce * ca, se)
}

/// A known plane of the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    pub id: i32,
    pub name: String,
    /// Unit outward normal, local NED.
    pub normal: Vector3<f64>,
    /// `normal · x` on the plane, m.
    pub offset: f64,
}

impl Plane {
    /// Signed distance of `x` (local NED) from the plane, positive on the normal's side.
    pub fn distance(&self, x: &Vector3<f64>) -> f64 {
        self.normal.dot(x) - self.offset
    }
}

/// Writes `lidar.csv` row by row into a temporary file renamed into place by `finish`.
pub struct LidarWriter {
    w: RowWriter,
    last_t: f64,
    n: usize,
}

impl LidarWriter {
    pub fn create(path: impl AsRef<Path>) -> Result<Self> {
        Ok(LidarWriter {
            w: RowWriter::create(path.as_ref(), LIDAR_HEADER)?,
            last_t: f64::NEG_INFINITY,
            n: 0,
        })
    }

    /// Times to 0.1 µs, angles to 1e-4°, ranges to 0.1 mm: below any LiDAR's resolution, and
    /// a third of the size of round-trip digits (a survey has millions of returns).
    pub fn push(&mut self, r: &LidarReturn) -> Result<()> {
        let v = [r.t, r.azimuth, r.elevation, r.range];
        let bad = |what: String| Error::Write {
            path: self.w.path().to_path_buf(),
            index: self.n,
            what,
        };
        if v.iter().any(|x| !x.is_finite()) {
            return Err(bad("non-finite value".into()));
        }
        if r.t < self.last_t {
            return Err(bad(format!("time {} s before {} s", r.t, self.last_t)));
        }
        if r.range <= 0.0 || r.target < -1 {
            return Err(bad(format!("range {} m, target {}", r.range, r.target)));
        }
        self.last_t = r.t;
        self.n += 1;
        self.w.text(&format!(
            "{:.7},{},{:.4},{:.4},{:.4},{}",
            r.t,
            r.laser,
            r.azimuth.to_degrees(),
            r.elevation.to_degrees(),
            r.range,
            r.target
        ));
        self.w.end_row()
    }

    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    pub fn finish(self) -> Result<PathBuf> {
        self.w.finish()
    }
}

fn fields<'a>(path: &Path, ln: usize, line: &'a str, n: usize) -> Result<Vec<&'a str>> {
    let f: Vec<&str> = line.split(',').map(str::trim).collect();
    if f.len() != n {
        return Err(Error::parse(
            path,
            ln,
            format!("{} fields, {n} expected", f.len()),
        ));
    }
    Ok(f)
}

fn num<T: std::str::FromStr>(path: &Path, ln: usize, what: &str, s: &str) -> Result<T> {
    s.parse::<T>()
        .map_err(|_| Error::parse(path, ln, format!("{what} {s:?} is not a valid number")))
}

fn header<'a>(path: &Path, lines: &mut impl Iterator<Item = (usize, &'a str)>, want: &str) -> Result<()> {
    match lines.next() {
        None => Err(Error::format(path, "empty file: no header")),
        Some((ln, h)) => {
            let h: String = h.chars().filter(|c| !c.is_whitespace()).collect();
            if h == want {
                Ok(())
            } else {
                Err(Error::parse(path, ln, format!("header {h:?} is not {want:?}")))
            }
        }
    }
}

/// Reads `lidar.csv`: every value finite, ranges positive, time non-decreasing, or an error
/// that names the line.
pub fn read_lidar(path: impl AsRef<Path>) -> Result<Vec<LidarReturn>> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let mut lines = data_lines(&text, &['#']);
    header(path, &mut lines, LIDAR_HEADER)?;
    let mut out = Vec::new();
    let mut last = f64::NEG_INFINITY;
    for (ln, line) in lines {
        let f = fields(path, ln, line, 6)?;
        let t: f64 = num(path, ln, "t_s", f[0])?;
        let laser: u16 = num(path, ln, "laser", f[1])?;
        let az: f64 = num(path, ln, "azimuth_deg", f[2])?;
        let el: f64 = num(path, ln, "elevation_deg", f[3])?;
        let range: f64 = num(path, ln, "range_m", f[4])?;
        let target: i32 = num(path, ln, "target", f[5])?;
        if ![t, az, el, range].iter().all(|x| x.is_finite()) {
            return Err(Error::parse(path, ln, "non-finite value"));
        }
        if range <= 0.0 {
            return Err(Error::parse(path, ln, format!("range {range} m is not positive")));
        }
        if target < -1 {
            return Err(Error::parse(
                path,
                ln,
                format!("target {target}: a plane id or -1"),
            ));
        }
        if t < last {
            return Err(Error::parse(
                path,
                ln,
                format!("time {t} s goes back from {last} s"),
            ));
        }
        last = t;
        out.push(LidarReturn {
            t,
            laser,
            azimuth: az.to_radians(),
            elevation: el.to_radians(),
            range,
            target,
        });
    }
    Ok(out)
}

/// Writes `planes.csv` atomically (full precision).
pub fn write_planes(path: impl AsRef<Path>, planes: &[Plane]) -> Result<()> {
    let path = path.as_ref();
    let mut w = RowWriter::create(path, PLANES_HEADER)?;
    for (i, p) in planes.iter().enumerate() {
        if p.name.contains(',') || p.name.trim().is_empty() {
            return Err(Error::Write {
                path: path.to_path_buf(),
                index: i,
                what: format!("plane name {:?} must be non-empty and have no comma", p.name),
            });
        }
        w.text(&p.id.to_string());
        w.text(&p.name);
        w.nums(p.normal.as_slice());
        w.num(p.offset);
        w.end_row()?;
    }
    w.finish().map(|_| ())
}

/// Reads `planes.csv`: unique ids of at least 0, unit normals.
pub fn read_planes(path: impl AsRef<Path>) -> Result<Vec<Plane>> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let mut lines = data_lines(&text, &['#']);
    header(path, &mut lines, PLANES_HEADER)?;
    let mut out: Vec<Plane> = Vec::new();
    for (ln, line) in lines {
        let f = fields(path, ln, line, 6)?;
        let id: i32 = num(path, ln, "id", f[0])?;
        let v: Vec<f64> = (2..6)
            .map(|i| num::<f64>(path, ln, PLANES_HEADER.split(',').nth(i).unwrap_or(""), f[i]))
            .collect::<Result<_>>()?;
        let normal = Vector3::new(v[0], v[1], v[2]);
        if id < 0 || out.iter().any(|p| p.id == id) {
            return Err(Error::parse(
                path,
                ln,
                format!("plane id {id}: ids are unique and at least 0"),
            ));
        }
        if !(v[3].is_finite() && (normal.norm() - 1.0).abs() < 1e-6) {
            return Err(Error::parse(
                path,
                ln,
                "the normal must be a unit vector and the offset finite",
            ));
        }
        out.push(Plane {
            id,
            name: f[1].to_string(),
            normal,
            offset: v[3],
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("vimu-io-lidar-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    #[test]
    fn returns_round_trip_to_the_written_resolution() {
        let p = tmp("lidar.csv");
        let rs: Vec<LidarReturn> = (0..50)
            .map(|i| LidarReturn {
                t: i as f64 * 55.296e-6,
                laser: (i % 16) as u16,
                azimuth: (i as f64 * 0.7).rem_euclid(std::f64::consts::TAU),
                elevation: ((i % 16) as f64 * 2.0 - 15.0).to_radians(),
                range: 10.0 + i as f64 * 0.123456,
                target: i % 4 - 1,
            })
            .collect();
        let mut w = LidarWriter::create(&p).unwrap();
        for r in &rs {
            w.push(r).unwrap();
        }
        assert_eq!(w.len(), 50);
        w.finish().unwrap();
        let back = read_lidar(&p).unwrap();
        assert_eq!(back.len(), rs.len());
        for (a, b) in rs.iter().zip(&back) {
            assert!((a.t - b.t).abs() <= 0.5e-7);
            assert!((a.range - b.range).abs() <= 0.5e-4);
            assert!((a.azimuth - b.azimuth).abs() <= 0.5e-4f64.to_radians() + 1e-15);
            assert!((a.direction() - b.direction()).norm() < 2e-6);
            assert_eq!((a.laser, a.target), (b.laser, b.target));
        }
    }

    #[test]
    fn bad_rows_are_named() {
        let p = tmp("bad.csv");
        std::fs::write(&p, format!("{LIDAR_HEADER}\n0.1,0,1,2,3,0\n0.05,0,1,2,3,0\n")).unwrap();
        let e = read_lidar(&p).unwrap_err().to_string();
        assert!(e.contains("bad.csv:3") && e.contains("goes back"), "{e}");
        std::fs::write(&p, format!("{LIDAR_HEADER}\n0.1,0,1,2,-3,0\n")).unwrap();
        let e = read_lidar(&p).unwrap_err().to_string();
        assert!(e.contains(":2") && e.contains("not positive"), "{e}");
        std::fs::write(&p, format!("{LIDAR_HEADER}\n0.1,0,1,2,x,0\n")).unwrap();
        assert!(read_lidar(&p).unwrap_err().to_string().contains("range_m \"x\""));
        std::fs::write(&p, "t,a\n").unwrap();
        assert!(read_lidar(&p).unwrap_err().to_string().contains("header"));
    }

    #[test]
    fn planes_round_trip_exactly() {
        let p = tmp("planes.csv");
        let n = Vector3::new(0.3, -0.4, 0.5).normalize();
        let planes = vec![
            Plane {
                id: 0,
                name: "ground".into(),
                normal: Vector3::new(0.0, 0.0, -1.0),
                offset: 0.0,
            },
            Plane {
                id: 7,
                name: "hall/roof".into(),
                normal: n,
                offset: 12.345678901234,
            },
        ];
        write_planes(&p, &planes).unwrap();
        assert_eq!(read_planes(&p).unwrap(), planes);
        let x = Vector3::new(1.0, 2.0, -3.0);
        assert!((planes[0].distance(&x) - 3.0).abs() < 1e-15);
        std::fs::write(&p, format!("{PLANES_HEADER}\n0,a,0,0,2,0\n")).unwrap();
        assert!(read_planes(&p).unwrap_err().to_string().contains("unit vector"));
    }
}
