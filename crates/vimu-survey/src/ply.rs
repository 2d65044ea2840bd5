//! Point clouds as binary little-endian PLY, the format CloudCompare, MeshLab, PDAL and Open3D
//! all read.
//!
//! Per vertex: `x, y, z` (float, east, north, up in metres from the local origin, which the
//! header's comments give), `target` (int, the plane id or -1) and `residual` (float, the
//! distance to the target plane's fit in metres, 0 for points on no known plane), so a viewer
//! can colour the cloud by thickness.

use std::io::Write;
use std::path::Path;

use vimu_core::Geodetic;

use crate::SurveyError;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlyPoint {
    /// East, north, up, m.
    pub enu: [f32; 3],
    pub target: i32,
    pub residual: f32,
}

/// Writes the cloud through a temporary file renamed into place.
pub fn write_ply(
    path: &Path,
    origin: &Geodetic,
    points: &[PlyPoint],
    comment: &str,
) -> Result<(), SurveyError> {
    let io = |e: std::io::Error| SurveyError::io(path, e);
    let mut w = vimu_io::text::AtomicFile::create(path)?;
    {
        write!(
            w,
            "ply\nformat binary_little_endian 1.0\ncomment {}\ncomment frame: x east, y north, z up (m) from lat {:.9} deg, lon {:.9} deg, h {:.4} m (curvilinear offsets)\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty int target\nproperty float residual\nend_header\n",
            comment.replace('\n', " "),
            origin.lat.to_degrees(),
            origin.lon.to_degrees(),
            origin.h,
            points.len()
        )
        .map_err(io)?;
        for p in points {
            for v in p.enu {
                w.write_all(&v.to_le_bytes())?;
            }
            w.write_all(&p.target.to_le_bytes())?;
            w.write_all(&p.residual.to_le_bytes())?;
        }
    }
    w.commit()?;
    Ok(())
}

/// Reads a cloud written by [`write_ply`] (that exact vertex layout).
pub fn read_ply(path: &Path) -> Result<Vec<PlyPoint>, SurveyError> {
    let bytes = std::fs::read(path).map_err(|e| SurveyError::io(path, e))?;
    let bad = |what: &str| SurveyError::Input(format!("{}: {what}", path.display()));
    let end = b"end_header\n";
    let hdr_len = bytes
        .windows(end.len())
        .position(|w| w == end)
        .ok_or_else(|| bad("no end_header"))?
        + end.len();
    let header = std::str::from_utf8(&bytes[..hdr_len]).map_err(|_| bad("header is not text"))?;
    if !header.starts_with("ply\nformat binary_little_endian 1.0\n") {
        return Err(bad("not a binary little-endian PLY file"));
    }
    let props: Vec<&str> = header.lines().filter(|l| l.starts_with("property")).collect();
    if props
        != [
            "property float x",
            "property float y",
            "property float z",
            "property int target",
            "property float residual",
        ]
    {
        return Err(bad("vertex properties are not x, y, z, target, residual"));
    }
    let n: usize = header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .and_then(|s| s.trim().parse().ok())
        .ok_or_else(|| bad("no vertex count"))?;
    let body = &bytes[hdr_len..];
    if body.len() != n * 20 {
        return Err(bad(&format!(
            "{} bytes of vertices for {n} vertices of 20 bytes",
            body.len()
        )));
    }
    let f = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    Ok(body
        .chunks_exact(20)
        .map(|c| PlyPoint {
            enu: [f(&c[0..4]), f(&c[4..8]), f(&c[8..12])],
            target: i32::from_le_bytes([c[12], c[13], c[14], c[15]]),
            residual: f(&c[16..20]),
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clouds_round_trip_bit_for_bit() {
        let dir = std::env::temp_dir().join(format!("vimu-survey-ply-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("c.ply");
        let pts: Vec<PlyPoint> = (0..100)
            .map(|i| PlyPoint {
                enu: [i as f32 * 0.37, -(i as f32) * 1.5, 12.25 + i as f32 * 1e-3],
                target: i % 7 - 1,
                residual: i as f32 * -1e-3,
            })
            .collect();
        write_ply(&p, &Geodetic::from_degrees(30.5, 114.3, 20.0), &pts, "test").unwrap();
        assert_eq!(read_ply(&p).unwrap(), pts);
        std::fs::write(&p, b"ply\nformat ascii 1.0\nend_header\n").unwrap();
        assert!(
            read_ply(&p)
                .unwrap_err()
                .to_string()
                .contains("binary little-endian")
        );
    }
}
