//! Generic delimited text IMU files (CSV, whitespace, semicolon, tab; optionally gzipped):
//! a column map, units and a time scale say how to read them.
//!
//! Column map: one name per file column, in order. `t` (time), `week` (GPS week, with
//! `time = week-sow`), `dt` (increment interval), `gyro_x|y|z` and `acc_x|y|z` (rates) or
//! `dtheta_x|y|z` and `dvel_x|y|z` (increments), `temp_c` (the unit's temperature, °C;
//! also `temp`, `temperature`), `_` for a column to ignore. A leading `-`
//! negates the channel (axis flips). Example for the car file:
//! `t,acc_x,acc_y,acc_z,gyro_x,gyro_y,gyro_z`.

use std::path::Path;

use serde::{Deserialize, Serialize};
use vimu_core::ImuSeries;

use crate::error::{Error, Result};
use crate::rows::{RowFormat, map_rows};
use crate::sequence::{ImuFile, ImuKind};
use crate::text::{Delimiter, exact_preimage, fmt_f64, header_and_body, parse_f64, read_text};
use crate::time::{GPS_EPOCH_UNIX_S, gps_to_week_sow, week_sow_to_gps};
use crate::validate::{Checker, FindingKind, G0, ImuRow, ValidationConfig, ValidationReport, check_imu_rows};

/// What one file column holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Column {
    Skip,
    Time,
    Week,
    Dt,
    /// The unit's reported temperature, °C.
    Temperature,
    /// Gyro channel (rate or angle increment), axis 0..3, negated.
    Gyro(u8, bool),
    /// Accelerometer channel (specific force or velocity increment), axis 0..3, negated.
    Accel(u8, bool),
}

/// The columns of a file and the IMU kind they imply.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ColumnMap {
    pub columns: Vec<Column>,
    pub kind: ImuKind,
}

const AXES: [&str; 3] = ["x", "y", "z"];

impl ColumnMap {
    /// Parses `t,gyro_x,...` (see the module documentation).
    pub fn parse(spec: &str) -> std::result::Result<ColumnMap, String> {
        let mut columns = Vec::new();
        let mut kind: Option<ImuKind> = None;
        for raw in spec.split(',').map(str::trim) {
            let (neg, name) = match raw.strip_prefix('-') {
                Some(n) => (true, n),
                None => (false, raw),
            };
            let name = name.to_ascii_lowercase();
            let simple = match name.as_str() {
                "_" | "skip" | "" => Some(Column::Skip),
                "t" | "time" => Some(Column::Time),
                "week" => Some(Column::Week),
                "dt" => Some(Column::Dt),
                "temp_c" | "temp" | "temperature" => Some(Column::Temperature),
                _ => None,
            };
            let col = if let Some(c) = simple {
                if neg {
                    return Err(format!("column {raw:?}: only IMU channels can be negated"));
                }
                c
            } else {
                let (q, axis) = name
                    .rsplit_once('_')
                    .ok_or_else(|| format!("unknown column name {raw:?}"))?;
                let axis = AXES
                    .iter()
                    .position(|a| *a == axis)
                    .ok_or_else(|| format!("column {raw:?}: axis must be x, y or z"))?
                    as u8;
                let (c, k) = match q {
                    "gyro" => (Column::Gyro(axis, neg), ImuKind::Rates),
                    "acc" => (Column::Accel(axis, neg), ImuKind::Rates),
                    "dtheta" => (Column::Gyro(axis, neg), ImuKind::Increments),
                    "dvel" => (Column::Accel(axis, neg), ImuKind::Increments),
                    _ => return Err(format!("unknown column name {raw:?}")),
                };
                if kind.is_some_and(|have| have != k) {
                    return Err("columns mix rates (gyro_, acc_) and increments (dtheta_, dvel_)".into());
                }
                kind = Some(k);
                c
            };
            columns.push(col);
        }
        let kind = kind.ok_or("no IMU channels in the column map")?;
        let map = ColumnMap { columns, kind };
        map.check()?;
        Ok(map)
    }

    fn count(&self, c: impl Fn(&Column) -> bool) -> usize {
        self.columns.iter().filter(|x| c(x)).count()
    }

    fn check(&self) -> std::result::Result<(), String> {
        if self.count(|c| *c == Column::Time) != 1 {
            return Err("the column map needs exactly one time column `t`".into());
        }
        for (n, what) in [
            (self.count(|c| *c == Column::Week), "week"),
            (self.count(|c| *c == Column::Dt), "dt"),
            (self.count(|c| *c == Column::Temperature), "temp_c"),
        ] {
            if n > 1 {
                return Err(format!("column `{what}` appears {n} times"));
            }
        }
        for a in 0..3u8 {
            let g = self.count(|c| matches!(c, Column::Gyro(x, _) if *x == a));
            let f = self.count(|c| matches!(c, Column::Accel(x, _) if *x == a));
            if g != 1 || f != 1 {
                return Err(format!(
                    "each of the six IMU channels must appear once (axis {})",
                    AXES[a as usize]
                ));
            }
        }
        if self.kind == ImuKind::Rates && self.count(|c| *c == Column::Dt) > 0 {
            return Err("`dt` goes with increment columns (dtheta_, dvel_)".into());
        }
        Ok(())
    }

    fn find(&self, c: Column) -> Option<usize> {
        self.columns.iter().position(|x| *x == c)
    }

    fn channel(&self, gyro: bool, axis: u8) -> (usize, bool) {
        self.columns
            .iter()
            .enumerate()
            .find_map(|(i, c)| match (*c, gyro) {
                (Column::Gyro(a, n), true) | (Column::Accel(a, n), false) if a == axis => Some((i, n)),
                _ => None,
            })
            .expect("checked map has every channel")
    }

    /// The map as text, as [`ColumnMap::parse`] reads it.
    pub fn to_spec(&self) -> String {
        let inc = self.kind == ImuKind::Increments;
        self.columns
            .iter()
            .map(|c| match *c {
                Column::Skip => "_".to_string(),
                Column::Time => "t".into(),
                Column::Week => "week".into(),
                Column::Dt => "dt".into(),
                Column::Temperature => "temp_c".into(),
                Column::Gyro(a, n) => format!(
                    "{}{}_{}",
                    if n { "-" } else { "" },
                    if inc { "dtheta" } else { "gyro" },
                    AXES[a as usize]
                ),
                Column::Accel(a, n) => format!(
                    "{}{}_{}",
                    if n { "-" } else { "" },
                    if inc { "dvel" } else { "acc" },
                    AXES[a as usize]
                ),
            })
            .collect::<Vec<_>>()
            .join(",")
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AngleUnit {
    /// rad/s (rates) or rad (increments).
    #[default]
    Rad,
    /// deg/s or deg.
    Deg,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AccelUnit {
    /// m/s² (rates) or m/s (increments).
    #[default]
    MS2,
    /// g (9.80665 m/s²) or g·s.
    G,
}

/// How the time column is to be read; everything absolute becomes GPS seconds since the
/// GPS epoch (1980-01-06).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeInput {
    /// Seconds (times `time_unit_s`), kept as they are.
    #[default]
    Seconds,
    /// A `week` column plus seconds of week.
    WeekSow,
    /// Seconds since 1970-01-01 counted on the GPS scale (no leap seconds).
    UnixGpst,
}

/// Whether the first data line is a header.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeaderMode {
    /// A header when any of its fields is not a number.
    #[default]
    Auto,
    Present,
    Absent,
}

/// Everything needed to read or write a generic text IMU file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TextImuSpec {
    pub columns: ColumnMap,
    pub delimiter: Delimiter,
    pub header: HeaderMode,
    /// Characters that start a comment line.
    pub comments: String,
    pub gyro_unit: AngleUnit,
    pub accel_unit: AccelUnit,
    pub time: TimeInput,
    /// Seconds per unit of the time column (1e-9 for nanoseconds).
    pub time_unit_s: f64,
}

impl TextImuSpec {
    /// A spec with SI units, seconds, automatic delimiter and header.
    pub fn new(columns: ColumnMap) -> Self {
        TextImuSpec {
            columns,
            delimiter: Delimiter::Auto,
            header: HeaderMode::Auto,
            comments: "#%".into(),
            gyro_unit: AngleUnit::Rad,
            accel_unit: AccelUnit::MS2,
            time: TimeInput::Seconds,
            time_unit_s: 1.0,
        }
    }

    /// The shared ADIS16405 files: `t_s,gyro_*_rad_s,acc_*_m_s2` (also the sequence rate file).
    pub fn adis_csv() -> Self {
        Self::new(ColumnMap::parse("t,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z").expect("valid map"))
    }

    /// The shared RTKLIB car IMU file: Unix-style GPST, accelerometer before gyro.
    pub fn rtklib_car_csv() -> Self {
        let mut s =
            Self::new(ColumnMap::parse("t,acc_x,acc_y,acc_z,gyro_x,gyro_y,gyro_z").expect("valid map"));
        s.time = TimeInput::UnixGpst;
        s
    }

    /// KF-GINS IMU file: `sow dtheta(3) dvel(3)`, whitespace, rad and m/s, no header.
    pub fn kf_gins() -> Self {
        let mut s = Self::new(
            ColumnMap::parse("t,dtheta_x,dtheta_y,dtheta_z,dvel_x,dvel_y,dvel_z").expect("valid map"),
        );
        s.delimiter = Delimiter::Whitespace;
        s.header = HeaderMode::Absent;
        s
    }

    fn gyro_factor(&self) -> f64 {
        match self.gyro_unit {
            AngleUnit::Rad => 1.0,
            AngleUnit::Deg => std::f64::consts::PI / 180.0,
        }
    }

    fn accel_factor(&self) -> f64 {
        match self.accel_unit {
            AccelUnit::MS2 => 1.0,
            AccelUnit::G => G0,
        }
    }

    fn check(&self) -> Result<()> {
        let has_week = self.columns.find(Column::Week).is_some();
        if (self.time == TimeInput::WeekSow) != has_week {
            return Err(Error::Options(
                "time week-sow and a `week` column go together".into(),
            ));
        }
        if !(self.time_unit_s.is_finite() && self.time_unit_s > 0.0) {
            return Err(Error::Options(format!(
                "time unit {} s is not positive",
                self.time_unit_s
            )));
        }
        Ok(())
    }
}

/// Reads a generic text IMU file through the validation pass.
pub fn read_text_imu(
    path: impl AsRef<Path>,
    spec: &TextImuSpec,
    cfg: &ValidationConfig,
) -> Result<(ImuSeries, ValidationReport)> {
    read_text_imu_full(path, spec, cfg).map(|f| (f.series, f.report))
}

/// As [`read_text_imu`], keeping a `temp_c` column of the map.
pub fn read_text_imu_full(
    path: impl AsRef<Path>,
    spec: &TextImuSpec,
    cfg: &ValidationConfig,
) -> Result<ImuFile> {
    let path = path.as_ref();
    spec.check()?;
    let text = read_text(path)?;
    let mut ck = Checker::new(path, cfg);
    let comments: Vec<char> = spec.comments.chars().collect();
    let (first, after_first, second_line) = header_and_body(&text, &comments);
    let Some((_, first)) = first else {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "no data lines".into()));
    };
    let delim = spec.delimiter.resolve(first);
    let mut fields = Vec::new();
    let is_header = match spec.header {
        HeaderMode::Present => true,
        HeaderMode::Absent => false,
        HeaderMode::Auto => {
            delim.split(first, &mut fields);
            fields.iter().any(|f| parse_f64(f).is_none())
        }
    };
    let (body, first_line) = if is_header {
        (after_first, second_line)
    } else {
        (text.as_str(), 1)
    };
    let map = &spec.columns;
    let inc = map.kind == ImuKind::Increments;
    let t_col = map.find(Column::Time).expect("checked");
    let week_col = map.find(Column::Week);
    let dt_col = map.find(Column::Dt);
    let temp_col = map.find(Column::Temperature);
    let chans: Vec<(usize, bool)> = (0..3)
        .map(|a| map.channel(true, a))
        .chain((0..3).map(|a| map.channel(false, a)))
        .collect();
    // idx: t, 6 channels, then week and dt when present.
    let mut idx: Vec<usize> = vec![t_col];
    idx.extend(chans.iter().map(|c| c.0));
    idx.extend(week_col);
    idx.extend(dt_col);
    idx.extend(temp_col);
    let dt_at = 7 + usize::from(week_col.is_some());
    let (gf, af, tu) = (spec.gyro_factor(), spec.accel_factor(), spec.time_unit_s);
    let width = idx.len();
    let parsed = map_rows(
        body,
        first_line,
        &RowFormat {
            comments: &comments,
            delim,
            columns: &idx,
            n_fields: None,
        },
        |ln, v| {
            let ch = |k: usize, f: f64| {
                let x = v[1 + k] * f;
                if chans[k].1 { -x } else { x }
            };
            let raw_t = if tu == 1.0 { v[0] } else { v[0] * tu };
            let t = match spec.time {
                TimeInput::Seconds => raw_t,
                TimeInput::WeekSow => week_sow_to_gps(v[7], raw_t),
                TimeInput::UnixGpst => raw_t - GPS_EPOCH_UNIX_S,
            };
            let dt = match dt_col {
                Some(_) => v[dt_at] * tu,
                None => f64::NAN,
            };
            ImuRow {
                line: ln,
                t,
                dt,
                g: [ch(0, gf), ch(1, gf), ch(2, gf)],
                a: [ch(3, af), ch(4, af), ch(5, af)],
                temp: temp_col.map(|_| v[width - 1]),
            }
        },
    );
    drop(text);
    let rows = parsed.checked(&mut ck)?;
    if ck.report.rows_read == 0 {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "header but no data rows".into()));
    }
    let rows = check_imu_rows(rows, inc, dt_col.is_none(), &mut ck)?;
    let n = rows.len();
    let temp_c = crate::sequence::rows_temperature(&rows);
    Ok(ImuFile {
        series: crate::sequence::rows_to_series(rows, map.kind),
        temp_c,
        report: ck.finish(n),
    })
}

/// Writes a series as a generic text file (gzipped when the name ends in `.gz`); the header
/// line holds the column map when `spec.header` is not `Absent`. With SI units and time in
/// seconds the values read back bit-identical; unit conversions are written so that reading
/// reproduces the value exactly wherever an f64 in the file unit can (else within one ulp).
pub fn write_text_imu(path: impl AsRef<Path>, series: &ImuSeries, spec: &TextImuSpec) -> Result<()> {
    write_text_imu_with(path, series, None, spec)
}

/// As [`write_text_imu`], with the temperatures (°C, one per sample) a `temp_c` column of the
/// map needs.
pub fn write_text_imu_with(
    path: impl AsRef<Path>,
    series: &ImuSeries,
    temp_c: Option<&[f64]>,
    spec: &TextImuSpec,
) -> Result<()> {
    let path = path.as_ref();
    spec.check()?;
    let map = &spec.columns;
    let temp = match (map.find(Column::Temperature), temp_c) {
        (None, _) => None,
        (Some(_), None) => {
            return Err(Error::Options(
                "the column map has temp_c but the input has no temperature".into(),
            ));
        }
        (Some(_), Some(t)) if t.len() != series.len() => {
            return Err(Error::Options(format!(
                "{} temperatures for {} samples",
                t.len(),
                series.len()
            )));
        }
        (Some(_), Some(t)) => Some(t),
    };
    if ImuKind::of(series) != map.kind {
        return Err(Error::Options(format!(
            "the column map is for {:?} but the series holds {:?}",
            map.kind,
            ImuKind::of(series)
        )));
    }
    let sep = match spec.delimiter {
        Delimiter::Comma | Delimiter::Auto => ",",
        Delimiter::Whitespace => " ",
        Delimiter::Semicolon => ";",
        Delimiter::Tab => "\t",
    };
    let mut out = String::with_capacity(series.len() * 120);
    if spec.header != HeaderMode::Absent {
        out.push_str(&map.to_spec().replace(',', sep));
        out.push('\n');
    }
    let (gf, af, tu) = (spec.gyro_factor(), spec.accel_factor(), spec.time_unit_s);
    let rows: Vec<(f64, f64, [f64; 3], [f64; 3])> = match series {
        ImuSeries::Rates(v) => v
            .iter()
            .map(|s| (s.t, f64::NAN, s.gyro.into(), s.accel.into()))
            .collect(),
        ImuSeries::Increments(v) => v
            .iter()
            .map(|s| (s.t, s.dt, s.dtheta.into(), s.dvel.into()))
            .collect(),
    };
    let enc = |x: f64, f: f64, neg: bool| {
        let x = if neg { -x } else { x };
        if f == 1.0 {
            x
        } else {
            exact_preimage(x, x / f, |v| v * f)
        }
    };
    for (k, (t, dt, g, a)) in rows.into_iter().enumerate() {
        let (week, t_file) = match spec.time {
            TimeInput::Seconds => (f64::NAN, t),
            TimeInput::WeekSow => gps_to_week_sow(t),
            TimeInput::UnixGpst => (
                f64::NAN,
                exact_preimage(t, t + GPS_EPOCH_UNIX_S, |u| u - GPS_EPOCH_UNIX_S),
            ),
        };
        for (i, c) in map.columns.iter().enumerate() {
            if i > 0 {
                out.push_str(sep);
            }
            let val = match *c {
                Column::Skip => 0.0,
                Column::Time => enc(t_file, tu, false),
                Column::Week => week,
                Column::Dt => enc(dt, tu, false),
                Column::Temperature => temp.map_or(f64::NAN, |v| v[k]),
                Column::Gyro(ax, n) => enc(g[ax as usize], gf, n),
                Column::Accel(ax, n) => enc(a[ax as usize], af, n),
            };
            fmt_f64(&mut out, val);
        }
        out.push('\n');
    }
    write_maybe_gz(path, out.as_bytes())
}

/// Writes bytes atomically, gzipped when the file name ends in `.gz`.
pub(crate) fn write_maybe_gz(path: &Path, bytes: &[u8]) -> Result<()> {
    if path.extension().is_some_and(|e| e == "gz") {
        use std::io::Write as _;
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        enc.write_all(bytes).map_err(|e| Error::io(path, e))?;
        let gz = enc.finish().map_err(|e| Error::io(path, e))?;
        crate::text::write_atomic(path, &gz)
    } else {
        crate::text::write_atomic(path, bytes)
    }
}

macro_rules! from_str_names {
    ($t:ty, $what:literal, $($($name:literal)|+ => $v:expr),+ $(,)?) => {
        impl std::str::FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> std::result::Result<Self, String> {
                match s.to_ascii_lowercase().as_str() {
                    $($($name)|+ => Ok($v),)+
                    _ => Err(format!(concat!("unknown ", $what, " {:?}; one of: {}"), s, [$($($name),+),+].join(", "))),
                }
            }
        }
    };
}

from_str_names!(AngleUnit, "gyro unit", "rad" | "rad/s" => AngleUnit::Rad, "deg" | "deg/s" => AngleUnit::Deg);
from_str_names!(AccelUnit, "accelerometer unit", "m/s2" | "mps2" | "m/s^2" => AccelUnit::MS2, "g" => AccelUnit::G);
from_str_names!(TimeInput, "time scale", "seconds" | "s" => TimeInput::Seconds, "week-sow" => TimeInput::WeekSow, "unix-gpst" => TimeInput::UnixGpst);
from_str_names!(HeaderMode, "header mode", "auto" => HeaderMode::Auto, "present" | "yes" => HeaderMode::Present, "absent" | "no" => HeaderMode::Absent);
from_str_names!(Delimiter, "delimiter", "comma" | "," => Delimiter::Comma, "whitespace" | "space" => Delimiter::Whitespace, "semicolon" | ";" => Delimiter::Semicolon, "tab" => Delimiter::Tab, "auto" => Delimiter::Auto);
from_str_names!(ImuKind, "IMU kind", "rates" => ImuKind::Rates, "increments" => ImuKind::Increments);

/// A text IMU layout as a configuration file writes it (`vimu nav --config`'s `[imu.text]`):
/// the names `vimu convert --from text` takes on its command line, with the same defaults.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextImuOptions {
    /// Column map, e.g. `t,dtheta_x,dtheta_y,dtheta_z,dvel_x,dvel_y,dvel_z`.
    pub columns: String,
    #[serde(default, deserialize_with = "super::table::by_name")]
    pub gyro_unit: AngleUnit,
    #[serde(default, deserialize_with = "super::table::by_name")]
    pub accel_unit: AccelUnit,
    #[serde(default, deserialize_with = "super::table::by_name")]
    pub time: TimeInput,
    #[serde(default = "super::table::one")]
    pub time_unit_s: f64,
    #[serde(default = "super::table::auto", deserialize_with = "super::table::by_name")]
    pub delimiter: Delimiter,
    #[serde(default, deserialize_with = "super::table::by_name")]
    pub header: HeaderMode,
}

impl TextImuOptions {
    pub fn spec(&self) -> Result<TextImuSpec> {
        let mut s = TextImuSpec::new(
            ColumnMap::parse(&self.columns).map_err(|e| Error::Options(format!("columns: {e}")))?,
        );
        s.gyro_unit = self.gyro_unit;
        s.accel_unit = self.accel_unit;
        s.time = self.time;
        s.time_unit_s = self.time_unit_s;
        s.delimiter = self.delimiter;
        s.header = self.header;
        s.check()?;
        Ok(s)
    }
}

impl TextImuSpec {
    /// The default output map for a kind: `t,gyro_*,acc_*` or `t,dt,dtheta_*,dvel_*`.
    pub fn si(kind: ImuKind) -> Self {
        let map = match kind {
            ImuKind::Rates => "t,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z",
            ImuKind::Increments => "t,dt,dtheta_x,dtheta_y,dtheta_z,dvel_x,dvel_y,dvel_z",
        };
        let mut s = Self::new(ColumnMap::parse(map).expect("valid map"));
        s.delimiter = Delimiter::Comma;
        s
    }
}
