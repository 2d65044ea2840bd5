//! Wheel-speed (odometer) samples and the sequence `odometer.csv` file.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::rows::numeric_row;
use crate::text::{Delimiter, RowWriter, data_lines, match_header, read_text};
use crate::validate::{Action, Checker, FindingKind, ValidationConfig, order_and_rate};

/// The forward speed of the odometer's point (a wheel or the mean of an axle's wheels) at `t`,
/// m/s, negative when reversing.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OdometerSample {
    pub t: f64,
    pub speed: f64,
}

pub const ODOMETER_HEADER: &str = "t_s,speed_m_s";

/// `[odometer]` of `meta.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OdometerEntry {
    pub file: String,
    /// The point whose speed is measured (the rear axle centre for rear wheels), from the
    /// vehicle reference point, body frame, m. Also the point of the non-holonomic constraint.
    #[serde(default = "super::zero3")]
    pub lever_arm_m: [f64; 3],
    /// 1σ of a sample against the point's true speed (slip included), m/s, where known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std_m_s: Option<f64>,
}

/// Reads `odometer.csv` strictly: the header, two finite numbers a row, time increasing.
pub fn read_odometer(path: impl AsRef<Path>) -> Result<Vec<OdometerSample>> {
    let path = path.as_ref();
    let cfg = ValidationConfig::strict();
    let text = read_text(path)?;
    let mut ck = Checker::new(path, &cfg);
    let mut lines = data_lines(&text, &['#']);
    match_header(&ck, &mut lines, &[ODOMETER_HEADER])?;
    let (idx, mut v, mut f) = ([0usize, 1], [0.0; 2], Vec::with_capacity(3));
    let mut rows = Vec::new();
    for (ln, line) in lines {
        ck.report.rows_read += 1;
        if !numeric_row(&mut ck, ln, line, Delimiter::Comma, &idx, Some(2), &mut f, &mut v)? {
            continue;
        }
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            ck.defect(
                FindingKind::NonFinite,
                Some(ln),
                || format!("value {x}"),
                Action::Dropped,
            )?;
            continue;
        }
        rows.push((ln, OdometerSample { t: v[0], speed: v[1] }));
    }
    if ck.report.rows_read == 0 {
        return Err(ck.fatal(FindingKind::EmptyFile, None, "no data rows".into()));
    }
    order_and_rate(rows, |s| s.t, "odometer samples", &mut ck)
}

/// Writes odometer samples one by one into a temporary file renamed into place by `finish`.
pub struct OdometerWriter {
    w: RowWriter,
}

impl OdometerWriter {
    pub fn create(path: impl AsRef<Path>) -> Result<Self> {
        Ok(OdometerWriter {
            w: RowWriter::create(path.as_ref(), ODOMETER_HEADER)?,
        })
    }

    pub fn push(&mut self, s: &OdometerSample) -> Result<()> {
        self.w.nums(&[s.t, s.speed]);
        self.w.end_row()
    }

    pub fn finish(self) -> Result<PathBuf> {
        self.w.finish()
    }
}

pub fn write_odometer(path: impl AsRef<Path>, samples: &[OdometerSample]) -> Result<()> {
    let mut w = OdometerWriter::create(path)?;
    for s in samples {
        w.push(s)?;
    }
    w.finish().map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_errors_name_the_line() {
        let dir = std::env::temp_dir().join(format!("vimu-io-odo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("odometer.csv");
        let s = vec![
            OdometerSample { t: 0.0, speed: 1.25 },
            OdometerSample { t: 0.1, speed: -0.3 },
        ];
        write_odometer(&p, &s).unwrap();
        assert_eq!(read_odometer(&p).unwrap(), s);
        std::fs::write(&p, "t_s,speed_m_s\n0.0,1.0\n0.1,abc\n").unwrap();
        let e = read_odometer(&p).unwrap_err().to_string();
        assert!(e.contains("odometer.csv") && e.contains(":3"), "{e}");
        std::fs::write(&p, "t_s,speed_m_s\n0.0,1.0\n0.1,NaN\n").unwrap();
        let e = read_odometer(&p).unwrap_err().to_string();
        assert!(e.contains(":3"), "{e}");
        std::fs::write(&p, "t_s,speed_m_s\n0.2,1.0\n0.1,1.0\n").unwrap();
        let e = read_odometer(&p).unwrap_err().to_string();
        assert!(e.contains(":3"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
