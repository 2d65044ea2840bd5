//! Shared text machinery: reading (optionally gzipped) files, splitting rows, parsing and
//! formatting numbers so that they round-trip exactly, and writing files atomically.

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Reads a whole file as UTF-8 text, inflating it first when it starts with the gzip magic
/// bytes (whatever its name).
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = read_bytes(path)?;
    bytes_to_text(path, bytes)
}

/// Reads a whole file, inflating it when it is gzip.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    let raw = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    if raw.len() >= 2 && raw[0] == 0x1f && raw[1] == 0x8b {
        let mut out = Vec::with_capacity(raw.len() * 4);
        flate2::read::MultiGzDecoder::new(&raw[..])
            .read_to_end(&mut out)
            .map_err(|e| Error::format(path, format!("broken gzip stream: {e}")))?;
        Ok(out)
    } else {
        Ok(raw)
    }
}

pub(crate) fn bytes_to_text(path: &Path, bytes: Vec<u8>) -> Result<String> {
    String::from_utf8(bytes).map_err(|e| {
        let upto = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..upto].iter().filter(|&&b| b == b'\n').count() + 1;
        Error::parse(path, line, "not UTF-8 text (binary data in a text file?)")
    })
}

/// How the fields of a row are separated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Delimiter {
    Comma,
    /// Runs of spaces and tabs.
    Whitespace,
    Semicolon,
    Tab,
    /// Comma when the first data line has one, else whitespace.
    Auto,
}

impl Delimiter {
    pub fn resolve(self, sample_line: &str) -> Delimiter {
        match self {
            Delimiter::Auto => {
                if sample_line.contains(',') {
                    Delimiter::Comma
                } else if sample_line.contains(';') {
                    Delimiter::Semicolon
                } else {
                    Delimiter::Whitespace
                }
            }
            d => d,
        }
    }

    /// Splits a line into fields as they are (white space kept, except between
    /// white-space-separated fields) into `out`.
    pub fn split_raw<'a>(self, line: &'a str, out: &mut Vec<&'a str>) {
        out.clear();
        match self {
            Delimiter::Whitespace | Delimiter::Auto => out.extend(line.split_ascii_whitespace()),
            Delimiter::Comma => split_byte(line, b',', out),
            Delimiter::Semicolon => split_byte(line, b';', out),
            Delimiter::Tab => split_byte(line, b'\t', out),
        }
    }

    /// Splits a line into fields (trimmed) into `out`.
    pub fn split<'a>(self, line: &'a str, out: &mut Vec<&'a str>) {
        out.clear();
        match self {
            Delimiter::Whitespace | Delimiter::Auto => out.extend(line.split_ascii_whitespace()),
            Delimiter::Comma => out.extend(line.split(',').map(str::trim)),
            Delimiter::Semicolon => out.extend(line.split(';').map(str::trim)),
            Delimiter::Tab => out.extend(line.split('\t').map(str::trim)),
        }
    }
}

/// Lines of a text with 1-based numbers, without line-end characters, skipping blank lines
/// and lines that start (after spaces) with one of `comments`.
pub fn data_lines<'a>(text: &'a str, comments: &'a [char]) -> impl Iterator<Item = (usize, &'a str)> + 'a {
    text.lines()
        .enumerate()
        .filter_map(move |(i, l)| data_line(l, comments).map(|l| (i + 1, l)))
}

/// A line (without its line end) as data: `None` when it is blank or starts (after spaces)
/// with one of `comments`; else the line without a byte-order mark and trailing spaces.
pub fn data_line<'a>(line: &'a str, comments: &[char]) -> Option<&'a str> {
    let l = line.strip_prefix('\u{feff}').unwrap_or(line);
    let s = l.trim_start();
    (!(s.is_empty() || s.starts_with(comments))).then(|| l.trim_end())
}

/// The first data line of `text` (as [`data_lines`] gives it, with its number) and the text
/// after that line, with the number of its first line: the header and the body that
/// the row reader (`rows::map_rows`) reads.
pub fn header_and_body<'a>(
    text: &'a str,
    comments: &'a [char],
) -> (Option<(usize, &'a str)>, &'a str, usize) {
    let Some((ln, header)) = data_lines(text, comments).next() else {
        return (None, "", 0);
    };
    // `header` is a slice of `text`: the body starts after the line end that follows it.
    let end = header.as_ptr() as usize - text.as_ptr() as usize + header.len();
    let body = match text[end..].find('\n') {
        Some(nl) => &text[end + nl + 1..],
        None => "",
    };
    (Some((ln, header)), body, ln + 1)
}

/// Splits at an ASCII separator by a plain byte scan (fields are short: a call to memchr per
/// field costs more than it saves).
fn split_byte<'a>(line: &'a str, sep: u8, out: &mut Vec<&'a str>) {
    let b = line.as_bytes();
    let mut start = 0;
    for (i, &c) in b.iter().enumerate() {
        if c == sep {
            // `sep` is ASCII, so both cuts are on character boundaries.
            out.push(&line[start..i]);
            start = i + 1;
        }
    }
    out.push(&line[start..]);
}

/// Parses a field as f64 (accepts what Rust's parser accepts, including `NaN` and `inf`,
/// which validation then reports).
#[inline]
pub(crate) fn parse_f64(s: &str) -> Option<f64> {
    s.parse::<f64>().ok()
}

/// Formats an f64 in the shortest form that parses back to the same bits (Rust's `Debug`
/// form: `0.1`, `1e-7`, `1.0`).
#[inline]
pub fn fmt_f64(out: &mut String, x: f64) {
    use std::fmt::Write as _;
    let _ = write!(out, "{x:?}");
}

/// The value `v` to store in a file so that `read(v) == x` exactly, searched around `guess`
/// (usually the plain unit conversion of x). When the conversion in `read` cannot produce
/// x from any f64 (f64 spacing), the best candidate is returned: the read value then differs
/// from x by one unit in the last place.
pub fn exact_preimage(x: f64, guess: f64, read: impl Fn(f64) -> f64) -> f64 {
    if !x.is_finite() || !guess.is_finite() || read(guess) == x {
        return guess;
    }
    let mut best = guess;
    let mut best_err = (read(guess) - x).abs();
    let (mut up, mut down) = (guess, guess);
    for _ in 0..8 {
        up = up.next_up();
        down = down.next_down();
        for c in [up, down] {
            let r = read(c);
            if r == x {
                return c;
            }
            let err = (r - x).abs();
            if err < best_err {
                best = c;
                best_err = err;
            }
        }
    }
    best
}

/// A file written under a temporary name beside its final path and renamed into place by
/// [`AtomicFile::commit`], so that no half-written file ever carries the final name. Dropped
/// without commit, the temporary file is removed.
pub struct AtomicFile {
    final_path: PathBuf,
    tmp_path: PathBuf,
    out: Option<BufWriter<File>>,
}

/// The temporary name beside `path` under which a file is written before it is renamed into
/// place: by [`AtomicFile`], or by [`commit_partial`] for a file another library writes
/// itself (libtorch's tensors).
pub fn partial_path(path: &Path) -> Result<PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| Error::format(path, "not a file path"))?
        .to_string_lossy();
    Ok(path.with_file_name(format!(".{name}.partial-{}", std::process::id())))
}

/// Renames the file written under [`partial_path`]`(path)` into place.
pub fn commit_partial(path: &Path) -> Result<()> {
    let tmp = partial_path(path)?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

impl AtomicFile {
    pub fn create(path: &Path) -> Result<Self> {
        let tmp_path = partial_path(path)?;
        // An output path names where the user wants the file; its folder need not exist yet.
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        let f = File::create(&tmp_path).map_err(|e| Error::io(&tmp_path, e))?;
        Ok(AtomicFile {
            final_path: path.to_path_buf(),
            tmp_path,
            out: Some(BufWriter::with_capacity(1 << 16, f)),
        })
    }

    pub fn path(&self) -> &Path {
        &self.final_path
    }

    pub fn write_all(&mut self, bytes: &[u8]) -> Result<()> {
        match self.out.as_mut() {
            Some(w) => w.write_all(bytes).map_err(|e| Error::io(&self.tmp_path, e)),
            None => Err(Error::format(&self.final_path, "file already committed")),
        }
    }

    /// Flushes, syncs and renames the file into place.
    pub fn commit(mut self) -> Result<PathBuf> {
        if let Some(w) = self.out.take() {
            let f = w
                .into_inner()
                .map_err(|e| Error::io(&self.tmp_path, e.into_error()))?;
            f.sync_all().map_err(|e| Error::io(&self.tmp_path, e))?;
        }
        std::fs::rename(&self.tmp_path, &self.final_path).map_err(|e| Error::io(&self.final_path, e))?;
        Ok(self.final_path.clone())
    }
}

/// Streaming writers (`write!`, `writeln!`) write through it; errors are `std::io` errors
/// of the temporary file, and nothing carries the final name before [`AtomicFile::commit`].
impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self.out.as_mut() {
            Some(w) => w.write(buf),
            None => Err(std::io::Error::other("file already committed")),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.out.as_mut().map_or(Ok(()), |w| w.flush())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp_path);
        }
    }
}

/// Writes a whole file atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit().map(|_| ())
}

/// A field as shown in a message: at most 40 characters.
pub(crate) fn truncate(s: &str) -> String {
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s.to_string()
    }
}

/// Takes the first data line as the header and says which of `accepted` it is (white space
/// ignored). No line at all is an `EmptyFile` error; another header a parse error.
pub(crate) fn match_header<'a>(
    ck: &crate::validate::Checker,
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    accepted: &[&str],
) -> Result<usize> {
    match_header_line(ck, lines.next(), accepted)
}

/// As [`match_header`], for the header line found by [`header_and_body`].
pub(crate) fn match_header_line(
    ck: &crate::validate::Checker,
    line: Option<(usize, &str)>,
    accepted: &[&str],
) -> Result<usize> {
    let Some((ln, header)) = line else {
        return Err(ck.fatal(
            crate::validate::FindingKind::EmptyFile,
            None,
            "no header and no data".into(),
        ));
    };
    let norm: String = header.chars().filter(|c| !c.is_whitespace()).collect();
    accepted.iter().position(|h| *h == norm).ok_or_else(|| {
        Error::parse(
            &ck.report.path,
            ln,
            format!(
                "header {:?} is not {}",
                truncate(header),
                accepted
                    .iter()
                    .map(|h| format!("{h:?}"))
                    .collect::<Vec<_>>()
                    .join(" nor ")
            ),
        )
    })
}

/// The 0-based field index of each of `names` in the header line `header` (line `ln`), so
/// that exports with other column selections or orders read alike. Fields are trimmed and
/// compared without regard to case; a name the header lacks or repeats is a parse error that
/// names all such names.
pub(crate) fn columns_by_name<const N: usize>(
    path: &Path,
    ln: usize,
    header: &str,
    delim: Delimiter,
    names: [&str; N],
) -> Result<[usize; N]> {
    let mut fields = Vec::new();
    delim.split(header, &mut fields);
    let at = |name: &str| -> Vec<usize> {
        (0..fields.len())
            .filter(|&i| fields[i].eq_ignore_ascii_case(name))
            .collect()
    };
    let found: Vec<Vec<usize>> = names.iter().map(|n| at(n)).collect();
    let missing: Vec<&str> = (0..N)
        .filter(|&k| found[k].is_empty())
        .map(|k| names[k])
        .collect();
    if !missing.is_empty() {
        return Err(Error::parse(
            path,
            ln,
            format!(
                "header {:?} lacks the column{} {}",
                truncate(header),
                if missing.len() > 1 { "s" } else { "" },
                missing.join(", ")
            ),
        ));
    }
    let twice: Vec<&str> = (0..N).filter(|&k| found[k].len() > 1).map(|k| names[k]).collect();
    if !twice.is_empty() {
        return Err(Error::parse(
            path,
            ln,
            format!("the header names {} more than once", twice.join(", ")),
        ));
    }
    Ok(std::array::from_fn(|k| found[k][0]))
}

/// A CSV file being written row by row through a buffer into an [`AtomicFile`].
pub(crate) struct RowWriter {
    file: AtomicFile,
    buf: String,
    fresh: bool,
}

impl RowWriter {
    pub fn create(path: &Path, header: &str) -> Result<Self> {
        let mut file = AtomicFile::create(path)?;
        file.write_all(header.as_bytes())?;
        file.write_all(b"\n")?;
        Ok(RowWriter {
            file,
            buf: String::with_capacity(1 << 17),
            fresh: true,
        })
    }

    pub fn path(&self) -> &Path {
        self.file.path()
    }

    fn sep(&mut self) {
        if !self.fresh {
            self.buf.push(',');
        }
        self.fresh = false;
    }

    pub fn num(&mut self, x: f64) {
        self.sep();
        fmt_f64(&mut self.buf, x);
    }

    pub fn nums(&mut self, xs: &[f64]) {
        for &x in xs {
            self.num(x);
        }
    }

    pub fn text(&mut self, s: &str) {
        self.sep();
        self.buf.push_str(s);
    }

    pub fn end_row(&mut self) -> Result<()> {
        self.buf.push('\n');
        self.fresh = true;
        if self.buf.len() >= 1 << 16 {
            self.file.write_all(self.buf.as_bytes())?;
            self.buf.clear();
        }
        Ok(())
    }

    pub fn finish(mut self) -> Result<PathBuf> {
        let buf = std::mem::take(&mut self.buf);
        self.file.write_all(buf.as_bytes())?;
        self.file.commit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fmt_round_trips_extremes() {
        for x in [
            0.1,
            1e-300,
            5e-324,
            1.7976931348623157e308,
            -0.0,
            1752003261.854003,
            1.0 / 3.0,
        ] {
            let mut s = String::new();
            fmt_f64(&mut s, x);
            assert_eq!(parse_f64(&s).unwrap().to_bits(), x.to_bits(), "{s}");
            assert!(s.len() < 30, "{s}");
        }
    }

    #[test]
    fn exact_preimage_finds_degree_value_of_radians() {
        // Every radian value that came from a degree value must be reproducible.
        for d in [40.0966268f64, -105.1474483, 89.99999999, 0.000123, 179.5] {
            let x = d.to_radians();
            let v = exact_preimage(x, x.to_degrees(), f64::to_radians);
            assert_eq!(v.to_radians().to_bits(), x.to_bits());
        }
    }

    #[test]
    fn atomic_file_makes_its_folder_and_leaves_no_partial() {
        let dir = std::env::temp_dir().join(format!("vimu-io-atomic-{}", std::process::id()));
        let path = dir.join("a/b/out.csv");
        let mut f = AtomicFile::create(&path).unwrap();
        f.write_all(b"x\n").unwrap();
        assert_eq!(f.commit().unwrap(), path);
        assert_eq!(std::fs::read(&path).unwrap(), b"x\n");
        assert_eq!(std::fs::read_dir(path.parent().unwrap()).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn delimiter_auto() {
        assert_eq!(Delimiter::Auto.resolve("1,2"), Delimiter::Comma);
        assert_eq!(Delimiter::Auto.resolve("1 2\t3"), Delimiter::Whitespace);
        let mut v = Vec::new();
        Delimiter::Whitespace.split("  1 \t 2  3 ", &mut v);
        assert_eq!(v, ["1", "2", "3"]);
        Delimiter::Comma.split("1, 2 ,,3", &mut v);
        assert_eq!(v, ["1", "2", "", "3"]);
    }
}
