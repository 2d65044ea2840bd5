//! Completing a vehicle MJCF with the scenario's sensors.
//!
//! Vehicle models carry two markers, `<!--VIMU_MOUNTS-->` inside the body that carries the
//! sensors and `<!--VIMU_SENSORS-->` inside `<sensor>`. For each IMU this inserts a mount
//! (a site on the body, the base of a bracket that [`crate::mount`] moves beside MuJoCo with
//! the bracket's mass on the body, or with `model = "mujoco"` a small body on the bracket's
//! three slide and three hinge joints), a site `imu_<role>`
//! and a gyro, accelerometer pair on it; for the GNSS antenna a site `antenna` with a
//! velocimeter. So the scenario file, not the MJCF, says where each sensor sits, as in the
//! sequence's `meta.toml`.
//!
//! Frames: MuJoCo world x north, y west, z up; body x forward, y left, z up. Lever arms and
//! mounting angles in the scenario are in the vimu body frame (forward-right-down), so both
//! convert with `F = diag(1, -1, -1)`: `p_mj = F p`, `R_mj = F R F`.

use nalgebra::{UnitQuaternion, Vector3};
use std::fmt::Write;

use crate::scenario::{MountModel, SensorSpec};

pub const MOUNTS_MARKER: &str = "<!--VIMU_MOUNTS-->";
pub const SENSORS_MARKER: &str = "<!--VIMU_SENSORS-->";

pub use crate::scene::flip;

/// Name of the site of an IMU role ("lowcost", "reference").
pub fn imu_site(role: &str) -> String {
    format!("imu_{role}")
}

fn mount_xml(out: &mut String, role: &str, spec: &SensorSpec) {
    let f = flip();
    let p = f * Vector3::from(spec.lever_arm_m);
    let c = vimu_core::Mounting::new(spec.mounting_rpy_deg).to_vehicle();
    let q = UnitQuaternion::from_matrix(&(f * c * f));
    let q = q.quaternion();
    let site = imu_site(role);
    let pose = format!(
        "pos=\"{:.6} {:.6} {:.6}\" quat=\"{:.12} {:.12} {:.12} {:.12}\"",
        p.x, p.y, p.z, q.w, q.i, q.j, q.k
    );
    let Some(mount) = spec.mount else {
        let _ = writeln!(out, "      <site name=\"{site}\" {pose} size=\"0.02\"/>");
        return;
    };
    let h = crate::mount::box_half_m();
    let joints = crate::mount::Joints::of(&mount);
    let e = joints.com;
    if mount.model == MountModel::Linear {
        // The bracket moves beside MuJoCo (crate::mount); its mass stays on the vehicle, at
        // the mass centre it rests at.
        let centre = p + f * c * f * e;
        let _ = writeln!(out, "      <site name=\"{site}\" {pose} size=\"0.02\"/>");
        let _ = writeln!(
            out,
            "      <geom type=\"box\" size=\"{} {} {}\" pos=\"{:.6} {:.6} {:.6}\" quat=\"{:.12} {:.12} {:.12} {:.12}\" mass=\"{}\"/>",
            h[0], h[1], h[2], centre.x, centre.y, centre.z, q.w, q.i, q.j, q.k, mount.mass_kg
        );
        return;
    }
    // A box of half-sizes (a, a, 0.6a) with the given mass, its centre at the mass centre
    // offset, on three slides and three hinges (crate::mount::Joints).
    let _ = writeln!(out, "      <body name=\"mount_{role}\" {pose}>");
    // MuJoCo site axes are the sensor's x, -y, -z (FRD to FLU); a resonance "along y" is
    // along the same line either way.
    for (i, axis) in ["1 0 0", "0 1 0", "0 0 1"].iter().enumerate() {
        let (k, cd) = (joints.stiffness[i], joints.damping[i]);
        let _ = writeln!(
            out,
            "        <joint name=\"mount_{role}_t{i}\" type=\"slide\" axis=\"{axis}\" stiffness=\"{k:.6}\" damping=\"{cd:.6}\"/>"
        );
    }
    for (i, axis) in ["1 0 0", "0 1 0", "0 0 1"].iter().enumerate() {
        let (kr, cr) = (joints.stiffness[3 + i], joints.damping[3 + i]);
        let _ = writeln!(
            out,
            "        <joint name=\"mount_{role}_r{i}\" type=\"hinge\" axis=\"{axis}\" stiffness=\"{kr:.9}\" damping=\"{cr:.9}\"/>"
        );
    }
    // No pos attribute without an offset, so that such models read as before.
    let at = if e == Vector3::zeros() {
        String::new()
    } else {
        format!(" pos=\"{:.6} {:.6} {:.6}\"", e.x, e.y, e.z)
    };
    let _ = writeln!(
        out,
        "        <geom type=\"box\" size=\"{} {} {}\"{at} mass=\"{}\"/>",
        h[0], h[1], h[2], mount.mass_kg
    );
    let _ = writeln!(out, "        <site name=\"{site}\" size=\"0.02\"/>");
    let _ = writeln!(out, "      </body>");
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mujoco_run::SiteImu;
    use crate::scenario::{MountSpec, OutputKind, SensorRole};

    fn bracket(com_offset_m: [f64; 3]) -> SensorSpec {
        SensorSpec {
            role: SensorRole::Lowcost,
            profile: "hguide-i300".into(),
            lever_arm_m: [0.0; 3],
            mounting_rpy_deg: [0.0; 3],
            time_offset_s: 0.0,
            bandwidth_hz: None,
            mount: Some(MountSpec {
                freq_hz: [70.0, 34.0, 44.0],
                rot_freq_hz: Some([75.0, 52.0, 28.0]),
                damping_ratio: 0.1,
                mass_kg: 0.15,
                com_offset_m,
                model: MountModel::Mujoco,
            }),
            output: OutputKind::Increments,
            unit_seed: None,
            thermal_scale: None,
            oracle: false,
        }
    }

    /// Settles the bracket on a base fixed in the world under gravity; the sensor's
    /// site-to-world attitude.
    fn settled_attitude(spec: &SensorSpec, tag: &str) -> UnitQuaternion<f64> {
        let template = format!(
            "<mujoco><option timestep=\"0.001\" gravity=\"0 0 -9.81\" integrator=\"implicitfast\"/>\
             <worldbody><body name=\"base\">{MOUNTS_MARKER}</body></worldbody>\
             <sensor>{SENSORS_MARKER}</sensor></mujoco>"
        );
        let xml = complete(&template, &[("lowcost", spec)], [0.0; 3], None).unwrap();
        let path = std::env::temp_dir().join(format!("vimu-mjcf-{}-{tag}.xml", std::process::id()));
        std::fs::write(&path, xml).unwrap();
        let imu = SiteImu::from_file(&path, "imu_lowcost", "imu_lowcost_acc", "imu_lowcost_gyro");
        std::fs::remove_file(&path).ok();
        imu.unwrap().run(&[], 4000, 4000).unwrap()[0].att
    }

    #[test]
    fn an_offset_mass_centre_tilts_the_sensor_by_the_gravity_torque_over_the_hinge_stiffness() {
        // Mass centre 1 cm ahead of the joints (FRD x = MuJoCo x): gravity's torque m g e about
        // the sensor's y axis against the pitch hinge's stiffness I_y ω², with I_y the box's
        // inertia plus m e² (parallel axes), so the pitch mode keeps its 52 Hz.
        let (m, e, a) = (0.15, 0.01, 0.03);
        let inertia = m * (a * a + (0.6 * a) * (0.6 * a)) / 3.0 + m * e * e;
        let k = inertia * (2.0 * std::f64::consts::PI * 52.0f64).powi(2);
        let expect = m * 9.81 * e / k;
        let (roll, pitch, yaw) = settled_attitude(&bracket([e, 0.0, 0.0]), "offset").euler_angles();
        assert!(
            (pitch / expect - 1.0).abs() < 1e-3,
            "pitch {pitch:e} rad, expected {expect:e}"
        );
        assert!(
            roll.abs() < 1e-9 && yaw.abs() < 1e-9,
            "roll {roll:e}, yaw {yaw:e}"
        );
        // Without the offset gravity only translates the sensor.
        let level = settled_attitude(&bracket([0.0; 3]), "level");
        assert!(level.angle() < 1e-9, "{}", level.angle());
    }

    #[test]
    fn a_linear_mount_leaves_a_rigid_site_and_its_mass_at_the_mass_centre() {
        // Sensor 1 m ahead, yawed 90° right (FRD): MuJoCo mount axes are x = -y_world, so an
        // offset 1 cm forward in the sensor's axes lies at -1 cm along MuJoCo's y.
        let mut spec = bracket([0.01, 0.0, 0.0]);
        spec.mount.as_mut().unwrap().model = MountModel::Linear;
        spec.lever_arm_m = [1.0, 0.0, 0.0];
        spec.mounting_rpy_deg = [0.0, 0.0, 90.0];
        let mut out = String::new();
        mount_xml(&mut out, "lowcost", &spec);
        assert!(!out.contains("<joint") && !out.contains("<body"), "{out}");
        let geom = out.lines().find(|l| l.contains("<geom")).unwrap();
        let pos: Vec<f64> = geom
            .split("pos=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .split(' ')
            .map(|x| x.parse().unwrap())
            .collect();
        assert_eq!(pos, vec![1.0, -0.01, 0.0], "{geom}");
        assert!(geom.contains("mass=\"0.15\""), "{geom}");
    }

    #[test]
    fn a_zero_offset_writes_the_bracket_as_before_offsets_existed() {
        // Data sets made before com_offset_m existed must come out byte-identical: no geom
        // position, and stiffnesses from the box's own inertia.
        let mut out = String::new();
        mount_xml(&mut out, "lowcost", &bracket([0.0; 3]));
        let geom = out.lines().find(|l| l.contains("<geom")).unwrap();
        assert_eq!(
            geom.trim(),
            "<geom type=\"box\" size=\"0.03 0.03 0.018\" mass=\"0.15\"/>"
        );
        let r2 = out.lines().find(|l| l.contains("mount_lowcost_r2")).unwrap();
        let kz = 0.15 * (0.03f64 * 0.03 + 0.03 * 0.03) / 3.0 * (2.0 * std::f64::consts::PI * 28.0f64).powi(2);
        assert!(r2.contains(&format!("stiffness=\"{kz:.9}\"")), "{r2}");
    }
}
