//! The floor under reading a numeric CSV (issue 20, docs/benchmarks.md): the seconds to read
//! the file into memory, to check it is text, to find its lines, and to parse every field
//! with Rust's own float parser on one thread and on every core, against the whole of
//! `vimu_io::rows::map_rows` on the same text.
//!
//!   cargo run --release -p vimu-io --example parse_floor -- FILE

use std::time::Instant;

use vimu_io::rows::{RowFormat, map_rows};
use vimu_io::text::{Delimiter, header_and_body};

fn parse_all(text: &str) -> (usize, f64) {
    let (mut n, mut sum) = (0, 0.0);
    for line in text.split('\n') {
        for f in line.split(',') {
            if let Ok(v) = f.parse::<f64>() {
                n += 1;
                sum += v;
            }
        }
    }
    (n, sum)
}

fn best<T>(mut f: impl FnMut() -> T) -> (f64, T) {
    let mut out = None;
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(r);
    }
    (best, out.expect("three runs"))
}

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: parse_floor FILE");
        std::process::exit(2);
    };
    let (t_read, bytes) = best(|| std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}")));
    let (t_utf8, ok) = best(|| std::str::from_utf8(&bytes).is_ok());
    assert!(ok, "{path}: not UTF-8");
    let text = std::str::from_utf8(&bytes).expect("checked");
    let (t_lines, lines) = best(|| text.split('\n').count() - 1);
    let (t_one, (n, sum)) = best(|| parse_all(text));
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (t_all, (n2, sum2)) = best(|| {
        // Cuts at line ends, one piece per core.
        let mut pieces = Vec::new();
        let mut start = 0;
        for k in 1..threads {
            let at = (text.len() * k / threads).max(start);
            let end = text[at..].find('\n').map_or(text.len(), |i| at + i + 1);
            pieces.push(&text[start..end]);
            start = end;
        }
        pieces.push(&text[start..]);
        std::thread::scope(|s| {
            let hs: Vec<_> = pieces.iter().map(|&p| s.spawn(move || parse_all(p))).collect();
            hs.into_iter()
                .map(|h| h.join().expect("thread"))
                .fold((0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1))
        })
    });
    assert_eq!(n, n2);
    let (_, body, first) = header_and_body(text, &['#']);
    let width = body.lines().next().map_or(0, |l| l.split(',').count());
    let columns: Vec<usize> = (0..width).collect();
    let fmt = RowFormat {
        comments: &['#'],
        delim: Delimiter::Comma,
        columns: &columns,
        n_fields: Some(width),
    };
    let (t_rows, rows) = best(|| map_rows(body, first, &fmt, |_, v| v.iter().sum::<f64>()).rows());
    println!(
        "{} MB, {lines} lines, {n} numbers (sum {sum:.6e} / {sum2:.6e}), {threads} threads",
        bytes.len() / 1_000_000
    );
    println!("read {t_read:.3} s, utf-8 check {t_utf8:.3} s, line ends {t_lines:.3} s");
    println!(
        "str::parse of every field: 1 thread {t_one:.3} s ({:.1} ns/number), {threads} threads {t_all:.3} s",
        t_one * 1e9 / n as f64
    );
    println!("map_rows ({rows} rows, {width} columns): {t_rows:.3} s");
}
