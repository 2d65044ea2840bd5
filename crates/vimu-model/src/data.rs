//! Paired training data: the low-cost IMU (condition) and the reference IMU (target) of each
//! sequence, as rates at the low-cost stamps, cut into windows and normalized.
//!
//! Where the reference stamps differ from the low-cost ones, the reference is linearly
//! interpolated onto the low-cost stamps (low-cost samples outside the reference's time span
//! are dropped); [`PairedSequence::interpolated`] says when that happened. Increment files are
//! read as mean rates over their intervals.
//!
//! Where the two IMUs sit at different places or orientations (the sequence's `meta.toml`
//! says so), the reference is moved into the low-cost IMU's axes and site first (rigid body:
//! ω rotated, f + ω̇ × Δr + ω × (ω × Δr), ω̇ from the reference gyro), so that the pair
//! differs by sensor error only and the virtual IMU keeps the low-cost file's geometry: it
//! drops into any filter configured for the raw file. With [`Geometry::AsRecorded`] (the
//! paper's literal x₀) the reference is kept as recorded, in its own axes and at its own site.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use vimu_core::RateSample;
use vimu_io::{ImuRole, Sequence};

use crate::config::Geometry;
use crate::error::{ModelError, Result};

/// Channel names in model order.
pub const AXES: [&str; 6] = ["gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"];

pub fn row(s: &RateSample) -> [f64; 6] {
    [s.gyro.x, s.gyro.y, s.gyro.z, s.accel.x, s.accel.y, s.accel.z]
}

/// One sequence as paired rows at common stamps.
#[derive(Clone, Debug, PartialEq)]
pub struct PairedSequence {
    pub name: String,
    pub times: Vec<f64>,
    pub cond: Vec<[f64; 6]>,
    pub target: Vec<[f64; 6]>,
    /// The reference was interpolated onto the low-cost stamps.
    pub interpolated: bool,
    /// The reference was moved into the low-cost IMU's axes and site.
    pub moved: bool,
    /// Median sample interval, s.
    pub dt: f64,
    /// The low-cost unit's reported temperature at `times` (°C), where its file has a
    /// `temp_c` column.
    pub temp_c: Option<Vec<f64>>,
}

/// IMU axes to vehicle axes for a meta.toml mounting (roll, pitch, yaw of the IMU axes
/// relative to the vehicle body frame), the convention of `vimu nav` and the simulator.
fn mounting(rpy_deg: [f64; 3]) -> Matrix3<f64> {
    vimu_core::Mounting::new(rpy_deg).to_vehicle()
}

fn arm_difference(to: [f64; 3], from: [f64; 3]) -> Vector3<f64> {
    Vector3::from(to) - Vector3::from(from)
}

/// Rates of a rigid-body IMU with axes `c_from` (IMU to vehicle) moved to axes `c_to` and to a
/// site `dr` away (vehicle frame): ω' = C_toᵀ C_from ω, f' = C_toᵀ (C_from f + ω̇ × dr + ω × (ω ×
/// dr)) with ω, ω̇ in vehicle axes and ω̇ from central differences of ω (one-sided at the ends).
/// Exact for a rigid body with ω the inertial angular rate, which an IMU gyro measures.
pub fn to_site(
    times: &[f64],
    rows: &[[f64; 6]],
    c_from: &Matrix3<f64>,
    c_to: &Matrix3<f64>,
    dr: Vector3<f64>,
) -> Vec<[f64; 6]> {
    let n = rows.len();
    let w: Vec<Vector3<f64>> = rows
        .iter()
        .map(|r| c_from * Vector3::new(r[0], r[1], r[2]))
        .collect();
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            let wdot = if b > a {
                (w[b] - w[a]) / (times[b] - times[a])
            } else {
                Vector3::zeros()
            };
            let f = c_from * Vector3::new(rows[k][3], rows[k][4], rows[k][5])
                + wdot.cross(&dr)
                + w[k].cross(&w[k].cross(&dr));
            let (wo, fo) = (c_to.transpose() * w[k], c_to.transpose() * f);
            [wo.x, wo.y, wo.z, fo.x, fo.y, fo.z]
        })
        .collect()
}

/// Median of successive stamp differences.
pub fn median_dt(times: &[f64]) -> f64 {
    let mut d: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    if d.is_empty() {
        return f64::NAN;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

/// Linear interpolation of `rows` at `times_src` onto `times_dst` (both increasing). Returns
/// the indices of `times_dst` inside the source span and the interpolated rows.
pub fn interpolate(times_src: &[f64], rows: &[[f64; 6]], times_dst: &[f64]) -> (Vec<usize>, Vec<[f64; 6]>) {
    let mut idx = Vec::new();
    let mut out = Vec::new();
    if times_src.is_empty() {
        return (idx, out);
    }
    let (t0, t1) = (times_src[0], times_src[times_src.len() - 1]);
    let mut j = 0;
    for (k, &t) in times_dst.iter().enumerate() {
        if t < t0 || t > t1 {
            continue;
        }
        while j + 1 < times_src.len() && times_src[j + 1] < t {
            j += 1;
        }
        let r = if j + 1 >= times_src.len() || times_src[j] == t {
            rows[j]
        } else if times_src[j + 1] == t {
            rows[j + 1]
        } else {
            let w = (t - times_src[j]) / (times_src[j + 1] - times_src[j]);
            std::array::from_fn(|c| rows[j][c] + w * (rows[j + 1][c] - rows[j][c]))
        };
        idx.push(k);
        out.push(r);
    }
    (idx, out)
}

impl PairedSequence {
    /// Reads the low-cost and the reference IMU of a sequence folder, the reference moved into
    /// the low-cost IMU's axes and site.
    pub fn load(dir: &Path) -> Result<Self> {
        Self::load_as(dir, Geometry::Lowcost)
    }

    /// Reads the low-cost and the reference IMU of a sequence folder, the reference seen from
    /// `geometry`.
    pub fn load_as(dir: &Path, geometry: Geometry) -> Result<Self> {
        let seq = Sequence::open(dir)?;
        let entry = seq
            .imu_entry(ImuRole::Lowcost)
            .ok_or_else(|| ModelError::file(dir, "the sequence has no low-cost IMU (role lowcost)"))?;
        let low_file = seq.read_imu_full(entry, &vimu_io::ValidationConfig::strict())?;
        let low_temp = low_file.temp_c;
        let low = low_file.series.to_rates();
        let refr = seq
            .read_imu(ImuRole::Reference)?
            .ok_or_else(|| ModelError::file(dir, "the sequence has no reference IMU (role reference)"))?
            .to_rates();
        let entry_geometry = |r: ImuRole| {
            seq.imu_entry(r)
                .map(|e| (e.mounting_rpy_deg, e.lever_arm_m, e.time_offset_s))
                .unwrap_or_default()
        };
        let (l_rpy, l_arm, l_off) = entry_geometry(ImuRole::Lowcost);
        let (r_rpy, r_arm, r_off) = entry_geometry(ImuRole::Reference);
        let lt: Vec<f64> = low.iter().map(|s| s.t).collect();
        // The reference's stamps on the low-cost file's time scale.
        let rt: Vec<f64> = refr.iter().map(|s| s.t + r_off - l_off).collect();
        let rrows: Vec<[f64; 6]> = refr.iter().map(row).collect();
        let same = lt.len() == rt.len() && lt.iter().zip(&rt).all(|(a, b)| (a - b).abs() <= 1e-9);
        let (times, cond, target, interpolated, temp_c) = if same {
            (lt, low.iter().map(row).collect(), rrows, false, low_temp)
        } else {
            let (idx, tgt) = interpolate(&rt, &rrows, &lt);
            let times = idx.iter().map(|&k| lt[k]).collect();
            let cond = idx.iter().map(|&k| row(&low[k])).collect();
            let temp = low_temp.map(|t| idx.iter().map(|&k| t[k]).collect());
            (times, cond, tgt, true, temp)
        };
        if times.len() < 2 {
            return Err(ModelError::file(
                dir,
                "the low-cost and reference IMUs share fewer than 2 samples in time",
            ));
        }
        let moved = geometry == Geometry::Lowcost && (l_rpy != r_rpy || l_arm != r_arm);
        let target = if moved {
            to_site(
                &times,
                &target,
                &mounting(r_rpy),
                &mounting(l_rpy),
                arm_difference(l_arm, r_arm),
            )
        } else {
            target
        };
        let dt = median_dt(&times);
        Ok(PairedSequence {
            name: seq.meta.name.clone(),
            times,
            cond,
            target,
            interpolated,
            moved,
            dt,
            temp_c,
        })
    }

    pub fn len(&self) -> usize {
        self.times.len()
    }

    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Start indices of windows of `window` with `stride` (only whole windows).
    pub fn window_starts(&self, window: usize, stride: usize) -> Vec<usize> {
        if self.len() < window {
            return Vec::new();
        }
        (0..=self.len() - window).step_by(stride).collect()
    }
}

/// Every sequence folder (one with `meta.toml`) under `dir`, sorted by name, the reference seen
/// from `geometry`.
pub fn load_folder(dir: &Path, geometry: Geometry) -> Result<Vec<PairedSequence>> {
    let list = vimu_io::sequence::list_sequences(dir)?;
    if list.is_empty() {
        return Err(ModelError::file(
            dir,
            "holds no sequence folders (sub-folders with meta.toml)",
        ));
    }
    list.iter()
        .map(|p| PairedSequence::load_as(p, geometry))
        .collect()
}

/// Per-channel normalization (z = (x − mean)/std), from the training targets; the same
/// statistics are applied to condition and target so that the low-cost-to-reference offset
/// stays visible to the network in normalized units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalization {
    pub mean: [f64; 6],
    pub std: [f64; 6],
}

impl Normalization {
    /// Statistics of the training targets (the reference IMU).
    pub fn fit(seqs: &[PairedSequence]) -> Result<Self> {
        Self::fit_rows(seqs, |s, k| s.target[k])
    }

    /// Statistics of the residual reference − low-cost (the `residual` target).
    pub fn fit_residual(seqs: &[PairedSequence]) -> Result<Self> {
        Self::fit_rows(seqs, |s, k| residual_row(&s.cond[k], &s.target[k]))
    }

    fn fit_rows(seqs: &[PairedSequence], row: impl Fn(&PairedSequence, usize) -> [f64; 6]) -> Result<Self> {
        let n: usize = seqs.iter().map(|s| s.len()).sum();
        if n < 2 {
            return Err(ModelError::Data("fewer than 2 training samples".into()));
        }
        let mut mean = [0.0; 6];
        for s in seqs {
            for k in 0..s.len() {
                let r = row(s, k);
                for c in 0..6 {
                    mean[c] += r[c];
                }
            }
        }
        mean = mean.map(|m| m / n as f64);
        let mut var = [0.0; 6];
        for s in seqs {
            for k in 0..s.len() {
                let r = row(s, k);
                for c in 0..6 {
                    var[c] += (r[c] - mean[c]).powi(2);
                }
            }
        }
        // A channel that never moves (a simulator at rest, identical sensors) would divide by
        // zero: floor the std at a tiny positive value in its own units.
        let std = var.map(|v| (v / (n - 1) as f64).sqrt().max(1e-9));
        Ok(Normalization { mean, std })
    }

    pub fn apply(&self, r: &[f64; 6]) -> [f64; 6] {
        std::array::from_fn(|c| (r[c] - self.mean[c]) / self.std[c])
    }

    pub fn invert(&self, z: &[f64; 6]) -> [f64; 6] {
        std::array::from_fn(|c| z[c] * self.std[c] + self.mean[c])
    }
}

/// reference − low-cost.
pub fn residual_row(cond: &[f64; 6], target: &[f64; 6]) -> [f64; 6] {
    std::array::from_fn(|c| target[c] - cond[c])
}

/// σ_b0 per axis: the standard deviation over training windows of the per-window mean of
/// (low-cost − reference).
pub fn sigma_b0(seqs: &[PairedSequence], window: usize, stride: usize) -> [f64; 6] {
    let mut means: Vec<[f64; 6]> = Vec::new();
    for s in seqs {
        for st in s.window_starts(window, stride) {
            let mut m = [0.0; 6];
            for k in st..st + window {
                for c in 0..6 {
                    m[c] += s.cond[k][c] - s.target[k][c];
                }
            }
            means.push(m.map(|v| v / window as f64));
        }
    }
    if means.len() < 2 {
        return [0.0; 6];
    }
    let n = means.len() as f64;
    std::array::from_fn(|c| {
        let mu = means.iter().map(|m| m[c]).sum::<f64>() / n;
        (means.iter().map(|m| (m[c] - mu).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    })
}

/// The physics terms on the training windows (physical units): [L_smooth of the true bias
/// b = low-cost − reference, L_integral of the raw low-cost gyro], Eq. (12)-(13) as in training.
pub fn physics_scale(seqs: &[PairedSequence], window: usize, dt: f64) -> [f64; 2] {
    let norm3 = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + 1e-12).sqrt();
    let (mut smooth, mut integ, mut n) = (0.0, 0.0, 0usize);
    for s in seqs {
        for st in s.window_starts(window, window) {
            let b: Vec<[f64; 6]> = (st..st + window)
                .map(|k| residual_row(&s.target[k], &s.cond[k]))
                .collect();
            let mut sm = 0.0;
            for k in 0..window - 1 {
                let d: [f64; 6] = std::array::from_fn(|c| b[k + 1][c] - b[k][c]);
                sm += norm3([d[0], d[1], d[2]]) + norm3([d[3], d[4], d[5]]);
            }
            let mut cum = [0.0; 3];
            let mut it = 0.0;
            for r in &b {
                for c in 0..3 {
                    cum[c] += r[c] * dt;
                }
                it += norm3(cum);
            }
            smooth += sm / (window - 1) as f64;
            integ += it / window as f64;
            n += 1;
        }
    }
    if n == 0 {
        return [1.0, 1.0];
    }
    [smooth / n as f64, integ / n as f64].map(|v| if v > 0.0 { v } else { 1.0 })
}

/// RMS of (low-cost − reference) per axis in the units of `norm`: the condition's noise level
/// relative to the scale of x₀, used by the `allan_scaled` schedule when no profile is given.
pub fn noise_levels(seqs: &[PairedSequence], norm: &Normalization) -> [f64; 6] {
    let mut s2 = [0.0; 6];
    let mut n = 0usize;
    for s in seqs {
        for (a, b) in s.cond.iter().zip(&s.target) {
            for c in 0..6 {
                s2[c] += ((a[c] - b[c]) / norm.std[c]).powi(2);
            }
            n += 1;
        }
    }
    s2.map(|v| (v / n.max(1) as f64).sqrt().max(1e-12))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_exact_on_lines_and_drops_outside_samples() {
        let ts: Vec<f64> = (0..11).map(|k| k as f64 * 0.1).collect();
        let rows: Vec<[f64; 6]> = ts
            .iter()
            .map(|&t| [t, 2.0 * t, -t, 1.0, t + 3.0, 0.5 * t])
            .collect();
        let dst: Vec<f64> = (0..30).map(|k| -0.05 + k as f64 * 0.04).collect();
        let (idx, out) = interpolate(&ts, &rows, &dst);
        for (&k, r) in idx.iter().zip(&out) {
            let t = dst[k];
            assert!((0.0..=1.0).contains(&t));
            assert!((r[1] - 2.0 * t).abs() < 1e-12 && (r[4] - t - 3.0).abs() < 1e-12);
        }
        assert_eq!(
            idx.len(),
            dst.iter().filter(|&&t| (0.0..=1.0).contains(&t)).count()
        );
    }

    #[test]
    fn sigma_b0_recovers_a_known_offset_spread() {
        // Windows whose low-cost - reference difference is a constant c_w per window of 10:
        // σ_b0 is the sample std of the c_w.
        let offsets = [0.3, -0.1, 0.5, 0.0];
        let mut cond = Vec::new();
        let mut target = Vec::new();
        for o in offsets {
            for k in 0..10 {
                let x = (k as f64).sin();
                target.push([x; 6]);
                cond.push([x + o; 6]);
            }
        }
        let s = PairedSequence {
            name: "t".into(),
            times: (0..40).map(|k| k as f64).collect(),
            cond,
            target,
            interpolated: false,
            moved: false,
            dt: 1.0,
            temp_c: None,
        };
        let got = sigma_b0(&[s], 10, 10);
        let mu = offsets.iter().sum::<f64>() / 4.0;
        let want = (offsets.iter().map(|o| (o - mu).powi(2)).sum::<f64>() / 3.0).sqrt();
        assert!((got[0] - want).abs() < 1e-12, "{got:?} vs {want}");
    }

    #[test]
    fn moving_a_rigid_body_imu_adds_the_lever_arm_terms_and_rotates_the_axes() {
        // Spin-up about the vehicle z axis, ω = (0, 0, a t), seen by an IMU whose axes are the
        // vehicle's, moved 1 m forward into an IMU yawed by 90 deg (its x axis = vehicle y).
        // At the new site f_v = f + ω̇ × r + ω × (ω × r) = f + (0, a, 0) + (−ω², 0, 0).
        let a = 0.7;
        let times: Vec<f64> = (0..50).map(|k| k as f64 * 0.01).collect();
        let rows: Vec<[f64; 6]> = times.iter().map(|&t| [0.0, 0.0, a * t, 0.1, 0.2, -9.8]).collect();
        let c_to = mounting([0.0, 0.0, 90.0]);
        let out = to_site(
            &times,
            &rows,
            &Matrix3::identity(),
            &c_to,
            Vector3::new(1.0, 0.0, 0.0),
        );
        for (k, o) in out.iter().enumerate() {
            let w = a * times[k];
            let f_v = Vector3::new(0.1 - w * w, 0.2 + a, -9.8);
            // Vehicle to the yawed IMU: x' = y_v, y' = −x_v.
            let want = [0.0, 0.0, w, f_v.y, -f_v.x, f_v.z];
            for c in 0..6 {
                assert!(
                    (o[c] - want[c]).abs() < 1e-12,
                    "k {k} c {c}: {} vs {}",
                    o[c],
                    want[c]
                );
            }
        }
    }

    #[test]
    fn the_as_recorded_target_is_the_reference_file_and_the_default_moves_it() {
        // The spin-up above as a sequence folder: the reference IMU at the vehicle axes and
        // site, the low-cost IMU yawed by 90 deg and 1 m ahead.
        use vimu_core::{ImuSeries, RateSample};
        use vimu_io::sequence::{Generator, ImuEntry, SequenceMeta};
        let dir = std::env::temp_dir().join(format!("vimu-geometry-{}", std::process::id()));
        let a = 0.7;
        let samples = |f: &dyn Fn(f64) -> ([f64; 3], [f64; 3])| -> Vec<RateSample> {
            (0..50)
                .map(|k| {
                    let t = k as f64 * 0.01;
                    let (g, acc) = f(t);
                    RateSample {
                        t,
                        gyro: Vector3::from(g),
                        accel: Vector3::from(acc),
                    }
                })
                .collect()
        };
        let refr = samples(&|t| ([0.0, 0.0, a * t], [0.1, 0.2, -9.8]));
        let low = samples(&|t| ([0.0, 0.0, a * t], [0.2, -0.1, -9.8]));
        let mut meta = SequenceMeta::new(
            "spin",
            Generator::Program {
                program: "test".into(),
                version: "0".into(),
            },
            100.0,
        );
        let mut le = ImuEntry::new("low.csv", ImuRole::Lowcost);
        le.mounting_rpy_deg = [0.0, 0.0, 90.0];
        le.lever_arm_m = [1.0, 0.0, 0.0];
        meta.imu = vec![le, ImuEntry::new("ref.csv", ImuRole::Reference)];
        std::fs::create_dir_all(&dir).unwrap();
        vimu_io::write_imu(dir.join("low.csv"), &ImuSeries::Rates(low)).unwrap();
        vimu_io::write_imu(dir.join("ref.csv"), &ImuSeries::Rates(refr)).unwrap();
        Sequence::write_meta(&dir, &meta).unwrap();
        let file: Vec<[f64; 6]> = vimu_io::read_imu(dir.join("ref.csv"))
            .unwrap()
            .to_rates()
            .iter()
            .map(row)
            .collect();
        let literal = PairedSequence::load_as(&dir, Geometry::AsRecorded).unwrap();
        assert!(!literal.moved);
        assert_eq!(
            literal.target, file,
            "the paper's x0 is the reference file itself"
        );
        let moved = PairedSequence::load(&dir).unwrap();
        assert!(moved.moved);
        for (k, o) in moved.target.iter().enumerate() {
            let w = a * moved.times[k];
            // Vehicle to the yawed IMU: x' = y_v, y' = -x_v, with the lever-arm terms.
            let want = [0.0, 0.0, w, 0.2 + a, -(0.1 - w * w), -9.8];
            for c in 0..6 {
                assert!(
                    (o[c] - want[c]).abs() < 1e-9,
                    "k {k} c {c}: {} vs {}",
                    o[c],
                    want[c]
                );
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn normalization_round_trips() {
        let n = Normalization {
            mean: [1.0, -2.0, 0.0, 9.8, 0.1, 3.0],
            std: [0.1, 2.0, 1.0, 0.5, 3.0, 1e-3],
        };
        let r = [0.3, 4.0, -1.0, 9.0, 2.0, 3.001];
        let back = n.invert(&n.apply(&r));
        for c in 0..6 {
            assert!((back[c] - r[c]).abs() < 1e-12);
        }
    }
}
