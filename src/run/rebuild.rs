//! `swarmplc report DIR`: a finished result folder's statistics, figures and page rebuilt from
//! its own tables, without rerunning a trial. The tables are checked against the manifest
//! first, and the manifest records the rebuilt files afterwards.

use crate::error::InputError;
use crate::report::tables::{CurveRow, Record, TrialRow};
use crate::run::integrity::{verify, FileRecord};
use crate::run::json::{read_json, write_json};
use crate::run::lock::FolderLock;
use crate::run::manifest::{Manifest, MANIFEST};
use crate::run::output::write_files;
use anyhow::Result;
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

/// Rebuilds `summary.csv`, `pairs.csv`, the figures and `report.html` of `dir`.
pub fn rebuild(dir: &Path, bootstrap: usize) -> Result<()> {
    let _lock = FolderLock::acquire(dir)?;
    let mut m = read_manifest(dir)?;
    verify(dir, &m.files, &[TrialRow::FILE, CurveRow::FILE], "its manifest.json")?;
    let files = crate::report::build(dir, &m.experiment, m.trial_range[0]..m.trial_range[1], bootstrap)?;
    write_files(dir, &files)?;
    for f in &files {
        let record = FileRecord::of(dir, &f.name)?;
        match m.files.iter_mut().find(|r| r.name == f.name) {
            Some(r) => *r = record,
            None => m.files.push(record),
        }
    }
    write_json(&dir.join(MANIFEST), &m, true)
}
