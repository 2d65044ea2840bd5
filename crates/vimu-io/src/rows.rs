//! Numeric rows of a delimited text, parsed on every core: the one reader behind the
//! sequence files, the generic text reader and vimu-allan's recordings.
//!
//! The text after the header is cut into chunks at line ends; each thread splits and parses
//! its chunk with no allocation per row, and a line that does not parse cleanly is parsed
//! again by the plain rules to say exactly what is wrong with it. The result keeps the file
//! order, each row's 1-based line number and every problem row, so that callers report
//! defects (or drop rows) in the same order and with the same words as a sequential reader.

use crate::text::{Delimiter, data_line, parse_f64, truncate};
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

impl RowFormat<'_> {
    /// The fields a line must have: enough for every column read, and the exact count.
    fn need(&self) -> usize {
        self.columns
            .iter()
            .max()
            .map_or(0, |m| m + 1)
            .max(self.n_fields.unwrap_or(0))
    }
}

/// The rows of a text, each made into a `T` on the thread that parsed it, in file order and
/// kept in the pieces the threads made (no copy to join them, no table of values between the
/// text and the caller's rows).
#[derive(Clone, Debug)]
pub struct MappedRows<T> {
    parts: Vec<Vec<T>>,
    /// (index among all data lines, 1-based line number, problem), in order.
    problems: Vec<(usize, usize, RowProblem)>,
    /// Data lines, problem rows included.
    rows: usize,
}

impl<T> MappedRows<T> {
    /// Number of data lines, problem rows included.
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// The rows that parsed, in order.
    pub fn iter(&self) -> impl Iterator<Item = &T> + '_ {
        self.parts.iter().flatten()
    }
    /// The data lines that did not parse: (index among all data lines, 1-based line, problem).
    pub fn problems(&self) -> &[(usize, usize, RowProblem)] {
        &self.problems
    }
    /// The rows that parsed, joined.
    pub fn into_vec(self) -> Vec<T> {
        let mut parts = self.parts.into_iter();
        let mut out = parts.next().unwrap_or_default();
        for p in parts {
            out.extend(p);
        }
        out
    }

    /// The rows that parsed, after each problem row went to the checker in file order (an
    /// error under Strict, dropped and reported under Repair); every data line counts in the
    /// report's `rows_read`.
    pub(crate) fn checked(self, ck: &mut crate::validate::Checker) -> crate::Result<Vec<T>> {
        ck.report.rows_read += self.rows;
        for (_, line, p) in &self.problems {
            crate::validate::bad_row(ck, p.kind(), *line, || p.message())?;
        }
        Ok(self.into_vec())
    }
}

/// Parses the data lines of `text`, whose first line is line `first_line` of its file, and
/// makes each row that parses into `map(line, values)` (values in `fmt.columns` order).
pub fn map_rows<T: Send>(
    text: &str,
    first_line: usize,
    fmt: &RowFormat,
    map: impl Fn(usize, &[f64]) -> T + Sync,
) -> MappedRows<T> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let n_chunks = (text.len() / MIN_CHUNK_BYTES).clamp(1, threads);
    let chunks = split_at_lines(text, n_chunks);
    // Each chunk's first line number: its predecessors' line ends, counted first so that
    // `map` sees the file's line numbers.
    let mut firsts = vec![first_line];
    let parsed: Vec<Chunk<T>> = if chunks.len() == 1 {
        vec![parse_chunk(chunks[0], first_line, fmt, &map)]
    } else {
        std::thread::scope(|s| {
            let counts: Vec<usize> = chunks[..chunks.len() - 1]
                .iter()
                .map(|&c| s.spawn(move || count_line_ends(c.as_bytes())))
                .collect::<Vec<_>>()
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                .collect();
            for c in counts {
                firsts.push(firsts[firsts.len() - 1] + c);
            }
            let map = &map;
            let handles: Vec<_> = chunks
                .iter()
                .zip(&firsts)
                .map(|(&c, &first)| s.spawn(move || parse_chunk(c, first, fmt, map)))
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                .collect()
        })
    };
    let mut out = MappedRows {
        parts: Vec::with_capacity(parsed.len()),
        problems: Vec::new(),
        rows: 0,
    };
    for c in parsed {
        out.problems
            .extend(c.problems.into_iter().map(|(r, l, q)| (r + out.rows, l, q)));
        out.rows += c.rows;
        out.parts.push(c.items);
    }
    out
}

/// The rows of a sequence file's body: comma-separated, `#` comments, exactly `n` fields,
/// all of them read.
pub(crate) fn map_csv_rows<T: Send>(
    text: &str,
    first_line: usize,
    n: usize,
    map: impl Fn(usize, &[f64]) -> T + Sync,
) -> MappedRows<T> {
    let columns: Vec<usize> = (0..n).collect();
    let fmt = RowFormat {
        comments: &['#'],
        delim: Delimiter::Comma,
        columns: &columns,
        n_fields: Some(n),
    };
    map_rows(text, first_line, &fmt, map)
}

/// What one thread parsed: its rows, its problems (row index local to the chunk), and its
/// number of data lines.
struct Chunk<T> {
    items: Vec<T>,
    problems: Vec<(usize, usize, RowProblem)>,
    rows: usize,
}

/// The number of '\n' bytes: sums of at most 255 byte comparisons at a time, which the
/// compiler turns into vector code (a plain filter-and-count runs six times slower).
fn count_line_ends(b: &[u8]) -> usize {
    let mut blocks = b.chunks_exact(255);
    let mut n: usize = (&mut blocks)
        .map(|c| c.iter().map(|&x| u8::from(x == b'\n')).sum::<u8>() as usize)
        .sum();
    n += blocks.remainder().iter().filter(|&&x| x == b'\n').count();
    n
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

fn parse_chunk<T>(
    chunk: &str,
    first_line: usize,
    fmt: &RowFormat,
    map: &impl Fn(usize, &[f64]) -> T,
) -> Chunk<T> {
    let width = fmt.columns.len();
    let need = fmt.need();
    // slot[i]: the slot of field i among the values, or usize::MAX when it is not read.
    let mut slot = vec![usize::MAX; need];
    for (k, &c) in fmt.columns.iter().enumerate() {
        slot[c] = slot[c].min(k);
    }
    let duplicated = slot.iter().filter(|&&s| s != usize::MAX).count() != width;
    let mut out = Chunk {
        items: Vec::with_capacity(chunk.len() / 64),
        problems: Vec::new(),
        rows: 0,
    };
    let mut vals = vec![0.0; width];
    let mut fields = Vec::with_capacity(need + 1);
    for (i, raw) in chunk.split('\n').enumerate() {
        let Some(line) = data_line(raw.strip_suffix('\r').unwrap_or(raw), fmt.comments) else {
            continue;
        };
        let ok = !duplicated && fast_row(line, fmt, &slot, &mut vals);
        let result = if ok {
            Ok(())
        } else {
            exact_row(line, fmt, &mut fields, &mut vals)
        };
        match result {
            Ok(()) => out.items.push(map(first_line + i, &vals)),
            Err(p) => out.problems.push((out.rows, first_line + i, p)),
        }
        out.rows += 1;
    }
    out
}

/// Parses the fields at `idx` of one data line into `out`. A missing field (`ShortRow`), an
/// extra field beyond `n_fields` (`LongRow`) or a field that is not a number (`NonNumeric`)
/// is a defect: an error under Strict, `Ok(false)` (row dropped, reported) under Repair.
#[allow(clippy::too_many_arguments)]
pub(crate) fn numeric_row<'a>(
    ck: &mut crate::validate::Checker,
    line_no: usize,
    line: &'a str,
    delim: Delimiter,
    idx: &[usize],
    n_fields: Option<usize>,
    fields: &mut Vec<&'a str>,
    out: &mut [f64],
) -> crate::Result<bool> {
    let fmt = RowFormat {
        comments: &[],
        delim,
        columns: idx,
        n_fields,
    };
    match exact_row(line, &fmt, fields, out) {
        Ok(()) => Ok(true),
        Err(p) => {
            crate::validate::bad_row(ck, p.kind(), line_no, || p.message())?;
            Ok(false)
        }
    }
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
    let need = fmt.need();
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

    fn rows(text: &str, first_line: usize, fmt: &RowFormat) -> MappedRows<(usize, Vec<f64>)> {
        map_rows(text, first_line, fmt, |l, v| (l, v.to_vec()))
    }

    #[test]
    fn rows_keep_their_line_numbers_and_problems() {
        let text = "1,2,3\n\n# note\n4, 5 ,6\r\n7,8\n9,x,1e3\n10,11,12,13\n";
        let r = rows(text, 2, &COMMA);
        assert_eq!(r.rows(), 5);
        assert_eq!(
            r.iter().cloned().collect::<Vec<_>>(),
            vec![(2, vec![1.0, 3.0]), (5, vec![4.0, 6.0]), (7, vec![9.0, 1000.0])]
        );
        let p: Vec<_> = r
            .problems()
            .iter()
            .map(|(i, l, p)| (*i, *l, p.message()))
            .collect();
        assert_eq!(
            p,
            vec![
                (2, 6, "2 fields, 3 expected".to_string()),
                (4, 8, "4 fields, 3 expected".to_string())
            ]
        );
    }

    #[test]
    fn a_non_number_in_a_read_field_names_it() {
        let r = rows("1,2,zz\n", 1, &COMMA);
        assert_eq!(
            r.problems(),
            &[(
                0,
                1,
                RowProblem::NonNumeric {
                    field: 2,
                    text: "zz".into()
                }
            )]
        );
        assert_eq!(r.problems()[0].2.message(), "field 3 \"zz\" is not a number");
        // A field that is not read may hold anything.
        assert!(rows("1,zz,2\n", 1, &COMMA).problems().is_empty());
    }

    #[test]
    fn chunks_on_threads_give_the_sequential_result() {
        // Several MB so that the text is cut into chunks; blank, comment and bad lines
        // fall near the cuts as well as elsewhere.
        let mut text = String::new();
        let (mut good, mut bad) = (Vec::new(), Vec::new());
        for i in 0..300_000usize {
            let line = 10 + i;
            match i % 9973 {
                5 => text.push('\n'),
                7 => text.push_str("# c\n"),
                11 => {
                    text.push_str("1,2\n");
                    bad.push((good.len() + bad.len(), line));
                }
                _ => {
                    let v = i as f64 * 0.125 - 3.0;
                    text.push_str(&format!("{v:?},{},{:e}\n", i % 7, v * 1e-9));
                    good.push((line, vec![v, v * 1e-9]));
                }
            }
        }
        assert!(text.len() > 2 * MIN_CHUNK_BYTES);
        let r = rows(&text, 10, &COMMA);
        assert!(r.parts.len() > 1);
        assert_eq!(r.rows(), good.len() + bad.len());
        assert_eq!(r.problems().iter().map(|p| (p.0, p.1)).collect::<Vec<_>>(), bad);
        let got = r.into_vec();
        assert_eq!(got.len(), good.len());
        for (g, w) in got.iter().zip(&good) {
            assert_eq!(g.0, w.0);
            assert!(
                g.1.iter().zip(&w.1).all(|(a, b)| a.to_bits() == b.to_bits()),
                "line {}",
                w.0
            );
        }
    }

    #[test]
    fn a_text_without_a_final_line_end_and_white_space_columns() {
        let fmt = RowFormat {
            comments: &[],
            delim: Delimiter::Whitespace,
            columns: &[1],
            n_fields: None,
        };
        let r = rows("a 1\n  b\t2  extra\nc 3", 4, &fmt);
        assert_eq!(r.into_vec(), vec![(4, vec![1.0]), (5, vec![2.0]), (6, vec![3.0])]);
        assert_eq!(split_at_lines("abc", 4), vec!["abc"]);
        let many = "x\n".repeat(1000) + "y";
        assert_eq!(count_line_ends(many.as_bytes()), 1000);
        assert_eq!(split_at_lines("a\nb\nc\n", 3).concat(), "a\nb\nc\n");
    }
}
