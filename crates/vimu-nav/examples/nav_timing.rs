//! One timed run each of the long cases of docs/benchmarks.md: the EKF over one hour of
//! 200 Hz IMU with 1 Hz GNSS, the EKF with RTS over the same hour, and the GTSAM smoother
//! (batch LM and ISAM2) over 30 minutes. Run with
//! `cargo run --release -p vimu-nav --example nav_timing`.

use std::time::Instant;

use vimu_nav::metrics::ErrorSeries;
use vimu_nav::sim::{SimConfig, corrupt, simulate_drive};
use vimu_nav::{
    EkfConfig, ImuStochastic, NavError, PyGtsam, SmootherConfig, SolveMode, run_ekf, run_smoother,
};

/// The checkout's sensor profiles.
const PROFILES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/profiles");

fn main() -> Result<(), NavError> {
    let profile = vimu_nav::pipeline::load_profile("hguide-i300", std::path::Path::new(PROFILES))?;
    let model = ImuStochastic::from_profile(&profile);
    for (minutes, solvers) in [
        (60.0, ["ekf", "ekf_rts"].as_slice()),
        (30.0, ["gtsam_batch", "gtsam_isam2"].as_slice()),
    ] {
        let cfg = SimConfig {
            duration_s: minutes * 60.0,
            ..SimConfig::default()
        };
        let t = Instant::now();
        let d = simulate_drive(&cfg)?;
        let imu = corrupt(&d.ideal, &profile, 5)?;
        println!(
            "{minutes} min: {} IMU samples, {} fixes, simulated in {:.1} s",
            imu.len(),
            d.gnss.len(),
            t.elapsed().as_secs_f64()
        );
        let init = vimu_nav::sim::given_initial(&d.states[0]);
        for s in solvers {
            let t = Instant::now();
            let samples = match *s {
                "ekf" | "ekf_rts" => {
                    let mut c = EkfConfig::new(model, cfg.lever_arm);
                    c.smooth = *s == "ekf_rts";
                    run_ekf(&imu, &d.gnss, &init, &c)?.samples
                }
                _ => {
                    let mut c = SmootherConfig::new(model, cfg.lever_arm);
                    if *s == "gtsam_isam2" {
                        c.mode = SolveMode::Incremental;
                    }
                    run_smoother(&imu, &d.gnss, &init, &c, &PyGtsam)?.samples
                }
            };
            let secs = t.elapsed().as_secs_f64();
            let st = ErrorSeries::compute(&samples, &d.truth, 0.0)?.stats();
            println!(
                "  {s}: {secs:.2} s; RMS E {:.3} N {:.3} U {:.3} m, yaw {:.3} deg",
                st.rms[0], st.rms[1], st.rms[2], st.rms[3]
            );
        }
    }
    Ok(())
}
