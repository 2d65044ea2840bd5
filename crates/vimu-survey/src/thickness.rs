//! Point-cloud thickness on the known planes of a scene.
//!
//! For each plane, the points whose beam hit it are fitted with a plane (least squares,
//! smallest principal axis of their scatter); the *thickness* is the spread of the points about
//! that fit, as the RMS and the 95th percentile of the point-to-plane distance. A constant
//! georeferencing offset moves the whole cloud and leaves the thickness alone; attitude and
//! position errors that change between the passes that see a plane separate the passes into
//! layers and thicken it, which is what a worse IMU does to a map (the paper's Fig. 7). The
//! distance to the true plane (mean and RMS) is reported beside it as the absolute accuracy.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};
use vimu_io::lidar::Plane;

use crate::georef::CloudPoint;

/// What a plane is, from its normal and name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlaneKind {
    Ground,
    Roof,
    Wall,
}

impl PlaneKind {
    pub fn of(p: &Plane) -> PlaneKind {
        if p.name == "ground" {
            PlaneKind::Ground
        } else if p.normal.z.abs() < 0.1 {
            PlaneKind::Wall
        } else {
            PlaneKind::Roof
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            PlaneKind::Ground => "ground",
            PlaneKind::Roof => "roof",
            PlaneKind::Wall => "wall",
        }
    }
}

/// Thickness of one plane's points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlaneStats {
    pub id: i32,
    pub name: String,
    pub kind: PlaneKind,
    pub points: usize,
    /// RMS distance to the fitted plane, m.
    pub rms_m: f64,
    /// 95th percentile of the absolute distance to the fitted plane, m.
    pub p95_m: f64,
    /// Mean signed distance to the true plane (along its outward normal), m.
    pub truth_offset_m: f64,
    /// RMS distance to the true plane, m.
    pub truth_rms_m: f64,
    /// Angle between the fitted and the true normal, deg.
    pub tilt_deg: f64,
}

/// A fitted plane: unit normal (sign toward the true normal) and a point on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fit {
    pub normal: Vector3<f64>,
    pub centroid: Vector3<f64>,
}

impl Fit {
    pub fn distance(&self, x: &Vector3<f64>) -> f64 {
        self.normal.dot(&(x - self.centroid))
    }
}

/// Least-squares plane through the points (at least 3, not all on a line); `None` otherwise.
pub fn fit_plane(points: &[Vector3<f64>], toward: &Vector3<f64>) -> Option<Fit> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let c = points.iter().sum::<Vector3<f64>>() / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p - c;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov / n);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    // Collinear points leave two small eigenvalues: no plane.
    if eig.eigenvalues[order[1]] <= 1e-9 * eig.eigenvalues[order[2]].max(1e-300) {
        return None;
    }
    let mut normal: Vector3<f64> = eig.eigenvectors.column(order[0]).into_owned().normalize();
    if normal.dot(toward) < 0.0 {
        normal = -normal;
    }
    Some(Fit { normal, centroid: c })
}

/// The value below which a fraction `q` of `v` lies (nearest rank); `v` is sorted here.
pub use vimu_core::stats::quantile_nearest_rank as percentile;

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// Per-plane thickness of a cloud, for every plane with at least `min_points` points; and the
/// fitted planes by id, for the residual of each point.
pub fn plane_stats(
    cloud: &[CloudPoint],
    planes: &[Plane],
    min_points: usize,
) -> (Vec<PlaneStats>, Vec<(i32, Fit)>) {
    let mut stats = Vec::new();
    let mut fits = Vec::new();
    for plane in planes {
        let pts: Vec<Vector3<f64>> = cloud
            .iter()
            .filter(|c| c.target == plane.id)
            .map(|c| c.ned)
            .collect();
        if pts.len() < min_points.max(3) {
            continue;
        }
        let Some(fit) = fit_plane(&pts, &plane.normal) else {
            continue;
        };
        let mut d: Vec<f64> = pts.iter().map(|p| fit.distance(p)).collect();
        let r = rms(&d);
        let mut abs: Vec<f64> = d.iter().map(|x| x.abs()).collect();
        let p95 = percentile(&mut abs, 0.95);
        d.clear();
        d.extend(pts.iter().map(|p| plane.distance(p)));
        let offset = d.iter().sum::<f64>() / d.len() as f64;
        stats.push(PlaneStats {
            id: plane.id,
            name: plane.name.clone(),
            kind: PlaneKind::of(plane),
            points: pts.len(),
            rms_m: r,
            p95_m: p95,
            truth_offset_m: offset,
            truth_rms_m: rms(&d),
            tilt_deg: fit.normal.dot(&plane.normal).clamp(-1.0, 1.0).acos().to_degrees(),
        });
        fits.push((plane.id, fit));
    }
    (stats, fits)
}

/// Thickness over a group of planes: the RMS over all their points (each point's distance to
/// its own plane's fit), and the median of the planes' RMS.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupStats {
    pub group: String,
    pub planes: usize,
    pub points: usize,
    pub rms_m: f64,
    pub median_plane_rms_m: f64,
    pub mean_p95_m: f64,
}

pub fn group_stats(group: &str, stats: &[&PlaneStats]) -> Option<GroupStats> {
    if stats.is_empty() {
        return None;
    }
    let points: usize = stats.iter().map(|s| s.points).sum();
    let ms = stats
        .iter()
        .map(|s| s.rms_m * s.rms_m * s.points as f64)
        .sum::<f64>()
        / points as f64;
    let mut per: Vec<f64> = stats.iter().map(|s| s.rms_m).collect();
    let median = percentile(&mut per, 0.5);
    Some(GroupStats {
        group: group.into(),
        planes: stats.len(),
        points,
        rms_m: ms.sqrt(),
        median_plane_rms_m: median,
        mean_p95_m: stats.iter().map(|s| s.p95_m).sum::<f64>() / stats.len() as f64,
    })
}

/// The groups of a cloud's planes: all, all but the ground (the buildings), roofs, walls,
/// ground.
pub fn groups(stats: &[PlaneStats]) -> Vec<GroupStats> {
    let pick = |f: &dyn Fn(&PlaneStats) -> bool| stats.iter().filter(|s| f(s)).collect::<Vec<_>>();
    [
        ("all planes", pick(&|_| true)),
        ("buildings", pick(&|s| s.kind != PlaneKind::Ground)),
        ("roofs", pick(&|s| s.kind == PlaneKind::Roof)),
        ("walls", pick(&|s| s.kind == PlaneKind::Wall)),
        ("ground", pick(&|s| s.kind == PlaneKind::Ground)),
    ]
    .into_iter()
    .filter_map(|(g, v)| group_stats(g, &v))
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64) / ((1u64 << 53) as f64)
    }

    #[test]
    fn a_tilted_plane_with_two_offset_layers_is_as_thick_as_half_their_gap() {
        // Points on a tilted roof, half of them shifted by 2h along the normal: about the fit
        // (through the middle) every point is h away, so RMS = P95 = h.
        let normal = Vector3::new(0.3, -0.2, -0.9).normalize();
        let plane = Plane {
            id: 3,
            name: "roof".into(),
            normal,
            offset: -10.0,
        };
        let u = normal.cross(&Vector3::x()).normalize();
        let v = normal.cross(&u);
        let h = 0.04;
        let mut s = 7u64;
        // Each footprint twice, once per layer, so the fit lies exactly between them.
        let cloud: Vec<CloudPoint> = (0..1000)
            .flat_map(|i| {
                let (a, b) = (lcg(&mut s) * 20.0 - 10.0, lcg(&mut s) * 8.0 - 4.0);
                [0.0, 2.0 * h].map(|layer| CloudPoint {
                    t: i as f64,
                    ned: normal * (-10.0 + layer) + u * a + v * b,
                    target: 3,
                    origin: Vector3::zeros(),
                })
            })
            .collect();
        let (st, fits) = plane_stats(&cloud, &[plane], 10);
        assert_eq!(st.len(), 1);
        assert!((st[0].rms_m - h).abs() < 1e-9, "{:?}", st[0]);
        assert!((st[0].p95_m - h).abs() < 1e-9);
        assert!((st[0].truth_offset_m - h).abs() < 1e-9);
        assert!(st[0].tilt_deg < 1e-6);
        assert_eq!(st[0].kind, PlaneKind::Roof);
        assert!((fits[0].1.normal - normal).norm() < 1e-9);
        let g = groups(&st);
        assert_eq!(g[0].points, 2000);
        assert!((g[0].rms_m - h).abs() < 1e-9);
    }

    #[test]
    fn percentile_and_degenerate_fits() {
        let mut v: Vec<f64> = (1..=100).map(|x| x as f64).collect();
        assert_eq!(percentile(&mut v, 0.95), 95.0);
        let line: Vec<Vector3<f64>> = (0..10).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        assert!(fit_plane(&line, &Vector3::z()).is_none());
        assert!(fit_plane(&line[..2], &Vector3::z()).is_none());
    }
}
