//! Sequence IMU and truth files read a block of lines at a time, so that a navigation run
//! over hours of data holds a few megabytes of them instead of the whole file.
//!
//! Each block goes through the same parser and validation as the whole-file readers
//! ([`super::read_imu`], [`super::read_truth`]); time order is also checked across blocks.
//! The statistical checks (rate and jitter notes, units, saturation) see one block at a
//! time, so on a file longer than a block they judge each block alone; on a file that fits
//! one block the stream gives exactly what the whole-file reader gives.

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use vimu_core::IncrementSample;

use super::imu::{ImuKind, ImuLayout};
use super::truth::{TRUTH_HEADER, TruthSample, clean_truth_rows, truth_row};
use crate::error::{Error, Result};
use crate::rows::map_csv_rows;
use crate::text::{bytes_to_text, header_and_body, match_header_line};
use crate::validate::{
    Checker, FindingKind, ValidationConfig, ValidationReport, check_imu_block, rate_notes, time_order_after,
};

/// Bytes of text per block by default: about 100,000 IMU rows.
pub const DEFAULT_BLOCK_BYTES: usize = 8 << 20;

/// A text file (plain or gzip) cut into blocks of whole lines.
struct TextBlocks {
    path: PathBuf,
    reader: Box<dyn BufRead>,
    /// The number of the next block's first line.
    next_line: usize,
    block_bytes: usize,
}

impl TextBlocks {
    fn open(path: &Path, block_bytes: usize) -> Result<Self> {
        let mut f = File::open(path).map_err(|e| Error::io(path, e))?;
        let mut magic = [0u8; 2];
        let gz = f.read(&mut magic).map_err(|e| Error::io(path, e))? == 2 && magic == [0x1f, 0x8b];
        f.seek(SeekFrom::Start(0)).map_err(|e| Error::io(path, e))?;
        let reader: Box<dyn BufRead> = if gz {
            Box::new(BufReader::new(flate2::read::MultiGzDecoder::new(f)))
        } else {
            Box::new(BufReader::with_capacity(1 << 16, f))
        };
        Ok(TextBlocks {
            path: path.to_path_buf(),
            reader,
            next_line: 1,
            block_bytes: block_bytes.max(1),
        })
    }

    /// The next block, whole lines of at least `block_bytes` (less at the end), with the
    /// number of its first line; `None` at the end of the file.
    fn next_block(&mut self) -> Result<Option<(String, usize)>> {
        let io = |e: std::io::Error| Error::format(&self.path, format!("read failed: {e}"));
        let mut buf = Vec::with_capacity(self.block_bytes + 256);
        (&mut self.reader)
            .take(self.block_bytes as u64)
            .read_to_end(&mut buf)
            .map_err(io)?;
        if buf.last().is_some_and(|&b| b != b'\n') {
            self.reader.read_until(b'\n', &mut buf).map_err(io)?;
        }
        if buf.is_empty() {
            return Ok(None);
        }
        let first = self.next_line;
        self.next_line += buf.iter().filter(|&&b| b == b'\n').count();
        let text = bytes_to_text(&self.path, buf).map_err(|e| match e {
            Error::Parse { path, line, what } => Error::Parse {
                path,
                line: line + first - 1,
                what,
            },
            e => e,
        })?;
        Ok(Some((text, first)))
    }

    /// The first block's header line and body, and the body's first line number.
    fn header_block(&mut self) -> Result<FirstBlock> {
        let Some((text, first)) = self.next_block()? else {
            return Ok(FirstBlock {
                header: None,
                body: String::new(),
                body_line: 0,
            });
        };
        let (header, body, body_line) = header_and_body(&text, &['#']);
        Ok(FirstBlock {
            header: header.map(|(l, h)| (l + first - 1, h.to_string())),
            body: body.to_string(),
            body_line: body_line + first - 1,
        })
    }
}

/// A file's header (its line number and text) and the rest of its first block.
struct FirstBlock {
    header: Option<(usize, String)>,
    body: String,
    body_line: usize,
}

impl FirstBlock {
    fn header(&self) -> Option<(usize, &str)> {
        self.header.as_ref().map(|(l, h)| (*l, h.as_str()))
    }
}

/// The checked blocks of a file: its text blocks after the header, with the validation
/// settings and the report that every block adds to.
struct CheckedBlocks {
    blocks: TextBlocks,
    cfg: ValidationConfig,
    report: ValidationReport,
    /// The first block's body, not yet parsed.
    pending: Option<(String, usize)>,
    /// What an `EmptyFile` error says when the file has no data rows.
    empty: &'static str,
}

impl CheckedBlocks {
    /// The next block that leaves rows after `check` (the text, its first line number and
    /// the checker); `None` after the last.
    fn next<T>(
        &mut self,
        mut check: impl FnMut(&str, usize, &mut Checker) -> Result<Vec<T>>,
    ) -> Result<Option<Vec<T>>> {
        loop {
            let (text, first) = match self.pending.take() {
                Some(p) => p,
                None => match self.blocks.next_block()? {
                    Some(b) => b,
                    None if self.report.rows_read == 0 => {
                        let ck = Checker::new(&self.blocks.path, &self.cfg);
                        return Err(ck.fatal(FindingKind::EmptyFile, None, self.empty.into()));
                    }
                    None => return Ok(None),
                },
            };
            let mut ck = Checker {
                cfg: &self.cfg,
                report: std::mem::take(&mut self.report),
            };
            let rows = check(&text, first, &mut ck);
            self.report = ck.report;
            let rows = rows?;
            if !rows.is_empty() {
                return Ok(Some(rows));
            }
        }
    }
}

/// A sequence IMU file as increments, a block at a time.
pub struct ImuStream {
    blocks: CheckedBlocks,
    layout: ImuLayout,
    /// The stamp of the last sample given.
    last_t: f64,
    /// The interval of a rate file's first sample.
    dt0: f64,
}

impl ImuStream {
    /// Opens `path`, checking its header; `dt0` is the interval of the first sample of a rate
    /// file (an increment file carries its own), `block_bytes` the text per block.
    pub fn open(path: &Path, cfg: &ValidationConfig, dt0: f64, block_bytes: usize) -> Result<Self> {
        let mut blocks = TextBlocks::open(path, block_bytes)?;
        let first = blocks.header_block()?;
        let ck = Checker::new(path, cfg);
        let layout = ImuLayout::of_header(&ck, first.header())?;
        Ok(ImuStream {
            blocks: CheckedBlocks {
                blocks,
                cfg: cfg.clone(),
                report: ck.report,
                pending: Some((first.body, first.body_line)),
                empty: "header but no data rows",
            },
            layout,
            last_t: f64::NEG_INFINITY,
            dt0,
        })
    }

    /// The next block of increments; `None` after the last. A file without data rows is an
    /// `EmptyFile` error at the first call.
    pub fn next_block(&mut self) -> Result<Option<Vec<IncrementSample>>> {
        let (layout, after) = (self.layout, self.last_t);
        let increments = layout.kind == ImuKind::Increments;
        let Some(rows) = self.blocks.next(|text, first, ck| {
            let rows = layout.parse(text, first).checked(ck)?;
            if rows.is_empty() {
                return Ok(rows);
            }
            check_imu_block(rows, increments, false, after, ck)
        })?
        else {
            return Ok(None);
        };
        let mut out = Vec::with_capacity(rows.len());
        for r in rows {
            let (g, a) = (Vector3::from(r.g), Vector3::from(r.a));
            out.push(if increments {
                IncrementSample {
                    t: r.t,
                    dt: r.dt,
                    dtheta: g,
                    dvel: a,
                }
            } else {
                let dt = if self.last_t.is_finite() {
                    r.t - self.last_t
                } else {
                    self.dt0
                };
                vimu_core::RateSample {
                    t: r.t,
                    gyro: g,
                    accel: a,
                }
                .to_increment(dt)
            });
            self.last_t = r.t;
        }
        Ok(Some(out))
    }
}

/// A `truth.csv` a block at a time.
pub struct TruthStream {
    blocks: CheckedBlocks,
    last_t: f64,
}

impl TruthStream {
    pub fn open(path: &Path, cfg: &ValidationConfig, block_bytes: usize) -> Result<Self> {
        let mut blocks = TextBlocks::open(path, block_bytes)?;
        let first = blocks.header_block()?;
        let ck = Checker::new(path, cfg);
        match_header_line(&ck, first.header(), &[TRUTH_HEADER])?;
        Ok(TruthStream {
            blocks: CheckedBlocks {
                blocks,
                cfg: cfg.clone(),
                report: ck.report,
                pending: Some((first.body, first.body_line)),
                empty: "no data rows",
            },
            last_t: f64::NEG_INFINITY,
        })
    }

    /// The next block of samples; `None` after the last.
    pub fn next_block(&mut self) -> Result<Option<Vec<TruthSample>>> {
        let after = self.last_t;
        let rows = self.blocks.next(|text, first, ck| {
            let rows = map_csv_rows(text, first, 10, truth_row).checked(ck)?;
            let rows = clean_truth_rows(rows, ck)?;
            let rows = time_order_after(rows, after, |r| r.1.t, |r| r.0, ck)?;
            if rows.len() >= 2 {
                let times: Vec<f64> = rows.iter().map(|r| r.1.t).collect();
                let lines: Vec<usize> = rows.iter().map(|r| r.0).collect();
                rate_notes(&times, &lines, ck, false);
            }
            Ok(rows)
        })?;
        Ok(rows.map(|rows| {
            if let Some(r) = rows.last() {
                self.last_t = r.1.t;
            }
            rows.into_iter().map(|r| r.1).collect()
        }))
    }
}

/// The stamp of the last data line of a sequence file (the first field of its last line
/// that is neither empty nor a `#` comment): read from the file's end for a plain file,
/// through the whole stream for a gzipped one.
pub fn last_stamp(path: &Path) -> Result<f64> {
    let mut f = File::open(path).map_err(|e| Error::io(path, e))?;
    let len = f.metadata().map_err(|e| Error::io(path, e))?.len();
    let mut magic = [0u8; 2];
    let gz = f.read(&mut magic).map_err(|e| Error::io(path, e))? == 2 && magic == [0x1f, 0x8b];
    let mut tail = Vec::new();
    if gz {
        let mut blocks = TextBlocks::open(path, DEFAULT_BLOCK_BYTES)?;
        while let Some((text, _)) = blocks.next_block()? {
            tail = text.into_bytes();
        }
    } else {
        // The last line fits the last 64 KiB unless the file is not a sequence file.
        let from = len.saturating_sub(1 << 16);
        f.seek(SeekFrom::Start(from)).map_err(|e| Error::io(path, e))?;
        f.read_to_end(&mut tail).map_err(|e| Error::io(path, e))?;
    }
    let text = String::from_utf8_lossy(&tail);
    let line = text
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| !(l.is_empty() || l.starts_with('#')))
        .ok_or_else(|| Error::format(path, "no data line at the end of the file"))?;
    line.split(',')
        .next()
        .and_then(|x| x.trim().parse::<f64>().ok())
        .filter(|t| t.is_finite())
        .ok_or_else(|| Error::format(path, format!("the last line {line:?} does not start with a time")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequence::{read_imu, read_truth, write_imu, write_truth};
    use vimu_core::{ImuSeries, RateSample};

    fn rates(n: usize) -> ImuSeries {
        ImuSeries::Rates(
            (0..n)
                .map(|k| {
                    let t = 10.0 + k as f64 * 0.005;
                    RateSample {
                        t,
                        gyro: Vector3::new(0.01 * t.sin(), 0.02, -0.01 * (3.0 * t).cos()),
                        accel: Vector3::new(0.1 * t.cos(), 0.2, -9.8 + 0.01 * t),
                    }
                })
                .collect(),
        )
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("vimu-io-stream-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn all(s: &mut ImuStream) -> Vec<IncrementSample> {
        let mut v = Vec::new();
        while let Some(b) = s.next_block().unwrap() {
            assert!(!b.is_empty());
            v.extend(b);
        }
        v
    }

    #[test]
    fn small_blocks_give_what_the_whole_file_reader_gives() {
        let dir = scratch("blocks");
        let p = dir.join("imu.csv");
        write_imu(&p, &rates(2000)).unwrap();
        let whole = read_imu(&p).unwrap().to_increments(0.005).unwrap();
        for block in [300, 4096, DEFAULT_BLOCK_BYTES] {
            let mut s = ImuStream::open(&p, &ValidationConfig::strict(), 0.005, block).unwrap();
            assert_eq!(all(&mut s), whole, "block of {block} bytes");
        }
        assert_eq!(last_stamp(&p).unwrap(), whole.last().unwrap().t);
        let t = dir.join("truth.csv");
        let truth: Vec<TruthSample> = (0..500)
            .map(|k| TruthSample {
                t: k as f64 * 0.01,
                lat: 0.5 + 1e-7 * k as f64,
                lon: 2.0,
                h: 100.0,
                vel_ned: Vector3::new(1.0, 0.0, 0.0),
                roll: 0.01,
                pitch: -0.02,
                yaw: 1.0,
            })
            .collect();
        write_truth(&t, &truth).unwrap();
        let whole = read_truth(&t).unwrap();
        let mut s = TruthStream::open(&t, &ValidationConfig::strict(), 700).unwrap();
        let mut got = Vec::new();
        while let Some(b) = s.next_block().unwrap() {
            got.extend(b);
        }
        assert_eq!(got, whole);
    }

    #[test]
    fn a_stamp_going_back_across_blocks_names_its_line() {
        let dir = scratch("back");
        let p = dir.join("imu.csv");
        write_imu(&p, &rates(400)).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        let mut lines: Vec<&str> = text.lines().collect();
        // Line 301 (row 300) goes back before row 299.
        lines.swap(300, 299);
        std::fs::write(&p, lines.join("\n") + "\n").unwrap();
        let mut s = ImuStream::open(&p, &ValidationConfig::strict(), 0.005, 256).unwrap();
        let err = loop {
            match s.next_block() {
                Ok(Some(_)) => continue,
                Ok(None) => panic!("no error"),
                Err(e) => break e,
            }
        };
        let msg = err.to_string();
        assert!(msg.contains("imu.csv") && msg.contains("301"), "{msg}");
    }

    #[test]
    fn gzipped_files_stream_and_end_with_their_last_stamp() {
        let dir = scratch("gz");
        let p = dir.join("imu.csv");
        write_imu(&p, &rates(700)).unwrap();
        let whole = read_imu(&p).unwrap().to_increments(0.005).unwrap();
        let gz = dir.join("imu.csv.gz");
        let mut e = flate2::write::GzEncoder::new(File::create(&gz).unwrap(), flate2::Compression::fast());
        std::io::Write::write_all(&mut e, &std::fs::read(&p).unwrap()).unwrap();
        e.finish().unwrap();
        let mut s = ImuStream::open(&gz, &ValidationConfig::strict(), 0.005, 1000).unwrap();
        assert_eq!(all(&mut s), whole);
        assert_eq!(last_stamp(&gz).unwrap(), whole.last().unwrap().t);
    }
}
