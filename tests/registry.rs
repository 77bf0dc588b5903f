//! The scheme registry (`src/model/scheme.rs`) is the one list of schemes: no hand-kept copy of
//! it may drift. A copy is a list of every scheme's name, a `match` over every variant outside
//! the registry, or a hand-written shader test of a scheme's code; each is refused here by file
//! and line, so adding a scheme touches only its functions and its row (docs/architecture.md).

mod common;

use common::{repo_files, stdout, swarmplc};
use std::fs;
use std::path::Path;
use swarmplc::model::scheme::Scheme;

/// Runs of quoted strings separated by nothing but commas, brackets and white space, with the
/// line each starts on.
fn quoted_runs(text: &str) -> Vec<(usize, Vec<&str>)> {
    let (mut runs, mut run, mut start) = (Vec::new(), Vec::new(), 0);
    let mut rest = text;
    let mut offset = 0;
    while let Some(open) = rest.find('"') {
        let gap = &rest[..open];
        if !gap.chars().all(|c| c == ',' || c == '[' || c == ']' || c.is_whitespace()) && !run.is_empty() {
            runs.push((start, std::mem::take(&mut run)));
        }
        let Some(close) = rest[open + 1..].find('"') else { break };
        if run.is_empty() {
            start = text[..offset + open].lines().count().max(1);
        }
        run.push(&rest[open + 1..open + 1 + close]);
        offset += open + close + 2;
        rest = &rest[open + close + 2..];
    }
    if !run.is_empty() {
        runs.push((start, run));
    }
    runs
}

#[test]
fn no_file_keeps_its_own_list_of_every_scheme() {
    let names: Vec<&str> = Scheme::ALL.iter().map(|s| s.name()).collect();
    let variants: Vec<String> = Scheme::ALL.iter().map(|s| format!("Scheme::{s:?}")).collect();
    let registry = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/model/scheme.rs");
    let mut found = Vec::new();
    for f in repo_files(&["src", "tests", "experiments", "shaders", "scripts"], &["rs", "toml", "wgsl", "py", "sh"]) {
        if f == registry {
            continue;
        }
        let text = fs::read_to_string(&f).unwrap();
        for (line, run) in quoted_runs(&text) {
            if names.iter().all(|n| run.contains(n)) {
                found.push(format!("{}:{line}: a list of every scheme's name", f.display()));
            }
        }
        if variants.iter().all(|v| text.contains(v.as_str())) {
            found.push(format!("{}: names every Scheme variant (a match the registry should make)", f.display()));
        }
        if f.extension().is_some_and(|e| e == "wgsl") {
            for (i, l) in text.lines().enumerate() {
                if l.contains("SCHEME_") && !l.trim_start().starts_with("//") {
                    found.push(format!(
                        "{}:{}: a hand-written test of a scheme's code: {}",
                        f.display(),
                        i + 1,
                        l.trim()
                    ));
                }
            }
        }
    }
    assert!(found.is_empty(), "hand-kept copies of the scheme registry:\n{}", found.join("\n"));
    // The check itself finds a copy.
    assert_eq!(quoted_runs("x = [\"a\", \"b\"]\ny(\"c\")").iter().map(|r| r.1.len()).collect::<Vec<_>>(), [2, 1]);
}

/// The docs that list the schemes for a reader (README's experiment file, docs/model.md §3's
/// table) name every scheme; `--help` and `predict --help` show the registry's list.
#[test]
fn the_docs_and_the_help_name_every_scheme() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (doc, form) in [("README.md", "\"{}\""), ("docs/model.md", "| `{}` |")] {
        let text = fs::read_to_string(root.join(doc)).unwrap();
        for s in Scheme::ALL {
            let named = form.replace("{}", s.name());
            assert!(text.contains(&named), "{doc} does not name {s} as {named}");
        }
    }
    let dir = tempfile::tempdir().unwrap();
    for args in [&["--help"][..], &["predict", "--help"]] {
        let out = stdout(&swarmplc(dir.path(), args));
        assert!(out.contains(&Scheme::names()), "{args:?} does not list {}:\n{out}", Scheme::names());
    }
}

/// Every scheme has its own look in figures (a copy of a style would make two curves one): its
/// own colour, and its own line and marker together, so schemes differ in greyscale too.
#[test]
fn every_scheme_has_a_style_of_its_own() {
    for (i, a) in Scheme::ALL.iter().enumerate() {
        for b in &Scheme::ALL[i + 1..] {
            assert_ne!(a.style().rgb, b.style().rgb, "{a} and {b} share a colour");
            let shape = |s: &Scheme| (s.style().dash, s.style().marker);
            assert_ne!(shape(a), shape(b), "{a} and {b} share a line and a marker");
        }
    }
}
