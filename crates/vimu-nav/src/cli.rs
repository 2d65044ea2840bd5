//! The `vimu nav` and `vimu eval nav` commands (also the `vimu-nav` binary, a process without
//! libtorch or MuJoCo): GNSS/INS navigation of a sequence folder or a recording, and solutions
//! against a truth in the layout of the paper's Table IV.

use std::path::PathBuf;

use crate::job::{ModelChoice, NavJob, Source, ToldGeometry, parse_role};
use crate::pipeline::{
    ImuChoice, InitMode, RunSpec, RunSummary, Solver, VehicleOptions, eval_solutions, load_truth,
};
use crate::recording::RecordingConfig;
use crate::{BiasMapping, EarthHandling, InputConfig, SolveMode, read_solution};
use anyhow::{Context, Result, bail};

#[derive(clap::Args)]
pub struct Args {
    /// Sequence folder (meta.toml, IMU, gnss.csv, truth.csv).
    #[arg(long, conflicts_with = "config")]
    sequence: Option<PathBuf>,
    /// With --sequence: lowcost, reference, ideal, ideal-lowcost, virtual, or an IMU file standing in for the
    /// low-cost IMU. With --config: the IMU file.
    #[arg(long, required_unless_present = "print_config")]
    imu: Option<String>,
    /// With --sequence: tell the filter the mounting and lever arm of this IMU of the sequence
    /// (lowcost, reference, ideal, ideal-lowcost) instead of the processed IMU's own. For a
    /// role, a user who never calibrated the IMU's geometry (the truth start is the IMU's true
    /// state); for a file, whose axes and site the file is in (a virtual IMU trained on the
    /// reference as recorded: reference).
    #[arg(long, requires = "sequence")]
    geometry: Option<ToldGeometry>,
    /// GNSS file of a recording (with --config).
    #[arg(long, requires = "config")]
    gnss: Option<PathBuf>,
    /// TOML file with the recording's formats, mounting, lever arms and time offset
    /// (`--print-config` shows every key).
    #[arg(long)]
    config: Option<PathBuf>,
    /// A reference solution of the recording (with --config; its format in the `[truth]`
    /// table): the run is scored against it and `--init truth` starts from it.
    #[arg(long, requires = "config")]
    truth: Option<PathBuf>,
    /// Print an annotated configuration with every key, its unit and default, and stop.
    #[arg(long, exclusive = true)]
    print_config: bool,
    /// ins, ekf, ekf-rts (forward-backward) or smoother (GTSAM).
    #[arg(long, default_value = "ekf")]
    solver: Solver,
    /// Stochastic IMU model: lowcost, reference, a profile name in scenarios/profiles, a
    /// profile file, or `config` (the noise in --config). Default: lowcost, or the config's.
    #[arg(long)]
    error_model: Option<String>,
    /// How the profile's bias terms become the filter's Gauss-Markov bias: lumped (the
    /// instability's terms in one GM, rate random walk added) or datasheet (KF-GINS: the
    /// bias instability with a 1 h correlation time). Default: the one that navigated best on
    /// held-out simulated sequences (docs/nav.md).
    #[arg(long)]
    bias_model: Option<BiasMapping>,
    #[arg(long, required_unless_present = "print_config")]
    out: Option<PathBuf>,
    /// Withhold GNSS for --outage-length s at the end of every --outage-every s.
    #[arg(long, requires = "outage_length")]
    outage_every: Option<f64>,
    #[arg(long, requires = "outage_every")]
    outage_length: Option<f64>,
    /// truth (the sequence's truth at the start) or gnss (moving start from GNSS velocity).
    /// Default: truth where there is truth.
    #[arg(long)]
    init: Option<InitMode>,
    /// Also use GNSS velocities (EKF).
    #[arg(long)]
    gnss_velocity: bool,
    /// Non-holonomic constraints (ekf, ekf-rts, smoother): no lateral or vertical velocity at
    /// the rear axle (`[vehicle] nhc_point_m`, or the odometer's point).
    #[arg(long)]
    nhc: bool,
    /// Zero-velocity and zero-rate updates at stops detected from the IMU (ekf, ekf-rts,
    /// smoother).
    #[arg(long)]
    zupt: bool,
    /// The wheel odometer of the sequence (`[odometer]` in meta.toml) or of --config, with its
    /// scale factor estimated (ekf, ekf-rts, smoother).
    #[arg(long)]
    odometer: bool,
    /// GTSAM solver: batch (Levenberg-Marquardt) or isam2.
    #[arg(long, default_value = "batch")]
    smoother_mode: SolveMode,
    /// How GTSAM meets the rotating Earth: compensated or coriolis.
    #[arg(long, default_value = "compensated")]
    earth: EarthHandling,
    /// Deviation (m) for GNSS fixes that report none; without it such fixes are an error.
    #[arg(long)]
    default_gnss_std: Option<f64>,
    /// Longest IMU gap accepted, s.
    #[arg(long, default_value_t = 0.1)]
    max_imu_gap: f64,
    /// The folder of the named sensor profiles (default: the program's built-in profiles,
    /// scenarios/profiles).
    #[arg(long)]
    profiles: Option<PathBuf>,
}

/// The job of the command line: its checks name the flags.
fn job(a: &Args, imu: &str, default_profiles: &std::path::Path) -> Result<NavJob> {
    let input = InputConfig {
        max_imu_gap_s: a.max_imu_gap,
        default_gnss_std_m: a.default_gnss_std,
    };
    let source = match (&a.sequence, &a.config) {
        (Some(dir), None) => Source::Sequence {
            dir: dir.clone(),
            imu: match parse_role(imu) {
                Some(r) => ImuChoice::Role(r),
                None => ImuChoice::File(PathBuf::from(imu)),
            },
            geometry: a.geometry.map(ToldGeometry::role),
        },
        (None, Some(cfg)) => Source::Recording {
            imu: PathBuf::from(imu),
            gnss: a.gnss.clone().context("--config needs --gnss FILE")?,
            truth: a.truth.clone(),
            config: Box::new(RecordingConfig::load(cfg)?),
            config_path: cfg.clone(),
        },
        _ => bail!("give either --sequence DIR or --config FILE (with --imu FILE --gnss FILE)"),
    };
    let model = match a.error_model.as_deref() {
        Some("config") if a.bias_model.is_some() => bail!(
            "--bias-model applies to a profile named by --error-model; the noise of --config uses the default mapping"
        ),
        Some("config") if a.config.is_none() => bail!(
            "--error-model config needs --config FILE; with --sequence name a profile (lowcost, reference, NAME or FILE)"
        ),
        Some("config") => ModelChoice::Config,
        Some(name) => ModelChoice::Profile {
            name: name.into(),
            mapping: a.bias_model.unwrap_or(BiasMapping::DEFAULT),
        },
        None => ModelChoice::Default {
            mapping: a.bias_model,
        },
    };
    Ok(NavJob {
        source,
        model,
        solver: a.solver,
        init: a.init,
        outage: a.outage_every.zip(a.outage_length),
        gnss_velocity: a.gnss_velocity,
        smoother_mode: a.smoother_mode,
        earth: a.earth,
        vehicle: VehicleOptions {
            nhc: a.nhc,
            zupt: a.zupt,
            odometer: a.odometer,
        },
        input,
        profiles: a
            .profiles
            .clone()
            .unwrap_or_else(|| default_profiles.to_path_buf()),
    })
}

/// Runs `vimu nav`; `default_profiles` is the profiles folder where `--profiles` is not given.
pub fn run(a: Args, default_profiles: &std::path::Path) -> Result<()> {
    if a.print_config {
        print!("{}", crate::recording::SCHEMA);
        return Ok(());
    }
    let (Some(imu), Some(out)) = (a.imu.clone(), a.out.clone()) else {
        bail!("--imu and --out are required");
    };
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let done = job(&a, &imu, default_profiles)?
        .run(&out, &command)
        .with_context(|| format!("navigating {imu} into {}", out.display()))?;
    print_summary(&done.summary, &done.spec);
    println!("wrote {}", out.display());
    Ok(())
}

/// The console summary of a run.
fn print_summary(r: &RunSummary, spec: &RunSpec) {
    println!(
        "{} solution samples, {} GNSS updates, {:.1} s",
        r.samples, r.gnss_used, r.seconds
    );
    if spec.vehicle != VehicleOptions::default() {
        let [n, z, o] = r.constraint_updates;
        print!("constraint updates: NHC {n}, ZUPT {z}, odometer {o}");
        match r.odometer_scale {
            Some(k) => println!(", odometer scale factor {:.4} %", k * 100.0),
            None => println!(),
        }
    }
    if let Some(s) = &r.stats {
        println!("{}", s.rms_line());
    }
    if !r.outage_errors.is_empty() {
        let mut e: Vec<f64> = r.outage_errors.iter().map(|x| x.2).collect();
        e.sort_by(f64::total_cmp);
        println!(
            "{} outages: horizontal error at the end median {:.3} m, max {:.3} m",
            e.len(),
            crate::metrics::percentile(&e, 0.5),
            e[e.len() - 1]
        );
    }
}

/// `vimu eval nav`.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// Truth: a sequence folder, a truth.csv, or a solution.csv used as reference; with
    /// --config, a file in the format of its `[truth]` table.
    #[arg(long)]
    truth: PathBuf,
    /// A `vimu nav --config` file whose `[truth]` table says the truth file's format.
    #[arg(long)]
    config: Option<PathBuf>,
    /// NAME=solution.csv, repeated; the first is the baseline of the improvements.
    #[arg(long = "solution", required = true)]
    solutions: Vec<String>,
    /// Skip truth before this time (s, truth time scale).
    #[arg(long, default_value_t = f64::NEG_INFINITY, allow_negative_numbers = true)]
    from: f64,
    /// Output folder: table.md, table.json, error and CDF plots.
    #[arg(long)]
    out: PathBuf,
}

pub fn run_eval(a: EvalArgs) -> Result<()> {
    let truth = match &a.config {
        Some(c) => crate::recording::read_truth_as(&a.truth, &RecordingConfig::load(c)?.truth),
        None => load_truth(&a.truth),
    }
    .with_context(|| format!("reading truth {}", a.truth.display()))?;
    let mut sols = Vec::new();
    for s in &a.solutions {
        let (name, path) = s
            .split_once('=')
            .with_context(|| format!("--solution {s:?}: write NAME=PATH"))?;
        let sol = read_solution(&PathBuf::from(path)).with_context(|| format!("reading {path}"))?;
        sols.push((name.to_string(), sol));
    }
    let (table, note) = eval_solutions(&truth, &sols, a.from, &a.out)?;
    println!("{}", table.markdown());
    if let Some(note) = note {
        eprintln!("{note}");
    }
    println!("wrote {}", a.out.display());
    Ok(())
}
