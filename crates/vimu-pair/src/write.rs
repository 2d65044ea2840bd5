//! The pair as a sequence folder, with its report and figure.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use vimu_core::{Euler, Mounting, RateSample};
use vimu_io::convert::read_any;
use vimu_io::formats::{read_kfgins_gnss, read_rtklib_pos, read_wid_mru_gnss};
use vimu_io::sequence::{Generator, ImuEntry, ImuKind, ImuRole, ImuWriter, Sequence, SequenceMeta};
use vimu_io::{GnssEntry, GnssFix, GnssStatus, GnssWriter, ValidationConfig, ValidationReport};
use vimu_report::{Figure, Panel, Series};

use crate::config::{GnssClock, GnssSource, ImuSource, PairConfig};
use crate::error::PairError;
use crate::estimate::{Alignment, align, filter_reference};
use crate::signal::{Cubic, Filtered, Stream};

/// What [`build`] made.
#[derive(Clone, Debug, Serialize)]
pub struct PairSummary {
    pub name: String,
    pub alignment: Alignment,
    /// Samples written (each file holds this many, on the low-cost stamps).
    pub samples: usize,
    pub gnss_fixes: usize,
    pub lowcost_rate_hz: f64,
    pub reference_rate_hz: f64,
    /// The reference's rate measured on the low-cost clock, Hz.
    pub reference_rate_on_lowcost_clock_hz: f64,
    pub lowcost_mounting_rpy_deg: [f64; 3],
    pub lowcost_lever_arm_m: [f64; 3],
    #[serde(skip)]
    pub folder: PathBuf,
}

fn read_stream(src: &ImuSource, table: &str) -> Result<(Stream, ValidationReport), PairError> {
    let format = src.imu_format(table).map_err(PairError::Input)?;
    let (series, report) = read_any(&src.file, &format, &ValidationConfig::strict())?;
    Ok((Stream::from_series(&series), report))
}

/// Builds the pair of `config` into the sequence folder `out`. Files are written atomically
/// and `meta.toml` last, so an interrupted run leaves no folder that reads as a sequence.
pub fn build(config: &PairConfig, out: &Path) -> Result<PairSummary, PairError> {
    let (lowcost, _) = read_stream(&config.lowcost, "lowcost")?;
    let (reference, _) = read_stream(&config.reference.imu(), "reference")?;
    let filtered = filter_reference(&lowcost, &reference);
    let al = align(&lowcost, &filtered, &config.align)?;
    std::fs::create_dir_all(out).map_err(|e| PairError::Input(format!("{}: {e}", out.display())))?;

    let n = write_imus(&lowcost, &filtered, &al, out)?;
    let gnss = match &config.gnss {
        Some(g) => Some(write_gnss(g, &al, n.1, out)?),
        None => None,
    };
    let c_vr = Mounting::new(config.reference.mounting_rpy_deg).to_vehicle();
    let c_vl: Matrix3<f64> = c_vr * al.rotation.matrix().transpose();
    let e = Euler::from_dcm(&c_vl);
    let mounting = [e.roll.to_degrees(), e.pitch.to_degrees(), e.yaw.to_degrees()];
    let l_ref = Vector3::new(
        al.lever_arm_m[0].value,
        al.lever_arm_m[1].value,
        al.lever_arm_m[2].value,
    );
    let lever: [f64; 3] = (Vector3::from(config.reference.lever_arm_m) + c_vr * l_ref).into();

    let name = config.name.clone().unwrap_or_else(|| "pair".into());
    let summary = PairSummary {
        name: name.clone(),
        samples: n.0,
        gnss_fixes: gnss.unwrap_or(0),
        lowcost_rate_hz: 1.0 / lowcost.interval(),
        reference_rate_hz: 1.0 / reference.interval(),
        reference_rate_on_lowcost_clock_hz: (1.0 - al.clock_rate_ppm.value * 1e-6) / reference.interval(),
        lowcost_mounting_rpy_deg: mounting,
        lowcost_lever_arm_m: lever,
        folder: out.to_path_buf(),
        alignment: al,
    };
    let pair_toml = toml::to_string_pretty(&summary).map_err(|e| PairError::Report(e.to_string()))?;
    vimu_io::text::write_atomic(&out.join("pair.toml"), pair_toml.as_bytes())?;
    figure(&lowcost, &filtered, &summary.alignment, out)?;
    vimu_io::text::write_atomic(&out.join("report.md"), report(config, &summary).as_bytes())?;

    let mut meta = SequenceMeta::new(name, Generator::Real, summary.lowcost_rate_hz);
    let mut lc = ImuEntry::new("imu_lowcost.csv", ImuRole::Lowcost);
    lc.profile = config.lowcost.profile.clone();
    lc.mounting_rpy_deg = mounting;
    lc.lever_arm_m = lever;
    let mut rf = ImuEntry::new("imu_reference.csv", ImuRole::Reference);
    rf.profile = config.reference.profile.clone();
    rf.mounting_rpy_deg = config.reference.mounting_rpy_deg;
    rf.lever_arm_m = config.reference.lever_arm_m;
    meta.imu = vec![lc, rf];
    if let Some(g) = &config.gnss {
        meta.gnss = Some(GnssEntry {
            file: "gnss.csv".into(),
            antenna_lever_arm_m: g.antenna_lever_arm_m,
        });
    }
    let a = &summary.alignment;
    let mut pair = toml::Table::new();
    pair.insert(
        "lowcost_file".into(),
        config.lowcost.file.display().to_string().into(),
    );
    pair.insert(
        "reference_file".into(),
        config.reference.file.display().to_string().into(),
    );
    pair.insert("time_offset_s".into(), a.time_offset_s.value.into());
    pair.insert("time_offset_std_s".into(), a.time_offset_s.std.into());
    pair.insert("clock_rate_ppm".into(), a.clock_rate_ppm.value.into());
    pair.insert("clock_rate_std_ppm".into(), a.clock_rate_ppm.std.into());
    pair.insert("t_center_s".into(), a.t_center.into());
    meta.extra.insert("pair".into(), toml::Value::Table(pair));
    Sequence::write_meta(out, &meta)?;
    Ok(summary)
}

/// The low-cost samples whose motion the filtered reference covers, and the reference at each
/// of their stamps; returns (samples, (first, last) stamp).
fn write_imus(
    lc: &Stream,
    rf: &Filtered,
    al: &Alignment,
    out: &Path,
) -> Result<(usize, (f64, f64)), PairError> {
    let (va, vb) = rf.valid();
    let mut g = Cubic::new(&rf.stream.t, &rf.stream.gyro);
    let mut f = Cubic::new(&rf.stream.t, &rf.stream.accel);
    let mut wl = ImuWriter::create(out.join("imu_lowcost.csv"), ImuKind::Rates)?;
    let mut wr = ImuWriter::create(out.join("imu_reference.csv"), ImuKind::Rates)?;
    let mut span = (f64::NAN, f64::NAN);
    let mut n = 0;
    for i in 0..lc.len() {
        let t = lc.t[i];
        let s = al.reference_time(t);
        if !(s >= va && s <= vb) {
            continue;
        }
        let (Some((w, _)), Some((a, _))) = (g.at(s), f.at(s)) else {
            continue;
        };
        wl.push_rate(&RateSample {
            t,
            gyro: lc.gyro[i],
            accel: lc.accel[i],
        })?;
        wr.push_rate(&RateSample { t, gyro: w, accel: a })?;
        if n == 0 {
            span.0 = t;
        }
        span.1 = t;
        n += 1;
    }
    wl.finish()?;
    wr.finish()?;
    Ok((n, span))
}

fn read_fixes(g: &GnssSource) -> Result<Vec<GnssFix>, PairError> {
    let strict = ValidationConfig::strict();
    let mut fixes = match g.format.as_str() {
        "vimu" => vimu_io::read_gnss(&g.file)?,
        "rtklib_pos" => read_rtklib_pos(&g.file, &strict)?.0,
        "kf-gins" => read_kfgins_gnss(&g.file, &strict)?.0,
        "wid_mru" => read_wid_mru_gnss(&g.file, 100.0, g.std_m, &strict)?.0,
        f => {
            return Err(PairError::Input(format!(
                "[gnss] format {f:?}: one of vimu, rtklib_pos, kf-gins, wid_mru"
            )));
        }
    };
    // RTKLIB's Q: 1 fixed ... 6 PPP; a status the file does not give is kept.
    let q_of = |st: GnssStatus| (1..=6).find(|&q| GnssStatus::from_rtklib_q(q) == Some(st));
    fixes.retain(|f| f.status == GnssStatus::Unknown || q_of(f.status).is_some_and(|q| q <= g.max_rtklib_q));
    Ok(fixes)
}

/// The fixes inside the written span, stamped on the low-cost clock.
fn write_gnss(g: &GnssSource, al: &Alignment, span: (f64, f64), out: &Path) -> Result<usize, PairError> {
    let fixes = read_fixes(g)?;
    let mut w = GnssWriter::create(out.join("gnss.csv"), fixes.iter().any(|f| f.vel_ned.is_some()))?;
    let mut n = 0;
    for f in fixes {
        let t = match g.clock {
            GnssClock::Reference => al.lowcost_time(f.t),
            GnssClock::Lowcost => f.t,
        };
        if t >= span.0 && t <= span.1 {
            w.push(&GnssFix { t, ..f })?;
            n += 1;
        }
    }
    if n == 0 {
        return Err(PairError::NoOverlap(format!(
            "no GNSS fix of {} falls inside the pair's span {:.3}..{:.3} s on the low-cost clock",
            g.file.display(),
            span.0,
            span.1
        )));
    }
    w.finish()?;
    Ok(n)
}

/// Both gyros after alignment (the reference rotated into the low-cost axes plus the offset)
/// over the ten seconds of most rotation, the residual there, and the segments' lags.
fn figure(lc: &Stream, rf: &Filtered, al: &Alignment, out: &Path) -> Result<(), PairError> {
    let mut g = Cubic::new(&rf.stream.t, &rf.stream.gyro);
    let b = Vector3::from(al.gyro_offset_rad_s);
    let pts: Vec<(f64, Vector3<f64>, Vector3<f64>)> = (0..lc.len())
        .filter(|&i| lc.t[i] >= al.start && lc.t[i] <= al.end)
        .filter_map(|i| {
            g.at(al.reference_time(lc.t[i]))
                .map(|(w, _)| (lc.t[i], lc.gyro[i], al.rotation * w + b))
        })
        .collect();
    if pts.is_empty() {
        return Ok(());
    }
    // The ten-second window of largest mean rotation rate.
    let dt = (al.end - al.start) / pts.len() as f64;
    let win = ((10.0 / dt) as usize).clamp(1, pts.len());
    let mut best = (0, f64::NEG_INFINITY);
    let mut sum: f64 = pts[..win].iter().map(|p| p.2.norm()).sum();
    for k in 0..=pts.len() - win {
        if k > 0 {
            sum += pts[k + win - 1].2.norm() - pts[k - 1].2.norm();
        }
        if sum > best.1 {
            best = (k, sum);
        }
    }
    let w = &pts[best.0..best.0 + win];
    let t0 = w[0].0;
    let axis = ["x", "y", "z"];
    let mut panels = Vec::new();
    for (k, name) in axis.iter().enumerate() {
        panels.push(
            Panel::new(format!("gyro {name}: both IMUs after alignment"), "s", "deg/s")
                .with(Series::line(
                    "low-cost",
                    w.iter().map(|p| (p.0 - t0, p.1[k].to_degrees())).collect(),
                ))
                .with(Series::line(
                    "reference, aligned",
                    w.iter().map(|p| (p.0 - t0, p.2[k].to_degrees())).collect(),
                )),
        );
        panels.push(
            Panel::new(format!("gyro {name}: low-cost - aligned reference"), "s", "deg/s").with(
                Series::line(
                    "residual",
                    w.iter()
                        .map(|p| (p.0 - t0, (p.1[k] - p.2[k]).to_degrees()))
                        .collect(),
                ),
            ),
        );
    }
    // Lags about the fitted offset, so that milliseconds show beside an offset of any size.
    let seg_t0 = al.segments.first().map_or(0.0, |s| s.t);
    let tau = al.time_offset_s.value;
    let about = |s: &crate::estimate::SegmentLag| (s.t - seg_t0, (s.lag_s - tau) * 1e3);
    let used: Vec<(f64, f64)> = al.segments.iter().filter(|s| s.used).map(about).collect();
    let unused: Vec<(f64, f64)> = al.segments.iter().filter(|s| !s.used).map(about).collect();
    let line: Vec<(f64, f64)> = al
        .segments
        .iter()
        .map(|s| (s.t - seg_t0, (s.t - al.reference_time(s.t) - tau) * 1e3))
        .collect();
    let mut lags = Panel::new(
        format!("segment lags less the offset {tau:.4} s, and the fitted line"),
        "s",
        "ms",
    )
    .with(Series::scatter("segment", used))
    .with(Series::line("fit", line));
    if !unused.is_empty() {
        lags = lags.with(Series::scatter("left out", unused).with_colour(3));
    }
    panels.push(lags);
    let whole = Panel::new("residual over the whole pair (gyro norm)", "s", "deg/s").with(
        Series::line(
            "|low-cost - aligned reference|",
            pts.iter()
                .map(|p| (p.0 - al.start, (p.1 - p.2).norm().to_degrees()))
                .collect(),
        )
        .thinned(4000),
    );
    panels.push(whole);
    Figure::grid(panels, 2)
        .save(&out.join("pair"))
        .map_err(|e| PairError::Report(e.to_string()))?;
    Ok(())
}

fn report(config: &PairConfig, s: &PairSummary) -> String {
    let a = &s.alignment;
    let mut r = format!(
        "# Pair {}\n\nLow-cost `{}` ({:.3} Hz), reference `{}` ({:.3} Hz nominal, {:.4} Hz on the \
         low-cost clock). {} samples written on the low-cost stamps {:.3}..{:.3} s{}.\n\n",
        s.name,
        config.lowcost.file.display(),
        s.lowcost_rate_hz,
        config.reference.file.display(),
        s.reference_rate_hz,
        s.reference_rate_on_lowcost_clock_hz,
        s.samples,
        a.start,
        a.end,
        if s.gnss_fixes > 0 {
            format!(", {} GNSS fixes", s.gnss_fixes)
        } else {
            String::new()
        }
    );
    r.push_str("| estimate | value | standard error |\n| --- | --- | --- |\n");
    r.push_str(&format!(
        "| time offset (low-cost stamp - reference stamp) at {:.3} s | {:.6} s | {:.6} s |\n",
        a.t_center, a.time_offset_s.value, a.time_offset_s.std
    ));
    r.push_str(&format!(
        "| clock rate (growth of that offset) | {:.1} ppm | {:.1} ppm |\n",
        a.clock_rate_ppm.value, a.clock_rate_ppm.std
    ));
    for (k, n) in ["roll", "pitch", "yaw"].iter().enumerate() {
        r.push_str(&format!(
            "| rotation, low-cost in reference axes, {n} | {:.4} deg | {:.4} deg (about reference {}) |\n",
            a.rotation_rpy_deg[k],
            a.rotation_std_deg[k],
            ["x", "y", "z"][k]
        ));
    }
    for (k, n) in ["x", "y", "z"].iter().enumerate() {
        let held = if a.lever_arm_estimated[k] {
            ""
        } else {
            " (held: not observable or not estimated)"
        };
        r.push_str(&format!(
            "| lever arm {n}, reference axes | {:.4} m{held} | {:.4} m |\n",
            a.lever_arm_m[k].value, a.lever_arm_m[k].std
        ));
    }
    let deg = |v: [f64; 3]| {
        format!(
            "{:.4}, {:.4}, {:.4}",
            v[0].to_degrees(),
            v[1].to_degrees(),
            v[2].to_degrees()
        )
    };
    let f3 = |v: [f64; 3]| format!("{:.4}, {:.4}, {:.4}", v[0], v[1], v[2]);
    r.push_str(&format!(
        "\nGyro offset (low-cost axes): {} deg/s; accelerometer offset: {} m/s². Residual RMS after \
         the fit: gyro {} deg/s, accelerometer {} m/s² (sensor error, vibration and anything the \
         rigid-body model leaves). Coarse lag {:.3} s (magnitude correlation {:.3}); {} of {} \
         segments on the lag line.\n\n",
        deg(a.gyro_offset_rad_s),
        f3(a.accel_offset_m_s2),
        deg(a.gyro_residual_rms),
        f3(a.accel_residual_rms),
        a.coarse_lag_s,
        a.coarse_correlation,
        a.segments.iter().filter(|x| x.used).count(),
        a.segments.len()
    ));
    r.push_str(&format!(
        "In `meta.toml` the low-cost IMU's mounting is [{}] deg and its lever arm [{}] m (vehicle \
         frame). Standard errors are delete-one-block jackknife over ten blocks.\n\n![pair](pair.png)\n",
        f3(s.lowcost_mounting_rpy_deg),
        f3(s.lowcost_lever_arm_m)
    ));
    r
}
