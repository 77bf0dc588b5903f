//! `swarmplc report DIR`: a finished result folder's statistics, figures and page rebuilt from
//! its own tables, without rerunning a trial.

use crate::error::InputError;
use crate::run::checkpoint::read_json;
use crate::run::manifest::{Manifest, MANIFEST};
use crate::run::output::write_files;
use anyhow::Result;
use std::path::Path;

/// The manifest of the result folder `dir`.
pub fn read_manifest(dir: &Path) -> Result<Manifest> {
    read_json(&dir.join(MANIFEST))
        .map_err(|e| InputError::new(format!("{} is not a swarmplc result folder: {e:#}", dir.display())).into())
}

/// Rebuilds `summary.csv`, `pairs.csv`, the figures and `report.html` of `dir`.
pub fn rebuild(dir: &Path, bootstrap: usize) -> Result<()> {
    let m = read_manifest(dir)?;
    let files = crate::report::build(dir, &m.experiment, m.trial_range[0]..m.trial_range[1], bootstrap)?;
    write_files(dir, &files)
}
