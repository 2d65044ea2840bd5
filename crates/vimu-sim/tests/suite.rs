//! The SmartPNT-like suite file: it loads, its jobs follow Table II, shards partition it and
//! give different sequences, and a scaled sequence is a valid folder.

mod common;
use common::*;

use vimu_sim::{Shard, SuiteSpec};

fn suite() -> SuiteSpec {
    SuiteSpec::load(&scenarios().join("suites/smartpnt-like.toml")).unwrap()
}

#[test]
fn suite_has_table_ii_durations_and_scenes() {
    let s = suite();
    let jobs = s.jobs(1, 1.0, None).unwrap();
    let want = [
        ("train/Data01", 2283.0, 3),
        ("train/Data02", 1499.0, 2),
        ("train/Data03", 2527.0, 3),
        ("train/Data04", 2647.0, 3),
        ("train/Data05", 2787.0, 3),
        ("train/Data06", 2494.0, 4),
        ("train/Data07", 1705.0, 4),
        ("train/Data08", 912.0, 5),
        ("test/Data09", 1783.0, 3),
    ];
    assert_eq!(jobs.len(), want.len());
    for (j, (dir, dur, scenes)) in jobs.iter().zip(want) {
        assert_eq!(j.rel_dir, dir);
        assert_eq!(j.duration_s, dur);
        let route = vimu_sim::route::Route::new(&j.scenario.route, 0.0);
        let mut seen: Vec<_> = route.scene_spans().iter().map(|s| s.2).collect();
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), scenes, "{dir}: {seen:?}");
        assert_eq!(j.scenario.sensor[0].profile, "hguide-i300");
        assert_eq!(j.scenario.sensor[1].profile, "novatel-isa-100c");
    }
    // --scale shortens every duration by the factor.
    let short = s.jobs(1, 0.1, None).unwrap();
    assert!((short[0].duration_s - 228.3).abs() < 1e-9);
}

#[test]
fn a_test_scale_gives_the_full_length_test_beside_a_short_training_set() {
    let s = suite();
    let mixed = s.jobs_scaled(1, 0.05, 1.0, Some(5)).unwrap();
    let short = s.jobs(1, 0.05, Some(5)).unwrap();
    let full = s.jobs(1, 1.0, Some(5)).unwrap();
    for (k, j) in mixed.iter().enumerate() {
        // Each sequence is exactly the one its own scale makes (scenario, route, seed).
        let want = if j.rel_dir.starts_with("test/") {
            &full[k]
        } else {
            &short[k]
        };
        assert_eq!(j.rel_dir, want.rel_dir);
        assert_eq!(j.duration_s, want.duration_s);
        assert_eq!(j.scenario, want.scenario, "{}", j.rel_dir);
    }
    assert_eq!(mixed[8].rel_dir, "test/Data09");
    assert_eq!(mixed[8].duration_s, 1783.0);
    assert!((mixed[0].duration_s - 0.05 * 2283.0).abs() < 1e-9);
}

#[test]
fn shards_give_disjoint_different_sequences() {
    let s = suite();
    let jobs = s.jobs(3, 0.01, Some(77)).unwrap();
    assert_eq!(jobs.len(), 27);
    let a: Vec<_> = jobs
        .iter()
        .filter(|j| Shard { index: 1, count: 2 }.takes(j.index))
        .collect();
    let b: Vec<_> = jobs
        .iter()
        .filter(|j| Shard { index: 2, count: 2 }.takes(j.index))
        .collect();
    assert_eq!(a.len() + b.len(), 27);
    for x in &a {
        for y in &b {
            assert_ne!(x.rel_dir, y.rel_dir);
            assert_ne!(x.scenario.seed, y.scenario.seed);
        }
    }
    // The first job of each shard, simulated for a few seconds, differs in every data file.
    let (da, db) = (tmp("shard-a"), tmp("shard-b"));
    for (j, d) in [(a[0], &da), (b[0], &db)] {
        vimu_sim::simulate_sequence(&j.scenario, &ctx(), d, 4.0, &mut |_| {}).unwrap();
    }
    for f in ["imu_lowcost.csv", "imu_reference.csv", "gnss.csv"] {
        assert_ne!(
            std::fs::read(da.join(f)).unwrap(),
            std::fs::read(db.join(f)).unwrap(),
            "{f}"
        );
    }
    // The same job again is byte-identical.
    let dc = tmp("shard-c");
    vimu_sim::simulate_sequence(&a[0].scenario, &ctx(), &dc, 4.0, &mut |_| {}).unwrap();
    for f in [
        "imu_lowcost.csv",
        "imu_ideal.csv",
        "gnss.csv",
        "truth.csv",
        "meta.toml",
    ] {
        assert_eq!(
            std::fs::read(da.join(f)).unwrap(),
            std::fs::read(dc.join(f)).unwrap(),
            "{f}"
        );
    }
    for d in [da, db, dc] {
        std::fs::remove_dir_all(d).ok();
    }
}

#[test]
fn scaled_test_sequence_is_a_valid_folder() {
    let s = suite();
    let jobs = s.jobs(1, 0.02, None).unwrap();
    let job = jobs.iter().find(|j| j.rel_dir == "test/Data09").unwrap();
    let root = tmp("suite-data09");
    let out = root.join(&job.rel_dir);
    vimu_sim::simulate_sequence(&job.scenario, &ctx(), &out, job.duration_s, &mut |_| {}).unwrap();
    let seq = vimu_io::Sequence::open(&out).unwrap();
    let n = (job.duration_s * 200.0).round() as usize;
    let low = seq.read_imu(vimu_io::ImuRole::Lowcost).unwrap().unwrap();
    assert_eq!(low.len(), n);
    assert_eq!(
        vimu_io::sequence::list_sequences(root.join("test"))
            .unwrap()
            .len(),
        1
    );
    std::fs::remove_dir_all(root).ok();
}
