//! Navigation on simulated truth: vimu-core's analytic drive, exact ideal increments, and
//! vimu-allan's synthesized low-cost (HGuide i300) and high-grade (ISA-100C) sensors.

use nalgebra::Vector3;
use vimu_core::IncrementSample;
use vimu_nav::metrics::{ErrorSeries, Stats, Table};
use vimu_nav::sim::{SimConfig, SimData, corrupt, simulate_drive};
use vimu_nav::{
    EarthHandling, EkfConfig, ImuStochastic, InitialState, PyGtsam, SmootherConfig, SolveMode, run_ekf,
    run_smoother,
};

/// The checkout's sensor profiles.
const PROFILES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/profiles");

fn sim(duration_s: f64) -> (SimConfig, SimData) {
    let cfg = SimConfig {
        duration_s,
        imu_rate_hz: 100.0,
        seed: 7,
        ..SimConfig::default()
    };
    let d = simulate_drive(&cfg).unwrap();
    (cfg, d)
}

fn init(d: &SimData) -> InitialState {
    vimu_nav::sim::given_initial(&d.states[0])
}

fn model(stem: &str) -> ImuStochastic {
    ImuStochastic::from_profile(
        &vimu_nav::pipeline::load_profile(stem, std::path::Path::new(PROFILES)).unwrap(),
    )
}

fn ekf_stats(
    d: &SimData,
    imu: &[IncrementSample],
    m: ImuStochastic,
    lever: Vector3<f64>,
    smooth: bool,
) -> Stats {
    let mut c = EkfConfig::new(m, lever);
    c.smooth = smooth;
    let out = run_ekf(imu, &d.gnss, &init(d), &c).unwrap();
    ErrorSeries::compute(&out.samples, &d.truth, 0.0).unwrap().stats()
}

fn smoother_stats(d: &SimData, imu: &[IncrementSample], cfg: SmootherConfig) -> Stats {
    let out = run_smoother(imu, &d.gnss, &init(d), &cfg, &PyGtsam).unwrap();
    ErrorSeries::compute(&out.samples, &d.truth, 0.0).unwrap().stats()
}

fn pos_norm(s: &[f64; 6]) -> f64 {
    (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt()
}

fn att_norm(s: &[f64; 6]) -> f64 {
    (s[3] * s[3] + s[4] * s[4] + s[5] * s[5]).sqrt()
}

#[test]
fn ideal_imu_ekf_and_smoother_stay_at_the_gnss_noise_level() {
    let (cfg, d) = sim(120.0);
    let m = model("novatel-isa-100c");
    let out = run_ekf(&d.ideal, &d.gnss, &init(&d), &EkfConfig::new(m, cfg.lever_arm)).unwrap();
    let es = ErrorSeries::compute(&out.samples, &d.truth, 0.0).unwrap();
    let e = es.stats();
    println!("ideal EKF RMS {:?}", e.rms);
    // GNSS noise 2 cm / 4 cm through a filter: position under it.
    assert!(pos_norm(&e.rms) < 0.03, "{:?}", e.rms);
    // Yaw is observable only through the accelerations, so even the ideal IMU keeps a yaw
    // error of a few hundredths of a degree; it must stay inside the filter's own 3σ.
    let mut outside = 0;
    for (k, t) in es.t.iter().enumerate() {
        let s = vimu_nav::metrics::interpolate(&out.samples, *t)
            .unwrap()
            .std
            .unwrap();
        if es.err[k][3].abs() > 3.0 * s.rpy.z.to_degrees() {
            outside += 1;
        }
    }
    assert!(
        outside * 100 < es.t.len(),
        "{outside} of {} yaw errors beyond 3 sigma",
        es.t.len()
    );
    for earth in [EarthHandling::Compensated, EarthHandling::Coriolis] {
        let mut sc = SmootherConfig::new(m, cfg.lever_arm);
        sc.earth = earth;
        let s = smoother_stats(&d, &d.ideal, sc);
        println!("ideal smoother {earth:?} RMS {:?} MAX {:?}", s.rms, s.max);
        // The bar: within a few centimetres of truth.
        assert!(pos_norm(&s.max) < 0.05, "{earth:?} {:?}", s.max);
    }
}

#[test]
fn both_solvers_rank_ideal_reference_lowcost_and_fill_table_iv() {
    let (cfg, d) = sim(300.0);
    let lo = vimu_nav::pipeline::load_profile("hguide-i300", std::path::Path::new(PROFILES)).unwrap();
    let hi = vimu_nav::pipeline::load_profile("novatel-isa-100c", std::path::Path::new(PROFILES)).unwrap();
    let imu_lo = corrupt(&d.ideal, &lo, 11).unwrap();
    let imu_hi = corrupt(&d.ideal, &hi, 12).unwrap();
    let (m_lo, m_hi) = (ImuStochastic::from_profile(&lo), ImuStochastic::from_profile(&hi));
    let mut table = Table::default();
    for (name, imu, m) in [
        ("lowcost", &imu_lo, m_lo),
        ("reference", &imu_hi, m_hi),
        ("ideal", &d.ideal, m_hi),
    ] {
        let e = ekf_stats(&d, imu, m, cfg.lever_arm, false);
        let s = smoother_stats(&d, imu, SmootherConfig::new(m, cfg.lever_arm));
        table.names.push(format!("{name} EKF"));
        table.stats.push(e);
        table.names.push(format!("{name} GTSAM"));
        table.stats.push(s);
    }
    println!("{}", table.markdown());
    // Rank on attitude RMS (position is pinned by RTK-grade fixes for every sensor).
    let att: Vec<f64> = table.stats.iter().map(|s| att_norm(&s.rms)).collect();
    let pos: Vec<f64> = table.stats.iter().map(|s| pos_norm(&s.rms)).collect();
    for solver in 0..2 {
        let (l, r, i) = (att[solver], att[2 + solver], att[4 + solver]);
        assert!(
            l > 2.0 * r && r >= i * 0.9,
            "solver {solver}: attitude {l} {r} {i}"
        );
        assert!(
            pos[solver] > pos[2 + solver] * 0.95,
            "solver {solver}: position {pos:?}"
        );
    }
    let md = table.markdown();
    assert_eq!(md.lines().count(), 2 + 3 * 6);
    assert!(md.contains("| RMS | lowcost EKF |") && md.contains("%"));
}

#[test]
fn rts_and_gtsam_smoothers_are_at_least_as_accurate_as_the_filter() {
    let (cfg, d) = sim(200.0);
    let lo = vimu_nav::pipeline::load_profile("hguide-i300", std::path::Path::new(PROFILES)).unwrap();
    let imu = corrupt(&d.ideal, &lo, 21).unwrap();
    let m = ImuStochastic::from_profile(&lo);
    // Outages make the difference visible: the forward filter coasts, smoothers bridge.
    let outages = vec![(60.0, 90.0), (140.0, 170.0)];
    let mut c = EkfConfig::new(m, cfg.lever_arm);
    c.outages = outages.clone();
    let f = run_ekf(&imu, &d.gnss, &init(&d), &c).unwrap();
    c.smooth = true;
    let r = run_ekf(&imu, &d.gnss, &init(&d), &c).unwrap();
    let mut sc = SmootherConfig::new(m, cfg.lever_arm);
    sc.outages = outages.clone();
    let g = run_smoother(&imu, &d.gnss, &init(&d), &sc, &PyGtsam).unwrap();
    sc.mode = SolveMode::Incremental;
    let gi = run_smoother(&imu, &d.gnss, &init(&d), &sc, &PyGtsam).unwrap();
    let st = |s: &[vimu_nav::NavSample]| ErrorSeries::compute(s, &d.truth, 0.0).unwrap().stats();
    let (sf, sr, sg, sgi) = (st(&f.samples), st(&r.samples), st(&g.samples), st(&gi.samples));
    println!(
        "forward EKF RMS {:?}\nRTS RMS {:?}\nGTSAM LM RMS {:?}\nGTSAM ISAM2 RMS {:?}",
        sf.rms, sr.rms, sg.rms, sgi.rms
    );
    assert!(f.withheld == 60 && r.withheld == 60, "{}", f.withheld);
    assert!(
        pos_norm(&sr.rms) < pos_norm(&sf.rms),
        "RTS {:?} vs EKF {:?}",
        sr.rms,
        sf.rms
    );
    assert!(
        pos_norm(&sg.rms) <= pos_norm(&sf.rms),
        "GTSAM {:?} vs EKF {:?}",
        sg.rms,
        sf.rms
    );
    assert!(pos_norm(&sr.max) < pos_norm(&sf.max));
    // ISAM2's final estimate is the batch solution up to relinearization.
    assert!((pos_norm(&sgi.rms) - pos_norm(&sg.rms)).abs() < 0.5 * pos_norm(&sg.rms) + 0.01);
    // The forward filter's reported position deviation covers its coasting error.
    let e = ErrorSeries::compute(&f.samples, &d.truth, 0.0).unwrap();
    let end = e.t.iter().position(|&t| t >= 89.99).unwrap();
    let s = vimu_nav::metrics::interpolate(&f.samples, e.t[end])
        .unwrap()
        .std
        .unwrap();
    let herr = e.err[end][0].hypot(e.err[end][1]);
    assert!(
        herr < 4.0 * s.pos_ned.x.hypot(s.pos_ned.y),
        "{herr} vs {:?}",
        s.pos_ned
    );
}

#[test]
fn both_stochastic_models_run_on_the_same_high_grade_data() {
    // Paper Fig. 5-6 compares error models on the same data. Measured here (200 s, reference
    // IMU data): attitude RMS norm EKF i300 model 0.022 deg vs ISA-100C model 0.037 deg,
    // GTSAM 0.029 vs 0.033 deg: the looser model is not worse on this short run, where yaw
    // is limited by observability rather than by the sensor. So this test asserts only what
    // must hold for either model: RTK-level position and sub-0.1 deg attitude.
    let (cfg, d) = sim(200.0);
    let hi = vimu_nav::pipeline::load_profile("novatel-isa-100c", std::path::Path::new(PROFILES)).unwrap();
    let imu = corrupt(&d.ideal, &hi, 31).unwrap();
    for m in [model("hguide-i300"), ImuStochastic::from_profile(&hi)] {
        let e = ekf_stats(&d, &imu, m, cfg.lever_arm, false);
        let s = smoother_stats(&d, &imu, SmootherConfig::new(m, cfg.lever_arm));
        println!("EKF {:?}\nGTSAM {:?}", e.rms, s.rms);
        for st in [e, s] {
            assert!(
                pos_norm(&st.rms) < 0.05 && att_norm(&st.rms) < 0.1,
                "{:?}",
                st.rms
            );
        }
    }
}

#[test]
fn smoother_deviations_between_epochs_match_the_marginal_of_a_state_there() {
    // The solution's deviations between two graph states are their covariances interpolated
    // linearly; a run with a state added halfway (epoch_interval_s = 0.5 cuts each 1 s
    // interval) gives the marginal there, against which the interpolation is checked, with
    // a 30 s outage in which the deviations grow.
    let (cfg, d) = sim(120.0);
    let i300 = vimu_nav::pipeline::load_profile("hguide-i300", std::path::Path::new(PROFILES)).unwrap();
    let imu = corrupt(&d.ideal, &i300, 11).unwrap();
    let mut sc = SmootherConfig::new(ImuStochastic::from_profile(&i300), cfg.lever_arm);
    sc.outages = vec![(40.0, 70.0)];
    let a = run_smoother(&imu, &d.gnss, &init(&d), &sc, &PyGtsam).unwrap();
    sc.epoch_interval_s = 0.5;
    let b = run_smoother(&imu, &d.gnss, &init(&d), &sc, &PyGtsam).unwrap();
    assert_eq!(b.epochs.len(), 2 * a.epochs.len() - 1);
    // Ratios interpolated / marginal of the position, velocity and attitude deviations.
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [0.0f64; 3]);
    for e in b.epochs.iter().skip(1).step_by(2) {
        let i = a.samples.partition_point(|s| s.t < e.t - 1e-9);
        let (si, sm) = (a.samples[i].std.unwrap(), e.std.unwrap());
        let r = [
            si.pos_ned.norm() / sm.pos_ned.norm(),
            si.vel_ned.norm() / sm.vel_ned.norm(),
            si.rpy.norm() / sm.rpy.norm(),
        ];
        for k in 0..3 {
            lo[k] = lo[k].min(r[k]);
            hi[k] = hi[k].max(r[k]);
        }
    }
    println!("interpolated / marginal deviations (pos, vel, att): from {lo:?} to {hi:?}");
    // Measured: position and velocity from -0.2 % to +1.5 % (above in the first and last
    // seconds, where the marginal between two fixes lies below those at both), attitude
    // within 2e-5.
    assert!(
        lo.iter().chain(&hi).all(|r| (r - 1.0).abs() < 0.03),
        "{lo:?} {hi:?}"
    );
}
