//! How an IMU (or a LiDAR) sits in the vehicle frame, as every file of vimu writes it.
//!
//! A mounting is the sensor's attitude in the vehicle frame (forward-right-down): roll, pitch
//! and yaw (ZYX, degrees) that turn the vehicle axes onto the sensor axes, so that
//! `C(r, p, y)` takes sensor-axis vectors into the vehicle frame. It can be written as one
//! `[r, p, y]`, a preset name ([`PRESETS`]), or a chain of them applied to sensor vectors in
//! order (`C = C(last) ... C(first)`: a coarse orientation, then a calibrated residual). The
//! same forms are read in `meta.toml`, scenario files and `vimu nav --config` files.

use serde::{Deserialize, Deserializer};
use vimu_core::{Euler, Mounting};

/// The named mountings of a level sensor on a forward-right-down vehicle frame.
pub const PRESETS: [(&str, [f64; 3]); 3] = [
    ("forward-right-down", [0.0, 0.0, 0.0]),
    ("right-forward-up", [180.0, 0.0, 90.0]),
    ("forward-left-up", [180.0, 0.0, 0.0]),
];

#[derive(Deserialize)]
#[serde(untagged)]
enum Step {
    Angles([f64; 3]),
    Preset(String),
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Written {
    One(Step),
    Chain(Vec<Step>),
}

fn names() -> String {
    PRESETS.map(|p| p.0).join(", ")
}

/// A mounting field in any of its forms, as the chain of rotations it lists.
pub fn chain<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<[f64; 3]>, D::Error> {
    use serde::de::Error;
    let step = |s: Step| match s {
        Step::Angles(a) if a.iter().all(|x| x.is_finite()) => Ok(a),
        Step::Angles(a) => Err(D::Error::custom(format!("mounting {a:?}: angles must be finite"))),
        Step::Preset(n) => PRESETS
            .iter()
            .find(|p| p.0 == n)
            .map(|p| p.1)
            .ok_or_else(|| D::Error::custom(format!("mounting {n:?}: the presets are {}", names()))),
    };
    match Written::deserialize(d) {
        Ok(Written::One(s)) => Ok(vec![step(s)?]),
        Ok(Written::Chain(c)) if !c.is_empty() => c.into_iter().map(step).collect(),
        _ => Err(D::Error::custom(format!(
            "mounting_rpy_deg: give one [roll, pitch, yaw] in degrees, a preset ({}), or a chain of them",
            names()
        ))),
    }
}

/// A mounting field in any of its forms, folded into the one `[r, p, y]` it amounts to (a
/// single rotation is kept as written, to the bit).
pub fn rpy_deg<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    chain(d).map(|c| fold(&c))
}

/// The rotation from the sensor's axes to the vehicle frame of a chain applied to sensor
/// vectors in order: `C = C(last) ... C(first)`, each `C` the ZYX DCM of its angles.
pub fn dcm(chain: &[[f64; 3]]) -> nalgebra::Matrix3<f64> {
    chain.iter().fold(nalgebra::Matrix3::identity(), |acc, r| {
        Mounting::new(*r).to_vehicle() * acc
    })
}

/// The single rotation of a chain: `C(result) = C(last) ... C(first)`.
pub fn fold(chain: &[[f64; 3]]) -> [f64; 3] {
    if let [one] = chain {
        return *one;
    }
    let e = Euler::from_dcm(&dcm(chain));
    [e.roll.to_degrees(), e.pitch.to_degrees(), e.yaw.to_degrees()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize)]
    struct T {
        #[serde(deserialize_with = "rpy_deg")]
        m: [f64; 3],
    }

    fn read(v: &str) -> Result<[f64; 3], String> {
        toml::from_str::<T>(&format!("m = {v}"))
            .map(|t| t.m)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn every_form_reads_and_a_chain_folds_into_its_product() {
        assert_eq!(read("[0.6, -0.9, 1.4]").unwrap(), [0.6, -0.9, 1.4]);
        assert_eq!(read("\"right-forward-up\"").unwrap(), [180.0, 0.0, 90.0]);
        // The car drive's chain, folded, turns vectors as the chain does.
        let chain = [[180.0, 0.0, 180.0], [0.0, -6.79, 5.35]];
        let f = read("[[180.0, 0.0, 180.0], [0.0, -6.79, 5.35]]").unwrap();
        let c = |r: [f64; 3]| Euler::from_degrees(r[0], r[1], r[2]).to_dcm();
        assert!((c(f) - c(chain[1]) * c(chain[0])).abs().max() < 1e-14);
        let e = read("\"up-forward-left\"").unwrap_err();
        assert!(e.contains("forward-left-up") && e.contains("line 1"), "{e}");
        assert!(read("[1.0, 2.0]").unwrap_err().contains("a chain of them"));
    }

    #[test]
    fn meta_toml_imu_entries_take_every_form() {
        let e: crate::ImuEntry =
            toml::from_str("file = \"imu.csv\"\nrole = \"lowcost\"\nmounting_rpy_deg = [\"right-forward-up\", [0.0, 0.0, 0.0]]\n")
                .unwrap();
        let r = e.mounting_rpy_deg;
        let c = Euler::from_degrees(r[0], r[1], r[2]).to_dcm();
        // Right-forward-up: the IMU's y axis is the vehicle's forward axis.
        assert!(
            (c * nalgebra::Vector3::y() - nalgebra::Vector3::x()).norm() < 1e-12,
            "{r:?}"
        );
    }
}
