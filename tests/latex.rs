//! `claims.tex` and `summary.tex` as a paper uses them: `\input` into a two-column 10 pt
//! article and compiled by pdflatex (texlive-latex-base and texlive-latex-recommended, for
//! booktabs), for the default experiment, a sweep and user schemes. Under CI=true a missing
//! pdflatex fails the test; elsewhere it is skipped with a notice.

mod common;
use common::{notice, stderr, swarmplc};
use std::fs;
use std::path::Path;
use std::process::Command;

const ARTICLE: &str = "\\documentclass[10pt,twocolumn]{article}\n\\usepackage{booktabs}\n\\begin{document}\n\
                       Text beside the tables.\n\\input{claims.tex}\n\\input{summary.tex}\n\\end{document}\n";

fn pdflatex(test: &str) -> bool {
    let found = Command::new("pdflatex").arg("--version").output().is_ok_and(|o| o.status.success());
    if !found && std::env::var("CI").as_deref() == Ok("true") {
        panic!("CI=true and no pdflatex: .ci/run installs texlive-latex-base and texlive-latex-recommended");
    }
    if !found {
        notice(&format!("{test}: skipped: no pdflatex here"));
    }
    found
}

/// Compiles the result's two tables in the article; returns pdflatex's log.
fn compile(result: &Path) -> String {
    let dir = tempfile::tempdir().unwrap();
    for f in ["claims.tex", "summary.tex"] {
        fs::copy(result.join(f), dir.path().join(f)).unwrap();
    }
    fs::write(dir.path().join("paper.tex"), ARTICLE).unwrap();
    let o = Command::new("pdflatex")
        .args(["-halt-on-error", "-interaction=nonstopmode", "paper.tex"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let log = fs::read_to_string(dir.path().join("paper.log")).unwrap_or_default();
    assert!(o.status.success(), "pdflatex failed on {}:\n{log}", result.display());
    assert!(dir.path().join("paper.pdf").is_file());
    log
}

/// The rows of `tex`'s tables (head rows not counted).
fn body_rows(tex: &str) -> usize {
    tex.split("\\midrule").skip(1).map(|t| t[..t.find("\\bottomrule").unwrap()].matches("\\\\\n").count()).sum()
}

fn run(dir: &Path, args: &[&str]) -> std::path::PathBuf {
    let o =
        swarmplc(dir, &[&["run", "--quiet", "--backend", "cpu", "--bootstrap", "100", "--out", "r"], args].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    dir.join("r")
}

#[test]
fn the_latex_tables_compile_in_a_two_column_article_and_hold_every_row() {
    if !pdflatex("the_latex_tables_compile_in_a_two_column_article_and_hold_every_row") {
        return;
    }
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/");
    for (file, sets) in [
        ("default.toml", vec!["--trials", "60"]),
        ("custom_schemes.toml", vec!["--trials", "30", "--set", "swarm.steps=60"]),
        ("alpha_sweep.toml", vec!["--trials", "20", "--set", "swarm.steps=40"]),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let path = format!("{shipped}{file}");
        let out = run(dir.path(), &[&[path.as_str()], &sets[..]].concat());
        let log = compile(&out);
        // Every claims.csv and summary.csv row, once.
        let csv_rows = |f: &str| fs::read_to_string(out.join(f)).unwrap().lines().count() - 1;
        let (claims, summary) =
            (fs::read_to_string(out.join("claims.tex")).unwrap(), fs::read_to_string(out.join("summary.tex")).unwrap());
        assert_eq!(body_rows(&claims), csv_rows("claims.csv"), "{file}");
        assert_eq!(body_rows(&summary), csv_rows("summary.csv"), "{file}");
        // pdflatex had a glyph for every character, and the tables fit the page's width.
        assert!(!log.contains("Missing character"), "{file}: {log}");
        assert!(!log.contains("Overfull \\hbox"), "{file}: a table is wider than the text:\n{log}");
        assert!(!log.contains("Float too large"), "{file}: a table is taller than the page:\n{log}");
        assert!(claims.is_ascii() && summary.is_ascii(), "{file}");
    }
}
