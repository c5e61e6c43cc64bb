//! The crate's shape, checked on its own source text: the pure core imports
//! no driver, top-level modules form no import cycle, characters are built
//! only by the builder, and files and functions past the size limits are
//! the ones `docs/size-allowlist.txt` lists, each with its reason.
//!
//! The scanner is lexical (comments, strings and `#[cfg(test)]` items
//! removed, then `crate::name` paths and brace depth): enough for this
//! crate's rustfmt-formatted source, and tested below on small snippets.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The pure core (the issue's list): no I/O, generator, evaluation,
/// renderer, page, server or network code.
const CORE: [&str; 8] = [
    "skeleton",
    "surface",
    "egocentric",
    "calibrate",
    "solve",
    "filter",
    "geometry",
    "metrics",
];
/// What the core must not import.
const DRIVERS: [&str; 7] = [
    "io", "generate", "eval", "render", "web", "server", "remote",
];
/// Size limits: lines per file, lines per function.
const FILE_LINES: usize = 600;
const FN_LINES: usize = 150;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// `text` with comments, string and char literals blanked (newlines kept, so
/// line numbers survive).
fn blank_literals(text: &str) -> String {
    let b: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let keep_nl = |c: char| if c == '\n' { '\n' } else { ' ' };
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
                    out.push(keep_nl(b[i]));
                    i += 1;
                }
            }
        } else if c == 'r' && (next == Some('"') || next == Some('#')) && !prev_is_ident(&b, i) {
            // Raw string r"…" or r#"…"#.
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
                out.push(keep_nl(ch));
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
                    out.push(keep_nl(b[i]));
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c == '\'' {
            // A char literal ('x', '\n', '\u{..}') or a lifetime ('a).
            if next == Some('\\') {
                let mut j = i + 2;
                while j < b.len() && b[j] != '\'' {
                    j += 1;
                }
                for _ in i..=j.min(b.len() - 1) {
                    out.push(' ');
                }
                i = j + 1;
            } else if b.get(i + 2) == Some(&'\'') {
                out.push_str("   ");
                i += 3;
            } else {
                out.push(c);
                i += 1;
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn prev_is_ident(b: &[char], i: usize) -> bool {
    i > 0 && (b[i - 1].is_alphanumeric() || b[i - 1] == '_')
}

/// Lines of `code` (already blanked) with every `#[cfg(test)]` item
/// removed (the attribute and the item it applies to, to its closing brace
/// or semicolon).
fn strip_test_items(code: &str) -> String {
    let lines: Vec<&str> = code.lines().collect();
    let mut out = Vec::with_capacity(lines.len());
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim_start().starts_with("#[cfg(test)]") {
            let mut depth: i64 = 0;
            let mut opened = false;
            let mut j = i + 1;
            while j < lines.len() {
                depth += lines[j].matches('{').count() as i64;
                depth -= lines[j].matches('}').count() as i64;
                opened |= lines[j].contains('{');
                let ends =
                    (opened && depth <= 0) || (!opened && lines[j].trim_end().ends_with(';'));
                if ends {
                    break;
                }
                j += 1;
            }
            let end = j.min(lines.len() - 1);
            out.extend(std::iter::repeat_n("", end + 1 - i));
            i = j + 1;
        } else {
            out.push(lines[i]);
            i += 1;
        }
    }
    out.join("\n")
}

/// The top-level modules of `src/` a product (non-test) source file names
/// with `crate::x` (also inside `use crate::{x::…, y}` groups).
fn crate_refs(code: &str, modules: &BTreeSet<String>) -> BTreeSet<String> {
    let mut refs = BTreeSet::new();
    let mut rest = code;
    while let Some(k) = rest.find("crate::") {
        let after = &rest[k + 7..];
        if let Some(group) = after.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            // Only the group's first-level names (`a::…`, `b`).
            let mut depth = 0;
            let mut item = String::new();
            for ch in group[..end].chars().chain(std::iter::once(',')) {
                match ch {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        let name: String = item
                            .trim()
                            .chars()
                            .take_while(|c| c.is_alphanumeric() || *c == '_')
                            .collect();
                        if modules.contains(&name) {
                            refs.insert(name);
                        }
                        item.clear();
                        continue;
                    }
                    _ => {}
                }
                if depth == 0 {
                    item.push(ch);
                }
            }
        } else {
            let name: String = after
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if modules.contains(&name) {
                refs.insert(name);
            }
        }
        rest = &rest[k + 7..];
    }
    refs
}

/// Each top-level module of `src/` (folder or file, `bin` excluded) and the
/// product source of its files.
fn modules() -> BTreeMap<String, Vec<(PathBuf, String)>> {
    let src = root().join("src");
    let mut out: BTreeMap<String, Vec<(PathBuf, String)>> = BTreeMap::new();
    for e in std::fs::read_dir(&src).unwrap().filter_map(|e| e.ok()) {
        let p = e.path();
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        if name == "bin" || name == "lib" {
            continue;
        }
        let mut files = Vec::new();
        if p.is_dir() {
            rust_files(&p, &mut files);
        } else if p.extension().is_some_and(|x| x == "rs") {
            files.push(p.clone());
        }
        let entry = out.entry(name).or_default();
        for f in files {
            let stem = f.file_stem().unwrap().to_string_lossy();
            // Test-only files (declared `#[cfg(test)] mod tests;` and the like).
            if stem == "tests"
                || stem == "testutil"
                || stem == "test_rng"
                || stem.ends_with("_tests")
            {
                continue;
            }
            let text = std::fs::read_to_string(&f).unwrap();
            entry.push((f, strip_test_items(&blank_literals(&text))));
        }
    }
    out
}

fn graph() -> BTreeMap<String, BTreeMap<String, BTreeSet<PathBuf>>> {
    let mods = modules();
    let names: BTreeSet<String> = mods.keys().cloned().collect();
    let mut g: BTreeMap<String, BTreeMap<String, BTreeSet<PathBuf>>> = BTreeMap::new();
    for (m, files) in &mods {
        let edges = g.entry(m.clone()).or_default();
        for (f, code) in files {
            for r in crate_refs(code, &names) {
                if &r != m {
                    edges.entry(r).or_default().insert(f.clone());
                }
            }
        }
    }
    g
}

#[test]
fn the_core_imports_no_driver() {
    let g = graph();
    let mut bad = Vec::new();
    for c in CORE {
        for d in DRIVERS {
            if let Some(files) = g.get(c).and_then(|e| e.get(d)) {
                bad.push(format!("{c} → {d} in {files:?}"));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "core modules import drivers:\n{}",
        bad.join("\n")
    );
}

#[test]
fn top_level_modules_form_no_import_cycle() {
    let g = graph();
    // Depth-first search for a back edge; report the cycle's path.
    fn visit(
        v: &str,
        g: &BTreeMap<String, BTreeMap<String, BTreeSet<PathBuf>>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(v.to_string(), 1);
        path.push(v.to_string());
        for w in g
            .get(v)
            .map(|e| e.keys().cloned().collect::<Vec<_>>())
            .unwrap_or_default()
        {
            match state.get(&w).copied().unwrap_or(0) {
                1 => {
                    let k = path.iter().position(|p| *p == w).unwrap();
                    let mut c = path[k..].to_vec();
                    c.push(w);
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(&w, g, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(v.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for v in g.keys() {
        if state.get(v).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(v, &g, &mut state, &mut Vec::new()) {
                let files: Vec<String> = c
                    .windows(2)
                    .map(|w| format!("{} → {}: {:?}", w[0], w[1], g[&w[0]][&w[1]]))
                    .collect();
                panic!("import cycle {}:\n{}", c.join(" → "), files.join("\n"));
            }
        }
    }
}

#[test]
fn characters_are_built_only_by_the_builder() {
    let mut files = Vec::new();
    for d in ["src", "tests", "benches"] {
        rust_files(&root().join(d), &mut files);
    }
    let builder = root().join("src/build");
    let own = root().join("src/solve/rig.rs");
    let this = root().join("tests/architecture.rs");
    let mut callers = Vec::new();
    for f in files {
        if f.starts_with(&builder) || f == own || f == this {
            continue;
        }
        let code = blank_literals(&std::fs::read_to_string(&f).unwrap());
        for pat in [
            "CharacterSetup::new(",
            "PerformerSetup::new(",
            "AvatarSetup::new(",
        ] {
            if code.contains(pat) {
                callers.push(format!("{} ({pat})", f.display()));
            }
        }
    }
    assert!(
        callers.is_empty(),
        "set-ups made outside src/build:\n{}",
        callers.join("\n")
    );
}

/// Every `fn` of `code` (blanked) as (name, first line, line count).
fn functions(code: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = code.lines().collect();
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim_start();
        let Some(k) = t.find("fn ") else { continue };
        let head = &t[..k];
        let is_fn = head.is_empty()
            || head.split_whitespace().all(|w| {
                matches!(w, "pub" | "const" | "async" | "unsafe" | "extern")
                    || w.starts_with("pub(")
            });
        if !is_fn {
            continue;
        }
        let name: String = t[k + 3..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        // The body: from the first `{` after the signature to its match; a
        // `;` before any `{` is a declaration without a body.
        let mut depth: i64 = 0;
        let mut opened = false;
        let mut end = None;
        'scan: for (j, lj) in lines.iter().enumerate().skip(i) {
            for ch in lj.chars() {
                match ch {
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => {
                        depth -= 1;
                        if opened && depth == 0 {
                            end = Some(j);
                            break 'scan;
                        }
                    }
                    ';' if !opened => break 'scan,
                    _ => {}
                }
            }
        }
        if let Some(e) = end {
            out.push((name, i + 1, e - i + 1));
        }
    }
    out
}

#[test]
fn files_and_functions_past_the_limits_are_the_listed_ones() {
    let list_path = root().join("docs/size-allowlist.txt");
    let text = std::fs::read_to_string(&list_path).expect("docs/size-allowlist.txt");
    // Lines: `path — reason` for files, `path::fn — reason` for functions.
    let mut listed = BTreeMap::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (key, reason) = line
            .split_once(" — ")
            .unwrap_or_else(|| panic!("docs/size-allowlist.txt:{}: no ' — reason'", n + 1));
        assert!(
            reason.trim().len() >= 10,
            "docs/size-allowlist.txt:{}: give a reason",
            n + 1
        );
        listed.insert(key.trim().to_string(), n + 1);
    }
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    let mut over = BTreeSet::new();
    for f in files {
        let rel = f.strip_prefix(root()).unwrap().display().to_string();
        let text = std::fs::read_to_string(&f).unwrap();
        if text.lines().count() > FILE_LINES {
            over.insert(rel.clone());
        }
        for (name, _, len) in functions(&blank_literals(&text)) {
            if len > FN_LINES {
                over.insert(format!("{rel}::{name}"));
            }
        }
    }
    let missing: Vec<_> = over.iter().filter(|k| !listed.contains_key(*k)).collect();
    let stale: Vec<_> = listed.keys().filter(|k| !over.contains(*k)).collect();
    assert!(
        missing.is_empty() && stale.is_empty(),
        "over {FILE_LINES} lines per file or {FN_LINES} per function but not listed: {missing:#?}\nlisted but within the limits (remove them): {stale:#?}"
    );
}

#[test]
fn the_scanner_reads_what_it_must() {
    // Comments and strings hide `crate::` paths; char literals are not
    // lifetimes; test items go.
    let code = blank_literals(
        "use crate::io; // crate::eval\nlet s = \"crate::web {\"; let c = '{'; fn f<'a>(x: &'a u8) {}\n#[cfg(test)]\nmod t {\n use crate::render;\n}\nuse crate::{geometry::X, solve};\n",
    );
    let code = strip_test_items(&code);
    let names: BTreeSet<String> = ["io", "eval", "web", "render", "geometry", "solve"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let refs = crate_refs(&code, &names);
    let want: BTreeSet<String> = ["io", "geometry", "solve"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(refs, want);
    let f = functions(&blank_literals(
        "fn a() {\n let x = '}';\n}\npub fn b();\npub(crate) fn c() {\n}\n",
    ));
    assert_eq!(f, vec![("a".to_string(), 1, 3), ("c".to_string(), 5, 2)]);
}
