//! No crate's top-level modules import each other in a circle (issue 18): a module that
//! names `crate::m` (in a `use` or a path, comments and test modules left out) depends on
//! `m`, and the dependency graph of each crate must have no strongly connected component
//! larger than one module.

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
