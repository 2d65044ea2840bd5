//! Numeric rows of a delimited text, parsed on every core: the one reader behind the
//! sequence files, the generic text reader and vimu-allan's recordings.
//!
//! The text after the header is cut into chunks at line ends; each thread splits and parses
//! its chunk with no allocation per row, and a line that does not parse cleanly is parsed
//! again by the plain rules to say exactly what is wrong with it. The result keeps the file
//! order, each row's 1-based line number and every problem row, so that callers report
//! defects (or drop rows) in the same order and with the same words as a sequential reader.

use crate::text::{Delimiter, parse_f64, truncate};
use crate::validate::FindingKind;

/// Below this many bytes a text is parsed on the calling thread (a thread costs more).
const MIN_CHUNK_BYTES: usize = 1 << 20;

/// What is wrong with a data line.
#[derive(Clone, Debug, PartialEq)]
pub enum RowProblem {
    /// Fewer fields than the columns read (or the exact count) need.
    Short { found: usize, need: usize },
    /// More fields than the exact count.
    Long { found: usize, expected: usize },
    /// The field at this 0-based index is not a number.
    NonNumeric { field: usize, text: String },
}

impl RowProblem {
    pub fn kind(&self) -> FindingKind {
        match self {
            RowProblem::Short { .. } => FindingKind::ShortRow,
            RowProblem::Long { .. } => FindingKind::LongRow,
            RowProblem::NonNumeric { .. } => FindingKind::NonNumeric,
        }
    }

    /// The problem in words, as the validation report words it.
    pub fn message(&self) -> String {
        match self {
            RowProblem::Short { found, need } => format!("{found} fields, {need} expected"),
            RowProblem::Long { found, expected } => format!("{found} fields, {expected} expected"),
            RowProblem::NonNumeric { field, text } => {
                format!("field {} {:?} is not a number", field + 1, truncate(text))
            }
        }
    }
}

/// Which lines are data and which fields of them to read.
#[derive(Clone, Copy, Debug)]
pub struct RowFormat<'a> {
    /// A line whose first non-blank character is one of these is skipped.
    pub comments: &'a [char],
    /// Not [`Delimiter::Auto`] (resolve it first); `Auto` is read as white space.
    pub delim: Delimiter,
    /// 0-based indices of the fields read, in the order the values are stored.
    pub columns: &'a [usize],
    /// The exact number of fields a line must have; `None`: at least enough for `columns`.
    pub n_fields: Option<usize>,
}

/// The rows of a text, in file order.
#[derive(Clone, Debug, Default)]
pub struct ParsedRows {
    width: usize,
    /// `width` values per row; a problem row's values are NaN.
    values: Vec<f64>,
    /// 1-based line number of each row.
    lines: Vec<usize>,
    /// (row index, problem), in row order.
    problems: Vec<(usize, RowProblem)>,
}

impl ParsedRows {
    /// Values per row (`columns.len()`).
    pub fn width(&self) -> usize {
        self.width
    }
    /// Number of data lines, problem rows included.
    pub fn len(&self) -> usize {
        self.lines.len()
    }
    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }
    /// The values of row `i` (NaN for a problem row).
    pub fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.width..(i + 1) * self.width]
    }
    /// The 1-based line number of row `i`.
    pub fn line(&self, i: usize) -> usize {
        self.lines[i]
    }
    /// The problem rows, in order.
    pub fn problems(&self) -> &[(usize, RowProblem)] {
        &self.problems
    }
    /// Value `j` of every row, problem rows included (NaN).
    pub fn column(&self, j: usize) -> Vec<f64> {
        self.values
            .iter()
            .skip(j)
            .step_by(self.width.max(1))
            .copied()
            .collect()
    }
    /// Calls `f(line, values)` for each row in order; a problem row goes to the checker
    /// instead (an error under Strict, dropped and reported under Repair). Counts every row
    /// in the report's `rows_read`.
    pub(crate) fn each_row(
        &self,
        ck: &mut crate::validate::Checker,
        mut f: impl FnMut(usize, &[f64]),
    ) -> crate::Result<()> {
        let mut problems = self.problems.iter().peekable();
        for r in 0..self.len() {
            ck.report.rows_read += 1;
            if let Some((_, p)) = problems.next_if(|(i, _)| *i == r) {
                crate::validate::bad_row(ck, p.kind(), self.lines[r], || p.message())?;
                continue;
            }
            f(self.lines[r], self.row(r));
        }
        Ok(())
    }

    /// Keeps the first `n` rows.
    pub fn truncate(&mut self, n: usize) {
        if n < self.len() {
            self.values.truncate(n * self.width);
            self.lines.truncate(n);
            self.problems.retain(|(r, _)| *r < n);
        }
    }
}

/// Parses the data lines of `text`, whose first line is line `first_line` of its file.
pub fn parse_rows(text: &str, first_line: usize, fmt: &RowFormat) -> ParsedRows {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let n_chunks = (text.len() / MIN_CHUNK_BYTES).clamp(1, threads);
    let chunks = split_at_lines(text, n_chunks);
    let parsed: Vec<(ParsedRows, usize)> = if chunks.len() == 1 {
        vec![parse_chunk(chunks[0], fmt)]
    } else {
        std::thread::scope(|s| {
            let handles: Vec<_> = chunks
                .iter()
                .map(|&c| s.spawn(move || parse_chunk(c, fmt)))
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                .collect()
        })
    };
    let mut out = ParsedRows {
        width: fmt.columns.len(),
        values: Vec::with_capacity(parsed.iter().map(|(p, _)| p.values.len()).sum()),
        lines: Vec::with_capacity(parsed.iter().map(|(p, _)| p.lines.len()).sum()),
        problems: Vec::new(),
    };
    // Chunk-local line numbers (0-based) and row indices become the file's.
    let mut line_base = first_line;
    for (p, n_lines) in parsed {
        let row_base = out.lines.len();
        out.values.extend_from_slice(&p.values);
        out.lines.extend(p.lines.iter().map(|l| l + line_base));
        out.problems
            .extend(p.problems.into_iter().map(|(r, q)| (r + row_base, q)));
        line_base += n_lines;
    }
    out
}

/// Cuts `text` into about `n` pieces, each ending at a line end (the last at the text's end).
fn split_at_lines(text: &str, n: usize) -> Vec<&str> {
    let b = text.as_bytes();
    let mut out = Vec::with_capacity(n);
    let mut start = 0;
    for k in 1..n {
        let target = (b.len() * k / n).max(start);
        let Some(nl) = b[target..].iter().position(|&c| c == b'\n') else {
            break;
        };
        let end = target + nl + 1;
        // Cut after a '\n' (ASCII), so both pieces are valid UTF-8.
        out.push(&text[start..end]);
        start = end;
    }
    out.push(&text[start..]);
    out
}

/// One chunk: rows with 0-based line numbers local to the chunk, and the chunk's line count.
fn parse_chunk(chunk: &str, fmt: &RowFormat) -> (ParsedRows, usize) {
    let width = fmt.columns.len();
    let need = fmt
        .columns
        .iter()
        .max()
        .map_or(0, |m| m + 1)
        .max(fmt.n_fields.unwrap_or(0));
    // slot[i]: the slot of field i among the values, or usize::MAX when it is not read.
    let mut slot = vec![usize::MAX; need];
    for (k, &c) in fmt.columns.iter().enumerate() {
        slot[c] = slot[c].min(k);
    }
    let duplicated = slot.iter().filter(|&&s| s != usize::MAX).count() != width;
    let mut out = ParsedRows {
        width,
        values: Vec::with_capacity(chunk.len() / 12),
        lines: Vec::with_capacity(chunk.len() / 64),
        problems: Vec::new(),
    };
    let mut vals = vec![0.0; width];
    let mut fields = Vec::with_capacity(need + 1);
    let mut pieces = 0;
    for (i, raw) in chunk.split('\n').enumerate() {
        pieces = i + 1;
        let l = raw.strip_suffix('\r').unwrap_or(raw);
        let l = l.strip_prefix('\u{feff}').unwrap_or(l);
        let s = l.trim_start();
        if s.is_empty() || s.starts_with(fmt.comments) {
            continue;
        }
        let line = l.trim_end();
        let ok = !duplicated && fast_row(line, fmt, &slot, &mut vals);
        let row = out.lines.len();
        out.lines.push(i);
        if ok {
            out.values.extend_from_slice(&vals);
        } else {
            match exact_row(line, fmt, &mut fields, &mut vals) {
                Ok(()) => out.values.extend_from_slice(&vals),
                Err(p) => {
                    out.values.extend(std::iter::repeat_n(f64::NAN, width));
                    out.problems.push((row, p));
                }
            }
        }
    }
    // Line ends in the chunk: what the next chunk's line numbers start after.
    (out, pieces - 1)
}

/// The common case in one pass: every field splits and parses as is. `false` sends the
/// line to [`exact_row`].
#[inline]
fn fast_row(line: &str, fmt: &RowFormat, slot: &[usize], vals: &mut [f64]) -> bool {
    let mut n = 0;
    let mut take = |f: &str| -> bool {
        if let Some(&k) = slot.get(n)
            && k != usize::MAX
        {
            match parse_f64(f) {
                Some(v) => vals[k] = v,
                None => return false,
            }
        }
        n += 1;
        true
    };
    let ok = match fmt.delim {
        Delimiter::Comma => line.split(',').all(&mut take),
        Delimiter::Semicolon => line.split(';').all(&mut take),
        Delimiter::Tab => line.split('\t').all(&mut take),
        Delimiter::Whitespace | Delimiter::Auto => line.split_ascii_whitespace().all(&mut take),
    };
    ok && n >= slot.len() && fmt.n_fields.is_none_or(|e| n == e)
}

/// A line by the plain rules: split, check the count, parse each read field in `columns`
/// order (trimmed when it does not parse as is).
pub(crate) fn exact_row<'a>(
    line: &'a str,
    fmt: &RowFormat,
    fields: &mut Vec<&'a str>,
    vals: &mut [f64],
) -> Result<(), RowProblem> {
    fmt.delim.split_raw(line, fields);
    let need = fmt
        .columns
        .iter()
        .max()
        .map_or(0, |m| m + 1)
        .max(fmt.n_fields.unwrap_or(0));
    if fields.len() < need {
        return Err(RowProblem::Short {
            found: fields.len(),
            need,
        });
    }
    if let Some(n) = fmt.n_fields
        && fields.len() > n
    {
        return Err(RowProblem::Long {
            found: fields.len(),
            expected: n,
        });
    }
    for (o, &i) in vals.iter_mut().zip(fmt.columns) {
        match parse_f64(fields[i]).or_else(|| parse_f64(fields[i].trim())) {
            Some(v) => *o = v,
            None => {
                return Err(RowProblem::NonNumeric {
                    field: i,
                    text: fields[i].trim().to_string(),
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const COMMA: RowFormat = RowFormat {
        comments: &['#'],
        delim: Delimiter::Comma,
        columns: &[0, 2],
        n_fields: Some(3),
    };

    #[test]
    fn rows_keep_their_line_numbers_and_problems() {
        let text = "1,2,3\n\n# note\n4, 5 ,6\r\n7,8\n9,x,1e3\n10,11,12,13\n";
        let r = parse_rows(text, 2, &COMMA);
        assert_eq!(r.len(), 5);
        assert_eq!(r.row(0), &[1.0, 3.0]);
        assert_eq!(r.row(1), &[4.0, 6.0]);
        assert_eq!(r.row(3), &[9.0, 1000.0]);
        assert_eq!((0..5).map(|i| r.line(i)).collect::<Vec<_>>(), vec![2, 5, 6, 7, 8]);
        let p: Vec<_> = r.problems().iter().map(|(i, p)| (*i, p.message())).collect();
        assert_eq!(
            p,
            vec![
                (2, "2 fields, 3 expected".to_string()),
                (4, "4 fields, 3 expected".to_string())
            ]
        );
        assert!(r.row(2).iter().all(|v| v.is_nan()));
    }

    #[test]
    fn a_non_number_in_a_read_field_names_it() {
        let r = parse_rows("1,2,zz\n", 1, &COMMA);
        assert_eq!(
            r.problems(),
            &[(
                0,
                RowProblem::NonNumeric {
                    field: 2,
                    text: "zz".into()
                }
            )]
        );
        assert_eq!(r.problems()[0].1.message(), "field 3 \"zz\" is not a number");
        // A field that is not read may hold anything.
        assert!(parse_rows("1,zz,2\n", 1, &COMMA).problems().is_empty());
    }

    #[test]
    fn chunks_on_threads_give_the_sequential_result() {
        // Several MB so that the text is cut into chunks; blank, comment and bad lines
        // fall near the cuts as well as elsewhere.
        let mut text = String::new();
        let mut expect = Vec::new();
        for i in 0..300_000usize {
            let line = 10 + i;
            match i % 9973 {
                5 => text.push('\n'),
                7 => text.push_str("# c\n"),
                11 => {
                    text.push_str("1,2\n");
                    expect.push((line, None));
                }
                _ => {
                    let v = i as f64 * 0.125 - 3.0;
                    text.push_str(&format!("{v:?},{},{:e}\n", i % 7, v * 1e-9));
                    expect.push((line, Some([v, v * 1e-9])));
                }
            }
        }
        assert!(text.len() > 2 * MIN_CHUNK_BYTES);
        let r = parse_rows(&text, 10, &COMMA);
        assert_eq!(r.len(), expect.len());
        let mut problems = r.problems().iter();
        for (i, (l, v)) in expect.iter().enumerate() {
            assert_eq!(r.line(i), *l, "row {i}");
            match v {
                Some(v) => assert_eq!(r.row(i), v, "row {i}"),
                None => assert_eq!(problems.next().map(|p| p.0), Some(i)),
            }
        }
        assert!(problems.next().is_none());
        let single = parse_chunk(&text, &COMMA).0;
        assert_eq!(single.values.len(), r.values.len());
        assert!(
            single
                .values
                .iter()
                .zip(&r.values)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
    }

    #[test]
    fn a_text_without_a_final_line_end_and_white_space_columns() {
        let fmt = RowFormat {
            comments: &[],
            delim: Delimiter::Whitespace,
            columns: &[1],
            n_fields: None,
        };
        let r = parse_rows("a 1\n  b\t2  extra\nc 3", 4, &fmt);
        assert_eq!(r.column(0), vec![1.0, 2.0, 3.0]);
        assert_eq!((0..3).map(|i| r.line(i)).collect::<Vec<_>>(), vec![4, 5, 6]);
        assert_eq!(split_at_lines("abc", 4), vec!["abc"]);
        assert_eq!(split_at_lines("a\nb\nc\n", 3).concat(), "a\nb\nc\n");
    }
}
