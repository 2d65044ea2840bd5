//! The vimu-nav binary is `vimu nav` in a process of its own.

use std::process::Command;

#[test]
fn the_binary_prints_the_recording_schema_and_refuses_a_missing_sequence_by_name() {
    let bin = env!("CARGO_BIN_EXE_vimu-nav");
    let o = Command::new(bin)
        .args(["nav", "--print-config"])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(String::from_utf8_lossy(&o.stdout), vimu_nav::recording::SCHEMA);
    let dir = std::env::temp_dir().join(format!("vimu-nav-bin-{}", std::process::id()));
    let o = Command::new(bin)
        .args([
            "nav",
            "--sequence",
            "/nonexistent/seq",
            "--imu",
            "lowcost",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("/nonexistent/seq"), "{err}");
    assert!(!dir.exists());
}
