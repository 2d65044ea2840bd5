//! `vimu convert`: any supported IMU file format to any other, through the validation pass.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use vimu_io::convert::{
    ImuFormat, carries_temperature, read_any_full, resample, resample_temperature, write_any_with,
};
use vimu_io::formats::{AccelUnit, AngleUnit, ColumnMap, HeaderMode, TextImuOptions, TextImuSpec, TimeInput};
use vimu_io::sequence::ImuKind;
use vimu_io::text::Delimiter;
use vimu_io::{Strictness, ValidationConfig};

#[derive(clap::Args)]
pub struct Args {
    /// Input format: vimu, text, kf-gins, imr, npy, xsens_dot, wid_mru (read only).
    #[arg(long)]
    from: String,
    /// Output format: vimu, text, kf-gins, imr, npy.
    #[arg(long)]
    to: String,
    /// Input file (text formats may be gzipped).
    input: PathBuf,
    /// Output file (a text output ending in .gz is gzipped).
    output: PathBuf,
    /// Column map of a text input, e.g. t,acc_x,acc_y,acc_z,gyro_x,gyro_y,gyro_z.
    #[arg(long)]
    columns: Option<String>,
    /// Gyro unit of a text input: rad or deg (per second for rates).
    #[arg(long, default_value = "rad")]
    gyro_unit: AngleUnit,
    /// Accelerometer unit of a text input: m/s2 or g.
    #[arg(long, default_value = "m/s2")]
    accel_unit: AccelUnit,
    /// Time column of a text input: seconds, week-sow (needs a week column), unix-gpst.
    #[arg(long, default_value = "seconds")]
    time: TimeInput,
    /// Seconds per unit of the text input's time column (1e-9 for nanoseconds).
    #[arg(long, default_value_t = 1.0)]
    time_unit_s: f64,
    /// Delimiter of a text input: auto, comma, whitespace, semicolon, tab.
    #[arg(long, default_value = "auto")]
    delimiter: Delimiter,
    /// Header line of a text input: auto, present, absent.
    #[arg(long, default_value = "auto")]
    header: HeaderMode,
    /// Column map of a text output (default: t,gyro_*,acc_* or t,dt,dtheta_*,dvel_*).
    #[arg(long)]
    out_columns: Option<String>,
    /// Gyro unit of a text output.
    #[arg(long, default_value = "rad")]
    out_gyro_unit: AngleUnit,
    /// Accelerometer unit of a text output.
    #[arg(long, default_value = "m/s2")]
    out_accel_unit: AccelUnit,
    /// Time of a text output: seconds, week-sow (needs a week column), unix-gpst.
    #[arg(long, default_value = "seconds")]
    out_time: TimeInput,
    /// Delimiter of a text output.
    #[arg(long, default_value = "comma")]
    out_delimiter: Delimiter,
    /// Output kind: rates or increments (default: as read; KF-GINS is always increments).
    #[arg(long)]
    kind: Option<ImuKind>,
    /// IMR output gyro scale (deg/s or deg per count).
    #[arg(long)]
    imr_gyro_scale: Option<f64>,
    /// IMR output accelerometer scale (m/s² or m/s per count).
    #[arg(long)]
    imr_accel_scale: Option<f64>,
    /// Resample onto a uniform grid of this rate (Hz); no resampling without it.
    #[arg(long)]
    resample_hz: Option<f64>,
    /// Repair defects (drop bad rows, rescale wrong units) instead of stopping at the first.
    #[arg(long)]
    repair: bool,
    /// Write the validation report (TOML) here.
    #[arg(long)]
    report: Option<PathBuf>,
}

fn format(name: &str, spec: Option<TextImuSpec>, imr: (Option<f64>, Option<f64>)) -> Result<ImuFormat> {
    let f = ImuFormat::by_name(name, spec)?;
    Ok(match f {
        ImuFormat::Imr { .. } => ImuFormat::Imr {
            gyro_scale: imr.0.unwrap_or(f64::NAN),
            accel_scale: imr.1.unwrap_or(f64::NAN),
        },
        f => f,
    })
}

pub fn run(a: Args) -> Result<()> {
    let in_spec = match (&a.columns, a.from.as_str()) {
        (Some(c), "text") => Some(
            TextImuOptions {
                columns: c.clone(),
                gyro_unit: a.gyro_unit,
                accel_unit: a.accel_unit,
                time: a.time,
                time_unit_s: a.time_unit_s,
                delimiter: a.delimiter,
                header: a.header,
            }
            .spec()
            .context("--columns")?,
        ),
        (Some(_), _) => bail!("--columns goes with --from text"),
        (None, _) => None,
    };
    let from = format(&a.from, in_spec, (None, None))?;
    let cfg = ValidationConfig {
        strictness: if a.repair {
            Strictness::Repair
        } else {
            Strictness::Strict
        },
        ..ValidationConfig::default()
    };
    let file = read_any_full(&a.input, &from, &cfg)
        .with_context(|| format!("reading {} as {}", a.input.display(), a.from))?;
    let (mut series, mut temp, report) = (file.series, file.temp_c, file.report);
    if let Some(p) = &a.report {
        std::fs::write(p, report.to_toml()).with_context(|| format!("writing {}", p.display()))?;
    }
    for f in &report.findings {
        let line = f.line.map(|l| format!(":{l}")).unwrap_or_default();
        eprintln!(
            "{}{line}: {}: {} ({:?})",
            a.input.display(),
            f.kind,
            f.what,
            f.action
        );
    }
    if let Some(hz) = a.resample_hz {
        let before = series.times();
        series = resample(&series, hz)?;
        temp = temp.map(|t| resample_temperature(&before, &t, &series.times()));
    }
    let out_kind = a.kind.unwrap_or(ImuKind::of(&series));
    let out_spec = (a.to == "text").then(|| -> Result<TextImuSpec> {
        let mut s = match &a.out_columns {
            Some(c) => TextImuSpec::new(
                ColumnMap::parse(c)
                    .map_err(anyhow::Error::msg)
                    .context("--out-columns")?,
            ),
            None => TextImuSpec::si(out_kind),
        };
        s.gyro_unit = a.out_gyro_unit;
        s.accel_unit = a.out_accel_unit;
        s.time = a.out_time;
        s.delimiter = a.out_delimiter;
        Ok(s)
    });
    let out_spec = out_spec.transpose()?;
    if a.out_columns.is_some() && out_spec.is_none() {
        bail!("--out-columns goes with --to text");
    }
    let to = format(&a.to, out_spec, (a.imr_gyro_scale, a.imr_accel_scale))?;
    if temp.is_some() && !carries_temperature(&to) {
        eprintln!(
            "{}: the temperature column is left out: {} holds none{}",
            a.output.display(),
            a.to,
            if a.to == "text" {
                " (add temp_c to --out-columns)"
            } else {
                ""
            }
        );
    }
    write_any_with(&a.output, &series, temp.as_deref(), &to, a.kind)
        .with_context(|| format!("writing {} as {}", a.output.display(), a.to))?;
    eprintln!(
        "{} samples ({:.3} Hz nominal) from {} to {}",
        series.len(),
        report.rate_hz,
        a.input.display(),
        a.output.display()
    );
    Ok(())
}
