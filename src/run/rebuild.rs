//! `swarmplc report DIR`: a finished result folder's statistics, figures and page rebuilt from
//! its own tables, without rerunning a trial. The manifest is cross-checked with the
//! accumulators and the tables against the manifest first; the rebuilt files are made in a
//! staging copy of the folder that replaces it whole, and the manifest records them.

use crate::error::InputError;
use crate::report::tables::{CurveRow, Layout, Record, TrialRow};
use crate::report::{OutFile, ReportChoices};
use crate::run::checkpoint::{same_experiment, ACCUMULATORS};
use crate::run::integrity::{verify, FileRecord};
use crate::run::json::{read_json, write_json};
use crate::run::manifest::{Manifest, MANIFEST};
use crate::run::output::{write_files, Staged};
use crate::run::progress::say;
use crate::run::shard::Shard;
use anyhow::{Context, Result};
use std::fs::remove_file;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

/// Refuses a folder without a manifest: not a result.
fn has_manifest(dir: &Path) -> Result<(), InputError> {
    if !dir.join(MANIFEST).is_file() {
        return Err(InputError::new(format!(
            "{} is not a swarmplc result folder: it has no {MANIFEST}",
            dir.display()
        )));
    }
    Ok(())
}

/// What `accumulators.json` says it is of (its aggregates are skipped, not kept).
#[derive(serde::Deserialize)]
struct AccumulatorsOf {
    experiment: serde_json::Value,
    shard: Option<Shard>,
    first_trial: u64,
    end_trial: u64,
}

/// The manifest of the result folder `dir`, cross-checked with its `accumulators.json` (which
/// its own record covers): an edited manifest that describes other data is refused.
pub fn read_manifest(dir: &Path) -> Result<Manifest> {
    has_manifest(dir)?;
    let m: Manifest = read_json(&dir.join(MANIFEST))?;
    verify(dir, &m.files, &[ACCUMULATORS], "its manifest.json")?;
    let acc: AccumulatorsOf = read_json(&dir.join(ACCUMULATORS))?;
    let disagree = |what: String| -> anyhow::Error {
        InputError::new(format!(
            "{} disagrees with {ACCUMULATORS} ({what}): it was edited after it was written",
            dir.join(MANIFEST).display()
        ))
        .into()
    };
    same_experiment(MANIFEST, &acc.experiment, &serde_json::to_value(&m.experiment)?)
        .map_err(|e| disagree(e.to_string()))?;
    let (exp, range) = (&m.experiment, [acc.first_trial, acc.end_trial]);
    if m.shard != acc.shard || m.trial_range != range || m.seed != exp.seed || m.trials != exp.trials {
        return Err(disagree(format!(
            "shard, trial range, seed or trials: {:?} {:?} {} {} against {:?} {range:?} {} {}",
            m.shard, m.trial_range, m.seed, m.trials, acc.shard, exp.seed, exp.trials
        )));
    }
    Ok(m)
}

/// Rebuilds `summary.csv`, `pairs.csv`, the figures and `report.html` of `dir`, as the
/// manifest says they were made but where `choices` say otherwise. Figures the manifest lists
/// that the rebuild no longer draws (an older version's) are dropped. The new files are made
/// in a staging copy of the folder that then replaces it whole, under the folder's lock.
pub fn rebuild(dir: &Path, choices: ReportChoices) -> Result<()> {
    let (out, dir) = stage(dir)?;
    let dir = dir.as_path();
    let mut m = read_manifest(dir)?;
    let report = choices.over(m.report);
    m.report = report;
    verify(dir, &m.files, &[TrialRow::FILE, CurveRow::FILE], "its manifest.json")?;
    let layout = Layout::of(&m.experiment);
    let files = crate::report::build(dir, &m.experiment, &layout, m.trial_range[0]..m.trial_range[1], report, &say)?;
    let stale: Vec<String> = m
        .files
        .iter()
        .map(|r| r.name.clone())
        .filter(|n| n.starts_with("fig_") && !n.starts_with(COST_FIGURE) && !files.iter().any(|f| &f.name == n))
        .collect();
    for name in &stale {
        remove_file(out.path(name)).or_else(|e| if e.kind() == ErrorKind::NotFound { Ok(()) } else { Err(e) })?;
    }
    m.files.retain(|r| !stale.contains(&r.name));
    record(out, &mut m, &files)
}

/// The staging copy of the result folder `dir`, by its real path (so `report .` works), after
/// checking that it is one.
fn stage(dir: &Path) -> Result<(Staged, PathBuf)> {
    has_manifest(dir)?;
    let real = dir.canonicalize().with_context(|| format!("cannot read {}", dir.display()))?;
    Ok((Staged::rebuild(&real)?, real))
}

/// `bench --schemes --accuracy DIR`'s figure: not the run's, so a rebuild keeps it.
pub const COST_FIGURE: &str = "fig_cost_vs_accuracy";

/// Writes `files` into the staging copy `out` of a finished result folder (whose manifest is
/// `m`), records them in the manifest and puts the copy in place.
fn record(out: Staged, m: &mut Manifest, files: &[OutFile]) -> Result<()> {
    write_files(out.stage(), files)?;
    for f in files {
        let rec = FileRecord::of(out.stage(), &f.name)?;
        match m.files.iter_mut().find(|r| r.name == f.name) {
            Some(r) => *r = rec,
            None => m.files.push(rec),
        }
    }
    write_json(&out.path(MANIFEST), &*m, true)?;
    out.commit().map(drop)
}

/// Adds `files` made from the finished result folder `dir` by `make` (given its manifest,
/// after the files `reads` are checked against it) under the folder's lock, and records them
/// in its manifest.
pub fn add_files(dir: &Path, reads: &[&str], make: impl FnOnce(&Manifest) -> Result<Vec<OutFile>>) -> Result<()> {
    let (out, dir) = stage(dir)?;
    let dir = dir.as_path();
    let mut m = read_manifest(dir)?;
    verify(dir, &m.files, reads, "its manifest.json")?;
    let files = make(&m)?;
    record(out, &mut m, &files)
}
