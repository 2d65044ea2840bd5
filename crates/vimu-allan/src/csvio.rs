//! A strict reader for static IMU recordings in CSV (optionally gzip-compressed).
//!
//! Default layout: the ADIS16405 files of `shared/data/real/adis16405-static`, header
//! `t_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2`. Other
//! layouts: name the columns and their units in [`CsvLayout`]. Lines starting with `#`
//! before the header and blank lines are skipped. Every problem is reported with the file
//! and the 1-based line number.

use std::path::Path;

use vimu_io::rows::{MappedRows, RowFormat, RowProblem, map_rows};
use vimu_io::text::{Delimiter, data_line, header_and_body, read_text};

use crate::error::{AllanError, Result};

/// Where the columns are and what units they carry.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvLayout {
    /// Time column; `None` when the file has none (then `rate_hz` is required).
    pub time_col: Option<String>,
    /// Gyro x, y, z columns.
    pub gyro_cols: [String; 3],
    /// Accelerometer x, y, z columns.
    pub accel_cols: [String; 3],
    /// Temperature column (°C), read when the header has it: reported beside the analysis,
    /// never fitted as an inertial channel. `None`: ignored.
    pub temp_col: Option<String>,
    /// Multiply time values by this to get seconds.
    pub time_to_s: f64,
    /// Multiply gyro values by this to get rad/s.
    pub gyro_to_rad_s: f64,
    /// Multiply accelerometer values by this to get m/s².
    pub accel_to_m_s2: f64,
    /// Sample rate (Hz) when there is no time column; with one, a given rate must agree.
    pub rate_hz: Option<f64>,
    /// Read at most this many data rows.
    pub max_rows: Option<usize>,
    /// Largest allowed relative deviation of a time step from the first one.
    pub dt_tolerance: f64,
}

impl Default for CsvLayout {
    fn default() -> Self {
        CsvLayout {
            time_col: Some("t_s".into()),
            gyro_cols: [
                "gyro_x_rad_s".into(),
                "gyro_y_rad_s".into(),
                "gyro_z_rad_s".into(),
            ],
            accel_cols: ["acc_x_m_s2".into(), "acc_y_m_s2".into(), "acc_z_m_s2".into()],
            temp_col: Some("temp_c".into()),
            time_to_s: 1.0,
            gyro_to_rad_s: 1.0,
            accel_to_m_s2: 1.0,
            rate_hz: None,
            max_rows: None,
            dt_tolerance: 0.01,
        }
    }
}

/// A static IMU recording in SI.
#[derive(Clone, Debug, PartialEq)]
pub struct ImuTable {
    /// Sample rate (Hz), from the time stamps or the layout.
    pub rate_hz: f64,
    /// Gyro x, y, z (rad/s).
    pub gyro: [Vec<f64>; 3],
    /// Accelerometer x, y, z (m/s²).
    pub accel: [Vec<f64>; 3],
    /// The unit's reported temperature (°C), where the file has the layout's column.
    pub temp_c: Option<Vec<f64>>,
}

/// What a recording's temperature channel did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TemperatureSummary {
    pub samples: usize,
    pub mean_c: f64,
    pub min_c: f64,
    pub max_c: f64,
    /// Mean over the first and the last minute (or tenth of the run, if shorter).
    pub first_c: f64,
    pub last_c: f64,
}

impl TemperatureSummary {
    pub fn of(temp: &[f64], rate_hz: f64) -> Option<Self> {
        if temp.is_empty() {
            return None;
        }
        let n = temp.len();
        let edge = ((60.0 * rate_hz) as usize).clamp(1, n.div_ceil(10));
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        Some(TemperatureSummary {
            samples: n,
            mean_c: mean(temp),
            min_c: temp.iter().cloned().fold(f64::INFINITY, f64::min),
            max_c: temp.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            first_c: mean(&temp[..edge]),
            last_c: mean(&temp[n - edge..]),
        })
    }

    /// One line for the console.
    pub fn line(&self) -> String {
        format!(
            "temperature: {} samples, mean {:.2} °C, range {:.2} .. {:.2} °C, first minute {:.2} °C, last minute {:.2} °C (not fitted)",
            self.samples, self.mean_c, self.min_c, self.max_c, self.first_c, self.last_c
        )
    }
}

impl ImuTable {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.gyro[0].len()
    }
    /// No samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The six channels in the order gyro x, y, z, accel x, y, z.
    pub fn channels(&self) -> [&[f64]; 6] {
        [
            &self.gyro[0],
            &self.gyro[1],
            &self.gyro[2],
            &self.accel[0],
            &self.accel[1],
            &self.accel[2],
        ]
    }
}

/// The data lines up to and with the `n`-th (blank and `#` lines are not data), so that
/// nothing beyond the rows wanted is parsed or judged.
fn first_rows(body: &str, n: usize) -> &str {
    let mut seen = 0;
    let mut end = 0;
    for l in body.split_inclusive('\n') {
        if seen == n {
            break;
        }
        end += l.len();
        if data_line(l.trim_end_matches(['\n', '\r']), &['#']).is_some() {
            seen += 1;
        }
    }
    &body[..end]
}

/// Where the layout's columns are in a file's header.
struct Columns {
    header: Vec<String>,
    header_line: usize,
    time: Option<usize>,
    /// Gyro x, y, z, then accelerometer x, y, z.
    channels: [usize; 6],
    temp: Option<usize>,
}

impl Columns {
    fn find(
        header: &str,
        header_line: usize,
        layout: &CsvLayout,
        err: &impl Fn(usize, String) -> AllanError,
    ) -> Result<Self> {
        let header: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
        let find = |name: &str| {
            header.iter().position(|h| h == name).ok_or_else(|| {
                err(
                    header_line,
                    format!("column '{name}' not in header (columns: {})", header.join(",")),
                )
            })
        };
        let time = layout.time_col.as_deref().map(find).transpose()?;
        let mut channels = [0usize; 6];
        for (k, name) in layout
            .gyro_cols
            .iter()
            .chain(layout.accel_cols.iter())
            .enumerate()
        {
            channels[k] = find(name)?;
        }
        let temp = layout
            .temp_col
            .as_deref()
            .and_then(|name| header.iter().position(|h| h == name));
        Ok(Columns {
            header,
            header_line,
            time,
            channels,
            temp,
        })
    }

    /// The fields read from each row: time (if any), the six channels, temperature (if any).
    fn read(&self) -> Vec<usize> {
        self.time
            .into_iter()
            .chain(self.channels)
            .chain(self.temp)
            .collect()
    }

    /// The words for a line that did not parse.
    fn problem(&self, p: &RowProblem) -> String {
        match p {
            RowProblem::NonNumeric { field, text } => {
                format!("column '{}': '{text}' is not a number", self.header[*field])
            }
            RowProblem::Short { found, .. } | RowProblem::Long { found, .. } => {
                format!("{found} fields, header has {}", self.header.len())
            }
        }
    }
}

/// The time stamps' checks: increasing, and every step within the tolerance of the first.
#[derive(Default)]
struct Stamps {
    first: f64,
    prev: f64,
    first_step: f64,
    n: usize,
}

impl Stamps {
    fn push(&mut self, t: f64, tolerance: f64) -> std::result::Result<(), String> {
        if self.n == 0 {
            self.first = t;
        } else {
            let dt = t - self.prev;
            if dt <= 0.0 {
                return Err(format!("time {t} s does not increase (previous {} s)", self.prev));
            }
            if self.n == 1 {
                self.first_step = dt;
            } else if ((dt - self.first_step) / self.first_step).abs() > tolerance {
                return Err(format!(
                    "irregular time step {dt} s (first step {} s, tolerance {} %)",
                    self.first_step,
                    tolerance * 100.0
                ));
            }
        }
        self.prev = t;
        self.n += 1;
        Ok(())
    }
}

fn check_layout(layout: &CsvLayout) -> Result<()> {
    if let Some(r) = layout.rate_hz
        && !(r.is_finite() && r > 0.0)
    {
        return Err(AllanError::param("rate_hz", format!("must be > 0, got {r}")));
    }
    if layout.time_col.is_none() && layout.rate_hz.is_none() {
        return Err(AllanError::param(
            "rate_hz",
            "needed when the file has no time column",
        ));
    }
    Ok(())
}

/// Read a recording (through vimu-io's text reader: gzip, line numbers, every core).
pub fn read_imu_csv(path: impl AsRef<Path>, layout: &CsvLayout) -> Result<ImuTable> {
    let path = path.as_ref();
    let err = |line: usize, problem: String| AllanError::File {
        file: path.to_path_buf(),
        line,
        problem,
    };
    check_layout(layout)?;
    let text = read_text(path)?;
    let (header, body, first_line) = header_and_body(&text, &['#']);
    let Some((header_line, header)) = header else {
        return Err(err(0, "no header and no data rows".into()));
    };
    let cols = Columns::find(header, header_line, layout, &err)?;
    let read = cols.read();
    let body = layout.max_rows.map_or(body, |m| first_rows(body, m));
    // A row: its line and up to eight values (time, six channels, temperature).
    let rows = map_rows(
        body,
        first_line,
        &RowFormat {
            comments: &['#'],
            delim: Delimiter::Comma,
            columns: &read,
            n_fields: Some(cols.header.len()),
        },
        |line, v| {
            let mut a = [0.0; 8];
            a[..v.len()].copy_from_slice(v);
            (line, a)
        },
    );
    // The last line, for a file with too few rows (counting costs a pass over the text).
    let last_line = if rows.rows() < 3 {
        cols.header_line + body.lines().count()
    } else {
        0
    };
    drop(text);
    let table = collect(&rows, &cols, &read, layout, &err)?;
    let n = rows.rows();
    if n < 3 {
        return Err(err(
            last_line,
            match n {
                0 => "no data rows".into(),
                _ => format!("only {n} data rows; need at least 3"),
            },
        ));
    }
    let rate_hz = match (&table.stamps, layout.rate_hz) {
        (Some(stamps), given) => {
            let r = (n - 1) as f64 / (stamps.prev - stamps.first);
            if let Some(g) = given
                && ((r - g) / g).abs() > layout.dt_tolerance
            {
                return Err(err(
                    0,
                    format!("time stamps give {r} Hz, but rate {g} Hz was given"),
                ));
            }
            r
        }
        (None, given) => {
            given.ok_or_else(|| AllanError::param("rate_hz", "needed when the file has no time column"))?
        }
    };
    let [g0, g1, g2, a0, a1, a2] = table.channels;
    Ok(ImuTable {
        rate_hz,
        gyro: [g0, g1, g2],
        accel: [a0, a1, a2],
        temp_c: cols.temp.map(|_| table.temps),
    })
}

/// A recording's rows in SI, and its time stamps' summary.
struct Collected {
    channels: [Vec<f64>; 6],
    temps: Vec<f64>,
    stamps: Option<Stamps>,
}

/// The rows in SI, after the first defect in file order is reported: a line that did not
/// parse, a value that is not finite, or a time stamp out of step.
fn collect(
    rows: &MappedRows<(usize, [f64; 8])>,
    cols: &Columns,
    read: &[usize],
    layout: &CsvLayout,
    err: &impl Fn(usize, String) -> AllanError,
) -> Result<Collected> {
    let scales = [
        layout.gyro_to_rad_s,
        layout.gyro_to_rad_s,
        layout.gyro_to_rad_s,
        layout.accel_to_m_s2,
        layout.accel_to_m_s2,
        layout.accel_to_m_s2,
    ];
    let n = rows.rows();
    let mut out: [Vec<f64>; 6] = std::array::from_fn(|_| Vec::with_capacity(n));
    let mut temps = Vec::with_capacity(if cols.temp.is_some() { n } else { 0 });
    let mut stamps = cols.time.map(|_| Stamps::default());
    let first_problem = rows
        .problems()
        .first()
        .map(|(_, line, p)| (*line, cols.problem(p)));
    let off = usize::from(cols.time.is_some());
    for &(lineno, ref a) in rows.iter() {
        if let Some((line, what)) = first_problem.as_ref().filter(|(l, _)| *l < lineno) {
            return Err(err(*line, what.clone()));
        }
        let v = &a[..read.len()];
        if let Some(k) = v.iter().position(|x| !x.is_finite()) {
            return Err(err(
                lineno,
                format!(
                    "column '{}': value '{}' is not finite",
                    cols.header[read[k]], v[k]
                ),
            ));
        }
        if let Some(st) = stamps.as_mut() {
            st.push(v[0] * layout.time_to_s, layout.dt_tolerance)
                .map_err(|what| err(lineno, what))?;
        }
        for k in 0..6 {
            out[k].push(v[off + k] * scales[k]);
        }
        if cols.temp.is_some() {
            temps.push(v[off + 6]);
        }
    }
    if let Some((line, what)) = first_problem {
        return Err(err(line, what));
    }
    Ok(Collected {
        channels: out,
        temps,
        stamps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn write(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("vimu-allan-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    const HEAD: &str = "t_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2\n";

    fn line_of(e: AllanError) -> (usize, String) {
        match e {
            AllanError::File { line, problem, .. } => (line, problem),
            other => panic!("unexpected {other}"),
        }
    }

    #[test]
    fn reads_plain_and_gzip() {
        let body = format!("{HEAD}0.00,1,2,3,4,5,6\n0.01,1,2,3,4,5,6\n0.02,1,2,3,4,5,7\n");
        let p = write("ok.csv", &body);
        let t = read_imu_csv(&p, &CsvLayout::default()).unwrap();
        assert_eq!(t.len(), 3);
        assert!((t.rate_hz - 100.0).abs() < 1e-9);
        assert_eq!(t.accel[2], vec![6.0, 6.0, 7.0]);
        let gz = p.with_extension("csv.gz");
        let mut enc =
            flate2::write::GzEncoder::new(std::fs::File::create(&gz).unwrap(), flate2::Compression::fast());
        std::io::Write::write_all(&mut enc, body.as_bytes()).unwrap();
        enc.finish().unwrap();
        assert_eq!(read_imu_csv(&gz, &CsvLayout::default()).unwrap(), t);
    }

    #[test]
    fn bad_files_name_the_line() {
        let l = CsvLayout::default();
        let (line, p) = line_of(read_imu_csv(write("e.csv", HEAD), &l).unwrap_err());
        assert_eq!(line, 1);
        assert!(p.contains("no data rows"));
        let nan = format!("{HEAD}0.00,1,2,3,4,5,6\n0.01,1,NaN,3,4,5,6\n0.02,1,2,3,4,5,6\n");
        let (line, p) = line_of(read_imu_csv(write("n.csv", &nan), &l).unwrap_err());
        assert_eq!(line, 3);
        assert!(p.contains("gyro_y_rad_s"), "{p}");
        let back = format!("{HEAD}0.00,1,2,3,4,5,6\n0.01,1,2,3,4,5,6\n0.005,1,2,3,4,5,6\n");
        let (line, p) = line_of(read_imu_csv(write("b.csv", &back), &l).unwrap_err());
        assert_eq!((line, p.contains("does not increase")), (4, true));
        let irr = format!("{HEAD}0.00,1,2,3,4,5,6\n0.01,1,2,3,4,5,6\n0.03,1,2,3,4,5,6\n");
        let (line, p) = line_of(read_imu_csv(write("i.csv", &irr), &l).unwrap_err());
        assert_eq!((line, p.contains("irregular")), (4, true));
        let cols = "t,gx,gy,gz,ax,ay,az\n0,1,2,3,4,5,6\n";
        let (line, p) = line_of(read_imu_csv(write("c.csv", cols), &l).unwrap_err());
        assert_eq!((line, p.contains("'t_s' not in header")), (1, true));
        let short = format!("{HEAD}0.00,1,2,3,4,5\n");
        let (line, _) = line_of(read_imu_csv(write("s.csv", &short), &l).unwrap_err());
        assert_eq!(line, 2);
    }

    #[test]
    fn a_temperature_column_is_read_apart_from_the_inertial_channels() {
        let body = "t_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2,temp_c\n\
                    0.0,1,2,3,4,5,6,20.5\n0.1,1,2,3,4,5,6,21.0\n0.2,1,2,3,4,5,6,21.5\n0.3,1,2,3,4,5,6,x\n";
        let e = read_imu_csv(write("temp_bad.csv", body), &CsvLayout::default()).unwrap_err();
        assert_eq!(line_of(e).0, 5);
        let good: String = body.lines().take(4).map(|l| format!("{l}\n")).collect();
        let t = read_imu_csv(write("temp.csv", &good), &CsvLayout::default()).unwrap();
        assert_eq!(t.temp_c.as_deref(), Some(&[20.5, 21.0, 21.5][..]));
        assert_eq!(t.accel[2], vec![6.0; 3]);
        let s = TemperatureSummary::of(t.temp_c.as_deref().unwrap(), t.rate_hz).unwrap();
        assert_eq!((s.min_c, s.max_c, s.first_c, s.last_c), (20.5, 21.5, 20.5, 21.5));
        assert!((s.mean_c - 21.0).abs() < 1e-12);
    }

    #[test]
    fn other_layout_with_units_and_no_time() {
        let body = "# comment\ngx,gy,gz,ax,ay,az\n1,0,0,1,0,0\n2,0,0,1,0,0\n3,0,0,1,0,0\n";
        let l = CsvLayout {
            time_col: None,
            gyro_cols: ["gx".into(), "gy".into(), "gz".into()],
            accel_cols: ["ax".into(), "ay".into(), "az".into()],
            gyro_to_rad_s: std::f64::consts::PI / 180.0,
            accel_to_m_s2: crate::units::G0,
            rate_hz: Some(50.0),
            ..CsvLayout::default()
        };
        let t = read_imu_csv(write("o.csv", body), &l).unwrap();
        assert_eq!(t.rate_hz, 50.0);
        assert!(t.temp_c.is_none());
        assert!((t.gyro[0][2] - 3.0 * std::f64::consts::PI / 180.0).abs() < 1e-15);
        assert!((t.accel[0][0] - 9.80665).abs() < 1e-12);
        let no_rate = CsvLayout { rate_hz: None, ..l };
        assert!(read_imu_csv(write("o2.csv", body), &no_rate).is_err());
    }
}
