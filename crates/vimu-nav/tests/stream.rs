//! A sequence navigated streamed (the IMU and truth read a block at a time, the solution
//! written as it is made) gives the files of the in-memory run byte for byte.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use vimu_io::ImuRole;
use vimu_nav::pipeline::{
    ImuChoice, InitMode, RunSpec, Solver, VehicleOptions, load_profile, run, scenario_from_sequence,
    write_outputs,
};
use vimu_nav::sim::{SimConfig, corrupt, simulate_drive, write_sequence};
use vimu_nav::stream::SequenceStream;
use vimu_nav::{BiasMapping, EarthHandling, ImuStochastic, InputConfig, SolveMode};

const PROFILES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/profiles");

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vimu-nav-stream-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// 150 s of the analytic drive with the i300's errors, the IMU off the vehicle point (the
/// output point is then not the IMU's).
fn sequence(name: &str) -> PathBuf {
    let dir = scratch(name);
    let cfg = SimConfig {
        duration_s: 150.0,
        ..SimConfig::default()
    };
    let d = simulate_drive(&cfg).unwrap();
    let p = load_profile("lowcost", Path::new(PROFILES)).unwrap();
    let imu = corrupt(&d.ideal, &p, 7).unwrap();
    write_sequence(&dir, &d, &imu, &cfg, Vector3::new(0.3, -0.1, -0.2)).unwrap();
    dir
}

fn spec(solver: Solver, init: InitMode) -> RunSpec {
    let p = load_profile("lowcost", Path::new(PROFILES)).unwrap();
    RunSpec {
        solver,
        model: ImuStochastic::from_profile_with(&p, BiasMapping::DEFAULT),
        init,
        outage: None,
        use_gnss_velocity: false,
        smoother_mode: SolveMode::Batch,
        earth: EarthHandling::Compensated,
        vehicle: VehicleOptions::default(),
    }
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// `run.json` without its timing.
fn manifest_of(path: &Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("seconds");
    v
}

fn same_outputs(seq: &Path, spec: &RunSpec, name: &str) {
    let input = InputConfig::default();
    let manifest = [("command", "test".to_string())];
    let (a, b) = (
        scratch(&format!("{name}-memory")),
        scratch(&format!("{name}-stream")),
    );
    let scn = scenario_from_sequence(seq, &ImuChoice::Role(ImuRole::Lowcost), &input).unwrap();
    let r = run(&scn, spec).unwrap();
    let memory = write_outputs(&a, &scn, &r, &manifest).unwrap();
    // Blocks of 40 kB: the 150 s file is read in about 15 of them.
    let s = SequenceStream::open(seq, &ImuChoice::Role(ImuRole::Lowcost), None, &input, 40_000).unwrap();
    let streamed = s.run(spec, &b, &manifest).unwrap();
    assert_eq!(memory.samples, r.solution.len());
    assert_eq!(streamed.samples, memory.samples, "{name}");
    assert_eq!(streamed.stats, memory.stats, "{name}");
    assert_eq!(streamed.outage_errors, memory.outage_errors, "{name}");
    assert_eq!(
        streamed.stats, r.stats,
        "{name}: the writer's statistics are the run's"
    );
    assert_eq!(
        files(&a),
        files(&b),
        "{name}: no file more or less, no spill left behind"
    );
    for f in files(&a) {
        if f == "run.json" {
            assert_eq!(manifest_of(&a.join(&f)), manifest_of(&b.join(&f)), "{name}: {f}");
        } else {
            let (x, y) = (
                std::fs::read(a.join(&f)).unwrap(),
                std::fs::read(b.join(&f)).unwrap(),
            );
            assert!(x == y, "{name}: {f} differs");
        }
    }
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn streamed_runs_write_the_files_of_the_in_memory_run() {
    let seq = sequence("seq-runs");
    same_outputs(&seq, &spec(Solver::Ekf, InitMode::Truth), "ekf");
    same_outputs(&seq, &spec(Solver::Ins, InitMode::Truth), "ins");
    let mut s = spec(Solver::Ekf, InitMode::Gnss);
    s.outage = Some((60.0, 20.0));
    s.vehicle.nhc = true;
    same_outputs(&seq, &s, "ekf-outage-nhc-gnss-start");
    let _ = std::fs::remove_dir_all(&seq);
}

#[test]
fn a_gap_in_a_streamed_imu_is_the_in_memory_error() {
    let seq = sequence("seq-gap");
    let path = seq.join("imu_lowcost.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    // 0.5 s (100 rows) missing after row 20,000 (t = 100 s), past the first blocks.
    let kept: Vec<&str> = text
        .lines()
        .enumerate()
        .filter(|(k, _)| !(20_001..20_101).contains(k))
        .map(|x| x.1)
        .collect();
    std::fs::write(&path, kept.join("\n") + "\n").unwrap();
    let input = InputConfig::default();
    let choice = ImuChoice::Role(ImuRole::Lowcost);
    let memory = scenario_from_sequence(&seq, &choice, &input)
        .unwrap_err()
        .to_string();
    let out = scratch("gap-out");
    let s = SequenceStream::open(&seq, &choice, None, &input, 40_000).unwrap();
    let streamed = s
        .run(&spec(Solver::Ekf, InitMode::Truth), &out, &[])
        .unwrap_err()
        .to_string();
    assert!(memory.contains("IMU gap of 0.505 s after t = 100 s"), "{memory}");
    assert!(
        streamed.contains("IMU gap of 0.505 s after t = 100 s"),
        "{streamed}"
    );
    assert!(
        !out.join("solution.csv").exists(),
        "an interrupted run leaves no solution"
    );
    let _ = std::fs::remove_dir_all(&seq);
    let _ = std::fs::remove_dir_all(&out);
}
