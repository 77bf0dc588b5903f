//! Shared by the black-box tests: running the binary, reading result folders through the
//! typed tables, and the engines every engine test runs on. Each test crate uses only some.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use swarmplc::engine::gpu::Gpu;
use swarmplc::engine::Engine;
use swarmplc::model::outcome::TrialResult;
use swarmplc::model::plan::Plan;
use swarmplc::report::tables::{
    pair_keys, read_all, step_keys, trial_keys, CurveRow, Layout, PairRow, Record, SummaryRow, TrialRow,
};
use swarmplc::run::rebuild::read_manifest;
use swarmplc::validate;

/// `schemes = [...]` of every scheme the registry has (no hand list to drift).
pub fn every_scheme() -> String {
    let names: Vec<String> = swarmplc::model::scheme::Scheme::ALL.iter().map(|s| format!("\"{s}\"")).collect();
    format!("schemes = [{}]", names.join(", "))
}

/// Every file under the repository's folders `roots`, recursively, with one of the extensions.
pub fn repo_files(roots: &[&str], exts: &[&str]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut todo: Vec<PathBuf> = roots.iter().map(|r| Path::new(env!("CARGO_MANIFEST_DIR")).join(r)).collect();
    while let Some(p) = todo.pop() {
        if p.is_dir() {
            todo.extend(std::fs::read_dir(&p).unwrap().map(|e| e.unwrap().path()));
        } else if p.extension().is_some_and(|e| exts.iter().any(|x| e == *x)) {
            out.push(p);
        }
    }
    out.sort();
    out
}

pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_swarmplc"))
}

pub fn swarmplc(dir: &Path, args: &[&str]) -> Output {
    bin().current_dir(dir).args(args).output().unwrap()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The first line of stderr that is one of ours ("error: …").
pub fn first_error_line(o: &Output) -> String {
    stderr(o).lines().find(|l| l.starts_with("error")).unwrap_or("").to_string()
}

/// The rows of `trials.csv` of the result folder `dir`, checked against its manifest.
pub fn trials_of(dir: &Path) -> Vec<TrialRow> {
    let m = read_manifest(dir).unwrap();
    let l = Layout::of(&m.experiment);
    read_all(&dir.join(TrialRow::FILE), &l.sweep, trial_keys(m.trial_range[0]..m.trial_range[1], &l.cells)).unwrap()
}

pub fn curves_of(dir: &Path) -> Vec<CurveRow> {
    let l = Layout::of(&read_manifest(dir).unwrap().experiment);
    read_all(&dir.join(CurveRow::FILE), &l.sweep, step_keys(&l.cells, &l.steps)).unwrap()
}

pub fn summary_of(dir: &Path) -> Vec<SummaryRow> {
    let l = Layout::of(&read_manifest(dir).unwrap().experiment);
    read_all(&dir.join(SummaryRow::FILE), &l.sweep, l.cells.iter().cloned()).unwrap()
}

pub fn pairs_of(dir: &Path) -> Vec<PairRow> {
    let m = read_manifest(dir).unwrap();
    let l = Layout::of(&m.experiment);
    read_all(&dir.join(PairRow::FILE), &l.sweep, pair_keys(&l.groups, &m.experiment.schemes)).unwrap()
}

/// A line on the terminal even when the test harness captures the test's output.
pub fn notice(line: &str) {
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

/// A GPU adapter, software ones included, named on the terminal with the contract the test
/// holds it to (`agree`). Without one the test fails under CI=true and is skipped with a
/// visible notice elsewhere.
pub fn gpu(test: &str) -> Option<Gpu> {
    match Gpu::open(None, false) {
        Ok(g) => {
            let contract = if g.rounds_as_the_cpu() { "bytes" } else { "validate's tolerances" };
            notice(&format!("{test}: on {} (held to {contract})", g.describe()));
            Some(g)
        }
        Err(e) if std::env::var("CI").as_deref() == Ok("true") => panic!("CI=true and no GPU adapter: {e}"),
        Err(e) => {
            notice(&format!("{test}: skipped: no adapter ({e})"));
            None
        }
    }
}

/// The GPU's trials against the CPU f32 reference's, after wgpu's `FailureCase`: an adapter
/// that computes on the CPU must give the same results exactly; a hardware GPU, which may
/// round division and square root its own way and contract a·b + c into an FMA, must pass
/// `validate`'s checks (the loss draws, the early steps, the curves).
pub fn agree(g: &Gpu, plan: &Plan, gpu_run: &[TrialResult], cpu: &[TrialResult], what: &str) {
    if g.rounds_as_the_cpu() {
        assert!(gpu_run == cpu, "{what}: the GPU's trials differ from the reference engine's on {}", g.describe());
        return;
    }
    for check in
        [validate::draws(gpu_run, cpu), validate::early_steps(gpu_run, cpu), validate::curves(plan, gpu_run, cpu)]
    {
        assert!(check.passed, "{what}: {} failed on {}: {}", check.name, g.describe(), check.detail);
    }
}

pub fn gpu_engine(test: &str) -> Option<Engine> {
    gpu(test).map(|g| Engine::Gpu(Box::new(g)))
}

/// Defines each test once per engine, as `reference::NAME`, `simd::NAME` and `gpu::NAME`, from
/// one body that receives the engine: no engine can silently drop out of the suite.
#[macro_export]
macro_rules! engine_tests {
    ($( $(#[$meta:meta])* fn $name:ident($engine:ident) $body:block )*) => {
        mod reference {
            use super::*;
            $( $(#[$meta])* #[test] fn $name() {
                let $engine = &swarmplc::engine::Engine::Cpu(swarmplc::engine::CpuEngine::Reference);
                $body
            } )*
        }
        mod simd {
            use super::*;
            $( $(#[$meta])* #[test] fn $name() {
                let $engine = &swarmplc::engine::Engine::Cpu(swarmplc::engine::CpuEngine::Simd);
                $body
            } )*
        }
        mod gpu {
            use super::*;
            $( $(#[$meta])* #[test] fn $name() {
                let Some(e) = common::gpu_engine(concat!("gpu::", stringify!($name))) else { return };
                let $engine: &swarmplc::engine::Engine = &e;
                $body
            } )*
        }
    };
}
