//! Property-based fuzzing of every parser: arbitrary bytes and mutated valid files must give
//! `Ok` or a typed error, never a panic. Default budget: 256 cases per property (every
//! reader, both strictness levels); the ignored `_long` variants run 20,000 cases:
//! `cargo test -p vimu-io --release --test fuzz -- --ignored`.

mod common;

use common::*;
use nalgebra::Vector3;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use vimu_core::ImuSeries;
use vimu_io::ValidationConfig;
use vimu_io::formats::*;
use vimu_io::sequence::*;

/// Runs every reader on the bytes under both strictness levels.
fn all_readers(d: &TempDir, bytes: &[u8]) {
    let p = d.join("f");
    std::fs::write(&p, bytes).unwrap();
    for cfg in [ValidationConfig::strict(), ValidationConfig::repair()] {
        let _ = read_imu_with(&p, &cfg);
        let _ = read_gnss_with(&p, &cfg);
        let _ = read_truth_with(&p, &cfg);
        let _ = read_text_imu(&p, &TextImuSpec::adis_csv(), &cfg);
        let _ = read_text_imu(&p, &TextImuSpec::kf_gins(), &cfg);
        let _ = read_rtklib_pos(&p, &cfg);
        let _ = read_kfgins_truth(&p, &cfg);
        let _ = read_ie_truth(&p, &cfg);
        let _ = read_npy(&p, &cfg);
        let _ = read_imr(&p, &cfg);
        let _ = read_xsens_dot(&p, &cfg);
        let _ = read_wid_mru(&p, WID_MRU_RATE_HZ, &cfg);
        let _ = read_wid_mru_gnss(&p, WID_MRU_RATE_HZ, 3.0, &cfg);
    }
    let _ = read_smartpnt_readme(&p);
    let _ = SequenceMeta::from_toml(&String::from_utf8_lossy(bytes));
}

/// Valid files of every format, as seeds for mutation.
fn seeds() -> Vec<Vec<u8>> {
    let d = TempDir::new("seed");
    let r = ImuSeries::Rates(rates(60));
    let i = ImuSeries::Increments(increments(60));
    let mut out = Vec::new();
    let mut grab = |p: std::path::PathBuf| out.push(std::fs::read(p).unwrap());
    write_imu(d.join("a"), &r).unwrap();
    grab(d.join("a"));
    write_imu(d.join("b"), &i).unwrap();
    grab(d.join("b"));
    write_npy(d.join("c"), &r).unwrap();
    grab(d.join("c"));
    write_imr(d.join("e"), &i, &ImrHeader::new("x", 200.0, true, 1e-8, 1e-8)).unwrap();
    grab(d.join("e"));
    let fix = GnssFix {
        t: 1.0,
        lat: 0.5,
        lon: 2.0,
        h: 10.0,
        std_ned: Vector3::new(0.1, 0.1, 0.2),
        status: GnssStatus::Fixed,
        num_sats: 12,
        vel_ned: Some(Vector3::new(1.0, 2.0, 3.0)),
        std_vel: Some(Vector3::new(0.1, 0.1, 0.1)),
    };
    let fixes: Vec<GnssFix> = (0..20).map(|k| GnssFix { t: k as f64, ..fix }).collect();
    write_gnss(d.join("f"), &fixes).unwrap();
    grab(d.join("f"));
    let truth: Vec<TruthSample> = (0..20)
        .map(|k| TruthSample {
            t: 1e9 + k as f64,
            lat: 0.5,
            lon: 2.0,
            h: 10.0,
            vel_ned: Vector3::new(1.0, 0.0, 0.0),
            roll: 0.0,
            pitch: 0.1,
            yaw: -3.0,
        })
        .collect();
    write_truth(d.join("g"), &truth).unwrap();
    grab(d.join("g"));
    write_kfgins_truth(d.join("h"), &truth).unwrap();
    grab(d.join("h"));
    write_ie_truth(d.join("i"), &truth).unwrap();
    grab(d.join("i"));
    let pos = std::fs::read_to_string(real_data("rtklib-car-drive/gnss.pos")).unwrap();
    out.push(pos.lines().take(40).collect::<Vec<_>>().join("\n").into_bytes());
    out.push(full_meta_text().into_bytes());
    // The device exports, as their exporters write them (the DOT's placeholder first row
    // and trailing `, `; the MRU's repeated GNSS position).
    let mut dot = String::from(
        "sep=,\nPacketCounter,SampleTimeFine,Euler_X,Euler_Y,Euler_Z,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z,\n",
    );
    let mut mru = String::from(
        "Timestamp,Lat_GNSS,Long_GNSS,Height_GNSS,Acc_X,Acc_Y,Acc_Z,Gyro_X,Gyro_Y,Gyro_Z,Magn_X,Magn_Y,Magn_Z\n",
    );
    for k in 0..30u64 {
        let imu = if k == 0 {
            "0, 0, 0, 0, 0, 0".to_string()
        } else {
            format!(
                "{}, -0.87, {}, -0.8, -0.58, 0.1",
                0.7 * (k as f64 * 0.3).sin(),
                9.68 + 0.01 * k as f64
            )
        };
        // Across the 32-bit wrap of SampleTimeFine.
        let t = (4_294_900_000 + 8333 * k) % (1 << 32);
        dot.push_str(&format!("{k}, {t}, -5.2, -0.54, 72.85, {imu}, \n"));
        let lat = 32.7655346 + 1e-6 * (k / 5) as f64;
        mru.push_str(&format!(
            "{}.0,{lat},35.0136362,457.79,-0.07,0.01225,{},0.06,-0.38,0.06,27640.0,13390.0,-33640.0\n",
            k / 10,
            1.0 + 0.001 * k as f64
        ));
    }
    out.push(dot.into_bytes());
    out.push(mru.into_bytes());
    out
}

fn full_meta_text() -> String {
    let mut m = SequenceMeta::new("s", Generator::Real, 100.0);
    m.imu.push(ImuEntry::new("imu_lowcost.csv", ImuRole::Lowcost));
    m.to_toml()
}

#[derive(Debug, Clone)]
enum Mutation {
    Flip(usize, u8),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
    Truncate(usize),
    DuplicateLine(usize),
    Token(usize, &'static str),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(a, b)| Mutation::Flip(a, b)),
        (any::<usize>(), prop::collection::vec(any::<u8>(), 1..8)).prop_map(|(a, b)| Mutation::Insert(a, b)),
        (any::<usize>(), 1..64usize).prop_map(|(a, n)| Mutation::Delete(a, n)),
        any::<usize>().prop_map(Mutation::Truncate),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        (
            any::<usize>(),
            prop::sample::select(vec![
                ",",
                "\n",
                "NaN",
                "-inf",
                "1e999",
                "\u{feff}",
                "%",
                "#",
                "\r",
                "-",
                "0",
                "99999999999999999999",
                "\0",
                "'",
                "(",
                ")",
                "fixed"
            ])
        )
            .prop_map(|(a, t)| Mutation::Token(a, t)),
    ]
}

fn mutate(mut b: Vec<u8>, muts: &[Mutation]) -> Vec<u8> {
    for m in muts {
        let n = b.len().max(1);
        match m {
            Mutation::Flip(i, v) => {
                if !b.is_empty() {
                    let k = i % b.len();
                    b[k] ^= v;
                }
            }
            Mutation::Insert(i, v) => {
                let k = i % (b.len() + 1);
                b.splice(k..k, v.iter().copied());
            }
            Mutation::Delete(i, len) => {
                let k = i % n;
                let e = (k + len).min(b.len());
                if k < e {
                    b.drain(k..e);
                }
            }
            Mutation::Truncate(i) => b.truncate(i % n),
            Mutation::DuplicateLine(i) => {
                let lines: Vec<&[u8]> = b.split(|c| *c == b'\n').collect();
                let k = i % lines.len();
                let mut out = Vec::with_capacity(b.len() * 2);
                for (j, l) in lines.iter().enumerate() {
                    out.extend_from_slice(l);
                    out.push(b'\n');
                    if j == k {
                        out.extend_from_slice(l);
                        out.push(b'\n');
                    }
                }
                b = out;
            }
            Mutation::Token(i, t) => {
                let k = i % (b.len() + 1);
                b.splice(k..k, t.bytes());
            }
        }
    }
    b
}

fn fuzz_arbitrary(cases: u32) {
    let d = TempDir::new("fuzz");
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&prop::collection::vec(any::<u8>(), 0..2048), |bytes| {
            all_readers(&d, &bytes);
            Ok(())
        })
        .unwrap();
}

fn fuzz_mutated(cases: u32) {
    let d = TempDir::new("fuzz");
    let seeds = seeds();
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(
            &(0..seeds.len(), prop::collection::vec(mutation(), 1..6)),
            |(s, muts)| {
                all_readers(&d, &mutate(seeds[s].clone(), &muts));
                Ok(())
            },
        )
        .unwrap();
}

#[test]
fn arbitrary_bytes_never_panic() {
    fuzz_arbitrary(256);
}

#[test]
fn mutated_valid_files_never_panic() {
    fuzz_mutated(256);
}

#[test]
#[ignore = "long fuzzing budget; run with --ignored"]
fn arbitrary_bytes_never_panic_long() {
    fuzz_arbitrary(20_000);
}

#[test]
#[ignore = "long fuzzing budget; run with --ignored"]
fn mutated_valid_files_never_panic_long() {
    fuzz_mutated(20_000);
}
