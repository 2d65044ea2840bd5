#![allow(dead_code)]
//! Test helpers: a temporary folder removed on drop, sample makers.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Vector3;
use vimu_core::{IncrementSample, RateSample};

pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        static N: AtomicUsize = AtomicUsize::new(0);
        let p = std::env::temp_dir().join(format!(
            "vimu-io-test-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::SeqCst)
        ));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
    pub fn path(&self) -> &Path {
        &self.0
    }
    pub fn join(&self, f: &str) -> PathBuf {
        self.0.join(f)
    }
    pub fn write(&self, f: &str, text: &str) -> PathBuf {
        let p = self.join(f);
        std::fs::write(&p, text).unwrap();
        p
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A 200 Hz moving-vehicle-like rate series with full-precision values.
pub fn rates(n: usize) -> Vec<RateSample> {
    (0..n)
        .map(|k| {
            let t = 100.0 + k as f64 * 0.005;
            RateSample {
                t,
                gyro: Vector3::new(
                    0.01 * (t * 0.7).sin(),
                    -0.02 * (t * 1.3).cos(),
                    0.3 * (t * 0.1).sin(),
                ),
                accel: Vector3::new(
                    0.5 * (t * 2.1).sin(),
                    0.2 * (t * 0.9).cos(),
                    -9.80665 + 0.1 * (t * 5.0).sin(),
                ),
            }
        })
        .collect()
}

pub fn increments(n: usize) -> Vec<IncrementSample> {
    let r = rates(n + 1);
    (1..=n).map(|k| r[k].to_increment(r[k].t - r[k - 1].t)).collect()
}

pub fn bits(v: &Vector3<f64>) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

pub fn same_rates(a: &[RateSample], b: &[RateSample]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.t.to_bits(), y.t.to_bits());
        assert_eq!(bits(&x.gyro), bits(&y.gyro));
        assert_eq!(bits(&x.accel), bits(&y.accel));
    }
}

pub fn same_increments(a: &[IncrementSample], b: &[IncrementSample]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.t.to_bits(), y.t.to_bits());
        assert_eq!(x.dt.to_bits(), y.dt.to_bits());
        assert_eq!(bits(&x.dtheta), bits(&y.dtheta));
        assert_eq!(bits(&x.dvel), bits(&y.dvel));
    }
}

/// Units in the last place between two f64 of one sign.
pub fn ulps(a: f64, b: f64) -> u64 {
    (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
}

pub fn real_data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/real")
        .join(rel)
}

/// Sets each interval to the stamp difference (the first to the second's), as formats
/// without an interval column (KF-GINS, IMR) reconstruct them.
pub fn stamp_intervals(inc: &mut [IncrementSample]) {
    for k in (1..inc.len()).rev() {
        inc[k].dt = inc[k].t - inc[k - 1].t;
    }
    if inc.len() > 1 {
        inc[0].dt = inc[1].dt;
    }
}
