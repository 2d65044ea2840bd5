//! Structures of a survey scene: buildings as convex prisms (flat-roofed boxes and gabled
//! houses) standing on the flat ground, their faces as known planes, and their MuJoCo meshes.
//!
//! A structure is a convex cross-section (across, up) extruded along its length axis, which
//! points `yaw_deg` from north toward east. Its faces are the two end caps and one face per
//! cross-section edge; every face but the bottom is a plane of `planes.csv`, with the ground as
//! plane 0. The geometry is written here, not read back from MuJoCo, so the planes are an
//! independent truth for the ray casts that hit them.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::fmt::Write;
use vimu_io::lidar::Plane;

/// `diag(1, -1, -1)`: NED from MuJoCo world, FRD from MuJoCo body frame (and back).
pub fn flip() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StructureKind {
    /// Flat roof: a box.
    Box,
    /// Two roof planes meeting at a ridge along the length axis.
    Gable,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Structure {
    pub name: String,
    pub kind: StructureKind,
    /// Centre of the footprint, north and east of the origin, m.
    pub center_ne_m: [f64; 2],
    /// Length (along the yaw axis), width, wall height, m.
    pub size_m: [f64; 3],
    /// Length axis, deg from north toward east.
    #[serde(default)]
    pub yaw_deg: f64,
    /// Gable roofs: roof pitch, deg.
    #[serde(default)]
    pub roof_pitch_deg: Option<f64>,
}

/// One face: outward normal and offset in local NED, and whether it is a plane of the
/// scene (the bottom, on the ground, is not).
#[derive(Clone, Debug, PartialEq)]
pub struct Face {
    pub name: String,
    pub normal: Vector3<f64>,
    pub offset: f64,
    pub plane: bool,
}

impl Structure {
    pub fn check(&self, n: usize) -> Result<(), String> {
        let fin = |x: &f64| x.is_finite();
        let [l, w, h] = self.size_m;
        if self.name.trim().is_empty() || self.name.contains([',', '/', '"', '<', '>']) {
            return Err(format!(
                "structure {n}: name {:?} must be non-empty, without , / \" < >",
                self.name
            ));
        }
        if !(self.center_ne_m.iter().all(fin) && fin(&self.yaw_deg)) {
            return Err(format!("structure {n}: center_ne_m and yaw_deg must be finite"));
        }
        if !([l, w, h].iter().all(fin) && l >= 0.5 && w >= 0.5 && h >= 0.5 && l.max(w).max(h) <= 1000.0) {
            return Err(format!(
                "structure {n}: size_m {:?} must be within 0.5..1000 m",
                self.size_m
            ));
        }
        match (self.kind, self.roof_pitch_deg) {
            (StructureKind::Gable, Some(p)) if fin(&p) && (5.0..=70.0).contains(&p) => Ok(()),
            (StructureKind::Gable, _) => Err(format!(
                "structure {n}: a gable needs roof_pitch_deg within 5..70"
            )),
            (StructureKind::Box, None) => Ok(()),
            (StructureKind::Box, Some(_)) => Err(format!("structure {n}: roof_pitch_deg is for gables only")),
        }
    }

    /// Cross-section (across to the right, up), counter-clockwise, with each edge's name.
    fn section(&self) -> Vec<([f64; 2], &'static str)> {
        let [_, w, h] = self.size_m;
        let a = w / 2.0;
        match self.kind {
            StructureKind::Box => vec![
                ([-a, 0.0], "bottom"),
                ([a, 0.0], "side_right"),
                ([a, h], "roof"),
                ([-a, h], "side_left"),
            ],
            StructureKind::Gable => {
                let ridge = h + a * self.roof_pitch_deg.unwrap_or(30.0).to_radians().tan();
                vec![
                    ([-a, 0.0], "bottom"),
                    ([a, 0.0], "side_right"),
                    ([a, h], "roof_right"),
                    ([0.0, ridge], "roof_left"),
                    ([-a, h], "side_left"),
                ]
            }
        }
    }

    /// Length, across and up axes in local NED.
    fn axes(&self) -> [Vector3<f64>; 3] {
        let (s, c) = self.yaw_deg.to_radians().sin_cos();
        [
            Vector3::new(c, s, 0.0),
            Vector3::new(-s, c, 0.0),
            Vector3::new(0.0, 0.0, -1.0),
        ]
    }

    fn center(&self) -> Vector3<f64> {
        Vector3::new(self.center_ne_m[0], self.center_ne_m[1], 0.0)
    }

    /// Corner points in local NED: the section at the back end, then at the front end.
    pub fn vertices(&self) -> Vec<Vector3<f64>> {
        let [u, v, up] = self.axes();
        let half = self.size_m[0] / 2.0;
        let c = self.center();
        [-half, half]
            .iter()
            .flat_map(|&s| {
                self.section()
                    .into_iter()
                    .map(move |([a, b], _)| c + u * s + v * a + up * b)
            })
            .collect()
    }

    pub fn faces(&self) -> Vec<Face> {
        let [u, v, up] = self.axes();
        let c = self.center();
        let half = self.size_m[0] / 2.0;
        let sec = self.section();
        let mut out = vec![
            Face {
                name: "end_front".into(),
                normal: u,
                offset: u.dot(&(c + u * half)),
                plane: true,
            },
            Face {
                name: "end_back".into(),
                normal: -u,
                offset: (-u).dot(&(c - u * half)),
                plane: true,
            },
        ];
        for i in 0..sec.len() {
            let ([a0, b0], name) = sec[i];
            let ([a1, b1], _) = sec[(i + 1) % sec.len()];
            let (da, db) = (a1 - a0, b1 - b0);
            let len = da.hypot(db);
            let n = (v * db - up * da) / len;
            let p = c + v * a0 + up * b0;
            out.push(Face {
                name: name.into(),
                normal: n,
                offset: n.dot(&p),
                plane: name != "bottom",
            });
        }
        out
    }
}

pub const GROUND_PLANE: i32 = 0;

/// The planes of a scene: the ground (id 0), then every structure's faces but the bottom, in
/// order; with, per structure, the plane id of each face (-1 for the bottom).
pub fn planes(structures: &[Structure]) -> (Vec<Plane>, Vec<Vec<i32>>) {
    let mut planes = vec![Plane {
        id: GROUND_PLANE,
        name: "ground".into(),
        normal: Vector3::new(0.0, 0.0, -1.0),
        offset: 0.0,
    }];
    let mut ids = Vec::with_capacity(structures.len());
    for s in structures {
        let mut face_ids = Vec::new();
        for f in s.faces() {
            if f.plane {
                let id = planes.len() as i32;
                planes.push(Plane {
                    id,
                    name: format!("{}/{}", s.name, f.name),
                    normal: f.normal,
                    offset: f.offset,
                });
                face_ids.push(id);
            } else {
                face_ids.push(-1);
            }
        }
        ids.push(face_ids);
    }
    (planes, ids)
}

pub fn geom_name(k: usize) -> String {
    format!("vimu_structure_{k}")
}

/// The model text with one mesh asset and one static geom per structure. The geoms touch
/// nothing (contype 0): they are there to be seen by the LiDAR.
pub fn insert(xml: &str, structures: &[Structure]) -> Result<String, String> {
    if structures.is_empty() {
        return Ok(xml.to_string());
    }
    let Some(wb) = xml.find("<worldbody>") else {
        return Err("the model has no <worldbody>".into());
    };
    let f = flip();
    let mut assets = String::from("<asset>\n");
    let mut geoms = String::from("\n");
    for (k, s) in structures.iter().enumerate() {
        let name = geom_name(k);
        let _ = write!(assets, "    <mesh name=\"{name}\" vertex=\"");
        for (i, p) in s.vertices().iter().enumerate() {
            let q = f * p;
            let sep = if i == 0 { "" } else { " " };
            let _ = write!(assets, "{sep}{:.9} {:.9} {:.9}", q.x, q.y, q.z);
        }
        let _ = writeln!(assets, "\"/>");
        let _ = writeln!(
            geoms,
            "    <geom name=\"{name}\" type=\"mesh\" mesh=\"{name}\" contype=\"0\" conaffinity=\"0\" rgba=\"0.7 0.6 0.5 1\"/>"
        );
    }
    assets.push_str("  </asset>\n  ");
    let mut out = String::with_capacity(xml.len() + assets.len() + geoms.len());
    out.push_str(&xml[..wb]);
    out.push_str(&assets);
    out.push_str("<worldbody>");
    out.push_str(&geoms);
    out.push_str(&xml[wb + "<worldbody>".len()..]);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn house() -> Structure {
        Structure {
            name: "house".into(),
            kind: StructureKind::Gable,
            center_ne_m: [40.0, -10.0],
            size_m: [12.0, 8.0, 5.0],
            yaw_deg: 30.0,
            roof_pitch_deg: Some(35.0),
        }
    }

    #[test]
    fn every_vertex_lies_on_or_inside_every_face() {
        for s in [
            house(),
            Structure {
                kind: StructureKind::Box,
                roof_pitch_deg: None,
                ..house()
            },
        ] {
            let faces = s.faces();
            let v = s.vertices();
            for f in &faces {
                assert!((f.normal.norm() - 1.0).abs() < 1e-12);
                let on = v
                    .iter()
                    .filter(|p| (f.normal.dot(p) - f.offset).abs() < 1e-9)
                    .count();
                assert!(on >= 3, "{} holds {on} vertices", f.name);
                assert!(v.iter().all(|p| f.normal.dot(p) - f.offset < 1e-9), "{}", f.name);
            }
        }
    }

    #[test]
    fn gable_roof_planes_are_pitched_and_meet_at_the_ridge() {
        let s = house();
        let faces = s.faces();
        let roof: Vec<&Face> = faces.iter().filter(|f| f.name.starts_with("roof")).collect();
        assert_eq!(roof.len(), 2);
        for f in &roof {
            // Up is -z in NED: the roof normal's angle from up is the pitch.
            let tilt = (-f.normal.z).acos().to_degrees();
            assert!((tilt - 35.0).abs() < 1e-9, "{tilt}");
        }
        let ridge = 5.0 + 4.0 * 35f64.to_radians().tan();
        let top = Vector3::new(40.0, -10.0, -ridge);
        for f in &roof {
            assert!((f.normal.dot(&top) - f.offset).abs() < 1e-9);
        }
        let (planes, ids) = planes(&[s]);
        assert_eq!(planes.len(), 1 + 6);
        assert_eq!(ids[0].iter().filter(|&&i| i < 0).count(), 1);
    }

    #[test]
    fn structures_are_inserted_before_the_world_geoms() {
        let xml = "<mujoco><worldbody><geom name=\"ground\"/></worldbody></mujoco>";
        let out = insert(xml, &[house()]).unwrap();
        assert!(out.starts_with("<mujoco><asset>"));
        assert!(out.contains("<worldbody>\n    <geom name=\"vimu_structure_0\" type=\"mesh\""));
        assert!(insert("<mujoco/>", &[house()]).is_err());
        let mut bad = house();
        bad.roof_pitch_deg = None;
        assert!(bad.check(1).unwrap_err().contains("roof_pitch_deg"));
    }
}
