//! `vimu nav`: GNSS/INS navigation of a sequence folder or a recording; `vimu eval nav`:
//! solutions against a truth in the layout of the paper's Table IV.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use vimu_io::ImuRole;
use vimu_nav::pipeline::{
    ImuChoice, InitMode, RunResult, RunSpec, Scenario, Solver, VehicleOptions, eval_solutions, load_profile,
    load_truth, scenario_from_sequence_as, write_outputs,
};
use vimu_nav::recording::{HeadingOffsetSetting, RecordingConfig, scenario_from_files};
use vimu_nav::{BiasMapping, EarthHandling, ImuStochastic, InputConfig, SolveMode, read_solution};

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
    geometry: Option<String>,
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
    solver: String,
    /// Stochastic IMU model: lowcost, reference, a profile name in scenarios/profiles, a
    /// profile file, or `config` (the noise in --config). Default: lowcost, or the config's.
    #[arg(long)]
    error_model: Option<String>,
    /// How the profile's bias terms become the filter's Gauss-Markov bias: lumped (the
    /// instability's terms in one GM, rate random walk added) or datasheet (KF-GINS: the
    /// bias instability with a 1 h correlation time). Default: the one that navigated best on
    /// held-out simulated sequences (docs/nav.md).
    #[arg(long)]
    bias_model: Option<String>,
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
    init: Option<String>,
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
    smoother_mode: String,
    /// How GTSAM meets the rotating Earth: compensated or coriolis.
    #[arg(long, default_value = "compensated")]
    earth: String,
    /// Deviation (m) for GNSS fixes that report none; without it such fixes are an error.
    #[arg(long)]
    default_gnss_std: Option<f64>,
    /// Longest IMU gap accepted, s.
    #[arg(long, default_value_t = 0.1)]
    max_imu_gap: f64,
}

/// An IMU role of a sequence by its command-line name.
fn role(name: &str) -> Option<ImuRole> {
    Some(match name {
        "lowcost" => ImuRole::Lowcost,
        "reference" => ImuRole::Reference,
        "ideal" => ImuRole::Ideal,
        "ideal-lowcost" => ImuRole::IdealLowcost,
        "virtual" => ImuRole::Virtual,
        _ => return None,
    })
}

/// The scenario of `--sequence` or of `--config` with its files, and the configuration's
/// heading-offset setting.
fn load_scenario(a: &Args, imu: &str) -> Result<(Scenario, HeadingOffsetSetting)> {
    let input = InputConfig {
        max_imu_gap_s: a.max_imu_gap,
        default_gnss_std_m: a.default_gnss_std,
    };
    let mut heading = HeadingOffsetSetting::default();
    let scn = match (&a.sequence, &a.config) {
        (Some(dir), None) => {
            let choice = match role(imu) {
                Some(r) => ImuChoice::Role(r),
                None => ImuChoice::File(PathBuf::from(imu)),
            };
            let told = match a.geometry.as_deref() {
                None => None,
                Some(g) => Some(role(g).with_context(|| {
                    format!("--geometry {g:?}: use lowcost, reference, ideal or ideal-lowcost")
                })?),
            };
            scenario_from_sequence_as(dir, &choice, told, &input)
                .with_context(|| format!("loading {}", dir.display()))?
        }
        (None, Some(cfg)) => {
            let gnss = a.gnss.as_ref().context("--config needs --gnss FILE")?;
            let mut rc = RecordingConfig::load(cfg)?;
            rc.profiles = super::profiles_dir();
            heading = rc.imu.heading_offset_deg;
            scenario_from_files(&PathBuf::from(&imu), gnss, a.truth.as_deref(), &rc, &input)
                .with_context(|| format!("loading {imu} and {}", gnss.display()))?
        }
        _ => bail!("give either --sequence DIR or --config FILE (with --imu FILE --gnss FILE)"),
    };
    Ok((scn, heading))
}

/// The filter's stochastic model: the profile `--error-model` names (with `--bias-model`),
/// or the configuration's noise; and the name the manifest records.
fn filter_model(a: &Args, scn: &Scenario) -> Result<(ImuStochastic, String)> {
    let model_name = a.error_model.clone().unwrap_or_else(|| {
        if scn.model.is_some() {
            "config".into()
        } else {
            "lowcost".into()
        }
    });
    if model_name == "config" && a.bias_model.is_some() {
        bail!(
            "--bias-model applies to a profile named by --error-model; the noise of --config uses the default mapping"
        );
    }
    let model: ImuStochastic = if model_name == "config" {
        match (&a.config, scn.model) {
            (Some(_), Some(m)) => m,
            (Some(c), None) => bail!(
                "--error-model config: {} gives no noise (noise = \"PROFILE\" or a [noise] table; see --print-config), or name a profile with --error-model",
                c.display()
            ),
            (None, _) => bail!(
                "--error-model config needs --config FILE; with --sequence name a profile (lowcost, reference, NAME or FILE)"
            ),
        }
    } else {
        let mapping = match a.bias_model.as_deref() {
            None => BiasMapping::DEFAULT,
            Some(m) => BiasMapping::parse(m)
                .with_context(|| format!("--bias-model {m:?}: use {}", BiasMapping::NAMES.join(" or ")))?,
        };
        ImuStochastic::from_profile_with(&load_profile(&model_name, &super::profiles_dir())?, mapping)
    };
    Ok((model, model_name))
}

pub fn run(a: Args) -> Result<()> {
    if a.print_config {
        print!("{}", vimu_nav::recording::SCHEMA);
        return Ok(());
    }
    let (Some(imu), Some(out)) = (a.imu.clone(), a.out.clone()) else {
        bail!("--imu and --out are required");
    };
    let (mut scn, heading) = load_scenario(&a, &imu)?;
    for r in &scn.repairs {
        eprintln!("repaired: {r}");
    }
    let solver = match a.solver.as_str() {
        "ins" => Solver::Ins,
        "ekf" => Solver::Ekf,
        "ekf-rts" | "rts" => Solver::EkfRts,
        "smoother" | "gtsam" => Solver::Smoother,
        s => bail!("--solver {s:?}: use ins, ekf, ekf-rts or smoother"),
    };
    let (model, model_name) = filter_model(&a, &scn)?;
    let heading_note = match heading {
        HeadingOffsetSetting::Given(d) => (d != 0.0).then(|| format!("given {d} deg")),
        HeadingOffsetSetting::Estimate => {
            let note;
            (scn, note) = estimate_heading(scn, model, a.gnss_velocity)?;
            eprintln!("heading offset: {note}");
            Some(note)
        }
    };
    let init = match a.init.as_deref() {
        Some("truth") => InitMode::Truth,
        Some("gnss") => InitMode::Gnss,
        None if scn.truth.is_some() => InitMode::Truth,
        None => InitMode::Gnss,
        Some(s) => bail!("--init {s:?}: use truth or gnss"),
    };
    let spec = RunSpec {
        solver,
        model,
        init,
        outage: a.outage_every.zip(a.outage_length),
        use_gnss_velocity: a.gnss_velocity,
        smoother_mode: match a.smoother_mode.as_str() {
            "batch" => SolveMode::Batch,
            "isam2" => SolveMode::Incremental,
            s => bail!("--smoother-mode {s:?}: use batch or isam2"),
        },
        earth: match a.earth.as_str() {
            "compensated" => EarthHandling::Compensated,
            "coriolis" => EarthHandling::Coriolis,
            s => bail!("--earth {s:?}: use compensated or coriolis"),
        },
        vehicle: VehicleOptions {
            nhc: a.nhc,
            zupt: a.zupt,
            odometer: a.odometer,
        },
    };
    let r = vimu_nav::pipeline::run(&scn, &spec)?;
    let manifest = [
        ("command", std::env::args().collect::<Vec<_>>().join(" ")),
        ("solver", a.solver.clone()),
        ("error_model", model_name.clone()),
        (
            "bias_model",
            a.bias_model
                .clone()
                .unwrap_or_else(|| BiasMapping::DEFAULT.name().into()),
        ),
        ("init", format!("{init:?}")),
        ("geometry", a.geometry.clone().unwrap_or_else(|| "own".into())),
        ("heading_offset", heading_note.unwrap_or_else(|| "none".into())),
        ("outage", format!("{:?}", spec.outage)),
        ("vehicle_constraints", spec.vehicle.label()),
        ("version", env!("CARGO_PKG_VERSION").to_string()),
    ];
    write_outputs(&out, &scn, &r, &manifest)?;
    print_summary(&r, &spec);
    println!("wrote {}", out.display());
    Ok(())
}

/// The console summary of a run.
fn print_summary(r: &RunResult, spec: &RunSpec) {
    println!(
        "{} solution samples, {} GNSS updates, {:.1} s",
        r.solution.len(),
        r.gnss_used,
        r.seconds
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
        println!(
            "RMS E {:.3} N {:.3} U {:.3} m, yaw {:.3} pitch {:.3} roll {:.3} deg",
            s.rms[0], s.rms[1], s.rms[2], s.rms[3], s.rms[4], s.rms[5]
        );
    }
    if !r.outage_errors.is_empty() {
        let mut e: Vec<f64> = r.outage_errors.iter().map(|x| x.2).collect();
        e.sort_by(f64::total_cmp);
        println!(
            "{} outages: horizontal error at the end median {:.3} m, max {:.3} m",
            e.len(),
            vimu_nav::metrics::percentile(&e, 0.5),
            e[e.len() - 1]
        );
    }
}

/// The first pass of `heading_offset_deg = "estimate"`: an EKF with the run's `model` from a
/// moving start over all fixes, whose straight driving gives the yaw the mounting misses; the
/// scenario turned by it.
fn estimate_heading(
    scn: vimu_nav::pipeline::Scenario,
    model: ImuStochastic,
    use_gnss_velocity: bool,
) -> Result<(vimu_nav::pipeline::Scenario, String)> {
    let first = RunSpec {
        solver: Solver::Ekf,
        model,
        init: InitMode::Gnss,
        outage: None,
        use_gnss_velocity,
        smoother_mode: SolveMode::Batch,
        earth: EarthHandling::Compensated,
        vehicle: Default::default(),
    };
    let r = vimu_nav::pipeline::run(&scn, &first)?;
    let h = vimu_nav::heading::heading_offset(&r.solution, 5.0, 3f64.to_radians()).context(
        "heading_offset_deg = \"estimate\": fewer than 100 samples of straight driving above 5 m/s",
    )?;
    let note = format!(
        "estimated {:.2} deg (median absolute deviation {:.2} deg, {} samples of straight driving above 5 m/s)",
        h.offset.to_degrees(),
        h.spread.to_degrees(),
        h.samples
    );
    Ok((vimu_nav::heading::rotate_yaw(&scn, h.offset), note))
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
        Some(c) => vimu_nav::recording::read_truth_as(&a.truth, &RecordingConfig::load(c)?.truth),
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
