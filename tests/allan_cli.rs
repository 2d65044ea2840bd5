//! `vimu allan` is wired to vimu-allan's command (its own tests run the real recording).

use std::path::PathBuf;
use std::process::Command;

fn vimu() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vimu"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vimu-allan-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn bad_input_names_file_and_line() {
    let d = tmp("bad");
    let file = d.join("nan.csv");
    std::fs::write(
        &file,
        "t_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2\n0,0,0,0,0,0,9.8\n0.01,0,nan,0,0,0,9.8\n",
    )
    .unwrap();
    let st = vimu()
        .args(["allan", "--input"])
        .arg(&file)
        .arg("--out")
        .arg(d.join("o"))
        .output()
        .unwrap();
    assert!(!st.status.success());
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(err.contains("nan.csv:3") && err.contains("gyro_y_rad_s"), "{err}");
    let st = vimu()
        .args(["allan", "--input"])
        .arg(&file)
        .arg("--out")
        .arg(d.join("o"))
        .args(["--gyro-cols", "a,b,c"])
        .output()
        .unwrap();
    assert!(!st.status.success());
    assert!(String::from_utf8_lossy(&st.stderr).contains("column 'a' not in header"));
}
