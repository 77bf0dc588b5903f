//! `swarmplc report DIR`: a finished result folder's statistics, figures and page rebuilt from
//! its own tables, without rerunning a trial. The tables are checked against the manifest
//! first, and the manifest records the rebuilt files afterwards.

use crate::error::InputError;
use crate::report::tables::{CurveRow, Record, TrialRow};
use crate::report::{OutFile, ReportChoices};
use crate::run::integrity::{verify, FileRecord};
use crate::run::json::{read_json, write_json};
use crate::run::lock::FolderLock;
use crate::run::manifest::{Manifest, MANIFEST};
use crate::run::output::write_files;
use crate::run::progress::say;
use anyhow::Result;
use std::fs::remove_file;
use std::io::ErrorKind;
use std::path::Path;

/// The manifest of the result folder `dir`.
pub fn read_manifest(dir: &Path) -> Result<Manifest> {
    if !dir.join(MANIFEST).is_file() {
        return Err(InputError::new(format!(
            "{} is not a swarmplc result folder: it has no {MANIFEST}",
            dir.display()
        ))
        .into());
    }
    read_json(&dir.join(MANIFEST))
}

/// Rebuilds `summary.csv`, `pairs.csv`, the figures and `report.html` of `dir`, as the
/// manifest says they were made but where `choices` say otherwise. Figures the manifest lists
/// that the rebuild no longer draws (an older version's) are removed.
pub fn rebuild(dir: &Path, choices: ReportChoices) -> Result<()> {
    let _lock = FolderLock::acquire(dir)?;
    let mut m = read_manifest(dir)?;
    let report = choices.over(m.report);
    m.report = report;
    verify(dir, &m.files, &[TrialRow::FILE, CurveRow::FILE], "its manifest.json")?;
    let files = crate::report::build(dir, &m.experiment, m.trial_range[0]..m.trial_range[1], report, &say)?;
    let stale: Vec<String> = m
        .files
        .iter()
        .map(|r| r.name.clone())
        .filter(|n| n.starts_with("fig_") && !n.starts_with(COST_FIGURE) && !files.iter().any(|f| &f.name == n))
        .collect();
    for name in &stale {
        remove_file(dir.join(name)).or_else(|e| if e.kind() == ErrorKind::NotFound { Ok(()) } else { Err(e) })?;
    }
    m.files.retain(|r| !stale.contains(&r.name));
    record(dir, &mut m, &files)
}

/// `bench --schemes --accuracy DIR`'s figure: not the run's, so a rebuild keeps it.
pub const COST_FIGURE: &str = "fig_cost_vs_accuracy";

/// Writes `files` into the finished result folder `dir` (whose manifest is `m`) and records
/// them in the manifest.
fn record(dir: &Path, m: &mut Manifest, files: &[OutFile]) -> Result<()> {
    write_files(dir, files)?;
    for f in files {
        let rec = FileRecord::of(dir, &f.name)?;
        match m.files.iter_mut().find(|r| r.name == f.name) {
            Some(r) => *r = rec,
            None => m.files.push(rec),
        }
    }
    write_json(&dir.join(MANIFEST), &*m, true)
}

/// Adds `files` made from the finished result folder `dir` by `make` (given its manifest)
/// under the folder's lock, and records them in its manifest.
pub fn add_files(dir: &Path, make: impl FnOnce(&Manifest) -> Result<Vec<OutFile>>) -> Result<()> {
    let _lock = FolderLock::acquire(dir)?;
    let mut m = read_manifest(dir)?;
    let files = make(&m)?;
    record(dir, &mut m, &files)
}
