//! The study: leave-one-recording-out folds over a small real data set, every method fitted
//! on the training recordings of its fold, scored on the held-out recording, pooled.
//!
//! Fold k holds recording k out as its test; the next recording (cyclically) is the fold's
//! validation recording, inside the training ones: the FIR's length is chosen on it, and the
//! learned models train on the others and report their loss on it. Every fold's result is a
//! file of its own (`folds/TEST/METHOD.json`), written when it is done, so an interrupted
//! study resumes where it stopped.

use std::path::{Path, PathBuf};

use vimu_model::config::{Geometry, Method, parse_device};
use vimu_model::data::PairedSequence;
use vimu_model::{Checkpoint, Config, Generator, TrainData, TrainOptions};

use crate::error::RealError;
use crate::layout::{Source, source};
use crate::methods::{Classical, Row, fit};
use crate::metrics::{rmse, window_errors};
pub use crate::options::StudyOptions;
pub use crate::report::{FoldResult, Pooled, pool};

/// A method of the study by name: a classical correction or a learned model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StudyMethod {
    Classical(Classical),
    /// A learned model of one seed, trained from scratch or fine-tuned from the study's
    /// pre-trained run.
    Learned {
        method: Method,
        seed: u64,
        pretrained: bool,
    },
}

impl StudyMethod {
    pub fn name(&self) -> String {
        match self {
            StudyMethod::Classical(c) => c.name().to_string(),
            StudyMethod::Learned { seed, .. } => format!("{}-seed{seed}", self.family()),
        }
    }

    /// The method without its seed.
    pub fn family(&self) -> String {
        match self {
            StudyMethod::Classical(c) => c.name().to_string(),
            StudyMethod::Learned {
                method, pretrained, ..
            } => {
                format!(
                    "{}{}",
                    learned_name(*method),
                    if *pretrained { "_pretrained" } else { "" }
                )
            }
        }
    }
}

fn learned_name(m: Method) -> &'static str {
    match m {
        Method::Diffusion => "diffusion",
        Method::Deterministic => "deterministic",
        Method::Lowpass => "lowpass",
    }
}

/// The classical methods in table order.
pub const CLASSICAL: [Classical; 7] = [
    Classical::Raw,
    Classical::Offset,
    Classical::Static,
    Classical::Affine,
    Classical::FirCausal,
    Classical::FirCentred,
    Classical::Oracle,
];

/// Runs the study on `data` into `out`.
pub fn run(data: &Path, out: &Path, opt: &StudyOptions) -> Result<Vec<FoldResult>, RealError> {
    let dirs = pairs(data, &out.join("pairs"))?;
    if dirs.len() < 3 {
        return Err(RealError::Input(format!(
            "{} recordings: leave-one-out folds with a validation recording need at least 3",
            dirs.len()
        )));
    }
    let seqs: Vec<PairedSequence> = dirs
        .iter()
        .map(|d| PairedSequence::load_as(d, Geometry::Lowcost))
        .collect::<Result<_, _>>()?;
    let mut methods: Vec<StudyMethod> = CLASSICAL.iter().map(|&c| StudyMethod::Classical(c)).collect();
    let init = match &opt.pretrained {
        Some(p) => Some(Checkpoint::read(p)?),
        None => None,
    };
    if opt.learned {
        for &seed in &opt.seeds {
            for method in [Method::Deterministic, Method::Diffusion] {
                methods.push(StudyMethod::Learned {
                    method,
                    seed,
                    pretrained: false,
                });
            }
            if let Some(ic) = &init {
                methods.push(StudyMethod::Learned {
                    method: ic.config.method,
                    seed,
                    pretrained: true,
                });
            }
        }
    }
    let mut results = Vec::new();
    let n = seqs.len();
    for k in 0..n {
        let test = &seqs[k];
        let val = &seqs[(k + 1) % n];
        let train: Vec<&PairedSequence> = (0..n).filter(|&j| j != k).map(|j| &seqs[j]).collect();
        let fold_dir = out.join("folds").join(&test.name);
        std::fs::create_dir_all(&fold_dir)
            .map_err(|e| RealError::Input(format!("{}: {e}", fold_dir.display())))?;
        for m in &methods {
            let file = fold_dir.join(format!("{}.json", m.name()));
            if let Some(r) = read_result(&file) {
                results.push(r);
                continue;
            }
            eprintln!("fold {} ({}/{}): {}", test.name, k + 1, n, m.name());
            let (rows, note) = match m {
                StudyMethod::Classical(c) => {
                    let f = fit(*c, &train, val, test);
                    let note = match (&f, c) {
                        (crate::methods::Fitted::Identity, Classical::Static) => {
                            "no stationary stretch: raw".into()
                        }
                        (crate::methods::Fitted::Fir(f), _) => format!("{} taps", f.taps),
                        _ => String::new(),
                    };
                    (f.apply(&test.cond), note)
                }
                StudyMethod::Learned { .. } => learned(
                    m,
                    init.as_ref().map(|c| &c.config),
                    &Fold {
                        train: &train,
                        val,
                        test_dir: &dirs[k],
                        dir: &fold_dir,
                        samples: test.cond.len(),
                    },
                    opt,
                )?,
            };
            let r = score(test, m, rows, note, opt);
            let json = serde_json::to_string(&r).map_err(|e| RealError::Input(e.to_string()))?;
            vimu_io::text::write_atomic(&file, json.as_bytes())?;
            results.push(r);
        }
    }
    crate::report::write(out, &results, &seqs, opt)?;
    Ok(results)
}

/// The paired sequence folders of `data`, made with `vimu pair` first where they are not yet.
fn pairs(data: &Path, pairs_dir: &Path) -> Result<Vec<PathBuf>, RealError> {
    match source(data, pairs_dir)? {
        Source::Sequences(s) => Ok(s),
        Source::Configs(c) => {
            let mut dirs = Vec::new();
            for (cfg, dir) in c {
                if !dir.join("meta.toml").is_file() {
                    eprintln!("pair {}", dir.display());
                    vimu_pair::build(&cfg, &dir)?;
                }
                dirs.push(dir);
            }
            Ok(dirs)
        }
    }
}

fn read_result(file: &Path) -> Option<FoldResult> {
    serde_json::from_str(&std::fs::read_to_string(file).ok()?).ok()
}

fn score(
    test: &PairedSequence,
    m: &StudyMethod,
    rows: Vec<Row>,
    note: String,
    opt: &StudyOptions,
) -> FoldResult {
    let sum_sq = std::array::from_fn(|c| {
        rows.iter()
            .zip(&test.target)
            .map(|(r, t)| (r[c] - t[c]).powi(2))
            .sum()
    });
    FoldResult {
        test: test.name.clone(),
        method: m.name(),
        family: m.family(),
        samples: rows.len(),
        sum_sq,
        rmse: rmse(&rows, &test.target),
        windows: window_errors(&test.times, &rows, &test.target, &opt.lengths_s, opt.every_s),
        note,
    }
}

/// One fold as a learned model sees it.
struct Fold<'a> {
    train: &'a [&'a PairedSequence],
    val: &'a PairedSequence,
    test_dir: &'a Path,
    dir: &'a Path,
    /// Samples of the test recording.
    samples: usize,
}

/// Trains `m` on the fold's training recordings less the validation one (a fine-tuned one
/// from the study's pre-trained run, with that run's network, schedule and window and the
/// statistics refitted to these sensors), and returns its virtual IMU of the test recording.
fn learned(
    m: &StudyMethod,
    init: Option<&Config>,
    fold: &Fold,
    opt: &StudyOptions,
) -> Result<(Vec<Row>, String), RealError> {
    let &StudyMethod::Learned {
        method,
        seed,
        pretrained,
    } = m
    else {
        return Err(RealError::Input(format!("{} is not a learned method", m.name())));
    };
    let mut cfg = match (pretrained, init) {
        (true, Some(c)) => c.clone(),
        _ => Config {
            method,
            ..Config::default()
        },
    };
    if !pretrained {
        cfg.net.channels = opt.channels;
    }
    cfg.train.epochs = opt.epochs;
    cfg.train.seed = seed;
    cfg.train.max_windows_per_epoch = opt.max_windows_per_epoch;
    cfg.sample.steps = opt.ddim_steps;
    cfg.sample.samples = 1;
    cfg.sample.seed = seed;
    cfg.validate()?;
    let (train, val, n) = (fold.train, fold.val, fold.samples);
    let data = TrainData {
        train: train
            .iter()
            .filter(|s| s.name != val.name)
            .map(|s| (*s).clone())
            .collect(),
        val: vec![val.clone()],
        geometry: Geometry::Lowcost,
    };
    let run = fold.dir.join(m.name());
    let mut topt = TrainOptions::new(&run);
    topt.device = parse_device("cpu")?;
    if pretrained {
        topt.init = opt.pretrained.clone();
        topt.refit_norm = true;
    }
    let summary = vimu_model::train(&cfg, &data, &topt)?;
    let gen_ = Generator::load(&run, parse_device("cpu")?, true)?;
    let virt = run.join("imu_virtual.csv");
    vimu_model::generate(&gen_, fold.test_dir, &virt, &gen_.ckpt.config.sample, false)?;
    let rows: Vec<Row> = vimu_io::read_imu(&virt)?
        .to_rates()
        .iter()
        .map(vimu_model::data::row)
        .collect();
    if rows.len() != n {
        return Err(RealError::Input(format!(
            "{}: {} samples, the test recording has {n}",
            virt.display(),
            rows.len()
        )));
    }
    let val_loss = summary
        .checkpoint
        .state
        .history
        .last()
        .and_then(|h| h.val)
        .map_or("no validation loss".to_string(), |v| {
            format!("validation loss {v:.4}")
        });
    Ok((
        rows,
        format!(
            "{} windows, {:.0} s, {val_loss}",
            summary.windows, summary.seconds
        ),
    ))
}
