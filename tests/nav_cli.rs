//! End-to-end tests of `vimu nav` and `vimu eval nav` on a small simulated sequence folder.

use std::path::{Path, PathBuf};
use std::process::Command;

use nalgebra::Vector3;
use vimu_core::ImuSeries;
use vimu_io::sequence::{Generator, GnssEntry, TruthEntry};
use vimu_io::{ImuEntry, ImuRole, Sequence, SequenceMeta, write_gnss, write_imu, write_truth};
use vimu_nav::sim::{SimConfig, corrupt, simulate_drive};

/// The checkout's sensor profiles.
const PROFILES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/profiles");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vimu-nav-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 60 s sequence: ideal and low-cost IMU at the vehicle reference point, GNSS, truth.
fn sequence(dir: &Path, gnss_shift_s: f64) {
    let cfg = SimConfig {
        duration_s: 60.0,
        imu_rate_hz: 100.0,
        lever_arm: Vector3::new(0.3, 0.0, -1.0),
        ..SimConfig::default()
    };
    let d = simulate_drive(&cfg).unwrap();
    let lo = corrupt(
        &d.ideal,
        &vimu_nav::pipeline::load_profile("hguide-i300", std::path::Path::new(PROFILES)).unwrap(),
        3,
    )
    .unwrap();
    write_imu(dir.join("imu_ideal.csv"), &ImuSeries::Increments(d.ideal.clone())).unwrap();
    write_imu(dir.join("imu_lowcost.csv"), &ImuSeries::Increments(lo)).unwrap();
    let mut g = d.gnss.clone();
    for f in &mut g {
        f.t += gnss_shift_s;
    }
    write_gnss(dir.join("gnss.csv"), &g).unwrap();
    write_truth(dir.join("truth.csv"), &d.truth).unwrap();
    let mut meta = SequenceMeta::new(
        "nav-cli",
        Generator::Program {
            program: "vimu-nav tests".into(),
            version: "0".into(),
        },
        100.0,
    );
    meta.imu.push(ImuEntry::new("imu_ideal.csv", ImuRole::Ideal));
    meta.imu.push(ImuEntry::new("imu_lowcost.csv", ImuRole::Lowcost));
    meta.gnss = Some(GnssEntry {
        file: "gnss.csv".into(),
        antenna_lever_arm_m: [0.3, 0.0, -1.0],
    });
    meta.truth = Some(TruthEntry {
        file: "truth.csv".into(),
        point: "vehicle".into(),
    });
    Sequence::write_meta(dir, &meta).unwrap();
}

fn vimu(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_vimu"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn nav_writes_solution_metrics_and_outages_and_eval_writes_table_iv() {
    let dir = tmp("ok");
    let seq = dir.join("seq");
    std::fs::create_dir_all(&seq).unwrap();
    sequence(&seq, 0.0);
    let s = seq.to_str().unwrap();
    let mut sols = Vec::new();
    for (imu, model) in [("lowcost", "lowcost"), ("ideal", "reference")] {
        let out = dir.join(imu);
        let o = vimu(&[
            "nav",
            "--sequence",
            s,
            "--imu",
            imu,
            "--solver",
            "ekf",
            "--error-model",
            model,
            "--out",
            out.to_str().unwrap(),
            "--outage-every",
            "25",
            "--outage-length",
            "10",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let m = std::fs::read_to_string(out.join("metrics.json")).unwrap();
        for key in ["\"rms\"", "\"max\"", "\"cep95\""] {
            assert_eq!(m.matches(key).count(), 1, "{m}");
        }
        for axis in ["e", "n", "u", "yaw", "pitch", "roll"] {
            assert_eq!(m.matches(&format!("\"{axis}\":")).count(), 3, "{m}");
        }
        // 6000 increments ending at 0.01 .. 60 s; the run starts at the first stamp (the
        // initial state) and processes the 5999 after it: 6000 rows plus the header.
        let sol = std::fs::read_to_string(out.join("solution.csv")).unwrap();
        assert_eq!(sol.lines().count(), 1 + 6000);
        let outages = std::fs::read_to_string(out.join("outages.csv")).unwrap();
        assert_eq!(
            outages.lines().next().unwrap(),
            "start_s,end_s,horizontal_error_m"
        );
        assert_eq!(outages.lines().count(), 3, "{outages}");
        // Times on the sequence's scale: the run starts at 0.01 s, the first outage is the
        // last 10 s of its first 25 s, the same for both IMUs.
        assert!(
            outages.lines().nth(1).unwrap().starts_with("15.010,25.010,"),
            "{outages}"
        );
        sols.push(format!("{imu}={}", out.join("solution.csv").display()));
    }
    let ev = dir.join("eval");
    let o = vimu(&[
        "eval",
        "nav",
        "--truth",
        s,
        "--solution",
        &sols[0],
        "--solution",
        &sols[1],
        "--out",
        ev.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = std::fs::read_to_string(ev.join("table.md")).unwrap();
    assert!(table.starts_with("| Statistics | Solution | E(m) | N(m) | U(m) | Position Improvement |"));
    assert!(
        table.contains("| RMS | lowcost |")
            && table.contains("| MAX | lowcost |")
            && table.contains("| CEP95 |")
    );
    assert!(ev.join("cdf_horizontal.svg").is_file());
    // Same span: no note.
    let tj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ev.join("table.json")).unwrap()).unwrap();
    assert!(tj.get("note").is_none(), "{tj}");
    // A solution cut to its first half is scored over fewer epochs, and the table says so.
    let (_, first) = sols[0].split_once('=').unwrap();
    let text = std::fs::read_to_string(first).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let half = dir.join("half.csv");
    std::fs::write(&half, lines[..lines.len() / 2].join("\n") + "\n").unwrap();
    let half_arg = format!("half={}", half.display());
    let ev2 = dir.join("eval2");
    let o = vimu(&[
        "eval",
        "nav",
        "--truth",
        s,
        "--solution",
        &sols[1],
        "--solution",
        &half_arg,
        "--out",
        ev2.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = std::fs::read_to_string(ev2.join("table.md")).unwrap();
    assert!(
        table.contains("Note: the solutions cover different spans") && table.contains("half "),
        "{table}"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("different spans"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn gnss_that_does_not_overlap_the_imu_is_a_clear_error() {
    let dir = tmp("bad");
    sequence(&dir, 1000.0);
    let out = dir.join("out");
    let o = vimu(&[
        "nav",
        "--sequence",
        dir.to_str().unwrap(),
        "--imu",
        "ideal",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("do not overlap"), "{err}");
    assert!(!out.join("solution.csv").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// A recording given as files plus a configuration: `--truth FILE` scores it and starts it;
/// without truth, `--init truth` says where truth comes from; `--print-config` prints a
/// configuration that `--config` reads.
#[test]
fn a_recording_with_truth_file_is_scored_and_print_config_is_a_valid_config() {
    let dir = tmp("rec");
    let seq = dir.join("seq");
    std::fs::create_dir_all(&seq).unwrap();
    sequence(&seq, 0.0);
    let cfg = dir.join("rec.toml");
    std::fs::write(
        &cfg,
        "[imu]\nformat = \"vimu\"\nmounting_rpy_deg = \"forward-right-down\"\nrate_hz = 100.0\n\
         [gnss]\nformat = \"vimu\"\nantenna_lever_arm_m = [0.3, 0.0, -1.0]\n[truth]\nformat = \"vimu\"\n",
    )
    .unwrap();
    let (imu, gnss, truth) = (
        seq.join("imu_lowcost.csv"),
        seq.join("gnss.csv"),
        seq.join("truth.csv"),
    );
    let args = |out: &Path, with_truth: bool| {
        let mut a: Vec<String> = [
            "nav",
            "--config",
            cfg.to_str().unwrap(),
            "--imu",
            imu.to_str().unwrap(),
            "--gnss",
            gnss.to_str().unwrap(),
            "--solver",
            "ekf",
            "--out",
            out.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec();
        if with_truth {
            a.extend(["--truth".into(), truth.to_str().unwrap().into()]);
        } else {
            a.extend(["--init".into(), "truth".into()]);
        }
        a
    };
    let out = dir.join("scored");
    let a = args(&out, true);
    let o = vimu(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = std::fs::read_to_string(out.join("run.json")).unwrap();
    assert!(
        run.contains("Truth"),
        "--init truth is the default with --truth: {run}"
    );
    // Started from the truth and updated by GNSS for 60 s: metres at most.
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert!(m["rms"]["e"].as_f64().unwrap() < 2.0, "{m}");
    let a = args(&dir.join("unscored"), false);
    let o = vimu(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--init truth needs truth: a sequence with truth.csv, or --truth FILE"),
        "{err}"
    );

    // --error-model config where no configuration gives noise: what to do instead.
    let a = args(&dir.join("no-noise"), true);
    let mut a: Vec<&str> = a.iter().map(String::as_str).collect();
    a.extend(["--error-model", "config"]);
    let o = vimu(&a);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success()
            && err.contains("rec.toml gives no noise (noise = \"PROFILE\" or a [noise] table"),
        "{err}"
    );
    let o = vimu(&[
        "nav",
        "--sequence",
        seq.to_str().unwrap(),
        "--imu",
        "lowcost",
        "--error-model",
        "config",
        "--out",
        dir.join("seq-config").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--error-model config needs --config FILE"),
        "{err}"
    );

    let o = vimu(&["nav", "--print-config"]);
    assert!(o.status.success());
    let printed = dir.join("printed.toml");
    std::fs::write(&printed, &o.stdout).unwrap();
    vimu_nav::recording::RecordingConfig::load(&printed).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

/// `vimu nav --config CFG` on the sequence's low-cost IMU and GNSS files, with `extra` flags.
fn nav_config(cfg: &Path, seq: &Path, extra: &[&str], out: &Path) -> std::process::Output {
    let (imu, gnss) = (seq.join("imu_lowcost.csv"), seq.join("gnss.csv"));
    let mut a = vec![
        "nav",
        "--config",
        cfg.to_str().unwrap(),
        "--imu",
        imu.to_str().unwrap(),
        "--gnss",
        gnss.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend(extra);
    vimu(&a)
}

/// Forward speed of the truth (vehicle point) every 0.1 s, 1 % fast.
fn odometer_file(seq: &Path) -> PathBuf {
    let truth = vimu_io::read_truth(seq.join("truth.csv")).unwrap();
    let samples: Vec<vimu_io::OdometerSample> = truth
        .iter()
        .step_by(10)
        .map(|s| {
            let c = vimu_core::Euler::new(s.roll, s.pitch, s.yaw).to_quat();
            vimu_io::OdometerSample {
                t: s.t,
                speed: 1.01 * (c.inverse() * s.vel_ned).x,
            }
        })
        .collect();
    let p = seq.join("odometer.csv");
    vimu_io::sequence::write_odometer(&p, &samples).unwrap();
    p
}

#[test]
fn vehicle_constraints_run_from_a_sequence_and_a_config_and_say_what_they_need() {
    let dir = tmp("vehicle");
    let seq = dir.join("seq");
    std::fs::create_dir_all(&seq).unwrap();
    sequence(&seq, 0.0);
    let nav = |extra: &[&str], out: &str| {
        let mut a = vec![
            "nav",
            "--sequence",
            seq.to_str().unwrap(),
            "--imu",
            "lowcost",
            "--out",
        ];
        let out = dir.join(out);
        let out_s = out.to_str().unwrap().to_string();
        a.push(&out_s);
        a.extend(extra);
        (vimu(&a), out)
    };
    // The bias mapping: named in run.json, a wrong name says the right ones.
    let (o, out) = nav(&["--bias-model", "lumped"], "lumped");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["bias_model"], "lumped", "{run}");
    let (o, _) = nav(&["--bias-model", "flat"], "flat");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("[possible values: lumped, datasheet]"),
        "{err}"
    );
    // Without an odometer in meta.toml: --odometer says where it comes from.
    let (o, _) = nav(&["--odometer"], "no-odo");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--odometer needs wheel speeds"),
        "{err}"
    );
    let (o, _) = nav(&["--nhc", "--solver", "ins"], "ins");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("need a filter"), "{err}");
    // The smoother: a factor at every graph epoch (1 s).
    let (o, out) = nav(&["--nhc", "--solver", "smoother"], "smoother");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert!(run["constraint_updates"]["nhc"].as_u64().unwrap() >= 55, "{run}");

    odometer_file(&seq);
    let mut meta = Sequence::open(&seq).unwrap().meta;
    meta.odometer = Some(vimu_io::OdometerEntry {
        file: "odometer.csv".into(),
        lever_arm_m: [0.0; 3],
        std_m_s: Some(0.02),
    });
    Sequence::write_meta(&seq, &meta).unwrap();
    let (o, out) = nav(
        &[
            "--nhc",
            "--zupt",
            "--odometer",
            "--solver",
            "ekf-rts",
            "--outage-every",
            "30",
            "--outage-length",
            "10",
        ],
        "seq-odo",
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["vehicle_constraints"], "nhc+zupt+odometer", "{run}");
    // Every 0.2 s for 60 s (the drive never stops).
    assert!(run["constraint_updates"]["nhc"].as_u64().unwrap() >= 290, "{run}");
    assert_eq!(run["constraint_updates"]["zupt"], 0, "{run}");
    let k = run["odometer_scale_factor"].as_f64().unwrap();
    assert!((k - 0.01).abs() < 2e-3, "odometer scale factor {k}");

    // Stamps on another time scale: no sample within the IMU's span is an error that says so.
    let cfg = seq.join("shifted.toml");
    std::fs::write(
        &cfg,
        "[imu]\nformat = \"vimu\"\nmounting_rpy_deg = \"forward-right-down\"\nrate_hz = 100.0\n\
         [gnss]\nformat = \"vimu\"\nantenna_lever_arm_m = [0.3, 0.0, -1.0]\n\
         [odometer]\nfile = \"odometer.csv\"\ntime_offset_s = 1000.0\n",
    )
    .unwrap();
    let o = nav_config(&cfg, &seq, &["--odometer"], &dir.join("shifted"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("no wheel-speed sample within the IMU's span"),
        "{err}"
    );

    // The same odometer through --config, its file relative to the configuration.
    let cfg = seq.join("rec.toml");
    std::fs::write(
        &cfg,
        "[imu]\nformat = \"vimu\"\nmounting_rpy_deg = \"forward-right-down\"\nrate_hz = 100.0\n\
         [gnss]\nformat = \"vimu\"\nantenna_lever_arm_m = [0.3, 0.0, -1.0]\n[truth]\nformat = \"vimu\"\n\
         [odometer]\nfile = \"odometer.csv\"\nstd_m_s = 0.02\n",
    )
    .unwrap();
    let out = dir.join("cfg-odo");
    let truth = seq.join("truth.csv");
    let o = nav_config(
        &cfg,
        &seq,
        &["--truth", truth.to_str().unwrap(), "--odometer", "--nhc"],
        &out,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert!(
        (run["odometer_scale_factor"].as_f64().unwrap() - 0.01).abs() < 2e-3,
        "{run}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
