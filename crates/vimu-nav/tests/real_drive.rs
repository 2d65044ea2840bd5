//! The RTKLIB car drive (real low-cost IMU, RTK fixes): moving-start alignment, EKF and GTSAM
//! smoother, and the outage test (RTK withheld 30 s in every 120 s, the coasting solution
//! against the withheld fixes). Reads the shared recording in place; skipped with a message
//! where it is not there.

use std::path::{Path, PathBuf};

use vimu_nav::input::mounting_dcm;
use vimu_nav::pipeline::{InitMode, RunSpec, Solver, run};
use vimu_nav::recording::{RecordingConfig, scenario_from_files};
use vimu_nav::{EarthHandling, InputConfig, SolveMode};

fn data() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/real/rtklib-car-drive");
    p.join("imu.csv.gz").is_file().then_some(p)
}

#[test]
fn car_drive_ekf_and_smoother_with_outages() {
    let Some(base) = data() else {
        eprintln!("rtklib-car-drive not found; skipped");
        return;
    };
    let cfg_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/nav/rtklib-car-drive.toml");
    let cfg = RecordingConfig::load(&cfg_path).unwrap();
    let s = scenario_from_files(
        &base.join("imu.csv.gz"),
        &base.join("gnss.pos"),
        None,
        &cfg,
        &InputConfig::default(),
    )
    .unwrap();
    // The .pos has 2197 epochs; those outside the IMU span are reported, not silently lost.
    assert!(
        s.repairs.iter().any(|r| r.contains("outside the IMU span")),
        "{:?}",
        s.repairs
    );
    let model = s.model.unwrap();
    let spec = |solver| RunSpec {
        solver,
        model,
        init: InitMode::Gnss,
        outage: Some((120.0, 30.0)),
        use_gnss_velocity: false,
        smoother_mode: SolveMode::Batch,
        earth: EarthHandling::Compensated,
        vehicle: Default::default(),
    };
    let mut medians = Vec::new();
    for solver in [Solver::Ekf, Solver::EkfRts, Solver::Smoother] {
        let r = run(&s, &spec(solver)).unwrap();
        let mut e: Vec<f64> = r.outage_errors.iter().map(|x| x.2).collect();
        assert_eq!(
            e.len(),
            4,
            "548 s of data, alignment after ~39 s: four 120 s periods"
        );
        e.sort_by(f64::total_cmp);
        let med = 0.5 * (e[1] + e[2]);
        println!(
            "{solver:?}: outage end errors {:?} m, median {med:.2}, max {:.2}",
            r.outage_errors, e[3]
        );
        medians.push(med);
        // Largest error over all withheld fixes (mid-outage for the smoothers).
        let ant = vimu_nav::metrics::shift_point(&r.solution, &(s.lever_arm - s.output_point));
        let worst = s
            .gnss
            .iter()
            .filter(|f| vimu_nav::input::in_outage(f.t, &r.outages))
            .filter_map(|f| {
                let p = vimu_nav::metrics::interpolate(&ant, f.t)?;
                let d = vimu_core::earth::enu_offset(&vimu_core::Geodetic::new(f.lat, f.lon, f.h), &p.pos);
                Some(d.x.hypot(d.y))
            })
            .fold(0.0f64, f64::max);
        println!("{solver:?}: largest horizontal error over all withheld fixes {worst:.2} m");
        // Between outages the solution sits on the RTK fixes: check at the last used fix.
        let last = s
            .gnss
            .iter()
            .rev()
            .find(|f| !vimu_nav::input::in_outage(f.t, &r.outages))
            .unwrap();
        let ant = vimu_nav::metrics::shift_point(&r.solution, &(s.lever_arm - s.output_point));
        let p = vimu_nav::metrics::interpolate(&ant, last.t).unwrap();
        let d = vimu_core::earth::enu_offset(&vimu_core::Geodetic::new(last.lat, last.lon, last.h), &p.pos);
        assert!(d.norm() < 0.2, "{solver:?}: {d:?} m off the last fix");
    }
    // A consumer MEMS IMU coasting 30 s: metres to tens of metres for the filter; the
    // smoothers, which see the fix after each outage, bridge it far better.
    assert!(medians[0] < 100.0, "{medians:?}");
    assert!(medians[1] < medians[0] && medians[2] < medians[0], "{medians:?}");
}

/// "Bring your own recording" (docs/byor.md) on files made from the car drive: the IMU as
/// increments in right-forward-up axes, the GNSS and a reference solution in generic text (ENU
/// velocity, counter-clockwise yaw), one configuration file, no sequence folder. The reference
/// is the drive's own EKF-RTS solution with every fix, so: the text IMU must give the same
/// vehicle-frame increments as the original file, the same run scored against its own
/// solution must score zero (any convention read wrongly would show as metres or degrees),
/// and `--init truth` must start from it.
#[test]
fn a_recording_in_generic_text_with_a_reference_solution() {
    let Some(base) = data() else {
        eprintln!("rtklib-car-drive not found; skipped");
        return;
    };
    let car = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/nav/rtklib-car-drive.toml");
    let cfg0 = RecordingConfig::load(&car).unwrap();
    let input = InputConfig::default();
    let s0 = scenario_from_files(
        &base.join("imu.csv.gz"),
        &base.join("gnss.pos"),
        None,
        &cfg0,
        &input,
    )
    .unwrap();
    let spec = |solver, init, outage| RunSpec {
        solver,
        model: s0.model.unwrap(),
        init,
        outage,
        use_gnss_velocity: false,
        smoother_mode: SolveMode::Batch,
        earth: EarthHandling::Compensated,
        vehicle: Default::default(),
    };
    let reference = run(&s0, &spec(Solver::EkfRts, InitMode::Gnss, None)).unwrap();

    // VIMU_BYOR_DIR keeps the files (docs/byor.md's example was run on them).
    let keep = std::env::var_os("VIMU_BYOR_DIR").map(PathBuf::from);
    let dir = keep
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join(format!("vimu-byor-{}", std::process::id())));
    std::fs::create_dir_all(&dir).unwrap();
    // The IMU in right-forward-up axes: the sensor axes turned into the vehicle frame by the
    // recording's mounting, then out of it by the preset's.
    let (raw, _) = vimu_io::formats::read_text_imu(
        base.join("imu.csv.gz"),
        &vimu_io::formats::TextImuSpec::rtklib_car_csv(),
        &vimu_io::ValidationConfig::strict(),
    )
    .unwrap();
    let incs = raw.to_increments(0.01).unwrap();
    let to_rfu = mounting_dcm(&[[180.0, 0.0, 90.0]]).transpose() * mounting_dcm(&cfg0.imu.mounting_rpy_deg);
    let mut imu = String::from("time_unix_gpst,dax,day,daz,dvx,dvy,dvz\n");
    for s in &incs {
        let (a, v) = (to_rfu * s.dtheta, to_rfu * s.dvel);
        // Unix-style GPST back from GPS seconds, as the original file stores it.
        let t = vimu_io::time::gps_to_unix_gpst(s.t);
        imu.push_str(&format!(
            "{t:?},{:?},{:?},{:?},{:?},{:?},{:?}\n",
            a.x, a.y, a.z, v.x, v.y, v.z
        ));
    }
    std::fs::write(dir.join("imu.txt"), imu).unwrap();
    let (fixes, _) =
        vimu_io::formats::read_rtklib_pos(base.join("gnss.pos"), &vimu_io::ValidationConfig::strict())
            .unwrap();
    let mut gnss = String::from("# gps_s lat lon h sn se su q\n");
    for f in &fixes {
        let q = (1..=6)
            .find(|&q| vimu_io::GnssStatus::from_rtklib_q(q) == Some(f.status))
            .unwrap();
        gnss.push_str(&format!(
            "{:?} {:?} {:?} {:?} {:?} {:?} {:?} {q}\n",
            f.t,
            f.lat.to_degrees(),
            f.lon.to_degrees(),
            f.h,
            f.std_ned.x,
            f.std_ned.y,
            f.std_ned.z
        ));
    }
    std::fs::write(dir.join("gnss.txt"), gnss).unwrap();
    let mut truth = String::from("t;lat;lon;h;ve;vn;vu;pitch;roll;heading_ccw\n");
    for n in reference.solution.iter().step_by(10) {
        let e = vimu_core::Euler::from_quat(&n.att);
        truth.push_str(&format!(
            "{:?};{:?};{:?};{:?};{:?};{:?};{:?};{:?};{:?};{:?}\n",
            n.t,
            n.pos.lat.to_degrees(),
            n.pos.lon.to_degrees(),
            n.pos.h,
            n.vel_ned.y,
            n.vel_ned.x,
            -n.vel_ned.z,
            e.pitch.to_degrees(),
            e.roll.to_degrees(),
            -e.yaw.to_degrees()
        ));
    }
    std::fs::write(dir.join("reference.txt"), truth).unwrap();
    let noise = std::fs::read_to_string(&car).unwrap();
    let noise = &noise[noise.find("[noise]").unwrap()..];
    let config = format!(
        r#"[imu]
format = "text"
mounting_rpy_deg = "right-forward-up"
lever_arm_m = [0.0, 0.0, -0.65]
time_offset_s = -0.125
rate_hz = 100.0
[imu.text]
columns = "t,dtheta_x,dtheta_y,dtheta_z,dvel_x,dvel_y,dvel_z"
time = "unix-gpst"
[gnss]
format = "text"
antenna_lever_arm_m = [0.0, -0.05, -0.65]
[gnss.text]
columns = "t,lat,lon,h,std_n,std_e,std_u,q"
[truth]
format = "text"
[truth.text]
columns = "t,lat,lon,h,ve,vn,vu,pitch,roll,yaw_ccw"
delimiter = "semicolon"
{noise}"#
    );
    std::fs::write(dir.join("recording.toml"), config).unwrap();
    let cfg = RecordingConfig::load(&dir.join("recording.toml")).unwrap();
    let s = scenario_from_files(
        &dir.join("imu.txt"),
        &dir.join("gnss.txt"),
        Some(&dir.join("reference.txt")),
        &cfg,
        &input,
    )
    .unwrap();

    // The same vehicle-frame increments (after the first, whose interval the text file lacks),
    // stamps and fixes as the original files give.
    assert_eq!(s.imu.len(), s0.imu.len());
    for (a, b) in s.imu.iter().zip(&s0.imu).skip(1) {
        assert!((a.t - b.t).abs() < 1e-6, "{} vs {}", a.t, b.t);
        assert!((a.dtheta - b.dtheta).norm() < 1e-15 && (a.dvel - b.dvel).norm() < 1e-13);
    }
    assert_eq!(s.gnss.len(), s0.gnss.len());
    assert_eq!(s.output_point, s0.output_point);

    // The run that made the reference, scored against it: zero but for the interpolation
    // between the reference's epochs (every 10th; 0.007 deg of yaw in the turns).
    let again = run(&s, &spec(Solver::EkfRts, InitMode::Gnss, None)).unwrap();
    let st = again.stats.expect("scored against --truth");
    println!(
        "self-score RMS E N U {:?} m, yaw pitch roll {:?} deg",
        &st.rms[..3],
        &st.rms[3..]
    );
    assert!(st.rms[..3].iter().all(|&e| e < 0.01), "{:?}", st.rms);
    assert!(st.rms[3..].iter().all(|&e| e < 0.05), "{:?}", st.rms);

    // Started from the reference, with the outage test: the alignment's error is gone, the
    // coasting error stays that of a consumer MEMS IMU.
    let from_truth = run(&s, &spec(Solver::Ekf, InitMode::Truth, Some((120.0, 30.0)))).unwrap();
    let st = from_truth.stats.unwrap();
    let mut e: Vec<f64> = from_truth.outage_errors.iter().map(|x| x.2).collect();
    e.sort_by(f64::total_cmp);
    println!("init truth: outage end errors {e:?} m, RMS {:?}", st.rms);
    assert!(e.len() >= 4 && e.iter().all(|x| x.is_finite()));
    assert!(e[e.len() / 2] < 100.0, "{e:?}");

    // `vimu eval nav --truth reference.txt --config recording.toml`: the same numbers as the
    // run's own scoring.
    let truth = vimu_nav::recording::read_truth_as(&dir.join("reference.txt"), &cfg.truth).unwrap();
    let sols = [("truth-start".to_string(), from_truth.solution.clone())];
    let (table, _) =
        vimu_nav::pipeline::eval_solutions(&truth, &sols, f64::NEG_INFINITY, &dir.join("eval")).unwrap();
    assert!(table.markdown().contains("| RMS | truth-start |"));
    for (a, b) in table.stats[0].rms.iter().zip(&st.rms) {
        assert!((a - b).abs() < 1e-9, "{:?} vs {:?}", table.stats[0].rms, st.rms);
    }
    if keep.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// A mounting that misses 4.5 deg of yaw (as a user's forward axis often does) is measured by
/// the side slip of straight driving: the estimate moves by the 4.5 deg put in, and turning
/// the IMU by it gives back the calibrated mounting's estimate.
#[test]
fn a_heading_offset_is_estimated_from_straight_driving() {
    let Some(base) = data() else {
        eprintln!("rtklib-car-drive not found; skipped");
        return;
    };
    let car = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/nav/rtklib-car-drive.toml");
    let cfg0 = RecordingConfig::load(&car).unwrap();
    let mut cfg_off = cfg0.clone();
    cfg_off.imu.heading_offset_deg = vimu_nav::recording::HeadingOffsetSetting::Given(-4.5);
    let input = InputConfig::default();
    let load =
        |c| scenario_from_files(&base.join("imu.csv.gz"), &base.join("gnss.pos"), None, c, &input).unwrap();
    let estimate = |s: &vimu_nav::pipeline::Scenario| {
        let spec = RunSpec {
            solver: Solver::Ekf,
            model: s.model.unwrap(),
            init: InitMode::Gnss,
            outage: None,
            use_gnss_velocity: false,
            smoother_mode: SolveMode::Batch,
            earth: EarthHandling::Compensated,
            vehicle: Default::default(),
        };
        let r = run(s, &spec).unwrap();
        vimu_nav::heading::heading_offset(&r.solution, 5.0, 3f64.to_radians()).unwrap()
    };
    let (s0, s1) = (load(&cfg0), load(&cfg_off));
    let (e0, e1) = (estimate(&s0), estimate(&s1));
    println!(
        "calibrated mounting: offset {:.2} deg (spread {:.2}, {} samples); 4.5 deg off: {:.2} deg",
        e0.offset.to_degrees(),
        e0.spread.to_degrees(),
        e0.samples,
        e1.offset.to_degrees()
    );
    assert!(
        ((e1.offset - e0.offset).to_degrees() - 4.5).abs() < 0.3,
        "{e0:?} {e1:?}"
    );
    let fixed = estimate(&vimu_nav::heading::rotate_yaw(&s1, e1.offset));
    assert!(
        fixed.offset.abs() < 0.3f64.to_radians() + e0.offset.abs(),
        "{fixed:?}"
    );
}
