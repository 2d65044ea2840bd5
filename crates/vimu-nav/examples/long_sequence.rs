//! Writes a sequence folder of the analytic test drive, as long as asked, with the i300's
//! errors: the input of the memory benchmark of a long navigation run (docs/benchmarks.md).
//!
//! `cargo run --release -p vimu-nav --example long_sequence -- HOURS OUT`

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use vimu_nav::pipeline::load_profile;
use vimu_nav::sim::{SimConfig, corrupt, simulate_drive, write_sequence};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [hours, out] = args.as_slice() else {
        return Err("usage: long_sequence HOURS OUT".into());
    };
    let hours: f64 = hours.parse().map_err(|e| format!("HOURS {hours:?}: {e}"))?;
    let cfg = SimConfig {
        duration_s: hours * 3600.0,
        ..SimConfig::default()
    };
    let started = std::time::Instant::now();
    let data = simulate_drive(&cfg)?;
    let profiles = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/profiles");
    let imu = corrupt(&data.ideal, &load_profile("lowcost", &profiles)?, 11)?;
    let out = PathBuf::from(out);
    write_sequence(&out, &data, &imu, &cfg, Vector3::zeros())?;
    println!(
        "{} IMU samples, {} fixes -> {} in {:.1} s",
        imu.len(),
        data.gnss.len(),
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
