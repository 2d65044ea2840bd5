//! A navigation solution at the IMU rate, and its CSV file (`solution.csv`).
//!
//! Columns (SI except the named units): `t_s,lat_deg,lon_deg,h_m,vel_n_m_s,vel_e_m_s,
//! vel_d_m_s,roll_deg,pitch_deg,yaw_deg` (the `truth.csv` layout), then the standard deviations
//! `std_n_m,std_e_m,std_d_m,std_vn_m_s,std_ve_m_s,std_vd_m_s,std_roll_deg,std_pitch_deg,
//! std_yaw_deg` (empty for a pure INS run, which has no covariance).

use std::io::Write;
use std::path::Path;

use nalgebra::{Matrix3, SMatrix, UnitQuaternion, Vector3};
use vimu_core::{Euler, Geodetic, NavState};

use crate::NavError;

pub const SOLUTION_HEADER: &str = "t_s,lat_deg,lon_deg,h_m,vel_n_m_s,vel_e_m_s,vel_d_m_s,roll_deg,pitch_deg,yaw_deg,std_n_m,std_e_m,std_d_m,std_vn_m_s,std_ve_m_s,std_vd_m_s,std_roll_deg,std_pitch_deg,std_yaw_deg";

/// Standard deviations of one solution sample, SI (attitude in rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleStd {
    pub pos_ned: Vector3<f64>,
    pub vel_ned: Vector3<f64>,
    /// Roll, pitch, yaw.
    pub rpy: Vector3<f64>,
}

impl SampleStd {
    /// The deviations from a covariance of the EKF's error state `[δr, δv, φ]` (NED, `φ` with
    /// `C = exp(φ×) Ĉ`) at attitude `att`; both solvers' columns come from here, so they mean
    /// the same. Roll and pitch are the components of `φ` in the heading frame (`φ` turned by
    /// the yaw), yaw its down component. That is the Euler-angle Jacobian at zero pitch; at
    /// pitch θ the exact first-order errors are δroll = φ_x / cos θ and δyaw = φ_z + tan θ φ_x
    /// (heading-frame φ), so the columns understate roll by 1 - cos θ (0.1 % at 3 deg) and
    /// leave out tan θ (5 % at 3 deg) of the roll error in yaw.
    pub fn from_covariance(p: &SMatrix<f64, 9, 9>, att: &UnitQuaternion<f64>) -> SampleStd {
        let d = |i: usize| {
            Vector3::new(p[(i, i)], p[(i + 1, i + 1)], p[(i + 2, i + 2)]).map(|x| x.max(0.0).sqrt())
        };
        let yaw = Euler::from_quat(att).yaw;
        let (s, c) = yaw.sin_cos();
        let r = Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0);
        let p_att: Matrix3<f64> = p.fixed_view::<3, 3>(6, 6).into_owned();
        let q = r * p_att * r.transpose();
        SampleStd {
            pos_ned: d(0),
            vel_ned: d(3),
            rpy: Vector3::new(q[(0, 0)], q[(1, 1)], q[(2, 2)]).map(|x| x.max(0.0).sqrt()),
        }
    }
}

/// One output sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavSample {
    pub t: f64,
    pub pos: Geodetic,
    pub vel_ned: Vector3<f64>,
    pub att: UnitQuaternion<f64>,
    pub std: Option<SampleStd>,
}

impl NavSample {
    pub fn from_state(s: &NavState, std: Option<SampleStd>) -> Self {
        NavSample {
            t: s.t,
            pos: s.pos,
            vel_ned: s.vel_ned,
            att: s.att,
            std,
        }
    }

    pub fn state(&self) -> NavState {
        NavState {
            t: self.t,
            pos: self.pos,
            vel_ned: self.vel_ned,
            att: self.att,
        }
    }
}

/// Writes `solution.csv` through a temporary file and a rename, so an interrupted run never
/// leaves a truncated solution behind.
pub fn write_solution(path: &Path, samples: &[NavSample]) -> Result<(), NavError> {
    let mut w = SolutionWriter::create(path)?;
    for s in samples {
        w.push(s)?;
    }
    w.commit()
}

/// `solution.csv` written a sample at a time, renamed into place by [`SolutionWriter::commit`]
/// (an interrupted run leaves no truncated solution).
pub struct SolutionWriter {
    path: std::path::PathBuf,
    w: vimu_io::text::AtomicFile,
}

impl SolutionWriter {
    pub fn create(path: &Path) -> Result<Self, NavError> {
        let mut w = SolutionWriter {
            path: path.to_path_buf(),
            w: vimu_io::text::AtomicFile::create(path).map_err(|e| NavError::Io {
                path: path.to_path_buf(),
                what: e.to_string(),
            })?,
        };
        writeln!(w.w, "{SOLUTION_HEADER}").map_err(|e| w.io(e))?;
        Ok(w)
    }

    fn io(&self, e: impl ToString) -> NavError {
        NavError::Io {
            path: self.path.clone(),
            what: e.to_string(),
        }
    }

    pub fn push(&mut self, s: &NavSample) -> Result<(), NavError> {
        let e = Euler::from_quat(&s.att);
        let w = &mut self.w;
        let r = write!(
            w,
            "{:.4},{:.10},{:.10},{:.4},{:.5},{:.5},{:.5},{:.6},{:.6},{:.6}",
            s.t,
            s.pos.lat.to_degrees(),
            s.pos.lon.to_degrees(),
            s.pos.h,
            s.vel_ned.x,
            s.vel_ned.y,
            s.vel_ned.z,
            e.roll.to_degrees(),
            e.pitch.to_degrees(),
            e.yaw.to_degrees()
        )
        .and_then(|_| match &s.std {
            Some(d) => {
                let a = d.rpy.map(f64::to_degrees);
                writeln!(
                    w,
                    ",{:.5},{:.5},{:.5},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
                    d.pos_ned.x,
                    d.pos_ned.y,
                    d.pos_ned.z,
                    d.vel_ned.x,
                    d.vel_ned.y,
                    d.vel_ned.z,
                    a.x,
                    a.y,
                    a.z
                )
            }
            None => writeln!(w, ",,,,,,,,,"),
        });
        r.map_err(|e| self.io(e))
    }

    /// Renames the finished file into place.
    pub fn commit(self) -> Result<(), NavError> {
        let path = self.path.clone();
        self.w.commit().map(|_| ()).map_err(|e| NavError::Io {
            path,
            what: e.to_string(),
        })
    }
}

/// Reads a `solution.csv` (or any file whose first ten columns are the `truth.csv` layout).
pub fn read_solution(path: &Path) -> Result<Vec<NavSample>, NavError> {
    let text = std::fs::read_to_string(path).map_err(|e| NavError::Io {
        path: path.to_path_buf(),
        what: e.to_string(),
    })?;
    let bad = |line: usize, what: String| NavError::Parse {
        path: path.to_path_buf(),
        line,
        what,
    };
    let mut out: Vec<NavSample> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') || (i == 0 && l.starts_with("t_s")) {
            continue;
        }
        let f: Vec<&str> = l.split(',').collect();
        if f.len() < 10 {
            return Err(bad(i + 1, format!("{} fields, need at least 10", f.len())));
        }
        let num = |k: usize| -> Result<Option<f64>, NavError> {
            match f.get(k).map(|s| s.trim()) {
                None | Some("") => Ok(None),
                Some(s) => s
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .map(Some)
                    .ok_or_else(|| bad(i + 1, format!("field {} {s:?} is not a finite number", k + 1))),
            }
        };
        let mut v = [0.0; 10];
        for (k, x) in v.iter_mut().enumerate() {
            *x = num(k)?.ok_or_else(|| bad(i + 1, format!("field {} is empty", k + 1)))?;
        }
        let mut sd = [0.0; 9];
        let mut has_std = f.len() >= 19;
        for (k, x) in sd.iter_mut().enumerate() {
            match num(10 + k)? {
                Some(s) => *x = s,
                None => has_std = false,
            }
        }
        if let Some(p) = out.last()
            && v[0] <= p.t
        {
            return Err(bad(
                i + 1,
                format!("time {} s does not increase on {} s", v[0], p.t),
            ));
        }
        out.push(NavSample {
            t: v[0],
            pos: Geodetic::from_degrees(v[1], v[2], v[3]),
            vel_ned: Vector3::new(v[4], v[5], v[6]),
            att: Euler::from_degrees(v[7], v[8], v[9]).to_quat(),
            std: has_std.then(|| SampleStd {
                pos_ned: Vector3::new(sd[0], sd[1], sd[2]),
                vel_ned: Vector3::new(sd[3], sd[4], sd[5]),
                rpy: Vector3::new(sd[6], sd[7], sd[8]).map(f64::to_radians),
            }),
        });
    }
    if out.is_empty() {
        return Err(NavError::Parse {
            path: path.to_path_buf(),
            line: 0,
            what: "no samples".into(),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solution_file_round_trips_to_its_printed_precision() {
        let dir = std::env::temp_dir().join(format!("vimu-nav-sol-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("solution.csv");
        let s = NavSample {
            t: 12.345,
            pos: Geodetic::from_degrees(30.1, 114.2, 25.5),
            vel_ned: Vector3::new(1.0, -2.0, 0.1),
            att: Euler::from_degrees(1.0, -2.0, 170.0).to_quat(),
            std: Some(SampleStd {
                pos_ned: Vector3::new(0.1, 0.2, 0.3),
                vel_ned: Vector3::new(0.01, 0.02, 0.03),
                rpy: Vector3::new(0.001, 0.002, 0.003),
            }),
        };
        let mut s2 = s;
        s2.t = 13.0;
        s2.std = None;
        write_solution(&p, &[s, s2]).unwrap();
        let back = read_solution(&p).unwrap();
        assert_eq!(back.len(), 2);
        assert!(back[0].att.angle_to(&s.att) < 1e-7);
        assert!((back[0].pos.lat - s.pos.lat).abs() < 1e-11);
        assert!((back[0].std.unwrap().rpy.z - 0.003).abs() < 1e-8);
        assert!(back[1].std.is_none());
        std::fs::write(&p, "t_s,x\n1,2,3\n").unwrap();
        assert!(matches!(read_solution(&p), Err(NavError::Parse { line: 2, .. })));
        std::fs::remove_dir_all(&dir).ok();
    }
}
