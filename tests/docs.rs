//! The docs cannot rot unseen: every code path that `docs/equations.md` and
//! `docs/architecture.md` name (a backticked `A::b`, `msp_x::y::Z`, ...) must name things that
//! exist in the workspace's sources. Each segment of the path must appear as an identifier in
//! some source file; a path into a third-party crate is named in `EXTERNAL`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::HashSet;
use std::fs;
use std::path::{Path, PathBuf};

/// Leading segments of paths into other crates, which the workspace's sources need not define.
const EXTERNAL: &[&str] = &[
    "ChaCha8Rng",
    "std",
    "core",
    "nalgebra",
    "rand",
    "serde",
    "f64",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            if path.file_name().is_some_and(|n| n != "target") {
                sources(&path, out);
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Every identifier-like word of the workspace's Rust sources.
fn words() -> HashSet<String> {
    let mut files = Vec::new();
    for dir in ["crates", "xtask", "src", "tests"] {
        sources(&root().join(dir), &mut files);
    }
    let mut set = HashSet::new();
    for f in files {
        let text = fs::read_to_string(&f).unwrap();
        for w in text.split(|c: char| !(c.is_alphanumeric() || c == '_')) {
            if !w.is_empty() {
                set.insert(w.to_owned());
            }
        }
    }
    set
}

/// The backticked code paths (`A::b`, possibly with call parentheses or arguments) of `text`.
fn paths(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, span) in text.split('`').enumerate() {
        // Odd pieces are inside backticks.
        if i % 2 == 1 && span.contains("::") {
            // The path is the leading run of identifier characters and `::`.
            let path: String = span
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            let path = path.trim_end_matches(':').to_owned();
            if path.contains("::") && path.split("::").all(|s| !s.is_empty()) {
                out.push(path);
            }
        }
    }
    out
}

#[test]
fn every_code_path_the_docs_name_exists() {
    let words = words();
    let mut missing = Vec::new();
    let mut checked = 0;
    for doc in [
        "docs/equations.md",
        "docs/architecture.md",
        "docs/ur3-link.md",
        "README.md",
    ] {
        let text = fs::read_to_string(root().join(doc)).unwrap();
        for path in paths(&text) {
            let segments: Vec<&str> = path.split("::").collect();
            if EXTERNAL.contains(&segments[0]) {
                continue;
            }
            checked += 1;
            if let Some(s) = segments.iter().find(|s| !words.contains(**s)) {
                missing.push(format!("{doc}: `{path}` (no `{s}` in the sources)"));
            }
        }
    }
    assert!(
        checked > 150,
        "only {checked} paths found: is the extraction broken?"
    );
    assert!(
        missing.is_empty(),
        "{} of {checked} code paths in the docs name nothing:\n{}",
        missing.len(),
        missing.join("\n")
    );
}

#[test]
fn the_extraction_finds_paths_and_skips_prose() {
    let text = "see `Foo::bar()` and `msp_x::y::Z` but not `plain` or `a :: b` and `T::new(1, 2)`";
    assert_eq!(paths(text), vec!["Foo::bar", "msp_x::y::Z", "T::new"]);
}
