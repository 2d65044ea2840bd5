//! The shape issue 18 asks the code to keep:
//!
//! * no crate's top-level modules import each other in a circle: a module that names
//!   `crate::m` (in a `use` or a path, comments and test modules left out) depends on `m`,
//!   and the dependency graph of each crate has no strongly connected component larger than
//!   one module;
//! * no function outside tests (in `src/` of the program and of every crate) is longer than
//!   120 lines, from its `fn` line to its closing brace.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

type Graph = BTreeMap<String, BTreeSet<String>>;

/// The top-level module a source file belongs to (`lib.rs`, `main.rs`: none).
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel
        .components()
        .next()?
        .as_os_str()
        .to_string_lossy()
        .into_owned();
    let name = first.strip_suffix(".rs").unwrap_or(&first).to_string();
    (!matches!(name.as_str(), "lib" | "main")).then_some(name)
}

/// `crate::a` and the names inside `use crate::{a, b::c}`, outside comments and tests.
fn references(text: &str) -> BTreeSet<String> {
    let code: String = text
        .split("#[cfg(test)]")
        .next()
        .unwrap_or("")
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n");
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = BTreeSet::new();
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + 7..];
        if let Some(group) = rest.strip_prefix('{') {
            let inner = &group[..group.find('}').unwrap_or(group.len())];
            for item in inner.split(',') {
                out.insert(ident(item.trim()));
            }
        } else {
            out.insert(ident(rest));
        }
    }
    out.remove("");
    out
}

fn graph(src: &Path) -> Graph {
    let mut files = Vec::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
    let mut g = Graph::new();
    for f in &files {
        if let Some(m) = module_of(src, f) {
            g.entry(m).or_default();
        }
    }
    for f in &files {
        let Some(m) = module_of(src, f) else { continue };
        let refs = references(&std::fs::read_to_string(f).unwrap());
        let known: BTreeSet<String> = g.keys().cloned().collect();
        let deps = g.get_mut(&m).unwrap();
        deps.extend(refs.into_iter().filter(|r| *r != m && known.contains(r)));
    }
    g
}

/// Modules that reach each other (Tarjan-free: reachability closure, the graphs are small).
fn cycles(g: &Graph) -> Vec<BTreeSet<String>> {
    let reach = |from: &str| -> BTreeSet<String> {
        let mut seen = BTreeSet::new();
        let mut todo = vec![from.to_string()];
        while let Some(v) = todo.pop() {
            for w in &g[&v] {
                if seen.insert(w.clone()) {
                    todo.push(w.clone());
                }
            }
        }
        seen
    };
    let r: BTreeMap<&String, BTreeSet<String>> = g.keys().map(|k| (k, reach(k))).collect();
    let mut comps: BTreeSet<BTreeSet<String>> = BTreeSet::new();
    for (k, ks) in &r {
        let comp: BTreeSet<String> = ks
            .iter()
            .filter(|o| r[o].contains(*k))
            .cloned()
            .chain(ks.contains(*k).then(|| (*k).clone()))
            .collect();
        if comp.len() > 1 {
            comps.insert(comp);
        }
    }
    comps.into_iter().collect()
}

#[test]
fn the_checker_finds_a_cycle_it_is_shown() {
    let mut g = Graph::new();
    for (a, b) in [("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")] {
        g.entry(a.into()).or_default().insert(b.into());
        g.entry(b.into()).or_default();
    }
    let want: BTreeSet<String> = ["a", "b", "c"].into_iter().map(String::from).collect();
    assert_eq!(cycles(&g), vec![want]);
    assert_eq!(
        references(
            "use crate::{x, y::Z};\n// crate::q\nfn f() { crate::w::g() }\n#[cfg(test)]\nuse crate::t;"
        ),
        ["w", "x", "y"].into_iter().map(String::from).collect()
    );
}

#[test]
fn no_crate_has_a_module_cycle() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates");
    let mut found = Vec::new();
    for e in std::fs::read_dir(&crates).unwrap().flatten() {
        let src = e.path().join("src");
        if src.is_dir() {
            for c in cycles(&graph(&src)) {
                found.push(format!("{}: {c:?}", e.file_name().to_string_lossy()));
            }
        }
    }
    assert!(found.is_empty(), "module cycles: {found:#?}");
}

/// Longest function allowed, in lines.
const MAX_FN_LINES: usize = 120;

/// The text with comments, string and character literals blanked (line ends kept), so that
/// braces and `fn` in them do not count.
fn code_only(text: &str) -> String {
    let b: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let blank = |c: char| if c == '\n' { '\n' } else { ' ' };
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(b[i]));
                    i += 1;
                }
            }
        } else if c == 'r'
            && (next == Some('"') || next == Some('#'))
            && !b[..i].last().is_some_and(|p| p.is_alphanumeric() || *p == '_')
        {
            // Raw string: r"..." or r#"..."#.
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == '"' && (0..hashes).all(|k| b.get(j + 1 + k) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            for &ch in &b[i..j.min(b.len())] {
                out.push(blank(ch));
            }
            i = j;
        } else if c == '"' {
            out.push(' ');
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < b.len() {
                    out.push(blank(b[i]));
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c == '\'' {
            // A character literal ('x', '\n', '\u{..}') or a lifetime ('a).
            let close = if next == Some('\\') {
                (i + 2..b.len().min(i + 12)).find(|&k| b[k] == '\'')
            } else if b.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match close {
                Some(k) => {
                    for _ in i..=k {
                        out.push(' ');
                    }
                    i = k + 1;
                }
                None => {
                    out.push(c);
                    i += 1;
                }
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

/// (name, lines) of each function with a body in `code` (already [`code_only`]).
fn function_lengths(code: &str) -> Vec<(String, usize)> {
    let lines: Vec<&str> = code.lines().collect();
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let Some(pos) = l.find("fn ") else { continue };
        if pos > 0 && !l[..pos].ends_with([' ', '(']) {
            continue;
        }
        let name: String = l[pos + 3..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            continue;
        }
        // The body: from the first `{` after the signature to its match; a `;` first means
        // a declaration without a body.
        let (mut depth, mut opened) = (0i32, false);
        'scan: for (j, line) in lines.iter().enumerate().skip(i) {
            let from = if j == i { pos } else { 0 };
            for ch in line[from..].chars() {
                match ch {
                    ';' if !opened => break 'scan,
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => depth -= 1,
                    _ => {}
                }
                if opened && depth == 0 {
                    out.push((name.clone(), j - i + 1));
                    break 'scan;
                }
            }
        }
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn the_length_checker_skips_literals_comments_and_declarations() {
    let code = code_only(
        "fn a() {\n    let s = \"}}}\"; // }\n    let r = r#\"{\"#; let c = '{';\n}\nfn decl();\n/* fn b() { */\nfn d<'x>(v: &'x str) {\n\n}\n",
    );
    assert_eq!(
        function_lengths(&code),
        vec![("a".to_string(), 4), ("d".to_string(), 3)]
    );
}

#[test]
fn no_function_outside_tests_is_over_120_lines() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    for e in std::fs::read_dir(root.join("crates")).unwrap().flatten() {
        let src = e.path().join("src");
        if src.is_dir() {
            rust_files(&src, &mut files);
        }
    }
    let mut long = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let code = code_only(text.split("#[cfg(test)]").next().unwrap_or(""));
        for (name, n) in function_lengths(&code) {
            if n > MAX_FN_LINES {
                long.push(format!(
                    "{}: {name} ({n} lines)",
                    f.strip_prefix(root).unwrap_or(f).display()
                ));
            }
        }
    }
    assert!(files.len() > 100, "only {} source files found", files.len());
    assert!(long.is_empty(), "functions over {MAX_FN_LINES} lines: {long:#?}");
}
