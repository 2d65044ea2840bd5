//! `vimu simulate`: one scenario, or a whole suite, into vimu sequence folders.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;
use vimu_sim::scenario::find_scenarios_root;
use vimu_sim::{Scenario, Shard, SimContext, SuiteRequest, simulate_sequence};

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (TOML); writes one sequence folder, OUT itself.
    #[arg(long, conflicts_with = "suite")]
    scenario: Option<PathBuf>,
    /// Suite name (a file scenarios/suites/<NAME>.toml) or path; writes OUT/<split>/<name>/.
    #[arg(long)]
    suite: Option<String>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Seed: replaces the scenario's or the suite's.
    #[arg(long)]
    seed: Option<u64>,
    /// Seconds to simulate (single scenario): replaces the scenario's duration.
    #[arg(long)]
    duration: Option<f64>,
    /// Suite: shorten every sequence (durations, route lengths, stops) by this factor.
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Suite: shorten the test split by this factor instead of --scale (1 = the test
    /// sequences at full length beside a shortened training set).
    #[arg(long)]
    test_scale: Option<f64>,
    /// Suite: this shard only, K/N (1-based); N jobs with K = 1..N write every sequence once.
    #[arg(long)]
    shard: Option<Shard>,
    /// Suite: variants per entry, each with its own seed (routes, road, sensors, GNSS).
    #[arg(long, default_value_t = 1)]
    variants: usize,
    /// Multiply every IMU's thermal error coefficients by this (0: no thermal error, the
    /// units still report their temperature); replaces the scenario's `thermal_scale`.
    #[arg(long)]
    thermal_scale: Option<f64>,
    /// Also write the low-cost IMU once per error source with that source removed exactly
    /// (imu_lowcost_no_<source>.csv; the oracle study of experiments/nav/error_sources.py).
    #[arg(long)]
    oracle: bool,
    /// Simulate along this recorded or reference trajectory instead of the scenario's route
    /// (with --scenario, whose sensors, GNSS and rate are used; its route and vehicle are not).
    #[arg(long, requires = "scenario")]
    trajectory: Option<PathBuf>,
    /// Format of --trajectory: vimu (truth.csv), solution, kf-gins, ie (Inertial Explorer) or
    /// text; default: the --trajectory-config's [truth] table, else vimu.
    #[arg(long, requires = "trajectory")]
    trajectory_format: Option<String>,
    /// A TOML file with a `[truth]` table (a `vimu nav --config` file works): the trajectory's
    /// format, text column map and the point it describes.
    #[arg(long, requires = "trajectory")]
    trajectory_config: Option<PathBuf>,
    /// GNSS scene quality along --trajectory: open_sky, urban, trees, elevated, tunnel.
    #[arg(long, default_value = "open_sky", requires = "trajectory")]
    scene: vimu_sim::scenario::Scene,
    /// Scenarios folder (holds profiles/, vehicles/, suites/); default: found from the
    /// scenario file, else ./scenarios.
    #[arg(long)]
    scenarios_dir: Option<PathBuf>,
}

fn bar(total: f64, label: &str) -> ProgressBar {
    let pb = ProgressBar::new(total.max(1.0).round() as u64);
    pb.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} s simulated, {elapsed} (eta {eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb.set_prefix(label.to_string());
    pb
}

fn run_one(sc: &Scenario, ctx: &SimContext, out: &Path, duration: f64) -> Result<()> {
    let pb = bar(duration, &sc.name);
    let start = Instant::now();
    let sum = simulate_sequence(sc, ctx, out, duration, &mut |t| pb.set_position(t.round() as u64))
        .with_context(|| format!("simulating {} into {}", sc.name, out.display()))?;
    pb.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    eprintln!("{}", sum.line(&sc.name, wall));
    Ok(())
}

/// `--trajectory`: the given samples moved to the vehicle reference point, then simulated.
fn run_along(sc: &Scenario, ctx: &SimContext, file: &Path, args: &Args) -> Result<()> {
    if args.duration.is_some() {
        bail!("--duration does not apply to --trajectory (its span is the trajectory's)");
    }
    let mut truth = match &args.trajectory_config {
        Some(c) => vimu_nav::recording::load_truth_config(c)?,
        None => vimu_nav::recording::TruthConfig::default(),
    };
    if let Some(f) = &args.trajectory_format {
        truth.format = f.clone();
    }
    let mut samples = vimu_nav::recording::read_truth_as(file, &truth)
        .with_context(|| format!("reading the trajectory {}", file.display()))?;
    let lever = nalgebra::Vector3::from(truth.lever_arm_m);
    if lever != nalgebra::Vector3::zeros() {
        for s in &mut samples {
            let q = vimu_core::Euler::new(s.roll, s.pitch, s.yaw).to_quat();
            let p = vimu_core::earth::from_ned_offset(
                &vimu_core::Geodetic::new(s.lat, s.lon, s.h),
                &(q * -lever),
            )?;
            (s.lat, s.lon, s.h) = (p.lat, p.lon, p.h);
        }
    }
    // GPS seconds since 1980 are past 1e8 s (1983); stamps of a relative scale are not.
    let time_scale = if samples.first().is_some_and(|s| s.t > 1e8) {
        vimu_io::sequence::TimeScale::Gps
    } else {
        vimu_io::sequence::TimeScale::Relative
    };
    let given = vimu_sim::sequence::along::GivenTrajectory {
        samples: &samples,
        time_scale,
        source: file.display().to_string(),
    };
    let start = Instant::now();
    let sum = vimu_sim::sequence::along::simulate_along(&given, sc, args.scene, ctx, &args.out)
        .with_context(|| format!("simulating along {} into {}", file.display(), args.out.display()))?;
    eprintln!(
        "{}: {:.0} s along {} in {:.1} s, {} IMU samples, {} GNSS fixes -> {}",
        sc.name,
        sum.duration_s,
        file.display(),
        start.elapsed().as_secs_f64(),
        sum.imu_samples,
        sum.gnss_fixes,
        sum.dir.display()
    );
    Ok(())
}

pub fn run(args: Args) -> Result<()> {
    match (&args.scenario, &args.suite) {
        (Some(file), None) => {
            let file = &super::builtin(file);
            let mut sc = Scenario::load(file)?;
            if let Some(s) = args.seed {
                sc.seed = s;
            }
            sc.override_sensors(args.thermal_scale, args.oracle);
            let base = file.parent().unwrap_or(Path::new(".")).to_path_buf();
            let root = match &args.scenarios_dir {
                Some(d) => d.clone(),
                None => find_scenarios_root(&base).unwrap_or_else(|| super::builtin(Path::new("scenarios"))),
            };
            let ctx = SimContext {
                base,
                scenarios_root: root,
            };
            if let Some(traj) = &args.trajectory {
                return run_along(&sc, &ctx, traj, &args);
            }
            let duration = vimu_sim::sequence::duration_of(&sc, args.duration);
            run_one(&sc, &ctx, &args.out, duration)
        }
        (None, Some(name)) => {
            if args.duration.is_some() {
                bail!("--duration applies to --scenario; use --scale with --suite");
            }
            let root = args
                .scenarios_dir
                .clone()
                .unwrap_or_else(|| super::builtin(Path::new("scenarios")));
            let suite = match name.ends_with(".toml") {
                true => super::builtin(Path::new(name)).display().to_string(),
                false => name.clone(),
            };
            let request = SuiteRequest {
                scale: args.scale,
                test_scale: args.test_scale,
                variants: args.variants,
                seed: args.seed,
                thermal_scale: args.thermal_scale,
                oracle: args.oracle,
                shard: args.shard.unwrap_or(Shard::all()),
                ..SuiteRequest::new(&suite, &root)
            };
            let plan = request.plan()?;
            eprintln!(
                "suite {}: {} sequences in shard {}/{}",
                plan.suite.name,
                plan.jobs.len(),
                request.shard.index,
                request.shard.count
            );
            for job in &plan.jobs {
                run_one(
                    &job.scenario,
                    &plan.context,
                    &args.out.join(&job.rel_dir),
                    job.duration_s,
                )?;
            }
            Ok(())
        }
        _ => bail!("give either --scenario FILE or --suite NAME"),
    }
}
