//! End-to-end: `vimu pair` on a real drive through its committed configuration, its printed
//! schema, and the errors a user meets first; `vimu experiment real` on a folder it cannot use.

use std::path::PathBuf;
use std::process::Command;

fn vimu() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vimu"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vimu-pair-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_real_drive_is_paired_and_reported() {
    let cfg = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/real/pairs/wid-car/trial06.toml");
    let out = tmp("trial06").join("seq");
    let o = vimu()
        .args(["pair", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = String::from_utf8_lossy(&o.stdout);
    assert!(
        report.contains("time offset") && report.contains("lever arm"),
        "{report}"
    );
    let seq = vimu_io::Sequence::open(&out).expect("a sequence folder");
    assert_eq!(seq.meta.imu.len(), 2);
    assert!(seq.meta.gnss.is_some());
}

#[test]
fn the_printed_schema_is_a_configuration_and_bad_ones_name_file_and_line() {
    let o = vimu().args(["pair", "--print-config"]).output().unwrap();
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    let d = tmp("schema");
    let cfg = vimu_pair::PairConfig::parse(&text, &d.join("p.toml")).expect("the schema parses");
    assert_eq!(cfg.lowcost.format, "xsens_dot");
    std::fs::write(
        d.join("bad.toml"),
        "[lowcost]\nfile = \"a\"\nformat = \"vimu\"\nlag = 3\n",
    )
    .unwrap();
    let o = vimu()
        .args(["pair", "--config"])
        .arg(d.join("bad.toml"))
        .arg("--out")
        .arg(d.join("o"))
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("bad.toml:4") && e.contains("lag"),
        "{e}"
    );
    assert!(!d.join("o").exists(), "nothing written for a bad configuration");
}

#[test]
fn a_study_of_a_folder_without_recordings_says_what_it_needs() {
    let d = tmp("empty");
    let o = vimu()
        .args(["experiment", "real", "--no-learned", "--data"])
        .arg(&d)
        .arg("--out")
        .arg(d.join("out"))
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("_dot.csv.gz") && e.contains("meta.toml"),
        "{e}"
    );
}
