//! Completing a vehicle MJCF with the scenario's sensors.
//!
//! Vehicle models carry two markers, `<!--VIMU_MOUNTS-->` inside the body that carries the
//! sensors and `<!--VIMU_SENSORS-->` inside `<sensor>`. For each IMU this inserts a mount
//! (a site on the body, or a small body on a compliant bracket: three slide and three hinge
//! joints with springs and dampers tuned to the requested resonances), a site `imu_<role>`
//! and a gyro, accelerometer pair on it; for the GNSS antenna a site `antenna` with a
//! velocimeter. So the scenario file, not the MJCF, says where each sensor sits, as in the
//! sequence's `meta.toml`.
//!
//! Frames: MuJoCo world x north, y west, z up; body x forward, y left, z up. Lever arms and
//! mounting angles in the scenario are in the vimu body frame (forward-right-down), so both
//! convert with `F = diag(1, -1, -1)`: `p_mj = F p`, `R_mj = F R F`.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use std::fmt::Write;
use vimu_core::Euler;

use crate::scenario::{MountSpec, SensorSpec};

pub const MOUNTS_MARKER: &str = "<!--VIMU_MOUNTS-->";
pub const SENSORS_MARKER: &str = "<!--VIMU_SENSORS-->";

/// `diag(1, -1, -1)`: NED from MuJoCo world, FRD from MuJoCo body frame (and back).
pub fn flip() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

/// Name of the site of an IMU role ("lowcost", "reference").
pub fn imu_site(role: &str) -> String {
    format!("imu_{role}")
}

fn mount_xml(out: &mut String, role: &str, spec: &SensorSpec) {
    let f = flip();
    let p = f * Vector3::from(spec.lever_arm_m);
    let [r, pi, y] = spec.mounting_rpy_deg;
    let c = Euler::from_degrees(r, pi, y).to_dcm();
    let q = UnitQuaternion::from_matrix(&(f * c * f));
    let q = q.quaternion();
    let site = imu_site(role);
    let pose = format!(
        "pos=\"{:.6} {:.6} {:.6}\" quat=\"{:.12} {:.12} {:.12} {:.12}\"",
        p.x, p.y, p.z, q.w, q.i, q.j, q.k
    );
    match spec.mount {
        None => {
            let _ = writeln!(out, "      <site name=\"{site}\" {pose} size=\"0.02\"/>");
        }
        Some(MountSpec {
            freq_hz,
            rot_freq_hz,
            damping_ratio,
            mass_kg,
        }) => {
            // A box of half-sizes (a, a, 0.6a) with the given mass; its principal inertias
            // set the hinge stiffnesses for the rotational resonance.
            let a = 0.03;
            let h = [a, a, 0.6 * a];
            let inertia = [
                mass_kg * (h[1] * h[1] + h[2] * h[2]) / 3.0,
                mass_kg * (h[0] * h[0] + h[2] * h[2]) / 3.0,
                mass_kg * (h[0] * h[0] + h[1] * h[1]) / 3.0,
            ];
            let tau = 2.0 * std::f64::consts::PI;
            let rot = rot_freq_hz.unwrap_or(freq_hz.map(|f| 1.3 * f));
            let _ = writeln!(out, "      <body name=\"mount_{role}\" {pose}>");
            // MuJoCo site axes are the sensor's x, -y, -z (FRD to FLU); a resonance "along y"
            // is along the same line either way.
            for (i, axis) in ["1 0 0", "0 1 0", "0 0 1"].iter().enumerate() {
                let w = tau * freq_hz[i];
                let k = mass_kg * w * w;
                let cd = 2.0 * damping_ratio * mass_kg * w;
                let _ = writeln!(
                    out,
                    "        <joint name=\"mount_{role}_t{i}\" type=\"slide\" axis=\"{axis}\" stiffness=\"{k:.6}\" damping=\"{cd:.6}\"/>"
                );
            }
            for (i, axis) in ["1 0 0", "0 1 0", "0 0 1"].iter().enumerate() {
                let wr = tau * rot[i];
                let kr = inertia[i] * wr * wr;
                let cr = 2.0 * damping_ratio * inertia[i] * wr;
                let _ = writeln!(
                    out,
                    "        <joint name=\"mount_{role}_r{i}\" type=\"hinge\" axis=\"{axis}\" stiffness=\"{kr:.9}\" damping=\"{cr:.9}\"/>"
                );
            }
            let _ = writeln!(
                out,
                "        <geom type=\"box\" size=\"{} {} {}\" mass=\"{mass_kg}\"/>",
                h[0], h[1], h[2]
            );
            let _ = writeln!(out, "        <site name=\"{site}\" size=\"0.02\"/>");
            let _ = writeln!(out, "      </body>");
        }
    }
}

/// The model text with mounts, sites and sensors inserted; `Err` names a missing marker.
pub fn complete(
    template: &str,
    sensors: &[(&str, &SensorSpec)],
    antenna_frd: [f64; 3],
    lidar: Option<&crate::lidar::LidarSpec>,
) -> Result<String, String> {
    for m in [MOUNTS_MARKER, SENSORS_MARKER] {
        if !template.contains(m) {
            return Err(format!("the model has no {m} marker"));
        }
    }
    let mut mounts = String::from("\n");
    let mut sens = String::from("\n");
    for (role, spec) in sensors {
        mount_xml(&mut mounts, role, spec);
        let site = imu_site(role);
        let _ = writeln!(sens, "    <gyro name=\"{site}_gyro\" site=\"{site}\"/>");
        let _ = writeln!(sens, "    <accelerometer name=\"{site}_acc\" site=\"{site}\"/>");
    }
    let a = flip() * Vector3::from(antenna_frd);
    let _ = writeln!(
        mounts,
        "      <site name=\"antenna\" pos=\"{:.6} {:.6} {:.6}\" size=\"0.03\"/>",
        a.x, a.y, a.z
    );
    if let Some(l) = lidar {
        let _ = writeln!(mounts, "{}", l.site_xml());
    }
    let _ = writeln!(sens, "    <velocimeter name=\"antenna_vel\" site=\"antenna\"/>");
    Ok(template
        .replacen(MOUNTS_MARKER, &mounts, 1)
        .replacen(SENSORS_MARKER, &sens, 1))
}
