//! The map stays true: every file the docs and the code's comments name exists, and every code
//! name the docs cite in backticks (a Rust item, a WGSL function, a column) is somewhere in the
//! sources or in the generated WGSL. A rename that leaves a doc behind fails here.

mod common;

use common::repo_files;
use std::collections::HashSet;
use std::fs;
use std::path::{Path, PathBuf};
use swarmplc::engine::gpu::shader::{source, Shape};
use swarmplc::model::scheme::Scheme;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The words of a text: maximal runs of [A-Za-z0-9_].
fn words(text: &str) -> impl Iterator<Item = &str> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).filter(|w| !w.is_empty())
}

/// The docs a reader follows.
fn docs() -> Vec<PathBuf> {
    let mut d = repo_files(&["docs"], &["md"]);
    d.extend(["README.md", "BENCHMARKS.md"].map(|f| root().join(f)));
    d
}

#[test]
fn every_file_the_docs_and_comments_name_exists() {
    let mut texts: Vec<PathBuf> = docs();
    for dir in ["src", "shaders", "tests"] {
        texts.extend(repo_files(&[dir], &["rs", "wgsl"]));
    }
    let mut missing = Vec::new();
    for f in &texts {
        let text = fs::read_to_string(f).unwrap();
        for (i, line) in text.lines().enumerate() {
            for w in line.split(|c: char| c.is_whitespace() || "`()[],;:'\"".contains(c)) {
                let w = w.trim_end_matches('.');
                let named = (w.starts_with("shaders/") && w.ends_with(".wgsl"))
                    || ((w.starts_with("src/") || w.starts_with("tests/")) && w.ends_with(".rs"))
                    || (w.starts_with("docs/") && w.ends_with(".md"));
                if named && !root().join(w).exists() {
                    missing.push(format!("{}:{}: {w}", f.strip_prefix(root()).unwrap().display(), i + 1));
                }
            }
        }
    }
    assert!(missing.is_empty(), "files named but not in the repository:\n{}", missing.join("\n"));
}

#[test]
fn every_code_name_the_docs_cite_exists() {
    // Everything a name could be: the Rust and WGSL sources, the generated WGSL header, the
    // scripts and experiments.
    let mut known: HashSet<String> = HashSet::new();
    let mut add = |text: &str| known.extend(words(text).map(str::to_string));
    for dir in ["src", "shaders", "scripts", "experiments", "tests", ".ci"] {
        for f in repo_files(&[dir], &["rs", "wgsl", "py", "toml", "sh"]) {
            add(&fs::read_to_string(f).unwrap());
        }
    }
    add(&source(Shape { robots: 10, trials_per_group: 8, scheme: Scheme::Eef }));
    let mut unknown = Vec::new();
    for doc in docs() {
        let text = fs::read_to_string(&doc).unwrap();
        for (i, line) in text.lines().enumerate() {
            // Inline code spans only: `…`.
            for (k, span) in line.split('`').enumerate() {
                if k % 2 == 0 {
                    continue;
                }
                // A code name: snake_case with an underscore, a path (a::b), or a call (f()).
                let name = span.trim_end_matches("()");
                let is_name = name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':')
                    && name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
                    && (name.contains('_') || name.contains("::") || span.ends_with("()"));
                if !is_name {
                    continue;
                }
                // A generated name (`fig_l_mean_vs_{key}`) is known by its stem.
                let generated = |p: &str| known.iter().any(|k| k.ends_with('_') && p.starts_with(k.as_str()));
                for part in name.split("::").filter(|p| !p.is_empty()) {
                    if !known.contains(part) && !generated(part) {
                        unknown.push(format!(
                            "{}:{}: `{span}` ({part})",
                            doc.strip_prefix(root()).unwrap().display(),
                            i + 1
                        ));
                    }
                }
            }
        }
    }
    assert!(unknown.is_empty(), "names the docs cite that no source has:\n{}", unknown.join("\n"));
}
