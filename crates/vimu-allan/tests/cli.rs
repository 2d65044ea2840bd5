//! End-to-end: the `vimu-allan` binary (the `vimu allan` command) on a real recording.

use std::path::PathBuf;
use std::process::Command;

fn vimu_allan() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vimu-allan"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vimu-allan-bin-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn real_recording_matches_allantools_and_writes_every_export() {
    let input = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/real/adis16405-static/imu2.csv.gz");
    let out = tmp("real");
    let st = vimu_allan()
        .arg("--input")
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .args(["--max-rows", "200000"])
        .output()
        .unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    for f in ["allan.csv", "noise.toml", "imu.yaml", "allan.svg", "summary.txt"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // allantools oadev on the same 200k samples (crates/vimu-allan/tests/fixtures, see its header).
    let fixture = include_str!("fixtures/allantools_adis16405.csv");
    let csv = std::fs::read_to_string(out.join("allan.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("channel,tau_s,clusters,adev,adev_lo,adev_hi"));
    let mut checked = 0;
    for row in lines {
        let f: Vec<&str> = row.split(',').collect();
        let (tau, n, adev): (f64, usize, f64) = (
            f[1].parse().unwrap(),
            f[2].parse().unwrap(),
            f[3].parse().unwrap(),
        );
        let want = fixture
            .lines()
            .filter(|l| l.starts_with("imu2,head200k,oadev,"))
            .map(|l| l.split(',').collect::<Vec<_>>())
            .find(|r| r[3] == f[0] && (r[4].parse::<f64>().unwrap() - tau).abs() < 1e-9 * tau)
            .unwrap_or_else(|| panic!("no allantools value for {row}"));
        assert_eq!(n, want[5].parse::<usize>().unwrap());
        let dev: f64 = want[6].parse().unwrap();
        assert!((adev / dev - 1.0).abs() < 1e-6, "{row}: allantools {dev}");
        checked += 1;
    }
    assert_eq!(checked, 6 * 17);
}
