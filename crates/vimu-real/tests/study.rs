//! The study end to end on three real WID drives (read in place from ../shared/data/real),
//! with the learned models at a size that trains in seconds.

use std::path::Path;

use vimu_real::{StudyOptions, run};

fn tiny() -> StudyOptions {
    StudyOptions {
        lengths_s: vec![1.0, 10.0],
        every_s: 10.0,
        seeds: vec![1],
        epochs: 1,
        channels: 8,
        max_windows_per_epoch: 16,
        ddim_steps: 2,
        ..StudyOptions::default()
    }
}

#[test]
fn folds_score_every_method_the_oracle_bounds_the_constants_and_a_rerun_resumes() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/real/wid-car");
    let out = std::env::temp_dir().join(format!("vimu-real-study-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    // Three of the six drives: the study pairs them first (the layout is recognised by the
    // file names), from a folder holding only those three.
    let three = out.join("data");
    std::fs::create_dir_all(&three).unwrap();
    for t in ["trial06", "trial07", "trial08"] {
        for s in ["dot", "mru"] {
            let f = format!("{t}_{s}.csv.gz");
            std::os::unix::fs::symlink(data.join(&f), three.join(&f)).unwrap();
        }
    }
    let res = run(&three, &out.join("study"), &tiny()).expect("study runs");
    assert_eq!(res.len(), 3 * 9, "3 folds x (7 classical + 2 learned)");
    for test in ["trial06", "trial07", "trial08"] {
        let get = |m: &str| res.iter().find(|r| r.test == test && r.method == m).expect(m);
        let (raw, offset, oracle) = (get("raw"), get("offset"), get("oracle"));
        // The test recording's own mean error is the constant that minimizes its RMSE: no
        // constant fitted elsewhere does better on any channel.
        for c in 0..6 {
            assert!(oracle.rmse[c] <= offset.rmse[c] + 1e-12 && oracle.rmse[c] <= raw.rmse[c] + 1e-12);
        }
        // The DOT's gyro offset repeats between drives: removing the other drives' mean
        // error takes most of raw's 10 s attitude error away.
        let ten = |r: &vimu_real::FoldResult| {
            let v: Vec<f64> = r
                .windows
                .iter()
                .filter(|w| w.length_s == 10.0)
                .map(|w| w.attitude_deg)
                .collect();
            vimu_real::metrics::median_p95(&v).0
        };
        assert!(
            ten(offset) < 0.5 * ten(raw),
            "{test}: offset {} raw {}",
            ten(offset),
            ten(raw)
        );
        assert_eq!(get("diffusion-seed1").samples, raw.samples);
    }
    for f in [
        "report.md",
        "table3.md",
        "windows.md",
        "folds.md",
        "pooled.json",
        "figures/attitude_10s_cdf.png",
    ] {
        assert!(out.join("study").join(f).is_file(), "{f}");
    }
    // A second run finds every fold done and gives the same results.
    let again = run(&three, &out.join("study"), &tiny()).expect("resumes");
    let key = |r: &vimu_real::FoldResult| (r.test.clone(), r.method.clone(), r.rmse.map(f64::to_bits));
    assert_eq!(
        res.iter().map(key).collect::<Vec<_>>(),
        again.iter().map(key).collect::<Vec<_>>()
    );
    // The paper's route: a trained run (here one of this study's own) fine-tuned in every
    // fold beside training from scratch.
    let pre = StudyOptions {
        pretrained: Some(out.join("study/folds/trial06/diffusion-seed1")),
        ..tiny()
    };
    let ft = run(&three, &out.join("finetuned"), &pre).expect("fine-tunes");
    assert_eq!(ft.len(), 3 * 10);
    let tuned = ft
        .iter()
        .filter(|r| r.family == "diffusion_pretrained")
        .collect::<Vec<_>>();
    assert_eq!(tuned.len(), 3);
    assert!(
        tuned
            .iter()
            .all(|r| r.samples > 0 && r.rmse.iter().all(|v| v.is_finite()))
    );
    let _ = std::fs::remove_dir_all(&out);
}
