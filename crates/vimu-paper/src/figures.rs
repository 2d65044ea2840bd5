//! The paper's figures from a run's files: IMU traces (Fig. 3), ENU and attitude errors over
//! time (Fig. 4), trajectories (Fig. 5), error CDFs (Fig. 6) and Allan curves of raw, virtual
//! and reference data. Each is written as PNG and SVG.

use std::path::{Path, PathBuf};

use vimu_allan::{AllanOptions, allan_deviation};
use vimu_core::earth::enu_offset;
use vimu_core::{Geodetic, RateSample};
use vimu_io::TruthSample;
use vimu_nav::ErrorSeries;
use vimu_nav::solution::NavSample;
use vimu_report::{Figure, Panel, Series, cdf};

use crate::PaperError;

pub const CHANNELS: [&str; 6] = ["acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"];

fn channel(s: &RateSample, c: usize) -> f64 {
    if c < 3 { s.accel[c] } else { s.gyro[c - 3] }
}

fn unit(c: usize) -> &'static str {
    if c < 3 { "m/s^2" } else { "rad/s" }
}

/// Named IMU streams, raw (low-cost) first, then reference, then virtual, by the palette.
pub type Streams<'a> = [(&'a str, &'a [RateSample])];

/// Fig. 3: the six channels of each stream over `[t0, t0 + span]`.
pub fn imu_traces(
    out: &Path,
    streams: &Streams,
    t0: f64,
    span: f64,
) -> Result<(PathBuf, PathBuf), PaperError> {
    let panels = (0..6)
        .map(|c| {
            let mut p = Panel::new(CHANNELS[c], "t [s]", unit(c));
            for (name, data) in streams {
                let pts = data
                    .iter()
                    .filter(|s| s.t >= t0 && s.t <= t0 + span)
                    .map(|s| (s.t - t0, channel(s, c)));
                p = p.with(Series::line(*name, pts.collect()));
            }
            p
        })
        .collect();
    Ok(Figure::grid(panels, 3).save(&out.join("fig3_imu_traces"))?)
}

/// Allan deviation of every channel of every stream (overlapping, octave grid).
pub fn allan_curves(out: &Path, streams: &Streams, rate_hz: f64) -> Result<(PathBuf, PathBuf), PaperError> {
    let mut panels = Vec::new();
    for (c, name_c) in CHANNELS.iter().enumerate() {
        let mut p = Panel::new(*name_c, "tau [s]", format!("Allan deviation [{}]", unit(c))).log_log();
        for (name, data) in streams {
            let y: Vec<f64> = data.iter().map(|s| channel(s, c)).collect();
            let curve = allan_deviation(&y, rate_hz, &AllanOptions::default())?;
            p = p.with(
                Series::line(*name, curve.taus().into_iter().zip(curve.adevs()).collect()).with_markers(),
            );
        }
        panels.push(p);
    }
    Ok(Figure::grid(panels, 3).save(&out.join("allan_curves"))?)
}

const ERR_AXES: [(&str, &str); 6] = [
    ("E", "m"),
    ("N", "m"),
    ("U", "m"),
    ("yaw", "deg"),
    ("pitch", "deg"),
    ("roll", "deg"),
];

/// Fig. 4: E, N, U and yaw, pitch, roll errors over time, one series per solution.
pub fn error_series(out: &Path, runs: &[(String, ErrorSeries)]) -> Result<(PathBuf, PathBuf), PaperError> {
    let t0 = runs
        .iter()
        .filter_map(|(_, e)| e.t.first().copied())
        .fold(f64::INFINITY, f64::min);
    let panels = (0..6)
        .map(|a| {
            let mut p = Panel::new(format!("{} error", ERR_AXES[a].0), "t [s]", ERR_AXES[a].1);
            for (name, e) in runs {
                p = p.with(Series::line(
                    name,
                    e.t.iter().zip(&e.err).map(|(t, v)| (t - t0, v[a])).collect(),
                ));
            }
            p
        })
        .collect();
    Ok(Figure::grid(panels, 3).save(&out.join("fig4_errors"))?)
}

/// Fig. 5: the truth and each solution as east/north offsets from the truth's start.
pub fn trajectories(
    out: &Path,
    truth: &[TruthSample],
    runs: &[(String, Vec<NavSample>)],
) -> Result<(PathBuf, PathBuf), PaperError> {
    let first = truth
        .first()
        .ok_or_else(|| PaperError::Format("truth is empty".into()))?;
    let origin = Geodetic::new(first.lat, first.lon, first.h);
    let en = |p: &Geodetic| {
        let d = enu_offset(&origin, p);
        (d.x, d.y)
    };
    let mut panel = Panel::new("trajectories", "east [m]", "north [m]").with(Series::line(
        "truth",
        truth
            .iter()
            .map(|s| en(&Geodetic::new(s.lat, s.lon, s.h)))
            .collect(),
    ));
    for (name, sol) in runs {
        // Every 10th sample is plenty for a line at figure resolution.
        panel = panel.with(Series::line(
            name,
            sol.iter().step_by(10).map(|s| en(&s.pos)).collect(),
        ));
    }
    Ok(Figure::single(panel).save(&out.join("fig5_trajectories"))?)
}

/// Fig. 6: CDFs of the horizontal, vertical and yaw errors of each solution.
pub fn error_cdfs(out: &Path, runs: &[(String, ErrorSeries)]) -> Result<(PathBuf, PathBuf), PaperError> {
    let mut horiz = Panel::new("horizontal position error", "error [m]", "CDF");
    let mut vert = Panel::new("vertical position error", "|error| [m]", "CDF");
    let mut yaw = Panel::new("yaw error", "|error| [deg]", "CDF");
    for (name, e) in runs {
        let h: Vec<f64> = e.err.iter().map(|v| v[0].hypot(v[1])).collect();
        let u: Vec<f64> = e.err.iter().map(|v| v[2].abs()).collect();
        let y: Vec<f64> = e.err.iter().map(|v| v[3].abs()).collect();
        horiz = horiz.with(Series::line(name, cdf(&h)));
        vert = vert.with(Series::line(name, cdf(&u)));
        yaw = yaw.with(Series::line(name, cdf(&y)));
    }
    Ok(Figure::grid(vec![horiz, vert, yaw], 3).save(&out.join("fig6_cdfs"))?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn every_figure_is_written_from_small_inputs() {
        let dir = std::env::temp_dir().join(format!("vimu-paper-fig-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let imu: Vec<RateSample> = (0..4000)
            .map(|k| {
                let t = k as f64 / 200.0;
                RateSample {
                    t,
                    gyro: Vector3::new(0.01 * t.sin(), 0.0, 1e-3),
                    accel: Vector3::new(0.1, 0.0, -9.8),
                }
            })
            .collect();
        let streams: Vec<(&str, &[RateSample])> = vec![("raw", &imu), ("reference", &imu)];
        for (png, svg) in [
            imu_traces(&dir, &streams, 1.0, 0.2).unwrap(),
            allan_curves(&dir, &streams, 200.0).unwrap(),
        ] {
            assert!(png.exists() && svg.exists());
        }
        let errs = ErrorSeries {
            t: vec![0.0, 1.0, 2.0],
            err: vec![[0.1, 0.2, 0.3, 0.01, 0.02, 0.03]; 3],
        };
        let runs = vec![("a".to_string(), errs)];
        assert!(error_series(&dir, &runs).unwrap().0.exists());
        assert!(error_cdfs(&dir, &runs).unwrap().1.exists());
        let truth: Vec<TruthSample> = (0..10)
            .map(|k| TruthSample {
                t: k as f64,
                lat: 0.5 + 1e-6 * k as f64,
                lon: 2.0,
                h: 10.0,
                vel_ned: Vector3::zeros(),
                roll: 0.0,
                pitch: 0.0,
                yaw: 0.0,
            })
            .collect();
        assert!(trajectories(&dir, &truth, &[]).unwrap().0.exists());
        assert!(trajectories(&dir, &[], &[]).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
