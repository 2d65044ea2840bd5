//! Rows of numbers a long run makes and reads back later (the smoother's forward pass, the
//! errors behind the statistics and plots), kept in memory or in a hidden file of the run's
//! folder, removed when dropped. Both give back exactly the numbers put in, so a run's
//! results do not depend on where its rows were kept.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use crate::NavError;

enum Store {
    Memory(Vec<f64>),
    File {
        path: PathBuf,
        w: Option<BufWriter<File>>,
        r: Option<File>,
    },
}

/// Rows of `width` numbers, written in order and then read in any order.
pub(crate) struct Spill {
    width: usize,
    n: usize,
    store: Store,
}

fn io_err(path: &Path, e: std::io::Error) -> NavError {
    NavError::Io {
        path: path.to_path_buf(),
        what: e.to_string(),
    }
}

impl Spill {
    pub(crate) fn in_memory(width: usize) -> Self {
        Spill {
            width,
            n: 0,
            store: Store::Memory(Vec::new()),
        }
    }

    /// Rows in `dir/.NAME.partial`.
    pub(crate) fn in_folder(dir: &Path, name: &str, width: usize) -> Result<Self, NavError> {
        let path = dir.join(format!(".{name}.partial"));
        // Read back through the same handle: opened for both.
        let f = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&path)
            .map_err(|e| io_err(&path, e))?;
        Ok(Spill {
            width,
            n: 0,
            store: Store::File {
                path,
                w: Some(BufWriter::with_capacity(1 << 16, f)),
                r: None,
            },
        })
    }

    /// In `dir` where there is one, else in memory.
    pub(crate) fn new(dir: Option<&Path>, name: &str, width: usize) -> Result<Self, NavError> {
        match dir {
            Some(d) => Self::in_folder(d, name, width),
            None => Ok(Self::in_memory(width)),
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.n
    }

    pub(crate) fn push(&mut self, row: &[f64]) -> Result<(), NavError> {
        debug_assert_eq!(row.len(), self.width);
        match &mut self.store {
            Store::Memory(v) => v.extend_from_slice(row),
            Store::File { path, w, r } => {
                if r.is_some() {
                    return Err(NavError::Numerical(format!(
                        "{}: a row written after reading began",
                        path.display()
                    )));
                }
                let w = w
                    .as_mut()
                    .ok_or_else(|| io_err(path, std::io::ErrorKind::BrokenPipe.into()))?;
                for x in row {
                    w.write_all(&x.to_le_bytes()).map_err(|e| io_err(path, e))?;
                }
            }
        }
        self.n += 1;
        Ok(())
    }

    /// Row `i` into `row`.
    pub(crate) fn get(&mut self, i: usize, row: &mut [f64]) -> Result<(), NavError> {
        self.read_rows(i, row)
    }

    /// Every row in order.
    pub(crate) fn for_each(&mut self, mut f: impl FnMut(usize, &[f64])) -> Result<(), NavError> {
        // A file is read in runs of rows: one call per row would cost a system call each.
        const RUN: usize = 4096;
        let w = self.width;
        let mut run = vec![0.0; w * RUN.min(self.n.max(1))];
        let mut i = 0;
        while i < self.n {
            let k = RUN.min(self.n - i);
            self.read_rows(i, &mut run[..k * w])?;
            for (j, r) in run[..k * w].chunks_exact(w).enumerate() {
                f(i + j, r);
            }
            i += k;
        }
        Ok(())
    }

    /// Rows from `i` on into `out` (a whole number of rows).
    pub(crate) fn read_rows(&mut self, i: usize, out: &mut [f64]) -> Result<(), NavError> {
        let at = i * self.width;
        match &mut self.store {
            Store::Memory(v) => out.copy_from_slice(&v[at..at + out.len()]),
            Store::File { path, w, r } => {
                if r.is_none() {
                    let writer = w
                        .take()
                        .ok_or_else(|| io_err(path, std::io::ErrorKind::BrokenPipe.into()))?;
                    *r = Some(writer.into_inner().map_err(|e| io_err(path, e.into_error()))?);
                }
                let Some(f) = r.as_ref() else {
                    return Err(io_err(path, std::io::ErrorKind::NotFound.into()));
                };
                let mut buf = vec![0u8; 8 * out.len()];
                f.read_exact_at(&mut buf, (at * 8) as u64)
                    .map_err(|e| io_err(path, e))?;
                for (x, b) in out.iter_mut().zip(buf.chunks_exact(8)) {
                    *x = f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]);
                }
            }
        }
        Ok(())
    }
}

impl Drop for Spill {
    fn drop(&mut self) {
        if let Store::File { path, w, r } = &mut self.store {
            *w = None;
            *r = None;
            let _ = std::fs::remove_file(&*path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_come_back_exactly_from_memory_and_from_a_file() {
        let dir = std::env::temp_dir().join(format!("vimu-nav-spill-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let rows: Vec<[f64; 3]> = (0..10_000)
            .map(|k| [k as f64, (k as f64).sin() * 1e-300, f64::NEG_INFINITY])
            .collect();
        for mut s in [Spill::in_memory(3), Spill::in_folder(&dir, "t", 3).unwrap()] {
            for r in &rows {
                s.push(r).unwrap();
            }
            let mut seen = Vec::new();
            s.for_each(|i, r| seen.push((i, [r[0], r[1], r[2]]))).unwrap();
            assert_eq!(seen.len(), rows.len());
            assert!(
                seen.iter()
                    .all(|(i, r)| r.map(f64::to_bits) == rows[*i].map(f64::to_bits))
            );
            let mut r = [0.0; 3];
            s.get(9_999, &mut r).unwrap();
            assert_eq!(r[0], 9_999.0);
            s.get(17, &mut r).unwrap();
            assert_eq!(r, rows[17]);
        }
        assert!(!dir.join(".t.partial").exists(), "dropped spills leave no file");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
