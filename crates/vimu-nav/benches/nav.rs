//! Solver throughput on the simulated drive (200 Hz IMU, 1 Hz GNSS). The long runs the issue
//! asks for (EKF over one hour, GTSAM over 30 minutes) are timed once each by
//! `cargo run --release -p vimu-nav --example nav_timing`; these benches give the per-minute
//! cost with criterion's statistics. Numbers: docs/benchmarks.md.

use criterion::{Criterion, criterion_group, criterion_main};
use vimu_nav::sim::{SimConfig, corrupt, simulate_drive};
use vimu_nav::{EkfConfig, ImuStochastic, PyGtsam, SmootherConfig, run_ekf, run_smoother};

/// The checkout's sensor profiles.
const PROFILES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/profiles");

fn bench(c: &mut Criterion) {
    let cfg = SimConfig {
        duration_s: 60.0,
        ..SimConfig::default()
    };
    let d = simulate_drive(&cfg).expect("simulation");
    let profile =
        vimu_nav::pipeline::load_profile("hguide-i300", std::path::Path::new(PROFILES)).expect("profile");
    let imu = corrupt(&d.ideal, &profile, 5).expect("sensor");
    let model = ImuStochastic::from_profile(&profile);
    let init = vimu_nav::sim::given_initial(&d.states[0]);
    let mut g = c.benchmark_group("nav_60s_200hz");
    g.sample_size(10);
    let ekf = EkfConfig::new(model, cfg.lever_arm);
    g.bench_function("ekf", |b| {
        b.iter(|| run_ekf(&imu, &d.gnss, &init, &ekf).expect("ekf"))
    });
    let mut rts = ekf.clone();
    rts.smooth = true;
    g.bench_function("ekf_rts", |b| {
        b.iter(|| run_ekf(&imu, &d.gnss, &init, &rts).expect("rts"))
    });
    let sc = SmootherConfig::new(model, cfg.lever_arm);
    g.bench_function("gtsam_batch", |b| {
        b.iter(|| run_smoother(&imu, &d.gnss, &init, &sc, &PyGtsam).expect("smoother"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
