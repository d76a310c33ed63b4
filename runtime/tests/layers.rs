//! The runtime's layers point one way: mesh → model → solver (and the 1D interface
//! tool, the model verification harness) → distributed (feature `mpi`) → flow → io
//! → analysis → driver. Every `crate::…` path in the code (comments aside) of a
//! top-level module may name only its own module or one of a lower layer, and every
//! top-level module has a layer.

use std::collections::BTreeSet;
use std::path::Path;

/// The layers, lowest first; modules of one layer may not import each other.
const LAYERS: [&[&str]; 8] = [
    &["mesh"],
    &["model"],
    &["solver", "interface", "harness"],
    &["distributed"],
    &["flow", "registry"],
    &["io"],
    &["analysis"],
    &["driver"],
];

fn layer(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The code of a source file without its comments (line, doc and block comments)
/// and without the contents of its string literals (plain and `r#"…"#`).
fn code(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while !rest.is_empty() {
        if let Some(after) = rest.strip_prefix("//") {
            rest = after.find('\n').map_or("", |i| &after[i..]);
        } else if let Some(after) = rest.strip_prefix("/*") {
            rest = after.find("*/").map_or("", |i| &after[i + 2..]);
        } else if let Some(after) = rest.strip_prefix("r#\"") {
            rest = after.find("\"#").map_or("", |i| &after[i + 2..]);
            out.push('"');
        } else if let Some(after) = rest
            .strip_prefix("'\"'")
            .or_else(|| rest.strip_prefix("'\\\"'"))
        {
            // The quote character, not a string.
            out.push(' ');
            rest = after;
        } else if let Some(after) = rest.strip_prefix('"') {
            // Skip a string literal whole, escapes included.
            let mut end = after.len();
            let mut escaped = false;
            for (i, ch) in after.char_indices() {
                match (escaped, ch) {
                    (true, _) => escaped = false,
                    (false, '\\') => escaped = true,
                    (false, '"') => {
                        end = i + 1;
                        break;
                    }
                    (false, _) => {}
                }
            }
            out.push('"');
            rest = &after[end..];
        } else {
            let ch = rest.chars().next().unwrap();
            out.push(ch);
            rest = &rest[ch.len_utf8()..];
        }
    }
    out
}

fn ident(s: &str) -> &str {
    let end = s
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..end]
}

/// The top-level modules a piece of code names through `crate::` paths, grouped
/// imports (`crate::{a::x, b}`) included; `super` paths of a file `depth` modules
/// below the crate root that climb to it count too.
fn named_modules(code: &str, depth: usize) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut roots: Vec<&str> = code.split("crate::").skip(1).collect();
    let climb = "super::".repeat(depth);
    if depth > 0 {
        roots.extend(code.split(climb.as_str()).skip(1));
    }
    for tail in roots {
        let tail = tail.trim_start();
        if let Some(group) = tail.strip_prefix('{') {
            let mut level = 0usize;
            let mut start = 0usize;
            let mut items = Vec::new();
            for (i, ch) in group.char_indices() {
                match ch {
                    '{' => level += 1,
                    '}' if level == 0 => {
                        items.push(&group[start..i]);
                        break;
                    }
                    '}' => level -= 1,
                    ',' if level == 0 => {
                        items.push(&group[start..i]);
                        start = i + 1;
                    }
                    _ => {}
                }
            }
            for item in items {
                let name = ident(item.trim());
                if !name.is_empty() && name != "self" {
                    out.insert(name.to_string());
                }
            }
        } else {
            let name = ident(tail);
            if !name.is_empty() {
                out.insert(name.to_string());
            }
        }
    }
    out
}

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn the_reader_finds_plain_grouped_and_climbing_paths_and_skips_comments() {
    let text = "use crate::{flow::coupled::X, io::{csv, vtk}};\n\
                // use crate::driver::Y;\n\
                /* crate::model */ let s = \"crate::interface\"; let q = '\"';\n\
                let r = r#\"crate::driver \" \"#;\n\
                fn f() -> crate::mesh::Forest<2> { super::super::solver::g() }\n";
    let found = named_modules(&code(text), 2);
    let want: BTreeSet<String> = ["flow", "io", "mesh", "solver"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(found, want);
}

#[test]
fn no_module_imports_from_a_layer_above_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&root, &mut files);
    files.sort();
    let mut checked = BTreeSet::new();
    let mut upward = Vec::new();
    for path in &files {
        let rel = path.strip_prefix(&root).unwrap();
        let parts: Vec<String> = rel
            .iter()
            .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
            .collect();
        if parts.len() == 1 && parts[0] == "lib" {
            continue;
        }
        let module = parts[0].clone();
        let own = layer(&module)
            .unwrap_or_else(|| panic!("module `{module}` ({}) has no layer", rel.display()));
        checked.insert(module.clone());
        // `a/mod.rs` is module `a`, `a/b.rs` is `a::b`: `super` climbs from there.
        let depth = parts.len() - usize::from(parts.last().unwrap() == "mod");
        let text = std::fs::read_to_string(path).unwrap();
        for named in named_modules(&code(&text), depth) {
            if named == module {
                continue;
            }
            match layer(&named) {
                Some(l) if l < own => {}
                Some(_) => upward.push(format!("{} names crate::{named}", rel.display())),
                // Items of the crate root (`crate::Model`, re-exports) and macros.
                None => {}
            }
        }
    }
    assert!(
        upward.is_empty(),
        "imports against the layers:\n{}",
        upward.join("\n")
    );
    let all: BTreeSet<String> = LAYERS
        .iter()
        .flat_map(|l| l.iter().map(|s| s.to_string()))
        .collect();
    assert_eq!(checked, all, "every layer's module exists and was read");
}
