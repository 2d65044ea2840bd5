//! The RTKLIB car drive (real low-cost IMU, RTK fixes): moving-start alignment, EKF and GTSAM
//! smoother, and the outage test (RTK withheld 30 s in every 120 s, the coasting solution
//! against the withheld fixes). Reads the shared recording in place; skipped with a message
//! where it is not there.

use std::path::{Path, PathBuf};

use vimu_nav::pipeline::{InitMode, RecordingConfig, RunSpec, Solver, run, scenario_from_files};
use vimu_nav::{EarthHandling, InputConfig, SolveMode};

fn data() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/real/rtklib-car-drive");
    p.join("imu.csv.gz").is_file().then_some(p)
}

#[test]
fn car_drive_ekf_and_smoother_with_outages() {
    let Some(base) = data() else {
        eprintln!("rtklib-car-drive not found; skipped");
        return;
    };
    let cfg_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/nav/rtklib-car-drive.toml");
    let cfg = RecordingConfig::load(&cfg_path).unwrap();
    let s = scenario_from_files(
        &base.join("imu.csv.gz"),
        &base.join("gnss.pos"),
        &cfg,
        &InputConfig::default(),
    )
    .unwrap();
    // The .pos has 2197 epochs; those outside the IMU span are reported, not silently lost.
    assert!(
        s.repairs.iter().any(|r| r.contains("outside the IMU span")),
        "{:?}",
        s.repairs
    );
    let model = s.model.unwrap();
    let spec = |solver| RunSpec {
        solver,
        model,
        init: InitMode::Gnss,
        outage: Some((120.0, 30.0)),
        use_gnss_velocity: false,
        smoother_mode: SolveMode::Batch,
        earth: EarthHandling::Compensated,
    };
    let mut medians = Vec::new();
    for solver in [Solver::Ekf, Solver::EkfRts, Solver::Smoother] {
        let r = run(&s, &spec(solver)).unwrap();
        let mut e: Vec<f64> = r.outage_errors.iter().map(|x| x.2).collect();
        assert_eq!(
            e.len(),
            4,
            "548 s of data, alignment after ~39 s: four 120 s periods"
        );
        e.sort_by(f64::total_cmp);
        let med = 0.5 * (e[1] + e[2]);
        println!(
            "{solver:?}: outage end errors {:?} m, median {med:.2}, max {:.2}",
            r.outage_errors, e[3]
        );
        medians.push(med);
        // Largest error over all withheld fixes (mid-outage for the smoothers).
        let ant = vimu_nav::metrics::shift_point(&r.solution, &(s.lever_arm - s.output_point));
        let worst = s
            .gnss
            .iter()
            .filter(|f| vimu_nav::input::in_outage(f.t, &r.outages))
            .filter_map(|f| {
                let p = vimu_nav::metrics::interpolate(&ant, f.t)?;
                let d = vimu_core::earth::enu_offset(&vimu_core::Geodetic::new(f.lat, f.lon, f.h), &p.pos);
                Some(d.x.hypot(d.y))
            })
            .fold(0.0f64, f64::max);
        println!("{solver:?}: largest horizontal error over all withheld fixes {worst:.2} m");
        // Between outages the solution sits on the RTK fixes: check at the last used fix.
        let last = s
            .gnss
            .iter()
            .rev()
            .find(|f| !vimu_nav::input::in_outage(f.t, &r.outages))
            .unwrap();
        let ant = vimu_nav::metrics::shift_point(&r.solution, &(s.lever_arm - s.output_point));
        let p = vimu_nav::metrics::interpolate(&ant, last.t).unwrap();
        let d = vimu_core::earth::enu_offset(&vimu_core::Geodetic::new(last.lat, last.lon, last.h), &p.pos);
        assert!(d.norm() < 0.2, "{solver:?}: {d:?} m off the last fix");
    }
    // A consumer MEMS IMU coasting 30 s: metres to tens of metres for the filter; the
    // smoothers, which see the fix after each outage, bridge it far better.
    assert!(medians[0] < 100.0, "{medians:?}");
    assert!(medians[1] < medians[0] && medians[2] < medians[0], "{medians:?}");
}
