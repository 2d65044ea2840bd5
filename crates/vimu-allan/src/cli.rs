//! `vimu allan` (and the `vimu-allan` binary, which links nothing else): Allan deviation,
//! noise-term fit and exports for a static IMU recording.

use std::path::PathBuf;

use crate::ci::ONE_SIGMA;
use crate::units::G0;
use crate::{
    AllanOptions, CsvLayout, Estimator, FitOptions, TauGrid, TemperatureSummary, analyze, read_imu_csv,
};
use anyhow::{Context, Result, bail};

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum EstimatorArg {
    /// Fully overlapping (allantools oadev).
    Overlapping,
    /// Non-overlapping (allantools adev).
    NonOverlapping,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum GridArg {
    /// m = 1, 2, 4, 8, ...
    Octave,
    /// About --per-decade log-spaced m per decade.
    Log,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum TimeUnit {
    S,
    Ms,
    Us,
    Ns,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum GyroUnit {
    #[value(name = "rad_s")]
    RadS,
    #[value(name = "deg_s")]
    DegS,
    #[value(name = "deg_h")]
    DegH,
    #[value(name = "mrad_s")]
    MradS,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum AccUnit {
    #[value(name = "m_s2")]
    MS2,
    G,
    Mg,
}

/// Allan deviation of a static recording, noise-term fit (Q, N, B, K, R), and exports:
/// allan.csv, noise.toml (sensor profile), imu.yaml (Kalibr), allan.png and allan.svg, summary.txt.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// CSV file (optionally gzip-compressed) with a time column and six IMU columns.
    #[arg(long)]
    pub input: PathBuf,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Allan estimator.
    #[arg(long, value_enum, default_value = "overlapping")]
    pub estimator: EstimatorArg,
    /// Tau grid.
    #[arg(long, value_enum, default_value = "octave")]
    pub grid: GridArg,
    /// Points per decade for --grid log.
    #[arg(long, default_value_t = 10)]
    pub per_decade: u32,
    /// Time column; "none" when the file has none (then --rate is required).
    #[arg(long, default_value = "t_s")]
    pub time_col: String,
    /// Gyro x,y,z columns.
    #[arg(long, value_delimiter = ',', default_values = ["gyro_x_rad_s", "gyro_y_rad_s", "gyro_z_rad_s"])]
    pub gyro_cols: Vec<String>,
    /// Accelerometer x,y,z columns.
    #[arg(long, value_delimiter = ',', default_values = ["acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2"])]
    pub acc_cols: Vec<String>,
    /// Unit of the time column.
    #[arg(long, value_enum, default_value = "s")]
    pub time_unit: TimeUnit,
    /// Unit of the gyro columns.
    #[arg(long, value_enum, default_value = "rad_s")]
    pub gyro_unit: GyroUnit,
    /// Unit of the accelerometer columns.
    #[arg(long, value_enum, default_value = "m_s2")]
    pub acc_unit: AccUnit,
    /// Sample rate (Hz); required without a time column, checked against it otherwise.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Read at most this many data rows.
    #[arg(long)]
    pub max_rows: Option<usize>,
    /// Largest allowed relative deviation of a time step from the first one.
    #[arg(long, default_value_t = 0.01)]
    pub dt_tolerance: f64,
    /// Confidence of the intervals (default one sigma).
    #[arg(long, default_value_t = ONE_SIGMA)]
    pub confidence: f64,
    /// Fit only points with tau >= this (s).
    #[arg(long, default_value_t = 0.0)]
    pub fit_tau_min: f64,
    /// Relative model error added to each point's variance in the fit.
    #[arg(long, default_value_t = 0.02)]
    pub model_error: f64,
    /// Profile name written to noise.toml (default: the input file name).
    #[arg(long)]
    pub name: Option<String>,
    /// Temperature column (°C): summarized beside the analysis (temperature.toml), not
    /// fitted; "none" to ignore. A file without it reads as before.
    #[arg(long, default_value = "temp_c")]
    pub temp_col: String,
    /// rostopic written to imu.yaml.
    #[arg(long, default_value = "/imu0")]
    pub rostopic: String,
    /// Print the seconds spent reading, analysing and writing on standard error.
    #[arg(long)]
    pub timings: bool,
}

pub fn run(args: Args) -> Result<()> {
    let start = std::time::Instant::now();
    let [gx, gy, gz]: [String; 3] = args
        .gyro_cols
        .clone()
        .try_into()
        .map_err(|_| anyhow::anyhow!("--gyro-cols needs three names"))?;
    let [ax, ay, az]: [String; 3] = args
        .acc_cols
        .clone()
        .try_into()
        .map_err(|_| anyhow::anyhow!("--acc-cols needs three names"))?;
    if !(args.confidence > 0.0 && args.confidence < 1.0) {
        bail!("--confidence must be in (0, 1), got {}", args.confidence);
    }
    let layout = CsvLayout {
        time_col: (args.time_col != "none").then(|| args.time_col.clone()),
        gyro_cols: [gx, gy, gz],
        accel_cols: [ax, ay, az],
        temp_col: (args.temp_col != "none").then(|| args.temp_col.clone()),
        time_to_s: match args.time_unit {
            TimeUnit::S => 1.0,
            TimeUnit::Ms => 1e-3,
            TimeUnit::Us => 1e-6,
            TimeUnit::Ns => 1e-9,
        },
        gyro_to_rad_s: match args.gyro_unit {
            GyroUnit::RadS => 1.0,
            GyroUnit::DegS => std::f64::consts::PI / 180.0,
            GyroUnit::DegH => std::f64::consts::PI / 180.0 / 3600.0,
            GyroUnit::MradS => 1e-3,
        },
        accel_to_m_s2: match args.acc_unit {
            AccUnit::MS2 => 1.0,
            AccUnit::G => G0,
            AccUnit::Mg => G0 * 1e-3,
        },
        rate_hz: args.rate,
        max_rows: args.max_rows,
        dt_tolerance: args.dt_tolerance,
    };
    let table =
        read_imu_csv(&args.input, &layout).with_context(|| format!("reading {}", args.input.display()))?;
    let read = start.elapsed().as_secs_f64();
    let allan = AllanOptions {
        estimator: match args.estimator {
            EstimatorArg::Overlapping => Estimator::Overlapping,
            EstimatorArg::NonOverlapping => Estimator::NonOverlapping,
        },
        grid: match args.grid {
            GridArg::Octave => TauGrid::Octave,
            GridArg::Log => TauGrid::LogSpaced {
                per_decade: args.per_decade,
            },
        },
        confidence: args.confidence,
    };
    let fit = FitOptions {
        tau_min: args.fit_tau_min,
        model_error: args.model_error,
        ..FitOptions::default()
    };
    let analysis =
        analyze(&table, &allan, &fit).with_context(|| format!("analysing {}", args.input.display()))?;
    let analysed = start.elapsed().as_secs_f64();
    let name = args.name.clone().unwrap_or_else(|| {
        args.input
            .file_name()
            .map_or_else(|| "sensor".to_string(), |n| n.to_string_lossy().into_owned())
    });
    let source = format!("vimu allan --input {}", args.input.display());
    let files = analysis
        .write_all(&args.out, &name, &source, &args.rostopic)
        .with_context(|| format!("writing into {}", args.out.display()))?;
    print!("{}", analysis.summary());
    let mut files = files;
    if let Some(s) = table
        .temp_c
        .as_deref()
        .and_then(|t| TemperatureSummary::of(t, table.rate_hz))
    {
        println!("{}", s.line());
        let path = args.out.join("temperature.toml");
        let text = toml::to_string(&s).context("temperature summary")?;
        vimu_io::text::write_atomic(&path, text.as_bytes())?;
        files.push(path);
    }
    for f in files {
        println!("wrote {}", f.display());
    }
    if args.timings {
        let end = start.elapsed().as_secs_f64();
        eprintln!(
            "timings: read {read:.3} s, analysis and fit {:.3} s, writing {:.3} s ({} samples)",
            analysed - read,
            end - analysed,
            table.len()
        );
    }
    Ok(())
}
